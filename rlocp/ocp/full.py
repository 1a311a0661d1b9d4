"""Transcription ``ocp``: multiple shooting on the full free-floating dynamics, inverse form.

The state is ``x = (q, v)`` of the whole system, base included, so the base attitude is free and
follows the dynamics. Each node's configuration is ``q_k = retract(q̄_k, δq_k)`` with a fixed
reference ``q̄_k`` (the initial guess) and a tangent decision ``δq_k`` (nv,); continuity uses the
chart's ``error`` (:mod:`rlocp.dynamics.chart`: Pinocchio's integrate/difference conventions,
without their small-angle branch). Each interval has ``substeps`` pieces with a constant
generalized acceleration ``a = (a_b, φ̈)`` (nv,) each, integrated exactly in the tangent space
(``q⁺ = retract(q, dt·v + dt²/2·a)``, ``v⁺ = v + dt·a``). The dynamics are Pinocchio's RNEA at
each piece's midpoint: its base rows equal zero (the base is unactuated, no gravity) and its
joint rows are the joint torques. No forward dynamics (ABA) and no mass-matrix inverse is
differentiated: on the dual UR5 the Hessian of one ABA/RK4 interval took 288 s to build and 113
ms to evaluate (docs/ocp.md), which made the spatial OCP unusable.

Constraints: the initial state; H̃bm(q)·φ̇ = 0 (3b) at every node and piece boundary; terminal
EE positions and velocities equal to the moving grapple points' at T; torque, joint-rate and
joint-limit bounds; singularity lower bounds and link–target clearance at the nodes.

Decision vector: ``[vec(δQ), vec(V)/s_v, vec(A)/s_a]`` with ``s_v = 1/T`` and ``s_a = 1/T²``.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.base import OcpMethod
from rlocp.ocp.kinematic import KinematicReduced
from rlocp.ocp.settings import OcpSettings
from rlocp.ocp.solve import Constraints, Nlp, assemble, bounds
from rlocp.registry import register


def full_interval(fns, pieces: int) -> ca.Function:
    """One interval of the inverse-dynamics transcription.

    ``F(q, v, A, h) -> (q_next, v_next, QB, VB, BASE, TAU, cost)``: ``A`` (nv, pieces) holds each
    piece's generalized acceleration; ``QB`` (nq, pieces − 1), ``VB`` (nv, pieces − 1) the states
    at the boundaries between pieces; ``BASE`` (nb, pieces) the base rows of RNEA at the
    midpoints (``= 0``), ``TAU`` (n, pieces) the joint torques there (N·m), and ``cost`` the
    weighted running cost by the midpoint rule.
    """
    sz = fns.sizes
    nq, nv, nb = sz.nq, sz.nv, sz.nb
    q, v, A, h = ca.SX.sym("q", nq), ca.SX.sym("v", nv), ca.SX.sym("A", nv, pieces), ca.SX.sym("h")
    retract, rnea = fns.chart.retract, fns.sym["rnea"]
    wts = fns.settings.objective_weights()
    dt = h / pieces
    QB, VB, BASE, TAU, cost = [], [], [], [], 0
    qs, vs = q, v
    for j in range(pieces):
        a = A[:, j]
        if j:
            QB.append(qs)
            VB.append(vs)
        r = rnea(retract(qs, 0.5 * dt * vs + 0.125 * dt ** 2 * a), vs + 0.5 * dt * a, a)
        BASE.append(r[:nb])
        TAU.append(r[nb:])
        cost = cost + dt * (wts.get("energy", 0.0) * ca.sumsqr(r[nb:]) + wts.get("acceleration", 0.0) * ca.sumsqr(a[nb:]))
        qs, vs = retract(qs, dt * vs + 0.5 * dt ** 2 * a), vs + dt * a
    empty_q, empty_v = ca.SX(nq, 0), ca.SX(nv, 0)
    return ca.Function("full_interval", [q, v, A, h],
                       [qs, vs, ca.horzcat(*QB) if QB else empty_q, ca.horzcat(*VB) if VB else empty_v,
                        ca.horzcat(*BASE), ca.horzcat(*TAU), cost],
                       ["q", "v", "A", "h"], ["q_next", "v_next", "QB", "VB", "BASE", "TAU", "cost"], {"cse": True})


@register("ocp")
class FullOcp(OcpMethod):
    """Full-dynamics OCP (module docstring); see :class:`rlocp.ocp.base.OcpMethod` for the
    contract and :class:`rlocp.ocp.settings.OcpSettings` for the settings."""

    settings_class = OcpSettings

    @staticmethod
    def guess_states(fns, guess):
        """Full states of a joint-motion guess at the nodes.

        Returns
        -------
        Qref : ndarray, shape (nq, N + 1)
            Configurations with the base from the fixed CoM and its start attitude.
        V : ndarray, shape (nv, N + 1)
            Velocities with the base from zero momentum.
        """
        N = guess.phi.shape[0] - 1
        h = float(guess.t[1] - guess.t[0])
        ug = np.diff(guess.dphi, axis=0) / h
        ug = np.vstack([ug, ug[-1:]])
        q, v, _, _, _ = fns.reduced_point().map(N + 1)(guess.phi.T, guess.dphi.T, ug.T)
        return np.asarray(q), np.asarray(v)

    def transcribe(self, fns, guess) -> Nlp:
        """Build the full-dynamics NLP (MX decision matrices, stage Functions mapped)."""
        t_start = time.perf_counter()
        st, sz = self.settings, fns.sizes
        nv, nb, n, N, P = sz.nv, sz.nb, sz.n, st.N, st.substeps
        T = float(fns.problem.T)
        h = T / N
        Qref, Vg = self.guess_states(fns, guess)
        Qref[:, 0] = fns.q0  # the initial state is exactly the reference: δq_0 = 0
        sv, sa = 1.0 / T, 1.0 / T ** 2
        kin = KinematicReduced(fns)
        Hs = float(np.linalg.norm(np.asarray(kin.reaction_map(fns.q0))))

        retract, error = fns.chart.retract, fns.chart.error
        F = full_interval(fns, P)
        path, path_final = fns.node_constraints(False), fns.node_constraints(True)
        term = fns.terminal()
        react_fn = ca.Function("react", [fns._q, fns._v], [kin.reaction(fns._q, fns._v[nb:])])

        DQ, Vs, As = ca.MX.sym("dq", nv, N + 1), ca.MX.sym("v", nv, N + 1), ca.MX.sym("a", nv, N * P)
        V, A = sv * Vs, sa * As
        x = ca.vertcat(ca.vec(DQ), ca.vec(Vs), ca.vec(As))
        Q = retract.map(N + 1)(ca.DM(Qref), DQ)

        # guess of the accelerations: finite differences of the node velocities, per piece
        Ag = np.repeat(np.diff(Vg, axis=1) / h, P, axis=1)
        _, _, _, _, _, TAUg, _ = F.map(N)(Qref[:, :N], Vg[:, :N], Ag, h)
        stau = max(float(np.abs(np.asarray(TAUg)).max()), 1e-8)

        dlo, dhi = bounds(st.joint_velocity_bounds, n)
        plo, phi_hi = fns.robot.phi_limits
        nqb = fns.robot.nqb
        lb_dq, ub_dq = np.full((nv, N + 1), -np.inf), np.full((nv, N + 1), np.inf)
        lb_dq[nb:, :] = plo[:, None] - Qref[nqb:, :]
        ub_dq[nb:, :] = phi_hi[:, None] - Qref[nqb:, :]
        lb_dq[:, 0] = ub_dq[:, 0] = 0.0
        if st.hold_attitude:  # see OcpSettings.hold_attitude
            ang = list(fns.robot.base_angular)
            lb_dq[ang, 1:] = ub_dq[ang, 1:] = 0.0
        lb_v, ub_v = np.full((nv, N + 1), -np.inf), np.full((nv, N + 1), np.inf)
        lb_v[nb:, :], ub_v[nb:, :] = (dlo / sv)[:, None], (dhi / sv)[:, None]
        lb_v[:, 0] = ub_v[:, 0] = 0.0
        free = np.full(nv * N * P, np.inf)
        lbx = np.concatenate([lb_dq.ravel("F"), lb_v.ravel("F"), -free])
        ubx = np.concatenate([ub_dq.ravel("F"), ub_v.ravel("F"), free])
        x0 = np.concatenate([np.zeros(nv * (N + 1)), (Vg / sv).ravel("F"), (Ag / sa).ravel("F")])

        c = Constraints()
        qn, vn, QB, VB, BASE, TAU, cost = F.map(N)(Q[:, :N], V[:, :N], A, h)
        c.add("continuity", ca.vec(error.map(N)(Q[:, 1:], qn)), 0.0, 0.0)
        c.add("continuity", ca.vec(V[:, 1:] - vn), 0.0, 0.0, sv)
        c.add("base_dynamics", ca.vec(BASE), 0.0, 0.0, stau)
        tlo, thi = st.torque_bounds
        if tlo is not None or thi is not None:
            c.add("torque", ca.vec(TAU), -np.inf if tlo is None else tlo, np.inf if thi is None else thi)
        _, _, sing, clear = path.map(N - 1)(Q[:, 1:N], V[:, 1:N])
        _, _, sf, cf = path_final(Q[:, N], V[:, N])
        react = react_fn.map(N)(Q[:, 1:], V[:, 1:])
        if P > 1:
            react = ca.horzcat(react, react_fn.map(N * (P - 1))(QB, VB))
        c.add("reactionless", ca.vec(react), 0.0, 0.0, Hs * sv)
        c.add("singularity", ca.vertcat(ca.vec(sing), sf), 0.0, np.inf)
        c.add("clearance", ca.vertcat(ca.vec(clear), cf), 0.0, np.inf)
        c.add_terminal(term(Q[:, N], V[:, N]), sv)
        wts = st.objective_weights()
        J = ca.sum2(cost)
        if wts.get("jerk", 0.0) > 0:
            J = J + wts["jerk"] * ca.sumsqr(A[nb:, 1:] - A[nb:, :-1]) / (h / P)
        return assemble(x, J, c, lbx, ubx, x0, lambda xs: self._decode(fns, F, xs, Qref, h, sv, sa), t_start,
                        torque_scale=stau, pieces=P)

    def _decode(self, fns, F, xs, Qref, h, sv, sa) -> dict:
        """Plan arrays from a decision vector: each piece sampled every ``h/m`` s along its
        constant acceleration from the piece's start state, ``m`` the smallest multiple of the
        pieces with ``h/m ≤ output_dt`` (K = N·m + 1 samples); the torque at a sample is that of
        the piece it starts (RNEA at the piece's midpoint)."""
        sz, N, P = fns.sizes, self.settings.N, self.settings.substeps
        nv = sz.nv
        m = P * max(1, int(np.ceil(h / (P * self.settings.output_dt) - 1e-9)))
        DQ = xs[:nv * (N + 1)].reshape(N + 1, nv).T
        V = sv * xs[nv * (N + 1):2 * nv * (N + 1)].reshape(N + 1, nv).T
        A = sa * xs[2 * nv * (N + 1):].reshape(N * P, nv).T
        Q = np.asarray(fns.chart.retract.map(N + 1)(Qref, DQ))
        _, _, QB, VB, _, TAU, _ = (np.asarray(a) for a in F.map(N)(Q[:, :N], V[:, :N], A, h))
        # piece start states: the node, then the boundaries inside the interval
        Qp = np.zeros((sz.nq, N * P))
        Vp = np.zeros((nv, N * P))
        for k in range(N):
            Qp[:, k * P], Vp[:, k * P] = Q[:, k], V[:, k]
            for j in range(1, P):
                Qp[:, k * P + j], Vp[:, k * P + j] = QB[:, k * (P - 1) + j - 1], VB[:, k * (P - 1) + j - 1]
        K, r = N * m + 1, m // P
        piece = np.minimum(np.arange(K) // r, N * P - 1)
        s = ((np.arange(K) - piece * r) * (h / m))[None, :]
        dq = s * Vp[:, piece] + 0.5 * s ** 2 * A[:, piece]
        q = np.asarray(fns.chart.retract.map(K)(Qp[:, piece], dq)).T
        v = (Vp[:, piece] + s * A[:, piece]).T
        q[-1], v[-1] = Q[:, N], V[:, N]
        return {"t": np.linspace(0.0, N * h, K), "q": q, "v": v, "tau": TAU[:, piece].T}
