"""SX Functions of the momentum-reduced model written kinematically, with inverse dynamics.

With zero momentum and the base attitude held, the system is a kinematic chain in φ: the base
position follows from the fixed system CoM (:func:`rlocp.ocp.formulation.functions.q_of_phi`) and
the base's linear velocity from zero linear momentum. The reactionless condition (3b) is the
angular rows of Pinocchio's centroidal momentum matrix on the joint columns, ``H̃bm(q)·φ̇ =
A_g,ω,φ(q)·φ̇`` (equal to (3b)'s Schur complement: at zero linear momentum the angular momentum
does not depend on the reference point, and a base translation does not change it). The joint
torques come from RNEA with the base acceleration ``a_b`` as an unknown and the base rows of RNEA
equal to zero (the base is unactuated), so no mass-matrix inverse and no projector is ever
differentiated. docs/notes/ocp-measurements.md ("The transcriptions since issue 9") measures why: on the
UR5 pair the Hessian of one interval of the projector/ABA form had 4.9 M instructions, this one
far fewer.

Conventions as in :mod:`rlocp.ocp.formulation.formulation`.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from rlocp.models.robot import BASE_FRAME
from rlocp.ocp.formulation import functions


def rate_square_mean(rate, acc, h):
    """Mean of ‖φ̇(t)‖² over a piece of length ``h`` (s) with constant acceleration ``acc``:
    ``(1/h)∫₀ʰ ‖rate + acc·t‖² dt`` exactly, rad²/s²; ``rate`` and ``acc`` (n,), SX or MX."""
    return ca.sumsqr(rate) + h * ca.dot(rate, acc) + h ** 2 / 3 * ca.sumsqr(acc)


def jerks(dirs, lam, n: int, scale):
    """Each piece's jerk ``j_k = scale · Σ_i λ_ik · d_ik`` (n, K), rad/s³: ``dirs`` (n·na, K) holds
    per piece na unit directions (column blocks of n), ``lam`` (na, K) the decisions. Affine in
    ``lam`` with coefficients that are parameters (the stage-wise premise)."""
    na = lam.size1()
    return scale * sum(dirs[i * n:(i + 1) * n, :] * ca.repmat(lam[i, :], n, 1) for i in range(na))


def jerk_directions(rows: np.ndarray) -> np.ndarray:
    """Unit directions of the jerk of one piece from its (3b) rows ``rows`` (na, n): each row
    normalized, stacked as one column (n·na,). A jerk along the rows of H̃bm gives the piece the
    na degrees of freedom that (3b) at its midpoint takes away, so the piece's cubic can stay
    reactionless between its ends without bending the rest of the motion."""
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    norms = np.maximum(np.linalg.norm(rows, axis=1, keepdims=True), 1e-12)
    return (rows / norms).ravel()


class KinematicReduced:
    """Factory of the kinematic reduced-model Functions for one :class:`Formulation`.

    Parameters
    ----------
    form : rlocp.ocp.formulation.formulation.Formulation
    """

    def __init__(self, form):
        self.form = form
        robot, sz = form.robot, form.sizes
        self.n, self.nb, self.nv = sz.n, sz.nb, sz.nv
        self.n_base = robot.nqb + 3
        # linear rows of the centroidal map and base linear columns of v
        self.lin_rows = [0, 1] if robot.planar else [0, 1, 2]
        self.lin_cols = list(range(len(robot.base_linear)))
        self.n_lin = len(self.lin_cols)
        self.q_of_phi = functions.q_of_phi(form)

    def _syms(self):
        return ca.SX.sym("phi", self.n), ca.SX.sym("dphi", self.n), ca.SX.sym("base", self.n_base)

    def reaction(self, q, dphi):
        """(3b) residual ``H̃bm(q)·φ̇`` (na,), kg·m²/s (:meth:`Formulation.reaction_map`)."""
        return self.form.reaction_map(q) @ dphi

    def reaction_function(self) -> ca.Function:
        """``reactionless(phi, dphi, base) -> H̃bm(q(φ))·φ̇`` (na,), kg·m²/s: (3b) alone;
        ``base`` as in :meth:`rlocp.ocp.formulation.formulation.Formulation.base_values`."""
        phi, dphi, base = self._syms()
        return ca.Function("kin_reactionless", [phi, dphi, base],
                           [self.reaction(self.form.untranslated(self.q_of_phi(phi, base)), dphi)],
                           ["phi", "dphi", "base"], ["reactionless"], {"cse": True})

    def velocity(self, q, dphi):
        """Generalized velocity (nv,) with ω_b = 0 and zero linear momentum, SX or MX.

        The base's linear block of the centroidal map is m·R_b (m the total mass), so the base
        velocity in its own frame is ``−R_bᵀ·A_g,lin,φ·φ̇/m``, with no solve to differentiate."""
        R, joints = self._linear_momentum_parts(q, dphi)
        return ca.vertcat(-(R.T @ joints), ca.DM.zeros(self.nb - self.n_lin), dphi)

    def _linear_momentum_parts(self, q, dphi):
        """``(R_b, A_g,lin,φ·φ̇/m)``: the base rotation's linear block (the centroidal map's base
        block is m·R_b) and the joints' share of the CoM velocity, m/s, world."""
        Ag = self.form.sym["centroidal_map"](q)
        _, R = self.form.sym[f"placement_{BASE_FRAME}"](q)
        return R[self.lin_rows, self.lin_rows], (Ag[self.lin_rows, self.nb:] @ dphi) / self.form.sym.mass

    @staticmethod
    def midpoint(phi, dphi, u, h, jerk=0.0):
        """Joint angles, rates and accelerations at the midpoint of a piece of length ``h`` that
        starts at ``(phi, dphi)`` with acceleration ``u`` and constant ``jerk`` (rad/s³, 0 for
        a quadratic piece): ``(φ + h/2·φ̇ + h²/8·u + h³/48·j, φ̇ + h/2·u + h²/8·j, u + h/2·j)``,
        SX, MX or numbers. Affine in ``(phi, dphi, u, jerk)``, so the transcription forms them
        and the stage-wise derivatives take them as they are."""
        return (phi + 0.5 * h * dphi + 0.125 * h ** 2 * u + h ** 3 / 48 * jerk,
                dphi + 0.5 * h * u + 0.125 * h ** 2 * jerk, u + 0.5 * h * jerk)

    @staticmethod
    def piece_end(phi, dphi, u, h, jerk=0.0):
        """``(φ, φ̇)`` at the end of the piece of :meth:`midpoint` (exact cubic φ)."""
        return phi + h * dphi + 0.5 * h ** 2 * u + h ** 3 / 6 * jerk, dphi + h * u + 0.5 * h ** 2 * jerk

    def reaction_rows(self) -> ca.Function:
        """``rows(phi, base) -> H̃bm(q(φ))`` (na, n), kg·m²/s per rad/s: the rows of (3b), numeric
        use (the jerk directions of :func:`jerks`)."""
        phi, _, base = self._syms()
        return ca.Function("kin_reaction_rows", [phi, base],
                           [self.form.reaction_map(self.form.untranslated(self.q_of_phi(phi, base)))])

    def interval(self) -> ca.Function:
        """The dynamics and cost of one shooting piece with a constant joint acceleration ``u``,
        from its midpoint state (:meth:`midpoint`; the continuity rows are linear, in the
        transcription, :meth:`piece_end`).

        ``F(phi_mid, dphi_mid, u, ab, vb, h, base) -> (base_rows, tau, momentum, cost)``: ``ab``
        (nb,) is the base acceleration at the midpoint and ``vb`` the base's linear velocity
        there (Pinocchio's base-frame convention, m/s), both decisions; ``base_rows`` (nb,) the
        base rows of RNEA there (``= 0`` for an unactuated base), ``tau`` (n,) its joint rows
        (N·m), ``momentum`` the system CoM's velocity, m/s (``= 0``: zero linear momentum, which
        :meth:`velocity` solves in closed form), and ``cost`` the weighted running cost (energy
        ∫‖τ‖², acceleration ∫‖φ̈‖², rate ∫‖φ̇‖²) by the midpoint rule for the torque. One (3b)
        row block per piece (at its end, imposed by the transcription) matches the continuous
        problem's n − na free joint rates per instant; (3b) at more points per piece
        over-constrained the quadratic and raised the optimal energy 3× on problems/spinning.py
        (docs/notes/ocp-measurements.md, "The transcriptions since issue 9").

        Both the midpoint inputs and the base velocity as a decision keep the Hessian small: the
        configuration depends on one input instead of three, the accelerations enter RNEA
        linearly, and RNEA no longer differentiates through the centroidal map: on the dual
        xArm7 the piece's Hessian has 213 k instructions against 519 k before
        (docs/notes/ocp-measurements.md, "Derivatives that scale, continued").
        """
        n, nb = self.n, self.nb
        phi, dphi, base = self._syms()
        u, ab, h = ca.SX.sym("u", n), ca.SX.sym("ab", nb), ca.SX.sym("h")
        vb = ca.SX.sym("vb", self.n_lin)
        # the base translation changes neither the momentum maps nor RNEA (rlocp.ocp.formulation.formulation.
        # Formulation.untranslated), so the piece's dynamics need no CoM solve for it
        qm = self.form.untranslated(self.q_of_phi(phi, base))
        vm = ca.vertcat(vb, ca.SX.zeros(nb - self.n_lin), dphi)
        r = self.form.sym["rnea"](qm, vm, ca.vertcat(ab, u))
        wts = self.form.settings.objective_weights()
        cost = h * (wts.get("energy", 0.0) * ca.sumsqr(r[nb:]) + wts.get("acceleration", 0.0) * ca.sumsqr(u)
                    + wts.get("rate", 0.0) * rate_square_mean(dphi - 0.5 * h * u, u, h))
        return ca.Function("kin_interval", [phi, dphi, u, ab, vb, h, base],
                           [r[:nb], r[nb:], self.com_velocity(qm, vb, dphi), cost],
                           ["phi_mid", "dphi_mid", "u", "ab", "vb", "h", "base"],
                           ["base_rows", "tau", "momentum", "cost"], {"cse": True})

    def com_velocity(self, q, vb, dphi):
        """Velocity of the system CoM, world, m/s (dim,), when the base translates at ``vb``
        (base frame) without turning and the joints move at ``dphi``: ``R_b·vb + A_g,lin,φ·φ̇/m``
        (the base's block of the centroidal map is m·R_b). Zero for :meth:`velocity`'s base."""
        R, joints = self._linear_momentum_parts(q, dphi)
        return R @ vb + joints

    def node(self) -> ca.Function:
        """``node(phi, dphi, base, node[, z]) -> (reactionless, singular, clearance[, lift])`` at
        any node, the final one included through its parameters (see
        :func:`rlocp.ocp.formulation.functions.path`; ``z`` and ``lift`` when the
        singularity bound is lifted)."""
        phi, dphi, base = self._syms()
        path = functions.path(self.form)
        extra = [ca.SX.sym(path.name_in(i), path.sparsity_in(i)) for i in range(2, path.n_in())]
        q = self.q_of_phi(phi, base)
        outs = path(q, ca.vertcat(ca.SX.zeros(self.nb), dphi), *extra)
        return ca.Function("kin_node", [phi, dphi, base, *extra], list(outs),
                           ["phi", "dphi", "base"] + [path.name_in(i) for i in range(2, path.n_in())],
                           [path.name_out(j) for j in range(path.n_out())], {"cse": True})

    def terminal(self) -> ca.Function:
        """``terminal(phi, dphi, base, goal) -> (position, velocity, orientation)`` of
        :func:`rlocp.ocp.formulation.functions.terminal` on the reduced state."""
        phi, dphi, base = self._syms()
        goal = ca.SX.sym("goal", self.form.goal_layout.size)
        q = self.q_of_phi(phi, base)
        return ca.Function("kin_terminal", [phi, dphi, base, goal],
                           list(functions.terminal(self.form)(q, self.velocity(q, dphi), goal)),
                           ["phi", "dphi", "base", "goal"], ["position", "velocity", "orientation"], {"cse": True})

    @cached_property
    def samples(self) -> ca.Function:
        """``samples(phi, dphi, ddphi, base) -> (q, v, tau, ab)`` for decoding and guesses (built
        once): the base acceleration ``ab`` (nb,) solved from the base rows (M_bb·a_b = −(M_bφ·φ̈
        + h_b)); it differentiates a symbolic solve, so it is not for an NLP."""
        n, nb = self.n, self.nb
        phi, dphi, base = self._syms()
        ddphi = ca.SX.sym("ddphi", n)
        q = self.q_of_phi(phi, base)
        v = self.velocity(q, dphi)
        M = self.form.sym["crba"](q)
        hnl = self.form.sym["nle"](q, v)
        ab = -ca.solve(M[:nb, :nb], M[:nb, nb:] @ ddphi + hnl[:nb])
        tau = M[nb:, :nb] @ ab + M[nb:, nb:] @ ddphi + hnl[nb:]
        return ca.Function("kin_samples", [phi, dphi, ddphi, base], [q, v, tau, ab],
                           ["phi", "dphi", "ddphi", "base"], ["q", "v", "tau", "ab"])
