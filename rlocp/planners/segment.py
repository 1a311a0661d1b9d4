"""A plan's segment: the resolved-rate law of one piece of a heuristic plan, and its checks.

A segment maps the time and configuration to joint rates φ̇ (the paper's planners are
resolved-rate laws); the base follows from momentum conservation with zero momentum,
``ẋ_b = −Hb⁻¹·Hbm·φ̇`` (:meth:`Segment.evaluate`). The law carries the paper's singularity index
S (14) of the segment's dependent matrix (H̃bh^d for task-level segments, H̃bm^d for joint-level
ones). Singularity is judged on the normalized index s = (S(H^d) / S(H))^(1/na) in [0, 1]
(:func:`rlocp.dynamics.singularity.normalized_index`), with H the whole reactionless matrix of the
segment (H̃bh or H̃bm). A point is regular (:meth:`Segment.regular`) while s ≥
``singularity_threshold``, det H^d keeps the sign it had at the segment start, and the GJM can be
inverted.

:mod:`rlocp.planners.lie_integrator` integrates a chain of segments; :mod:`rlocp.planners.base`
states the planners' contract.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, base_twist
from rlocp.dynamics.singularity import normalized_index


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
        ratio = normalized_index(S, S_full, len(self.nm.robot.base_angular))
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

