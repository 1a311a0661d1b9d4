"""Distances between the arms' links and the target: segments/capsules against a disc/sphere.

Every link of an arm is the straight segment between two consecutive frames of
``Arm.link_frames``, swept by a ball of radius ``Arm.link_radius`` (a capsule; radius 0 is a plain
segment, the planar model's links). The target is its shape (``target.shape``: a disc (planar), a
sphere, a box or a cylinder, :mod:`rlocp.models.shapes`) at its pose at each sample time
(``target.poses``). The *clearance* of a link is its distance to the target's surface: positive
outside, zero touching, negative inside (minus the depth of its deepest point,
:meth:`Shape.segment_distance`). For a sphere the pose's rotation does not matter and the
clearance is computed about the centre alone (:func:`capsule_ball_clearance`).

The grasping end of each arm, the last ``Arm.tip_length`` m of its last link (never more than half
of it, :func:`tip_cut_fraction`), touches the grapple point at capture, so it can be left out of
the clearance (``arms_target_clearance(..., tip_lengths, grasping)``); the rest of the last link
and every other link always count in full. The simulator leaves it out while the arm is grasping
(:func:`grasping_mask`).

All functions are vectorized over leading axes, so one call scores every link at every sample.
They work in any dimension (2 for the disc, 3 for the sphere).
"""

from __future__ import annotations

import numpy as np

from rlocp.models.shapes import Shape, Sphere


def closest_point_on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Point of the segment [a, b] nearest to p.

    Parameters
    ----------
    p, a, b : ndarray, shape (..., dim)
        Query point and segment end points in m; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., dim)
        ``a + s (b − a)`` with ``s`` in [0, 1] the clamped projection parameter. A degenerate
        segment (a = b) returns a.
    """
    from rlocp.models.shapes import _closest_on_segment  # noqa: PLC0415  (one definition)
    return _closest_on_segment(*(np.asarray(x, dtype=float) for x in (p, a, b)))


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance from p to the segment [a, b].

    Parameters
    ----------
    p, a, b : ndarray, shape (..., dim)
        Point and segment end points in m; leading axes broadcast.

    Returns
    -------
    ndarray, shape (...)
        Distance in m, ≥ 0.
    """
    return np.linalg.norm(np.asarray(p, dtype=float) - closest_point_on_segment(p, a, b), axis=-1)


def capsule_ball_clearance(a: np.ndarray, b: np.ndarray, center: np.ndarray, radius: float,
                           link_radius: float = 0.0) -> np.ndarray:
    """Signed clearance between a capsule (segment [a, b] of radius ``link_radius``) and a ball.

    The ball is a disc in 2-D or a sphere in 3-D. The value is the distance between the two
    surfaces when they are apart and minus the penetration depth when they overlap:
    ``dist(center, [a, b]) − radius − link_radius``. It is exact for both the separated and the
    overlapping case because the closest point of the segment to the centre is the deepest one.

    Parameters
    ----------
    a, b : ndarray, shape (..., dim)
        Segment end points in m.
    center : ndarray, shape (dim,) or (..., dim)
        Centre of the disc/sphere in m.
    radius : float
        Disc/sphere radius in m, ≥ 0.
    link_radius : float
        Capsule radius in m, ≥ 0 (0: a plain segment).

    Returns
    -------
    ndarray, shape (...)
        Clearance in m; negative means the link is inside the target.
    """
    return point_segment_distance(center, a, b) - float(radius) - float(link_radius)


def polyline_ball_clearance(points: np.ndarray, center: np.ndarray, radius: float,
                            link_radius: float = 0.0) -> np.ndarray:
    """Clearance of every segment of a polyline (an arm's chain of links) from a disc/sphere.

    Parameters
    ----------
    points : ndarray, shape (..., n_points, dim)
        Consecutive frame positions along the chain in m (n_points ≥ 2); segment ``i`` joins
        ``points[..., i, :]`` and ``points[..., i + 1, :]``.
    center : ndarray, shape (dim,)
        Target centre in m.
    radius : float
        Target radius in m.
    link_radius : float
        Capsule radius of every link in m.

    Returns
    -------
    ndarray, shape (..., n_points − 1)
        Clearance of each segment in m.
    """
    P = np.asarray(points, dtype=float)
    if P.shape[-2] < 2:
        raise ValueError(f"a polyline needs at least 2 points, got {P.shape[-2]}")
    return capsule_ball_clearance(P[..., :-1, :], P[..., 1:, :], np.asarray(center, dtype=float),
                                  radius, link_radius)


