"""Smooth maps of the root joint's configuration for the symbolic transcriptions.

Pinocchio's ``integrate`` and ``difference`` for the planar and free-flyer joints (the bridge's
Functions of the same names) switch to a Taylor expansion when the rotation angle is small. An
OCP that holds the base attitude sits exactly at that switch, and there the second derivatives of
the expansion are wrong: at a zero angle the bridge's Hessian of ``integrate`` differs from a
finite difference of its gradient by about 90 % of its size (docs/notes/ocp-measurements.md, "Why the full
transcription did not converge before"). Ipopt then gets a
wrong Hessian of the Lagrangian at every iterate.

The maps here have the same conventions (the base twist is expressed in the root joint's frame,
as ``pinocchio.integrate`` reads it) but no branch, so every derivative is exact:

- ``rate(q, v) -> qdot``: the time derivative of the configuration coordinates, for RK4 in the
  embedding (planar: ``(R(θ)·v_lin, −sin θ·ω, cos θ·ω)``; free flyer: ``(R·v_lin, ½ q⊗ω)``);
- ``normalize(q) -> q``: the rotation part (``(cos θ, sin θ)`` or the quaternion) scaled to unit norm;
- ``retract(q_ref, dq) -> q``: a point near ``q_ref`` from a tangent vector (nv,), equal to
  ``pinocchio.integrate`` to first order, with the rotation part exact for the planar joint;
- ``error(q_a, q_b) -> e``: a tangent vector (nv,) that is zero iff ``q_a = q_b`` near each other,
  equal to ``pinocchio.difference(q_a, q_b)`` to first order.

The arm joints are assumed to have ``nq = nv`` (revolute or prismatic), as everywhere in rlocp.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca

from rlocp.models.robot import Robot


def _rot2(c, s):
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def _quat_mul(a, b):
    """Hamilton product of quaternions stored (x, y, z, w), as Pinocchio stores them."""
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return ca.vertcat(aw * bv + bw * av + ca.cross(av, bv), aw * bw - ca.dot(av, bv))


def _quat_rot(qt):
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = qt[0], qt[1], qt[2], qt[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


class RootChart:
    """Branch-free configuration maps of a robot's root joint (module docstring).

    Parameters
    ----------
    robot : Robot
        Planar root ``(x, y, cos θ, sin θ)`` or free flyer ``(p, quaternion xyzw)``.
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        self.nq, self.nv = robot.nq, robot.nv
        self.nqb, self.nb = robot.nqb, robot.nb

    def _split(self, q):
        """Base translation, rotation coordinates and joint coordinates of ``q``."""
        nlin = 2 if self.robot.planar else 3
        return q[:nlin], q[nlin:self.nqb], q[self.nqb:]

    def _rotation(self, rot):
        return _rot2(rot[0], rot[1]) if self.robot.planar else _quat_rot(rot)

    @cached_property
    def rate(self) -> ca.Function:
        """``rate(q, v) -> qdot`` (nq,): d/dt of the coordinates for a twist ``v`` (nv,)."""
        q, v = ca.SX.sym("q", self.nq), ca.SX.sym("v", self.nv)
        p, rot, _ = self._split(q)
        if self.robot.planar:
            w = v[2]
            drot = ca.vertcat(-rot[1] * w, rot[0] * w)
            dp = self._rotation(rot) @ v[:2]
        else:
            drot = 0.5 * _quat_mul(rot, ca.vertcat(v[3:6], 0))
            dp = self._rotation(rot) @ v[:3]
        return ca.Function("chart_rate", [q, v], [ca.vertcat(dp, drot, v[self.nb:])], ["q", "v"], ["qdot"])

    @cached_property
    def normalize(self) -> ca.Function:
        """``normalize(q) -> q``: the rotation coordinates scaled to unit norm (smooth)."""
        q = ca.SX.sym("q", self.nq)
        p, rot, joints = self._split(q)
        return ca.Function("chart_normalize", [q], [ca.vertcat(p, rot / ca.norm_2(rot), joints)], ["q"], ["q_unit"])

    @cached_property
    def retract(self) -> ca.Function:
        """``retract(q_ref, dq) -> q``: ``q_ref`` moved by the tangent vector ``dq`` (nv,)."""
        q, d = ca.SX.sym("q_ref", self.nq), ca.SX.sym("dq", self.nv)
        p, rot, joints = self._split(q)
        R = self._rotation(rot)
        if self.robot.planar:
            c, s = ca.cos(d[2]), ca.sin(d[2])
            new_rot = ca.vertcat(rot[0] * c - rot[1] * s, rot[1] * c + rot[0] * s)
            p_new = p + R @ d[:2]
        else:
            dq4 = _quat_mul(rot, ca.vertcat(0.5 * d[3:6], 1))
            new_rot = dq4 / ca.norm_2(dq4)
            p_new = p + R @ d[:3]
        out = ca.vertcat(p_new, new_rot, joints + d[self.nb:])
        return ca.Function("chart_retract", [q, d], [out], ["q_ref", "dq"], ["q"])

    @cached_property
    def error(self) -> ca.Function:
        """``error(q_a, q_b) -> e`` (nv,): the smooth local difference from ``q_a`` to ``q_b``."""
        qa, qb = ca.SX.sym("q_a", self.nq), ca.SX.sym("q_b", self.nq)
        pa, ra, ja = self._split(qa)
        pb, rb, jb = self._split(qb)
        e_lin = self._rotation(ra).T @ (pb - pa)
        if self.robot.planar:
            e_ang = ra[0] * rb[1] - ra[1] * rb[0]
        else:
            conj = ca.vertcat(-ra[:3], ra[3])
            e_ang = 2 * _quat_mul(conj, rb)[:3]
        return ca.Function("chart_error", [qa, qb], [ca.vertcat(e_lin, e_ang, jb - ja)], ["q_a", "q_b"], ["e"])
