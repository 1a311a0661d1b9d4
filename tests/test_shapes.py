"""Target shapes: signed distances and the OCP's C¹ margins against a numeric closest-point computation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from rlocp.dynamics.quantities import CasadiOps, NumpyOps
from rlocp import InputError
from rlocp.models import Box, Cylinder, Sphere

SHAPES = [Sphere(0.45), Box((0.3, 0.5, 0.2)), Cylinder(0.35, 0.55)]
IDS = ["sphere", "box", "cylinder"]


def _project(shape, p):
    """Closest point of the solid to p, by the shape's geometry (not its distance formula)."""
    if isinstance(shape, Sphere):
        n = np.linalg.norm(p)
        return p if n <= shape.radius else p * shape.radius / n
    if isinstance(shape, Box):
        return np.clip(p, -np.asarray(shape.half_extents), np.asarray(shape.half_extents))
    rho = np.hypot(p[0], p[1])
    scale = 1.0 if rho <= shape.radius else shape.radius / rho
    return np.array([p[0] * scale, p[1] * scale, np.clip(p[2], -shape.half_length, shape.half_length)])


def _depth(shape, p):
    """Distance from an inside point to the surface: the nearest face."""
    if isinstance(shape, Sphere):
        return shape.radius - np.linalg.norm(p)
    if isinstance(shape, Box):
        return float(np.min(np.asarray(shape.half_extents) - np.abs(p)))
    return min(shape.radius - np.hypot(p[0], p[1]), shape.half_length - abs(p[2]))


def _reference_point(shape, p):
    q = _project(shape, p)
    d = float(np.linalg.norm(p - q))
    return d if d > 0 else -_depth(shape, p)


def _reference_segment(shape, a, b):
    """min over s of the signed distance: dense samples, then a bounded scalar search."""
    f = lambda s: _reference_point(shape, a + s * (b - a))  # noqa: E731
    s = np.linspace(0.0, 1.0, 401)
    vals = np.array([f(x) for x in s])
    k = int(np.argmin(vals))
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    return min(float(res.fun), float(vals.min()))


def _random_segments(rng, shape, n):
    scale = 1.6 * shape.bounding_radius
    return rng.uniform(-scale, scale, size=(n, 3)), rng.uniform(-scale, scale, size=(n, 3))


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_surface_distance_equals_closest_point_distance(shape):
    rng = np.random.default_rng(1)
    p = rng.uniform(-1.5 * shape.bounding_radius, 1.5 * shape.bounding_radius, size=(300, 3))
    ref = np.array([_reference_point(shape, x) for x in p])
    assert np.abs(shape.surface_distance(p) - ref).max() < 1e-12
    assert (ref < 0).any() and (ref > 0).any()


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_segment_distance_equals_numeric_closest_point(shape):
    rng = np.random.default_rng(2)
    a, b = _random_segments(rng, shape, 60)
    got = shape.segment_distance(a, b)
    ref = np.array([_reference_segment(shape, x, y) for x, y in zip(a, b)])
    # the bounded scalar search stops at |Δs| ~ 1e-8 (its sqrt(eps) floor): got is never above it
    assert np.all(got <= ref + 1e-12)
    assert np.abs(got - ref).max() < 1e-7
    assert (ref < 0).any() and (ref > 0).any()
    # vectorized over leading axes: the same numbers in a (3, 20) layout
    assert np.array_equal(shape.segment_distance(a.reshape(3, 20, 3), b.reshape(3, 20, 3)), got.reshape(3, 20))


