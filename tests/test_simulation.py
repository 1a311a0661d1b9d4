"""Tests of the forward simulator and its metrics.

The plans are built here from joint motions (no planner): a robot held still, a sinusoidal joint
motion (not reactionless: the base turns), and a reactionless motion φ̇ ∈ null(H̃bm) integrated
with RK4. Every check compares against physics (momentum and energy conservation), against an
independent computation (brute-force distances, NumericModel) or against the integrator's order.
Run with ``-s`` to see the measured figures.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pinocchio as pin
import pytest

from rlocp import InputError, PlanResult, Problem, Target, load_problem
from rlocp.dynamics.numeric import NumericModel
from rlocp.simulation import (METRIC_KEYS, STATUS_SIM_FAILED, JointReference, SimulationSettings, compute_metrics,
                              null_space_joint_plan, plan_from_joint_trajectory, simulate)
from rlocp.dynamics.clearance import capsule_clearance
from rlocp.models import Sphere
from rlocp.simulation.integrators import right_jacobian_inverse
from rlocp.simulation.metrics import JOINT_LIMIT_TOLERANCE, STATUS_JOINT_LIMIT, joint_limit_violation

from conftest import PROBLEMS

CONTRACT_KEYS = ("method", "success", "status", "message", "failure_time", "terminal_position_error",
                 "terminal_velocity_error", "max_base_angular_velocity", "base_attitude_drift",
                 "max_linear_momentum_change", "max_angular_momentum_change", "min_singularity_index",
                 "max_joint_torque", "min_target_clearance", "energy", "wall_time", "collision")


# --- plans built without a planner ------------------------------------------------------------
@pytest.fixture(scope="module")
def stationary():
    return load_problem(PROBLEMS / "stationary.py")


def hold_plan(problem, T: float, v0: np.ndarray | None = None, K: int = 11) -> PlanResult:
    """Joints held at phi0 over [0, T]; the initial velocity may be anything (``v0``)."""
    robot = problem.robot
    t = np.linspace(0.0, T, K)
    q = np.tile(problem.q0, (K, 1))
    v = np.zeros((K, robot.nv))
    if v0 is not None:
        v[0] = v0
    return PlanResult(method="hold", success=True, status="success", message="held", t=t, q=q, v=v,
                      task_velocities=np.zeros((K, robot.task_dim * robot.n_arms)), singularity_index=np.ones(K))


def sinusoid_plan(problem, T: float, K: int, amp: float = 0.3, period: float = 4.0, seed: int = 0) -> PlanResult:
    """φ(t) = φ0 + d·amp·sin(2πt/period)·(1 − cos(2πt/T))/2: a smooth motion that is not reactionless."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(-1, 1, size=problem.robot.n_phi)
    t = np.linspace(0.0, T, K)
    w, W = 2 * np.pi / period, 2 * np.pi / T
    env, denv = 0.5 * (1 - np.cos(W * t)), 0.5 * W * np.sin(W * t)
    s, ds = np.sin(w * t), w * np.cos(w * t)
    phi = np.asarray(problem.phi0) + amp * np.outer(env * s, d)
    dphi = amp * np.outer(denv * s + env * ds, d)
    return plan_from_joint_trajectory(problem, t, phi, dphi, method="sinusoid")


def reactionless_plan(problem, T: float, K: int, scale: float = 0.3, seed: int = 1, project: bool = True):
    """φ̇ = P(φ)·d·b(t) with P the projector on null(H̃bm) (or P = I if not ``project``)."""
    return null_space_joint_plan(problem, T, K, scale=scale, seed=seed, project=project)


def kinetic_energy(model, q, v) -> float:
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return 0.5 * float(v @ M @ v)


def final_state(sim) -> np.ndarray:
    return np.concatenate([sim.q[-1], sim.v[-1]])


# --- the simulated clearance (the distances themselves: tests/test_clearance.py) ----------------
def _tip_into_disc_problem(stationary, depth: float, tip_length: float, grasping: bool = True,
                           position_tolerance: float = 1e-3):
    """Arm 1 of the paper robot at its start, its last link pointing at the centre of a disc of
    radius 0.3 m with the EE ``depth`` m inside; arm 1's grapple point on its EE (grasping) or 0.5 m
    away from it, arm 2's on its EE."""
    robot = stationary.robot
    arms = (dataclasses.replace(robot.arms[0], tip_length=tip_length), robot.arms[1])
    robot = dataclasses.replace(robot, arms=arms)
    nm = NumericModel(robot)
    A, E = nm.frame_positions(stationary.q0, robot.arms[0].link_frames)[-2:, :2]
    u = (E - A) / np.linalg.norm(E - A)
    R = 0.3
    centre = E + (R - depth) * u
    ee2 = nm.frame_positions(stationary.q0, [robot.arms[1].ee_frame])[0, :2]
    g1 = E if grasping else E + 0.5 * np.array([-u[1], u[0]])
    target = Target(center=tuple(centre), radius=R, spin=0.0, grapple_points=(tuple(g1), tuple(ee2)))
    return dataclasses.replace(stationary, robot=robot, target=target, T=1.0,
                               tolerances=dataclasses.replace(stationary.tolerances, position=position_tolerance))


