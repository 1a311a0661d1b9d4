"""Target shapes for clearance: sphere (disc), box and cylinder, in the target's body frame.

Every shape is centred at the body origin (the target's centre of mass) with its axes along the
body axes; the cylinder's axis is body z. Sizes are in m. Each shape gives

* :meth:`Shape.surface_distance`: the exact signed distance of points to the surface (negative
  inside), numpy;
* :meth:`Shape.segment_distance`: the exact signed distance of segments to the solid, numpy,
  vectorized (the simulator's clearance metric);
* :meth:`Shape.segment_margins`: a few C¹ expressions, numpy or CasADi through
  :class:`~rlocp.dynamics.quantities.NumpyOps` / ``CasadiOps``, that are all ≥ 0 only if a
  segment keeps a clearance from the surface (the OCP's clearance constraint).

docs/targets.md states the conventions and the tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlocp.errors import InputError

#: Iterations of the golden-section search along a segment: the bracket shrinks to 0.618⁸⁰ ≈ 2e-17
#: of the segment, so the distance is exact to round-off (it is 1-Lipschitz in the point).
_GOLDEN_ITERATIONS = 80
#: ε in ρ = sqrt(x² + y² + ε²) of the cylinder's C¹ margin (m): keeps the derivative finite on the
#: axis, where the radial term is zero anyway; it overestimates ρ by < ε²/(2R).
_RHO_EPS = 1e-9
#: Floor on |b − a|² in the sphere's closest-point parameter (m²), as the OCP's form.
_DD_FLOOR = 1e-12


def _check_size(name: str, value) -> None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a positive number of m, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a positive number of m, got {value!r}")


def _closest_on_segment(p, a, b):
    """Closest point of [a, b] to p and its parameter; numpy, (..., dim)."""
    d = b - a
    dd = np.sum(d * d, axis=-1)
    num = np.sum((p - a) * d, axis=-1)
    s = np.divide(num, dd, out=np.zeros(np.broadcast(num, dd).shape), where=dd > 0)
    s = np.clip(s, 0.0, 1.0)
    return a + s[..., None] * d


def _components(x, n: int | None = None):
    """The components of a point as a list: x[i] of an SX/MX (dim,), or x[..., i] of an ndarray."""
    if isinstance(x, np.ndarray) or np.isscalar(x) or isinstance(x, (list, tuple)):
        x = np.asarray(x, dtype=float)
        return [x[..., i] for i in range(x.shape[-1] if n is None else n)]
    return [x[i] for i in range(x.numel() if n is None else n)]


class Shape:
    """The contract of a target shape (body frame, centred at the body origin, sizes in m).

    Subclasses are frozen dataclasses and implement:

    1. ``validate()`` → :class:`InputError` naming the bad field;
    2. ``size_vector()`` → ndarray of the dimensions, the layout of ``size`` in
       :meth:`segment_margins`;
    3. ``bounding_radius`` → radius of the smallest ball about the origin holding the shape, m;
    4. ``surface_distance(p)`` and ``_point_sq_excess(components, size, ops)`` (the squared
       distance of a point outside to the solid, C¹, 0 inside), which the sampled
       :meth:`segment_margins` uses;
    5. ``segment_margins`` may be overridden by an exact form (the sphere's; the box's with
       ``n_points=None``).

    ``segment_distance`` is shared: the signed distance of a point to a convex solid is a convex
    function, so along a segment it has one minimum, found by golden-section search.
    """

    def validate(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def size_vector(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def bounding_radius(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def dims(self) -> tuple[int, ...]:
        """Point dimensions the shape accepts (3; the sphere also 2, as a disc)."""
        return (3,)

    def surface_distance(self, p_body) -> np.ndarray:  # pragma: no cover - abstract
        """Signed distance of points to the surface, m, negative inside.

        Parameters
        ----------
        p_body : array_like, shape (..., 3)
            Points in the body frame, m.

        Returns
        -------
        ndarray, shape (...)
        """
        raise NotImplementedError

    def segment_distance(self, a, b) -> np.ndarray:
        """Exact signed distance of segments [a, b] to the solid, m.

        Positive: the Euclidean distance between the segment and the solid. Negative: the
        segment penetrates, and the value is the signed distance of its deepest point, i.e.
        ``min over the segment of surface_distance`` (minus the largest depth of a segment point
        below the surface). Both cases are the one formula ``min_s surface_distance(a + s(b − a))``.

        Parameters
        ----------
        a, b : array_like, shape (..., dim)
            Segment end points in the body frame, m; leading axes broadcast.

        Returns
        -------
        ndarray, shape (...)
        """
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        d = b - a
        g = (np.sqrt(5.0) - 1.0) / 2.0
        lo, hi = np.zeros(a.shape[:-1]), np.ones(a.shape[:-1])
        for _ in range(_GOLDEN_ITERATIONS):
            x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
            left = self.surface_distance(a + x1[..., None] * d) <= self.surface_distance(a + x2[..., None] * d)
            hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)  # convex: the minimum stays inside
        mid = self.surface_distance(a + (0.5 * (lo + hi))[..., None] * d)
        return np.minimum(mid, np.minimum(self.surface_distance(a), self.surface_distance(b)))

    def _point_sq_excess(self, comps, size, ops):  # pragma: no cover - abstract
        raise NotImplementedError

    def segment_margins(self, a, b, clearance, ops, size=None, n_points: int = 4) -> list:
        """C¹ expressions that are all ≥ 0 only if [a, b] keeps ``clearance`` from the surface.

        Box and cylinder: the squared distance of a point to the solid, ``g(p)``, is exact and C¹
        (a sum of squared clipped excesses). The segment is covered by ``n_points`` points at the
        midpoints of equal pieces, spaced ``δ = |b − a|/n_points``; the distance is 1-Lipschitz,
        so ``g(p_k) ≥ (clearance + δ/2)²`` for every k implies a distance ≥ ``clearance`` for the
        whole segment. Conservative by at most ``δ/2``: a segment at distance ≥ clearance + δ/2
        satisfies all margins. The sphere overrides this with its exact one-expression form.

        Parameters
        ----------
        a, b : ndarray, shape (..., dim), or casadi SX/MX, shape (dim,)
            Segment end points in the body frame, m.
        clearance : float or SX
            Required distance from the surface, m (a capsule's radius plus a margin).
        ops : NumpyOps or CasadiOps
        size : ndarray or SX, optional
            Replaces :meth:`size_vector` (same layout), e.g. NLP parameters.
        n_points : int
            Number of points on the segment (box and cylinder).

        Returns
        -------
        list
            ``n_points`` expressions in m² (numpy: arrays of shape (...); CasADi: scalars).
        """
        size = self.size_vector() if size is None else size
        A, B = _components(a, 3), _components(b, 3)
        D = [bi - ai for ai, bi in zip(A, B)]
        length = ops.sqrt(D[0] * D[0] + D[1] * D[1] + D[2] * D[2] + _DD_FLOOR)
        need = clearance + length / (2.0 * n_points)
        out = []
        for k in range(n_points):
            s = (k + 0.5) / n_points
            P = [ai + s * di for ai, di in zip(A, D)]
            out.append(self._point_sq_excess(P, size, ops) - need * need)
        return out


@dataclass(frozen=True)
class Sphere(Shape):
    """A ball (3-D) or disc (2-D) about the body origin.

    Attributes
    ----------
    radius : float
        Radius, m.
    """

    radius: float

    def validate(self) -> None:
        """Raise :class:`InputError` unless the radius is positive and finite."""
        _check_size("shape.radius", self.radius)

    def size_vector(self) -> np.ndarray:
        """``[radius]``, shape (1,), m."""
        return np.array([float(self.radius)])

    @property
    def bounding_radius(self) -> float:
        """The radius, m."""
        return float(self.radius)

    @property
    def dims(self) -> tuple[int, ...]:
        """2 (disc) or 3 (ball)."""
        return (2, 3)

    def surface_distance(self, p_body) -> np.ndarray:
        """``|p| − radius``, m; ``p_body`` shape (..., 2 or 3)."""
        return np.linalg.norm(np.asarray(p_body, dtype=float), axis=-1) - float(self.radius)

    def segment_distance(self, a, b) -> np.ndarray:
        """``|closest point of [a, b] to the centre| − radius`` (exact; see :meth:`Shape.segment_distance`)."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        c = _closest_on_segment(np.zeros(a.shape[-1]), a, b)
        return np.linalg.norm(c, axis=-1) - float(self.radius)

    def segment_margins(self, a, b, clearance, ops, size=None, n_points: int = 4) -> list:
        """One exact expression: ``|closest point of [a, b] to the centre|² − (R + clearance)²``.

        The closest-point parameter is clamped to [0, 1] (C¹ in a, b). ``a``, ``b`` may be 2-D
        (disc) or 3-D; ``n_points`` is ignored. See :meth:`Shape.segment_margins`.
        """
        R = self.size_vector()[0] if size is None else size[0]
        A, B = _components(a), _components(b)
        D = [bi - ai for ai, bi in zip(A, B)]
        dd = sum(x * x for x in D)
        num = -sum(ai * di for ai, di in zip(A, D))
        s = ops.fmin(ops.fmax(num / ops.fmax(dd, _DD_FLOOR), 0.0), 1.0)
        E = [ai + s * di for ai, di in zip(A, D)]
        need = R + clearance
        return [sum(e * e for e in E) - need * need]


@dataclass(frozen=True)
class Box(Shape):
    """A rectangular box ``|x| ≤ hx, |y| ≤ hy, |z| ≤ hz`` in the body frame.

    Attributes
    ----------
    half_extents : tuple of float
        Half side lengths (hx, hy, hz), m.
    """

    half_extents: tuple[float, float, float]

    def validate(self) -> None:
        """Raise :class:`InputError` unless there are 3 positive, finite half extents."""
        try:
            h = np.asarray(self.half_extents, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"shape.half_extents must be 3 numbers (m), got {self.half_extents!r}") from None
        if h.shape != (3,):
            raise InputError(f"shape.half_extents must have 3 entries, got shape {h.shape}")
        for i, v in enumerate(h):
            _check_size(f"shape.half_extents[{i}]", v)

    def size_vector(self) -> np.ndarray:
        """``[hx, hy, hz]``, shape (3,), m."""
        return np.asarray(self.half_extents, dtype=float)

    @property
    def bounding_radius(self) -> float:
        """Half the diagonal, m."""
        return float(np.linalg.norm(self.size_vector()))

    def surface_distance(self, p_body) -> np.ndarray:
        """Exact signed distance to the box surface, m; ``p_body`` shape (..., 3)."""
        q = np.abs(np.asarray(p_body, dtype=float)) - self.size_vector()
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return outside + np.minimum(np.max(q, axis=-1), 0.0)

    def _point_sq_excess(self, comps, size, ops):
        # Σ max(|p_i| − h_i, 0)², written as max(p_i − h_i, 0)² + max(−p_i − h_i, 0)² (h_i > 0)
        return sum(ops.fmax(x - size[i], 0.0) ** 2 + ops.fmax(-x - size[i], 0.0) ** 2
                   for i, x in enumerate(comps))

    def segment_margins(self, a, b, clearance, ops, size=None, n_points: int | None = 4) -> list:
        """The sampled form of :meth:`Shape.segment_margins` (``n_points`` points, default), or
        with ``n_points=None`` one exact expression: the squared distance of [a, b] to the box
        minus clearance².

        Exact form: along the segment, ``G(s) = Σ_i max(±x_i(s) − h_i, 0)²`` is convex, C¹ and
        piecewise quadratic; each axis is below, inside or above its slab. Its minimum over
        [0, 1] is at s = 0, s = 1, or at the stationary point of one of the 26 quadratics of an
        axis pattern with at least one active axis (clamped to [0, 1]): where G' = 0 inside a
        piece, and at a breakpoint where G' = 0, the neighbouring piece's quadratic has its
        stationary point there (the term that switches has value and slope 0). The expression
        is the minimum of G over these 28 candidates, minus ``clearance²``: zero tolerance. It is
        C¹ in (a, b) wherever the closest point of the segment is unique (the gradient is
        ∂G/∂(a, b) at the minimizer, Danskin); a segment parallel to a face at its minimum
        distance has a kink there, as every exact segment–box distance does (the sampled form is
        C¹ everywhere). Inside the box it is ``−clearance²`` (no depth).

        Its cost (CasADi instructions for one segment, measured): 1 133 for the value, 3 555 with
        the Jacobian, 13 671 for the Hessian of the Lagrangian, against 169 / 445 / 729 for the
        4 sampled margins.

        Parameters and returns as :meth:`Shape.segment_margins`; ``n_points`` None: the exact form.
        """
        if n_points is not None:
            return super().segment_margins(a, b, clearance, ops, size=size, n_points=n_points)
        h = self.size_vector() if size is None else size
        A, B = _components(a, 3), _components(b, 3)
        D = [bi - ai for ai, bi in zip(A, B)]

        def G(s):
            return self._point_sq_excess([ai + s * di for ai, di in zip(A, D)], h, ops)

        # per axis: (numerator, denominator) of G_p'(s) = 0 for the states below, inside, above
        states = [((D[i] * (A[i] + h[i]), D[i] * D[i]), None, (D[i] * (A[i] - h[i]), D[i] * D[i]))
                  for i in range(3)]
        best = ops.fmin(G(0.0), G(1.0))
        for i0 in range(3):
            for i1 in range(3):
                for i2 in range(3):
                    active = [st for st in (states[0][i0], states[1][i1], states[2][i2]) if st is not None]
                    if not active:
                        continue
                    num = sum(n for n, _ in active)
                    den = sum(d for _, d in active)
                    s = ops.fmin(ops.fmax(-num / ops.fmax(den, _DD_FLOOR), 0.0), 1.0)
                    best = ops.fmin(best, G(s))
        return [best - clearance * clearance]


@dataclass(frozen=True)
class Cylinder(Shape):
    """A solid circular cylinder about body z: ``x² + y² ≤ R²``, ``|z| ≤ h``.

    Attributes
    ----------
    radius : float
        Radius R, m.
    half_length : float
        Half length h along body z, m.
    """

    radius: float
    half_length: float

    def validate(self) -> None:
        """Raise :class:`InputError` unless radius and half length are positive and finite."""
        _check_size("shape.radius", self.radius)
        _check_size("shape.half_length", self.half_length)

    def size_vector(self) -> np.ndarray:
        """``[radius, half_length]``, shape (2,), m."""
        return np.array([float(self.radius), float(self.half_length)])

    @property
    def bounding_radius(self) -> float:
        """``sqrt(R² + h²)``, m."""
        return float(np.hypot(self.radius, self.half_length))

    def surface_distance(self, p_body) -> np.ndarray:
        """Exact signed distance to the cylinder's surface, m; ``p_body`` shape (..., 3)."""
        p = np.asarray(p_body, dtype=float)
        q = np.stack([np.hypot(p[..., 0], p[..., 1]) - float(self.radius),
                      np.abs(p[..., 2]) - float(self.half_length)], axis=-1)
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return outside + np.minimum(np.max(q, axis=-1), 0.0)

    def _point_sq_excess(self, comps, size, ops):
        x, y, z = comps
        rho = ops.sqrt(x * x + y * y + _RHO_EPS ** 2)
        return (ops.fmax(rho - size[0], 0.0) ** 2 + ops.fmax(z - size[1], 0.0) ** 2
                + ops.fmax(-z - size[1], 0.0) ** 2)


SHAPES = (Sphere, Box, Cylinder)
