"""The paper's floating-base quantities (sections II–III), written once for numpy and CasADi.

Every quantity is computed by :func:`floating_base_terms` from four primitives of Pinocchio:
the joint-space inertia ``M(q)``, the LOCAL_WORLD_ALIGNED Jacobians of the end-effector frames,
the base rotation and the centroidal momentum matrix. :mod:`rlocp.dynamics.numeric` feeds it numbers
from numeric Pinocchio and :mod:`rlocp.dynamics.symbolic` feeds it SX from the compiled bridge, so
both paths share this one definition. docs/theory.md explains each equation and the paper's typos.

Conventions
-----------
The base twist ``ẋ_b`` is the paper's: linear velocity of the base origin (the base CoM in the
paper's model) and angular velocity, both in world axes. Pinocchio's root velocity ``ν_b`` is in
the base frame; ``ν_b = T(q)·ẋ_b`` with ``T = blkdiag(Rᵀ, Rᵀ)`` (planar: ``blkdiag(R₂ᵀ, 1)``).
All matrices below use ``ẋ_b``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from rlocp.errors import InputError


class NumpyOps:
    """Linear algebra on numpy arrays."""

    solve = staticmethod(np.linalg.solve)
    det = staticmethod(np.linalg.det)
    sqrt = staticmethod(np.sqrt)
    fabs = staticmethod(np.abs)
    fmax = staticmethod(np.maximum)
    fmin = staticmethod(np.minimum)
    if_else = staticmethod(np.where)

    @staticmethod
    def skew(r):
        """[r]×, the cross-product matrix of r (3,)."""
        x, y, z = np.asarray(r, dtype=float).ravel()
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])

    @staticmethod
    def sub(A, rows, cols):
        return np.asarray(A)[np.ix_(list(rows), list(cols))]

    @staticmethod
    def blkdiag(*blocks):
        n = sum(b.shape[0] for b in blocks)
        out, k = np.zeros((n, n)), 0
        for b in blocks:
            out[k:k + b.shape[0], k:k + b.shape[0]] = b
            k += b.shape[0]
        return out

    @staticmethod
    def vcat(blocks):
        return np.vstack(blocks)

    @staticmethod
    def hcat(blocks):
        return np.hstack(blocks)

    @staticmethod
    def eye(n):
        return np.eye(n)

    @staticmethod
    def zeros(r, c):
        return np.zeros((r, c))


class CasadiOps:
    """The same operations on casadi SX/MX."""

    skew = staticmethod(ca.skew)

    solve = staticmethod(ca.solve)
    det = staticmethod(ca.det)
    sqrt = staticmethod(ca.sqrt)
    fabs = staticmethod(ca.fabs)
    fmax = staticmethod(ca.fmax)
    fmin = staticmethod(ca.fmin)
    if_else = staticmethod(ca.if_else)

    @staticmethod
    def sub(A, rows, cols):
        return A[list(rows), list(cols)]

    @staticmethod
    def blkdiag(*blocks):
        return ca.diagcat(*blocks)

    @staticmethod
    def vcat(blocks):
        return ca.vertcat(*blocks)

    @staticmethod
    def hcat(blocks):
        return ca.horzcat(*blocks)

    @staticmethod
    def eye(n):
        return ca.SX.eye(n)

    @staticmethod
    def zeros(r, c):
        return ca.SX.zeros(r, c)


@dataclass(frozen=True)
class Layout:
    """Static index sets of a robot that the formulas need (built by :func:`layout_of`)."""

    nb: int
    n_phi: int
    base_linear: tuple[int, ...]
    base_angular: tuple[int, ...]
    task_rows: tuple[int, ...]
    arm_slices: tuple[slice, ...]
    planar: bool
    independent: tuple[int, ...] | None = None
    dependent: tuple[int, ...] | None = None


def layout_of(robot, independent: Sequence[str] | None = None) -> Layout:
    """Index sets of ``robot`` and, optionally, of a coordinate partition (10).

    Parameters
    ----------
    robot : Robot
    independent : sequence of str, optional
        Names of the independent task velocities (``robot.task_names``), e.g. the paper's
        ``("vE1x", "vE1y", "vE2x", "vE2y", "wE2")``. The rest are dependent.
    """
    ind = dep = None
    if independent is not None:
        names = robot.task_names
        unknown = [n for n in independent if n not in names]
        if unknown:
            raise InputError(f"unknown task velocity '{unknown[0]}' (known: {', '.join(names)})")
        if len(set(independent)) != len(independent):
            raise InputError("the independent task velocities contain a duplicate")
        ind = tuple(names.index(n) for n in independent)
        dep = tuple(i for i in range(len(names)) if i not in ind)
        if not dep:
            raise InputError("a partition needs at least one dependent task velocity")
    return Layout(nb=robot.nb, n_phi=robot.n_phi, base_linear=robot.base_linear,
                  base_angular=robot.base_angular, task_rows=robot.task_rows,
                  arm_slices=robot.arm_phi_slices, planar=robot.planar,
                  independent=ind, dependent=dep)


def base_velocity_map(R, layout: Layout, ops):
    """``T(q)`` with ``ν_b = T·ẋ_b``: world-aligned base twist to Pinocchio's root velocity.

    Parameters
    ----------
    R : array, shape (3, 3)
        Rotation of the base frame in the world.
    """
    if layout.planar:
        return ops.blkdiag(ops.sub(R, (0, 1), (0, 1)).T, ops.eye(1))
    return ops.blkdiag(R.T, R.T)


def right_inverse(A, ops):
    """Inverse of a square A, else the Moore–Penrose pseudo-inverse ``Aᵀ(AAᵀ)⁻¹`` or ``(AᵀA)⁻¹Aᵀ``."""
    r, c = A.shape
    if r == c:
        return ops.solve(A, ops.eye(r))
    if r < c:
        return A.T @ ops.solve(A @ A.T, ops.eye(r))
    return ops.solve(A.T @ A, ops.eye(c)) @ A.T


def singularity_measure(A, ops):
    """The index (14), ``sqrt(det(A·Aᵀ))``; for a square A the equal ``|det A|``, which does not
    square A's condition number."""
    r, c = A.shape
    if r == c:
        return ops.fabs(ops.det(A))
    return ops.sqrt(ops.det(A @ A.T))


