"""Tests of closed-loop execution (rlocp.closedloop): settings, seeded draws, the estimate model,
computed torque against RNEA, and open- against closed-loop execution on the planar paper model
and the dual UR5.

The executions use a reactionless joint motion (no planner) and a target placed where that
motion ends, so the nominal plan captures it exactly; the estimate errors then move the target
the planner sees. Run with ``-s`` to see the figures.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from rlocp import InputError, Target, load_problem
from rlocp.closedloop import ClosedLoopSettings, EstimateErrors, PlantErrors, execute
from rlocp.closedloop.controller import computed_torque, reference_accelerations
from rlocp.closedloop.errors import draw_errors, predicted_grapple, true_robot
from rlocp.dynamics.numeric import NumericModel
from rlocp.simulation import JointReference, null_space_joint_plan

from conftest import PROBLEMS


def synthetic(name: str, T: float, K: int, scale: float):
    """The problem's robot, a reactionless motion over T, and a still target whose grapple points are
    where the motion puts the end-effectors at T."""
    base = load_problem(PROBLEMS / f"{name}.py")
    plan = null_space_joint_plan(base, T, K, scale=scale, seed=1, method="reactionless-joint")
    dim = 2 if base.robot.planar else 3
    P = NumericModel(base.robot).ee_poses(plan.q[-1])[0][:, :dim]
    c = P.mean(axis=0)
    spin = 0.0 if dim == 2 else (0.0, 0.0, 0.0)
    target = Target(center=tuple(c), radius=float(np.linalg.norm(P[0] - P[1]) / 2), spin=spin,
                    grapple_points=tuple(map(tuple, P)), points_at="capture")
    return dataclasses.replace(base, target=target, T=T, methods=()), plan


@pytest.fixture(scope="module")
def planar():
    return synthetic("stationary", 20.0, 201, 0.3)


@pytest.fixture(scope="module")
def spatial():
    return synthetic("ur5_pair", 10.0, 101, 0.2)


# --- settings and draws --------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    (dict(estimate_errors=EstimateErrors(omega=-0.1)), "estimate_errors.omega"),
    (dict(estimate_errors=EstimateErrors(center=float("nan"))), "estimate_errors.center"),
    (dict(plant_errors=PlantErrors(mass=-0.05)), "plant_errors.mass"),
    (dict(estimate_period=50.0), "longer than T"),
    (dict(replan_budget=0.0), "replan_budget"),
    (dict(controller="lqr"), "controller"),
    (dict(estimate_errors=EstimateErrors(inertia_ratios=0.05)), "inertia_ratios"),
    (dict(estimate_errors=EstimateErrors(velocity=0.01)), "velocity"),
])
def test_bad_settings_are_one_line_input_errors(planar, kwargs, match):
    problem, _ = planar
    with pytest.raises(InputError, match=match) as exc:
        ClosedLoopSettings(**kwargs).validate(problem)
    assert "\n" not in str(exc.value)


def test_draws_are_reproducible(spatial):
    problem, _ = spatial
    st = ClosedLoopSettings(plant_errors=PlantErrors(mass=0.05, inertia=0.05, com=0.01),
                            estimate_errors=EstimateErrors(center=0.01, attitude=0.01))
    a, b, c = (draw_errors(problem.robot, st, s) for s in (3, 3, 4))
    assert np.array_equal(a.body_mass, b.body_mass) and not np.array_equal(a.body_mass, c.body_mass)
    assert all(np.array_equal(a.estimate[k], b.estimate[k]) for k in a.estimate)
    ra, rb = true_robot(problem.robot, a), true_robot(problem.robot, b)
    assert ra.total_mass() == pytest.approx(rb.total_mass(), rel=1e-15)
    assert 0 < abs(ra.total_mass() / problem.robot.total_mass() - 1) < 0.05
    pa = predicted_grapple(problem.target, st.estimate_errors, a, 2.0, problem.T, False)
    pb = predicted_grapple(problem.target, st.estimate_errors, b, 2.0, problem.T, False)
    assert np.array_equal(pa[0], pb[0])


def test_estimate_model_reproduces_the_issues_figures():
    """A spin estimate 5 % too fast, issued at t = 0, 5 s and 1 s before T on problems/tumbling.py,
    puts a grapple point about 17, 1.4 and 0.29 mm from where it really is at T (issue 27)."""
    problem = load_problem(PROBLEMS / "tumbling.py")
    st = ClosedLoopSettings(estimate_errors=EstimateErrors(omega=0.05))
    draw = draw_errors(problem.robot, st, 0)
    draw.estimate["omega"] = np.ones(3)  # +5 % on every component: the issue's error
    T = problem.T
    true = problem.target.grapple_positions(T)
    miss = {t: np.linalg.norm(predicted_grapple(problem.target, st.estimate_errors, draw, t, T, False)[0] - true,
                              axis=1).max() for t in (0.0, T - 5.0, T - 1.0)}
    print(f"\n5 % spin error: misses at T of the estimates at t = 0, T − 5, T − 1 s: {miss} m")
    assert miss[0.0] == pytest.approx(0.017, rel=0.1)
    assert miss[T - 5.0] == pytest.approx(0.0014, rel=0.1)
    assert miss[T - 1.0] == pytest.approx(0.00029, rel=0.1)
    zero = predicted_grapple(problem.target, EstimateErrors(), draw, 10.0, T, False)
    assert np.allclose(zero[0], true, atol=1e-9)
    assert np.allclose(zero[1], problem.target.grapple_velocities(T), atol=1e-12)


# --- computed torque -------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_computed_torque_equals_rnea_on_a_known_trajectory(which, request):
    """τ_ff is RNEA of the planning model at the reference's (q, ν, [a_b; φ̈_d]) with the base rows
    zero (no base wrench) and the base velocity of zero momentum; φ̈_d is the reference's own."""
    problem, plan = request.getfixturevalue(which)
    robot = problem.robot
    ref = JointReference(plan.t, plan.q[:, robot.nqb:], plan.v[:, robot.nb:])
    t = np.array([0.37, 0.5 * problem.T + 0.013, problem.T - 1.1])
    tau = computed_torque(robot, ref, t)
    phi, dphi = ref.eval_many(t)
    ddphi = reference_accelerations(ref, t)
    h = 1e-5
    fd = (ref.eval_many(t + h)[1] - ref.eval_many(t - h)[1]) / (2 * h)
    assert np.allclose(ddphi, fd, atol=1e-7)
    nm, data, nb = NumericModel(robot), robot.model.createData(), robot.nb
    for k in range(len(t)):
        q = robot.configuration(phi[k])
        v = nm.base_velocity(q, dphi[k])
        assert np.abs(nm.momentum(q, v)).max() < 1e-10
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        c = pin.nonLinearEffects(robot.model, data, q, v)
        a_b = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ ddphi[k] + c[:nb])
        full = pin.rnea(robot.model, data, q, v, np.concatenate([a_b, ddphi[k]]))
        assert np.abs(full[:nb]).max() < 1e-9
        assert np.allclose(tau[k], full[nb:], atol=1e-9)
    assert np.abs(tau).max() > 1e-4