def tip_cut_fraction(length, tip_length: float):
    """Fraction of the last link, at its tip, that is the exempt grasping end.

    The grasping end is the last ``tip_length`` m of an arm's last link (:attr:`Arm.tip_length`),
    capped at half the link so that the link's body is always checked. The checked body of a
    last link [A, B] is ``[A, A + (1 − f)(B − A)]`` with ``f`` this fraction. This is the one
    definition of the cut point, for the simulator's clearance metric and the OCP's clearance
    constraint alike (docs/metrics.md).

    Parameters
    ----------
    length : float or ndarray, shape (...)
        Length of the last link in m, ≥ 0.
    tip_length : float
        Grasping length at the tip in m, ≥ 0.

    Returns
    -------
    float or ndarray, shape (...)
        ``min(tip_length, 0.5·length) / length``, dimensionless in [0, 0.5]; 0 for a link of
        length 0. A float for a scalar ``length``.
    """
    L = np.asarray(length, dtype=float)
    cut = np.minimum(float(tip_length), 0.5 * L)
    f = np.divide(cut, L, out=np.zeros(L.shape), where=L > 0)
    return float(f) if f.ndim == 0 else f


def shorten_tip(points: np.ndarray, tip_length: float) -> np.ndarray:
    """Move the last point of a polyline back along its last segment by its grasping end.

    The grasping end (the last ``tip_length`` m, at most half the last segment: see
    :func:`tip_cut_fraction`) touches the grapple point at capture, so its contact with the
    target is not a collision.

    Parameters
    ----------
    points : ndarray, shape (..., n_points, dim)
        Frame positions along an arm in m (n_points ≥ 2).
    tip_length : float
        Grasping length at the tip in m, ≥ 0.

    Returns
    -------
    ndarray, shape (..., n_points, dim)
        A copy with ``points[..., -1, :]`` at the cut point ``A + (1 − f)(B − A)`` of the last
        segment [A, B].
    """
    P = np.array(points, dtype=float, copy=True)
    seg = P[..., -1, :] - P[..., -2, :]
    f = tip_cut_fraction(np.linalg.norm(seg, axis=-1), tip_length)
    P[..., -1, :] -= np.asarray(f)[..., None] * seg
    return P


def arms_target_clearance(arm_points, link_radii, center: np.ndarray, radius: float,
                          tip_lengths=None, grasping=None) -> np.ndarray:
    """Minimum clearance of each arm from the target.

    Parameters
    ----------
    arm_points : sequence of ndarray, shape (..., n_points_k, dim)
        Frame positions along each arm (``Arm.link_frames``) in m.
    link_radii : sequence of float
        Capsule radius of each arm's links in m (``Arm.link_radius``).
    center : ndarray, shape (dim,)
        Target centre in m.
    radius : float
        Target radius in m.
    tip_lengths : sequence of float, optional
        Grasping length of each arm in m (``Arm.tip_length``): that end of the last link is
        exempt (:func:`shorten_tip`). None: every link is checked to its end.
    grasping : array_like of bool, shape (..., n_arms), optional
        Where the grasping ends are exempt (True) or checked like the rest of the link (False),
        per sample and arm; broadcast against the leading axes of ``arm_points``. None: exempt
        at every sample. Ignored without ``tip_lengths``.

    Returns
    -------
    ndarray, shape (..., n_arms)
        For each arm, the minimum over its links (capsules of radius ``link_radii[k]``, the last
        one without its grasping end where it is exempt) of the clearance in m.
    """
    tips = [0.0] * len(link_radii) if tip_lengths is None else [float(x) for x in tip_lengths]
    if not (len(arm_points) == len(link_radii) == len(tips)):
        raise ValueError(f"{len(arm_points)} arms, {len(link_radii)} link radii and {len(tips)} tip lengths")
    per_arm = []
    for k, (P, r, tip) in enumerate(zip(arm_points, link_radii, tips)):
        full = polyline_ball_clearance(P, center, radius, r).min(axis=-1)
        if tip > 0:
            cut = polyline_ball_clearance(shorten_tip(P, tip), center, radius, r).min(axis=-1)
            full = cut if grasping is None else np.where(np.asarray(grasping, dtype=bool)[..., k], cut, full)
        per_arm.append(full)
    return np.stack(per_arm, axis=-1)


