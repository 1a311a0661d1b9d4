"""The constraints between the nodes: (3b) at each piece's midpoint with a jerk along the momentum
directions, and the singularity bounds raised at the nodes where the plan dips between them.

Coarse grids (few, long pieces) make the between-node effects large, so that the old
transcription fails these checks (asserted: on problems/spinning.py at N = 20 × 4, 1.5 s pieces,
its plan turns the base faster than 1e-6 rad/s between the piece ends).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp.ocp import BuildSettings, OcpReducedSettings, ReducedOcp, SolverSettings
from rlocp.ocp.between import interval_minima, raised_thresholds
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.nlp.template import clear_templates
from rlocp import load_problem
from rlocp.simulation import compute_metrics, simulate

from conftest import PROBLEMS


def zero_momentum_base_rate(problem, plan) -> np.ndarray:
    """|ω_b| (K,) of the base that zero momentum gives the plan's joint motion, rad/s."""
    num = NumericModel(problem.robot, problem.independent)
    ang, idx = list(problem.robot.base_angular), list(problem.robot.phi_indices)
    return np.array([np.linalg.norm(num.base_twist(q, v[idx])[ang]) for q, v in zip(plan.q, plan.v)])


@pytest.fixture(scope="module")
def spinning_coarse():
    p = load_problem(PROBLEMS / "spinning.py")
    st = OcpReducedSettings(N=20, solver=SolverSettings(coarse_N=None), build=BuildSettings(compiled=False))
    plan = ReducedOcp(st).run(p)
    old = ReducedOcp(replace(st, midpoint_reactionless=False, between_node_rounds=0)).run(p)
    m = compute_metrics(p, plan, simulate(p, plan, p.simulation), wall_time=0.0)
    return p, plan, old, m


def test_planar_base_holds_between_the_nodes_in_simulation(spinning_coarse):
    """Simulated max |ω_b| ≤ 1e-6 rad/s at N = 20 × 4; the plan's own zero-momentum base rate is
    at least 10× below that of the plan with (3b) at the piece ends only."""
    p, plan, old, m = spinning_coarse
    assert plan.success and old.success, (plan.message, old.message)
    assert m["max_base_angular_velocity"] <= 1e-6, m["max_base_angular_velocity"]
    w_new, w_old = zero_momentum_base_rate(p, plan).max(), zero_momentum_base_rate(p, old).max()
    assert w_old > 1e-6  # the check can fail: the old transcription does not meet it
    assert w_new <= 0.1 * w_old, (w_new, w_old)


def test_singularity_bound_holds_between_the_nodes(spinning_coarse):
    """The plan's S at every sample, not only at the nodes, stays at or above the bound, and the
    re-solves that achieved it are recorded; the plan without them dips below."""
    p, plan, old, m = spinning_coarse
    thr = plan.stats.singularity_threshold
    assert old.singularity_index.min() < thr  # the nodes alone let it dip
    assert plan.singularity_index.min() >= thr * (1 - 1e-6), (plan.singularity_index.min(), thr)
    assert plan.stats.between_node_rounds, plan.stats
    assert all(r["iterations"] > 0 for r in plan.stats.between_node_rounds)
    assert m["min_singularity_index"] >= thr * (1 - 1e-3), (m["min_singularity_index"], thr)


def test_raised_thresholds_lift_the_nodes_around_a_dip():
    """A dip of d in interval 2 of 4 raises nodes 2 and 3 by 1.25·d and no other."""
    p = load_problem(PROBLEMS / "spinning.py")
    fns = Formulation(p, OcpReducedSettings(N=4, gjm_bound=False))
    T = float(p.T)
    t = np.linspace(0.0, T, 41)
    thr = fns.singularity_threshold
    S = np.full(t.size, 2 * thr)
    S[(t > T / 2) & (t < 3 * T / 4)] = 0.5 * thr  # dips in interval index 2 (nodes 2 and 3)
    nodes = fns.node_values(np.linspace(0.0, T, 5)[1:])
    raised, worst = raised_thresholds(fns, nodes, t, S, np.ones((t.size, 2)))
    row = fns.node_layout.rows("thresholds").start  # S's threshold
    np.testing.assert_allclose(raised[row] - nodes[row], [0.0, 0.625 * thr, 0.625 * thr, 0.0])
    assert worst == pytest.approx(0.5)
    assert raised_thresholds(fns, nodes, t, np.full(t.size, 2 * thr), np.ones((t.size, 2)))[0] is None
    np.testing.assert_allclose(interval_minima(t, S, T, 4), [2 * thr, 2 * thr, 0.5 * thr, 2 * thr])


def test_spatial_base_holds_between_the_nodes_in_simulation():
    """The dual UR5 at N = 8 × 4 (1.9 s pieces): simulated max |ω_b| ≤ 1e-6 rad/s and S above its bound."""
    clear_templates()
    p = load_problem(PROBLEMS / "ur5_pair.py")
    st = p.settings_for("ocp-reduced")
    st = replace(st, N=8, solver=replace(st.solver, coarse_N=None), build=BuildSettings(compiled=False))
    plan = ReducedOcp(st).run(p)
    assert plan.success, plan.message
    m = compute_metrics(p, plan, simulate(p, plan, p.simulation), wall_time=0.0)
    clear_templates()
    assert m["max_base_angular_velocity"] <= 1e-6, m["max_base_angular_velocity"]
    assert m["min_singularity_index"] >= plan.stats.singularity_threshold
