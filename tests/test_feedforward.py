"""Inverse-dynamics feedforward of kinematic plans (rlocp/simulation/feedforward.py; issue 13, item 4).

Physics checks: without PD gains, the feedforward alone makes the free-floating robot follow the
plan, on the planar paper model and on the spatial UR5 pair, and the tracking error falls as the
plan's samples are refined; without it the arms do not follow. The shipped problems/hybrid.py
then gives the paper's O(1e-5) base rate with Table III kept.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rlocp import InputError, load_problem
from rlocp.registry import get_method
from rlocp.simulation import SimulationSettings, compute_metrics, null_space_joint_plan, simulate
from rlocp.simulation.feedforward import inverse_dynamics_feedforward, joint_accelerations

from conftest import PROBLEMS

#: Table III at t = 80 s: EE1 and EE2 positions in m.
TABLE_III_EE_80 = np.array([[1.5761, 1.9794], [1.4942, -0.0035]])
OPEN_LOOP = dict(kp=0.0, kd=0.0, feedforward="linear", rtol=1e-9, atol=1e-11)


@pytest.fixture(scope="module", params=["spinning", "ur5_pair"])
def problem(request):
    return load_problem(PROBLEMS / f"{request.param}.py")


def _tracking_error(problem, plan, settings) -> float:
    """Largest |φ_sim − φ_plan| over the simulation's samples, rad."""
    sim = simulate(problem, plan, settings)
    assert sim.success, sim.message
    nqb = problem.robot.nqb
    phi_plan = np.column_stack([np.interp(sim.t, plan.t, plan.q[:, nqb + j])
                                for j in range(problem.robot.n_phi)])
    return float(np.abs(sim.q[:, nqb:] - phi_plan).max())


def test_joint_accelerations_are_exact_for_a_quadratic_rate():
    t = np.linspace(0.0, 2.0, 9) ** 1.3  # uneven steps
    dphi = np.column_stack([3.0 * t**2 - t, -0.5 * t**2])
    np.testing.assert_allclose(joint_accelerations(t, dphi), np.column_stack([6.0 * t - 1.0, -t]), atol=1e-12)


def test_feedforward_alone_follows_the_plan_and_converges(problem):
    T = 10.0
    coarse, fine = (null_space_joint_plan(problem, T, K, scale=0.4) for K in (51, 201))
    ff = SimulationSettings(plan_feedforward="inverse-dynamics", **OPEN_LOOP)
    e_coarse, e_fine = _tracking_error(problem, coarse, ff), _tracking_error(problem, fine, ff)
    e_none = _tracking_error(problem, fine, SimulationSettings(**OPEN_LOOP))
    assert e_none > 1e-2, e_none  # without torques the arms do not follow a 0.4 rad motion
    assert e_fine < 1e-4, e_fine
    assert e_fine < e_coarse / 4, (e_coarse, e_fine)  # second-order φ̈ and linear torques: ~16× per 4× samples


def test_a_plans_own_torques_are_not_replaced(problem):
    plan = null_space_joint_plan(problem, 5.0, 26, scale=0.3)
    tau = inverse_dynamics_feedforward(problem.robot, plan.t, plan.q, plan.v)
    own = dataclasses.replace(plan, tau_ff=0.5 * tau)
    s_on = SimulationSettings(plan_feedforward="inverse-dynamics", **OPEN_LOOP)
    s_off = SimulationSettings(**OPEN_LOOP)
    np.testing.assert_allclose(simulate(problem, own, s_on).q, simulate(problem, own, s_off).q, atol=1e-12)


def test_bad_plan_feedforward_is_one_line():
    with pytest.raises(InputError, match="plan_feedforward"):
        SimulationSettings(plan_feedforward="pd").validate()


def test_shipped_hybrid_reaches_the_papers_base_rate_and_keeps_table_iii():
    problem = load_problem(PROBLEMS / "hybrid.py")
    assert problem.simulation.plan_feedforward == "inverse-dynamics"
    plan = get_method("strategy-c")(problem.settings_for("strategy-c")).run(problem)
    sim = simulate(problem, plan, problem.simulation)
    m = compute_metrics(problem, plan, sim, wall_time=0.0)
    assert m["captured"], m["message"]
    assert m["max_base_angular_velocity"] < 1e-5, m["max_base_angular_velocity"]  # the paper's O(1e-5), Fig. 21
    k80 = int(np.argmin(np.abs(sim.t - 80.0)))
    assert np.abs(sim.ee_positions[k80, :, :2] - TABLE_III_EE_80).max() < 1e-3
