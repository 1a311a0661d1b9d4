"""Tests of the compiled plant (``SimulationSettings(integrator="cvodes")``) against the Python
reference simulator (dopri5 at a tight tolerance) and against physics (momentum, energy).

Run with ``-s`` to see the measured figures.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rlocp import InputError, Problem, Target, load_problem
from rlocp.simulation import SimulationSettings, compute_metrics, null_space_joint_plan, simulate

from conftest import PROBLEMS
from test_simulation import final_state, hold_plan, kinetic_energy, sinusoid_plan

TIGHT = SimulationSettings(rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def stationary():
    return load_problem(PROBLEMS / "stationary.py")


@pytest.fixture(scope="module")
def ur5_pair():
    return load_problem(PROBLEMS / "ur5_pair.py")


def _errors(sim, ref) -> dict:
    nb = sim.base_twist.shape[1]
    ang = slice(2, 3) if nb == 3 else slice(3, 6)
    return dict(q=float(np.abs(sim.q - ref.q).max()), v=float(np.abs(sim.v - ref.v).max()),
                w_base=float(np.abs(sim.base_twist[:, ang] - ref.base_twist[:, ang]).max()),
                momentum=float(np.abs(sim.momentum - sim.momentum[0]).max()))


def test_compiled_matches_the_reference_on_a_spatial_reactionless_plan(ur5_pair):
    """Dual UR5, a reactionless motion under PD (13): the compiled plant agrees with dopri5 at
    rtol 1e-10 to the default dopri5's own accuracy class (base rate to 1e-10 rad/s), keeps the
    momentum, and its error falls when the tolerance is tightened."""
    plan = null_space_joint_plan(ur5_pair, 3.0, 31, scale=0.05, seed=1, method="reactionless-joint")
    ref = simulate(ur5_pair, plan, SimulationSettings(rtol=1e-9, atol=1e-11))
    fast = {r: simulate(ur5_pair, plan, SimulationSettings(integrator="cvodes", rtol=r, atol=r * 1e-2))
            for r in (1e-6, 1e-8)}
    err = {r: _errors(s, ref) for r, s in fast.items()}
    print(f"\ndual UR5, 3 s reactionless: max |w_b| {np.abs(ref.base_twist[:, 3:]).max():.1e} rad/s; compiled "
          f"errors {err}; steps {[s.stats['n_steps'] for s in fast.values()]} vs dopri5 {ref.stats['n_steps']}")
    assert all(s.success for s in fast.values())
    assert fast[1e-6].stats["integrator"] == "cvodes (bdf)"
    assert np.abs(ref.base_twist[:, 3:]).max() > 1e-7  # the base does move a little
    assert err[1e-6]["w_base"] < 1e-10 and err[1e-6]["v"] < 1e-6 and err[1e-6]["momentum"] < 1e-7
    assert err[1e-8]["v"] < 0.2 * err[1e-6]["v"] and err[1e-8]["w_base"] < 0.2 * err[1e-6]["w_base"]
    assert np.allclose(np.linalg.norm(fast[1e-6].q[:, 3:7], axis=1), 1.0, atol=1e-12)


def test_compiled_free_flyer_conserves_momentum_and_energy(urdf_robot):
    """Zero torque, a free drift that turns the base by tens of degrees: momentum and kinetic energy
    stay, the quaternion stays unit, and the result matches the reference."""
    robot = urdf_robot
    names = robot.task_names
    problem = Problem(robot=robot, target=Target(center=(5.0, 0.0, 0.0), radius=0.5, spin=(0.0, 0.0, 0.0),
                                                 grapple_points=((5.0, 0.5, 0.0), (5.0, -0.5, 0.0))),
                      phi0=tuple(np.random.default_rng(0).uniform(-1.5, 1.5, robot.n_phi)), T=3.0,
                      independent=tuple(n for n in names if not n.startswith("wE1")))
    plan = hold_plan(problem, 3.0, v0=np.random.default_rng(4).normal(scale=0.3, size=robot.nv))
    zero = dict(kp=0.0, kd=0.0)
    sim = simulate(problem, plan, SimulationSettings(integrator="cvodes", rtol=1e-8, atol=1e-10, **zero))
    ref = simulate(problem, plan, SimulationSettings(rtol=1e-10, atol=1e-12, **zero))
    assert sim.success, sim.message
    h = sim.momentum
    E = np.array([kinetic_energy(robot.model, q, v) for q, v in zip(sim.q, sim.v)])
    turned = compute_metrics(problem, plan, sim, 0.0)["base_attitude_drift"]
    print(f"\ncompiled free flyer, 3 s: momentum drift {np.max(np.abs(h - h[0])):.1e}, energy drift "
          f"{np.max(np.abs(E - E[0])) / E[0]:.1e}, base turned {np.degrees(turned):.1f} deg, "
          f"|Δ final state| {np.abs(final_state(sim) - final_state(ref)).max():.1e}")
    assert turned > 0.05
    assert np.max(np.abs(h - h[0])) < 1e-7 * np.max(np.abs(h[0]))
    assert np.max(np.abs(E - E[0])) < 1e-7 * E[0]
    assert np.allclose(np.linalg.norm(sim.q[:, 3:7], axis=1), 1.0, atol=1e-12)
    assert np.abs(final_state(sim) - final_state(ref)).max() < 1e-6


def test_compiled_planar_pd_motion_matches_the_reference(stationary):
    """Planar paper model, a fast non-reactionless motion (the base turns): the compiled plant
    agrees with the reference and conserves momentum to the tolerance."""
    plan = sinusoid_plan(stationary, 20.0, 201)
    ref = simulate(stationary, plan, TIGHT)
    sim = simulate(stationary, plan, SimulationSettings(integrator="cvodes"))
    old = _errors(simulate(stationary, plan, SimulationSettings()), ref)  # dopri5 at the same tolerances
    err = _errors(sim, ref)
    print(f"\nplanar sinusoid, 20 s: compiled errors {err}, {sim.stats['n_steps']} steps; dopri5 {old}")
    assert sim.success and sim.base_pose.shape == ref.base_pose.shape
    assert sim.stats["integrator"] == "cvodes (adams)"
    assert np.abs(ref.base_twist[:, 2]).max() > 1e-2
    for key in ("q", "v", "momentum"):
        assert err[key] < 2 * old[key]
    assert np.array_equal(sim.t, ref.t)


@pytest.mark.parametrize("mode", ["zoh", "linear"])
def test_compiled_feedforward_matches_the_reference(stationary, mode):
    """A plan's tau_ff on irregular sample times, held or linear, with kp = kd = 0."""
    base = hold_plan(stationary, 3.0, K=8)
    t = np.array([0.0, 0.37, 0.81, 1.3, 1.77, 2.2, 2.61, 3.0])
    ff = np.random.default_rng(6).normal(scale=2.0, size=(len(t), stationary.robot.n_phi))
    plan = dataclasses.replace(base, t=t, tau_ff=ff)
    s0 = dict(kp=0.0, kd=0.0, dt=0.25, feedforward=mode)
    a = simulate(stationary, plan, SimulationSettings(integrator="cvodes", rtol=1e-9, atol=1e-11, **s0))
    b = simulate(stationary, plan, SimulationSettings(rtol=1e-11, atol=1e-13, **s0))
    assert np.max(np.abs(final_state(a) - final_state(b))) < 1e-6
    assert np.allclose(a.tau, b.tau)


def test_integrator_names():
    SimulationSettings(integrator="cvodes").validate()
    with pytest.raises(InputError, match="cvodes"):
        SimulationSettings(integrator="euler").validate()
