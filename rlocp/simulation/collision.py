"""Distances between the arms' links and the target: segments/capsules against a disc/sphere.

Every link of an arm is the straight segment between two consecutive frames of
``Arm.link_frames``, swept by a ball of radius ``Arm.link_radius`` (a capsule; radius 0 is a plain
segment, the planar model's links). The target is a disc (planar) or a sphere (spatial) of radius
``Target.radius`` about its fixed centre. The *clearance* of a link is its distance to the target's
surface: positive outside, zero touching, negative inside (its depth of penetration, with sign).

All functions are vectorized over leading axes, so one call scores every link at every sample.
They work in any dimension (2 for the disc, 3 for the sphere).
"""

from __future__ import annotations

import numpy as np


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
    p, a, b = (np.asarray(x, dtype=float) for x in (p, a, b))
    d = b - a
    dd = np.sum(d * d, axis=-1)
    num = np.sum((p - a) * d, axis=-1)
    s = np.divide(num, dd, out=np.zeros(np.broadcast(num, dd).shape), where=dd > 0)
    s = np.clip(s, 0.0, 1.0)
    return a + s[..., None] * d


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


def shorten_tip(points: np.ndarray, allowance: float) -> np.ndarray:
    """Move the last point of a polyline back along its last segment by ``allowance`` m.

    The grasping tip is meant to touch the target at capture, so its own contact is not a
    collision: the last link is checked only up to ``allowance`` from the tip (never shorter than
    half its length).
    """
    P = np.array(points, dtype=float, copy=True)
    seg = P[..., -1, :] - P[..., -2, :]
    length = np.linalg.norm(seg, axis=-1, keepdims=True)
    cut = np.minimum(allowance, 0.5 * length)
    with np.errstate(invalid="ignore", divide="ignore"):
        P[..., -1, :] -= np.where(length > 0, seg * cut / length, 0.0)
    return P


def arms_target_clearance(arm_points, link_radii, center: np.ndarray, radius: float,
                          grasp_allowance: float = 0.0) -> np.ndarray:
    """Minimum clearance of each arm from the target.

    Parameters
    ----------
    arm_points : sequence of ndarray, shape (..., n_points_k, dim)
        Frame positions along each arm (``Arm.link_frames``) in m.
    link_radii : sequence of float
        Capsule radius of each arm's links in m.
    center : ndarray, shape (dim,)
        Target centre in m.
    radius : float
        Target radius in m.
    grasp_allowance : float
        Length in m at the tip of each arm's last link that is exempt (see :func:`shorten_tip`);
        the link's capsule radius is added to it.

    Returns
    -------
    ndarray, shape (..., n_arms)
        For each arm, the minimum over its links of the clearance in m.
    """
    per_arm = [polyline_ball_clearance(shorten_tip(P, grasp_allowance + r) if grasp_allowance > 0 else P,
                                       center, radius, r).min(axis=-1)
               for P, r in zip(arm_points, link_radii)]
    return np.stack(per_arm, axis=-1)

