"""Transcription ``ocp-reduced``: the momentum-reduced model as kinematic multiple shooting.

With zero initial momentum and the base attitude held, the base is algebraic: its position
follows from the fixed system CoM and its linear velocity from zero linear momentum
(:mod:`rlocp.ocp.kinematic`). The shooting state is the joint motion ``(φ, φ̇)`` at the nodes;
each interval has ``substeps`` pieces, each its own shooting interval with a constant joint
acceleration ``u = φ̈``, so φ is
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
        """Build the reduced NLP: MX decision matrices, each stage Function mapped over the grid.

        Every piece is its own shooting interval (states at every piece boundary), so each
        mapped Function holds one RNEA and its Hessian stays small; the singularity and
        clearance bounds apply at every ``substeps``-th boundary, the nodes.
        """
        t_start = time.perf_counter()
        st, sz = self.settings, fns.sizes
        n, nb, N, P = sz.n, sz.nb, st.N, st.substeps
        M = N * P
        T = float(fns.problem.T)
        hp = T / M
        sv, su = 1.0 / T, 1.0 / T ** 2
        kin = KinematicReduced(fns)
        F = kin.interval()
        node, node_final = kin.node(False), kin.node(True)
        react_fn = kin.reaction_function()
        term = kin.terminal()
        Hs = float(np.linalg.norm(np.asarray(fns.reaction_map(fns.q0))))

        PHI, DPs, Us = ca.MX.sym("phi", n, M + 1), ca.MX.sym("dphi", n, M + 1), ca.MX.sym("u", n, M)
        ABs = ca.MX.sym("ab", nb, M)
        DP, U, AB = sv * DPs, su * Us, su * ABs
        x = ca.vertcat(ca.vec(PHI), ca.vec(DPs), ca.vec(Us), ca.vec(ABs))

        # guess on the piece grid: the node guess linearly interpolated, finite-difference
        # accelerations, base accelerations solved at the midpoints
        tp = np.linspace(0.0, T, M + 1)
        dphi_p = np.column_stack([np.interp(tp, guess.t, guess.dphi[:, j]) for j in range(n)])
        phi_p = np.column_stack([np.interp(tp, guess.t, guess.phi[:, j]) for j in range(n)])
        ug = np.diff(dphi_p, axis=0) / hp
        phim = phi_p[:-1] + 0.5 * hp * dphi_p[:-1] + 0.125 * hp ** 2 * ug
        _, _, tau_g, ab_g = kin.samples.map(M)(phim.T, (dphi_p[:-1] + 0.5 * hp * ug).T, ug.T)
        stau = max(float(np.abs(np.asarray(tau_g)).max()), 1e-8)

        dlo, dhi = bounds(st.joint_velocity_bounds, n)
        plo, phi_hi = fns.robot.phi_limits
        lb_phi, ub_phi = np.tile(plo[:, None], M + 1), np.tile(phi_hi[:, None], M + 1)
        lb_phi[:, 0] = ub_phi[:, 0] = guess.phi[0]
        lb_dp, ub_dp = np.tile((dlo / sv)[:, None], M + 1), np.tile((dhi / sv)[:, None], M + 1)
        lb_dp[:, 0] = ub_dp[:, 0] = 0.0
        free_u, free_ab = np.full(n * M, np.inf), np.full(nb * M, np.inf)
        lbx = np.concatenate([lb_phi.ravel("F"), lb_dp.ravel("F"), -free_u, -free_ab])
        ubx = np.concatenate([ub_phi.ravel("F"), ub_dp.ravel("F"), free_u, free_ab])
        x0 = np.concatenate([phi_p.ravel(), (dphi_p / sv).ravel(), (ug / su).ravel(),
                             (np.asarray(ab_g) / su).ravel("F")])

        c = Constraints()
        phn, dpn, BASE, TAU, cost = F.map(M)(PHI[:, :M], DP[:, :M], U, AB, hp)
        c.add("continuity", ca.vec(PHI[:, 1:] - phn), 0.0, 0.0)
        c.add("continuity", ca.vec(DP[:, 1:] - dpn), 0.0, 0.0, sv)
        c.add("base_dynamics", ca.vec(BASE), 0.0, 0.0, stau)
        tlo, thi = st.torque_bounds
        if tlo is not None or thi is not None:
            c.add("torque", ca.vec(TAU), -np.inf if tlo is None else tlo, np.inf if thi is None else thi)
        nodes = list(range(P, M, P))
        inner = [i for i in range(1, M) if i % P]
        react, sing, clear = node.map(N - 1)(PHI[:, nodes], DP[:, nodes])
        rf, sf, cf = node_final(PHI[:, M], DP[:, M])
        rin = react_fn.map(len(inner))(PHI[:, inner], DP[:, inner]) if inner else ca.MX(0, 1)
        c.add("reactionless", ca.vertcat(ca.vec(react), rf, ca.vec(rin)), 0.0, 0.0, Hs * sv)
        c.add("singularity", ca.vertcat(ca.vec(sing), sf), 0.0, np.inf)
        c.add("clearance", ca.vertcat(ca.vec(clear), cf), 0.0, np.inf)
        c.add_terminal(term(PHI[:, M], DP[:, M]), sv)
        wts = st.objective_weights()
        J = ca.sum2(cost)
        if wts.get("jerk", 0.0) > 0:
            J = J + wts["jerk"] * ca.sumsqr(U[:, 1:] - U[:, :-1]) / hp
        return assemble(x, J, c, lbx, ubx, x0, lambda xs: self._decode(fns, kin, xs, hp, sv, su), t_start,
                        torque_scale=stau, pieces=P)

    def _decode(self, fns, kin, xs, hp, sv, su) -> dict:
        """Plan arrays from a decision vector: the piecewise-quadratic joint motion sampled every
        ``hp/r`` s on each piece, ``r`` the smallest count with ``hp/r ≤ output_dt``
        (K = N·substeps·r + 1 samples); the torque at a sample is that of the piece it starts."""
        n, M = fns.sizes.n, self.settings.N * self.settings.substeps
        r = max(1, int(np.ceil(hp / self.settings.output_dt - 1e-9)))
        i = 0
        Pb = xs[i:i + n * (M + 1)].reshape(M + 1, n).T
        i += n * (M + 1)
        Db = sv * xs[i:i + n * (M + 1)].reshape(M + 1, n).T
        i += n * (M + 1)
        U = su * xs[i:i + n * M].reshape(M, n).T
        K = M * r + 1
        piece = np.minimum(np.arange(K) // r, M - 1)
        dt = (np.arange(K) - piece * r) * (hp / r)
        ph = Pb[:, piece] + dt * Db[:, piece] + 0.5 * dt ** 2 * U[:, piece]
        dp = Db[:, piece] + dt * U[:, piece]
        ph[:, -1], dp[:, -1] = Pb[:, M], Db[:, M]
        q, v, tau, _ = (np.asarray(a) for a in kin.samples.map(K)(ph, dp, U[:, piece]))
        return {"t": np.linspace(0.0, M * hp, K), "q": q.T, "v": v.T, "tau": tau.T}
