"""The formulation's named SX ``casadi.Function`` objects, one factory each.

Each factory takes a :class:`~rlocp.ocp.formulation.formulation.Formulation` (the problem's
constants and parameter layouts) and returns one Function, named by what it computes: the node
and terminal constraints the transcriptions (:mod:`rlocp.ocp.transcription`) map over the grid,
and the kinematics the guesses and the method layer evaluate. The transcriptions' own piece
Functions (the shooting intervals) call the bridge's dynamics (RNEA, CRBA) through
``Formulation.sym``. The node Functions take the node's parameters as one input laid out by
:attr:`Formulation.node_layout`, the terminal one the goal laid out by :attr:`Formulation.goal_layout`.

Conventions: ``q`` (nq,) is Pinocchio's configuration (base on its manifold, then φ in rad), ``v``
(nv,) the root velocity in the base frame then φ̇ (rad/s).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rlocp.dynamics.clearance import arm_margins
from rlocp.dynamics.singularity import barrier_measure, lifted_singularity


def _function(name, ins, outs, names_in, names_out) -> ca.Function:
    """An SX stage Function with common subexpressions eliminated (Pinocchio's expressions repeat
    many; the node constraints shrink from 3245 to 1517 instructions, and their Hessian halves)."""
    return ca.Function(name, ins, outs, names_in, names_out, {"cse": True})


def _state_symbols(form) -> tuple[ca.SX, ca.SX]:
    """Fresh SX symbols ``q`` (nq,) and ``v`` (nv,) of the formulation's robot."""
    return ca.SX.sym("q", form.robot.nq), ca.SX.sym("v", form.robot.nv)


def q_of_phi(form) -> ca.Function:
    """``q_of_phi(phi, base) -> q``: base attitude held at its start value and base position such
    that the system CoM stays at its start value (the reduced model's configuration).

    ``base`` = :meth:`Formulation.base_values` layout: the start configuration's root coordinates
    ``q0[:nqb]`` then the start CoM (3,), m; an NLP parameter.
    """
    n, nqb = form.sizes.n, form.robot.nqb
    phi, base = ca.SX.sym("phi", n), ca.SX.sym("base", nqb + 3)
    qa = ca.vertcat(base[:nqb], phi)
    lin = list(range(len(form.robot.base_linear)))
    # the CoM is affine in the base translation coordinates (expressed in the root joint's
    # parent frame): com = A·q_lin + f(attitude, φ), with A constant (the model's)
    qs = ca.SX.sym("qs", form.robot.nq)
    A = np.asarray(ca.Function("dcom", [qs], [ca.jacobian(form.sym["com"](qs)[lin], qs[lin])])(form.start.q))
    com0 = base[nqb:]
    shift = ca.DM(np.linalg.inv(A)) @ (com0[lin] - form.sym["com"](qa)[lin])
    q = ca.vertcat(qa[lin] + shift, qa[len(lin):nqb], phi)
    return _function("q_of_phi", [phi, base], [q], ["phi", "base"], ["q"])


def q_of_phi0(form) -> ca.Function:
    """``q_of_phi(phi) -> q`` of :func:`q_of_phi` at this problem's start."""
    phi = ca.SX.sym("phi", form.sizes.n)
    return _function("q_of_phi0", [phi], [q_of_phi(form)(phi, ca.DM(form.base_values()))], ["phi"], ["q"])


def ee_state(form) -> ca.Function:
    """``ee_state(q, v) -> (p, vel, axis)``: EE positions (n_arms·dim,) in m, linear
    velocities (n_arms·dim,) in m/s and approach axes (n_arms·dim,) in world axes."""
    (q, v), d = _state_symbols(form), form.sizes.dim
    ps, vs, axs = [], [], []
    for f, ax in zip(form.robot.ee_frames, form.approach_axes):
        ax = ca.DM(ax)
        p, R = form.sym[f"placement_{f}"](q)
        J = form.sym[f"jacobian_{f}"](q)
        ps.append(p[:d])
        vs.append((J[:3, :] @ v)[:d])
        axs.append((R @ ax)[:d])
    return _function("ee_state", [q, v], [ca.vertcat(*ps), ca.vertcat(*vs), ca.vertcat(*axs)],
                       ["q", "v"], ["p", "vel", "axis"])


def task_velocity(form) -> ca.Function:
    """``task_velocity(q, v) -> xh_dot`` (m,): EE task velocities from the LOCAL_WORLD_ALIGNED
    Jacobian rows ``robot.task_rows`` (planar: vx, vy, ω per arm)."""
    q, v = _state_symbols(form)
    rows = list(form.robot.task_rows)
    out = ca.vertcat(*[form.sym[f"jacobian_{f}"](q)[rows, :] @ v for f in form.robot.ee_frames])
    return _function("task_velocity", [q, v], [out], ["q", "v"], ["xh_dot"])


def _clearance(form, q, final: bool | None, nd: dict):
    """Clearance margins of every link capsule at the node's pose, m², each ``≥ 0``
    (:func:`rlocp.dynamics.clearance.arm_margins`); ``nd`` the node parameters by block
    (:attr:`Formulation.node_layout`), which say whether the node is the final one when ``final``
    is None."""
    grapple = [nd["grapple"][:, i] for i in range(form.sizes.n_arms)]
    d = form.sizes.dim
    points = [[form.sym[f"placement_{f}"](q)[0][:d] for f in a.link_frames] for a in form.robot.arms]
    return ca.vertcat(*arm_margins(form.robot.arms, points, form.start.link_lengths, form.shape, nd["centre"],
                                   nd["rotation"], nd["size"], form.settings.clearance_margin, grapple,
                                   nd["tip_margin"], final, body_margin=nd["body_margin"],
                                   tip_offset=nd["tip_offset"]))


