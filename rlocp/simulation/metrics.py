"""Scores of a simulated capture: one function, :func:`compute_metrics`, used by every method.

The scores are computed from the *simulated* trajectory (the plant under PD (13)), never from the
plan, against the moving grapple points of ``problem.target``. docs/metrics.md lists every key with
its unit. Two facts are kept apart:

- ``captured``: the method did not fail, the simulation reached its end, at the end both
  end-effectors are within ``problem.tolerances`` of the grapple points at the capture time T, in
  position and in velocity, and no simulated joint angle left its limits (``Robot.phi_limits``) by
  more than :data:`JOINT_LIMIT_TOLERANCE`;
- ``collision_free``: no link entered the target (``min_target_clearance`` ≥ 0).

``success`` is both. A plan that captures but penetrates the target has status ``"collision"``.
"""

from __future__ import annotations

import math

import numpy as np

from rlocp.results import STATUS_COLLISION, STATUS_MISSED, STATUS_SUCCESS

#: Status of a capture whose simulated joint angles left their limits (``Robot.phi_limits``).
STATUS_JOINT_LIMIT = "joint-limit"
#: Largest excursion beyond a joint limit that still counts as within it, rad (rounding and
#: the integrator's tolerance, far below any joint's backlash).
JOINT_LIMIT_TOLERANCE = 1e-6

#: Keys that :func:`compute_metrics` always returns (docs/metrics.md documents them).
METRIC_KEYS = (
    "method", "success", "captured", "collision_free", "status", "message", "failure_time", "final_time", "T",
    "terminal_position_error", "terminal_velocity_error", "terminal_position_errors",
    "terminal_velocity_errors", "max_base_angular_velocity", "base_attitude_drift",
    "final_base_attitude_drift", "max_linear_momentum_change", "max_angular_momentum_change",
    "min_singularity_index", "min_plan_singularity_index", "max_joint_torque", "min_target_clearance",
    "min_target_clearance_per_arm", "collision", "max_joint_limit_violation", "joint_limits_ok",
    "max_tracking_error", "energy", "wall_time", "sim_wall_time", "sim_steps",
    "simulation_status", "simulation_message",
)


