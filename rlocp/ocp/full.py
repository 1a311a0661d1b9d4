"""Transcription ``ocp``: multiple shooting on the full free-floating dynamics.

The state is ``x = (q, v)`` of the whole system, base included. The base stays on its manifold:
each node's configuration is ``q_k = integrate(q̄_k, δq_k)`` with a fixed reference ``q̄_k`` (the
initial guess) and a tangent decision ``δq_k`` (nv,), and continuity is written with Pinocchio's
``difference``. The controls are the joint torques, constant over each interval (zero-order hold, as the
simulator's default feedforward applies them); the base is unactuated (``[0; τ]``). Each
interval is one call of the SX Function :meth:`rlocp.ocp.stages.OcpFunctions.full_stage` (the
bridge's ``aba`` inside RK4 with ``substeps`` steps), mapped over the grid.

Constraints: the initial state; H̃bm(q)·φ̇ = 0 (3b) at every node (and, with
``reactionless_substeps``, at the substep states); the base attitude equal to its start value at
every node, as bounds on the attitude part of δq (the references keep the start attitude); terminal EE positions and
velocities equal to the moving grapple points' at T; torque and joint-rate bounds; singularity
lower bounds; link–target clearance.

Decision vector: ``[vec(δQ), vec(V)/s_v, vec(TAU)/s_τ]`` with ``s_v = 1/T`` and ``s_τ`` the largest
guess torque.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.base import OcpMethod
from rlocp.ocp.settings import OcpSettings
from rlocp.ocp.solve import Constraints, Nlp, bounds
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

    def transcribe(self, fns, guess) -> Nlp:
        """Build the full-dynamics NLP (MX decision matrices, stage Functions mapped)."""
        t_start = time.perf_counter()
        st, sz = self.settings, fns.sizes
        nq, nv, nb, n, N, m = sz.nq, sz.nv, sz.nb, sz.n, st.N, st.substeps
        T = float(fns.problem.T)
        h = T / N
        Qref, Vg, TAUg = self.guess_states(fns, guess)
        sv = 1.0 / T
        stau = max(float(np.abs(TAUg).max()), 1e-8)
        Hs = float(np.linalg.norm(np.asarray(fns.sym["H_bm_tilde"](fns.q0))))

        integ, diff = fns.sym["integrate"], fns.sym["difference"]
        F = fns.full_stage()
        path, path_final = fns.node_constraints(False), fns.node_constraints(True)
        react_fn = fns.reactionless_constraints()
        term = fns.terminal()

        DQ, Vs, Ts = ca.MX.sym("dq", nv, N + 1), ca.MX.sym("v", nv, N + 1), ca.MX.sym("tau", n, N)
        V, TAU = sv * Vs, stau * Ts
        x = ca.vertcat(ca.vec(DQ), ca.vec(Vs), ca.vec(Ts))
        Q = integ.map(N + 1)(ca.DM(Qref), DQ)

        dlo, dhi = bounds(st.joint_velocity_bounds, n)
        tlo, thi = bounds(st.torque_bounds, n)
        lb_dq, ub_dq = np.full((nv, N + 1), -np.inf), np.full((nv, N + 1), np.inf)
        dq0 = np.asarray(diff(ca.DM(Qref[:, 0]), ca.DM(fns.q0))).ravel()
        lb_dq[:, 0] = ub_dq[:, 0] = dq0
        # the base attitude is held by bounds (the references keep the start attitude): as an
        # equality constraint it would nearly repeat the attitude row of the continuity constraint
        if st.hold_attitude:
            ang = list(fns.robot.base_angular)
            lb_dq[ang, 1:] = ub_dq[ang, 1:] = 0.0
        lb_v, ub_v = np.full((nv, N + 1), -np.inf), np.full((nv, N + 1), np.inf)
        lb_v[nb:, :], ub_v[nb:, :] = (dlo / sv)[:, None], (dhi / sv)[:, None]
        lb_v[:, 0] = ub_v[:, 0] = 0.0
        lbx = np.concatenate([lb_dq.ravel("F"), lb_v.ravel("F"), np.tile(tlo / stau, N)])
        ubx = np.concatenate([ub_dq.ravel("F"), ub_v.ravel("F"), np.tile(thi / stau, N)])
        x0 = np.concatenate([np.zeros(nv * (N + 1)), (Vg / sv).ravel("F"), (TAUg / stau).ravel("F")])

        c = Constraints()
        qn, vn, QS, VS, cost = F.map(N)(Q[:, :N], V[:, :N], TAU, TAU, h)
        c.add("continuity", ca.vec(diff.map(N)(Q[:, 1:], qn)), 0.0, 0.0)
        c.add("continuity", ca.vec(V[:, 1:] - vn), 0.0, 0.0, sv)
        react, _, sing, clear = path.map(N - 1)(Q[:, 1:N], V[:, 1:N])
        rf, _, sf, cf = path_final(Q[:, N], V[:, N])
        c.add("reactionless", ca.vertcat(ca.vec(react), rf), 0.0, 0.0, Hs * sv)
        if st.reactionless_substeps and m > 1:
            cols = [k * m + j for k in range(N) for j in range(m - 1)]
            rs, as_ = react_fn.map(len(cols))(QS[:, cols], VS[:, cols])
            c.add("reactionless_substeps", ca.vec(rs), 0.0, 0.0, Hs * sv)
            c.add("attitude_substeps", ca.vec(as_), 0.0, 0.0)
        c.add("singularity", ca.vertcat(ca.vec(sing), sf), 0.0, np.inf)
        c.add("clearance", ca.vertcat(ca.vec(clear), cf), 0.0, np.inf)
        perr, verr, ori = term(Q[:, N], V[:, N])
        c.add("terminal_position", perr, 0.0, 0.0)
        c.add("terminal_velocity", verr, 0.0, 0.0, sv)
        c.add("terminal_orientation", ori, 0.0, np.inf)
        wts = st.objective_weights()
        J = ca.sum2(cost)
        if wts.get("jerk", 0.0) > 0:
            A = fns.joint_acceleration().map(N)(Q[:, :N], V[:, :N], TAU)
            J = J + wts["jerk"] * ca.sumsqr(A[:, 1:] - A[:, :-1]) / h
        g, lbg, ubg = c.build()
        J0 = float(ca.Function("J", [x], [J])(x0))
        scale = 1.0 / J0 if J0 > 0 else 1.0

        def decode(xs: np.ndarray) -> dict:
            return self._decode(fns, xs, F, Qref, h, sv, stau)

        return Nlp(x=x, f=scale * J, g=g, lbx=lbx, ubx=ubx, x0=x0, lbg=lbg, ubg=ubg, decode=decode,
                   objective_scale=scale, t_setup=time.perf_counter() - t_start,
                   info={"constraints": c.count, "objective_at_guess": J0, "torque_scale": stau})

    def _decode(self, fns, xs, F, Qref, h, sv, stau) -> dict:
        """Plan arrays from a decision vector, each interval re-integrated in
        ``ceil(h/output_dt)`` RK4 steps (K = N·that + 1 samples), torques linear in between."""
        sz, N = fns.sizes, self.settings.N
        nv, n = sz.nv, sz.n
        m = max(1, int(np.ceil(h / self.settings.output_dt - 1e-9)))
        DQ = xs[:nv * (N + 1)].reshape(N + 1, nv).T
        V = sv * xs[nv * (N + 1):2 * nv * (N + 1)].reshape(N + 1, nv).T
        TAU = stau * xs[2 * nv * (N + 1):].reshape(N, n).T
        Q = np.asarray(fns.sym["integrate"].map(N + 1)(Qref, DQ))
        Fo = fns.full_stage(substeps=m) if m != self.settings.substeps else F
        _, _, QS, VS, _ = (np.asarray(a) for a in Fo.map(N)(Q[:, :N], V[:, :N], TAU, TAU, h))
        K = N * m + 1
        q, v, tau = np.zeros((K, sz.nq)), np.zeros((K, nv)), np.zeros((K, n))
        for k in range(N + 1):
            q[k * m], v[k * m], tau[k * m] = Q[:, k], V[:, k], TAU[:, min(k, N - 1)]
        for k in range(N):
            for j in range(1, m):
                i = k * m + j
                q[i], v[i], tau[i] = QS[:, k * m + j - 1], VS[:, k * m + j - 1], TAU[:, k]
        return {"t": np.linspace(0.0, N * h, K), "q": q, "v": v, "tau": tau}
