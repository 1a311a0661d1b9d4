"""Transcription ``ocp-reduced``: momentum-reduced multiple shooting.

With zero initial momentum and the base attitude held, the base is algebraic: its twist follows
from momentum conservation and its position from the fixed system CoM. The shooting state is the
joint motion ``(φ, w)`` with the joint rates ``φ̇ = P(φ)·w`` projected onto the reaction null
space of H̃bm (3b), so the motion is reactionless between the nodes as well, and the control is
``u = ẇ`` (rad/s², piecewise constant). At the nodes ``H̃bm·w = 0``, so there ``w = φ̇`` and
the nodes carry the issue's state ``(φ, φ̇)``. The torques come from the free-floating inverse
dynamics (CRBA + non-linear effects) of :meth:`rlocp.ocp.stages.OcpFunctions.reduced_point`.

Decision vector, node by node: ``[φ_0, w_0, u_0, φ_1, w_1, u_1, ..., φ_N, w_N]``, each block
scaled by its characteristic size (φ: 1 rad, w: 1/T rad/s, u: 1/T² rad/s²).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.base import OcpMethod
from rlocp.ocp.settings import OcpReducedSettings
from rlocp.ocp.solve import Constraints, Nlp, assemble, bounds
from rlocp.registry import register


@register("ocp-reduced")
class ReducedOcp(OcpMethod):
    """Momentum-reduced OCP (module docstring); see :class:`rlocp.ocp.base.OcpMethod` for the
    contract and :class:`rlocp.ocp.settings.OcpReducedSettings` for the settings."""

    settings_class = OcpReducedSettings

    def transcribe(self, fns, guess) -> Nlp:
        """Build the reduced NLP: MX decision matrices, each stage Function mapped over the grid
        (``expand`` in the settings turns the whole NLP into SX when Ipopt's solver is built)."""
        t_start = time.perf_counter()
        st, sz = self.settings, fns.sizes
        n, N, m = sz.n, st.N, st.substeps
        T = float(fns.problem.T)
        h = T / N
        sw, su = 1.0 / T, 1.0 / T ** 2
        F = fns.reduced_stage()
        node, node_final = fns.reduced_node(False), fns.reduced_node(True)
        term = fns.reduced_terminal()
        Hs = float(np.linalg.norm(np.asarray(fns.sym["H_bm_tilde"](fns.q0))))

        PHI, Ws, Us = ca.MX.sym("phi", n, N + 1), ca.MX.sym("w", n, N + 1), ca.MX.sym("u", n, N)
        W, U = sw * Ws, su * Us
        x = ca.vertcat(ca.vec(PHI), ca.vec(Ws), ca.vec(Us))

        # bounds and guess, in scaled units (column-major, like ca.vec)
        dlo, dhi = bounds(st.joint_velocity_bounds, n)
        lb_phi, ub_phi = np.full((n, N + 1), -np.inf), np.full((n, N + 1), np.inf)
        lb_phi[:, 0] = ub_phi[:, 0] = guess.phi[0]
        lb_w, ub_w = np.tile((dlo / sw)[:, None], N + 1), np.tile((dhi / sw)[:, None], N + 1)
        lb_w[:, 0] = ub_w[:, 0] = 0.0
        ug = np.diff(guess.dphi, axis=0) / h
        lbx = np.concatenate([lb_phi.ravel("F"), lb_w.ravel("F"), np.full(n * N, -np.inf)])
        ubx = np.concatenate([ub_phi.ravel("F"), ub_w.ravel("F"), np.full(n * N, np.inf)])
        x0 = np.concatenate([guess.phi.ravel(), (guess.dphi / sw).ravel(), (ug / su).ravel()])

        c = Constraints()
        phn, wn, PHS, WS, TAU, cost = F.map(N)(PHI[:, :N], W[:, :N], U, h)
        c.add("continuity", ca.vec(PHI[:, 1:] - phn), 0.0, 0.0)
        c.add("continuity", ca.vec(W[:, 1:] - wn), 0.0, 0.0, sw)
        tlo, thi = st.torque_bounds
        if tlo is not None or thi is not None:
            c.add("torque", ca.vec(TAU), -np.inf if tlo is None else tlo, np.inf if thi is None else thi)
        react, sing, clear = node.map(N - 1)(PHI[:, 1:N], W[:, 1:N])
        rf, sf, cf = node_final(PHI[:, N], W[:, N])
        c.add("reactionless", ca.vertcat(ca.vec(react), rf), 0.0, 0.0, Hs * sw)
        c.add("singularity", ca.vertcat(ca.vec(sing), sf), 0.0, np.inf)
        c.add("clearance", ca.vertcat(ca.vec(clear), cf), 0.0, np.inf)
        if st.path_substeps and m > 1:
            # singularity and clearance also at the substep states inside the intervals
            cols = [k * m + j for k in range(N) for j in range(m - 1)]
            _, ss, cs = node.map(len(cols))(PHS[:, cols], WS[:, cols])
            c.add("singularity_substeps", ca.vec(ss), 0.0, np.inf)
            c.add("clearance_substeps", ca.vec(cs), 0.0, np.inf)
        c.add_terminal(term(PHI[:, N], W[:, N]), sw)
        wts = st.objective_weights()
        J = ca.sum2(cost)
        if wts.get("jerk", 0.0) > 0:
            J = J + wts["jerk"] * ca.sumsqr(U[:, 1:] - U[:, :-1]) / h
        return assemble(x, J, c, lbx, ubx, x0, lambda xs: self._decode(fns, xs, F, h, sw, su), t_start)

    def _decode(self, fns, xs, F, h, sw, su) -> dict:
        """Plan arrays from a decision vector, each interval re-integrated in
        ``ceil(h/output_dt)`` RK4 steps (K = N·that + 1 samples)."""
        n, N = fns.sizes.n, self.settings.N
        m = max(1, int(np.ceil(h / self.settings.output_dt - 1e-9)))
        PHI = xs[:n * (N + 1)].reshape(N + 1, n).T
        W = sw * xs[n * (N + 1):2 * n * (N + 1)].reshape(N + 1, n).T
        U = su * xs[2 * n * (N + 1):].reshape(N, n).T
        Fo = fns.reduced_stage(substeps=m) if m != self.settings.substeps else F
        _, _, PH, WS, TAU, _ = (np.asarray(a) for a in Fo.map(N)(PHI[:, :N], W[:, :N], U, h))
        ph = np.concatenate([PHI[:, :1], PH], axis=1)
        ww = np.concatenate([W[:, :1], WS], axis=1)
        for k in range(N):  # each interval ends at the next node (equal at a converged solution)
            ph[:, (k + 1) * m] = PHI[:, k + 1]
            ww[:, (k + 1) * m] = W[:, k + 1]
        tau = np.zeros((n, N * m + 1))
        for k in range(N):
            tau[:, k * m:(k + 1) * m] = TAU[:, k * (m + 1):k * (m + 1) + m]
        tau[:, N * m] = TAU[:, -1]
        K = N * m + 1
        uu = np.concatenate([np.repeat(U, m, axis=1), U[:, -1:]], axis=1)
        q, v, _, _, _ = fns.reduced_point().map(K)(ph, ww, uu)
        return {"t": np.linspace(0.0, N * h, K), "q": np.asarray(q).T, "v": np.asarray(v).T, "tau": tau.T}