@pytest.mark.parametrize("depth,tip_length,grasping,tolerance,expected", [
    (0.05, 0.1, True, 1e-3, 0.05),   # capture contact, 0.05 m deep: the grasping end is exempt
    (0.15, 0.1, True, 1e-3, -0.05),  # deeper than the grasping end: a collision
    (0.05, 0.02, True, 1e-3, -0.03),  # Arm.tip_length sets the exemption ...
    (0.05, 0.1, True, 0.2, 0.05),    # ... and problem.tolerances do not
    (0.05, 0.1, False, 1e-3, -0.05),  # the EE is not at its grapple point: the whole link counts
])
def test_simulated_clearance_exempts_the_grasping_end_by_tip_length(stationary, depth, tip_length, grasping,
                                                                    tolerance, expected):
    problem = _tip_into_disc_problem(stationary, depth, tip_length, grasping, tolerance)
    sim = simulate(problem, hold_plan(problem, 1.0))
    assert sim.success
    np.testing.assert_allclose(sim.target_clearance_per_arm[:, 0], expected, atol=1e-12)
    m = compute_metrics(problem, hold_plan(problem, 1.0), sim, 0.0)
    assert m["collision"] is (expected < 0)


def test_simulated_clearance_of_ur5_capsules(urdf_robot):
    """Dual UR5 held still, capsules of radius 0.05 m: a sphere 0.4 m from the middle of arm 1's
    upper arm, square to it, has clearance 0.4 − R − 0.05 exactly, in the simulator and the metric."""
    robot = urdf_robot
    phi0 = np.array([0.0, -1.0, 1.5, -1.5, -1.57, 0.0, 0.0, -1.0, -1.5, -1.5, 1.57, 0.0])
    nm = NumericModel(robot)
    P = nm.frame_positions(robot.configuration(phi0), robot.arms[0].link_frames)
    a, b = P[1], P[2]  # shoulder lift → elbow
    d = (b - a) / np.linalg.norm(b - a)
    away = 0.5 * (a + b) - np.mean(P[3:], axis=0)  # from the forearm and wrist to the upper arm
    n = away - (away @ d) * d
    n /= np.linalg.norm(n)
    R = 0.2
    centre = 0.5 * (a + b) + 0.4 * n
    problem = Problem(robot=robot, target=Target(center=tuple(centre), radius=R, spin=(0.0, 0.0, 0.0),
                                                 grapple_points=(tuple(centre + [0, 0, R]), tuple(centre - [0, 0, R]))),
                      phi0=tuple(phi0), T=1.0)
    per_link = capsule_clearance(P[:-1], P[1:], Sphere(R), centre, None, robot.arms[0].link_radius)
    assert int(np.argmin(per_link)) == 1 and np.sort(per_link)[1] > 0.18  # the upper arm is the nearest link
    sim = simulate(problem, hold_plan(problem, 1.0))
    assert robot.arms[0].link_radius == 0.05
    np.testing.assert_allclose(sim.target_clearance_per_arm[:, 0], 0.4 - R - 0.05, atol=1e-12)
    m = compute_metrics(problem, hold_plan(problem, 1.0), sim, 0.0)
    assert m["min_target_clearance_per_arm"][0] == pytest.approx(0.15, abs=1e-12)

# --- conservation laws ------------------------------------------------------------------------------
def test_zero_torque_conserves_momentum_and_energy(stationary):
    """kp = kd = 0: a free drift with non-zero momentum keeps momentum and kinetic energy, to a drift
    that shrinks with the tolerance (so it is the integrator's, not the model's)."""
    robot = stationary.robot
    v0 = np.random.default_rng(3).normal(scale=0.2, size=robot.nv)
    plan = hold_plan(stationary, 20.0, v0=v0)
    drifts = {}
    for rtol in (1e-6, 1e-9):
        sim = simulate(stationary, plan, SimulationSettings(kp=0.0, kd=0.0, rtol=rtol, atol=rtol * 1e-2))
        h = sim.momentum
        scale = np.max(np.abs(h[0]))
        E = [kinetic_energy(robot.model, q, v) for q, v in zip(sim.q, sim.v)]
        drifts[rtol] = (np.max(np.abs(h - h[0])) / scale, np.max(np.abs(np.array(E) - E[0])) / E[0])
        assert np.all(sim.tau == 0)
        assert np.ptp(sim.q[:, robot.nqb:], axis=0).max() > 0.5  # the arms really moved
    print(f"\nzero torque, 20 s: relative momentum / energy drift {drifts}")
    assert drifts[1e-6][0] < 1e-6 and drifts[1e-6][1] < 1e-6
    assert drifts[1e-9][0] < 1e-9 and drifts[1e-9][1] < 1e-9
    assert drifts[1e-9][0] < drifts[1e-6][0] and drifts[1e-9][1] < drifts[1e-6][1]