def _margins_numpy(shape, a, b, clearance, n_points):
    return np.array(shape.segment_margins(a, b, clearance, NumpyOps, n_points=n_points))


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_segment_margins_are_conservative_within_their_tolerance(shape):
    """All margins ≥ 0 ⇒ the segment keeps the clearance; a segment clearance + δ/2 away
    (δ = |b − a|/n_points; 0 for the sphere) satisfies all of them."""
    rng = np.random.default_rng(3)
    a, b = _random_segments(rng, shape, 400)
    clearance, n_points = 0.07, 4
    ref = np.array([_reference_segment(shape, x, y) for x, y in zip(a, b)])
    ok = (_margins_numpy(shape, a, b, clearance, n_points) >= 0).all(axis=0)
    assert np.all(ref[ok] >= clearance - 1e-9)
    slack = 0.0 if isinstance(shape, Sphere) else np.linalg.norm(b - a, axis=1) / (2 * n_points)
    far = ref >= clearance + slack + 1e-9
    assert np.all(ok[far])
    assert ok.any() and (~ok).any()
    if isinstance(shape, Sphere):  # exact: |closest point|² − (R + clearance)²
        s = np.linspace(0.0, 1.0, 100001)
        sq = np.array([np.min(np.sum((x + s[:, None] * (y - x)) ** 2, axis=1)) for x, y in zip(a[:60], b[:60])])
        got = _margins_numpy(shape, a[:60], b[:60], clearance, n_points)[0] + (shape.radius + clearance) ** 2
        assert np.all(got <= sq + 1e-15)  # a closest point, not above any sample
        assert np.abs(got - sq).max() < 1e-9  # dense samples are 5e-6 apart in s: |Δ|² ≤ 1e-10


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_segment_margins_casadi_equal_numpy_and_are_differentiable(shape):
    """The same code with CasadiOps gives SX whose values equal NumpyOps' and whose gradient
    matches central differences (C¹); ``size`` as a parameter gives the shape's own numbers."""
    A, B, c = ca.SX.sym("a", 3), ca.SX.sym("b", 3), ca.SX.sym("c")
    size = ca.SX.sym("size", shape.size_vector().size)
    m_fixed = ca.vertcat(*shape.segment_margins(A, B, c, CasadiOps, n_points=3))
    m_param = ca.vertcat(*shape.segment_margins(A, B, c, CasadiOps, size=size, n_points=3))
    f = ca.Function("f", [A, B, c, size], [m_fixed, m_param, ca.jacobian(m_param, ca.vertcat(A, B))])
    rng = np.random.default_rng(4)
    a, b = _random_segments(rng, shape, 40)
    num = _margins_numpy(shape, a, b, 0.05, 3)
    for k in range(len(a)):
        fixed, param, jac = (np.asarray(x) for x in f(a[k], b[k], 0.05, shape.size_vector()))
        assert np.abs(fixed.ravel() - num[:, k]).max() < 1e-12
        assert np.abs(param.ravel() - num[:, k]).max() < 1e-12
        x0, h = np.concatenate([a[k], b[k]]), 1e-6
        fd = np.zeros_like(jac)
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            hi = _margins_numpy(shape, (x0 + e)[:3], (x0 + e)[3:], 0.05, 3)
            lo = _margins_numpy(shape, (x0 - e)[:3], (x0 - e)[3:], 0.05, 3)
            fd[:, j] = (hi - lo) / (2 * h)
        assert np.abs(jac - fd).max() < 1e-6 * max(1.0, np.abs(jac).max())


def test_size_parameter_replaces_the_dimensions():
    rng = np.random.default_rng(5)
    a, b = _random_segments(rng, Box((0.4, 0.4, 0.4)), 30)
    for small, big in ((Box((0.2, 0.3, 0.1)), Box((0.4, 0.5, 0.3))), (Cylinder(0.2, 0.3), Cylinder(0.4, 0.1)),
                       (Sphere(0.2), Sphere(0.5))):
        via_size = np.array(small.segment_margins(a, b, 0.01, NumpyOps, size=big.size_vector()))
        assert np.array_equal(via_size, np.array(big.segment_margins(a, b, 0.01, NumpyOps)))
        assert not np.array_equal(via_size, np.array(small.segment_margins(a, b, 0.01, NumpyOps)))


def test_disc_margins_accept_planar_points():
    disc = Sphere(0.5)
    a, b = np.array([[1.0, -1.0], [0.2, 0.0]]), np.array([[1.0, 1.0], [0.3, 0.0]])
    m = np.array(disc.segment_margins(a, b, 0.1, NumpyOps))[0]
    assert m == pytest.approx([1.0 - 0.36, 0.04 - 0.36], abs=1e-15)
    assert disc.segment_distance(a, b) == pytest.approx([0.5, -0.3], abs=1e-15)
    A, B = ca.SX.sym("a", 2), ca.SX.sym("b", 2)
    f = ca.Function("f", [A, B], [disc.segment_margins(A, B, 0.1, CasadiOps)[0]])
    assert float(f(a[0], b[0])) == pytest.approx(m[0], abs=1e-15)


