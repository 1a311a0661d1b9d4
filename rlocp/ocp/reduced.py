"""Transcription ``ocp-reduced``: the momentum-reduced model as kinematic multiple shooting.

With zero initial momentum and the base attitude held, the base is algebraic: its position
follows from the fixed system CoM and its linear velocity from zero linear momentum
(:mod:`rlocp.ocp.kinematic`). The shooting state is the joint motion ``(φ, φ̇)`` at the nodes;
each interval has ``substeps`` pieces with a constant joint acceleration ``u = φ̈`` each, so φ is
exactly quadratic on a piece and continuity is linear. The reactionless condition (3b) is an
equality at every node and every piece boundary. The torques come from RNEA at each piece's
midpoint, with the base acceleration as a decision variable and the base rows of RNEA equal to
zero (the base is unactuated); the energy ∫‖τ‖² dt is their midpoint rule. No inverse of the
mass matrix and no null-space projector is differentiated: on the spatial dual arms the Hessian
of one interval of the earlier projector form had 4.9 M instructions (docs/ocp.md). The
singularity and clearance bounds hold at the nodes.

Decision vector: ``[vec(Φ), vec(Φ̇)/s_v, vec(U)/s_u, vec(A_b)/s_u]`` with ``s_v = 1/T``,
``s_u = 1/T²`` (rad, rad/s, rad/s²); ``U`` and ``A_b`` have one column per piece.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.base import OcpMethod
from rlocp.ocp.kinematic import KinematicReduced
from rlocp.ocp.settings import OcpReducedSettings
from rlocp.ocp.solve import Constraints, Nlp, assemble, bounds
from rlocp.registry import register


@register("ocp-reduced")
class ReducedOcp(OcpMethod):
    """Momentum-reduced OCP (module docstring); see :class:`rlocp.ocp.base.OcpMethod` for the
    contract and :class:`rlocp.ocp.settings.OcpReducedSettings` for the settings."""

    settings_class = OcpReducedSettings

    def transcribe(self, fns, guess) -> Nlp:
        """Build the reduced NLP: MX decision matrices, each stage Function mapped over the grid."""
        t_start = time.perf_counter()
        st, sz = self.settings, fns.sizes
        n, nb, N, P = sz.n, sz.nb, st.N, st.substeps
        T = float(fns.problem.T)
        h = T / N
        sv, su = 1.0 / T, 1.0 / T ** 2
        kin = KinematicReduced(fns)
        F = kin.interval(P)
        node, node_final = kin.node(False), kin.node(True)
        term = kin.terminal()
        Hs = float(np.linalg.norm(np.asarray(kin.reaction_map(fns.q0))))

        PHI, DPs, Us = ca.MX.sym("phi", n, N + 1), ca.MX.sym("dphi", n, N + 1), ca.MX.sym("u", n, N * P)
        ABs = ca.MX.sym("ab", nb, N * P)
        DP, U, AB = sv * DPs, su * Us, su * ABs
        x = ca.vertcat(ca.vec(PHI), ca.vec(DPs), ca.vec(Us), ca.vec(ABs))

        # guess: the joint motion with its finite-difference accelerations per piece (the node
        # rates of the guess, linearly interpolated), base accelerations solved at the midpoints
        hp = h / P
        tp = np.linspace(0.0, T, N * P + 1)
        dphi_p = np.column_stack([np.interp(tp, guess.t, guess.dphi[:, j]) for j in range(n)])
        phi_p = np.column_stack([np.interp(tp, guess.t, guess.phi[:, j]) for j in range(n)])
        ug = np.diff(dphi_p, axis=0) / hp
        phim = phi_p[:-1] + 0.5 * hp * dphi_p[:-1] + 0.125 * hp ** 2 * ug
        _, _, tau_g, ab_g = kin.samples().map(N * P)(phim.T, (dphi_p[:-1] + 0.5 * hp * ug).T, ug.T)
        stau = max(float(np.abs(np.asarray(tau_g)).max()), 1e-8)

        dlo, dhi = bounds(st.joint_velocity_bounds, n)
        plo, phi_hi = fns.robot.phi_limits
        lb_phi, ub_phi = np.tile(plo[:, None], N + 1), np.tile(phi_hi[:, None], N + 1)
        lb_phi[:, 0] = ub_phi[:, 0] = guess.phi[0]
        lb_dp, ub_dp = np.tile((dlo / sv)[:, None], N + 1), np.tile((dhi / sv)[:, None], N + 1)
        lb_dp[:, 0] = ub_dp[:, 0] = 0.0
        free_u, free_ab = np.full(n * N * P, np.inf), np.full(nb * N * P, np.inf)
        lbx = np.concatenate([lb_phi.ravel("F"), lb_dp.ravel("F"), -free_u, -free_ab])
        ubx = np.concatenate([ub_phi.ravel("F"), ub_dp.ravel("F"), free_u, free_ab])
        x0 = np.concatenate([guess.phi.ravel(), (guess.dphi / sv).ravel(), (ug / su).ravel(),
                             (np.asarray(ab_g) / su).ravel("F")])

        c = Constraints()
        phn, dpn, REACT, BASE, TAU, cost = F.map(N)(PHI[:, :N], DP[:, :N], U, AB, h)
        c.add("continuity", ca.vec(PHI[:, 1:] - phn), 0.0, 0.0)
        c.add("continuity", ca.vec(DP[:, 1:] - dpn), 0.0, 0.0, sv)
        c.add("base_dynamics", ca.vec(BASE), 0.0, 0.0, stau)
        tlo, thi = st.torque_bounds
        if tlo is not None or thi is not None:
            c.add("torque", ca.vec(TAU), -np.inf if tlo is None else tlo, np.inf if thi is None else thi)
        react, sing, clear = node.map(N - 1)(PHI[:, 1:N], DP[:, 1:N])
        rf, sf, cf = node_final(PHI[:, N], DP[:, N])
        c.add("reactionless", ca.vertcat(ca.vec(react), rf, ca.vec(REACT)), 0.0, 0.0, Hs * sv)
        c.add("singularity", ca.vertcat(ca.vec(sing), sf), 0.0, np.inf)
        c.add("clearance", ca.vertcat(ca.vec(clear), cf), 0.0, np.inf)
        c.add_terminal(term(PHI[:, N], DP[:, N]), sv)
        wts = st.objective_weights()
        J = ca.sum2(cost)
        if wts.get("jerk", 0.0) > 0:
            J = J + wts["jerk"] * ca.sumsqr(U[:, 1:] - U[:, :-1]) / h
        return assemble(x, J, c, lbx, ubx, x0, lambda xs: self._decode(fns, kin, xs, h, sv, su), t_start,
                        torque_scale=stau, pieces=P)

    def _decode(self, fns, kin, xs, h, sv, su) -> dict:
        """Plan arrays from a decision vector: the piecewise-quadratic joint motion sampled every
        ``h/m`` s, ``m`` the smallest multiple of the pieces with ``h/m ≤ output_dt`` (K = N·m + 1
        samples); the torque at a sample is that of the piece it starts (the last sample: the
        last piece's)."""
        n, N, P = fns.sizes.n, self.settings.N, self.settings.substeps
        m = P * max(1, int(np.ceil(h / (P * self.settings.output_dt) - 1e-9)))
        i = 0
        PHI = xs[i:i + n * (N + 1)].reshape(N + 1, n).T
        i += n * (N + 1)
        DP = sv * xs[i:i + n * (N + 1)].reshape(N + 1, n).T
        i += n * (N + 1)
        U = su * xs[i:i + n * N * P].reshape(N * P, n).T
        hp = h / P
        # piece-boundary states, integrated from each node (equal to the next node when converged)
        Pb, Db = np.zeros((n, N * P + 1)), np.zeros((n, N * P + 1))
        for k in range(N):
            ph, dp = PHI[:, k], DP[:, k]
            for j in range(P):
                Pb[:, k * P + j], Db[:, k * P + j] = ph, dp
                u = U[:, k * P + j]
                ph, dp = ph + hp * dp + 0.5 * hp ** 2 * u, dp + hp * u
        Pb[:, -1], Db[:, -1] = PHI[:, N], DP[:, N]
        K, r = N * m + 1, m // P
        piece = np.minimum(np.arange(K) // r, N * P - 1)
        dt = (np.arange(K) - piece * r) * (hp / r)
        ph = Pb[:, piece] + dt * Db[:, piece] + 0.5 * dt ** 2 * U[:, piece]
        dp = Db[:, piece] + dt * U[:, piece]
        ph[:, -1], dp[:, -1] = PHI[:, N], DP[:, N]
        q, v, tau, _ = (np.asarray(a) for a in kin.samples().map(K)(ph, dp, U[:, piece]))
        return {"t": np.linspace(0.0, N * h, K), "q": q.T, "v": v.T, "tau": tau.T}
