"""Explicit Runge–Kutta integration on the robot's configuration manifold.

Two pieces, both used only by :mod:`rlocp.simulation.simulator`:

- **Charts of the base.** The Pinocchio configuration of a planar root, ``(x, y, cos θ, sin θ)``,
  and of a free flyer, ``(p, quaternion)``, are not vector spaces. The integrator works on chart
  coordinates ``s_b`` instead: the planar chart ``(x, y, θ)`` is global (θ is not wrapped), and the
  free-flyer chart is ``(p, u)`` with the attitude ``R = R_a · exp([u]×)`` about an anchor ``R_a``
  that is moved to the current attitude after every accepted step (so |u| stays one step's
  rotation, far from the chart's singularity at |u| = 2π). In both, ``ṗ = R·v_lin`` (Pinocchio's
  root velocity is in the base frame) and ``u̇ = J_r(u)⁻¹·ω``. An RK method applied to the chart
  ODE keeps its order (a Runge–Kutta–Munthe-Kaas scheme).
- **Butcher tableaux as data** (``TABLEAUX``) and one driver, :func:`integrate`, for the fixed-step
  and the embedded adaptive methods. Both land exactly on every breakpoint (with zero-order-hold
  feedforward, the plan's samples, where the torque jumps). The fixed-step method also lands on
  the output samples; the adaptive one steps over them and records them by its dense output.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


# --- charts of the base -------------------------------------------------------------------------
class PlanarChart:
    """Global chart ``(x, y, θ)`` of Pinocchio's planar joint ``q = (x, y, cos θ, sin θ)``."""

    ns = 3

    def from_q(self, qb: np.ndarray) -> np.ndarray:
        return np.array([qb[0], qb[1], math.atan2(qb[3], qb[2])])

    def to_q(self, sb: np.ndarray) -> np.ndarray:
        return np.array([sb[0], sb[1], math.cos(sb[2]), math.sin(sb[2])])

    def eval(self, sb: np.ndarray, vb: np.ndarray, rate_out: np.ndarray) -> np.ndarray:
        """Write ``ṡ_b`` for the root velocity ``vb`` (base frame) into ``rate_out``; return ``q_b``."""
        c, s = math.cos(sb[2]), math.sin(sb[2])
        rate_out[0] = c * vb[0] - s * vb[1]
        rate_out[1] = s * vb[0] + c * vb[1]
        rate_out[2] = vb[2]
        return (sb[0], sb[1], c, s)

    def reanchor(self, sb: np.ndarray) -> bool:
        """Planar chart is global: nothing to do. Returns whether the chart changed."""
        return False


def _hat(u: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def right_jacobian_inverse(u: np.ndarray) -> np.ndarray:
    """``J_r(u)⁻¹`` of SO(3), with ``u̇ = J_r(u)⁻¹ ω`` for ``R = R_a exp([u]×)`` and body rate ω."""
    th2 = float(u @ u)
    U = _hat(u)
    if th2 < 1e-12:
        coef = 1.0 / 12.0 + th2 / 720.0
    else:
        th = math.sqrt(th2)
        coef = 1.0 / th2 - (1.0 + math.cos(th)) / (2.0 * th * math.sin(th))
    return np.eye(3) + 0.5 * U + coef * (U @ U)


class FreeFlyerChart:
    """Chart ``(p, u)`` of a free flyer ``q = (p, quaternion xyzw)`` about an anchor rotation."""

    ns = 6

    def __init__(self, qb: np.ndarray):
        self.R_anchor = pin.Quaternion(np.asarray(qb[3:7], dtype=float)).normalized().matrix()

    def from_q(self, qb: np.ndarray) -> np.ndarray:
        self.R_anchor = pin.Quaternion(np.asarray(qb[3:7], dtype=float)).normalized().matrix()
        return np.concatenate([qb[:3], np.zeros(3)])

    def _rotation(self, u: np.ndarray) -> np.ndarray:
        return self.R_anchor @ pin.exp3(u)

    def to_q(self, sb: np.ndarray) -> np.ndarray:
        quat = pin.Quaternion(self._rotation(sb[3:6])).normalized()
        return np.concatenate([sb[:3], quat.coeffs()])

    def eval(self, sb: np.ndarray, vb: np.ndarray, rate_out: np.ndarray) -> np.ndarray:
        R = self._rotation(sb[3:6])
        rate_out[:3] = R @ vb[:3]
        rate_out[3:6] = right_jacobian_inverse(sb[3:6]) @ vb[3:6]
        return np.concatenate([sb[:3], pin.Quaternion(R).normalized().coeffs()])

    def reanchor(self, sb: np.ndarray) -> bool:
        """Move the anchor to the attitude of ``sb`` and zero its rotation part (in place)."""
        if not np.any(sb[3:6]):
            return False
        R = self._rotation(sb[3:6])
        self.R_anchor = pin.Quaternion(R).normalized().matrix()  # re-orthonormalized
        sb[3:6] = 0.0
        return True


def chart_for(robot, q0: np.ndarray):
    """The base chart of ``robot``: :class:`PlanarChart` or :class:`FreeFlyerChart`."""
    return PlanarChart() if robot.planar else FreeFlyerChart(np.asarray(q0[: robot.nqb], dtype=float))


# --- Butcher tableaux ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Tableau:
    """An explicit Runge–Kutta method.

    Attributes
    ----------
    A : ndarray, shape (s, s)
        Strictly lower-triangular stage coefficients.
    b : ndarray, shape (s,)
        Weights of the propagated solution.
    c : ndarray, shape (s,)
        Stage times as fractions of the step.
    order : int
        Order of the propagated solution.
    e : ndarray, shape (s,) or None
        ``b − b̂`` of the embedded lower-order solution (adaptive methods), else None.
    fsal : bool
        Whether the last stage is the derivative at the new point (first same as last).
    P : ndarray, shape (s, d) or None
        Dense output: ``y(t + θh) = y + h·Σ_j K_j·Σ_i P[j, i]·θ^(i+1)`` (adaptive methods).
    """

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    order: int
    e: np.ndarray | None = None
    fsal: bool = False
    P: np.ndarray | None = None

    @property
    def adaptive(self) -> bool:
        return self.e is not None


_RK4 = Tableau(A=np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]], dtype=float),
               b=np.array([1, 2, 2, 1]) / 6.0, c=np.array([0, 0.5, 0.5, 1.0]), order=4)