def test_pd_torques_conserve_momentum(stationary):
    """Internal PD torques of a fast, non-reactionless motion turn the base, but the momentum stays
    at zero up to the integrator's error, which falls with the tolerance."""
    plan = sinusoid_plan(stationary, 20.0, 201)
    assert np.max(np.abs(NumericModel(stationary.robot).momentum(plan.q[0], plan.v[0]))) < 1e-12
    out = {}
    for rtol in (1e-6, 1e-9):
        sim = simulate(stationary, plan, SimulationSettings(rtol=rtol, atol=rtol * 1e-2))
        out[rtol] = compute_metrics(stationary, plan, sim, 0.0)
    m = out[1e-9]
    print(f"\nPD on a sinusoid, 20 s: max |w_b| {m['max_base_angular_velocity']:.2e} rad/s, max |tau| "
          f"{m['max_joint_torque']:.2f} N m; momentum change (linear N s, angular N m s) "
          + ", ".join(f"rtol {r:g}: {o['max_linear_momentum_change']:.1e}, {o['max_angular_momentum_change']:.1e}"
                      for r, o in out.items()))
    assert m["max_joint_torque"] > 1.0 and m["max_base_angular_velocity"] > 1e-2
    assert m["max_linear_momentum_change"] < 1e-7 and m["max_angular_momentum_change"] < 1e-7
    for key in ("max_linear_momentum_change", "max_angular_momentum_change"):
        assert out[1e-6][key] < 1e-3
        assert out[1e-9][key] < 1e-2 * out[1e-6][key]


def test_free_flyer_conserves_momentum_and_energy(urdf_robot):
    """Spatial dual UR5 on a free flyer: the robot is built without gravity, the quaternion stays
    unit, and momentum and kinetic energy are conserved with zero torque."""
    robot = urdf_robot
    assert np.linalg.norm(robot.model.gravity.linear) == 0  # free flight in every layer (issue 9)
    names = robot.task_names
    problem = Problem(robot=robot, target=Target(center=(5.0, 0.0, 0.0), radius=0.5, spin=(0.0, 0.0, 0.0),
                                                 grapple_points=((5.0, 0.5, 0.0), (5.0, -0.5, 0.0))),
                      phi0=tuple(np.random.default_rng(0).uniform(-1.5, 1.5, robot.n_phi)), T=3.0,
                      independent=tuple(n for n in names if not n.startswith("wE1")))
    v0 = np.random.default_rng(4).normal(scale=0.3, size=robot.nv)
    plan = hold_plan(problem, 3.0, v0=v0)
    sim = simulate(problem, plan, SimulationSettings(kp=0.0, kd=0.0, rtol=1e-9, atol=1e-11))
    assert sim.success, sim.message
    h = sim.momentum
    E = np.array([kinetic_energy(robot.model, q, v) for q, v in zip(sim.q, sim.v)])
    print(f"\nfree flyer, 3 s: momentum drift {np.max(np.abs(h - h[0])):.1e}, energy drift "
          f"{np.max(np.abs(E - E[0])) / E[0]:.1e}, base turned {np.degrees(compute_metrics(problem, plan, sim, 0)['base_attitude_drift']):.1f} deg")
    assert np.max(np.abs(h - h[0])) < 1e-8 * np.max(np.abs(h[0]))
    assert np.max(np.abs(E - E[0])) < 1e-8 * E[0]
    assert np.allclose(np.linalg.norm(sim.q[:, 3:7], axis=1), 1.0, atol=1e-12)
    assert sim.base_pose.shape == (len(sim.t), 7) and sim.base_twist.shape == (len(sim.t), 6)
    assert compute_metrics(problem, plan, sim, 0.0)["base_attitude_drift"] > 0.05  # the base really turned


def test_right_jacobian_inverse_of_the_free_flyer_chart():
    """For R = exp([u]×), d/dt exp([u + ε J_r(u)⁻¹ ω]×) equals R·[ω]× (body rate)."""
    rng = np.random.default_rng(5)
    for u in (rng.normal(size=3), 1e-8 * rng.normal(size=3), np.array([2.5, 0.0, 0.5])):
        w = rng.normal(size=3)
        eps = 1e-6
        R0 = pin.exp3(u)
        dR = (pin.exp3(u + eps * right_jacobian_inverse(u) @ w) - pin.exp3(u - eps * right_jacobian_inverse(u) @ w)) / (2 * eps)
        assert np.allclose(R0.T @ dR, pin.skew(w), atol=1e-7)


# --- reactionless tracking (paper III-B: |ω_b| stays tiny under PD (13)) ------------------------------
def test_reactionless_plan_keeps_base_still(stationary):
    """A motion in null(H̃bm) over the paper's 120 s, tracked by PD (13): |ω_b| stays O(1e-6) (the
    paper's Fig. 3), about a hundred times less than the same joint speeds without the projection."""
    T = 120.0
    sims = {}
    for project in (True, False):
        plan = reactionless_plan(stationary, T, 241, project=project)
        sims[project] = compute_metrics(stationary, plan, simulate(stationary, plan), 0.0)
    w_rl, w_free = sims[True]["max_base_angular_velocity"], sims[False]["max_base_angular_velocity"]
    print(f"\nreactionless plan under PD, 120 s: max |w_b| {w_rl:.2e} rad/s, attitude drift "
          f"{sims[True]['base_attitude_drift']:.2e} rad, momentum change {sims[True]['max_linear_momentum_change']:.1e} "
          f"/ {sims[True]['max_angular_momentum_change']:.1e}; without the projection: {w_free:.2e} rad/s")
    assert w_rl < 1e-5
    assert w_free > 50 * w_rl
    assert sims[True]["base_attitude_drift"] < 1e-4
    assert sims[True]["max_tracking_error"] < 1e-3
    assert sims[True]["max_angular_momentum_change"] < 1e-7


