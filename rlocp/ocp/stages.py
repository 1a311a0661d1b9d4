"""Per-interval and per-node ``casadi.Function`` objects (SX) of the capture OCPs.

This is the only place where the OCPs touch the model layer: everything here is built from the
bridge's Pinocchio Functions and the quantities of :class:`rlocp.dynamics.symbolic.SymbolicModel`.
The transcriptions (:mod:`rlocp.ocp.full`, :mod:`rlocp.ocp.reduced`) only call these Functions.

Conventions: ``q`` (nq,) is Pinocchio's configuration (base on its manifold, then φ in rad), ``v``
(nv,) the root velocity in the base frame then φ̇ (rad/s), ``tau`` (n,) the joint torques (N·m).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from rlocp.dynamics.chart import RootChart
from rlocp.dynamics.clearance import arm_margins, tip_margins
from rlocp.dynamics.singularity import barrier_measure, lift_value, lifted_singularity
from rlocp.errors import InputError
from rlocp.dynamics.symbolic import symbolic_model
from rlocp.ocp.template import ParameterLayout


def _function(name, ins, outs, names_in, names_out) -> ca.Function:
    """An SX stage Function with common subexpressions eliminated (Pinocchio's expressions repeat
    many; the node constraints shrink from 3245 to 1517 instructions, and their Hessian halves)."""
    return ca.Function(name, ins, outs, names_in, names_out, {"cse": True})


def resolve_bounds(settings, start_S: float, start_gjm: np.ndarray) -> tuple[float, np.ndarray]:
    """The singularity bounds actually imposed: the settings' thresholds, or ``bound_fraction``
    of the start pose's S and of each arm's GJM index.

    Returns
    -------
    S_threshold : float
    gjm_thresholds : ndarray, shape (n_arms,)
    """
    f = settings.bound_fraction
    s_thr = settings.singularity_threshold if settings.singularity_threshold is not None else f * start_S
    g = settings.gjm_threshold
    g_thr = np.full(len(start_gjm), g, dtype=float) if g is not None else f * np.asarray(start_gjm, dtype=float)
    return float(s_thr), g_thr


def approach_axes(sym, robot, q0, axis) -> list[np.ndarray]:
    """Each arm's approach axis in its EE frame, unit, shape (3,): ``axis`` if given, else the
    direction of the arm's last non-zero link segment (towards the EE) at ``q0``."""
    if axis is not None:
        a = np.asarray(axis, dtype=float)
        return [a / np.linalg.norm(a)] * robot.n_arms
    out = []
    for arm in robot.arms:
        P = [np.asarray(sym[f"placement_{f}"](q0)[0]).ravel() for f in arm.link_frames]
        _, R = sym[f"placement_{arm.ee_frame}"](q0)
        d = next((P[-1] - P[j] for j in range(len(P) - 2, -1, -1) if np.linalg.norm(P[-1] - P[j]) > 1e-9), None)
        if d is None:
            raise InputError(f"{arm.name}: its links have zero length, so the approach axis cannot follow "
                             "the tool; set approach_axis")
        a = np.asarray(R).T @ (d / np.linalg.norm(d))
        out.append(a / np.linalg.norm(a))
    return out


def check_start(problem, settings, fns) -> None:
    """Raise :class:`InputError` in one line if the start pose already violates a bound of the OCP:
    a joint limit, the singularity bounds, or a zero index (a singular start)."""
    tag = f"{settings.method}"
    phi0 = np.asarray(problem.phi0, dtype=float)
    lo, hi = problem.robot.phi_limits
    bad = np.flatnonzero((phi0 < lo - 1e-12) | (phi0 > hi + 1e-12))
    if bad.size:
        j = int(bad[0])
        raise InputError(f"{tag}: the start pose has joint {j + 1} at {phi0[j]:.4g} rad, outside its limits "
                         f"[{lo[j]:.4g}, {hi[j]:.4g}] rad")
    singular = problem.start_singularity() if settings.singularity_bound or settings.gjm_bound else None
    if singular is not None:  # the problem's one start check (rlocp.dynamics.singularity)
        raise InputError(f"{tag}: {singular}")
    if settings.singularity_bound:
        if fns.start_S < fns.singularity_threshold:
            raise InputError(f"{tag}: the start pose has S = {fns.start_S:.4g}, below singularity_threshold "
                             f"{fns.singularity_threshold:.4g}")
    if settings.gjm_bound:
        for i, (g, thr) in enumerate(zip(fns.start_gjm, fns.gjm_thresholds)):
            if g < thr:
                raise InputError(f"{tag}: arm {i + 1}'s GJM index at the start pose is {g:.4g}, below "
                                 f"gjm_threshold {thr:.4g}")


