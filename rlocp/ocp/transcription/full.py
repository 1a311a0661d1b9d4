"""Transcription ``ocp``: multiple shooting on the full free-floating dynamics, inverse form.

The state is ``x = (q, v)`` of the whole system, base included, so the base attitude is free and
follows the dynamics. Each node's configuration is ``q_k = retract(q̄_k, δq_k)`` with a fixed
reference ``q̄_k`` (the initial guess) and a tangent decision ``δq_k`` (nv,); continuity uses the
chart's ``error`` (:mod:`rlocp.dynamics.chart`: Pinocchio's integrate/difference conventions,
without their small-angle branch). Each interval has ``substeps`` pieces with a constant
generalized acceleration ``a = (a_b, φ̈)`` (nv,) each and its own shooting interval, integrated
exactly in the tangent space
(``q⁺ = retract(q, dt·v + dt²/2·a)``, ``v⁺ = v + dt·a``). The dynamics are Pinocchio's RNEA at
each piece's midpoint: its base rows equal zero (the base is unactuated, no gravity) and its
joint rows are the joint torques. No forward dynamics (ABA) and no mass-matrix inverse is
differentiated: on the dual UR5 the Hessian of one ABA/RK4 interval took 288 s to build and 113
ms to evaluate (docs/notes/ocp-measurements.md, "The transcriptions since issue 9"), which made the
spatial OCP unusable.

Constraints: the initial state; H̃bm(q)·φ̇ = 0 (3b) at every node and piece boundary; terminal
EE positions and velocities equal to the moving grapple points' at T; torque, joint-rate and
joint-limit bounds; singularity lower bounds and link–target clearance at the nodes.

Decision vector: ``[vec(δQ), vec(V)/s_v, vec(A)/s_a, vec(Z)]`` with ``s_v = 1/T`` and ``s_a = 1/T²``;
``Z`` are the lifted singularity bound's variables at nodes 1..N (``OcpSettings.lift_singularity``).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.transcription.guess import lift_guess
from rlocp.ocp.transcription.kinematic import KinematicReduced, jerk_directions, jerks, rate_square_mean
from rlocp.ocp.nlp.assembly import Constraints, bounds, finish_template, scale_values
from rlocp.ocp.nlp.stagewise import StageCalls
from rlocp.ocp.nlp.template import NlpTemplate, NlpValues, ParameterLayout
from rlocp.ocp.formulation import functions


def full_interval(form) -> ca.Function:
    """One shooting piece of the inverse-dynamics transcription, with a constant generalized
    acceleration and a constant jerk.

    ``F(q, v, a, h, j) -> (q_next, v_next, base, tau, reaction_mid, cost)``: ``a`` (nv,) is the
    piece's acceleration at its start and ``j`` (nv,) its jerk (zero on the base rows; zero
    without ``midpoint_reactionless``); ``q_next = retract(q, h·v + h²/2·a + h³/6·j)``,
    ``v_next = v + h·a + h²/2·j``; ``base`` (nb,) the base rows of RNEA at the midpoint (``= 0``),
    ``tau`` (n,) its joint rows (N·m), ``reaction_mid`` (na,) (3b) at the midpoint, kg·m²/s, and
    ``cost`` the weighted running cost by the midpoint rule.
    """
    sz = form.sizes
    nb = sz.nb
    q, v, a, h = ca.SX.sym("q", sz.nq), ca.SX.sym("v", sz.nv), ca.SX.sym("a", sz.nv), ca.SX.sym("h")
    j = ca.SX.sym("j", sz.nv)
    retract = form.chart.retract
    wts = form.settings.objective_weights()
    qm, vm, am = retract(q, 0.5 * h * v + 0.125 * h ** 2 * a + h ** 3 / 48 * j), v + 0.5 * h * a + 0.125 * h ** 2 * j, \
        a + 0.5 * h * j
    r = form.sym["rnea"](qm, vm, am)
    cost = h * (wts.get("energy", 0.0) * ca.sumsqr(r[nb:]) + wts.get("acceleration", 0.0) * ca.sumsqr(am[nb:])
                + wts.get("rate", 0.0) * rate_square_mean(v[nb:], am[nb:], h))
    react = form.reaction_map(form.untranslated(qm)) @ vm[nb:]
    return ca.Function("full_interval", [q, v, a, h, j],
                       [retract(q, h * v + 0.5 * h ** 2 * a + h ** 3 / 6 * j), v + h * a + 0.5 * h ** 2 * j, r[:nb],
                        r[nb:], react, cost],
                       ["q", "v", "a", "h", "j"], ["q_next", "v_next", "base", "tau", "reaction_mid", "cost"],
                       {"cse": True})


def free_floating_torque(form) -> ca.Function:
    """``tau(q, v, ddphi) -> tau`` (n,), N·m: the joint torques of the free-floating inverse
    dynamics, with the base acceleration that makes the base wrench zero (CRBA and non-linear
    effects; a symbolic solve, for decoding only, not for an NLP)."""
    sz = form.sizes
    nb = sz.nb
    q, v, ddphi = ca.SX.sym("q", sz.nq), ca.SX.sym("v", sz.nv), ca.SX.sym("ddphi", sz.n)
    M = form.sym["crba"](q)
    h = form.sym["nle"](q, v)
    ab = -ca.solve(M[:nb, :nb], M[:nb, nb:] @ ddphi + h[:nb])
    return ca.Function("free_floating_torque", [q, v, ddphi], [M[nb:, :nb] @ ab + M[nb:, nb:] @ ddphi + h[nb:]])


def on_tangent(fn: ca.Function, form, name: str) -> ca.Function:
    """``fn`` with its first input, a configuration ``q``, replaced by ``(q_ref, dq)``:
    ``G(q_ref, dq, *rest) = fn(retract(q_ref, dq), *rest)``. The tangent decision ``dq`` then
    enters the stage call linearly (:mod:`rlocp.ocp.nlp.stagewise`)."""
    qref, dq = ca.SX.sym("q_ref", form.sizes.nq), ca.SX.sym("dq", form.sizes.nv)
    rest = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(1, fn.n_in())]
    out = fn(form.chart.retract(qref, dq), *rest)
    out = [out] if isinstance(out, ca.SX) else list(out)
    return ca.Function(name, [qref, dq, *rest], out, ["q_ref", "dq"] + [fn.name_in(i) for i in range(1, fn.n_in())],
                       [fn.name_out(j) for j in range(fn.n_out())], {"cse": True})


def full_piece(form, F: ca.Function) -> ca.Function:
    """One piece of the transcription on the tangent decisions, with its continuity defect.

    ``G(q_ref, dq, v, a, h, j, q_ref_next, dq_next) -> (defect, v_next, base, tau, reaction_mid,
    cost)``: the piece of :func:`full_interval` from ``retract(q_ref, dq)``, and
    ``defect = error(retract(q_ref_next, dq_next), q_next)`` (nv,), ``= 0`` for continuity.
    """
    sz = form.sizes
    qref, dq, qref1, dq1 = (ca.SX.sym(n, k) for n, k in (("q_ref", sz.nq), ("dq", sz.nv), ("q_ref_next", sz.nq),
                                                          ("dq_next", sz.nv)))
    v, a, h, j = ca.SX.sym("v", sz.nv), ca.SX.sym("a", sz.nv), ca.SX.sym("h"), ca.SX.sym("j", sz.nv)
    retract = form.chart.retract
    qn, vn, base, tau, react, cost = F(retract(qref, dq), v, a, h, j)
    defect = form.chart.error(retract(qref1, dq1), qn)
    return ca.Function("full_piece", [qref, dq, v, a, h, j, qref1, dq1], [defect, vn, base, tau, react, cost],
                       ["q_ref", "dq", "v", "a", "h", "j", "q_ref_next", "dq_next"],
                       ["defect", "v_next", "base", "tau", "reaction_mid", "cost"], {"cse": True})


def guess_times(st, T: float) -> np.ndarray:
    """The piece boundaries (N·substeps + 1,), s: where a plan is sampled for the guess.

    Sampled at the nodes only, the guess interpolated φ and φ̇ linearly in between, which are
    not one motion: from the dual xArm7's reduced plan (N = 10) the guess then broke the
    configuration continuity by 0.45 and the base rows by 2.5 (scaled), and ``ocp`` took 56
    iterations; sampled at the pieces, 36, to a 1.2 % lower objective
    (docs/notes/ocp-measurements.md, "Warm start and guesses")."""
    return np.linspace(0.0, T, st.N * st.substeps + 1)


def guess_states(form, kin, guess, t):
    """Full states of a joint-motion guess, linearly interpolated to the times ``t``.

    Returns
    -------
    Qref : ndarray, shape (nq, len(t))
        Configurations with the base from the fixed CoM and its start attitude.
    V : ndarray, shape (nv, len(t))
        Velocities with the base from zero momentum (and ω_b = 0).
    """
    n = guess.phi.shape[1]
    phi = np.column_stack([np.interp(t, guess.t, guess.phi[:, j]) for j in range(n)])
    dphi = np.column_stack([np.interp(t, guess.t, guess.dphi[:, j]) for j in range(n)])
    q, v, _, _ = kin.samples.map(len(t))(phi.T, dphi.T, np.zeros((n, len(t))), form.base_values())
    return np.asarray(q), np.asarray(v)


def build(form) -> NlpTemplate:
    """Build the full-dynamics NLP template (MX decision matrices and parameters, stage
    Functions mapped).

    Every piece is its own shooting interval (states at every piece boundary), so each
    mapped Function holds one RNEA; the singularity and clearance bounds apply at every
    ``substeps``-th boundary, the nodes. Parameters (:func:`values`): ``qref`` (the
    reference configurations of the tangent decisions, the first one the start), ``goal``,
    ``node``, ``T`` and the scales.
    """
    t_start = time.perf_counter()
    st, sz = form.settings, form.sizes
    nv, nb, N, P = sz.nv, sz.nb, st.N, st.substeps
    M = N * P
    n, na, mid = sz.n, sz.na, st.use_midpoint(form.robot)
    layout = ParameterLayout([("qref", (sz.nq, M + 1)), *form.problem_blocks(N),
                              *([("jerk_dirs", (n * na, M))] if mid else [])])
    p, par = layout.symbols()
    T = par["T"]
    hp, sv, sa = T / M, 1.0 / T, 1.0 / T ** 2
    F = full_interval(form)
    piece = full_piece(form, F)
    path = on_tangent(functions.path(form), form, "full_path")
    term = on_tangent(functions.terminal(form), form, "full_terminal")
    react_fn = on_tangent(functions.reactionless(form), form, "full_reactionless")

    DQ, Vs, As = ca.MX.sym("dq", nv, M + 1), ca.MX.sym("v", nv, M + 1), ca.MX.sym("a", nv, M)
    V, A = sv * Vs, sa * As
    Z = ca.MX.sym("z", form.lift_size, N)  # the lifted singularity bound's variables, nodes 1..N
    LAM = ca.MX.sym("jerk", na if mid else 0, M)  # each piece's jerk along its momentum directions
    x = ca.vertcat(ca.vec(DQ), ca.vec(Vs), ca.vec(As), ca.vec(Z), ca.vec(LAM))
    QR = par["qref"]
    JK = ca.vertcat(ca.MX.zeros(nb, M), jerks(par["jerk_dirs"], LAM, n, sa / T) if mid else ca.MX.zeros(n, M))

    c, calls = Constraints(), StageCalls()
    defect, vn, BASE, TAU, rmid, cost = calls(piece, M, QR[:, :M], DQ[:, :M], V[:, :M], A, hp, JK, QR[:, 1:],
                                              DQ[:, 1:])
    c.add("continuity", ca.vec(defect), 0.0, 0.0)
    c.add("continuity", ca.vec(V[:, 1:] - vn), 0.0, 0.0, sv)
    c.add_dynamics(BASE, TAU, par["torque_scale"], st.torque_bounds)
    nodes = list(range(P, M + 1, P))
    _, sing, clear, *lift = calls(path, N, QR[:, nodes], DQ[:, nodes], V[:, nodes], par["node"],
                                  *([Z] if form.lifted else []))
    react, = calls(react_fn, M, QR[:, 1:], DQ[:, 1:], V[:, 1:])
    c.add("reactionless", ca.vertcat(ca.vec(react), ca.vec(rmid) if mid else ca.MX(0, 1)), 0.0, 0.0,
          par["reaction_scale"] * sv)
    c.add("singularity", ca.vec(sing), 0.0, np.inf)
    c.add("clearance", ca.vec(clear), 0.0, np.inf)
    c.add_lift(lift)
    c.add_terminal(calls(term, 1, QR[:, M], DQ[:, M], V[:, M], par["goal"]), sv)
    wts = st.objective_weights()
    J = ca.sum2(cost)
    if wts.get("jerk", 0.0) > 0:
        J = J + wts["jerk"] * ca.sumsqr(A[nb:, 1:] - A[nb:, :-1]) / hp
    tpl = finish_template(x, p, par, layout, J, c, st.normalize_rows, t_start, calls=calls, pieces=P)
    tpl.data.update(F=F, kin=KinematicReduced(form))
    return tpl


def values(form, tpl: NlpTemplate, guess) -> NlpValues:
    """The numbers of ``form``'s problem for ``tpl``: the reference configurations and
    velocities of the guess on the piece grid (finite-difference accelerations), the
    bounds and the parameters."""
    st, sz = form.settings, form.sizes
    nv, nb, n, N, P = sz.nv, sz.nb, sz.n, st.N, st.substeps
    M = N * P
    T = float(form.problem.T)
    hp, sv, sa = T / M, 1.0 / T, 1.0 / T ** 2
    F = tpl.data["F"]
    Qref, Vg = guess_states(form, tpl.data["kin"], guess, np.linspace(0.0, T, M + 1))
    Qref[:, 0] = form.start.q  # the initial state is exactly the reference: δq_0 = 0
    Vg[:, 0] = 0.0
    Ag = np.diff(Vg, axis=1) / hp  # finite-difference accelerations of the guess
    _, _, _, TAUg, _, _ = F.map(M)(Qref[:, :M], Vg[:, :M], Ag, hp, np.zeros((nv, M)))
    stau = max(float(np.abs(np.asarray(TAUg)).max()), 1e-8)

    dlo, dhi = bounds(st.joint_velocity_bounds, n)
    plo, phi_hi = form.phi_bounds()
    nqb = form.robot.nqb
    lb_dq, ub_dq = np.full((nv, M + 1), -np.inf), np.full((nv, M + 1), np.inf)
    lb_dq[nb:, :] = plo[:, None] - Qref[nqb:, :]
    ub_dq[nb:, :] = phi_hi[:, None] - Qref[nqb:, :]
    lb_dq[:, 0] = ub_dq[:, 0] = 0.0
    if st.hold_attitude:  # see OcpSettings.hold_attitude
        ang = list(form.robot.base_angular)
        lb_dq[ang, 1:] = ub_dq[ang, 1:] = 0.0
    lb_v, ub_v = np.full((nv, M + 1), -np.inf), np.full((nv, M + 1), np.inf)
    lb_v[nb:, :], ub_v[nb:, :] = (dlo / sv)[:, None], (dhi / sv)[:, None]
    lb_v[:, 0] = ub_v[:, 0] = 0.0
    mid = st.use_midpoint(form.robot)
    n_jerk = sz.na * M if mid else 0
    free = np.full(nv * M + form.lift_size * N + n_jerk, np.inf)
    lbx = np.concatenate([lb_dq.ravel("F"), lb_v.ravel("F"), -free])
    ubx = np.concatenate([ub_dq.ravel("F"), ub_v.ravel("F"), free])
    z0 = lift_guess(form, [Qref[:, P * k] for k in range(1, N + 1)])
    x0 = np.concatenate([np.zeros(nv * (M + 1)), (Vg / sv).ravel("F"), (Ag / sa).ravel("F"), z0, np.zeros(n_jerk)])
    pvals = {"qref": Qref, **form.problem_values(N, stau)}
    if mid:  # the guess's (3b) rows at each piece's start
        pvals["jerk_dirs"] = np.column_stack([jerk_directions(form.reaction_map(Qref[:, k])) for k in range(M)])
    pvals, info = scale_values(tpl, x0, pvals, st.normalize_rows)
    return NlpValues(x0=x0, lbx=lbx, ubx=ubx, p=tpl.layout.pack(pvals),
                     decode=lambda xs: _decode(form, F, xs, Qref, hp, sv, sa, pvals.get("jerk_dirs")),
                     info=dict(info, torque_scale=stau))


def _decode(form, F, xs, Qref, hp, sv, sa, dirs=None) -> dict:
    """Plan arrays from a decision vector: each piece sampled every ``hp/r`` s along its
    acceleration and jerk from its start state, ``r`` the smallest count with ``hp/r ≤
    output_dt`` (K = N·substeps·r + 1 samples); the torque at a sample is the free-floating
    inverse dynamics of that sample's state and joint acceleration, as ``ocp-reduced``'s
    (:func:`free_floating_torque`; the piece's midpoint torque, held over the piece, left the
    simulated base turning at 2.8e-6 rad/s on problems/spinning.py against 8e-7 for
    ``ocp-reduced``; docs/ocp.md, "Between the nodes")."""
    sz, M = form.sizes, form.settings.N * form.settings.substeps
    nv = sz.nv
    r = max(1, int(np.ceil(hp / form.settings.output_dt - 1e-9)))
    DQ = xs[:nv * (M + 1)].reshape(M + 1, nv).T
    V = sv * xs[nv * (M + 1):2 * nv * (M + 1)].reshape(M + 1, nv).T
    A = sa * xs[2 * nv * (M + 1):2 * nv * (M + 1) + nv * M].reshape(M, nv).T
    Jk = np.zeros((nv, M))
    if dirs is not None:
        lam = xs[xs.size - sz.na * M:].reshape(M, sz.na).T
        Jk[sz.nb:] = np.asarray(jerks(ca.DM(dirs), ca.DM(lam), sz.n, sa * sv))
    Q = np.asarray(form.chart.retract.map(M + 1)(Qref, DQ))
    K = M * r + 1
    piece = np.minimum(np.arange(K) // r, M - 1)
    s = ((np.arange(K) - piece * r) * (hp / r))[None, :]
    dq = s * V[:, piece] + 0.5 * s ** 2 * A[:, piece] + s ** 3 / 6 * Jk[:, piece]
    q = np.asarray(form.chart.retract.map(K)(Q[:, piece], dq)).T
    v = (V[:, piece] + s * A[:, piece] + 0.5 * s ** 2 * Jk[:, piece]).T
    q[-1], v[-1] = Q[:, M], V[:, M]
    acc = A[:, piece] + s * Jk[:, piece]
    acc[:, -1] = A[:, M - 1] + hp * Jk[:, M - 1]
    tau = np.asarray(free_floating_torque(form).map(K)(q.T, v.T, acc[sz.nb:]))
    return {"t": np.linspace(0.0, M * hp, K), "q": q, "v": v, "tau": tau.T}