# Dormand & Prince (1980), the 5(4) pair of scipy's RK45 and MATLAB's ode45
_DP_A = np.array([
    [0, 0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0]])
_DP5 = Tableau(A=_DP_A, b=_DP_A[6].copy(), c=np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1]), order=5,
               e=_DP_A[6] - np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200,
                                      187 / 2100, 1 / 40]),
               fsal=True,
               # Hairer's 4th-order continuous extension, as in scipy's RK45
               P=np.array([
                   [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
                   [0, 0, 0, 0],
                   [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
                   [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
                   [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
                   [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
                   [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]]))

#: Integrators by the name used in :class:`~rlocp.simulation.SimulationSettings`.
TABLEAUX: dict[str, Tableau] = {"rk4": _RK4, "dopri5": _DP5}


# --- driver -------------------------------------------------------------------------------------
@dataclass
class IntegrationRun:
    """What :func:`integrate` returns: ``t`` (s), ``q``, ``v`` at the output times, and counters."""

    success: bool
    message: str
    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    v: list = field(default_factory=list)
    n_steps: int = 0
    n_rejected: int = 0
    wall_time: float = 0.0
    method: str = ""
    """The compiled plant's multistep method (``"bdf"`` or ``"adams"``), else empty."""


def _rk_step(f, tab: Tableau, rows: list, t: float, y: np.ndarray, h: float, k0: np.ndarray | None):
    """One step; returns (y_new, error vector or None, stage derivatives K of shape (s, ny)).

    ``rows[i]`` is ``tab.A[i, :i]``; ``k0`` is the known derivative at (t, y), if any.
    """
    s = len(tab.c)
    K = np.empty((s, y.size))
    K[0] = f(t, y) if k0 is None else k0
    yi = y
    for i in range(1, s):
        yi = y + (h * rows[i]) @ K[:i]
        K[i] = f(t + tab.c[i] * h, yi)
    y_new = yi if tab.fsal else y + (h * tab.b) @ K  # with FSAL, b = A[-1]: the last stage input
    err = (h * tab.e) @ K if tab.adaptive else None
    return y_new, err, K


def integrate(plant, y0: np.ndarray, t_out: np.ndarray, t_break: np.ndarray, settings) -> IntegrationRun:
    """Integrate ``plant`` from ``t_out[0]`` to ``t_out[-1]`` and record the state at ``t_out``.

    The fixed-step method lands on every output and breakpoint, with steps of at most
    ``settings.step``. The adaptive method steps freely and records the outputs by its dense
    output; it lands only on the breakpoints, where the right-hand side may change its form (the
    zero-order-hold feedforward).

    Parameters
    ----------
    plant : callable ``f(t, y) -> ẏ`` with ``chart``, ``ns``, ``set_segment`` and ``configuration``
        The ODE of :class:`~rlocp.simulation.simulator._FreeFloatingPlant`.
    y0 : ndarray, shape (ny,)
        Initial chart state.
    t_out : ndarray, shape (K,)
        Increasing output times in s, from the start to the end time.
    t_break : ndarray, shape (B,)
        Breakpoints in s inside (t_out[0], t_out[-1]) (may be empty).
    settings : SimulationSettings
        ``integrator``, ``step``, ``rtol``, ``atol``, ``max_step``, ``max_steps``.

    Returns
    -------
    IntegrationRun
        ``success`` False with a message if the state became non-finite, the step size
        underflowed or ``max_steps`` was exceeded; the samples then stop at the last good output.
    """
    wall0 = time.perf_counter()
    tab = TABLEAUX[settings.integrator]
    rows = [tab.A[i, :i].copy() for i in range(len(tab.c))]
    run = IntegrationRun(success=True, message="")
    chart, ns = plant.chart, plant.ns
    rtol, atol = float(settings.rtol), float(settings.atol)
    y = np.array(y0, dtype=float)
    t_out = np.asarray(t_out, dtype=float)
    tol = 1e-12 * max(1.0, abs(float(t_out[-1])))
    # the segments between which the right-hand side is smooth (fixed steps also stop at outputs)
    ends = np.union1d(t_out[1:], t_break) if not tab.adaptive else np.union1d(t_out[-1:], t_break)
    ends = ends[ends > t_out[0] + tol]
    i_out = 1

    def record(t, y):
        run.t.append(float(t))
        run.q.append(plant.configuration(y))
        run.v.append(y[ns:].copy())

    def fail(msg):
        run.success, run.message = False, msg
        run.wall_time = time.perf_counter() - wall0
        return run

    record(t_out[0], y)
    h_adapt = None
    t = float(t_out[0])
    for t_b in ends.tolist():
        plant.set_segment(t)
        k0 = None
        if not tab.adaptive:
            n_sub = max(1, int(math.ceil((t_b - t) / settings.step - 1e-9)))
            h, t_a = (t_b - t) / n_sub, t
            for i in range(n_sub):
                y, _, _ = _rk_step(plant, tab, rows, t, y, h, None)
                t = t_b if i == n_sub - 1 else t_a + (i + 1) * h
                run.n_steps += 1
                chart.reanchor(y[: chart.ns])
                if not math.isfinite(float(y.sum())):
                    return fail(f"the state became non-finite at t = {t:.6g} s")
            while i_out < len(t_out) and t_out[i_out] <= t_b + tol:
                record(t_out[i_out], y)
                i_out += 1
            continue
        if h_adapt is None:
            h_adapt = _initial_step(plant, tab, t, y, settings)
        while t < t_b:
            if run.n_steps + run.n_rejected >= settings.max_steps:
                return fail(f"more than {settings.max_steps} steps before t = {t_b:.6g} s")
            h = min(h_adapt, settings.max_step)
            last = t + h >= t_b - tol
            if last:
                h = t_b - t
            if h <= 1e-12 * max(1.0, abs(t)):
                return fail(f"the step size underflowed at t = {t:.6g} s")
            y_new, err, K = _rk_step(plant, tab, rows, t, y, h, k0)
            r = err / (atol + rtol * np.maximum(np.abs(y), np.abs(y_new)))
            en = math.sqrt(float(r @ r) / r.size)  # RMS norm of the scaled error
            if not math.isfinite(en):
                en = math.inf
            if en > 1.0:
                run.n_rejected += 1
                k0 = K[0]
                h_adapt = h * max(0.2, 0.9 * en ** (-1.0 / tab.order)) if math.isfinite(en) else h * 0.2
                continue
            t_new = t_b if last else t + h
            run.n_steps += 1
            if not math.isfinite(float(y_new.sum())):
                return fail(f"the state became non-finite at t = {t_new:.6g} s")
            if i_out < len(t_out) and t_out[i_out] <= t_new + tol:
                Q = (h * K.T) @ tab.P  # dense output in the current chart, before re-anchoring
                while i_out < len(t_out) and t_out[i_out] <= t_new + tol:
                    th = (t_out[i_out] - t) / h
                    record(t_out[i_out], y_new if th >= 1.0 - 1e-12 else
                           y + Q @ np.cumprod(np.full(tab.P.shape[1], th)))  # Σ_i Q_i θ^(i+1)
                    i_out += 1
            factor = 5.0 if en == 0 else min(5.0, max(0.2, 0.9 * en ** (-1.0 / tab.order)))
            if not last or h >= h_adapt:  # a step shortened to hit t_b says nothing about h
                h_adapt = h * factor
            t, y = t_new, y_new
            k0 = K[-1] if tab.fsal else None
            if chart.reanchor(y[: chart.ns]):
                k0 = None
    run.wall_time = time.perf_counter() - wall0
    return run


def _initial_step(f, tab: Tableau, t: float, y: np.ndarray, settings) -> float:
    """First step size from the scale of y and ẏ (Hairer, Nørsett & Wanner, II.4)."""
    scale = settings.atol + settings.rtol * np.abs(y)
    f0 = f(t, y)
    d0 = float(np.sqrt(np.mean((y / scale) ** 2)))
    d1 = float(np.sqrt(np.mean((f0 / scale) ** 2)))
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    f1 = f(t + h0, y + h0 * f0)
    d2 = float(np.sqrt(np.mean(((f1 - f0) / scale) ** 2))) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** (1.0 / (tab.order + 1))
    return min(100 * h0, h1, settings.max_step)