def path(form, final: bool | None = None, lift: bool | None = None) -> ca.Function:
    """``path(q, v, node[, z]) -> (reactionless, singular, clearance[, lift])``, all ``= 0`` or
    ``≥ 0``; ``node`` (node_layout.size,) the node's parameters (:attr:`Formulation.node_layout`). With
    ``final`` None (the transcriptions' form) the parameters make it the final node's or an
    inner node's; True or False fixes it (the final node has fewer clearance rows then).

    Returns
    -------
    casadi.Function
        ``reactionless`` (na,) = H̃bm(q)·φ̇ in kg·m²/s (3b), ``= 0``;
        ``singular`` (0–1 + n_arms,): smooth forms of S ≥ thr and GJM_i ≥ thr, ``≥ 0``;
        ``clearance`` (shape margins per link segment, or none), m², ``≥ 0``: each arm's
        last link is split into its body (margin, none at the final node) and its grasping
        tip (:meth:`Formulation.tip_margins`; not checked at the final node: :attr:`Formulation.tip_offset`).
        When :attr:`Formulation.lifted`, the input ``z`` (:attr:`Formulation.lift_size`,) and the output ``lift``
        (the same size, ``= 0``) of :func:`rlocp.dynamics.singularity.lifted_singularity`, which then gives S's row;
        ``lift=False`` forces the unlifted form (None: :attr:`Formulation.lifted`).
    """
    st = form.settings
    q, v = _state_symbols(form)
    pn, nd = form.node_layout.symbols("node", ca.SX)
    signs, thr = nd["signs"], nd["thresholds"]
    nb = form.sizes.nb
    qi = form.untranslated(q)
    react = form.reaction_map(qi) @ v[nb:]
    lifted = form.lifted if lift is None else bool(lift and form.lifted)
    sing, ins, outs = [], [q, v, pn], []
    if lifted:
        z = ca.SX.sym("z", form.lift_size)
        r = form.lift_rows
        measure, residual = lifted_singularity(form.sym, qi, ca.reshape(z, r, form.lift_size // r), signs[0], thr[0])
        sing.append(measure)
        ins, outs = ins + [z], [residual]
    elif st.singularity_bound:
        sing.append(barrier_measure(form.sym["H_bh_d"](qi), signs[0], thr[0]))
    if st.gjm_bound:
        jg = form.sym["Jg"](qi)
        k = form.robot.task_dim
        for i, s in enumerate(form.robot.arm_phi_slices):
            blk = jg[i * k:(i + 1) * k, s.start:s.stop]
            sing.append(barrier_measure(blk, signs[1 + i], thr[1 + i]))
    clear = _clearance(form, q, final, nd) if st.clearance else ca.SX(0, 1)
    sing = ca.vertcat(*sing) if sing else ca.SX(0, 1)
    names_in = ["q", "v", "node"] + (["z"] if lifted else [])
    names_out = ["reactionless", "singular", "clearance"] + (["lift"] if lifted else [])
    name = {None: "path", False: "path_inner", True: "path_final"}[final]
    return _function(name, ins, [react, sing, clear, *outs], names_in, names_out)


def path_at(form, final: bool = False, t: float | None = None) -> ca.Function:
    """``path(q, v) -> (reactionless, singular, clearance)``: :func:`path` with
    this problem's node parameters at time ``t`` (default T), in the unlifted form."""
    pn = ca.DM(form.node_values(float(form.problem.T) if t is None else t)[:, 0])
    q, v = _state_symbols(form)
    return _function("path0", [q, v], list(path(form, final, lift=False)(q, v, pn)),
                     ["q", "v"], ["reactionless", "singular", "clearance"])


def reactionless(form) -> ca.Function:
    """``reactionless(q, v) -> H̃bm(q)·φ̇`` (na,), kg·m²/s: (3b) alone (``ocp`` imposes it at
    every piece boundary)."""
    q, v = _state_symbols(form)
    react = form.reaction_map(q) @ v[form.sizes.nb:]
    return _function("reactionless", [q, v], [react], ["q", "v"], ["reactionless"])


def terminal(form) -> ca.Function:
    """``terminal(q, v, goal) -> (position, velocity, orientation)``: EE position error to the
    grapple points at T (m), EE velocity error to their velocities (m/s), both ``= 0``, and
    ``cos(angle) − cos(tol)`` between approach axis and inward normal (``≥ 0``; empty if off);
    ``goal`` laid out by :attr:`Formulation.goal_layout` (an NLP parameter)."""
    q, v = _state_symbols(form)
    d, na = form.sizes.dim, form.sizes.n_arms
    goal, gl = form.goal_layout.symbols("goal", ca.SX)
    gp, gv, gn = (ca.vec(gl[name]) for name in ("positions", "velocities", "normals"))
    p, vel, ax = ee_state(form)(q, v)
    tol = form.settings.orientation_tolerance
    if tol is None:
        ori = ca.SX(0, 1)
    else:
        ori = ca.vertcat(*[ca.dot(ax[i * d:(i + 1) * d], -gn[i * d:(i + 1) * d]) - np.cos(tol)
                           for i in range(na)])
    return _function("terminal", [q, v, goal], [p - gp, vel - gv, ori], ["q", "v", "goal"],
                     ["position", "velocity", "orientation"])


def indices(form) -> ca.Function:
    """``indices(q) -> (S, gjm)``: S of H̃bh^d (14) and each arm's GJM index, for the plan."""
    q = _state_symbols(form)[0]
    return _function("indices", [q], [form.sym["S"](q), form.sym["gjm_index"](q)], ["q"], ["S", "gjm"])