@dataclass(frozen=True)
class CentroidalInputs:
    """What :func:`floating_base_terms` needs to take the momentum maps from the centroidal map
    instead of from M (the symbolic layer's choice: docs/notes/ocp-measurements.md, "Derivatives that scale,
    continued").

    Attributes
    ----------
    Ag : array, shape (6, nv)
        Centroidal momentum map (linear then angular momentum about the CoM, world axes).
    com : array, shape (3,)
        System CoM, m, world.
    base_position : array, shape (3,)
        Origin of the base frame, m, world.
    mass : float
        Total mass, kg.
    """

    Ag: object
    com: object
    base_position: object
    mass: float


def centroidal_base_map(c: CentroidalInputs, T, layout: Layout, ops):
    """``(X, H̃bm)`` from the centroidal map: ``X = Hb⁻¹·Hbm`` (nb, n), so that zero momentum
    gives ``ẋ_b = −X·φ̇``, and ``H̃bm`` (na, n) of (3b).

    In world axes a rigid motion ``(v_b, ω)`` of the locked system has the momentum
    ``(m·v_b + m·ω × r, I_G·ω)`` about the CoM, r = CoM − base origin, and I_G its locked inertia
    there. That block-triangular map is inverted in closed form, with one solve of I_G
    (3 × 3; a division when planar) in place of the solve of Hb (6 × 6) from M.
    """
    nb, n = layout.nb, layout.n_phi
    lin_rows, ang_rows = ((0, 1), (5,)) if layout.planar else ((0, 1, 2), (3, 4, 5))
    joints = range(nb, nb + n)
    A_lin, A_ang = ops.sub(c.Ag, lin_rows, joints), ops.sub(c.Ag, ang_rows, joints)
    I_G = ops.sub(ops.sub(c.Ag, ang_rows, range(nb)) @ T, range(len(ang_rows)), layout.base_angular)
    r = c.com - c.base_position
    if layout.planar:
        W = A_ang / I_G[0, 0]
        omega_x_r = ops.vcat([-r[1], r[0]])  # ω × r per unit ω about z
    else:
        W = ops.solve(I_G, A_ang)
        omega_x_r = -ops.skew(r)  # ω × r = −[r]×·ω
    X = ops.vcat([A_lin / c.mass - omega_x_r @ W, W])
    return X, A_ang


