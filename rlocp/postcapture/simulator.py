"""Forward simulation of the post-grasp phase on the closed chain (numeric Pinocchio only).

The state is ``(q, v, h_w)``: the combined configuration, its velocity and the wheels' momentum
(base frame). It is integrated by scipy's DOP853 on a chart ``q = integrate(q_a, δ)`` about an
anchor ``q_a`` moved to the current configuration at every output sample, with
``δ̇ = dIntegrate(q_a, δ)⁻¹ v``; so the state stays on the manifold of both root joints. The
control is a callable ``control(t, q, v, h_w) -> (τ (n,), u_w (nw,))``; its breakpoints (a plan's
knots) are output samples, so no step straddles a jump of a zero-order-hold torque.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from rlocp.errors import InputError
from rlocp.postcapture.closed_chain import ClosedChain
from rlocp.postcapture.settings import GraspSettings, Payload, PostCaptureSettings
from rlocp.results import STATUS_SUCCESS

STATUS_SIM_FAILED = "simulation-failed"


@dataclass
class GraspState:
    """The closed chain just after the grasp impact.

    Attributes
    ----------
    chain : ClosedChain
        The combined model, grasps closed at ``q``.
    q : ndarray, shape (nq,)
    v_minus, v : ndarray, shape (nv,)
        Velocity before and after the impact.
    impulse : ndarray, shape (n_arms, len(rows))
        Impulse on each gripper (the target receives its opposite), N·s then N·m·s, world axes.
    h_w : ndarray, shape (nw,), optional
        Wheel momentum (base frame, N·m·s); None: zero (the wheels at rest at the grasp).
    brake_impulse : ndarray, shape (n_lock,)
        Angular impulse of each brake as it engaged (:func:`brake_state`), N·m·s; empty if none.
    """

    chain: ClosedChain
    q: np.ndarray
    v_minus: np.ndarray
    v: np.ndarray
    impulse: np.ndarray
    h_w: np.ndarray | None = None
    brake_impulse: np.ndarray = field(default_factory=lambda: np.zeros(0))


def grasp_state(problem, q_robot, v_robot, t: float, payload: Payload, grasp: GraspSettings | None = None,
                wheels: bool = False) -> GraspState:
    """The closed chain at the grasp from the robot's (simulated) state and the target's motion.

    Parameters
    ----------
    problem : Problem
        Supplies the robot and the target's motion (its pose and twist at ``t``).
    q_robot, v_robot : ndarray, shape (nq_r,), (nv_r,)
        The robot's state at the grasp, e.g. the capture simulation's last sample.
    t : float
        Grasp time, s (usually the capture time T).
    payload : Payload
        The target's mass and inertia.
    grasp : GraspSettings, optional
        Default ``GraspSettings()`` (welds).
    wheels : bool
        Add reaction wheels (zero stored momentum at the grasp).
    """
    grasp = GraspSettings() if grasp is None else grasp
    robot, target = problem.robot, problem.target
    payload.validate(target)
    grasp.validate(robot.planar)
    chain = ClosedChain(robot, payload, payload.inertia_matrix(target), grasp, wheels)
    c, R = target.pose(t)
    omega = target.angular_velocity(t)
    v_c = np.asarray(getattr(target, "velocity", np.zeros(3)), dtype=float)
    q_t, v_t = chain.target_configuration(c, R, v_c, omega)
    q = np.concatenate([np.asarray(q_robot, dtype=float), q_t])
    v_minus = np.concatenate([np.asarray(v_robot, dtype=float), v_t])
    chain.close_grasps(q)
    v, impulse = chain.impact(q, v_minus)
    return GraspState(chain=chain, q=q, v_minus=v_minus, v=v, impulse=impulse.reshape(len(chain.arms), -1))


@dataclass
class PostCaptureResult:
    """The simulated post-grasp phase; every array is sampled at ``t`` (K,).

    Attributes
    ----------
    success, status, message : bool, str, str
        A failed integration ends the arrays at the last good sample.
    t : ndarray, shape (K,)
        Time since the grasp, s.
    q, v : ndarray, shape (K, nq), (K, nv)
        Combined configuration and velocity (robot, then the target's root).
    h_w : ndarray, shape (K, nw)
        Wheel momentum, base frame, N·m·s.
    tau, u_w : ndarray, shape (K, n), (K, nw)
        Joint torques (N·m) and wheel torques (N·m) of the control law.
    wrench : ndarray, shape (K, n_arms, len(rows))
        Wrench on each gripper (the target feels the opposite), N then N·m, world axes.
    momentum : ndarray, shape (K, 6)
        Total momentum (linear N·s, angular N·m·s about the CoM, wheels included).
    drift : ndarray, shape (K, n_arms, 2)
        Grasp constraint error per arm: position (m) and rotation (rad) norms.
    omega_base, omega_target : ndarray, shape (K, 3)
        World angular velocities, rad/s.
    brake : ndarray, shape (K, n_lock)
        Brake torques of a braked chain (:func:`brake_state`), N·m; no columns without brakes.
    stats : dict
    """

    success: bool
    status: str
    message: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    h_w: np.ndarray
    tau: np.ndarray
    u_w: np.ndarray
    wrench: np.ndarray
    momentum: np.ndarray
    drift: np.ndarray
    omega_base: np.ndarray
    omega_target: np.ndarray
    brake: np.ndarray | None = None
    stats: dict = field(default_factory=dict)

    @property
    def relative_rate(self) -> np.ndarray:
        """|ω_target − ω_base| at each sample, rad/s, shape (K,)."""
        return np.linalg.norm(self.omega_target - self.omega_base, axis=1)

    def momentum_drift(self) -> float:
        """Largest change of the total momentum from t = 0 relative to its size: ``max_k |h_k − h_0|
        / |h_0|`` over the 6-vector in SI units (N·s and N·m·s, a 1 m lever between them)."""
        h = self.momentum
        return float(np.abs(h - h[0]).max() / max(float(np.linalg.norm(h[0])), 1e-300))


def _output_times(duration: float, dt: float, breaks) -> np.ndarray:
    t = np.append(np.arange(0.0, duration, dt), duration)
    if breaks is not None:
        b = np.asarray(breaks, dtype=float)
        t = np.concatenate([t, b[(b > 0) & (b < duration)]])
    t = np.unique(t)
    return t[np.r_[True, np.diff(t) > 1e-9 * max(dt, 1.0)]]


def zero_control(chain: ClosedChain):
    """The control law with no joint or wheel torque."""
    n = chain.robot.n_phi
    return lambda t, q, v, h: (np.zeros(n), np.zeros(chain.nw))


def hold_joints(chain: ClosedChain, phi, kp: float = 49.0, kd: float = 16.0):
    """The control law that holds the arm joints at ``phi`` (rad) by PD, wheels idle: the simplest
    detumble (the arms act as spring–dampers between the base and the target)."""
    phi = np.asarray(phi, dtype=float).copy()
    nqb, nb, n = chain.robot.nqb, chain.robot.nb, chain.robot.n_phi

    def control(t, q, v, h):
        return kp * (phi - q[nqb:nqb + n]) - kd * v[nb:nb + n], np.zeros(chain.nw)
    return control


def simulate_post_capture(state: GraspState, control=None, settings: PostCaptureSettings | None = None,
                          breaks=None) -> PostCaptureResult:
    """Integrate the closed chain from the grasp state under a control law.

    Parameters
    ----------
    state : GraspState
        From :func:`grasp_state` (the velocity after the impact is used).
    control : callable, optional
        ``control(t, q, v, h_w) -> (τ (n,), u_w (nw,))``, constant over each output interval's
        start when it holds a zero-order hold; default: no torque.
    settings : PostCaptureSettings, optional
    breaks : array_like, optional
        Times (s) where the control jumps; they become output samples.

    Returns
    -------
    PostCaptureResult
        Failed (status ``"simulation-failed"``) when DOP853 fails or the state becomes non-finite.
    """
    settings = PostCaptureSettings() if settings is None else settings
    if not isinstance(settings, PostCaptureSettings):
        raise InputError(f"post-capture settings must be PostCaptureSettings, got {type(settings).__name__}")
    settings.validate()
    chain = state.chain
    control = zero_control(chain) if control is None else control
    m, nv, nw = chain.model, chain.nv, chain.nw
    t_out = _output_times(float(settings.duration), float(settings.dt), breaks)
    wall0 = time.perf_counter()
    q, v = state.q.copy(), state.v.copy()
    h = np.zeros(nw) if state.h_w is None else np.asarray(state.h_w, dtype=float).copy()
    Q, V, H = [q], [v], [h]
    n_rhs, ok, msg = [0], True, ""

    for t_a, t_b in zip(t_out[:-1], t_out[1:]):
        q_a = q.copy()

        def rhs(t, y):
            n_rhs[0] += 1
            d, vel, hw = y[:nv], y[nv:2 * nv], y[2 * nv:]
            qq = pin.integrate(m, q_a, d)
            tau, u_w = control(t, qq, vel, hw)
            a, _ = chain.accelerations(qq, vel, tau, hw, u_w)
            dd = np.linalg.solve(pin.dIntegrate(m, q_a, d, pin.ArgumentPosition.ARG1), vel)
            return np.concatenate([dd, a, np.asarray(u_w, dtype=float)])

        y0 = np.concatenate([np.zeros(nv), v, h])
        sol = solve_ivp(rhs, (t_a, t_b), y0, method="DOP853", rtol=settings.rtol, atol=settings.atol)
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            ok, msg = False, f"DOP853 failed at t = {t_a:.6g} s: {sol.message}"
            break
        y = sol.y[:, -1]
        q, v, h = pin.integrate(m, q_a, y[:nv]), y[nv:2 * nv], y[2 * nv:]
        Q.append(q), V.append(v), H.append(h)

    K = len(Q)
    t = t_out[:K]
    Q, V, H = np.array(Q), np.array(V), np.array(H).reshape(K, nw)
    n_arms = len(chain.arms)
    tau = np.zeros((K, chain.robot.n_phi))
    u_w = np.zeros((K, nw))
    wrench = np.zeros((K, n_arms, len(chain.rows)))
    brake = np.zeros((K, chain.n_lock))
    mom, drift = np.zeros((K, 6)), np.zeros((K, n_arms, 2))
    wb, wt = np.zeros((K, 3)), np.zeros((K, 3))
    for k in range(K):
        tau[k], u_w[k] = control(t[k], Q[k], V[k], H[k])
        _, lam = chain.accelerations(Q[k], V[k], tau[k], H[k], u_w[k])
        wrench[k] = lam[: chain.nc].reshape(n_arms, -1)
        brake[k] = lam[chain.nc:]
        mom[k] = chain.momentum(Q[k], V[k], H[k])
        e = chain.grasp_errors(Q[k])
        drift[k] = np.stack([np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)], axis=1)
        wb[k], wt[k] = chain.angular_velocities(Q[k], V[k])
    wall = time.perf_counter() - wall0
    status = STATUS_SUCCESS if ok else STATUS_SIM_FAILED
    if ok:
        msg = f"simulated {t[-1]:.6g} s after the grasp (DOP853, {n_rhs[0]} right-hand sides)"
    return PostCaptureResult(success=ok, status=status, message=msg, t=t, q=Q, v=V, h_w=H, tau=tau, u_w=u_w,
                             wrench=wrench, momentum=mom, drift=drift, omega_base=wb, omega_target=wt,
                             brake=brake, stats=dict(n_rhs=n_rhs[0], wall_time=wall))


def grasp_from_simulation(problem, sim, payload: Payload, grasp: GraspSettings | None = None,
                          wheels: bool = False) -> GraspState:
    """:func:`grasp_state` at the last sample of a capture simulation (a :class:`SimResult`).

    The post-grasp phase starts from the simulated robot at T, not from the plan: the capture's
    residual relative velocity at the grasp becomes the impact impulse of :class:`GraspState`.
    """
    if not sim.success:
        raise InputError(f"the capture simulation failed ({sim.message}); there is no grasp state to start from")
    return grasp_state(problem, sim.q[-1], sim.v[-1], float(sim.t[-1]), payload, grasp, wheels)


def brake_state(res: PostCaptureResult, chain: ClosedChain, arm: int = 0) -> GraspState:
    """The chain at the last sample of ``res`` with arm ``arm``'s joints braked (locked).

    The brakes engage as a perfectly plastic, momentum-conserving impact (:meth:`ClosedChain.impact`
    with the brake rows): the remaining internal motion stops, and the chain turns as one rigid
    body from then on. Simulate it with no control (:func:`simulate_post_capture`).

    Parameters
    ----------
    res : PostCaptureResult
        A successful simulation of ``chain`` (its last sample is the state braked).
    chain : ClosedChain
        The chain that ``res`` simulated (grasps closed).
    arm : int
        The braked arm (its loops close the rest).
    """
    if not res.success:
        raise InputError(f"brakes: the simulation to brake failed ({res.message})")
    locked = chain.with_brakes(arm, res.q[-1])
    v, impulse = locked.impact(res.q[-1], res.v[-1])
    return GraspState(chain=locked, q=res.q[-1].copy(), v_minus=res.v[-1].copy(), v=v,
                      impulse=impulse[: chain.nc].reshape(len(chain.arms), -1), h_w=res.h_w[-1].copy(),
                      brake_impulse=impulse[chain.nc:])
