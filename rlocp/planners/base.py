"""Shared machinery of the heuristic planners: segments, the Lie-group integrator, the result.

Contract (every planner in :mod:`rlocp.planners`)
-------------------------------------------------
A planner is registered under its name in :mod:`rlocp.registry`, built as ``Planner(settings)``
and called as ``Planner(settings).run(problem) -> PlanResult``. ``settings`` is the planner's
frozen settings dataclass (``Planner.settings_class``); ``None`` means "the problem's settings for
this method if it configures them, else :meth:`Planner.default_settings`".

A plan is a chain of *segments* (one for ``task-level`` and ``strategy-a``, one per leg for
``strategy-b``, one per stage for ``strategy-c``). A segment maps the time and configuration to
joint rates φ̇ (the paper's planners are resolved-rate laws); the base follows from momentum
conservation with zero momentum, ``ẋ_b = −Hb⁻¹·Hbm·φ̇``. The configuration, base pose included,
is integrated on its manifold with ``pinocchio.integrate`` by the 4th-order commutator-free
Lie-group method :data:`CF4`. On the Euclidean joint angles it is exactly classical RK4.

The result is sampled on the uniform grid ``0, sample_dt, 2·sample_dt, …`` plus every segment
boundary, T and, on failure, the failure time. The result carries the paper's singularity index
S (14) of the segment's dependent matrix (H̃bh^d for task-level segments, H̃bm^d for joint-level
ones). Singularity is judged on the normalized index

    s = (S(H^d) / S(H))^(1/na),   S(A) = sqrt(det(A·Aᵀ)),

with H the whole reactionless matrix of the segment (H̃bh or H̃bm) and na its number of rows (1
planar, 3 spatial). Since H·Hᵀ = H^d·H^dᵀ + H^i·H^iᵀ, s lies in [0, 1]. It is dimensionless (the
same threshold serves robots of any size) and, unlike S(H̃bh^d), it has no poles where the GJM
is singular. When s falls below
``singularity_threshold``, when det H^d changes sign within a segment, or when the GJM cannot be
inverted, integration stops. The failure time is located by bisection on a partial step to
1e-6 s, and the result has ``success=False``, ``status="singular"`` and the time in its message.
No exception is raised for a singular plan: only bad input raises :class:`rlocp.errors.InputError`.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np
import pinocchio as pin

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, base_twist
from rlocp.errors import InputError
from rlocp.results import STATUS_MISSED, STATUS_SINGULAR, STATUS_SUCCESS, PlanResult

#: Default lower bound on the normalized index s = (S(H^d)/S(H))^(1/na) below which a plan stops.
#: In the paper's model s is 0.45 at the start pose for ωE1 dependent and never below 0.23 on the
#: regular plans; in III-C it reaches 0.01 (S ≈ 1.1 kg·m²) 0.02 s before S = 0 (docs/planners.md).
DEFAULT_SINGULARITY_THRESHOLD = 0.01
#: Default integrator step, s (the paper's plans reach their targets to ~1e-12 m with it).
DEFAULT_STEP = 0.1
#: Default sampling interval of the returned plan, s.
DEFAULT_SAMPLE_DT = 0.1


class LieTableau(NamedTuple):
    """A commutator-free Lie-group Runge–Kutta method (Celledoni, Marthinsen & Owren, 2003).

    Stage i is ``Y_i = y ⊕ h·(w·F) ⊕ h·(w'·F) ⊕ …`` for the weight rows ``stages[i]`` (applied left to
    right), where ``F_j = f(t + c_j·h, Y_j)`` are velocities in the local frame and ``⊕`` is
    ``pinocchio.integrate``. The step is ``y ⊕ h·(u·F) ⊕ h·(u'·F)`` for the rows of ``update``.
    """

    c: tuple[float, ...]
    stages: tuple[tuple[tuple[float, ...], ...], ...]
    update: tuple[tuple[float, ...], ...]


#: CF4: 4th order, 4 stages, 2 exponentials in the update; on a vector space it is RK4. Pinocchio's
#: ``q ⊕ v = q·exp(v)`` takes body-frame velocities (right action); the exponentials are listed in
#: the order they act in time: the update first moves by (3F1 + 2F2 + 2F3 − F4)/12, then by
#: (−F1 + 2F2 + 2F3 + 3F4)/12.
CF4 = LieTableau(
    c=(0.0, 0.5, 0.5, 1.0),
    stages=((),
            ((0.5, 0.0, 0.0, 0.0),),
            ((0.0, 0.5, 0.0, 0.0),),
            ((0.5, 0.0, 0.0, 0.0), (-0.5, 0.0, 1.0, 0.0))),
    update=((3 / 12, 2 / 12, 2 / 12, -1 / 12), (-1 / 12, 2 / 12, 2 / 12, 3 / 12)),
)


class Rates(NamedTuple):
    """A segment's law evaluated at one (t, q).

    Attributes
    ----------
    v : ndarray, shape (nv,)
        Generalized velocity: Pinocchio root velocity (base frame) then φ̇ (rad/s).
    xh : ndarray, shape (m,)
        EE task velocities ẋ_h = Jg·φ̇ in world axes (planar: vx, vy, ω per arm).
    S : float
        The segment's singularity index (14), S(H^d).
    ratio : float
        The normalized index (S(H^d)/S(H))^(1/na) in [0, 1] (see the module docstring).
    ok : bool
        False when a matrix could not be inverted or a rate is not finite.
    sign : float
        Sign of det of the segment's square dependent matrix (0 when it is not square). A change
        of sign within a segment means the plan stepped across a singularity.
    """

    v: np.ndarray
    xh: np.ndarray
    S: float
    ratio: float
    ok: bool = True
    sign: float = 0.0


class Segment(ABC):
    """One piece of a plan, active on ``[t0, t1]``.

    Parameters
    ----------
    nm : NumericModel
        Evaluator of the matrices (its partition is the segment's, if any).
    t0, t1 : float
        Start and end time, s.
    label : str
        Short description for messages (``"stage 2 (joint level)"``).
    """

    def __init__(self, nm: NumericModel, t0: float, t1: float, label: str):
        self.nm, self.t0, self.t1, self.label = nm, float(t0), float(t1), label
        #: Sign of the dependent matrix's determinant at the segment start (set by the engine).
        self.sign0: float | None = None

    @abstractmethod
    def joint_rates(self, t: float, terms: dict) -> tuple[np.ndarray, np.ndarray, float, float, float]:
        """At time ``t`` (s), from the matrices ``terms`` of NumericModel.terms: φ̇ (n,), ẋ_h (m,),
        S(H^d), S(H) and the sign of det H^d (0 if H^d is not square)."""

    def evaluate(self, t: float, q: np.ndarray) -> Rates:
        """The law at ``(t, q)``, with the base velocity from momentum conservation."""
        terms = self.nm.terms(q)
        try:
            dphi, xh, S, S_full, sign = self.joint_rates(t, terms)
        except np.linalg.LinAlgError:
            return Rates(np.full(self.nm.model.nv, np.nan), np.full(len(self.nm.robot.task_names), np.nan),
                         0.0, 0.0, False)
        # ν_b = T·ẋ_b with ẋ_b = −Hb⁻¹·Hbm·φ̇: the same as NumericModel.base_velocity, one evaluation
        v = np.concatenate([terms["T"] @ base_twist(terms["Hb"], terms["Hbm"], dphi, NumpyOps), dphi])
        na = len(self.nm.robot.base_angular)
        ratio = (S / S_full) ** (1.0 / na) if S_full > 0 else np.nan
        ok = bool(np.all(np.isfinite(v)) and np.all(np.isfinite(xh)) and np.isfinite(ratio))
        return Rates(v, xh, float(S), float(ratio), ok, float(sign))

    def end_error(self, q: np.ndarray) -> float:
        """Distance of ``q`` at the segment end from the values the segment's profile ends at,
        max over the profiled coordinates (m or rad); 0 for a segment without a profile."""
        return 0.0

    #: Name of the segment's dependent matrix in messages (H̃bh^d for task-level, H̃bm^d for joint-level).
    dependent_matrix: str = "H^d"

    def regular(self, r: Rates, threshold: float) -> bool:
        """True if ``r`` is finite, its normalized index is ≥ threshold and det H^d kept the sign it
        had at the segment start."""
        return bool(r.ok and r.ratio >= threshold and (self.sign0 is None or r.sign == self.sign0))

    def irregularity(self, r: Rates, threshold: float) -> str:
        """What made ``r`` irregular (:meth:`regular`), in one clause for the failure message: the
        conditions that hold, of a matrix that cannot be inverted, a sign change of det H^d, and
        the normalized index below ``threshold``."""
        dm = self.dependent_matrix
        if not r.ok:
            return f"the GJM or {dm} could not be inverted (a rate is not finite)"
        why = []
        if self.sign0 is not None and r.sign != self.sign0:
            why.append(f"det {dm} changed sign: S passed through 0 within a step" + (
                f", although the normalized index stayed at or above the threshold {threshold:g} "
                f"({r.ratio:.3g} after the crossing)" if r.ratio >= threshold else ""))
        if r.ratio < threshold:
            why.append(f"the normalized index fell below the threshold {threshold:g} to "
                       f"{_distinct(r.ratio, threshold)} (S = {r.S:.3g})")
        return " and ".join(why) or "regular"


def _distinct(x: float, ref: float) -> str:
    """``x`` with enough significant digits to differ from ``ref`` when shown (at most 12)."""
    for digits in range(3, 13):
        text = f"{x:.{digits}g}"
        if float(text) != ref:
            return text
    return repr(x)


def square_sign(A: np.ndarray) -> float:
    """Sign of det A for a square A, else 0."""
    return float(np.sign(np.linalg.det(A))) if A.shape[0] == A.shape[1] else 0.0


def solve_gjm(Jg: np.ndarray, xh: np.ndarray) -> np.ndarray:
    """Joint rates ``φ̇ = Jg⁻¹·ẋ_h`` (5)–(8); the least-squares pseudo-inverse when Jg is not square.

    Raises ``numpy.linalg.LinAlgError`` for an exactly singular square Jg (the engine then stops).
    """
    if Jg.shape[0] == Jg.shape[1]:
        return np.linalg.solve(Jg, xh)
    return np.linalg.lstsq(Jg, xh, rcond=None)[0]


def dependent_rates(Hd: np.ndarray, Hi: np.ndarray, x_i: np.ndarray, xi_dot: np.ndarray | None,
                    exact: bool) -> np.ndarray:
    """Dependent rates from the reactionless constraint ``Hd·x_d + Hi·x_i = 0``.

    ``exact``: (11), ``x_d = −Hd⁻¹·Hi·x_i`` (Hd square). Otherwise (15)–(17) as model-notes reads
    them: ``x_d = −Hd⁺·Hi·x_i + (E − Hd⁺·Hd)·ξ̇``.
    """
    if exact:
        return -np.linalg.solve(Hd, Hi @ x_i)
    Hd_pinv = np.linalg.pinv(Hd)
    out = -Hd_pinv @ (Hi @ x_i)
    if xi_dot is not None:
        out = out + (np.eye(Hd.shape[1]) - Hd_pinv @ Hd) @ xi_dot
    return out


# --- helpers shared by the planners ---------------------------------------------------------
def task_coordinates(nm: NumericModel, q: np.ndarray) -> np.ndarray:
    """EE task coordinates in ``robot.task_names`` order, shape (m,).

    Planar: per arm the position (m) and the world angle of the last link (rad). Spatial: the
    position, then zeros for the angular entries (angular rates have no coordinate; a profile on
    them uses zero displacement).
    """
    P, R = nm.ee_poses(q)
    robot = nm.robot
    out = []
    for k in range(robot.n_arms):
        if robot.planar:
            out.extend([P[k, 0], P[k, 1], np.arctan2(R[k][1, 0], R[k][0, 0])])
        else:
            out.extend([*P[k], 0.0, 0.0, 0.0])
    return np.array(out)


def translational_names(robot) -> tuple[str, ...]:
    """The linear task-velocity names (``vE1x, vE1y, vE2x, vE2y`` planar): strategy A's independents."""
    return tuple(n for n in robot.task_names if n.startswith("v"))


def wrap_angle(a):
    """Angle(s) wrapped to (−π, π], rad."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


# --- the engine -------------------------------------------------------------------------------
@dataclass(frozen=True)
class SegmentSpec:
    """An internal recipe for one segment, built when the plan reaches its start.

    Attributes
    ----------
    end_time : float
        Segment end time, s.
    build : callable
        ``build(t0, q0, xh0, v0) -> Segment`` from the start time (s), configuration (nq,), task
        velocities (m,) and generalized velocity (nv,) at the segment start.
    label : str
        Description for messages.
    """

    end_time: float
    build: Callable[[float, np.ndarray, np.ndarray, np.ndarray], Segment]
    label: str


def _cf4_step(model, seg: Segment, t: float, q: np.ndarray, h: float, F1: Rates,
              threshold: float) -> tuple[np.ndarray, Rates | None, bool]:
    """One CF4 step; returns ``(q_new, rates at q_new, ok)``. ``ok`` is False if a stage or the new
    point was irregular; the rates are then those of the irregular evaluation (for the message)."""
    F = [F1.v]
    for i in range(1, 4):
        Y = q
        for row in CF4.stages[i]:
            Y = pin.integrate(model, Y, h * sum(w * f for w, f in zip(row, F) if w))
        r = seg.evaluate(t + CF4.c[i] * h, Y)
        if not seg.regular(r, threshold):
            return q, r, False
        F.append(r.v)
    q_new = q
    for row in CF4.update:
        q_new = pin.integrate(model, q_new, h * sum(w * f for w, f in zip(row, F)))
    r = seg.evaluate(t + h, q_new)
    return q_new, r, seg.regular(r, threshold)


def integrate_plan(problem, method: str, specs: Sequence[SegmentSpec], step: float, sample_dt: float,
                   threshold: float, targets: Callable[[NumericModel, np.ndarray, np.ndarray], dict] | None = None,
                   end_tolerance: float = 1e-4) -> PlanResult:
    """Integrate a chain of segments from the problem's start pose at rest; see the module contract.

    Parameters
    ----------
    problem : Problem
    method : str
        Registry name for the result.
    specs : sequence of SegmentSpec
        Segments in time order; the first starts at t = 0, each next one where the last ended.
    step : float
        Largest integrator step, s. Each sample interval is split into equal steps ≤ ``step``.
    sample_dt : float
        Output sampling interval, s.
    threshold : float
        Stop as singular when the normalized index (module docstring) < threshold.
    targets : callable, optional
        ``targets(nm, q_T, xh_T) -> dict`` of terminal statistics added to ``stats``.
    end_tolerance : float
        Largest accepted distance (m or rad) between a segment's end state and its profile's end
        values; beyond it the result is ``status="missed"`` (an inaccurate integration, never
        silently returned as a success).
    """
    wall0 = time.perf_counter()
    robot = problem.robot
    model = robot.model
    nm0 = NumericModel(robot)
    q = problem.q0.copy()
    t = 0.0
    v_prev, xh_prev = np.zeros(robot.nv), np.zeros(len(robot.task_names))
    ts, qs, vs, xs, Ss, ratios = [], [], [], [], [], []
    n_steps, failure, message, end_errors = 0, None, "", []

    def record(tk, qk, r):
        ts.append(tk), qs.append(qk.copy()), vs.append(r.v.copy()), xs.append(r.xh.copy())
        Ss.append(r.S), ratios.append(r.ratio)

    for j, spec in enumerate(specs):
        seg = spec.build(t, q, xh_prev, v_prev)
        r = seg.evaluate(t, q)
        seg.sign0 = r.sign if r.ok else None
        if j > 0:  # the boundary sample carries the new segment's law
            ts.pop(), qs.pop(), vs.pop(), xs.pop(), Ss.pop(), ratios.pop()
        if not seg.regular(r, threshold):
            record(t, q, r)
            failure = t
            message = f"{spec.label}: singular at its start, t = {t:.2f} s: {seg.irregularity(r, threshold)}"
            break
        record(t, q, r)
        grid = np.arange(t, spec.end_time, sample_dt)
        grid = np.append(grid[grid < spec.end_time - 1e-9 * max(1.0, spec.end_time)], spec.end_time)
        for t_next in grid[1:]:
            n_sub = max(1, int(np.ceil((t_next - t) / step - 1e-9)))
            h = (t_next - t) / n_sub
            for _ in range(n_sub):
                q_new, r_new, ok = _cf4_step(model, seg, t, q, h, r, threshold)
                n_steps += 1
                if not ok:
                    failure, q, r, r_bad = _locate_failure(model, seg, t, q, h, r, r_new, threshold)
                    break
                t, q, r = t + h, q_new, r_new
            if failure is not None:
                record(failure, q, r)
                message = (f"{spec.label}: singular at t = {failure:.2f} s: {seg.irregularity(r_bad, threshold)}; "
                           f"the plan stops at the last regular point (S = {r.S:.3g}, normalized {r.ratio:.3g})")
                break
            t = float(t_next)  # remove round-off drift
            record(t, q, r)
        if failure is not None:
            break
        end_errors.append(seg.end_error(q))
        v_prev, xh_prev = r.v, r.xh

    stats = {"integrator": "CF4 (commutator-free Lie-group RK4)", "step": float(step), "n_steps": n_steps,
             "sample_dt": float(sample_dt), "singularity_threshold": float(threshold),
             "segments": [s.label for s in specs],
             "segment_end_times": [float(s.end_time) for s in specs],
             "min_singularity_index": float(np.nanmin(Ss)) if Ss else None,
             "min_normalized_singularity_index": float(np.nanmin(ratios)) if ratios else None,
             "segment_end_errors": end_errors, "end_error_tolerance": float(end_tolerance)}
    if failure is None:
        status, success = STATUS_SUCCESS, True
        message = f"planned to T = {t:g} s"
        worst = int(np.argmax(end_errors))
        if end_errors[worst] > end_tolerance:
            status, success = STATUS_MISSED, False
            message = (f"{specs[worst].label} ended {end_errors[worst]:.2e} from its targets, above the "
                       f"tolerance {end_tolerance:g}: inaccurate integration (joint rates up to "
                       f"{np.abs(np.array(vs)[:, robot.nb:]).max():.3g} rad/s; reduce the step, or avoid "
                       f"a near-singular GJM)")
        if targets is not None:
            stats.update(targets(nm0, q, xs[-1]))
    else:
        status, success = STATUS_SINGULAR, False
    stats["wall_time"] = time.perf_counter() - wall0
    return PlanResult(method=method, success=success, status=status, message=message,
                      t=np.array(ts), q=np.array(qs), v=np.array(vs), task_velocities=np.array(xs),
                      singularity_index=np.array(Ss), failure_time=failure, stats=stats)


def _locate_failure(model, seg: Segment, t: float, q: np.ndarray, h: float, r0: Rates, r_bad: Rates,
                    threshold: float, tol: float = 1e-6) -> tuple[float, np.ndarray, Rates, Rates]:
    """Bisect the partial step ``h' ∈ [0, h]`` after which the plan turns singular.

    ``r_bad`` is the irregular evaluation of the full step. Returns the failure time (s), the
    configuration and the law there (the last regular point), and the irregular evaluation of the
    shortest failing partial step (what triggered the stop, :meth:`Segment.irregularity`).
    """
    lo, hi = 0.0, h
    q_lo, r_lo = q, r0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        q_mid, r_mid, ok = _cf4_step(model, seg, t, q, mid, r0, threshold)
        if ok:
            lo, q_lo, r_lo = mid, q_mid, r_mid
        else:
            hi, r_bad = mid, r_mid
    return t + lo, q_lo, r_lo, r_bad


def grapple_errors(problem) -> Callable[[NumericModel, np.ndarray, np.ndarray], dict]:
    """Terminal statistics of a plan against the moving grapple points at T.

    Returns a callable giving ``planned_position_error`` (m) and ``planned_velocity_error`` (m/s),
    max over arms, and the per-arm values; from the integrated configuration and the planned ẋ_h.
    """
    def stats(nm: NumericModel, q: np.ndarray, xh: np.ndarray) -> dict:
        dim, k = problem.target.dim, problem.robot.task_dim
        P, _ = nm.ee_poses(q)
        goal_p = problem.target.grapple_positions(problem.T, problem.T)
        goal_v = problem.target.grapple_velocities(problem.T, problem.T)
        ep = np.linalg.norm(P[:, :dim] - goal_p, axis=1)
        vel = np.array([xh[a * k: a * k + dim] for a in range(problem.robot.n_arms)])
        ev = np.linalg.norm(vel - goal_v, axis=1)
        return {"planned_position_error": float(ep.max()), "planned_velocity_error": float(ev.max()),
                "planned_position_errors": ep.tolist(), "planned_velocity_errors": ev.tolist()}
    return stats


class Planner:
    """Base of the heuristic planners; see the module contract.

    Parameters
    ----------
    settings : settings dataclass or None
        An instance of ``settings_class``. None: the problem's own settings for this method, else
        :meth:`default_settings`.
    """

    #: The settings dataclass of the planner.
    settings_class: type = type(None)
    #: Registry name (set by :func:`rlocp.registry.register`).
    name: str = ""

    def __init__(self, settings=None):
        if settings is not None and type(settings) is not self.settings_class:
            raise InputError(f"{self.name} expects {self.settings_class.__name__} settings, "
                             f"got {type(settings).__name__}")
        self.settings = settings

    @classmethod
    def default_settings(cls, problem=None):
        """Settings used when the problem configures none: the dataclass defaults, which the
        planner completes from the problem (partition, grapple points at T, T)."""
        return cls.settings_class()

    def resolve_settings(self, problem):
        """The settings this run uses (see the class parameters)."""
        if self.settings is not None:
            return self.settings
        return problem.settings_for(self.name) or self.default_settings(problem)

    def run(self, problem) -> PlanResult:
        """Plan on ``problem``; validates the settings first (bad input raises InputError).

        Returns
        -------
        PlanResult
            Sampled plan; ``status="singular"`` with ``failure_time`` when it turned singular.
        """
        s = self.resolve_settings(problem)
        s.validate(problem)
        return integrate_plan(problem, self.name, self.segments(problem, s), s.step, s.sample_dt,
                              s.singularity_threshold, targets=grapple_errors(problem),
                              end_tolerance=0.1 * problem.tolerances.position)

    def segments(self, problem, settings) -> list[SegmentSpec]:
        """The plan's segments for validated ``settings``."""
        raise NotImplementedError