def _num(x) -> float | None:
    """A JSON-safe float: None for NaN/inf or a missing value."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _max(a) -> float | None:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else None


def _min(a) -> float | None:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.min()) if a.size else None


def attitude_drift(robot, base_pose: np.ndarray) -> np.ndarray:
    """Rotation angle of the base relative to its first sample, rad, shape (K,).

    Planar: ``|θ(t) − θ(0)|`` (unwrapped). Spatial: the angle of ``R(0)ᵀ R(t)`` from the unit
    quaternions in ``base_pose[:, 3:7]`` (x, y, z, w), as ``2·atan2(|vec|, |w|)`` of the relative
    quaternion q(0)⁻¹ ⊗ q(t), which resolves angles down to round-off (``2·arccos(|q·q(0)|)``
    returns 0 below about 3e-8 rad, where cos(angle/2) rounds to 1).
    """
    if len(base_pose) == 0:
        return np.zeros(0)
    if robot.planar:
        return np.abs(base_pose[:, 2] - base_pose[0, 2])
    qs = base_pose[:, 3:7] / np.linalg.norm(base_pose[:, 3:7], axis=1, keepdims=True)
    v0, w0 = qs[0, :3], qs[0, 3]
    v, w = qs[:, :3], qs[:, 3]
    w_rel = w0 * w + v @ v0                                 # conj(q0) ⊗ q, scalar part
    v_rel = w0 * v - np.outer(w, v0) - np.cross(v0, v)      # and vector part
    return 2.0 * np.arctan2(np.linalg.norm(v_rel, axis=1), np.abs(w_rel))


def terminal_errors(problem, sim) -> tuple[np.ndarray, np.ndarray]:
    """Per-arm end-effector errors at the simulation's last sample against the grapple points at T.

    Returns
    -------
    position : ndarray, shape (n_arms,)
        ``‖p_E,k(t_end) − g_k(T)‖`` in m.
    velocity : ndarray, shape (n_arms,)
        ``‖v_E,k(t_end) − ġ_k(T)‖`` in m/s (linear velocities).
    """
    n_arms = problem.robot.n_arms
    if len(sim.t) == 0:
        return np.full(n_arms, np.nan), np.full(n_arms, np.nan)
    T = float(problem.T)
    dim = problem.target.dim
    goals = problem.target.grapple_positions(T)
    goal_v = problem.target.grapple_velocities(T)
    pos = np.linalg.norm(sim.ee_positions[-1, :, :dim] - goals, axis=1)
    vel = np.linalg.norm(sim.ee_velocities[-1, :, :dim] - goal_v, axis=1)
    return pos, vel


def joint_limit_violation(robot, phi: np.ndarray) -> np.ndarray:
    """How far each joint angle is beyond its limits, rad, ≥ 0.

    Parameters
    ----------
    robot : Robot
        Supplies ``phi_limits`` (lower, upper), shape (n,) each, ±inf where unbounded.
    phi : ndarray, shape (K, n)
        Joint angles in rad.

    Returns
    -------
    ndarray, shape (K, n)
        ``max(lower − φ, φ − upper, 0)``: 0 inside the limits and for an unbounded joint.
    """
    lo, hi = robot.phi_limits
    phi = np.asarray(phi, dtype=float).reshape(-1, robot.n_phi)
    with np.errstate(invalid="ignore"):
        out = np.maximum(np.maximum(lo - phi, phi - hi), 0.0)
    return np.where(np.isnan(out), 0.0, out)


def _joint_limit_message(robot, sim, excess: np.ndarray) -> str:
    """``"arm1_elbow_joint 0.12 rad beyond its upper limit (3.14 rad) at t = 3.1 s"`` for the worst joint."""
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    lo, hi = robot.phi_limits
    phi = float(sim.q[k, robot.nqb + j])
    side, bound = ("upper", hi[j]) if phi > hi[j] else ("lower", lo[j])
    names = [jn for arm in robot.arms for jn in arm.joint_names]
    return (f"{names[j]} {excess[k, j]:.3g} rad beyond its {side} limit ({bound:.4g} rad) "
            f"at t = {float(sim.t[k]):.2f} s")


def compute_metrics(problem, plan, sim, wall_time: float) -> dict:
    """Score a plan by its forward simulation.

    Parameters
    ----------
    problem : Problem
        The robot, target, capture time T and tolerances.
    plan : PlanResult
        The method's plan (for ``method``, ``success``, ``status``, ``message``, ``failure_time``
        and its S).
    sim : SimResult
        The simulation of ``plan`` (:func:`rlocp.simulation.simulate`).
    wall_time : float
        The method's wall-clock time, s.

    Returns
    -------
    dict
        JSON-serializable (plain floats, bools, strings, lists; None where a value does not
        exist, e.g. ``failure_time`` without a failure or any value of an empty simulation).
        Keys: :data:`METRIC_KEYS`; docs/metrics.md gives their definitions and units.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # a blown-up simulation's last samples
        return _compute_metrics(problem, plan, sim, wall_time)