# --- integrator order -------------------------------------------------------------------------------
def test_rk4_converges_at_fourth_order(stationary):
    """Halving the RK4 step divides the error by about 16 (steps land on the plan's samples, so the
    quintic reference is a polynomial inside every step)."""
    plan = sinusoid_plan(stationary, 4.0, 21, amp=0.4, period=2.0)  # samples every 0.2 s
    steps = (0.2, 0.1, 0.05, 0.025)
    finals = [final_state(simulate(stationary, plan, SimulationSettings(integrator="rk4", step=h, dt=0.2)))
              for h in steps]
    diffs = [np.max(np.abs(finals[i] - finals[i + 1])) for i in range(len(steps) - 1)]
    orders = [math.log2(diffs[i] / diffs[i + 1]) for i in range(len(diffs) - 1)]
    print(f"\nRK4 differences between successive halvings {['%.2e' % d for d in diffs]}, observed orders "
          f"{['%.2f' % p for p in orders]}")
    assert all(3.6 < p < 4.4 for p in orders)


def test_dopri5_error_scales_with_tolerance(stationary):
    """The adaptive error tracks rtol: each tenfold tightening cuts the error by about 10^0.8 (the
    5(4) pair with per-step control; accept 2 to 50), measured against a tight RK4 run."""
    plan = sinusoid_plan(stationary, 4.0, 81, amp=0.4, period=2.0)
    ref = final_state(simulate(stationary, plan, SimulationSettings(integrator="rk4", step=0.05 / 8, dt=0.05)))
    rtols = (1e-5, 1e-6, 1e-7, 1e-8)
    errs = [np.max(np.abs(final_state(simulate(stationary, plan, SimulationSettings(rtol=r, atol=r * 1e-2))) - ref))
            for r in rtols]
    ratios = [errs[i] / errs[i + 1] for i in range(len(errs) - 1)]
    slope = np.polyfit(np.log10(rtols), np.log10(errs), 1)[0]
    print(f"\ndopri5 errors for rtol {rtols}: {['%.2e' % e for e in errs]}, ratios {['%.1f' % r for r in ratios]}, "
          f"slope {slope:.2f}")
    assert all(2.0 < r < 50.0 for r in ratios)
    assert 0.6 < slope < 1.2


def test_dense_output_samples_agree_with_landing_on_them(stationary):
    """dopri5 steps over the output samples and interpolates; RK4 lands on them: same trajectory."""
    plan = reactionless_plan(stationary, 30.0, 61)
    a = simulate(stationary, plan, SimulationSettings(rtol=1e-9, atol=1e-11, dt=0.02))
    b = simulate(stationary, plan, SimulationSettings(integrator="rk4", step=0.01, dt=0.02))
    assert a.stats["n_steps"] < len(a.t) / 2  # it did step over samples
    assert np.array_equal(a.t, b.t)
    assert np.max(np.abs(a.q - b.q)) < 1e-8 and np.max(np.abs(a.v - b.v)) < 1e-8


def test_zero_order_hold_feedforward(stationary):
    """tau_ff is held between the plan's samples (irregular times, not on the output grid). RK4 and
    dopri5 agree only because both restart at every jump."""
    base = hold_plan(stationary, 3.0, K=8)
    t = np.array([0.0, 0.37, 0.81, 1.3, 1.77, 2.2, 2.61, 3.0])
    ff = np.random.default_rng(6).normal(scale=2.0, size=(len(t), stationary.robot.n_phi))
    plan = dataclasses.replace(base, t=t, tau_ff=ff)
    s0 = dict(kp=0.0, kd=0.0, dt=0.25)
    a = simulate(stationary, plan, SimulationSettings(integrator="rk4", step=0.01, **s0))
    b = simulate(stationary, plan, SimulationSettings(rtol=1e-11, atol=1e-13, **s0))
    assert np.max(np.abs(final_state(a) - final_state(b))) < 1e-8
    k = np.searchsorted(t, a.t, side="right") - 1
    assert np.allclose(a.tau, ff[np.minimum(k, len(t) - 1)])
    assert compute_metrics(stationary, plan, b, 0.0)["max_angular_momentum_change"] < 1e-9


@pytest.mark.parametrize("mode", ["quintic", "hermite"])
def test_joint_reference_reproduces_cubics_on_a_nonuniform_grid(mode):
    """With exact rates both Hermite forms reproduce a cubic (the quintic's accelerations come
    from three-point differences of the rates, exact for a quadratic rate); quintic is C²."""
    t = np.array([0.0, 0.3, 0.35, 1.0, 1.7, 2.0, 2.9])
    c = np.array([[0.2, -1.0], [0.5, 0.3], [-0.4, 0.1], [0.15, -0.05]])  # φ_j(t) = Σ c[i, j] t^i
    phi = lambda x: np.stack([sum(c[i, j] * x ** i for i in range(4)) for j in range(2)], axis=-1)  # noqa: E731
    dphi = lambda x: np.stack([sum(i * c[i, j] * x ** (i - 1) for i in range(1, 4)) for j in range(2)], axis=-1)  # noqa: E731
    ref = JointReference(t, phi(t), dphi(t), mode)
    x = np.linspace(0.0, 2.9, 301)
    got_p, got_v = ref.eval_many(x)
    assert np.max(np.abs(got_p - phi(x))) < 1e-12 and np.max(np.abs(got_v - dphi(x))) < 1e-11
    # not a cubic: C² (quintic) or C¹ (hermite) across the samples, by one-sided differences
    ref = JointReference(t, np.sin(3 * t)[:, None], 3 * np.cos(3 * t)[:, None], mode)
    e = 1e-5
    jumps = []
    for tk in t[1:-1]:
        (_, v_minus), (_, v_plus) = ref(tk - e), ref(tk + e)
        (_, v_0) = ref(tk)
        jumps.append(abs((v_plus - v_0) / e - (v_0 - v_minus) / e)[0])
    assert (max(jumps) < 1e-3) if mode == "quintic" else (max(jumps) > 1e-2)


