"""The integrator of the heuristic plans: a commutator-free Lie-group RK4 over a chain of segments.

The configuration, base pose included, is integrated on its manifold with ``pinocchio.integrate``
by the 4th-order commutator-free Lie-group method :data:`CF4`, from the problem's start pose at
rest. On the Euclidean joint angles it is exactly classical RK4.

The result is sampled on the uniform grid ``0, sample_dt, 2·sample_dt, …`` plus every segment
boundary, T and, on failure, the failure time. When a point turns irregular
(:meth:`rlocp.planners.segment.Segment.regular`: the normalized singularity index falls below
``singularity_threshold``, det H^d changes sign within a segment, or the GJM cannot be
inverted), integration stops. The failure time is located by bisection on a partial step to
1e-6 s, and the result has ``success=False``, ``status="singular"`` and the time in its message.
No exception is raised for a singular plan.
"""

from __future__ import annotations

import time
from typing import Callable, NamedTuple, Sequence

import numpy as np
import pinocchio as pin

from rlocp.dynamics.numeric import NumericModel
from rlocp.planners.segment import Rates, Segment, SegmentSpec
from rlocp.results import STATUS_MISSED, STATUS_SINGULAR, STATUS_SUCCESS, PlanResult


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
    """Integrate a chain of segments from the problem's start pose at rest (module docstring).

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
        Stop as singular when the normalized index (:mod:`rlocp.planners.segment`) < threshold.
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

