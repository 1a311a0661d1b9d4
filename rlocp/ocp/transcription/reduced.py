"""Transcription ``ocp-reduced``: the momentum-reduced model as kinematic multiple shooting.

With zero initial momentum and the base attitude held, the base is algebraic: its position
follows from the fixed system CoM and its linear velocity from zero linear momentum
(:mod:`rlocp.ocp.transcription.kinematic`). The shooting state is the joint motion ``(φ, φ̇)`` at the nodes;
each interval has ``substeps`` pieces, each its own shooting interval with a constant joint
acceleration ``u = φ̈``, so φ is
exactly quadratic on a piece and continuity is linear. The reactionless condition (3b) is an
equality at every node and every piece boundary. The torques come from RNEA at each piece's
midpoint, with the base acceleration as a decision variable and the base rows of RNEA equal to
zero (the base is unactuated); the energy ∫‖τ‖² dt is their midpoint rule. No inverse of the
mass matrix and no null-space projector is differentiated: on the spatial dual arms the Hessian
of one interval of the earlier projector form had 4.9 M instructions (docs/notes/ocp-measurements.md,
"The transcriptions since issue 9"). The
singularity and clearance bounds hold at the nodes.

Decision vector: ``[vec(Φ), vec(Φ̇)/s_v, vec(U)/s_u, vec(A_b)/s_u, vec(V_b)/s_v, vec(Z)]`` with
``s_v = 1/T``, ``s_u = 1/T²`` (rad, rad/s, rad/s², m/s); ``U``, ``A_b`` and the base's linear
velocity ``V_b`` have one column per piece (at its midpoint, where zero linear momentum is an
equality), ``Z`` one per node 1..N when the singularity bound is lifted
(``OcpSettings.lift_singularity``), else none.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.transcription.kinematic import KinematicReduced, jerk_directions, jerks
from rlocp.ocp.transcription.guess import lift_guess
from rlocp.ocp.nlp.stagewise import StageCalls
from rlocp.ocp.nlp.assembly import Constraints, bounds, finish_template, scale_values
from rlocp.ocp.nlp.template import NlpTemplate, NlpValues, ParameterLayout
from rlocp.ocp.formulation import functions


def build(form) -> NlpTemplate:
    """Build the reduced NLP template: MX decision matrices and parameters, each stage
    Function mapped over the grid.

    Every piece is its own shooting interval (states at every piece boundary), so each
    mapped Function holds one RNEA and its Hessian stays small; the singularity and
    clearance bounds apply at every ``substeps``-th boundary, the nodes. Parameters
    (:func:`values`): ``base`` (start root coordinates and CoM), ``goal`` (grapple points at
    T), ``node`` (signs, bounds and target pose at nodes 1..N), ``T`` (s) and the scales.
    """
    t_start = time.perf_counter()
    st, sz = form.settings, form.sizes
    n, nb, N, P = sz.n, sz.nb, st.N, st.substeps
    M = N * P
    kin = KinematicReduced(form)
    na, mid = sz.na, st.use_midpoint(form.robot)
    layout = ParameterLayout([("base", (kin.n_base, 1)), *form.problem_blocks(N),
                              *([("jerk_dirs", (n * na, M))] if mid else [])])
    p, par = layout.symbols()
    T, base = par["T"], par["base"]
    hp, sv, su = T / M, 1.0 / T, 1.0 / T ** 2
    F = kin.interval()
    node = kin.node()
    react_fn = kin.reaction_function()
    term = kin.terminal()

    PHI, DPs, Us = ca.MX.sym("phi", n, M + 1), ca.MX.sym("dphi", n, M + 1), ca.MX.sym("u", n, M)
    ABs, VBs = ca.MX.sym("ab", nb, M), ca.MX.sym("vb", kin.n_lin, M)
    DP, U, AB, VB = sv * DPs, su * Us, su * ABs, sv * VBs
    Z = ca.MX.sym("z", form.lift_size, N)  # the lifted singularity bound's variables, nodes 1..N
    LAM = ca.MX.sym("jerk", na if mid else 0, M)  # each piece's jerk along its momentum directions
    x = ca.vertcat(ca.vec(PHI), ca.vec(DPs), ca.vec(Us), ca.vec(ABs), ca.vec(VBs), ca.vec(Z), ca.vec(LAM))
    JK = jerks(par["jerk_dirs"], LAM, n, 1.0 / T ** 3) if mid else ca.MX.zeros(n, M)

    c, calls = Constraints(), StageCalls()
    phm, dpm, acm = kin.midpoint(PHI[:, :M], DP[:, :M], U, hp, JK)
    phn, dpn = kin.piece_end(PHI[:, :M], DP[:, :M], U, hp, JK)
    BASE, TAU, MOM, cost = calls(F, M, phm, dpm, acm, AB, VB, hp, base)
    c.add("continuity", ca.vec(PHI[:, 1:] - phn), 0.0, 0.0)
    c.add("continuity", ca.vec(DP[:, 1:] - dpn), 0.0, 0.0, sv)
    c.add_dynamics(BASE, TAU, par["torque_scale"], st.torque_bounds)
    c.add("momentum", ca.vec(MOM), 0.0, 0.0, sv)
    nodes = list(range(P, M + 1, P))
    inner = [i for i in range(1, M) if i % P]
    react, sing, clear, *lift = calls(node, N, PHI[:, nodes], DP[:, nodes], base, par["node"],
                                      *([Z] if form.lifted else []))
    rin = calls(react_fn, len(inner), PHI[:, inner], DP[:, inner], base)[0] if inner else ca.MX(0, 1)
    rmid = calls(react_fn, M, phm, dpm, base)[0] if mid else ca.MX(0, 1)
    c.add("reactionless", ca.vertcat(ca.vec(react), ca.vec(rin), ca.vec(rmid)), 0.0, 0.0,
          par["reaction_scale"] * sv)
    c.add("singularity", ca.vec(sing), 0.0, np.inf)
    c.add("clearance", ca.vec(clear), 0.0, np.inf)
    c.add_lift(lift)
    c.add_terminal(calls(term, 1, PHI[:, M], DP[:, M], base, par["goal"]), sv)
    wts = st.objective_weights()
    J = ca.sum2(cost)
    if wts.get("jerk", 0.0) > 0:
        J = J + wts["jerk"] * ca.sumsqr(U[:, 1:] - U[:, :-1]) / hp
    tpl = finish_template(x, p, par, layout, J, c, st.normalize_rows, t_start, calls=calls, pieces=P)
    tpl.data["kin"] = kin
    return tpl


def values(form, tpl: NlpTemplate, guess) -> NlpValues:
    """The numbers of ``form``'s problem for ``tpl``: the guess on the piece grid (the node
    guess linearly interpolated, finite-difference accelerations, base accelerations solved
    at the midpoints), the bounds and the parameters."""
    st, sz = form.settings, form.sizes
    n, N, P = sz.n, st.N, st.substeps
    M = N * P
    T = float(form.problem.T)
    hp, sv, su = T / M, 1.0 / T, 1.0 / T ** 2
    kin = tpl.data["kin"]
    base = form.base_values()
    tp = np.linspace(0.0, T, M + 1)
    dphi_p = np.column_stack([np.interp(tp, guess.t, guess.dphi[:, j]) for j in range(n)])
    phi_p = np.column_stack([np.interp(tp, guess.t, guess.phi[:, j]) for j in range(n)])
    ug = np.diff(dphi_p, axis=0) / hp
    phim, dphim, _ = kin.midpoint(phi_p[:-1], dphi_p[:-1], ug, hp)
    _, v_g, tau_g, ab_g = kin.samples.map(M)(phim.T, dphim.T, ug.T, base)
    vb_g = np.asarray(v_g)[:kin.n_lin]
    stau = max(float(np.abs(np.asarray(tau_g)).max()), 1e-8)

    dlo, dhi = bounds(st.joint_velocity_bounds, n)
    plo, phi_hi = form.phi_bounds()
    lb_phi, ub_phi = np.tile(plo[:, None], M + 1), np.tile(phi_hi[:, None], M + 1)
    lb_phi[:, 0] = ub_phi[:, 0] = guess.phi[0]
    lb_dp, ub_dp = np.tile((dlo / sv)[:, None], M + 1), np.tile((dhi / sv)[:, None], M + 1)
    lb_dp[:, 0] = ub_dp[:, 0] = 0.0
    mid = st.use_midpoint(form.robot)
    n_jerk = sz.na * M if mid else 0
    free = np.full((n + sz.nb + kin.n_lin) * M + form.lift_size * N + n_jerk, np.inf)
    lbx = np.concatenate([lb_phi.ravel("F"), lb_dp.ravel("F"), -free])
    ubx = np.concatenate([ub_phi.ravel("F"), ub_dp.ravel("F"), free])
    q_nodes = np.asarray(functions.q_of_phi0(form).map(N)(phi_p[P::P].T)).T  # nodes 1..N, (N, nq)
    z0 = lift_guess(form, q_nodes)
    x0 = np.concatenate([phi_p.ravel(), (dphi_p / sv).ravel(), (ug / su).ravel(),
                         (np.asarray(ab_g) / su).ravel("F"), (vb_g / sv).ravel("F"), z0, np.zeros(n_jerk)])
    pvals = {"base": base, **form.problem_values(N, stau)}
    if mid:
        H = np.asarray(kin.reaction_rows().map(M)(phim.T, base))  # (na, n·M), the guess's (3b) rows
        pvals["jerk_dirs"] = np.column_stack([jerk_directions(H[:, k * n:(k + 1) * n]) for k in range(M)])
    pvals, info = scale_values(tpl, x0, pvals, st.normalize_rows)
    return NlpValues(x0=x0, lbx=lbx, ubx=ubx, p=tpl.layout.pack(pvals),
                     decode=lambda xs: _decode(form, kin, xs, hp, sv, su, pvals.get("jerk_dirs")),
                     info=dict(info, torque_scale=stau))


def _decode(form, kin, xs, hp, sv, su, dirs=None) -> dict:
    """Plan arrays from a decision vector: the piecewise-cubic joint motion sampled every
    ``hp/r`` s on each piece, ``r`` the smallest count with ``hp/r ≤ output_dt``
    (K = N·substeps·r + 1 samples); the torque at a sample is the inverse dynamics of its
    acceleration (:attr:`KinematicReduced.samples`)."""
    st, sz = form.settings, form.sizes
    n, M = sz.n, st.N * st.substeps
    r = max(1, int(np.ceil(hp / st.output_dt - 1e-9)))
    i = 0
    Pb = xs[i:i + n * (M + 1)].reshape(M + 1, n).T
    i += n * (M + 1)
    Db = sv * xs[i:i + n * (M + 1)].reshape(M + 1, n).T
    i += n * (M + 1)
    U = su * xs[i:i + n * M].reshape(M, n).T
    if dirs is not None:
        lam = xs[xs.size - sz.na * M:].reshape(M, sz.na).T
        Jk = np.asarray(jerks(ca.DM(dirs), ca.DM(lam), n, sv ** 3))  # scale 1/T³, as in build
    else:
        Jk = np.zeros((n, M))
    K = M * r + 1
    piece = np.minimum(np.arange(K) // r, M - 1)
    dt = (np.arange(K) - piece * r) * (hp / r)
    Jp = Jk[:, piece]
    ph = Pb[:, piece] + dt * Db[:, piece] + 0.5 * dt ** 2 * U[:, piece] + dt ** 3 / 6 * Jp
    dp = Db[:, piece] + dt * U[:, piece] + 0.5 * dt ** 2 * Jp
    ph[:, -1], dp[:, -1] = Pb[:, M], Db[:, M]
    acc = U[:, piece] + dt * Jp
    q, v, tau, _ = (np.asarray(a) for a in kin.samples.map(K)(ph, dp, acc, form.base_values()))
    return {"t": np.linspace(0.0, M * hp, K), "q": q.T, "v": v.T, "tau": tau.T}