def test_bounding_radius_holds_the_shape():
    rng = np.random.default_rng(6)
    for shape in SHAPES:
        d = rng.normal(size=(500, 3))
        p = d / np.linalg.norm(d, axis=1, keepdims=True) * (shape.bounding_radius + 1e-9)
        assert np.all(shape.surface_distance(p) >= 0)


@pytest.mark.parametrize("shape, field", [(Sphere(-1.0), "shape.radius"), (Sphere(float("nan")), "shape.radius"),
                                          (Box((0.1, 0.0, 0.2)), "shape.half_extents[1]"),
                                          (Box((0.1, 0.2)), "shape.half_extents"),
                                          (Cylinder(0.3, float("nan")), "shape.half_length"),
                                          (Cylinder("a", 0.3), "shape.radius")])
def test_bad_sizes_name_the_field(shape, field):
    with pytest.raises(InputError) as err:
        shape.validate()
    assert field in str(err.value) and "\n" not in str(err.value)


def test_exact_box_margin_is_the_squared_segment_distance():
    """``Box.segment_margins(n_points=None)``: max(distance, 0)² − clearance², against the numeric
    closest point; SX equals numpy, and its gradient matches central differences where the
    closest point is unique (not on the first five segments, parallel to a face, where the
    exact distance has a kink)."""
    box = Box((0.3, 0.5, 0.2))
    rng = np.random.default_rng(7)
    a, b = _random_segments(rng, box, 120)
    a[:5, 0] = b[:5, 0] = 0.45  # segments parallel to a face: a flat minimum
    ref = np.array([max(_reference_segment(box, x, y), 0.0) for x, y in zip(a, b)])
    got = np.array(box.segment_margins(a, b, 0.05, NumpyOps, n_points=None))[0]
    assert np.abs(got - (ref ** 2 - 0.05 ** 2)).max() < 1e-9
    assert (ref == 0).any() and (ref > 0).any()
    A, B = ca.SX.sym("a", 3), ca.SX.sym("b", 3)
    e = box.segment_margins(A, B, 0.05, CasadiOps, n_points=None)[0]
    f = ca.Function("f", [A, B], [e, ca.jacobian(e, ca.vertcat(A, B))])
    h = 1e-6
    for k in range(30):
        val, jac = (np.asarray(x).ravel() for x in f(a[k], b[k]))
        assert abs(val[0] - got[k]) < 1e-12
        if k < 5:
            continue
        x0 = np.concatenate([a[k], b[k]])
        fd = []
        for j in range(6):
            e_j = np.zeros(6)
            e_j[j] = h
            hi = box.segment_margins((x0 + e_j)[:3], (x0 + e_j)[3:], 0.05, NumpyOps, n_points=None)[0]
            lo = box.segment_margins((x0 - e_j)[:3], (x0 - e_j)[3:], 0.05, NumpyOps, n_points=None)[0]
            fd.append((hi - lo) / (2 * h))
        assert np.abs(jac - np.array(fd)).max() < 1e-6


def _random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize("shape", SHAPES[1:], ids=IDS[1:])
def test_base_box_clearance_against_a_dense_grid(shape):
    """The start check's box–shape clearance (min over the base box of the shape's signed
    distance) against a dense grid of the base box's points, at random poses, apart and
    overlapping."""
    from rlocp.dynamics.clearance import box_clearance  # noqa: PLC0415
    rng = np.random.default_rng(8)
    h = np.array([0.3, 0.2, 0.25])
    g = np.linspace(-1.0, 1.0, 41)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3) * h
    step = float(np.linalg.norm(2 * h / 40)) / 2  # every box point is this close to a grid point
    signs = []
    for _ in range(8):
        Rb, R = _random_rotation(rng), _random_rotation(rng)
        pb, c = rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.2, 0.2, 3) + rng.choice([0.0, 0.9]) * rng.normal(size=3)
        got = box_clearance(h, pb, Rb, shape, c, R)
        brute = float(np.min(shape.surface_distance((pb + grid @ Rb.T - c) @ R)))
        if brute > 0:  # apart: exact (L-BFGS-B on a C¹ convex function)
            assert got <= brute + 1e-9 and brute - got <= step
        else:  # overlapping: the depth to about 1e-4 m (derivative-free refinement)
            assert got < 0 and abs(got - brute) <= step + 1e-4
        signs.append(got > 0)
    assert any(signs) and not all(signs)