# --- result and metrics ---------------------------------------------------------------------------------
def test_simulation_result_shapes_and_quantities(stationary):
    robot = stationary.robot
    plan = sinusoid_plan(stationary, 10.0, 51)
    sim = simulate(stationary, plan, SimulationSettings(dt=0.3))
    K = len(sim.t)
    assert sim.success and sim.status == "success"
    assert sim.t[0] == 0.0 and sim.t[-1] == plan.t[-1] and np.allclose(np.diff(sim.t[:-1]), 0.3)
    assert np.array_equal(sim.q[0], plan.q[0]) and np.array_equal(sim.v[0], plan.v[0])
    shapes = dict(q=(K, robot.nq), v=(K, robot.nv), base_pose=(K, 3), base_twist=(K, 3), ee_positions=(K, 2, 2),
                  ee_velocities=(K, 2, 3), tau=(K, 6), momentum=(K, 6), singularity_index=(K,), gjm_index=(K, 2),
                  target_clearance=(K,), target_clearance_per_arm=(K, 2), phi_ref=(K, 6), dphi_ref=(K, 6))
    for name, shape in shapes.items():
        assert getattr(sim, name).shape == shape, name
    nm = NumericModel(robot, stationary.independent)
    for k in (0, K // 2, K - 1):
        q, v = sim.q[k], sim.v[k]
        terms = nm.terms(q)
        assert sim.singularity_index[k] == pytest.approx(float(np.ravel(terms["S"])[0]), rel=1e-10)
        assert sim.gjm_index[k] == pytest.approx(np.ravel(terms["gjm_index"]), rel=1e-10)
        assert sim.momentum[k] == pytest.approx(nm.momentum(q, v), abs=1e-14)
        P, _ = nm.ee_poses(q)
        assert sim.ee_positions[k] == pytest.approx(P[:, :2], abs=1e-14)
        assert sim.ee_velocities[k].ravel() == pytest.approx(nm.ee_task_velocities(q, v), abs=1e-14)
        xb = np.linalg.solve(terms["T"], v[:3])
        assert sim.base_twist[k] == pytest.approx(xb, abs=1e-14)
        R = pin.SE3(pin.utils.rotate("z", np.pi / 2), np.zeros(3))  # the root joint's placement
        assert sim.base_pose[k, :2] == pytest.approx((R.rotation @ np.r_[q[:2], 0])[:2], abs=1e-14)
        assert sim.base_pose[k, 2] == pytest.approx(math.atan2(q[3], q[2]), abs=1e-14)
        assert sim.tau[k] == pytest.approx(49 * (sim.phi_ref[k] - q[4:]) + 16 * (sim.dphi_ref[k] - v[3:]))
    ref = JointReference(plan.t, plan.q[:, 4:], plan.v[:, 3:])
    assert sim.phi_ref[-1] == pytest.approx(plan.q[-1, 4:]) and ref(plan.t[7])[1] == pytest.approx(plan.v[7, 3:])
    arrays = sim.arrays()
    assert set(shapes) <= set(arrays) and "t" in arrays


def test_metrics_keys_and_values(stationary, tmp_path):
    robot = stationary.robot
    plan = sinusoid_plan(stationary, 10.0, 51)
    sim = simulate(stationary, plan)
    m = compute_metrics(stationary, plan, sim, wall_time=1.25)
    assert set(CONTRACT_KEYS) <= set(m) and set(METRIC_KEYS) == set(m)
    json.loads(json.dumps(m, allow_nan=False))  # strict JSON
    np.savez(tmp_path / "sim.npz", **sim.arrays())
    T = stationary.T
    goals = stationary.target.grapple_positions(T)
    assert m["terminal_position_error"] == pytest.approx(np.max(np.linalg.norm(sim.ee_positions[-1] - goals, axis=1)))
    assert m["terminal_velocity_error"] == pytest.approx(np.max(np.linalg.norm(sim.ee_velocities[-1, :, :2], axis=1)))
    assert m["energy"] == pytest.approx(np.trapezoid(np.sum(sim.tau ** 2, axis=1), sim.t))
    assert m["max_joint_torque"] == pytest.approx(np.max(np.abs(sim.tau)))
    assert m["max_base_angular_velocity"] == pytest.approx(np.max(np.abs(sim.base_twist[:, 2])))
    assert m["base_attitude_drift"] == pytest.approx(np.max(np.abs(sim.base_pose[:, 2] - sim.base_pose[0, 2])))
    assert m["max_angular_momentum_change"] == pytest.approx(np.max(np.linalg.norm(sim.momentum[:, 3:] - sim.momentum[0, 3:], axis=1)))
    assert m["min_singularity_index"] == pytest.approx(np.min(sim.singularity_index))
    assert m["min_target_clearance"] == pytest.approx(np.min(sim.target_clearance))
    assert m["collision"] is (m["min_target_clearance"] < 0)
    assert m["max_joint_limit_violation"] == 0.0 and m["joint_limits_ok"] is True  # unbounded joints
    assert m["wall_time"] == 1.25 and m["failure_time"] is None and m["method"] == "sinusoid"
    # the sinusoid ends far from the grapple points: not a success, and the reason says so
    assert m["success"] is False and m["status"] == "missed" and "position error" in m["message"]
    assert m["final_time"] == pytest.approx(10.0) and robot.n_arms == len(m["terminal_position_errors"])


def test_metrics_success_needs_positions_and_velocities(stationary):
    """Success: the simulated EEs end on the grapple points at T with their velocities (III-B, III-C)."""
    plan = reactionless_plan(stationary, 30.0, 151)
    sim = simulate(stationary, plan)
    ends = tuple(map(tuple, sim.ee_positions[-1]))
    still = dataclasses.replace(stationary, T=30.0, target=dataclasses.replace(stationary.target, grapple_points=ends))
    m = compute_metrics(still, plan, sim, 0.0)
    assert m["success"] is True and m["status"] == "success" and m["terminal_position_error"] < 1e-12
    # the same end points on a spinning target: the EEs are at rest but the points move at 0.02 × r
    spinning = dataclasses.replace(still, target=dataclasses.replace(still.target, spin=0.02))
    m = compute_metrics(spinning, plan, sim, 0.0)
    assert m["success"] is False and m["status"] == "missed" and m["terminal_velocity_error"] > 1e-3
    # a plan that failed is never a success, whatever the simulation did
    failed = dataclasses.replace(plan, success=False, status="singular", message="S below 1 at t = 12.5 s",
                                 failure_time=12.5)
    m = compute_metrics(still, failed, sim, 0.0)
    assert m["success"] is False and m["status"] == "singular" and m["failure_time"] == 12.5
    assert m["message"] == "S below 1 at t = 12.5 s"


def test_collision_is_a_capture_but_not_a_success(stationary):
    """The target moved onto arm 1's second link: the clearance is negative and `collision` is set;
    the plan still captures (`captured`), but it is not `collision_free`, so not a `success`, and its
    status is "collision" (IV-A: a path through the object is a result, reported as such)."""
    plan = reactionless_plan(stationary, 30.0, 151)
    sim0 = simulate(stationary, plan)
    ends = tuple(map(tuple, sim0.ee_positions[-1]))
    nm = NumericModel(stationary.robot)
    P = nm.frame_positions(stationary.q0, stationary.robot.arms[0].link_frames)
    centre = tuple(0.5 * (P[1, :2] + P[2, :2]))
    problem = dataclasses.replace(stationary, T=30.0, target=Target(center=centre, radius=0.1, spin=0.0,
                                                                    grapple_points=ends))
    sim = simulate(problem, plan)
    m = compute_metrics(problem, plan, sim, 0.0)
    assert sim.target_clearance[0] == pytest.approx(-0.1, abs=1e-9)
    assert m["collision"] is True and m["min_target_clearance_per_arm"][0] < 0
    assert m["captured"] is True and m["collision_free"] is False
    assert m["success"] is False and m["status"] == "collision" and "collision with the target" in m["message"]


# --- joint limits ------------------------------------------------------------------------------------------
UR5_PHI0 = (0.0, -1.0, 2.9, -1.5, -1.57, 0.0, 0.0, -1.0, -2.0, -1.5, 1.57, 0.0)


def elbow_problem_and_plan(robot, end: float):
    """Dual UR5: arm 1's elbow (limits ±π) driven from 2.9 rad to ``end`` rad over 2 s
    (a cosine ramp), then held to 4 s; every other joint held."""
    problem = Problem(robot=robot, target=Target(center=(5.0, 0.0, 0.0), radius=0.5, spin=(0.0, 0.0, 0.0),
                                                 grapple_points=((5.0, 0.5, 0.0), (5.0, -0.5, 0.0))),
                      phi0=UR5_PHI0, T=4.0)
    t = np.linspace(0.0, 4.0, 81)
    s = np.clip(t / 2.0, 0.0, 1.0)
    phi = np.tile(UR5_PHI0, (t.size, 1))
    dphi = np.zeros_like(phi)
    phi[:, 2] += (end - UR5_PHI0[2]) * 0.5 * (1.0 - np.cos(np.pi * s))
    dphi[:, 2] = (end - UR5_PHI0[2]) * 0.5 * np.pi / 2.0 * np.sin(np.pi * s) * (t < 2.0)
    return problem, plan_from_joint_trajectory(problem, t, phi, dphi, method="elbow")


def captured_where_it_ended(problem, sim):
    """The problem with the grapple points where the simulated EEs ended (a still target), so that
    only the joint limits can fail the capture."""
    ends = tuple(map(tuple, sim.ee_positions[-1]))
    return dataclasses.replace(problem, target=dataclasses.replace(problem.target, grapple_points=ends))


def test_joint_limit_violation_is_the_excess_beyond_the_limits(urdf_robot, stationary):
    lo, hi = urdf_robot.phi_limits
    phi = np.zeros((3, urdf_robot.n_phi))
    phi[1, 2], phi[2, 2], phi[2, 8] = hi[2] + 0.25, lo[2] - 0.5, hi[8] - 0.1
    got = joint_limit_violation(urdf_robot, phi)
    assert got.shape == phi.shape and np.all(got >= 0)
    assert got[1, 2] == pytest.approx(0.25) and got[2, 2] == pytest.approx(0.5)
    assert np.count_nonzero(got) == 2
    # the paper's joints are unbounded: never a violation
    assert np.all(np.isinf(stationary.robot.phi_limits[1]))
    assert np.all(joint_limit_violation(stationary.robot, np.full((1, 6), 1e6)) == 0)


def test_a_joint_driven_past_its_limit_fails_the_capture(urdf_robot):
    """The UR5 elbow driven to 3.3 rad, past its π limit: max_joint_limit_violation is how far the
    simulated angle went past π, joint_limits_ok is false and the capture is a failure with
    status "joint-limit", although the EEs end exactly on the grapple points. Driven to 3.1 rad
    the same motion is a success."""
    out = {}
    for end in (3.1, 3.3):
        problem, plan = elbow_problem_and_plan(urdf_robot, end)
        sim = simulate(problem, plan)
        assert sim.success, sim.message
        problem = captured_where_it_ended(problem, sim)
        out[end] = (sim, compute_metrics(problem, plan, sim, 0.0))
    sim, m = out[3.1]
    assert m["success"] is True and m["status"] == "success"
    assert m["joint_limits_ok"] is True and m["max_joint_limit_violation"] == 0.0
    sim, m = out[3.3]
    peak = float(np.max(sim.q[:, urdf_robot.nqb + 2]))
    print(f"\nUR5 elbow driven to 3.3 rad: simulated peak {peak:.4f} rad, {peak - math.pi:.4f} rad past π; "
          f"message: {m['message']}")
    assert m["max_joint_limit_violation"] == pytest.approx(peak - math.pi, abs=1e-12) and peak - math.pi > 0.1
    assert m["joint_limits_ok"] is False and m["success"] is False and m["status"] == STATUS_JOINT_LIMIT
    assert m["terminal_position_error"] < 1e-12  # only the limit fails it
    assert "arm1_elbow_joint" in m["message"] and "upper limit" in m["message"]
    json.loads(json.dumps(m, allow_nan=False))


def test_joint_limit_tolerance_and_precedence(urdf_robot):
    """An excursion of half the tolerance is within the limits, twice it is not; a failed plan keeps
    its own status and the message adds the limit; a missed capture beyond a limit says both."""
    problem, plan = elbow_problem_and_plan(urdf_robot, 3.1)
    sim = simulate(problem, plan)
    still = captured_where_it_ended(problem, sim)
    j = urdf_robot.nqb + 2
    for excess, ok in ((0.5 * JOINT_LIMIT_TOLERANCE, True), (2.0 * JOINT_LIMIT_TOLERANCE, False)):
        q = sim.q.copy()
        q[10, j] = math.pi + excess
        m = compute_metrics(still, plan, dataclasses.replace(sim, q=q), 0.0)
        assert m["joint_limits_ok"] is ok and m["success"] is ok
        assert m["max_joint_limit_violation"] == pytest.approx(excess, rel=1e-6)
    beyond = dataclasses.replace(sim, q=q)
    failed = dataclasses.replace(plan, success=False, status="singular", message="S below 1 at t = 1 s")
    m = compute_metrics(still, failed, beyond, 0.0)
    assert m["status"] == "singular" and m["message"].startswith("S below 1") and "joint limit" in m["message"]
    m = compute_metrics(problem, plan, beyond, 0.0)  # the original grapple points, 5 m away
    assert m["status"] == STATUS_JOINT_LIMIT and "also missed the grapple points" in m["message"]


def test_joint_limits_in_the_summary_line_and_the_report(urdf_robot):
    from rlocp.report import COLUMNS, render_html, render_markdown  # noqa: PLC0415
    from rlocp.runner import summary_line  # noqa: PLC0415
    problem, plan = elbow_problem_and_plan(urdf_robot, 3.3)
    sim = simulate(problem, plan)
    m = compute_metrics(problem, plan, sim, 0.0)
    assert "JOINT LIMIT" in summary_line(m) and "FAILED" in summary_line(m)
    assert "max_joint_limit_violation" in [k for k, _, _ in COLUMNS]
    results = {"run": {"problem": "elbow"}, "methods": [{"name": "elbow", "metrics": m, "solver": None,
                                                          "figures": []}]}
    html = render_html(results)
    assert "⚠ joint limit" in html and "beyond joint limits (rad)" in html
    assert f"{m['max_joint_limit_violation']:.2e}" in render_markdown(results)

# --- bad input and robustness --------------------------------------------------------------------------
@pytest.mark.parametrize("field,value", [("kp", -1.0), ("kd", float("nan")), ("rtol", 0.0), ("dt", -0.1),
                                         ("step", "0.1"), ("integrator", "euler"), ("interpolation", "spline"),
                                         ("feedforward", "cubic"), ("max_steps", 0)])
def test_settings_validate(field, value, stationary):
    with pytest.raises(InputError, match=field):
        simulate(stationary, hold_plan(stationary, 1.0), SimulationSettings(**{field: value}))


def test_plans_with_bad_shapes_raise(stationary):
    plan = hold_plan(stationary, 1.0)
    with pytest.raises(InputError, match="must be"):
        simulate(stationary, dataclasses.replace(plan, q=plan.q[:, :-1]))
    with pytest.raises(InputError, match="non-decreasing"):
        simulate(stationary, dataclasses.replace(plan, t=plan.t[::-1].copy()))
    with pytest.raises(InputError, match="tau_ff"):
        simulate(stationary, dataclasses.replace(plan, tau_ff=np.zeros((3, 6))))


def test_plan_tails_repeats_and_single_samples(stationary):
    plan = sinusoid_plan(stationary, 4.0, 41)
    q = plan.q.copy()
    q[30:] = np.nan  # a planner that returned garbage after a failure
    sim = simulate(stationary, dataclasses.replace(plan, q=q))
    assert sim.success and sim.t[-1] == pytest.approx(plan.t[29]) and "non-finite" in sim.message
    # a repeated time (a stage boundary) is tolerated
    t = np.insert(plan.t, 20, plan.t[20])
    rep = dataclasses.replace(plan, t=t, q=np.insert(plan.q, 20, plan.q[20], axis=0),
                              v=np.insert(plan.v, 20, plan.v[20], axis=0))
    assert np.max(np.abs(final_state(simulate(stationary, rep)) - final_state(simulate(stationary, plan)))) < 1e-12
    # a plan that failed at t = 0 has one sample: a zero-length simulation, still scored
    one = dataclasses.replace(plan, t=plan.t[:1], q=plan.q[:1], v=plan.v[:1], success=False, status="singular",
                              message="singular at the start", failure_time=0.0)
    sim1 = simulate(stationary, one)
    assert len(sim1.t) == 1 and sim1.success
    m = compute_metrics(stationary, one, sim1, 0.0)
    assert m["success"] is False and m["status"] == "singular" and m["energy"] == 0.0
    json.dumps(m, allow_nan=False)
    # nothing finite at all: a failed simulation, and metrics that still serialize
    nan = dataclasses.replace(one, q=np.full_like(one.q, np.nan))
    simn = simulate(stationary, nan)
    assert not simn.success and simn.status == STATUS_SIM_FAILED
    json.dumps(compute_metrics(stationary, nan, simn, 0.0), allow_nan=False)


def test_blow_up_is_a_failed_result(stationary):
    """An unstable setting (huge gains, fixed step far beyond stability) fails cleanly, no exception."""
    plan = sinusoid_plan(stationary, 10.0, 51)
    sim = simulate(stationary, plan, SimulationSettings(kp=1e9, kd=1e7, integrator="rk4", step=0.5))
    assert not sim.success and sim.status == STATUS_SIM_FAILED and "non-finite" in sim.message
    assert len(sim.t) >= 1 and np.all(np.isfinite(sim.q))
    m = compute_metrics(stationary, plan, sim, 0.0)
    assert m["success"] is False and m["status"] == STATUS_SIM_FAILED


# --- figures ---------------------------------------------------------------------------------------------
def test_figures_are_written(stationary, tmp_path):
    from rlocp.report.figures import FIGURE_FILES, plot_ee_velocities, plot_xy_motion, write_figures
    plan = sinusoid_plan(stationary, 6.0, 31)
    sim = simulate(stationary, plan)
    paths = write_figures(tmp_path / "run", stationary, plan, sim)
    assert [p.name for p in paths] == list(FIGURE_FILES)
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    # several runs in one figure, one of them a failed plan with an empty simulation
    empty = simulate(stationary, dataclasses.replace(plan, t=plan.t[:1], q=np.full_like(plan.q[:1], np.nan),
                                                     v=plan.v[:1], failure_time=0.0))
    runs = [("a", stationary, plan, sim), ("b", stationary, plan, empty)]
    assert plot_xy_motion(runs, tmp_path / "xy.png", arms=(0,)).is_file()
    assert plot_ee_velocities(runs, tmp_path / "v.png").is_file()


@pytest.mark.parametrize("name", ["stationary", "ur5_pair"])
def test_a_failed_plan_is_not_simulated_past_its_failure_time(name):
    """A failed plan whose samples run past its failure time (an OCP's earliest violation) is simulated
    to its first sample at or after that time, and says so; the same plan marked successful runs to its end."""
    problem = load_problem(PROBLEMS / f"{name}.py")
    plan = null_space_joint_plan(problem, 2.0, 21, scale=0.05)
    failed = dataclasses.replace(plan, success=False, status="solver-failed", message="Ipopt failed",
                                 failure_time=0.75)
    full, cut = simulate(problem, plan), simulate(problem, failed)
    assert full.success and full.t[-1] == pytest.approx(plan.t[-1])
    first_after = plan.t[np.searchsorted(plan.t, 0.75)]
    assert cut.success and cut.t[-1] == pytest.approx(first_after) and cut.t[-1] < plan.t[-1]
    assert "stopped at the failed plan's failure time t = 0.75 s" in cut.message, cut.message
    k = len(cut.t)  # up to there the two simulations are the same motion
    assert np.max(np.abs(cut.q[:k - 1] - full.q[:k - 1])) < 1e-9
    m = compute_metrics(problem, failed, cut, 0.0)
    assert m["success"] is False and m["failure_time"] == 0.75