def world_to_body(points: np.ndarray, center: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Body-frame coordinates ``Rᵀ(p − c)`` of world points.

    Parameters
    ----------
    points : ndarray, shape (..., 3)
        World points in m.
    center : ndarray, shape (..., 3)
        Body origin in the world, m; broadcast against ``points``.
    R : ndarray, shape (..., 3, 3)
        Rotation body → world; broadcast against ``points``.

    Returns
    -------
    ndarray, shape (..., 3)
        Points in the body frame, m.
    """
    d = np.asarray(points, dtype=float) - np.asarray(center, dtype=float)
    return np.einsum("...ji,...j->...i", np.asarray(R, dtype=float), d)


def shape_capsule_clearance(a: np.ndarray, b: np.ndarray, shape: Shape, center: np.ndarray, R: np.ndarray,
                            link_radius: float = 0.0) -> np.ndarray:
    """Signed clearance between capsules [a, b] and a target shape at a pose.

    Parameters
    ----------
    a, b : ndarray, shape (..., dim)
        Segment end points in world coordinates, m.
    shape : Shape
        The target's shape in its body frame.
    center : ndarray, shape (..., dim)
        Target centre (body origin) in m; broadcast against ``a``.
    R : ndarray, shape (..., 3, 3)
        Target rotation body → world; broadcast against ``a`` (unused for a sphere).
    link_radius : float
        Capsule radius in m.

    Returns
    -------
    ndarray, shape (...)
        ``shape.segment_distance`` in the body frame minus ``link_radius``, m; for a sphere
        :func:`capsule_ball_clearance` about ``center``.
    """
    if isinstance(shape, Sphere):
        return capsule_ball_clearance(a, b, center, shape.radius, link_radius)
    return (shape.segment_distance(world_to_body(a, center, R), world_to_body(b, center, R))
            - float(link_radius))


def box_shape_clearance(half_extents: np.ndarray, box_center: np.ndarray, box_R: np.ndarray, shape: Shape,
                        center: np.ndarray, R: np.ndarray) -> float:
    """Signed clearance between a box (the robot's base) and a target shape, m.

    The value is ``min over the box of shape.surface_distance``: the distance between the two
    when they are apart, minus the depth of the box's deepest point inside the shape when they
    overlap. For a sphere it is exact (the box point nearest to the centre); otherwise the
    convex minimum is found by L-BFGS-B over the box (the distance to a convex shape is C¹
    outside it), to about 1e-8 m when apart, and refined by Nelder–Mead when they overlap (the
    depth to about 1e-4 m; the sign is what the start check needs).

    Parameters
    ----------
    half_extents : ndarray, shape (3,)
        Box half side lengths in its own frame, m.
    box_center : ndarray, shape (3,)
        Box centre in the world, m.
    box_R : ndarray, shape (3, 3)
        Box rotation box → world.
    shape : Shape
        Target shape (body frame).
    center : ndarray, shape (3,)
        Target centre in the world, m.
    R : ndarray, shape (3, 3)
        Target rotation body → world.

    Returns
    -------
    float
        Clearance in m; ≤ 0 means the two intersect.
    """
    h = np.asarray(half_extents, dtype=float)
    c = np.asarray(center, dtype=float)
    local = np.asarray(box_R, dtype=float).T @ (c - np.asarray(box_center, dtype=float))
    if isinstance(shape, Sphere):
        closest = np.clip(local, -h, h)  # box–point closest point, exact for the box's own axes
        inside = bool(np.all(np.abs(local) <= h))
        depth = float(np.min(h - np.abs(local))) if inside else 0.0
        return (-depth if inside else float(np.linalg.norm(local - closest))) - float(shape.radius)
    from scipy.optimize import minimize  # noqa: PLC0415

    def f(u):
        return float(shape.surface_distance(world_to_body(box_center + box_R @ u, c, R)))

    corners = np.array(np.meshgrid(*[(-x, x) for x in h], indexing="ij")).reshape(3, -1).T
    best = min(f(u) for u in corners)
    u_best = None
    for u0 in (np.zeros(3), np.clip(local, -h, h)):
        res = minimize(f, u0, method="L-BFGS-B", bounds=list(zip(-h, h)), options={"ftol": 1e-15, "gtol": 1e-12})
        u = np.clip(res.x, -h, h)
        if u_best is None or f(u) < f(u_best):
            u_best = u
    best = min(best, f(u_best))
    if best < 0:  # overlap: the signed distance has kinks inside, refine the depth without gradients
        res = minimize(f, u_best, method="Nelder-Mead", bounds=list(zip(-h, h)),
                       options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})
        best = min(best, f(np.clip(res.x, -h, h)))
    return best


def arms_shape_clearance(arm_points, link_radii, shape: Shape, centers: np.ndarray, rotations: np.ndarray,
                         tip_lengths=None, grasping=None) -> np.ndarray:
    """Minimum clearance of each arm from a moving target shape, sample by sample.

    As :func:`arms_target_clearance`, with the target's pose at every sample.

    Parameters
    ----------
    arm_points : sequence of ndarray, shape (K, n_points_k, dim)
        Frame positions along each arm at K samples, m.
    link_radii : sequence of float
        Capsule radius of each arm's links, m.
    shape : Shape
        The target's shape (body frame).
    centers : ndarray, shape (K, dim)
        Target centre at each sample, m.
    rotations : ndarray, shape (K, 3, 3)
        Target rotation body → world at each sample.
    tip_lengths, grasping
        As in :func:`arms_target_clearance`.

    Returns
    -------
    ndarray, shape (K, n_arms)
        Minimum clearance over each arm's links, m.
    """
    tips = [0.0] * len(link_radii) if tip_lengths is None else [float(x) for x in tip_lengths]
    if not (len(arm_points) == len(link_radii) == len(tips)):
        raise ValueError(f"{len(arm_points)} arms, {len(link_radii)} link radii and {len(tips)} tip lengths")
    c = np.asarray(centers, dtype=float)[:, None, :]
    Rs = np.asarray(rotations, dtype=float)[:, None, :, :]

    def polyline(P, r):
        P = np.asarray(P, dtype=float)
        if P.shape[-2] < 2:
            raise ValueError(f"a polyline needs at least 2 points, got {P.shape[-2]}")
        return shape_capsule_clearance(P[..., :-1, :], P[..., 1:, :], shape, c, Rs, r).min(axis=-1)

    per_arm = []
    for k, (P, r, tip) in enumerate(zip(arm_points, link_radii, tips)):
        full = polyline(P, r)
        if tip > 0:
            cut = polyline(shorten_tip(P, tip), r)
            full = cut if grasping is None else np.where(np.asarray(grasping, dtype=bool)[..., k], cut, full)
        per_arm.append(full)
    return np.stack(per_arm, axis=-1)


def grasping_mask(ee_positions: np.ndarray, grapple_positions: np.ndarray, tip_lengths) -> np.ndarray:
    """Where each arm is grasping: its end-effector within ``tip_length`` of its grapple point.

    This is when the simulator's clearance metric leaves the grasping end out. Before that, a
    grasping end that cuts the target (an end-effector crossing the object on its way, as in the
    paper's strategy A) is a collision.

    Parameters
    ----------
    ee_positions : ndarray, shape (..., n_arms, dim)
        End-effector positions in m.
    grapple_positions : ndarray, shape (..., n_arms, dim)
        The arms' grapple points at the same times in m.
    tip_lengths : sequence of float, shape (n_arms,)
        Grasping length of each arm in m (``Arm.tip_length``).

    Returns
    -------
    ndarray of bool, shape (..., n_arms)
        ``‖p_E,k − g_k‖ ≤ tip_length_k``.
    """
    d = np.linalg.norm(np.asarray(ee_positions, dtype=float) - np.asarray(grapple_positions, dtype=float), axis=-1)
    return d <= np.asarray(tip_lengths, dtype=float)