def _sign(x: float) -> float:
    return 1.0 if x >= 0 else -1.0


@dataclass
class Sizes:
    """Dimensions of a problem's OCP."""

    nq: int
    nv: int
    nb: int
    n: int
    na: int
    n_arms: int
    dim: int
    n_segments: int


class OcpFunctions:
    """Factory of the OCP's SX Functions for one problem and settings.

    Parameters
    ----------
    problem : Problem
    settings : OcpSettings

    Attributes
    ----------
    sym : SymbolicModel
    sizes : Sizes
    q0 : ndarray, shape (nq,)
        Initial configuration.
    com0 : ndarray, shape (3,)
        System CoM at t = 0, m (fixed by zero momentum).
    """

    def __init__(self, problem, settings):
        self.problem, self.settings = problem, settings
        robot = problem.robot
        self.robot = robot
        self.sym = symbolic_model(robot, problem.independent)
        self.q0 = problem.q0
        self.com0 = np.asarray(self.sym["com"](self.q0)).ravel()
        dim = problem.target.dim
        na = len(robot.base_angular)
        nseg = sum(len(a.link_frames) - 1 for a in robot.arms)
        self.sizes = Sizes(nq=robot.nq, nv=robot.nv, nb=robot.nb, n=robot.n_phi, na=na,
                           n_arms=robot.n_arms, dim=dim, n_segments=nseg)
        self.shape = problem.target.shape
        T = float(problem.T)
        self.goal_p = problem.target.grapple_positions(T)
        self.goal_v = problem.target.grapple_velocities(T)
        self.goal_n = problem.target.grapple_normals(T)
        self.chart = RootChart(robot)
        self._q = ca.SX.sym("q", robot.nq)
        self._v = ca.SX.sym("v", robot.nv)
        # signs of the square singularity measures at the start (kept along a feasible path)
        hd = np.asarray(self.sym["H_bh_d"](self.q0))
        self.sign_S = _sign(np.linalg.det(hd)) if hd.shape[0] == hd.shape[1] else 1.0
        jg = np.asarray(self.sym["Jg"](self.q0))
        k = robot.task_dim
        self.sign_gjm = []
        for i, s in enumerate(robot.arm_phi_slices):
            b = jg[i * k:(i + 1) * k, s]
            self.sign_gjm.append(_sign(np.linalg.det(b)) if b.shape[0] == b.shape[1] else 1.0)
        self.start_S = float(np.asarray(self.sym["S"](self.q0)).ravel()[0])
        self.start_gjm = np.asarray(self.sym["gjm_index"](self.q0)).ravel()
        self.singularity_threshold, self.gjm_thresholds = resolve_bounds(settings, self.start_S, self.start_gjm)
        self.approach_axes = approach_axes(self.sym, robot, self.q0, settings.approach_axis)
        check_start(problem, settings, self)
        P = [np.asarray(self.sym[f"placement_{f}"](self.q0)[0]).ravel() for a in robot.arms for f in a.link_frames]
        self.link_lengths = []
        i = 0
        for a in robot.arms:
            pts = P[i:i + len(a.link_frames)]
            self.link_lengths.append([float(np.linalg.norm(pts[j + 1] - pts[j])) for j in range(len(pts) - 1)])
            i += len(a.link_frames)

    def phi_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint-angle bounds of the plan, rad, shape (n,) each: the robot's limits moved inward by
        ``joint_limit_margin``, but never past the start pose (±inf stays unbounded)."""
        lo, hi = self.robot.phi_limits
        m = float(self.settings.joint_limit_margin)
        phi0 = np.asarray(self.problem.phi0, dtype=float)
        return np.minimum(lo + m, phi0), np.maximum(hi - m, phi0)

    # --- kinematics --------------------------------------------------------------------
    def phi_to_q_p(self) -> ca.Function:
        """``q_of_phi(phi, base) -> q``: base attitude held at its start value and base position such
        that the system CoM stays at its start value (the reduced model's configuration).

        ``base`` = :meth:`base_values` layout: the start configuration's root coordinates
        ``q0[:nqb]`` then the start CoM (3,), m; an NLP parameter.
        """
        n, nqb = self.sizes.n, self.robot.nqb
        phi, base = ca.SX.sym("phi", n), ca.SX.sym("base", nqb + 3)
        qa = ca.vertcat(base[:nqb], phi)
        lin = list(range(len(self.robot.base_linear)))
        # the CoM is affine in the base translation coordinates (expressed in the root joint's
        # parent frame): com = A·q_lin + f(attitude, φ), with A constant (the model's)
        qs = ca.SX.sym("qs", self.robot.nq)
        A = np.asarray(ca.Function("dcom", [qs], [ca.jacobian(self.sym["com"](qs)[lin], qs[lin])])(self.q0))
        com0 = base[nqb:]
        shift = ca.DM(np.linalg.inv(A)) @ (com0[lin] - self.sym["com"](qa)[lin])
        q = ca.vertcat(qa[lin] + shift, qa[len(lin):nqb], phi)
        return _function("q_of_phi", [phi, base], [q], ["phi", "base"], ["q"])

    def phi_to_q(self) -> ca.Function:
        """``q_of_phi(phi) -> q`` of :meth:`phi_to_q_p` at this problem's start."""
        phi = ca.SX.sym("phi", self.sizes.n)
        return _function("q_of_phi0", [phi], [self.phi_to_q_p()(phi, ca.DM(self.base_values()))], ["phi"], ["q"])

    # --- parameter values (the NLP parameters of one problem) ------------------------------
    def base_values(self) -> np.ndarray:
        """``[q0[:nqb], com0]`` (nqb + 3,): the start's root coordinates and system CoM (m)."""
        return np.concatenate([self.q0[:self.robot.nqb], self.com0])

    def goal_values(self) -> np.ndarray:
        """``[goal_p, goal_v, goal_n]`` (3·n_arms·dim,): grapple positions (m), velocities (m/s)
        and outward normals at T, arm by arm."""
        return np.concatenate([self.goal_p.ravel(), self.goal_v.ravel(), self.goal_n.ravel()])

    @cached_property
    def node_layout(self) -> ParameterLayout:
        """The named blocks of one node's parameters (a column of the NLP's ``node`` block, the
        input ``node`` of :meth:`node_constraints_p`; values from :meth:`node_values`):

        ``signs`` (1 + n_arms,): the signs of the square singularity measures at the start (S,
        then each arm's GJM); ``thresholds`` (1 + n_arms,): the bounds actually imposed, in the
        same order; ``centre`` (3,), m, and ``rotation`` (3, 3), body → world: the target's pose
        at the node's time; ``size``: the shape's size vector, m; ``grapple`` (3, n_arms): each
        arm's grapple point, world, m; ``tip_margin``: the tips' clearance, m (:meth:`tip_margins`);
        ``body_margin``: the last links' body margin, m (the clearance margin, 0 at T);
        ``tip_offset``: what the tip rows add, m² (0, and at T :meth:`tip_offset`, which switches
        them off there).
        """
        k = 1 + self.sizes.n_arms
        return ParameterLayout([("signs", (k, 1)), ("thresholds", (k, 1)), ("centre", (3, 1)),
                                ("rotation", (3, 3)), ("size", (self.shape.size_vector().size, 1)),
                                ("grapple", (3, self.sizes.n_arms)), ("tip_margin", (1, 1)),
                                ("body_margin", (1, 1)), ("tip_offset", (1, 1))])

    def node_values(self, t) -> np.ndarray:
        """Node parameters at the times ``t`` (s), shape (node_layout.size, len(t)): one column
        of :attr:`node_layout`'s blocks per time."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = float(self.problem.T)
        centers, rots = self.problem.target.poses(t)
        c3 = np.zeros((len(t), 3))
        c3[:, :centers.shape[1]] = centers
        tip = self.tip_margins(t)
        final = t >= T - 1e-9 * max(1.0, T)
        fixed = {"signs": np.concatenate([[self.sign_S], self.sign_gjm]),
                 "thresholds": np.concatenate([[self.singularity_threshold], self.gjm_thresholds]),
                 "size": self.shape.size_vector()}
        cols = []
        for k in range(len(t)):
            g = np.asarray(self.problem.target.grapple_positions(float(t[k])), dtype=float)
            g3 = np.zeros((3, g.shape[0]))
            g3[:g.shape[1]] = g.T
            cols.append(self.node_layout.pack(dict(
                fixed, centre=c3[k], rotation=rots[k], grapple=g3, tip_margin=tip[k],
                body_margin=0.0 if final[k] else self.settings.clearance_margin,
                tip_offset=self.tip_offset if final[k] else 0.0)))
        return np.column_stack(cols)

    @property
    def tip_offset(self) -> float:
        """What the final node adds to its grasping-tip rows, m²: more than any of them can fall
        below zero ((size + radius + 1 m)², size the shape's largest dimension), so those rows
        hold at any pose. One node Function then serves every node, the final one included."""
        radius = max((a.link_radius for a in self.robot.arms), default=0.0)
        return float((np.max(np.abs(self.shape.size_vector())) + radius + 1.0) ** 2)

    def tip_margins(self, t) -> np.ndarray:
        """The clearance the grasping tips keep at the times ``t`` (s), m, shape (len(t),)
        (:func:`rlocp.dynamics.clearance.tip_margins`)."""
        return tip_margins(float(self.problem.T), t, self.settings.clearance_margin)

    def problem_blocks(self, N: int) -> list:
        """The parameter blocks both transcriptions share, after their own start block: ``goal``,
        ``node`` (nodes 1..N), ``T`` and the torque, reaction and objective scales."""
        return [("goal", (self.goal_values().size, 1)), ("node", (self.node_layout.size, N)), ("T", (1, 1)),
                ("torque_scale", (1, 1)), ("reaction_scale", (1, 1)), ("objective_scale", (1, 1))]

    def problem_values(self, N: int, torque_scale: float) -> dict:
        """This problem's values of :meth:`problem_blocks` but the objective scale (filled at the
        guess by :func:`rlocp.ocp.solve.scale_values`)."""
        T = float(self.problem.T)
        return {"goal": self.goal_values(), "node": self.node_values(np.linspace(0.0, T, N + 1)[1:]), "T": T,
                "torque_scale": torque_scale,
                "reaction_scale": float(np.linalg.norm(np.asarray(self.reaction_map(self.q0))))}

    def untranslated(self, q):
        """``q`` (SX, (nq,)) with the base translation coordinates set to zero.

        The momentum maps, the generalized Jacobian and the singularity measures of a free-floating
        system do not change under a translation of the whole system; evaluated at this ``q``
        their expressions do not hold the base position at all, so their derivatives skip it
        (in ``ocp-reduced`` the base position is a function of φ through the fixed CoM).
        """
        k = len(self.robot.base_linear)
        return ca.vertcat(ca.SX.zeros(k), q[k:])

    def reaction_map(self, q):
        """H̃bm(q) (na, n) of (3b) as the centroidal map's angular rows on the joint columns
        (numeric or SX). It equals (3b)'s Schur complement: at zero linear momentum the angular
        momentum does not depend on the reference point, and a base translation does not change
        it (``tests/test_ocp.py``); its Hessian is far smaller than that of the CRBA solve."""
        ang = [5] if self.robot.planar else [3, 4, 5]
        return self.sym["centroidal_map"](q)[ang, self.sizes.nb:]

    def ee_state(self) -> ca.Function:
        """``ee_state(q, v) -> (p, vel, axis)``: EE positions (n_arms·dim,) in m, linear
        velocities (n_arms·dim,) in m/s and approach axes (n_arms·dim,) in world axes."""
        q, v, d = self._q, self._v, self.sizes.dim
        ps, vs, axs = [], [], []
        for f, ax in zip(self.robot.ee_frames, self.approach_axes):
            ax = ca.DM(ax)
            p, R = self.sym[f"placement_{f}"](q)
            J = self.sym[f"jacobian_{f}"](q)
            ps.append(p[:d])
            vs.append((J[:3, :] @ v)[:d])
            axs.append((R @ ax)[:d])
        return _function("ee_state", [q, v], [ca.vertcat(*ps), ca.vertcat(*vs), ca.vertcat(*axs)],
                           ["q", "v"], ["p", "vel", "axis"])

    def task_velocity(self) -> ca.Function:
        """``task_velocity(q, v) -> xh_dot`` (m,): EE task velocities from the LOCAL_WORLD_ALIGNED
        Jacobian rows ``robot.task_rows`` (planar: vx, vy, ω per arm)."""
        q, v = self._q, self._v
        rows = list(self.robot.task_rows)
        out = ca.vertcat(*[self.sym[f"jacobian_{f}"](q)[rows, :] @ v for f in self.robot.ee_frames])
        return _function("task_velocity", [q, v], [out], ["q", "v"], ["xh_dot"])

    # --- node constraints ----------------------------------------------------------------
    def _clearance(self, q, final: bool | None, nd: dict):
        """Clearance margins of every link capsule at the node's pose, m², each ``≥ 0``
        (:func:`rlocp.dynamics.clearance.arm_margins`); ``nd`` the node parameters by block
        (:attr:`node_layout`), which say whether the node is the final one when ``final`` is None."""
        grapple = [nd["grapple"][:, i] for i in range(self.sizes.n_arms)]
        d = self.sizes.dim
        points = [[self.sym[f"placement_{f}"](q)[0][:d] for f in a.link_frames] for a in self.robot.arms]
        return ca.vertcat(*arm_margins(self.robot.arms, points, self.link_lengths, self.shape, nd["centre"],
                                       nd["rotation"], nd["size"], self.settings.clearance_margin, grapple,
                                       nd["tip_margin"], final, body_margin=nd["body_margin"],
                                       tip_offset=nd["tip_offset"]))

    @property
    def lifted(self) -> bool:
        """Whether the S bound is imposed in its lifted form (``OcpSettings.lift_singularity``;
        :meth:`lifted_singularity`)."""
        return bool(self.settings.lift_singularity and self.settings.singularity_bound)

    @property
    def lift_size(self) -> int:
        """Entries of the lifted variable ``Z`` per node: r·d, with r = min(m, n) (m task rows of
        all arms, n joints) and d the dependent task velocities; 0 when not lifted."""
        if not self.lifted:
            return 0
        return self._lift_rows * len(self.sym.layout.dependent)

    @property
    def _lift_rows(self) -> int:
        return min(len(self.robot.task_rows) * self.sizes.n_arms, self.sizes.n)

    def lifted_singularity(self, q, Z, sign, threshold):
        """:func:`rlocp.dynamics.singularity.lifted_singularity` of this robot and partition."""
        return lifted_singularity(self.sym, q, Z, sign, threshold)

    def lift_value(self, q) -> np.ndarray:
        """:func:`rlocp.dynamics.singularity.lift_value` of this robot and partition at ``q`` (nq,)."""
        return lift_value(self.sym, q)

    def node_constraints_p(self, final: bool | None = None, lift: bool | None = None) -> ca.Function:
        """``path(q, v, node[, z]) -> (reactionless, singular, clearance[, lift])``, all ``= 0`` or
        ``≥ 0``; ``node`` (node_layout.size,) the node's parameters (:attr:`node_layout`). With
        ``final`` None (the transcriptions' form) the parameters make it the final node's or an
        inner node's; True or False fixes it (the final node has fewer clearance rows then).

        Returns
        -------
        casadi.Function
            ``reactionless`` (na,) = H̃bm(q)·φ̇ in kg·m²/s (3b), ``= 0``;
            ``singular`` (0–1 + n_arms,): smooth forms of S ≥ thr and GJM_i ≥ thr, ``≥ 0``;
            ``clearance`` (shape margins per link segment, or none), m², ``≥ 0``: each arm's
            last link is split into its body (margin, none at the final node) and its grasping
            tip (:meth:`tip_margins`; not checked at the final node: :meth:`tip_offset`).
            When :attr:`lifted`, the input ``z`` (:attr:`lift_size`,) and the output ``lift``
            (the same size, ``= 0``) of :meth:`lifted_singularity`, which then gives S's row;
            ``lift=False`` forces the unlifted form (None: :attr:`lifted`).
        """
        st, q, v = self.settings, self._q, self._v
        pn, nd = self.node_layout.symbols("node", ca.SX)
        signs, thr = nd["signs"], nd["thresholds"]
        nb = self.sizes.nb
        qi = self.untranslated(q)
        react = self.reaction_map(qi) @ v[nb:]
        lifted = self.lifted if lift is None else bool(lift and self.lifted)
        sing, ins, outs = [], [q, v, pn], []
        if lifted:
            z = ca.SX.sym("z", self.lift_size)
            r = self._lift_rows
            measure, residual = self.lifted_singularity(qi, ca.reshape(z, r, self.lift_size // r), signs[0], thr[0])
            sing.append(measure)
            ins, outs = ins + [z], [residual]
        elif st.singularity_bound:
            sing.append(barrier_measure(self.sym["H_bh_d"](qi), signs[0], thr[0]))
        if st.gjm_bound:
            jg = self.sym["Jg"](qi)
            k = self.robot.task_dim
            for i, s in enumerate(self.robot.arm_phi_slices):
                blk = jg[i * k:(i + 1) * k, s.start:s.stop]
                sing.append(barrier_measure(blk, signs[1 + i], thr[1 + i]))
        clear = self._clearance(q, final, nd) if st.clearance else ca.SX(0, 1)
        sing = ca.vertcat(*sing) if sing else ca.SX(0, 1)
        names_in = ["q", "v", "node"] + (["z"] if lifted else [])
        names_out = ["reactionless", "singular", "clearance"] + (["lift"] if lifted else [])
        name = {None: "path", False: "path_inner", True: "path_final"}[final]
        return _function(name, ins, [react, sing, clear, *outs], names_in, names_out)

    def node_constraints(self, final: bool = False, t: float | None = None) -> ca.Function:
        """``path(q, v) -> (reactionless, singular, clearance)``: :meth:`node_constraints_p` with
        this problem's node parameters at time ``t`` (default T), in the unlifted form."""
        pn = ca.DM(self.node_values(float(self.problem.T) if t is None else t)[:, 0])
        q, v = self._q, self._v
        return _function("path0", [q, v], list(self.node_constraints_p(final, lift=False)(q, v, pn)),
                         ["q", "v"], ["reactionless", "singular", "clearance"])

    def reactionless_constraint(self) -> ca.Function:
        """``reactionless(q, v) -> H̃bm(q)·φ̇`` (na,), kg·m²/s: (3b) alone (``ocp`` imposes it at
        every piece boundary)."""
        q, v = self._q, self._v
        react = self.reaction_map(q) @ v[self.sizes.nb:]
        return _function("reactionless", [q, v], [react], ["q", "v"], ["reactionless"])

    def terminal_p(self) -> ca.Function:
        """``terminal(q, v, goal) -> (position, velocity, orientation)``: EE position error to the
        grapple points at T (m), EE velocity error to their velocities (m/s), both ``= 0``, and
        ``cos(angle) − cos(tol)`` between approach axis and inward normal (``≥ 0``; empty if off);
        ``goal`` in the :meth:`goal_values` layout (an NLP parameter)."""
        q, v = self._q, self._v
        d, na = self.sizes.dim, self.sizes.n_arms
        goal = ca.SX.sym("goal", 3 * na * d)
        gp, gv, gn = goal[:na * d], goal[na * d:2 * na * d], goal[2 * na * d:]
        p, vel, ax = self.ee_state()(q, v)
        tol = self.settings.orientation_tolerance
        if tol is None:
            ori = ca.SX(0, 1)
        else:
            ori = ca.vertcat(*[ca.dot(ax[i * d:(i + 1) * d], -gn[i * d:(i + 1) * d]) - np.cos(tol)
                               for i in range(na)])
        return _function("terminal", [q, v, goal], [p - gp, vel - gv, ori], ["q", "v", "goal"],
                         ["position", "velocity", "orientation"])

    def singularity_indices(self) -> ca.Function:
        """``indices(q) -> (S, gjm)``: S of H̃bh^d (14) and each arm's GJM index, for the plan."""
        q = self._q
        return _function("indices", [q], [self.sym["S"](q), self.sym["gjm_index"](q)], ["q"], ["S", "gjm"])
