"""Forward simulation of a plan with the full free-floating dynamics under the paper's PD law (13).

The simulator is the independent check of every method. It takes only the plan's joint samples
(and optional feedforward torques), never the planners' kinematics or the OCP's transcription,
and integrates the real plant:

    M(q) v̇ + c(q, v) = [0_base; τ],   τ = Kp (φ_d − φ) + Kd (φ̇_d − φ̇) + τ_ff,

with numeric Pinocchio's ABA, zero gravity and no base wrench (free floating). The state stays on
its manifold: the base is integrated in a chart (planar root: world-frame (x, y, θ), which is
global; free flyer: position plus a rotation vector about an anchor rotation that is moved to the
current attitude after every step), so any explicit Runge–Kutta method keeps its order.
docs/simulation.md states the choices and tolerances.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError
from rlocp.results import STATUS_SUCCESS, PlanResult
from rlocp.simulation.compiled import integrate_compiled
from rlocp.simulation.integrators import TABLEAUX, chart_for, integrate
from rlocp.simulation.feedforward import PLAN_FEEDFORWARDS, inverse_dynamics_feedforward
from rlocp.simulation.outputs import sample_outputs
from rlocp.simulation.reference import JointReference

#: The values of ``SimulationSettings.integrator``: the Python reference's tableaux, then the compiled plant.
INTEGRATORS = (*sorted(TABLEAUX), "cvodes")

#: Status of a simulation whose state became non-finite or whose step size underflowed.
STATUS_SIM_FAILED = "simulation-failed"


@dataclass(frozen=True)
class SimulationSettings:
    """Settings of :func:`simulate` (docs/simulation.md): the PD law (13), the integrator and the
    output sampling. A problem file sets them as ``Problem(simulation=SimulationSettings(...))``."""

    kp: float = 49.0
    """Proportional gain of the PD law (13) on every joint, N·m/rad (the paper: 49)."""
    kd: float = 16.0
    """Derivative gain of the PD law (13) on every joint, N·m·s/rad (the paper: 16)."""
    integrator: str = "dopri5"
    """``"dopri5"``: adaptive Dormand–Prince 5(4) with dense output; ``"rk4"``: fixed-step RK4 (both the
    Python reference); ``"cvodes"``: the compiled plant, BDF in C (:mod:`rlocp.simulation.compiled`)."""
    rtol: float = 1e-6
    """Relative tolerance of ``dopri5`` on each component of the chart state (dimensionless)."""
    atol: float = 1e-8
    """Absolute tolerance of ``dopri5``, in the state's units (m, rad, m/s, rad/s)."""
    step: float = 0.05
    """Largest step of ``rk4``, s (shortened to land on every output sample)."""
    max_step: float = 0.5
    """Largest step of ``dopri5``, s."""
    dt: float = 0.1
    """Output sample step, s; the last sample is at the plan's end time."""
    interpolation: str = "quintic"
    """φ_d(t) from the plan's samples: ``"quintic"`` (C² Hermite, rates and estimated accelerations),
    ``"hermite"`` (C¹ cubic) or ``"linear"``; φ̇_d is its derivative (linear: the rates, linearly)."""
    feedforward: str = "zoh"
    """``plan.tau_ff`` between samples: ``"zoh"`` (held; the integrator restarts at each sample) or ``"linear"``."""
    plan_feedforward: str = "none"
    """Feedforward of a plan without ``tau_ff`` (the heuristics' kinematic plans): ``"none"`` (the PD law
    (13) alone, as in the paper) or ``"inverse-dynamics"`` (the free-floating inverse dynamics of the
    plan's motion, :mod:`rlocp.simulation.feedforward`). A plan's own ``tau_ff`` is always used as it is."""
    max_steps: int = 2_000_000
    """Most steps (accepted plus rejected) before the simulation gives up (count)."""
    failed_plan_max_steps: int = 100_000
    """Most steps for a plan that failed (``plan.success`` False, e.g. stopped at a singularity,
    where its rates grow without bound): the simulation then stops as failed instead of crawling
    through the plan's stiff tail (count; a regular 120 s plan takes about 1,500)."""
    progress_every: float = 5.0
    """Least wall time between two progress lines of a long simulation, s (with ``simulate(log=...)``)."""

    def validate(self, problem=None) -> None:
        """Raise :class:`InputError` naming the first bad field (``problem`` is not needed)."""
        for name in ("kp", "kd"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val < 0:
                raise InputError(f"simulation.{name} must be a finite number ≥ 0, got {val!r}")
        for name in ("rtol", "atol", "step", "max_step", "dt"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
                raise InputError(f"simulation.{name} must be a positive number, got {val!r}")
        if self.integrator not in INTEGRATORS:
            raise InputError(f"simulation.integrator must be one of {', '.join(INTEGRATORS)}, "
                             f"not {self.integrator!r}")
        if self.interpolation not in ("quintic", "hermite", "linear"):
            raise InputError("simulation.interpolation must be 'quintic', 'hermite' or 'linear', "
                             f"not {self.interpolation!r}")
        if self.feedforward not in ("zoh", "linear"):
            raise InputError(f"simulation.feedforward must be 'zoh' or 'linear', not {self.feedforward!r}")
        if self.plan_feedforward not in PLAN_FEEDFORWARDS:
            raise InputError(f"simulation.plan_feedforward must be one of {', '.join(map(repr, PLAN_FEEDFORWARDS))}, "
                             f"not {self.plan_feedforward!r}")
        for name in ("max_steps", "failed_plan_max_steps"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < 1:
                raise InputError(f"simulation.{name} must be a positive integer, got {val!r}")
        p = self.progress_every
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) or p < 0:
            raise InputError(f"simulation.progress_every must be a finite number of seconds ≥ 0, got {p!r}")


@dataclass
class SimResult:
    """A simulated trajectory, sampled every ``SimulationSettings.dt``.

    Attributes
    ----------
    success : bool
        True if the integration reached the plan's end time.
    status : str
        ``"success"`` or ``"simulation-failed"``.
    message : str
        One line.
    t : ndarray, shape (K,)
        Sample times, s.
    q : ndarray, shape (K, nq)
        Configurations (Pinocchio's: base on its manifold, then φ).
    v : ndarray, shape (K, nv)
        Generalized velocities (root velocity in the base frame, then φ̇).
    base_pose : ndarray, shape (K, 3) or (K, 7)
        Planar: world position of the base origin (x, y) in m and the base attitude θ in rad, the
        root joint's angle unwrapped (0 at the problem's start). Spatial: world position (m) and
        unit quaternion (x, y, z, w) of the base frame.
    base_twist : ndarray, shape (K, nb)
        Base velocity in world axes: linear of the base origin (m/s), then angular (rad/s).
    ee_positions : ndarray, shape (K, n_arms, dim)
        End-effector positions in the world, m (dim 2 planar, 3 spatial).
    ee_velocities : ndarray, shape (K, n_arms, task_dim)
        End-effector task velocities in world axes: linear (m/s), then angular (rad/s).
    tau : ndarray, shape (K, n)
        Applied joint torques (PD plus feedforward), N·m.
    momentum : ndarray, shape (K, 6)
        Linear (N·s) then angular (N·m·s, about the system CoM) momentum in world axes.
    singularity_index : ndarray, shape (K,)
        S (14) of the problem's partition along the simulated path.
    gjm_index : ndarray, shape (K, n_arms)
        sqrt(det(Jg_k Jg_kᵀ)) of each arm's generalized Jacobian.
    target_clearance : ndarray, shape (K,)
        Minimum over all links of the distance to the target's surface, m (negative: inside).
    target_clearance_per_arm : ndarray, shape (K, n_arms)
        The same for each arm.
    phi_ref, dphi_ref : ndarray, shape (K, n)
        The interpolated plan φ_d (rad) and φ̇_d (rad/s) that the PD law tracked.
    stats : dict
        Integrator statistics: ``integrator``, ``n_steps``, ``n_rejected``, ``n_rhs``,
        ``wall_time`` (s), ``real_time_ratio``.
    """

    success: bool
    status: str
    message: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    base_pose: np.ndarray
    base_twist: np.ndarray
    ee_positions: np.ndarray
    ee_velocities: np.ndarray
    tau: np.ndarray
    momentum: np.ndarray
    singularity_index: np.ndarray
    gjm_index: np.ndarray
    target_clearance: np.ndarray
    target_clearance_per_arm: np.ndarray
    phi_ref: np.ndarray
    dphi_ref: np.ndarray
    stats: dict = field(default_factory=dict)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array field, for ``np.savez`` (``sim.npz``)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}


def _output_times(t_end: float, dt: float) -> np.ndarray:
    """0, dt, 2 dt, ... and t_end (a last sample closer than 1e-9 dt to t_end is moved onto it)."""
    n = int(math.floor(t_end / dt + 1e-9))
    t = dt * np.arange(n + 1)
    if t_end - t[-1] > 1e-9 * dt:
        t = np.append(t, t_end)
    else:
        t[-1] = t_end
    return t


def _failure_cut(plan: PlanResult, t: np.ndarray) -> int | None:
    """How many samples of a failed plan to simulate: up to its first sample at or after
    ``plan.failure_time``, so that it is not simulated past where it clearly failed. None for a
    successful plan, one without a failure time inside (0, t[-1]), or one that ends there."""
    ft = plan.failure_time
    if plan.success or ft is None or not np.isfinite(ft) or t.size < 2 or not t[0] < ft < t[-1]:
        return None
    return int(np.searchsorted(t, ft, side="left")) + 1


def _clean_plan(robot, plan: PlanResult):
    """Check the plan's shapes; return its finite, strictly increasing samples (t, q, v, tau_ff)."""
    t = np.asarray(plan.t, dtype=float).ravel()
    q, v = np.asarray(plan.q, dtype=float), np.asarray(plan.v, dtype=float)
    K = t.size
    if K == 0:
        raise InputError(f"plan of {plan.method!r} has no samples")
    if q.shape != (K, robot.nq) or v.shape != (K, robot.nv):
        raise InputError(f"plan of {plan.method!r}: q {q.shape} and v {v.shape} must be ({K}, {robot.nq}) "
                         f"and ({K}, {robot.nv})")
    ff = None
    if plan.tau_ff is not None:
        ff = np.asarray(plan.tau_ff, dtype=float)
        if ff.shape != (K, robot.n_phi):
            raise InputError(f"plan of {plan.method!r}: tau_ff {ff.shape} must be ({K}, {robot.n_phi})")
    if np.any(np.diff(t) < 0):
        raise InputError(f"plan of {plan.method!r}: t must be non-decreasing")
    finite = np.isfinite(t) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(v), axis=1)
    if ff is not None:
        finite &= np.all(np.isfinite(ff), axis=1)
    n_ok = int(np.argmin(finite)) if not finite.all() else K
    keep = np.r_[t[1:n_ok] > t[:n_ok - 1], True] if n_ok else np.zeros(0, bool)  # drop repeated times, keep the later
    sel = np.flatnonzero(keep)
    return t[sel], q[sel], v[sel], (ff[sel] if ff is not None else None), n_ok < K


