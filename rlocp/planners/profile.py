"""The point-to-point velocity profile (12) of the paper, with its τ² typo fixed.

For one coordinate moving from ``x_I`` to ``x_F`` in a segment of duration ``T`` with end
velocities ``ẋ_I`` and ``ẋ_F`` and zero end accelerations, the paper's eq. (12) reads, with the
τ² coefficient corrected to ``3b`` (../shared/model-notes.md; as printed the coordinate does not
reach ``x_F``)::

    ẋ(τ) = a + 3b·τ² + 4c·τ³ + 5d·τ⁴,        τ = (t − t0)/T ∈ [0, 1]
    a = ẋ_I,  e = (x_F − x_I)/T
    b = 10e − (6ẋ_I + 4ẋ_F),  c = −15e + (8ẋ_I + 7ẋ_F),  d = 6e − (3ẋ_I + 3ẋ_F)

Its integral is the quintic ``x(τ) = x_I + T·(aτ + bτ³ + cτ⁴ + dτ⁵)``, which gives ``x(1) = x_F``,
``ẋ(1) = ẋ_F`` and ``ẍ(0) = ẍ(1) = 0`` exactly. The same profile drives task coordinates (task-level
planners) and joint angles (joint-level stages of the hybrid planner).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QuinticProfile:
    """Profile (12) for several coordinates over one segment ``[t0, t0 + duration]``.

    Attributes
    ----------
    t0 : float
        Segment start time, s.
    duration : float
        Segment duration ``T``, s, > 0.
    x_start, x_end : ndarray, shape (k,)
        Start and end values of the k coordinates (m or rad).
    v_start, v_end : ndarray, shape (k,)
        Start and end rates (m/s or rad/s).
    """

    t0: float
    duration: float
    x_start: np.ndarray
    x_end: np.ndarray
    v_start: np.ndarray
    v_end: np.ndarray

    def __post_init__(self):
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"profile duration must be positive, got {self.duration}")
        for name in ("x_start", "x_end", "v_start", "v_end"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float).ravel())

    @property
    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, c, d)`` of (12), each shape (k,), in the coordinate's rate units."""
        e = (self.x_end - self.x_start) / self.duration
        vi, vf = self.v_start, self.v_end
        a = vi
        b = 10.0 * e - (6.0 * vi + 4.0 * vf)
        c = -15.0 * e + (8.0 * vi + 7.0 * vf)
        d = 6.0 * e - (3.0 * vi + 3.0 * vf)
        return a, b, c, d

    def _tau(self, t: float) -> float:
        return float(np.clip((t - self.t0) / self.duration, 0.0, 1.0))

    def position(self, t: float) -> np.ndarray:
        """Coordinates at time ``t`` (s), shape (k,); clamped to the segment."""
        tau = self._tau(t)
        a, b, c, d = self.coefficients
        return self.x_start + self.duration * (a * tau + b * tau**3 + c * tau**4 + d * tau**5)

    def velocity(self, t: float) -> np.ndarray:
        """Rates (12) at time ``t`` (s), shape (k,); clamped to the segment."""
        tau = self._tau(t)
        a, b, c, d = self.coefficients
        return a + 3.0 * b * tau**2 + 4.0 * c * tau**3 + 5.0 * d * tau**4

    def acceleration(self, t: float) -> np.ndarray:
        """Second derivative at time ``t`` (s), shape (k,), per s."""
        tau = self._tau(t)
        _, b, c, d = self.coefficients
        return (6.0 * b * tau + 12.0 * c * tau**2 + 20.0 * d * tau**3) / self.duration
