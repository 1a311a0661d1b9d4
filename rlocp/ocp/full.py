"""Transcription ``ocp``: multiple shooting on the full free-floating dynamics.

The state is ``x = (q, v)`` of the whole system, base included. The base stays on its manifold:
each node's configuration is ``q_k = retract(q̄_k, δq_k)`` with a fixed reference ``q̄_k`` (the
initial guess) and a tangent decision ``δq_k`` (nv,), and continuity is written with the
chart's ``error`` (:mod:`rlocp.dynamics.chart`: Pinocchio's integrate/difference conventions,
without their small-angle branch, whose second derivatives are wrong). The controls are the joint
torques, piecewise constant: one piece per RK4 step with ``reactionless_substeps`` (the
default), else one per interval; the base is unactuated (``[0; τ]``). Each interval is one call
of the SX Function :meth:`rlocp.ocp.stages.OcpFunctions.full_stage` (the bridge's ``aba`` inside
RK4 with ``substeps`` steps), mapped over the grid.

Constraints: the initial state; H̃bm(q)·φ̇ = 0 (3b) at every node and at every torque-piece
boundary; terminal EE positions and velocities equal to the moving grapple points' at T; torque
and joint-rate bounds; singularity lower bounds; link–target clearance; optionally
(``hold_attitude``) the base attitude at every node, as bounds on the attitude part of δq.

Decision vector: ``[vec(δQ), vec(V)/s_v, vec(TAU)/s_τ]`` with ``s_v = 1/T`` and ``s_τ`` the largest
guess torque.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.base import OcpMethod
from rlocp.ocp.settings import OcpSettings
from rlocp.ocp.solve import Constraints, Nlp, assemble, bounds
from rlocp.registry import register


@register("ocp")
class FullOcp(OcpMethod):
    """Full-dynamics OCP (module docstring); see :class:`rlocp.ocp.base.OcpMethod` for the
    contract and :class:`rlocp.ocp.settings.OcpSettings` for the settings."""

    settings_class = OcpSettings

    @staticmethod
    def guess_states(fns, guess):
        """Full states and torques of a joint-motion guess at the nodes.

        Returns
        -------
        Qref : ndarray, shape (nq, N + 1)
            Configurations with the base from the fixed CoM and its start attitude.
        V : ndarray, shape (nv, N + 1)
            Velocities with the base from zero momentum.
        TAU : ndarray, shape (n, N)
            The guess's interval-mean torques if it has them (an OCP plan), else the mean of the
            inverse-dynamics torques at the interval's ends (accelerations from finite
            differences), N·m.
        """
        N = guess.phi.shape[0] - 1
        h = float(guess.t[1] - guess.t[0])
        ug = np.diff(guess.dphi, axis=0) / h
        ug = np.vstack([ug, ug[-1:]])
        q, v, _, _, tau = fns.reduced_point().map(N + 1)(guess.phi.T, guess.dphi.T, ug.T)
        tau = np.asarray(tau)
        tau = 0.5 * (tau[:, :-1] + tau[:, 1:]) if guess.tau is None else guess.tau.T
        return np.asarray(q), np.asarray(v), tau

    def pieces(self) -> int:
        """Torque pieces per interval: one per RK4 step with ``reactionless_substeps``, else one."""
        return self.settings.substeps if self.settings.reactionless_substeps else 1

    def transcribe(self, fns, guess) -> Nlp:
        """Build the full-dynamics NLP (MX decision matrices, stage Functions mapped)."""
        t_start = time.perf_counter()
        st, sz = self.settings, fns.sizes
        nv, nb, n, N, m, P = sz.nv, sz.nb, sz.n, st.N, st.substeps, self.pieces()
        T = float(fns.problem.T)
        h = T / N
        Qref, Vg, TAUg = self.guess_states(fns, guess)
        Qref[:, 0] = fns.q0  # the initial state is exactly the reference: δq_0 = 0
        TAUg = np.repeat(TAUg, P, axis=1)
        sv = 1.0 / T
        stau = max(float(np.abs(TAUg).max()), 1e-8)
        Hs = float(np.linalg.norm(np.asarray(fns.sym["H_bm_tilde"](fns.q0))))

        retract, error = fns.chart.retract, fns.chart.error
        F = fns.full_stage(pieces=P)
        path, path_final = fns.node_constraints(False), fns.node_constraints(True)
        term = fns.terminal()

        DQ, Vs, Ts = ca.MX.sym("dq", nv, N + 1), ca.MX.sym("v", nv, N + 1), ca.MX.sym("tau", n, N * P)
        V, TAU = sv * Vs, stau * Ts
        x = ca.vertcat(ca.vec(DQ), ca.vec(Vs), ca.vec(Ts))
        Q = retract.map(N + 1)(ca.DM(Qref), DQ)

        dlo, dhi = bounds(st.joint_velocity_bounds, n)
        tlo, thi = bounds(st.torque_bounds, n)
        lb_dq, ub_dq = np.full((nv, N + 1), -np.inf), np.full((nv, N + 1), np.inf)
        lb_dq[:, 0] = ub_dq[:, 0] = 0.0
        if st.hold_attitude:  # see OcpSettings.hold_attitude: nearly repeats (3b)
            ang = list(fns.robot.base_angular)
            lb_dq[ang, 1:] = ub_dq[ang, 1:] = 0.0
        lb_v, ub_v = np.full((nv, N + 1), -np.inf), np.full((nv, N + 1), np.inf)
        lb_v[nb:, :], ub_v[nb:, :] = (dlo / sv)[:, None], (dhi / sv)[:, None]
        lb_v[:, 0] = ub_v[:, 0] = 0.0
        lbx = np.concatenate([lb_dq.ravel("F"), lb_v.ravel("F"), np.tile(tlo / stau, N * P)])
        ubx = np.concatenate([ub_dq.ravel("F"), ub_v.ravel("F"), np.tile(thi / stau, N * P)])
        x0 = np.concatenate([np.zeros(nv * (N + 1)), (Vg / sv).ravel("F"), (TAUg / stau).ravel("F")])

        c = Constraints()
        qn, vn, QS, VS, cost = F.map(N)(Q[:, :N], V[:, :N], TAU, h)  # (n, P) pieces per call
        c.add("continuity", ca.vec(error.map(N)(Q[:, 1:], qn)), 0.0, 0.0)
        c.add("continuity", ca.vec(V[:, 1:] - vn), 0.0, 0.0, sv)
        react, _, sing, clear = path.map(N - 1)(Q[:, 1:N], V[:, 1:N])
        rf, _, sf, cf = path_final(Q[:, N], V[:, N])
        c.add("reactionless", ca.vertcat(ca.vec(react), rf), 0.0, 0.0, Hs * sv)
        if P > 1:  # (3b) where each torque piece ends inside an interval
            cols = [k * m + (j + 1) * (m // P) - 1 for k in range(N) for j in range(P - 1)]
            rs = fns.reactionless_constraint().map(len(cols))(QS[:, cols], VS[:, cols])
            c.add("reactionless_substeps", ca.vec(rs), 0.0, 0.0, Hs * sv)
        c.add("singularity", ca.vertcat(ca.vec(sing), sf), 0.0, np.inf)
        c.add("clearance", ca.vertcat(ca.vec(clear), cf), 0.0, np.inf)
        c.add_terminal(term(Q[:, N], V[:, N]), sv)
        wts = st.objective_weights()
        J = ca.sum2(cost)
        if wts.get("jerk", 0.0) > 0:
            starts_q = ca.horzcat(*[Q[:, k] if j == 0 else QS[:, k * m + j * (m // P) - 1]
                                    for k in range(N) for j in range(P)])
            starts_v = ca.horzcat(*[V[:, k] if j == 0 else VS[:, k * m + j * (m // P) - 1]
                                    for k in range(N) for j in range(P)])
            A = fns.joint_acceleration().map(N * P)(starts_q, starts_v, TAU)
            J = J + wts["jerk"] * ca.sumsqr(A[:, 1:] - A[:, :-1]) / (h / P)
        return assemble(x, J, c, lbx, ubx, x0, lambda xs: self._decode(fns, xs, Qref, h, sv, stau), t_start,
                        torque_scale=stau, torque_pieces=P)

    def _decode(self, fns, xs, Qref, h, sv, stau) -> dict:
        """Plan arrays from a decision vector, each interval re-integrated in ``m`` RK4 steps,
        ``m`` the smallest multiple of the torque pieces with ``h/m ≤ output_dt`` (K = N·m + 1
        samples); the torque at a sample is that of the piece it starts."""
        sz, N, P = fns.sizes, self.settings.N, self.pieces()
        nv, n = sz.nv, sz.n
        m = P * max(1, int(np.ceil(h / (P * self.settings.output_dt) - 1e-9)))
        DQ = xs[:nv * (N + 1)].reshape(N + 1, nv).T
        V = sv * xs[nv * (N + 1):2 * nv * (N + 1)].reshape(N + 1, nv).T
        TAU = stau * xs[2 * nv * (N + 1):].reshape(N * P, n).T
        Q = np.asarray(fns.chart.retract.map(N + 1)(Qref, DQ))
        Fo = fns.full_stage(substeps=m, pieces=P)
        _, _, QS, VS, _ = (np.asarray(a) for a in Fo.map(N)(Q[:, :N], V[:, :N], TAU, h))
        K = N * m + 1
        q, v, tau = np.zeros((K, sz.nq)), np.zeros((K, nv)), np.zeros((K, n))
        for k in range(N + 1):
            q[k * m], v[k * m] = Q[:, k], V[:, k]
        for k in range(N):
            for j in range(1, m):
                q[k * m + j], v[k * m + j] = QS[:, k * m + j - 1], VS[:, k * m + j - 1]
        piece = np.minimum(np.arange(K) * P // m, N * P - 1)
        tau[:] = TAU[:, piece].T
        return {"t": np.linspace(0.0, N * h, K), "q": q, "v": v, "tau": tau}