class _FreeFloatingPlant:
    """ODE right-hand side of the free-floating robot under PD (13) plus feedforward.

    The state is ``y = [s_b, φ, v]``: the base chart coordinates (``chart.ns``), the joint angles
    (n) and the generalized velocity (nv).
    """

    #: Right-hand sides between two looks at the clock for the progress lines.
    _PROGRESS_STRIDE = 2000

    def __init__(self, robot, settings: SimulationSettings, ref: JointReference, ff: np.ndarray | None,
                 ff_t: np.ndarray | None, q0: np.ndarray, progress=None):
        self.model = pin.Model(robot.model)
        self.model.gravity = pin.Motion.Zero()  # free flight: no gravity, whatever the model says
        self.data = self.model.createData()
        self.chart = chart_for(robot, q0)
        self.nb, self.nqb, self.n = robot.nb, robot.nqb, robot.n_phi
        self.ns = self.chart.ns + self.n
        self.ny = self.ns + robot.nv
        self.kp, self.kd = float(settings.kp), float(settings.kd)
        self.ref, self.ff, self.ff_t = ref, ff, ff_t
        self.ff_zoh = settings.feedforward == "zoh"
        self.ff_now = np.zeros(self.n)
        self._q = np.array(q0, dtype=float)
        self._u = np.zeros(robot.nv)
        self._gains = np.concatenate([np.full(self.n, self.kp), np.full(self.n, self.kd)])
        chart_ns = self.chart.ns
        self._pd_idx = np.concatenate([np.arange(chart_ns, self.ns), self.ns + self.nb + np.arange(self.n)])
        self.n_rhs = 0
        #: ``progress(t, n_rhs)``, called at most every ``_PROGRESS_STRIDE`` right-hand sides, or None.
        self.progress = progress

    def initial_state(self, q0: np.ndarray, v0: np.ndarray) -> np.ndarray:
        return np.concatenate([self.chart.from_q(q0[: self.nqb]), q0[self.nqb:], v0])

    def configuration(self, y: np.ndarray) -> np.ndarray:
        """Pinocchio configuration of state ``y``, shape (nq,)."""
        q = np.empty_like(self._q)
        q[: self.nqb] = self.chart.to_q(y[: self.chart.ns])
        q[self.nqb:] = y[self.chart.ns: self.ns]
        return q

    def set_segment(self, t_a: float) -> None:
        """Hold the zero-order-hold feedforward of the plan sample at or before ``t_a``."""
        if self.ff is not None and self.ff_zoh:
            k = int(np.searchsorted(self.ff_t, t_a + 1e-9 * max(1.0, abs(t_a)), side="right")) - 1
            self.ff_now = self.ff[min(max(k, 0), len(self.ff) - 1)]

    def feedforward(self, t) -> np.ndarray:
        """Feedforward torque at time(s) ``t``, shape (n,) or (len(t), n), N·m."""
        if self.ff is None:
            return np.zeros(np.shape(t) + (self.n,))
        if self.ff_zoh:
            t = np.asarray(t, dtype=float)
            k = np.searchsorted(self.ff_t, t + 1e-9 * np.maximum(1.0, np.abs(t)), side="right") - 1
            return self.ff[np.clip(k, 0, len(self.ff) - 1)]
        return np.stack([np.interp(t, self.ff_t, self.ff[:, j]) for j in range(self.n)], axis=-1)

    def applied_torques(self, t: np.ndarray, Q: np.ndarray, V: np.ndarray) -> dict:
        """The joint torques of PD (13) plus feedforward at the sampled states ``t`` (K,), s,
        ``Q`` (K, nq) and ``V`` (K, nv), and the reference there: ``{"tau": (K, n) N·m,
        "phi_ref": (K, n) rad, "dphi_ref": (K, n) rad/s}``, the SimResult fields of the same names."""
        phi_ref, dphi_ref = self.ref.eval_many(t)
        tau = (self.kp * (phi_ref - Q[:, self.nqb:]) + self.kd * (dphi_ref - V[:, self.nb:])
               + self.feedforward(t))
        return dict(tau=tau, phi_ref=phi_ref, dphi_ref=dphi_ref)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """``ẏ`` at time ``t`` (s): chart rates, φ̇, and ABA's accelerations under PD (13) + feedforward."""
        self.n_rhs += 1
        if self.progress is not None and self.n_rhs % self._PROGRESS_STRIDE == 0:
            self.progress(t, self.n_rhs)
        nsb, ns = self.chart.ns, self.ns
        v = y[ns:]
        dy = np.empty(self.ny)
        q = self._q
        q[: self.nqb] = self.chart.eval(y[:nsb], v[: self.nb], dy[:nsb])
        q[self.nqb:] = y[nsb:ns]
        # τ = Kp (φ_d − φ) + Kd (φ̇_d − φ̇), from the stacked errors [φ_d − φ; φ̇_d − φ̇]
        w = self._gains * (self.ref.stacked(t) - y[self._pd_idx])
        tau = self._u[self.nb:]
        np.add(w[: self.n], w[self.n:], out=tau)
        if self.ff is not None:
            tau += self.ff_now if self.ff_zoh else self.feedforward(t)
        dy[nsb:ns] = y[ns + self.nb:]
        dy[ns:] = pin.aba(self.model, self.data, q, v, self._u)
        return dy


