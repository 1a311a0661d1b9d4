"""The replanner: a reactionless correction of the joint reference that re-targets the capture.

At an estimate issued at ``t_k``, the current reference φ_d(t) is corrected from
``t_s = t_k + replan_budget`` to T so that the end-effectors reach the new grapple predictions
at T, in position and velocity:

    δφ̇(t) = P(φ_d(t)) · Σ_i b_i(s) c_i,   s = (t − t_s)/(T − t_s),   b = (s², s³, s⁴),

with P = I − H̃bm⁺ H̃bm the projector on the reactionless joint rates (3b), so the correction
keeps the base attitude to first order. δφ and δφ̇ vanish at t_s (and δφ̈ too), so the new
reference joins the old one smoothly there, whatever the measured compute time. The end-effector
positions at T are those of the planning model with the base's attitude kept and the system's
CoM fixed (zero linear momentum), both taken from the measured state at ``t_k``. Each
Gauss–Newton iteration linearizes them and takes the least-norm ``c`` (3n) that zeroes the
terminal residual (2·dim·n_arms rows): one small least-squares problem, not an OCP.
docs/closed-loop.md discusses the choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicHermiteSpline

from rlocp.dynamics.numeric import NumericModel
from rlocp.simulation.reference import JointReference

#: Largest spacing of the correction's quadrature nodes, s, and their largest number.
NODE_STEP, MAX_NODES = 1.0, 40


@dataclass
class Reference:
    """A joint reference as samples: ``t`` (K,) s, ``phi`` (K, n) rad, ``dphi`` (K, n) rad/s."""

    t: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray

    def interpolant(self) -> JointReference:
        return JointReference(self.t, self.phi, self.dphi, "quintic")


@dataclass
class ReplanOutcome:
    """What one replan returns: ``success``, ``status`` (``"replanned"``, ``"skipped"``, ``"failed"``),
    ``message``, the new reference (None unless replanned), the predicted terminal errors before
    and after (m, m/s), the iterations."""

    success: bool
    status: str
    message: str
    reference: Reference | None
    residual_before: tuple
    residual_after: tuple
    iterations: int


class TerminalMap:
    """End-effector positions at T as a function of φ, for the base attitude and CoM of a measured state.

    ``p(φ) = c + R_b (p_E,rel(φ) − c_rel(φ))``: the EE and CoM positions of the planning model at
    the identity base configuration, turned by the base's rotation ``R_b`` from it and placed so
    the CoM is ``c``.
    """

    def __init__(self, robot, q_meas: np.ndarray, dim: int):
        self.robot, self.dim = robot, dim
        self.model = robot.model
        self.data = self.model.createData()
        self.nm = NumericModel(robot)
        pin.forwardKinematics(self.model, self.data, q_meas)
        R_meas = self.data.oMi[1].rotation.copy()
        pin.forwardKinematics(self.model, self.data, robot.configuration(q_meas[robot.nqb:]))
        self.R_b = R_meas @ self.data.oMi[1].rotation.T  # the base's turn from its identity configuration
        self.c = pin.centerOfMass(self.model, self.data, q_meas).copy()

    def __call__(self, phi: np.ndarray) -> np.ndarray:
        """Positions (n_arms, dim), m."""
        q = self.robot.configuration(np.asarray(phi, dtype=float))
        P, _ = self.nm.ee_poses(q)
        c_rel = pin.centerOfMass(self.model, self.data, q)
        return (self.c + (P - c_rel) @ self.R_b.T)[:, : self.dim]

    def jacobian(self, phi: np.ndarray, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """``p(φ)`` flattened (n_arms·dim,) and its Jacobian (n_arms·dim, n) by central differences."""
        p0 = self(phi).ravel()
        J = np.empty((p0.size, len(phi)))
        for j in range(len(phi)):
            d = np.zeros(len(phi))
            d[j] = eps
            J[:, j] = (self(phi + d).ravel() - self(phi - d).ravel()) / (2 * eps)
        return p0, J


def reactionless_projectors(robot, phi: np.ndarray) -> np.ndarray:
    """Projectors (K, n, n) on the joint rates that keep the base from turning, at the angles ``phi`` (K, n).

    With zero momentum the base velocity is ``ν_b = −M_bb⁻¹ M_bm φ̇``; its angular rows ``A φ̇``
    vanish on the null space of ``A`` (that of H̃bm, (3b)), and ``P = I − A⁺ A``.
    """
    model = robot.model
    data = model.createData()
    nb, ang = robot.nb, list(robot.base_angular)
    out = np.empty((len(phi), robot.n_phi, robot.n_phi))
    for k, ph in enumerate(phi):
        M = pin.crba(model, data, robot.configuration(ph))  # upper triangle; M_bm is in it
        Mbb = np.triu(M[:nb, :nb])
        A = np.linalg.solve(Mbb + np.triu(Mbb, 1).T, M[:nb, nb:])[ang]
        try:
            out[k] = np.eye(robot.n_phi) - A.T @ np.linalg.solve(A @ A.T, A)
        except np.linalg.LinAlgError:  # A loses rank (a singular pose)
            out[k] = np.eye(robot.n_phi) - np.linalg.pinv(A) @ A
    return out


def retarget(robot, ref: Reference, t_s: float, T: float, q_meas: np.ndarray, goal_p: np.ndarray,
             goal_v: np.ndarray, tolerances, iterations: int = 3, threshold: float = 0.1) -> ReplanOutcome:
    """Correct ``ref`` on [t_s, T] so that the end-effectors meet ``goal_p``, ``goal_v`` at T.

    Parameters
    ----------
    robot : Robot
        The planning model.
    ref : Reference
        The reference in force, covering [t_s, T].
    t_s : float
        Start of the correction, s (< T).
    q_meas : ndarray, shape (nq,)
        The measured configuration (its base attitude and CoM are used).
    goal_p, goal_v : ndarray, shape (n_arms, dim)
        Predicted grapple positions (m) and velocities (m/s) at T.
    tolerances : Tolerances
        The problem's capture tolerances (position m, velocity m/s).
    iterations : int
        Most Gauss–Newton iterations.
    threshold : float
        The replan is skipped (status ``"skipped"``) when the predicted errors are below this
        fraction of the tolerances.

    Returns
    -------
    ReplanOutcome
    """
    dim = goal_p.shape[1]
    fmap = TerminalMap(robot, q_meas, dim)
    interp = ref.interpolant()
    M = int(np.clip(np.ceil((T - t_s) / NODE_STEP), 4, MAX_NODES))
    tn = np.linspace(t_s, T, M + 1)
    phi_n, dphi_n = interp.eval_many(tn)
    s = (tn - t_s) / (T - t_s)
    B = np.stack([s ** 2, s ** 3, s ** 4], axis=1)  # (M + 1, 3)
    P = reactionless_projectors(robot, phi_n)  # reused over the iterations (φ changes little)
    n = robot.n_phi
    PW = np.einsum("kij,kb->kibj", P, B).reshape(M + 1, n, 3 * n)  # δφ̇_k = PW_k c
    h = np.diff(tn)
    D = np.zeros_like(PW)  # δφ_k = D_k c (trapezoid)
    D[1:] = np.cumsum(0.5 * h[:, None, None] * (PW[1:] + PW[:-1]), axis=0)

    def residual(phi_T, dphi_T):
        p, J = fmap.jacobian(phi_T)
        r = np.concatenate([p - goal_p.ravel(), J @ dphi_T - goal_v.ravel()])
        return r, J

    def errors(r):
        A = goal_p.shape[0]
        rp, rv = r[: A * dim].reshape(A, dim), r[A * dim:].reshape(A, dim)
        return float(np.linalg.norm(rp, axis=1).max()), float(np.linalg.norm(rv, axis=1).max())

    r, J = residual(phi_n[-1], dphi_n[-1])
    before = errors(r)
    if not np.all(np.isfinite(r)):
        return ReplanOutcome(False, "failed", "the predicted terminal errors are not finite", None, before, before, 0)
    if before[0] < threshold * tolerances.position and before[1] < threshold * tolerances.velocity:
        return ReplanOutcome(True, "skipped", "predicted errors below the threshold", None, before, before, 0)
    c_tot = np.zeros(3 * n)
    it = 0
    for it in range(1, iterations + 1):
        A_mat = np.vstack([J @ D[-1], J @ PW[-1]])
        try:
            c = -np.linalg.lstsq(A_mat, r, rcond=1e-10)[0]
        except np.linalg.LinAlgError as exc:
            return ReplanOutcome(False, "failed", f"least squares failed: {exc}", None, before, before, it)
        c_tot += c
        r, J = residual(phi_n[-1] + D[-1] @ c_tot, dphi_n[-1] + PW[-1] @ c_tot)
        e = errors(r)
        if not np.all(np.isfinite(r)):
            return ReplanOutcome(False, "failed", "the correction became non-finite", None, before, e, it)
        if e[0] < threshold * tolerances.position and e[1] < threshold * tolerances.velocity:
            break
    after = errors(r)
    if after[0] > before[0] and after[1] > before[1]:
        return ReplanOutcome(False, "failed", f"the correction diverged ({before} → {after})", None, before, after, it)
    # the correction at the reference's own samples after t_s (cubic Hermite through the nodes)
    d_phi, d_dphi = np.einsum("kij,j->ki", D, c_tot), np.einsum("kij,j->ki", PW, c_tot)
    spline = CubicHermiteSpline(tn, d_phi, d_dphi, axis=0)
    keep = ref.t < t_s - 1e-9
    t_after = np.union1d([t_s], ref.t[ref.t > t_s + 1e-9])
    phi_a, dphi_a = interp.eval_many(t_after)
    new = Reference(t=np.concatenate([ref.t[keep], t_after]),
                    phi=np.vstack([ref.phi[keep], phi_a + spline(t_after)]),
                    dphi=np.vstack([ref.dphi[keep], dphi_a + spline(t_after, 1)]))
    return ReplanOutcome(True, "replanned", f"{it} Gauss–Newton iterations", new, before, after, it)
