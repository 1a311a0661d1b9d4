"""The capture OCP's formulation: the problem's constants and the layouts of its parameters.

A :class:`Formulation` is built once per problem and settings from the bridge's Pinocchio
Functions (:class:`rlocp.dynamics.symbolic.SymbolicModel`): the sizes, the start pose and what it
fixes (the CoM, the signs of the singularity measures, the bounds actually imposed, the approach
axes, the link lengths), the grapple points at T, and the named blocks of the node and goal
parameters with their values. The named SX Functions built from it are in
:mod:`rlocp.ocp.formulation.functions`; the transcriptions (:mod:`rlocp.ocp.transcription`) map
them over the grid.

Conventions: ``q`` (nq,) is Pinocchio's configuration (base on its manifold, then φ in rad), ``v``
(nv,) the root velocity in the base frame then φ̇ (rad/s), ``tau`` (n,) the joint torques (N·m).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property

import casadi as ca
import numpy as np

from rlocp.dynamics.chart import RootChart
from rlocp.dynamics.clearance import tip_margins
from rlocp.errors import InputError
from rlocp.dynamics.symbolic import symbolic_model
from rlocp.dynamics.singularity import lift_value
from rlocp.ocp.nlp.template import ParameterLayout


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


def check_start(problem, settings, form) -> None:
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
        if form.start.S < form.singularity_threshold:
            raise InputError(f"{tag}: the start pose has S = {form.start.S:.4g}, below singularity_threshold "
                             f"{form.singularity_threshold:.4g}")
    if settings.gjm_bound:
        for i, (g, thr) in enumerate(zip(form.start.gjm, form.gjm_thresholds)):
            if g < thr:
                raise InputError(f"{tag}: arm {i + 1}'s GJM index at the start pose is {g:.4g}, below "
                                 f"gjm_threshold {thr:.4g}")


def _sign(x: float) -> float:
    return 1.0 if x >= 0 else -1.0


#: Settings fields that do not change the NLP's structure (the solver's and the build's settings,
#: the output sampling, the between-node re-solves).
NON_STRUCTURAL = ("solver", "build", "output_dt", "between_node_rounds")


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


@dataclass(frozen=True)
class StartPose:
    """What the start pose fixes in the OCP (:func:`start_pose`).

    Attributes
    ----------
    q : ndarray, shape (nq,)
        The start configuration.
    com : ndarray, shape (3,)
        The system CoM there, m (fixed by zero momentum).
    S : float
        S of H̃bh^d (14) there.
    gjm : ndarray, shape (n_arms,)
        Each arm's GJM index there.
    signs : ndarray, shape (1 + n_arms,)
        Signs of the square singularity measures there (S, then each arm's GJM): a feasible path
        keeps them.
    link_lengths : list of list of float
        Each arm's link segment lengths, m.
    """

    q: np.ndarray
    com: np.ndarray
    S: float
    gjm: np.ndarray
    signs: np.ndarray
    link_lengths: list


def start_pose(sym, robot, q0) -> StartPose:
    """The :class:`StartPose` of ``robot`` at ``q0`` (nq,) from its symbolic quantities ``sym``."""
    q0 = np.asarray(q0, dtype=float)
    hd = np.asarray(sym["H_bh_d"](q0))
    signs = [_sign(np.linalg.det(hd)) if hd.shape[0] == hd.shape[1] else 1.0]
    jg = np.asarray(sym["Jg"](q0))
    k = robot.task_dim
    for i, s in enumerate(robot.arm_phi_slices):
        b = jg[i * k:(i + 1) * k, s]
        signs.append(_sign(np.linalg.det(b)) if b.shape[0] == b.shape[1] else 1.0)
    lengths = []
    for a in robot.arms:
        pts = [np.asarray(sym[f"placement_{f}"](q0)[0]).ravel() for f in a.link_frames]
        lengths.append([float(np.linalg.norm(pts[j + 1] - pts[j])) for j in range(len(pts) - 1)])
    return StartPose(q=q0, com=np.asarray(sym["com"](q0)).ravel(), S=float(np.asarray(sym["S"](q0)).ravel()[0]),
                     gjm=np.asarray(sym["gjm_index"](q0)).ravel(), signs=np.array(signs), link_lengths=lengths)


class Formulation:
    """The capture OCP of one problem and settings: its constants and parameter layouts.

    Parameters
    ----------
    problem : Problem
    settings : OcpSettings

    Raises
    ------
    InputError
        The start pose already violates a bound (:func:`check_start`).

    Attributes
    ----------
    problem, settings, robot
        What it was built for.
    sym : SymbolicModel
        The bridge's symbolic quantities of the robot and partition.
    sizes : Sizes
    chart : RootChart
        The root joint's retraction and error.
    shape : Shape
        The target's shape.
    start : StartPose
        What the start pose fixes.
    singularity_threshold, gjm_thresholds
        The bounds actually imposed (:func:`resolve_bounds`).
    approach_axes : list of ndarray, shape (3,)
        Each arm's approach axis in its EE frame (:func:`approach_axes`).
    """

    def __init__(self, problem, settings):
        self.problem, self.settings = problem, settings
        robot = problem.robot
        self.robot = robot
        self.sym = symbolic_model(robot, problem.independent)
        nseg = sum(len(a.link_frames) - 1 for a in robot.arms)
        self.sizes = Sizes(nq=robot.nq, nv=robot.nv, nb=robot.nb, n=robot.n_phi, na=len(robot.base_angular),
                           n_arms=robot.n_arms, dim=problem.target.dim, n_segments=nseg)
        self.shape = problem.target.shape
        self.chart = RootChart(robot)
        self.start = start_pose(self.sym, robot, problem.q0)
        self.singularity_threshold, self.gjm_thresholds = resolve_bounds(settings, self.start.S, self.start.gjm)
        self.approach_axes = approach_axes(self.sym, robot, self.start.q, settings.approach_axis)
        check_start(problem, settings, self)

    def phi_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint-angle bounds of the plan, rad, shape (n,) each: the robot's limits moved inward by
        ``joint_limit_margin``, but never past the start pose (±inf stays unbounded)."""
        lo, hi = self.robot.phi_limits
        m = float(self.settings.joint_limit_margin)
        phi0 = np.asarray(self.problem.phi0, dtype=float)
        return np.minimum(lo + m, phi0), np.maximum(hi - m, phi0)

    # --- parameter values (the NLP parameters of one problem) ------------------------------
    def base_values(self) -> np.ndarray:
        """``[q0[:nqb], com0]`` (nqb + 3,): the start's root coordinates and system CoM (m)."""
        return np.concatenate([self.start.q[:self.robot.nqb], self.start.com])

    @cached_property
    def goal_layout(self) -> ParameterLayout:
        """The named blocks of the NLP's ``goal`` parameter (the input ``goal`` of
        :func:`~rlocp.ocp.formulation.functions.terminal`): ``positions`` (m), ``velocities``
        (m/s) and outward ``normals`` of the grapple points at T, each (dim, n_arms)."""
        blk = (self.sizes.dim, self.sizes.n_arms)
        return ParameterLayout([("positions", blk), ("velocities", blk), ("normals", blk)])

    def goal_values(self) -> np.ndarray:
        """This problem's ``goal`` parameter (:attr:`goal_layout`), shape (3·n_arms·dim,)."""
        T, tg = float(self.problem.T), self.problem.target
        return self.goal_layout.pack({"positions": tg.grapple_positions(T).T, "velocities": tg.grapple_velocities(T).T,
                                      "normals": tg.grapple_normals(T).T})

    @cached_property
    def node_layout(self) -> ParameterLayout:
        """The named blocks of one node's parameters (a column of the NLP's ``node`` block, the
        input ``node`` of :func:`~rlocp.ocp.formulation.functions.path`; values from :meth:`node_values`):

        ``signs`` (1 + n_arms,): the signs of the square singularity measures at the start (S,
        then each arm's GJM); ``thresholds`` (1 + n_arms,): the bounds actually imposed, in the
        same order; ``centre`` (3,), m, and ``rotation`` (3, 3), body → world: the target's pose
        at the node's time; ``size``: the shape's size vector, m; ``grapple`` (3, n_arms): each
        arm's grapple point, world, m; ``tip_margin``: the tips' clearance, m (:meth:`tip_margins`);
        ``body_margin``: the last links' body margin, m (the clearance margin, 0 at T);
        ``tip_offset``: what the tip rows add, m² (0, and at T :attr:`tip_offset`, which switches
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
        fixed = {"signs": self.start.signs,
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
        return [("goal", (self.goal_layout.size, 1)), ("node", (self.node_layout.size, N)), ("T", (1, 1)),
                ("torque_scale", (1, 1)), ("reaction_scale", (1, 1)), ("objective_scale", (1, 1))]

    def problem_values(self, N: int, torque_scale: float) -> dict:
        """This problem's values of :meth:`problem_blocks` but the objective scale (filled at the
        guess by :func:`rlocp.ocp.nlp.assembly.scale_values`)."""
        T = float(self.problem.T)
        return {"goal": self.goal_values(), "node": self.node_values(np.linspace(0.0, T, N + 1)[1:]), "T": T,
                "torque_scale": torque_scale,
                "reaction_scale": float(np.linalg.norm(np.asarray(self.reaction_map(self.start.q))))}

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

    @property
    def lifted(self) -> bool:
        """Whether the S bound is imposed in its lifted form (``OcpSettings.lift_singularity``;
        :func:`rlocp.dynamics.singularity.lifted_singularity`)."""
        return bool(self.settings.lift_singularity and self.settings.singularity_bound)

    @property
    def lift_size(self) -> int:
        """Entries of the lifted variable ``Z`` per node: r·d, with r = min(m, n) (m task rows of
        all arms, n joints) and d the dependent task velocities; 0 when not lifted."""
        if not self.lifted:
            return 0
        return self.lift_rows * len(self.sym.layout.dependent)

    @property
    def lift_rows(self) -> int:
        """Rows r = min(m, n) of the lifted variable ``Z`` (r, d)."""
        return min(len(self.robot.task_rows) * self.sizes.n_arms, self.sizes.n)

    def lift_value(self, q) -> np.ndarray:
        """:func:`rlocp.dynamics.singularity.lift_value` of this robot and partition at ``q`` (nq,)."""
        return lift_value(self.sym, q)

    def structure_key(self, method: str) -> tuple:
        """What fixes a template besides its parameters (:func:`rlocp.ocp.nlp.template.template_for`):
        the method, the settings without :data:`NON_STRUCTURAL`, the robot (by identity), the
        partition, the target's shape type and the start-derived constants that are not
        parameters (approach axes, link lengths)."""
        st = self.settings
        keep = {f.name: getattr(st, f.name) for f in fields(st) if f.name not in NON_STRUCTURAL}
        axes = tuple(np.round(np.concatenate(self.approach_axes), 12))
        lengths = tuple(np.round(np.concatenate([np.asarray(x, float) for x in self.start.link_lengths]), 12))
        return (method, type(st).__name__, repr(sorted(keep.items())), id(self.robot),
                tuple(self.problem.independent), type(self.shape).__name__, axes, lengths)
