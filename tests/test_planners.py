"""The paper's heuristic planners (sections III-B to IV-C), tested on their kinematic plans.

Each paper claim is its own test, named after its section. The checks use quantities computed
independently of the planners' internals: EE poses and velocities from numeric Pinocchio at the
planned (q, v), the momentum from the centroidal map, and the distance of arm 1's link segments
from the target's centre. The PD simulation of the plans is tested elsewhere.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, singularity_measure
from rlocp import InputError, load_problem
from rlocp.planners import (JointStage, StrategyAPlanner, StrategyASettings, StrategyBPlanner, StrategyBSettings,
                            StrategyCPlanner, StrategyCSettings, TaskLevelPlanner, TaskLevelSettings, TaskStage,
                            Waypoint)
from rlocp.planners.lie_integrator import integrate_plan
from rlocp.planners.segment import Segment, SegmentSpec
from rlocp.planners import QuinticProfile
from rlocp.registry import get_method
from rlocp.results import STATUS_MISSED, STATUS_SINGULAR, STATUS_SUCCESS

from conftest import PROBLEMS

#: Table III, stage 2 at t = 40 s: φ2, φ3 (printed "φ4"), φ4, φ5, φ6 in rad.
TABLE_III_PHI_40 = np.array([-0.5331, -1.7383, -2.7462, 1.7248, 0.6594])
#: Table III, stage 3 at t = 80 s: EE1 and EE2 positions in m.
TABLE_III_EE_80 = np.array([[1.5761, 1.9794], [1.4942, -0.0035]])


@pytest.fixture(scope="module")
def problems():
    return {name: load_problem(PROBLEMS / f"{name}.py")
            for name in ("stationary", "spinning", "intermediate", "hybrid")}


@pytest.fixture(scope="module")
def plans(problems):
    """Each shipped problem's configured planners, run once (about 6 s in all)."""
    out = {}
    for name, p in problems.items():
        for s in p.methods:
            out[(name, s.method)] = get_method(s.method)(s).run(p)
    return out


# --- helpers computed independently of the planners -----------------------------------------
def ee_state(problem, q, v):
    """EE positions (n_arms, 2) in m and task velocities (n_arms, 3) from numeric Pinocchio."""
    nm = NumericModel(problem.robot)
    P, _ = nm.ee_poses(q)
    return P[:, :2], nm.ee_task_velocities(q, v).reshape(problem.robot.n_arms, 3)


def sample(plan, t):
    """Index of the sample at time t (s); the grids contain every stage boundary."""
    k = int(np.argmin(np.abs(plan.t - t)))
    assert abs(plan.t[k] - t) < 1e-9, (t, plan.t[k])
    return k


