"""Pinocchio's coordinates against the exported ones (MuJoCo's ``qpos`` and ``qvel``).

Pinocchio's root joint carries a fixed placement P0 (the paper's base frame is turned +90° from
the world) and writes the base velocity in the base frame. The exports write world coordinates:

- planar: ``(x, y, yaw)`` of the base frame in the world, then ``(ẋ, ẏ, yaw rate)``, world frame;
- spatial: position and unit quaternion ``(w, x, y, z)`` of the base frame in the world, then the
  base origin's linear velocity in the world frame and the angular velocity in the base frame
  (MuJoCo's free joint);
- then the joints, with their rates, as in Pinocchio.

So ``qvel = T(q) v`` with ``T = diag(R, 1, I)`` (planar, R the base's 2×2 rotation in the world)
or ``diag(R, I₃, I)`` (spatial): :func:`velocity_map`. The arm joints keep Pinocchio's order.
"""

from __future__ import annotations

import numpy as np


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions stored (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def _root(robot):
    """P0's rotation (3×3), translation and quaternion (x, y, z, w)."""
    import pinocchio as pin  # noqa: PLC0415
    P0 = robot.model.jointPlacements[1]
    return P0.rotation, P0.translation, pin.Quaternion(P0.rotation).coeffs()


def base_names(robot) -> tuple[list[str], list[str]]:
    """Names of the exported base coordinates and base velocities."""
    if robot.planar:
        return ["base_x", "base_y", "base_yaw"], ["base_vx", "base_vy", "base_wz"]
    return (["base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz"],
            ["base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz"])


def base_rotation(robot, q: np.ndarray) -> np.ndarray:
    """The base frame's rotation in the world at Pinocchio configuration ``q``, shape (3, 3)."""
    R0, _, _ = _root(robot)
    if robot.planar:
        c, s = q[2], q[3]
        Rj = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    else:
        import pinocchio as pin  # noqa: PLC0415
        Rj = pin.Quaternion(np.asarray(q[3:7], dtype=float)).matrix()
    return R0 @ Rj


def velocity_map(robot, q: np.ndarray) -> np.ndarray:
    """``T`` with ``qvel = T v`` (module docstring), shape (nv, nv)."""
    T = np.eye(robot.nv)
    R = base_rotation(robot, q)
    if robot.planar:
        T[:2, :2] = R[:2, :2]
    else:
        T[:3, :3] = R
    return T


def to_export(robot, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exported coordinates of one Pinocchio state.

    Parameters
    ----------
    robot : Robot
    q : ndarray, shape (nq,)
    v : ndarray, shape (nv,)

    Returns
    -------
    qpos : ndarray, shape (nq,) spatial, (nq - 1,) planar
    qvel : ndarray, shape (nv,)
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    R0, t0, quat0 = _root(robot)
    nqb = robot.nqb
    if robot.planar:
        p = t0 + R0 @ np.array([q[0], q[1], 0.0])
        yaw = np.arctan2(R0[1, 0], R0[0, 0]) + np.arctan2(q[3], q[2])
        base = np.array([p[0], p[1], yaw])
    else:
        p = t0 + R0 @ q[:3]
        x, y, z, w = _qmul(quat0, q[3:7])
        base = np.r_[p, w, x, y, z]
    return np.r_[base, q[nqb:]], velocity_map(robot, q) @ v


def from_export(robot, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Pinocchio state of exported coordinates (the inverse of :func:`to_export`)."""
    qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
    R0, t0, quat0 = _root(robot)
    if robot.planar:
        xy = (R0.T @ (np.array([qpos[0], qpos[1], 0.0]) - t0))[:2]
        th = qpos[2] - np.arctan2(R0[1, 0], R0[0, 0])
        q = np.r_[xy, np.cos(th), np.sin(th), qpos[3:]]
    else:
        p = R0.T @ (qpos[:3] - t0)
        w, x, y, z = qpos[3:7]
        inv0 = np.r_[-quat0[:3], quat0[3]]
        q = np.r_[p, _qmul(inv0, np.array([x, y, z, w])), qpos[7:]]
    return q, np.linalg.solve(velocity_map(robot, q), qvel)
