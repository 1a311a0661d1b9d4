"""The singularity index: its normalized form, the one check of a singular start, and the OCPs'
smooth bounds (with the lifted form of the S bound).

The paper's index (14) is ``S(A) = sqrt(det(A·Aᵀ))`` (:func:`rlocp.dynamics.quantities.singularity_measure`)
of the dependent matrix H^d of a partition (H̃bh^d for task-level laws, H̃bm^d for joint-level
ones). The heuristic planners and the start check judge it normalized,

    s = (S(H^d) / S(H))^(1/na)   (:func:`normalized_index`),

with H the whole reactionless matrix and na its number of rows (1 planar, 3 spatial). Since
H·Hᵀ = H^d·H^dᵀ + H^i·H^iᵀ, s lies in [0, 1]; it is dimensionless (one threshold serves robots of
any size) and, unlike S(H̃bh^d), it has no poles where the GJM is singular. A pose is regular
while s ≥ the threshold (:func:`is_regular`). :func:`start_singularity` is the one judgement of a
singular start, used by the problem's validation and the OCPs.

The OCPs bound S itself. Written directly, S(H̃bh^d) holds the symbolic inverse of Jg, so it is a
rational function of q with poles where Jg is singular. The lifted form takes a decision ``Z``
for ``Jg⁺·E_d`` through the bilinear equality ``G(q)·Z = B(q)``, and the bound is then a
polynomial in ``(q, Z)`` (docs/ocp.md, "The problem"; measured in
docs/notes/ocp-measurements.md, "The lifted singularity bound").
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, singularity_measure

#: Default lower bound on the normalized index s below which a heuristic plan stops and a start
#: pose is singular. In the paper's model s is 0.45 at the start pose for ωE1 dependent and never
#: below 0.23 on the regular plans; in III-C it reaches 0.01 (S ≈ 1.1 kg·m²) 0.02 s before S = 0
#: (docs/planners.md).
DEFAULT_SINGULARITY_THRESHOLD = 0.01
#: An arm's GJM index below this fraction of its scale reach^(linear rows) is singular at the start.
GJM_START_FLOOR = 1e-6


def normalized_index(S: float, S_full: float, na: int) -> float:
    """``s = (S / S_full)^(1/na)``, in [0, 1] (module docstring); NaN when S_full is not a positive
    finite number.

    Parameters
    ----------
    S : float
        S(H^d), the index (14) of the dependent matrix.
    S_full : float
        S(H) of the whole reactionless matrix.
    na : int
        Rows of H (1 planar, 3 spatial).
    """
    return (S / S_full) ** (1.0 / na) if S_full > 0 and np.isfinite(S_full) else float("nan")


def is_regular(ratio: float, threshold: float) -> bool:
    """True if the normalized index ``ratio`` is finite, positive and at least ``threshold``."""
    return bool(np.isfinite(ratio) and ratio > 0 and ratio >= threshold)


def start_singularity(robot, q0: np.ndarray, independent, threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
                      reach: np.ndarray | None = None, partition: bool = True, gjm: bool = True) -> str | None:
    """Why the start pose is singular, in one line; None if it is regular.

    The pose is singular when an arm's generalized Jacobian Jg (8) is singular (its index
    sqrt(det(Jg·Jgᵀ)) below :data:`GJM_START_FLOOR` of its scale reach^(linear rows)), or when the
    dependent task velocities cannot be solved from the reactionless constraint (10): the
    normalized index of H̃bh^d not :func:`is_regular` for ``threshold``.

    Parameters
    ----------
    robot : Robot
    q0 : ndarray, shape (nq,)
        The start configuration.
    independent : sequence of str
        The partition's independent task velocities.
    threshold : float
        Lowest regular normalized index (0: only a zero index is singular).
    reach : ndarray, shape (n_arms,), optional
        Each arm's reach, m (the GJM index's scale); default the summed link lengths at ``q0``.
    partition, gjm : bool
        Which of the two conditions to check.
    """
    nm = NumericModel(robot, tuple(independent))
    terms = nm.terms(q0)
    if gjm:
        if reach is None:
            reach = [float(np.sum(np.linalg.norm(np.diff(nm.frame_positions(q0, a.link_frames), axis=0), axis=1)))
                     for a in robot.arms]
        n_lin = 2 if robot.planar else 3
        for k, (arm, g) in enumerate(zip(robot.arms, np.ravel(terms["gjm_index"]))):
            if not (np.isfinite(g) and g >= GJM_START_FLOOR * reach[k] ** n_lin):
                return (f"the start pose problem.phi0 is singular: {arm.name}'s generalized Jacobian (8) is "
                        f"singular there (GJM index {g:.3g}, the arm stretched out or folded), so no joint rates "
                        f"give its task velocities; bend its joints")
    if not partition:
        return None
    Hd = np.asarray(terms["H_bh_d"])
    S = float(np.ravel(terms["S"])[0])
    ratio = normalized_index(S, float(singularity_measure(terms["H_bh_tilde"], NumpyOps)), len(robot.base_angular))
    if is_regular(ratio, threshold):
        return None
    dep = ", ".join(robot.task_names[i] for i in nm.layout.dependent)
    what = (f"det H̃bh^d = {float(np.linalg.det(Hd)):.3g}" if Hd.shape[0] == Hd.shape[1]
            else f"S(H̃bh^d) = {S:.3g}")
    return (f"the start pose problem.phi0 is singular for the problem's partition: the dependent velocities "
            f"({dep}) cannot be solved from the reactionless constraint (10) there ({what}, normalized "
            f"index {ratio:.3g} < {threshold:g}); change problem.phi0 or problem.independent")


# --- the OCPs' smooth bounds ----------------------------------------------------------------------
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