def _segment_distance(c, a, b):
    ab = b - a
    s = np.clip(np.dot(c - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(a + s * ab - c))


def arm_clearance(problem, plan, arm=0):
    """Distance from the target's disc (m, negative inside) of arm ``arm``'s links, per sample."""
    nm = NumericModel(problem.robot)
    c = np.asarray(problem.target.center)
    frames = problem.robot.arms[arm].link_frames
    out = []
    for q in plan.q:
        P = nm.frame_positions(q, frames)[:, :2]
        out.append(min(_segment_distance(c, P[i], P[i + 1]) for i in range(len(P) - 1)))
    return np.array(out) - problem.target.radius


def assert_reactionless_plan(problem, plan):
    """Zero momentum at every sample (v's base part from conservation), zero base rotation."""
    nm = NumericModel(problem.robot)
    for k in range(0, len(plan.t), 50):
        h = nm.momentum(plan.q[k], plan.v[k])
        assert np.abs(h).max() < 1e-9, (plan.t[k], h)
        np.testing.assert_allclose(plan.v[k], nm.base_velocity(plan.q[k], plan.v[k, 3:]), atol=1e-12)
        np.testing.assert_allclose(nm.ee_task_velocities(plan.q[k], plan.v[k]), plan.task_velocities[k],
                                   atol=1e-9)
    assert np.abs(plan.v[:, 2]).max() < 1e-10  # base angular velocity, rad/s
    theta = [np.arctan2(q[3], q[2]) for q in plan.q]
    assert np.abs(theta).max() < 1e-10


def assert_captures(problem, plan, pos_tol=1e-6, vel_tol=1e-6):
    """The planned EEs are at the moving grapple points at T with their velocities."""
    assert plan.success and plan.status == STATUS_SUCCESS, plan.message
    assert plan.failure_time is None
    assert plan.t[-1] == pytest.approx(problem.T)
    P, V = ee_state(problem, plan.q[-1], plan.v[-1])
    goal_p = problem.target.grapple_positions(problem.T)
    goal_v = problem.target.grapple_velocities(problem.T)
    assert np.abs(P - goal_p).max() < pos_tol, P - goal_p
    assert np.abs(V[:, :2] - goal_v).max() < vel_tol, V[:, :2] - goal_v
    return P, V


# --- the velocity profile (12) ---------------------------------------------------------------
def test_profile_12_with_3b_reaches_end_point_and_velocity():
    """model-notes: (12) needs 3b·τ²; integrated, it reaches x_F with ẋ_F and zero end accelerations."""
    prof = QuinticProfile(t0=10.0, duration=40.0, x_start=[0.3, -1.0], x_end=[1.4, 2.0],
                          v_start=[0.01, 0.0], v_end=[-0.008, 0.02])
    t = np.linspace(10.0, 50.0, 4001)
    vel = np.array([prof.velocity(tk) for tk in t])
    x_num = prof.x_start + np.trapezoid(vel, t, axis=0)
    np.testing.assert_allclose(x_num, prof.x_end, atol=1e-6)
    np.testing.assert_allclose(prof.position(50.0), prof.x_end, atol=1e-14)
    np.testing.assert_allclose(prof.velocity(10.0), prof.v_start, atol=1e-15)
    np.testing.assert_allclose(prof.velocity(50.0), prof.v_end, atol=1e-14)
    np.testing.assert_allclose(prof.acceleration(10.0), 0.0, atol=1e-15)
    np.testing.assert_allclose(prof.acceleration(50.0), 0.0, atol=1e-14)
    # as printed (b·τ² instead of 3b·τ²), the coordinate misses x_F
    a, b, c, d = prof.coefficients
    tau = (t - 10.0) / 40.0
    printed = a + np.outer(tau**2, b) + 4 * np.outer(tau**3, c) + 5 * np.outer(tau**4, d)
    assert np.abs(prof.x_start + np.trapezoid(printed, t, axis=0) - prof.x_end).max() > 0.1


# --- the integrator ---------------------------------------------------------------------------
def test_cf4_integrator_converges_at_fourth_order_on_the_base_manifold(problems):
    """A non-reactionless joint-rate law rotates the base; halving the step divides the error by 16."""
    p = problems["stationary"]
    nm = NumericModel(p.robot)

    class Wave(Segment):
        def joint_rates(self, t, terms):
            dphi = np.array([0.3, -0.2, 0.4, 0.1, 0.5, -0.3]) * np.cos(0.5 * t)
            return dphi, terms["Jg"] @ dphi, 1.0, 1.0, 0.0

    spec = [SegmentSpec(10.0, lambda t0, q0, xh0, v0: Wave(nm, t0, 10.0, "wave"), "wave")]
    ref = integrate_plan(p, "wave", spec, step=0.02, sample_dt=1.0, threshold=0.0)
    assert abs(np.arctan2(ref.q[-1][3], ref.q[-1][2])) > 0.1  # the base did rotate
    errs = [np.linalg.norm(pin.difference(p.robot.model, integrate_plan(p, "wave", spec, h, 1.0, 0.0).q[-1],
                                          ref.q[-1])) for h in (1.0, 0.5, 0.25)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    print("CF4 errors", errs, "ratios", ratios)
    assert np.all((ratios > 12) & (ratios < 20)), ratios
    # momentum stays zero along the integrated path
    assert np.abs(nm.momentum(ref.q[-1], ref.v[-1])).max() < 1e-10


def test_inaccurate_integration_is_reported_as_missed_not_success(problems):
    """A 20 s step leaves the IV-A plan ~3 mm from its targets: the result says so."""
    p = problems["spinning"]
    plan = StrategyAPlanner(StrategyASettings(step=20.0, sample_dt=20.0)).run(p)
    assert not plan.success and plan.status == STATUS_MISSED
    assert "inaccurate integration" in plan.message and "\n" not in plan.message
    assert plan.stats.segment_end_errors[0] > 1e-3
    assert plan.t[-1] == pytest.approx(p.T)


# --- III-B ----------------------------------------------------------------------------------------
def test_III_B_stationary_task_level_reaches_grapple_points_with_zero_velocity(problems, plans):
    p, plan = problems["stationary"], plans[("stationary", "task-level")]
    P, V = assert_captures(p, plan, pos_tol=1e-6, vel_tol=1e-9)
    np.testing.assert_allclose(V, 0.0, atol=1e-9)  # zero final velocity, ω included
    assert plan.t[0] == 0.0 and np.allclose(np.diff(plan.t), 0.1)  # uniform 0.1 s grid
    # Table II: φE2 = 1.0472 rad at t = 0 and at T
    _, R = NumericModel(p.robot).ee_poses(plan.q[-1])
    assert np.arctan2(R[1][1, 0], R[1][0, 0]) == pytest.approx(1.0472, abs=1e-4)
    assert plan.singularity_index.min() > 1.0
    assert_reactionless_plan(p, plan)
    print(f"III-B: planned EE error {np.abs(P - p.target.grapple_positions(p.T)).max():.2e} m, "
          f"min S {plan.singularity_index.min():.3g}")


# --- III-C ----------------------------------------------------------------------------------------
def test_III_C_spinning_task_level_fails_singular_near_62_1_s(problems, plans):
    """The paper: the task-level plan fails at t = 62.1 s where H̃bh^d becomes singular.

    S² falls about linearly to zero (S·dS/dt stays finite while ẋ^d grows like 1/S), reaching
    S = 0 at t_s = 62.105 s in this model. With the default threshold, S/S(H̃bh) = 0.01 (S ≈ 1.07),
    the plan stops S²/(d(S²)/dt ≈ 54 s⁻¹) ≈ 0.02 s earlier. The paper rounds to 0.1 s, so both
    must be within 0.05 s of 62.1 s.
    """
    p, plan = problems["spinning"], plans[("spinning", "task-level")]
    assert not plan.success and plan.status == STATUS_SINGULAR
    tf = plan.failure_time
    print(f"III-C: task-level plan singular at t = {tf:.3f} s (paper 62.1 s); {plan.message}")
    assert abs(tf - 62.1) < 0.05
    assert plan.t[-1] == pytest.approx(tf) and np.all(np.diff(plan.t) > 0)
    assert f"{tf:.2f}" in plan.message and "\n" not in plan.message
    thr = p.settings_for("task-level").singularity_threshold
    terms = NumericModel(p.robot, p.independent).terms(plan.q[-1])
    S_end = float(terms["S"])
    assert S_end / np.linalg.norm(terms["H_bh_tilde"]) == pytest.approx(thr, rel=0.01)  # stopped at the threshold
    assert plan.singularity_index[-1] == pytest.approx(S_end)
    assert 0.5 < S_end < 2.0 and plan.singularity_index[0] > 50
    assert np.all(np.isfinite(plan.q)) and np.all(np.isfinite(plan.v))
    # S does go to zero there: with a tiny threshold the plan stops just after, at t_s
    fine = TaskLevelPlanner(dataclasses.replace(p.settings_for("task-level"), singularity_threshold=1e-5)).run(p)
    print(f"III-C: S reaches {fine.singularity_index[-1]:.1e} at t = {fine.failure_time:.3f} s")
    assert fine.singularity_index[-1] < 2e-3
    assert fine.status == STATUS_SINGULAR and 0 < fine.failure_time - tf < 0.05
    assert abs(fine.failure_time - 62.1) < 0.05
    # the planned rates blow up as S → 0 (the joint torque rise of Fig. 7)
    assert np.abs(fine.v[-1, 3:]).max() > 10 * np.abs(plan.v[plan.t < 55, 3:]).max()


# --- IV-A -----------------------------------------------------------------------------------------
def test_IV_A_strategy_a_reaches_moving_grapple_points_but_arm1_crosses_the_object(problems, plans):
    p, plan = problems["spinning"], plans[("spinning", "strategy-a")]
    P, V = assert_captures(p, plan, pos_tol=1e-3, vel_tol=1e-3)
    np.testing.assert_allclose(V[:, :2], [[-0.01, 0.0], [0.01, 0.0]], atol=1e-3)
    assert_reactionless_plan(p, plan)
    clear = arm_clearance(p, plan, arm=0)
    print(f"IV-A: EE error {np.abs(P - p.target.grapple_positions(p.T)).max():.2e} m; arm 1 min clearance "
          f"{clear.min():+.4f} m at t = {plan.t[clear.argmin()]:.1f} s")
    assert clear.min() < 0.0  # Fig. 11: arm 1 passes through the object
    assert plan.singularity_index.min() > 1.0


# --- IV-B -----------------------------------------------------------------------------------------
def test_IV_B_strategy_b_through_intermediate_points_reaches_and_avoids_the_object(problems, plans):
    p, plan = problems["intermediate"], plans[("intermediate", "strategy-b")]
    P, V = assert_captures(p, plan, pos_tol=1e-3, vel_tol=1e-3)
    np.testing.assert_allclose(V[:, :2], [[-0.01, 0.0], [0.01, 0.0]], atol=1e-3)
    wp = p.settings_for("strategy-b").waypoints[0]
    Pw, Vw = ee_state(p, plan.q[sample(plan, wp.time)], plan.v[sample(plan, wp.time)])
    np.testing.assert_allclose(Pw, [[1.2, 1.8], [1.5, -0.3]], atol=1e-6)
    np.testing.assert_allclose(Vw[:, :2], [[-0.008, 0.0], [0.008, 0.0]], atol=1e-9)
    assert_reactionless_plan(p, plan)
    clear = arm_clearance(p, plan, arm=0)
    print(f"IV-B: arm 1 min clearance {clear[plan.t < p.T - 1].min():+.4f} m before the capture")
    assert clear.min() > -1e-6  # zero only at the capture, where EE1 touches the grapple point
    assert clear[plan.t < p.T - 1].min() > 0.0


# --- IV-C -----------------------------------------------------------------------------------------
def test_IV_C_strategy_c_reproduces_table_III(problems, plans):
    """Table III to the precision of the reconstructed model (model-notes): achieved 2.5e-4 rad at
    40 s and 3.8e-4 m at 80 s. The tolerances, 1e-3 rad and 1e-3 m, are 20× the tables' rounding
    (5e-5) and far below the 0.12 rad that stage 1 misses by with zero end velocities."""
    p, plan = problems["hybrid"], plans[("hybrid", "strategy-c")]
    nm = NumericModel(p.robot)
    k40, k80 = sample(plan, 40.0), sample(plan, 80.0)
    phi40 = plan.q[k40, p.robot.nqb:]
    err_phi = np.abs(np.angle(np.exp(1j * (phi40[1:] - TABLE_III_PHI_40))))
    P80, _ = nm.ee_poses(plan.q[k80])
    err_ee = np.abs(P80[:, :2] - TABLE_III_EE_80)
    print(f"IV-C: Table III error: φ2..φ6 at 40 s {err_phi.max():.2e} rad, EE at 80 s {err_ee.max():.2e} m")
    assert err_phi.max() < 1e-3 and err_ee.max() < 1e-3
    # stage 1 ends at Table III's points; stage 2 only moves φ2 (to +0.5331) and the dependent φ1
    P40, _ = nm.ee_poses(plan.q[k40])
    np.testing.assert_allclose(P40[:, :2], [[1.4, 1.4], [1.5, 0.0]], atol=1e-6)
    phi80 = plan.q[k80, p.robot.nqb:]
    assert phi80[1] == pytest.approx(0.5331, abs=1e-9)
    np.testing.assert_allclose(phi80[2:], phi40[2:], atol=1e-9)
    assert abs(phi80[0] - phi40[0]) > 0.01
    # in stage 2, S is that of H̃bm^d = the φ1 column of H̃bm (Fig. 22)
    k60 = sample(plan, 60.0)
    Hd = nm.terms(plan.q[k60])["H_bm_tilde"][:, [0]]
    assert plan.singularity_index[k60] == pytest.approx(float(singularity_measure(Hd, NumpyOps)))
    assert_captures(p, plan, pos_tol=1e-3, vel_tol=1e-3)
    assert_reactionless_plan(p, plan)
    assert arm_clearance(p, plan, arm=0).min() > -1e-6


def test_IV_C_stage_1_with_zero_end_velocities_misses_table_III(problems):
    """model-notes: with zero stage-1 end velocities the 40 s joint angles miss Table III by ~0.12 rad."""
    p = problems["hybrid"]
    s = p.settings_for("strategy-c")
    stages = (dataclasses.replace(s.stages[0], end_velocities=((0.0, 0.0), (0.0, 0.0))),) + s.stages[1:]
    plan = StrategyCPlanner(dataclasses.replace(s, stages=stages, step=0.5, sample_dt=0.5)).run(p)
    phi40 = plan.q[sample(plan, 40.0), p.robot.nqb:]
    err = np.abs(np.angle(np.exp(1j * (phi40[1:] - TABLE_III_PHI_40)))).max()
    print(f"IV-C with zero stage-1 end velocities: {err:.3f} rad from Table III")
    assert 0.08 < err < 0.2


# --- contract -------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, planner, settings", [
    ("task-level", TaskLevelPlanner, TaskLevelSettings), ("strategy-a", StrategyAPlanner, StrategyASettings),
    ("strategy-b", StrategyBPlanner, StrategyBSettings), ("strategy-c", StrategyCPlanner, StrategyCSettings)])
