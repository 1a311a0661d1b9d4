"""The PD law's joint reference: φ_d(t), φ̇_d(t) interpolated through a plan's joint samples.

:class:`JointReference` is what the simulator's PD law (13) tracks
(:mod:`rlocp.simulation.simulator`); docs/simulation.md compares its interpolation modes.
"""

from __future__ import annotations

import bisect

import numpy as np


class JointReference:
    """Piecewise-polynomial φ_d(t), φ̇_d(t) through a plan's joint samples.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Strictly increasing sample times, s.
    phi : ndarray, shape (K, n)
        Joint angles at the samples, rad.
    dphi : ndarray, shape (K, n)
        Joint rates at the samples, rad/s.
    mode : {"quintic", "hermite", "linear"}
        ``"quintic"``: quintic Hermite through the angles, the planned rates and accelerations
        estimated from the rates (second-order differences), so φ_d is C² and the PD torque has
        no kinks at the samples. ``"hermite"``: cubic Hermite through angles and rates (C¹).
        ``"linear"``: angles and rates each interpolated linearly. φ̇_d is the derivative of
        φ_d except for ``"linear"``.
        Outside [t[0], t[-1]] the end values are held.
    """

    def __init__(self, t: np.ndarray, phi: np.ndarray, dphi: np.ndarray, mode: str = "quintic"):
        if mode not in ("quintic", "hermite", "linear"):
            raise ValueError(f"unknown interpolation {mode!r}")
        self.t = np.asarray(t, dtype=float)
        self._t_list = self.t.tolist()
        phi, dphi = np.asarray(phi, dtype=float), np.asarray(dphi, dtype=float)
        K, n = phi.shape
        self.n = n
        # [φ_d, φ̇_d](s) = Σ_i s^i · CD[k, i] on interval k, with s = (t − t_k)/h_k in [0, 1]
        CD = np.zeros((max(K - 1, 1), 6, 2 * n))
        if K == 1:
            CD[0, 0, :n] = phi[0]
            self._h = [1.0]
        else:
            h = np.diff(self.t)[:, None]
            p0, p1, m0, m1 = phi[:-1], phi[1:], h * dphi[:-1], h * dphi[1:]  # slopes in s
            C = CD[:, :, :n]
            if mode == "quintic":
                acc = _sample_accelerations(self.t, dphi)
                a0, a1 = h * h * acc[:-1], h * h * acc[1:]
                C[:, 0], C[:, 1], C[:, 2] = p0, m0, 0.5 * a0
                C[:, 3] = 10 * (p1 - p0) - 6 * m0 - 4 * m1 - 1.5 * a0 + 0.5 * a1
                C[:, 4] = -15 * (p1 - p0) + 8 * m0 + 7 * m1 + 1.5 * a0 - a1
                C[:, 5] = 6 * (p1 - p0) - 3 * (m0 + m1) - 0.5 * a0 + 0.5 * a1
            elif mode == "hermite":
                C[:, 0], C[:, 1] = p0, m0
                C[:, 2] = 3 * (p1 - p0) - 2 * m0 - m1
                C[:, 3] = 2 * (p0 - p1) + m0 + m1
            if mode == "linear":
                C[:, 0], C[:, 1] = p0, p1 - p0
                CD[:, 0, n:], CD[:, 1, n:] = dphi[:-1], dphi[1:] - dphi[:-1]
            else:
                for i in range(5):  # the derivative, d/dt = (1/h) d/ds
                    CD[:, i, n:] = (i + 1) * C[:, i + 1] / h
            self._h = h[:, 0].tolist()
        self._CD = CD
        self._k = 0  # last interval, a hint for the next look-up

    def stacked(self, t: float) -> np.ndarray:
        """``[φ_d; φ̇_d]`` at time ``t`` (s), shape (2n,), rad and rad/s."""
        tl, k = self._t_list, self._k
        if not (tl[k] <= t < tl[k + 1] if k + 1 < len(tl) else False):
            k = min(max(bisect.bisect_right(tl, t) - 1, 0), len(self._h) - 1)
            self._k = k
        s = (t - tl[k]) / self._h[k]
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        s2 = s * s
        return np.array((1.0, s, s2, s2 * s, s2 * s2, s2 * s2 * s)) @ self._CD[k]

    def pieces(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The polynomial pieces in force at times ``t`` (M,), s: their start times (M,) in s, the
        inverse lengths (M,) in 1/s and coefficients (M, 6, 2n), with ``[φ_d; φ̇_d](t) =
        Σ_i s^i CD[i]`` and ``s = (t − t_k)/h_k`` (clamped to [0, 1] by :meth:`stacked` only)."""
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self._h) - 1)
        return self.t[k], 1.0 / np.asarray(self._h)[k], self._CD[k]

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """φ_d (rad) and φ̇_d (rad/s) at time ``t`` (s), each shape (n,)."""
        r = self.stacked(t)
        return r[: self.n], r[self.n:]

    def eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """φ_d and φ̇_d at many times, each shape (len(t), n) (vectorized :meth:`stacked`)."""
        t = np.asarray(t, dtype=float).ravel()
        t_k, inv_h, CD = self.pieces(t)
        s = np.clip((t - t_k) * inv_h, 0.0, 1.0)
        out = np.einsum("mi,mij->mj", s[:, None] ** np.arange(6), CD)
        return out[:, : self.n], out[:, self.n:]


def _sample_accelerations(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """φ̈ at the samples from the rates: the slope of the parabola through three neighbouring
    samples (second order on a non-uniform grid), one-sided at the ends. Shape (K, n)."""
    K = len(t)
    if K == 2:
        a = (v[1] - v[0]) / (t[1] - t[0])
        return np.stack([a, a])
    out = np.empty_like(v)
    h0 = (t[1:-1] - t[:-2])[:, None]
    h1 = (t[2:] - t[1:-1])[:, None]
    out[1:-1] = (-h1 / (h0 * (h0 + h1))) * v[:-2] + ((h1 - h0) / (h0 * h1)) * v[1:-1] + (h0 / (h1 * (h0 + h1))) * v[2:]
    for end, (i0, i1, i2) in ((0, (0, 1, 2)), (K - 1, (K - 1, K - 2, K - 3))):
        d1, d2 = t[i1] - t[i0], t[i2] - t[i0]
        # derivative at t[i0] of the parabola through the three samples nearest the end
        out[end] = (-(d1 + d2) / (d1 * d2)) * v[i0] + (d2 / (d1 * (d2 - d1))) * v[i1] - (d1 / (d2 * (d2 - d1))) * v[i2]
    return out