def floating_base_terms(M, ee_jacobians, R_base, layout: Layout, ops,
                        centroidal: CentroidalInputs | None = None) -> dict:
    """Every configuration-dependent matrix of the paper's sections II–III.

    Parameters
    ----------
    M : array, shape (nv, nv)
        Joint-space inertia from Pinocchio (root velocity in the base frame).
    ee_jacobians : sequence of arrays, shape (6, nv) each
        LOCAL_WORLD_ALIGNED Jacobians of the end-effector frames.
    R_base : array, shape (3, 3)
        Base rotation in the world.
    layout : Layout
    ops : NumpyOps or CasadiOps
    centroidal : CentroidalInputs, optional
        Take ``H̃bm`` and ``Hb⁻¹·Hbm`` (hence ``Jg``, ``H_bh_*``, ``S``, the GJM indices) from the
        centroidal map (:func:`centroidal_base_map`) instead of from M. The same matrices; the
        symbolic layer's expressions, and their derivatives, are then smaller.

    Returns
    -------
    dict
        ``Hb`` (nb, nb), ``Hbm`` (nb, n), ``Hb_v``, ``Hb_c``, ``Hb_w`` (3a); ``T`` (nb, nb);
        ``H_bm_tilde`` (na, n) (3b) with na = 1 planar, 3 spatial; ``Jb`` (m, nb) and ``Jm``
        (m, n) stacked over arms, m = task_dim × n_arms; ``Jg`` (m, n) (5)–(8);
        ``H_bh_tilde`` (na, m) (8); ``gjm_index`` (n_arms,) sqrt(det(Jg_i Jg_iᵀ)); and, with a
        partition, ``H_bh_d``, ``H_bh_i`` (10) and ``S`` (14).
    """
    nb, n = layout.nb, layout.n_phi
    T = base_velocity_map(R_base, layout, ops)
    base_idx, phi_idx = range(nb), range(nb, nb + n)
    Mbb = ops.sub(M, base_idx, base_idx)
    Mbm = ops.sub(M, base_idx, phi_idx)
    Hb = T.T @ Mbb @ T
    Hbm = T.T @ Mbm
    lin, ang = layout.base_linear, layout.base_angular
    Hb_v = ops.sub(Hb, lin, lin)
    Hb_c = ops.sub(Hb, ang, lin)
    Hb_w = ops.sub(Hb, ang, ang)
    Hbm_v = ops.sub(Hbm, lin, range(n))
    Hbm_w = ops.sub(Hbm, ang, range(n))
    Jb = ops.vcat([ops.sub(J, layout.task_rows, base_idx) @ T for J in ee_jacobians])
    Jm = ops.vcat([ops.sub(J, layout.task_rows, phi_idx) for J in ee_jacobians])
    if centroidal is None:
        # (3b), with the product order of model-notes: Hbm_ω − Hbc·Hbv⁻¹·Hbm_v
        H_bm_tilde = Hbm_w - Hb_c @ ops.solve(Hb_v, Hbm_v)
        X = ops.solve(Hb, Hbm)
    else:
        X, H_bm_tilde = centroidal_base_map(centroidal, T, layout, ops)
    # (5)–(6) in one: Jg = Jm − Jb·Hb⁻¹·Hbm (the coupling blocks carry the minus sign)
    Jg = Jm - Jb @ X
    H_bh_tilde = H_bm_tilde @ right_inverse(Jg, ops)
    k = len(layout.task_rows)
    gjm = []
    for i, s in enumerate(layout.arm_slices):
        Jgi = ops.sub(Jg, range(i * k, (i + 1) * k), range(s.start, s.stop))
        gjm.append(singularity_measure(Jgi, ops))
    out = dict(Hb=Hb, Hbm=Hbm, Hb_v=Hb_v, Hb_c=Hb_c, Hb_w=Hb_w, T=T, H_bm_tilde=H_bm_tilde,
               Jb=Jb, Jm=Jm, Jg=Jg, H_bh_tilde=H_bh_tilde, gjm_index=ops.vcat(gjm))
    if layout.independent is not None:
        na = len(ang)
        Hd = ops.sub(H_bh_tilde, range(na), layout.dependent)
        Hi = ops.sub(H_bh_tilde, range(na), layout.independent)
        out.update(H_bh_d=Hd, H_bh_i=Hi, S=singularity_measure(Hd, ops))
    return out


def base_twist(Hb, Hbm, dphi, ops):
    """Base twist from momentum conservation with zero momentum: ``ẋ_b = −Hb⁻¹·Hbm·φ̇``.

    Returns
    -------
    array, shape (nb,)
        World-aligned base twist (linear of the base origin, then angular).
    """
    return -ops.solve(Hb, Hbm @ dphi)


def degree_of_redundancy(layout: Layout, n_tasks: int) -> int:
    """DOR ``f_r`` of (7): columns minus rows of H̃bh (5 for the paper's planar robot)."""
    return n_tasks - len(layout.base_angular)