class _Progress:
    """Throttled progress lines of one simulation: ``[label] simulating: t = 31.2 of 62.1 s, …``."""

    def __init__(self, log, label: str, t_end: float, every: float):
        self.log, self.label, self.t_end, self.every = log, label, t_end, every
        self.t0 = self.t_last = time.perf_counter()

    def __call__(self, t: float, n_rhs: int) -> None:
        now = time.perf_counter()
        if now - self.t_last >= self.every:
            self.t_last = now
            self.log(f"[{self.label}] simulating: t = {t:.4g} of {self.t_end:.4g} s, {n_rhs} right-hand sides, "
                     f"{now - self.t0:.0f} s")


def simulate(problem, plan: PlanResult, settings: SimulationSettings | None = None,
             log=None) -> "SimResult":
    """Simulate a plan with the full free-floating dynamics, the joints driven by PD (13).

    Parameters
    ----------
    problem : Problem
        Supplies the robot, the target (for the clearance) and the partition (for S).
    plan : PlanResult
        Its samples ``t`` (K,), ``q`` (K, nq), ``v`` (K, nv) and optional ``tau_ff`` (K, n). The arm
        angles ``q[:, nqb:]`` and rates ``v[:, nb:]`` are tracked; the state starts at ``q[0]``,
        ``v[0]``; the simulation runs over [0, t[-1]] (a failed plan with a ``failure_time``
        inside it: to its first sample at or after that time). Samples from the first non-finite
        one on are ignored, and of samples with equal times the later one is used.
    settings : SimulationSettings, optional
        Gains, integrator and sampling; default ``SimulationSettings()``.
    log : callable, optional
        Sink of progress lines (``str``), written every ``settings.progress_every`` s of wall
        time while the simulation runs (none for a short one).

    Returns
    -------
    SimResult
        A failed result (``success=False``, status ``"simulation-failed"``) if the state becomes
        non-finite, the step size underflows or the step budget runs out (``max_steps``; for a
        failed plan ``failed_plan_max_steps``); its arrays then end at the last good sample.
        ``stats["wall_time"]`` is the simulation's own wall time, s.

    Raises
    ------
    InputError
        For bad settings or a plan whose arrays have the wrong shapes or decreasing times.
    """
    settings = SimulationSettings() if settings is None else settings
    if not isinstance(settings, SimulationSettings):
        raise InputError(f"simulation settings must be SimulationSettings, got {type(settings).__name__}")
    settings.validate()
    robot = problem.robot
    if robot.nq != robot.nqb + robot.n_phi:
        raise InputError(f"robot '{robot.name}': the simulator needs 1-DOF Euclidean arm joints (nq = nqb + n)")
    wall0 = time.perf_counter()
    t_p, q_p, v_p, ff, truncated = _clean_plan(robot, plan)
    t_planned, cut = (float(t_p[-1]) if t_p.size else 0.0), _failure_cut(plan, t_p)
    if cut is not None:
        t_p, q_p, v_p, ff = t_p[:cut], q_p[:cut], v_p[:cut], (ff[:cut] if ff is not None else None)
    if ff is None and settings.plan_feedforward == "inverse-dynamics" and t_p.size:
        ff = inverse_dynamics_feedforward(robot, t_p, q_p, v_p)
    if t_p.size == 0:
        return _failed_empty(robot, "the plan has no finite sample")
    ref = JointReference(t_p, q_p[:, robot.nqb:], v_p[:, robot.nb:], settings.interpolation)
    t_end = float(t_p[-1])
    progress = _Progress(log, str(plan.method), t_end, float(settings.progress_every)) if log is not None else None
    plant = _FreeFloatingPlant(robot, settings, ref, ff, t_p if ff is not None else None, q_p[0], progress)
    t_out = _output_times(t_end, settings.dt) if t_end > 0 else np.array([0.0])
    t_break = t_p[1:-1] if (ff is not None and settings.feedforward == "zoh") else np.zeros(0)
    y0 = plant.initial_state(q_p[0], v_p[0])
    budget = settings.max_steps if plan.success else min(settings.max_steps, settings.failed_plan_max_steps)
    if settings.integrator == "cvodes":
        run = integrate_compiled(robot, settings, ref, ff, t_p if ff is not None else None, q_p[0], v_p[0], t_out)
    else:
        run = integrate(plant, y0, t_out, t_break, replace(settings, max_steps=budget))
    if not run.success and not plan.success and settings.integrator != "cvodes" and run.n_steps + run.n_rejected >= budget:
        at = f" at t = {plan.failure_time:.6g} s" if plan.failure_time is not None else ""
        run.message += f" (failed_plan_max_steps, the step budget of a plan that failed{at}: {plan.status})"
    K = len(run.t)
    T_sim, Q, V = np.asarray(run.t), np.asarray(run.q).reshape(K, robot.nq), np.asarray(run.v).reshape(K, robot.nv)
    out = dict(sample_outputs(problem, T_sim, Q, V), **plant.applied_torques(T_sim, Q, V))
    wall = time.perf_counter() - wall0
    stats = dict(integrator=settings.integrator + (f" ({run.method})" if run.method else ""), n_steps=run.n_steps, n_rejected=run.n_rejected,
                 n_rhs=plant.n_rhs, wall_time=wall, integration_wall_time=run.wall_time,
                 real_time_ratio=(float(T_sim[-1]) / wall if wall > 0 else float("inf")))
    if run.success:
        msg = f"simulated {T_sim[-1]:.6g} s ({settings.integrator}, {run.n_steps} steps)"
        if truncated:
            msg += "; the plan's non-finite tail was ignored"
        status = STATUS_SUCCESS
    else:
        status, msg = STATUS_SIM_FAILED, run.message
    if cut is not None:
        msg += (f"; stopped at the failed plan's failure time t = {plan.failure_time:.6g} s "
                f"(its samples run to {t_planned:.6g} s)")
    return SimResult(success=run.success, status=status, message=msg, t=T_sim, q=Q, v=V, stats=stats, **out)


def _failed_empty(robot, message: str) -> SimResult:
    """A failed result without samples (the arrays have K = 0 rows and their usual columns)."""
    n, A = robot.n_phi, robot.n_arms
    dim = 2 if robot.planar else 3
    z = lambda *shape: np.zeros((0, *shape))  # noqa: E731
    return SimResult(success=False, status=STATUS_SIM_FAILED, message=message, t=z(), q=z(robot.nq),
                     v=z(robot.nv), base_pose=z(3 if robot.planar else 7), base_twist=z(robot.nb),
                     ee_positions=z(A, dim), ee_velocities=z(A, robot.task_dim), tau=z(n), momentum=z(6),
                     singularity_index=z(), gjm_index=z(A), target_clearance=z(), target_clearance_per_arm=z(A),
                     phi_ref=z(n), dphi_ref=z(n), stats={})