def test_registry_and_settings_contract(name, planner, settings):
    assert get_method(name) is planner and planner.name == name
    assert planner.settings_class is settings and settings.method == name
    s = settings()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.step = 1.0
    assert planner.default_settings(None) == s


def test_unconfigured_methods_run_with_defaults_from_the_problem(problems):
    """strategy-c on the stationary problem, which configures only task-level: one task stage to T."""
    p = problems["stationary"]
    assert p.settings_for("strategy-c") is None
    plan = StrategyCPlanner(None).run(p)
    assert_captures(p, plan, pos_tol=1e-6, vel_tol=1e-9)


# --- bad input ------------------------------------------------------------------------------------
def _one_line_error(excinfo, *needles):
    msg = str(excinfo.value)
    assert "\n" not in msg
    for n in needles:
        assert n.lower() in msg.lower(), msg


def test_bad_input_start_pose_singular_for_the_partition(problems, plans):
    """Start at the III-C pose where S has fallen to 1e-3: the task-level partition is singular there."""
    p = problems["spinning"]
    s = dataclasses.replace(p.settings_for("task-level"), singularity_threshold=1e-5)
    q_sing = TaskLevelPlanner(s).run(p).q[-1]
    bad = dataclasses.replace(p, phi0=tuple(q_sing[p.robot.nqb:]), methods=(TaskLevelSettings(),))
    assert float(NumericModel(bad.robot, bad.independent).terms(bad.q0)["S"]) < 0.01
    with pytest.raises(InputError) as e:
        bad.validate()  # the problem's own start check, before any method's settings
    _one_line_error(e, "start pose", "singular", "partition", "wE1")
    with pytest.raises(InputError) as e:
        TaskLevelPlanner(None).run(bad)
    _one_line_error(e, "singular", "task-level")


