"""SX Functions of the momentum-reduced model written kinematically, with inverse dynamics.

With zero momentum and the base attitude held, the system is a kinematic chain in φ: the base
position follows from the fixed system CoM (:meth:`rlocp.ocp.stages.OcpFunctions.phi_to_q`) and
the base's linear velocity from zero linear momentum. The reactionless condition (3b) is the
angular rows of Pinocchio's centroidal momentum matrix on the joint columns, ``H̃bm(q)·φ̇ =
A_g,ω,φ(q)·φ̇`` (equal to (3b)'s Schur complement: at zero linear momentum the angular momentum
does not depend on the reference point, and a base translation does not change it). The joint
torques come from RNEA with the base acceleration ``a_b`` as an unknown and the base rows of RNEA
equal to zero (the base is unactuated), so no mass-matrix inverse and no projector is ever
differentiated. docs/ocp.md measures why: on the UR5 pair the Hessian of one interval of the
projector/ABA form had 4.9 M instructions, this one far fewer.

Conventions as in :mod:`rlocp.ocp.stages`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class KinematicReduced:
    """Factory of the kinematic reduced-model Functions for one :class:`OcpFunctions`.

    Parameters
    ----------
    fns : rlocp.ocp.stages.OcpFunctions
    """

    def __init__(self, fns):
        self.fns = fns
        robot, sz = fns.robot, fns.sizes
        self.n, self.nb, self.nv = sz.n, sz.nb, sz.nv
        # rows of the centroidal map (linear xyz, angular xyz) and base columns of v
        self.ang_rows = [5] if robot.planar else [3, 4, 5]
        self.lin_rows = [0, 1] if robot.planar else [0, 1, 2]
        self.lin_cols = list(range(len(robot.base_linear)))
        Ag0 = np.asarray(fns.sym["centroidal_map"](fns.q0))
        # linear momentum from the base's linear velocity (base frame): m·R, constant with the
        # attitude held
        self.A_lin_inv = np.linalg.inv(Ag0[np.ix_(self.lin_rows, self.lin_cols)])
        self.q_of_phi = fns.phi_to_q()

    def reaction_map(self, q):
        """H̃bm (na, n) as the centroidal map's angular rows on the joint columns (numeric or SX)."""
        Ag = self.fns.sym["centroidal_map"](q)
        return Ag[self.ang_rows, self.nb:]

    def reaction(self, q, dphi):
        """(3b) residual ``A_g,ω,φ(q)·φ̇``, (na,), kg·m²/s."""
        Ag = self.fns.sym["centroidal_map"](q)
        return Ag[self.ang_rows, self.nb:] @ dphi

    def reaction_function(self) -> ca.Function:
        """``reactionless(phi, dphi) -> A_g,ω,φ(q(φ))·φ̇`` (na,), kg·m²/s: (3b) alone."""
        phi, dphi = ca.SX.sym("phi", self.n), ca.SX.sym("dphi", self.n)
        return ca.Function("kin_reactionless", [phi, dphi], [self.reaction(self.q_of_phi(phi), dphi)],
                           ["phi", "dphi"], ["reactionless"], {"cse": True})

    def velocity(self, q, dphi):
        """Generalized velocity (nv,) with ω_b = 0 and zero linear momentum."""
        Ag = self.fns.sym["centroidal_map"](q)
        vlin = -ca.DM(self.A_lin_inv) @ (Ag[self.lin_rows, self.nb:] @ dphi)
        return ca.vertcat(vlin, ca.SX.zeros(self.nb - len(self.lin_cols)), dphi)

    def state(self) -> ca.Function:
        """``state(phi, dphi) -> (q, v)`` of the reduced model."""
        phi, dphi = ca.SX.sym("phi", self.n), ca.SX.sym("dphi", self.n)
        q = self.q_of_phi(phi)
        return ca.Function("kin_state", [phi, dphi], [q, self.velocity(q, dphi)], ["phi", "dphi"], ["q", "v"],
                           {"cse": True})

    def point(self) -> ca.Function:
        """``point(phi, dphi, ddphi, ab) -> (reactionless, base, tau)``.

        ``reactionless`` (na,) is (3b); ``base`` (nb,) the base rows of RNEA with base
        acceleration ``ab`` (nb,, Pinocchio's base-frame convention), ``= 0`` for an unactuated
        base; ``tau`` (n,) the joint rows, N·m.
        """
        n, nb = self.n, self.nb
        phi, dphi, ddphi, ab = (ca.SX.sym(s, k) for s, k in (("phi", n), ("dphi", n), ("ddphi", n), ("ab", nb)))
        q = self.q_of_phi(phi)
        v = self.velocity(q, dphi)
        r = self.fns.sym["rnea"](q, v, ca.vertcat(ab, ddphi))
        return ca.Function("kin_point", [phi, dphi, ddphi, ab], [self.reaction(q, dphi), r[:nb], r[nb:]],
                           ["phi", "dphi", "ddphi", "ab"], ["reactionless", "base", "tau"], {"cse": True})

    def interval(self, pieces: int) -> ca.Function:
        """One interval of ``pieces`` equal pieces, each with a constant joint acceleration.

        ``F(phi, dphi, U, AB, h) -> (phi_next, dphi_next, REACT, BASE, TAU, cost)``. ``U`` (n,
        pieces) holds each piece's φ̈ (rad/s²), so φ is exactly quadratic on each piece; ``AB``
        (nb, pieces) the base accelerations at the pieces' midpoints. ``REACT`` (na, pieces − 1)
        is (3b) at the boundaries between pieces (the nodes have their own), ``BASE`` (nb,
        pieces) and ``TAU`` (n, pieces) the base rows and the joint torques at the midpoints, and
        ``cost`` the weighted running cost (energy ∫‖τ‖², acceleration ∫‖φ̈‖²) by the midpoint
        rule on each piece. One (3b) row block per piece matches the continuous problem's n − na
        free joint rates per instant; (3b) at more points per piece over-constrains the quadratic
        and raised the optimal energy 3× on problems/spinning.py (docs/ocp.md).
        """
        n, nb = self.n, self.nb
        phi, dphi = ca.SX.sym("phi", n), ca.SX.sym("dphi", n)
        U, AB, h = ca.SX.sym("U", n, pieces), ca.SX.sym("AB", nb, pieces), ca.SX.sym("h")
        pt = self.point()
        wts = self.fns.settings.objective_weights()
        dt = h / pieces
        R, B, TAU, cost = [], [], [], 0
        ph, dp = phi, dphi
        for j in range(pieces):
            u = U[:, j]
            if j:
                R.append(self.reaction(self.q_of_phi(ph), dp))
            r, b, tau = pt(ph + 0.5 * dt * dp + 0.125 * dt ** 2 * u, dp + 0.5 * dt * u, u, AB[:, j])
            B.append(b)
            TAU.append(tau)
            cost = cost + dt * (wts.get("energy", 0.0) * ca.sumsqr(tau) + wts.get("acceleration", 0.0) * ca.sumsqr(u))
            ph, dp = ph + dt * dp + 0.5 * dt ** 2 * u, dp + dt * u
        REACT = ca.horzcat(*R) if R else ca.SX(len(self.ang_rows), 0)
        return ca.Function("kin_interval", [phi, dphi, U, AB, h],
                           [ph, dp, REACT, ca.horzcat(*B), ca.horzcat(*TAU), cost],
                           ["phi", "dphi", "U", "AB", "h"], ["phi_next", "dphi_next", "REACT", "BASE", "TAU", "cost"],
                           {"cse": True})

    def node(self, final: bool = False) -> ca.Function:
        """``node(phi, dphi) -> (reactionless, singular, clearance)`` at a node (see
        :meth:`rlocp.ocp.stages.OcpFunctions.node_constraints`)."""
        phi, dphi = ca.SX.sym("phi", self.n), ca.SX.sym("dphi", self.n)
        q = self.q_of_phi(phi)
        _, _, sing, clear = self.fns.node_constraints(final)(q, ca.vertcat(ca.SX.zeros(self.nb), dphi))
        return ca.Function("kin_node_final" if final else "kin_node", [phi, dphi],
                           [self.reaction(q, dphi), sing, clear], ["phi", "dphi"],
                           ["reactionless", "singular", "clearance"], {"cse": True})

    def terminal(self) -> ca.Function:
        """``terminal(phi, dphi) -> (position, velocity, orientation)`` of
        :meth:`rlocp.ocp.stages.OcpFunctions.terminal` on the reduced state."""
        phi, dphi = ca.SX.sym("phi", self.n), ca.SX.sym("dphi", self.n)
        q = self.q_of_phi(phi)
        return ca.Function("kin_terminal", [phi, dphi], list(self.fns.terminal()(q, self.velocity(q, dphi))),
                           ["phi", "dphi"], ["position", "velocity", "orientation"], {"cse": True})

    def samples(self) -> ca.Function:
        """``samples(phi, dphi, ddphi) -> (q, v, tau, ab)`` for decoding and guesses: the base
        acceleration ``ab`` (nb,) solved from the base rows (M_bb·a_b = −(M_bφ·φ̈ + h_b)); it
        differentiates a symbolic solve, so it is not for an NLP."""
        n, nb = self.n, self.nb
        phi, dphi, ddphi = ca.SX.sym("phi", n), ca.SX.sym("dphi", n), ca.SX.sym("ddphi", n)
        q = self.q_of_phi(phi)
        v = self.velocity(q, dphi)
        M = self.fns.sym["crba"](q)
        hnl = self.fns.sym["nle"](q, v)
        ab = -ca.solve(M[:nb, :nb], M[:nb, nb:] @ ddphi + hnl[:nb])
        tau = M[nb:, :nb] @ ab + M[nb:, nb:] @ ddphi + hnl[nb:]
        return ca.Function("kin_samples", [phi, dphi, ddphi], [q, v, tau, ab], ["phi", "dphi", "ddphi"],
                           ["q", "v", "tau", "ab"])