# --- execution --------------------------------------------------------------------------------------
def _summary(res) -> str:
    return "; ".join(f"{k}: {e.status}, pos {e.metrics['terminal_position_error']:.2e} m, vel "
                     f"{e.metrics['terminal_velocity_error']:.2e} m/s, max |w_b| {e.metrics['max_base_angular_velocity']:.1e}, "
                     f"replans {e.stats.get('replanned')}/{e.stats.get('estimates')}, missed {e.stats.get('missed')}"
                     for k, e in res.items())


@pytest.mark.parametrize("which, controller", [("planar", "computed-torque"), ("spatial", "pd")])
def test_zero_error_closed_loop_equals_open_loop(which, controller, request):
    """No errors: every predicted miss is inside the dead band, so no replan changes the plan and the
    closed loop reproduces the open loop's figures. (On the planar test motion the PD law alone lags
    enough to turn the base by 1e-4 rad and back; replans on that transient drift then over-correct,
    docs/closed-loop.md; computed torque removes the lag.)"""
    problem, plan = request.getfixturevalue(which)
    res = execute(problem, plan, ClosedLoopSettings(controller=controller), seed=0)
    print(f"\n{which}, {controller}, zero errors: {_summary(res)}")
    op, cl = res["open-loop"], res["closed-loop"]
    assert op.metrics["captured"] and cl.metrics["captured"]
    assert cl.stats["estimates"] > 5 and cl.stats["replanned"] == 0
    assert cl.stats["failed"] == 0 and cl.stats["missed"] == 0
    for key in ("terminal_position_error", "terminal_velocity_error", "max_base_angular_velocity"):
        assert cl.metrics[key] == pytest.approx(op.metrics[key], rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_estimate_error_that_defeats_the_open_loop_is_captured_closed_loop(which, request):
    """A 5 mm centre error and a 0.01 rad attitude error at t = 0 that shrink as the estimator converges:
    the t = 0 plan misses, replanning on the fresh estimates captures."""
    problem, plan = request.getfixturevalue(which)
    errs = EstimateErrors(center=0.005, attitude=0.01, convergence_time=2.0)
    st = ClosedLoopSettings(estimate_errors=errs, plant_errors=PlantErrors(mass=0.05, inertia=0.05))
    res = execute(problem, plan, st, seed=1)
    print(f"\n{which}, estimate errors: {_summary(res)}")
    op, cl = res["open-loop"], res["closed-loop"]
    assert not op.metrics["captured"] and op.metrics["terminal_position_error"] > 2e-3
    assert cl.metrics["captured"], cl.message
    assert cl.stats["replanned"] >= 1 and cl.stats["missed"] == 0
    assert all(r["applied_at"] is None or r["applied_at"] >= r["t"] + r["wall"] - 1e-12 for r in cl.replans[1:])


def test_deadline_misses_are_counted_when_the_budget_is_tiny(planar):
    problem, plan = planar
    errs = EstimateErrors(center=0.005, convergence_time=2.0)
    res = execute(problem, plan, ClosedLoopSettings(estimate_errors=errs, replan_budget=1e-6), seed=1)
    cl = res["closed-loop"]
    print(f"\ntiny budget: {_summary(res)}")
    assert cl.stats["estimates"] > 10 and cl.stats["missed"] == cl.stats["estimates"]
    assert cl.stats["replanned"] == 0
    assert np.allclose(cl.sim.q, res["open-loop"].sim.q, atol=1e-12)  # the old plan was kept throughout


def test_torque_limit_and_computed_torque_run(planar):
    problem, plan = planar
    st = ClosedLoopSettings(controller="computed-torque", plant_errors=PlantErrors(torque_limit=0.5))
    cl = execute(problem, plan, st, seed=0)["closed-loop"]
    assert np.abs(cl.sim.tau).max() <= 0.5 + 1e-12
    assert cl.metrics["captured"]


def test_a_failed_replan_keeps_the_old_plan_and_is_recorded(planar, monkeypatch):
    """retarget on a non-finite prediction fails without raising; in an execution, replans that
    fail are recorded with their status and the run goes on with the old plan."""
    import importlib
    ex = importlib.import_module("rlocp.closedloop.execute")  # the module (the package exports the function)
    from rlocp.closedloop.replan import Reference, ReplanOutcome, retarget

    problem, plan = planar
    robot = problem.robot
    ref = Reference(plan.t, plan.q[:, robot.nqb:], plan.v[:, robot.nb:])
    bad = np.full((robot.n_arms, 2), np.nan)
    out = retarget(robot, ref, 5.0, problem.T, plan.q[50], bad, np.zeros_like(bad), problem.tolerances)
    assert not out.success and out.status == "failed" and out.reference is None

    def failing(robot, ref, t_s, *args, **kwargs):
        if t_s > 0:
            return ReplanOutcome(False, "failed", "forced failure", None, (1.0, 1.0), (1.0, 1.0), 1)
        return retarget(robot, ref, t_s, *args, **kwargs)

    monkeypatch.setattr(ex, "retarget", failing)
    res = execute(problem, plan, ClosedLoopSettings(estimate_errors=EstimateErrors(center=0.005)), seed=1)
    cl = res["closed-loop"]
    assert cl.stats["failed"] == cl.stats["estimates"] > 10 and cl.stats["replanned"] == 0
    assert all(r["status"] == "failed" and r["message"] == "forced failure" for r in cl.replans[1:])
    assert np.allclose(cl.sim.q, res["open-loop"].sim.q, atol=1e-12)