@pytest.mark.parametrize("settings, needles", [
    (StrategyBSettings(waypoints=(Waypoint(time=60.0, positions=((4.0, 1.8), (1.5, -0.3))),)),
     ("waypoints[0].positions", "reach")),
    (StrategyCSettings(stages=(TaskStage(end_time=40.0, end_positions=((1.4, 1.4), (0.5, -3.8))),
                               TaskStage(end_time=120.0))), ("stages[0].end_positions", "reach")),
    (TaskLevelSettings(end_positions=((3.4, 0.5), (2.0, 0.5))), ("end_positions", "reach")),
])
def test_bad_input_point_out_of_reach(problems, settings, needles):
    with pytest.raises(InputError) as e:
        settings.validate(problems["spinning"])
    _one_line_error(e, *needles)


_HOLD = JointStage(end_time=80.0, dependent=("phi1",), targets=(("phi2", 0.5),))


@pytest.mark.parametrize("settings, needles", [
    (StrategyCSettings(stages=(TaskStage(end_time=0.0), TaskStage(end_time=120.0))), ("stages[0].end_time",)),
    (StrategyCSettings(stages=(TaskStage(end_time=-5.0), TaskStage(end_time=120.0))), ("stages[0].end_time",)),
    (StrategyCSettings(stages=(TaskStage(end_time=90.0), _HOLD, TaskStage(end_time=120.0))),
     ("stages[1].end_time", "greater")),
    (StrategyCSettings(stages=(TaskStage(end_time=40.0), _HOLD, TaskStage(end_time=100.0))), ("end at T",)),
    (StrategyBSettings(waypoints=(Waypoint(time=70.0, positions=((1.2, 1.8), (1.5, -0.3))),
                                  Waypoint(time=50.0, positions=((1.4, 1.4), (1.5, 0.0))))),
     ("waypoints[1].time", "greater")),
    (StrategyBSettings(waypoints=(Waypoint(time=120.0, positions=((1.2, 1.8), (1.5, -0.3))),)),
     ("waypoints[0].time", "less than T")),
])
def test_bad_input_stage_times(problems, settings, needles):
    with pytest.raises(InputError) as e:
        settings.validate(problems["spinning"])
    _one_line_error(e, *needles)


