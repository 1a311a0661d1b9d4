"""What the figures draw, as plain point arrays: the robot's links, its base, the target's outline
at a time (from ``target.shape`` and ``target.pose``), and the box that holds all of it over a
whole motion.

Nothing here imports matplotlib; :mod:`rlocp.report.figures` draws these arrays either in the X–Y
plane (planar robots) or on 3-D axes (spatial robots).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from rlocp.models.shapes import Box, Cylinder, Sphere


def _circle(radius: float, axis: int, n: int = 48) -> np.ndarray:
    """Closed circle of ``radius`` about the body origin, normal to body ``axis``, shape (n + 1, 3)."""
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    pts = np.zeros((n + 1, 3))
    u, v = [i for i in range(3) if i != axis]
    pts[:, u], pts[:, v] = radius * np.cos(a), radius * np.sin(a)
    return pts


def shape_outline(shape) -> list[np.ndarray]:
    """Polylines of a target shape's outline in its body frame.

    Parameters
    ----------
    shape : Sphere, Box or Cylinder
        From :mod:`rlocp.models.shapes`.

    Returns
    -------
    list of ndarray, shape (n_i, 3)
        Sphere: its three great circles; Box: its 12 edges; Cylinder: the two end circles and four
        generatrices. Body coordinates, m.
    """
    if isinstance(shape, Sphere):
        return [_circle(shape.radius, axis) for axis in (2, 1, 0)]
    if isinstance(shape, Box):
        h = np.asarray(shape.half_extents, dtype=float)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        edges = [(i, j) for i in range(8) for j in range(i + 1, 8)
                 if np.count_nonzero(corners[i] != corners[j]) == 1]
        return [corners[[i, j]] for i, j in edges]
    if isinstance(shape, Cylinder):
        ends = [_circle(shape.radius, 2) + [0.0, 0.0, z] for z in (-shape.half_length, shape.half_length)]
        a = np.linspace(0.0, 2 * np.pi, 4, endpoint=False)
        sides = [np.array([[shape.radius * np.cos(x), shape.radius * np.sin(x), z]
                           for z in (-shape.half_length, shape.half_length)]) for x in a]
        return ends + sides
    raise TypeError(f"no outline for a target shape of type {type(shape).__name__}")


def target_outline(target, t: float) -> list[np.ndarray]:
    """The target's outline at time ``t`` in world coordinates (its shape posed by ``target.pose``).

    Parameters
    ----------
    target : MovingTarget
        Bound to its capture time (a problem's target).
    t : float
        Time, s.

    Returns
    -------
    list of ndarray, shape (n_i, 3)
        World polylines, m (planar targets: z = 0 at the centre).
    """
    center, R = target.pose(t)
    c = np.zeros(3)
    c[: len(center)] = center
    return [pts @ np.asarray(R).T + c for pts in shape_outline(target.shape)]


def base_outline(problem, q: np.ndarray, size: float = 1.0) -> np.ndarray:
    """The base drawn as a square of side ``size`` in its own x–y plane (closed), shape (5, 3), m."""
    import pinocchio as pin  # noqa: PLC0415

    from rlocp.models.robot import BASE_FRAME  # noqa: PLC0415
    model = problem.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[model.getFrameId(BASE_FRAME)]
    h = size / 2
    corners = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0]], dtype=float)
    return corners @ M.rotation.T + M.translation


def arm_points(problem, q: np.ndarray) -> list[np.ndarray]:
    """World positions of each arm's link frames at ``q``: a list of arrays, shape (n_points, 3), m."""
    from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
    nm = NumericModel(problem.robot)
    return [nm.frame_positions(q, arm.link_frames) for arm in problem.robot.arms]


def scene_bounds(problem, qs: Sequence[np.ndarray], ts: Sequence[float], base_size: float = 1.0,
                 pad: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box holding the robot (arms and base) at every ``qs`` and the target at every ``ts``.

    Parameters
    ----------
    problem : Problem
    qs : sequence of ndarray, shape (nq,)
        Configurations drawn (e.g. the snapshots of a motion).
    ts : sequence of float
        Times at which the target is drawn, s.
    base_size : float
        Side of the drawn base, m.
    pad : float
        Margin added on each side, as a fraction of the largest extent.

    Returns
    -------
    lo, hi : ndarray, shape (3,)
        Corners of the box, m.
    """
    pts = [np.zeros((0, 3))]
    for q in qs:
        pts += arm_points(problem, q)
        pts.append(base_outline(problem, q, base_size))
    for t in ts:
        pts += target_outline(problem.target, t)
        g = np.asarray(problem.target.grapple_positions(t), dtype=float)
        pts.append(np.pad(g, ((0, 0), (0, 3 - g.shape[1]))))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    margin = pad * float(np.max(hi - lo))
    return lo - margin, hi + margin


def equal_limits(lo: np.ndarray, hi: np.ndarray, dims: Sequence[int]) -> list[tuple[float, float]]:
    """Limits of the same length on every axis of ``dims``, centred on the box ``lo``–``hi`` (m), so
    that a unit looks the same along each axis."""
    half = 0.5 * float(max(hi[d] - lo[d] for d in dims))
    return [(0.5 * (lo[d] + hi[d]) - half, 0.5 * (lo[d] + hi[d]) + half) for d in dims]