def _compute_metrics(problem, plan, sim, wall_time: float) -> dict:
    robot, tol = problem.robot, problem.tolerances
    pos, vel = terminal_errors(problem, sim)
    pos_err, vel_err = _max(pos), _max(vel)
    ang = sim.base_twist[:, list(robot.base_angular)] if len(sim.t) else np.zeros((0, 1))
    drift = attitude_drift(robot, sim.base_pose)
    dmom = sim.momentum - sim.momentum[:1] if len(sim.t) else np.zeros((0, 6))
    tau = np.asarray(sim.tau, dtype=float)
    energy = float(np.trapezoid(np.sum(tau ** 2, axis=1), sim.t)) if len(sim.t) > 1 else 0.0
    n = robot.n_phi
    tracking = np.abs(sim.phi_ref - sim.q[:, robot.nqb:]) if len(sim.t) else np.zeros((0, n))
    clearance = _min(sim.target_clearance)
    per_arm = [_min(sim.target_clearance_per_arm[:, k]) for k in range(robot.n_arms)] if len(sim.t) else \
        [None] * robot.n_arms
    collision = clearance is not None and clearance < 0.0
    excess = joint_limit_violation(robot, sim.q[:, robot.nqb:]) if len(sim.t) else np.zeros((0, n))
    worst = float(excess.max()) if excess.size else 0.0
    limit_excess = _num(worst) if excess.size else None
    limits_ok = worst <= JOINT_LIMIT_TOLERANCE
    limit_note = "" if limits_ok else _joint_limit_message(robot, sim, excess)
    reached = (pos_err is not None and vel_err is not None
               and pos_err <= tol.position and vel_err <= tol.velocity)
    missed = (f"missed the grapple points: position error {pos_err:.3g} m (tolerance {tol.position:g}), "
              f"velocity error {vel_err:.3g} m/s (tolerance {tol.velocity:g})"
              if pos_err is not None and vel_err is not None else
              "missed the grapple points: " + ("no simulated sample" if not len(sim.t) else "no finite end state"))
    captured = bool(plan.success and sim.success and limits_ok and reached)
    success = captured and not collision
    if not plan.success:
        status, message = plan.status, plan.message
    elif not sim.success:
        status, message = sim.status, f"simulation failed: {sim.message}"
    elif not limits_ok:
        status, message = STATUS_JOINT_LIMIT, "beyond a joint limit: " + limit_note
        if not reached:
            message += "; also " + missed
    elif not reached:
        status, message = STATUS_MISSED, missed
    else:
        status = STATUS_COLLISION if collision else STATUS_SUCCESS
        message = (f"captured within {pos_err:.2g} m and {vel_err:.2g} m/s of the grapple points")
    if not limits_ok and status != STATUS_JOINT_LIMIT:
        message += "; beyond a joint limit: " + limit_note
    if collision:
        hits = [f"{robot.arms[k].name} ({c:+.3f} m)" for k, c in enumerate(per_arm) if c is not None and c < 0]
        message += ("; but " if status == STATUS_COLLISION else "; ") + "collision with the target: " + ", ".join(hits)
    plan_S = np.asarray(plan.singularity_index, dtype=float).ravel() if plan.singularity_index is not None else []
    return {
        "method": str(plan.method),
        "success": bool(success),
        "captured": captured,
        "collision_free": not collision,
        "status": str(status),
        "message": str(message),
        "failure_time": _num(plan.failure_time),
        "final_time": _num(sim.t[-1]) if len(sim.t) else None,
        "T": float(problem.T),
        "terminal_position_error": pos_err,
        "terminal_velocity_error": vel_err,
        "terminal_position_errors": [_num(x) for x in pos],
        "terminal_velocity_errors": [_num(x) for x in vel],
        "max_base_angular_velocity": _max(np.linalg.norm(ang, axis=1)),
        "base_attitude_drift": _max(drift),
        "final_base_attitude_drift": _num(drift[-1]) if drift.size else None,
        "max_linear_momentum_change": _max(np.linalg.norm(dmom[:, :3], axis=1)),
        "max_angular_momentum_change": _max(np.linalg.norm(dmom[:, 3:], axis=1)),
        "min_singularity_index": _min(sim.singularity_index),
        "min_plan_singularity_index": _min(plan_S),
        "max_joint_torque": _max(np.abs(tau)),
        "min_target_clearance": clearance,
        "min_target_clearance_per_arm": per_arm,
        "collision": bool(collision),
        "max_joint_limit_violation": limit_excess,
        "joint_limits_ok": bool(limits_ok),
        "max_tracking_error": _max(tracking),
        "energy": _num(energy),
        "wall_time": float(wall_time),
        "sim_wall_time": _num(sim.stats.get("wall_time")),
        "sim_steps": int(sim.stats["n_steps"]) if "n_steps" in sim.stats else None,
        "simulation_status": str(sim.status),
        "simulation_message": str(sim.message),
    }