@pytest.mark.parametrize("settings, needles", [
    (TaskLevelSettings(independent=("vE1x", "vE1y", "vE2x", "vE9y", "wE2")), ("independent", "vE9y")),
    (StrategyASettings(independent=("vE1x", "speed")), ("independent", "speed")),
    (StrategyCSettings(stages=(TaskStage(end_time=40.0, independent=("vE1x", "vE1q")), TaskStage(end_time=120.0))),
     ("stages[0].independent", "vE1q")),
    (TaskLevelSettings(independent=("vE1x", "vE1y", "vE2x", "vE2y")), ("exactly 1 dependent",)),
    (StrategyCSettings(stages=(TaskStage(end_time=40.0), JointStage(end_time=80.0, dependent=("phi9",)),
                               TaskStage(end_time=120.0))), ("stages[1].dependent", "phi9")),
    (StrategyCSettings(stages=(TaskStage(end_time=40.0),
                               JointStage(end_time=80.0, dependent=("phi1",), targets=(("phi1", 0.3),)),
                               TaskStage(end_time=120.0))), ("targets", "dependent")),
    (TaskLevelSettings(singularity_threshold=-1.0), ("singularity_threshold",)),
    (StrategyCSettings(singularity_threshold=1.5), ("strategy-c.singularity_threshold", "normalized")),
    (StrategyASettings(step=0.0), ("strategy-a.step",)),
])
def test_bad_input_names_and_fields(problems, settings, needles):
    with pytest.raises(InputError) as e:
        settings.validate(problems["spinning"])
    _one_line_error(e, *needles)


def test_bad_input_unknown_method_name():
    with pytest.raises(InputError) as e:
        get_method("strategy-z")
    _one_line_error(e, "strategy-z", "task-level")
