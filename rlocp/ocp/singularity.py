"""The singularity bounds of the OCPs as smooth constraints, and the lifted form of the S bound.

The S bound (14) is on ``H̃bh^d = H̃bm·Jg⁺·E_d`` (E_d selects the dependent task velocities of the
partition). Written directly, it holds the symbolic inverse of Jg, so S is a rational function of
q with poles where Jg is singular. The lifted form takes a decision ``Z`` for ``Jg⁺·E_d`` through the
bilinear equality ``G(q)·Z = B(q)``, and the bound is then a polynomial in ``(q, Z)``
(docs/ocp.md, "The problem"; measured in
docs/notes/ocp-measurements.md, "The lifted singularity bound").
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def barrier_measure(A, sign0, threshold):
    """Smooth form of ``measure(A) − threshold ≥ 0``: for a square A, ``sign0·det A − thr``
    (a continuous path above the threshold cannot change the sign); else ``det(AAᵀ) − thr²``.

    Parameters
    ----------
    A : casadi.SX, shape (r, c)
    sign0, threshold : float or casadi.SX
        The sign of det A at the start pose, and the bound in the measure's units.
    """
    r, c = A.shape
    if r == c:
        return sign0 * ca.det(A) - threshold
    return ca.det(A @ A.T) - threshold ** 2


def dependent_selector(sym, m: int) -> np.ndarray:
    """E_d (m, d): the columns of the m × m identity at the dependent task velocities of ``sym``'s
    partition (:class:`rlocp.dynamics.symbolic.SymbolicModel`)."""
    dep = list(sym.layout.dependent)
    Ed = np.zeros((m, len(dep)))
    Ed[dep, range(len(dep))] = 1.0
    return Ed


def lift_matrices(Jg, Ed):
    """``(G, B)`` with ``Z = G⁻¹·B`` the dependent columns of Jg's right inverse
    (:func:`rlocp.dynamics.quantities.right_inverse`), numeric or SX.

    Square Jg: G = Jg, B = E_d. Wide (redundant arms): G = Jg·Jgᵀ, B = E_d, and then
    H̃bh^d = H̃bm·Jgᵀ·Z. Tall: G = JgᵀJg, B = Jgᵀ·E_d, and H̃bh^d = H̃bm·Z as for a square Jg.
    """
    m, n = Jg.shape
    if m == n:
        return Jg, Ed
    if m < n:
        return Jg @ Jg.T, Ed
    return Jg.T @ Jg, Jg.T @ Ed


def lifted_singularity(sym, q, Z, sign, threshold):
    """The S bound (14) without the symbolic inverse of Jg (module docstring).

    Parameters
    ----------
    sym : SymbolicModel
        With a partition (its ``Jg`` and ``H_bm_tilde`` Functions).
    q : casadi.SX, shape (nq,)
    Z : casadi.SX, shape (min(m, n), d)
        Stands for Jg⁺·E_d (m task rows, n joints, d dependent task velocities).
    sign, threshold : casadi.SX
        The bound's sign at the start pose and its threshold.

    Returns
    -------
    measure : casadi.SX
        ``sign·det(H̃bh^d) − threshold`` (square H̃bh^d), else ``det(H̃bh^d H̃bh^dᵀ) −
        threshold²``; ``≥ 0``.
    residual : casadi.SX, shape (min(m, n)·d,)
        ``vec(G·Z − B)`` (:func:`lift_matrices`), ``= 0``.
    """
    Jg, Hm = sym["Jg"](q), sym["H_bm_tilde"](q)
    G, B = lift_matrices(Jg, ca.DM(dependent_selector(sym, Jg.shape[0])))
    Hd = Hm @ (Jg.T @ Z) if Jg.shape[0] < Jg.shape[1] else Hm @ Z
    return barrier_measure(Hd, sign, threshold), ca.vec(G @ Z - B)


def lift_value(sym, q) -> np.ndarray:
    """``vec(Z) = vec(G⁻¹·B)`` at a numeric configuration ``q`` (nq,): the value of the lifted
    variable there (the OCPs' guess of it), shape (min(m, n)·d,)."""
    Jg = np.asarray(sym["Jg"](q))
    G, B = lift_matrices(Jg, dependent_selector(sym, Jg.shape[0]))
    return np.linalg.solve(G, B).ravel("F")
