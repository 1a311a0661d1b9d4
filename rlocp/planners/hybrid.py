"""Strategy C (IV-C): hybrid reactionless planning with task-level and joint-level stages.

A plan is a sequence of stages, each ending at its own time:

- :class:`TaskStage`: strategy A's task-level law (15) to target EE positions and velocities;
- :class:`JointStage`: the joint-level law (17). The independent joints φ^i follow the profile (12)
  in joint space to their targets (joints without a target return to their stage-start angle),
  and the dependent joints follow the reaction null space of H̃bm (3b)::

      φ̇^d = −(H̃bm^d)⁺·H̃bm^i·φ̇^i + (E − (H̃bm^d)⁺·H̃bm^d)·ξ̇

  H̃bm^d does not involve the GJM, so this stage can cross a dynamic singularity (φ2 = 0 in the
  paper's model). Its singularity index is S = sqrt(det(H̃bm^d·H̃bm^dᵀ)), the paper's Fig. 22.

Every stage starts where the previous one ended. A task stage starts with the task velocities the
previous stage ended with. How a joint stage starts is set by ``JointStage.start_at_rest`` and
``JointStage.blend_window`` (docs/paper-comparison.md has the measured trade-off):

- at rest (the default), which reproduces the paper's Table III (docs/planners.md); the planned
  rates then jump at the stage start;
- ``start_at_rest=False``: with the rates the previous stage ended with, continuous, on a profile
  (12) from those rates (the path changes, unlisted joints move and return);
- ``blend_window=w > 0`` (with ``start_at_rest=True``): the at-rest profile plus the previous
  stage's end rates times the blend :func:`blend_weight` over the first ``w`` seconds. The weight
  goes from 1 to 0 with zero slope at both ends and has zero integral, so the rates and the
  accelerations are continuous and, from ``t0 + w`` on, the independent joints are exactly on the
  at-rest profile again.
Joints are named ``phi1`` … ``phin`` (the paper's numbering over all arms) or by
their model names (``arm1_joint2``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, singularity_measure
from rlocp.dynamics.singularity import DEFAULT_SINGULARITY_THRESHOLD
from rlocp.errors import InputError
from rlocp.planners.base import DEFAULT_SAMPLE_DT, DEFAULT_STEP, Planner
from rlocp.planners.segment import Segment, SegmentSpec, dependent_rates, square_sign, translational_names
from rlocp.planners.profile import QuinticProfile
from rlocp.planners.task_level import check_task_targets, task_segment_spec
from rlocp.planners.validation import check_integration, check_number, check_partition, check_start_regular
from rlocp.registry import register


@dataclass(frozen=True)
class TaskStage:
    """A task-level stage, strategy A's law (15)."""

    end_time: float
    """Stage end time, s."""
    end_positions: tuple[tuple[float, ...], ...] | None = None
    """EE positions at the stage end per arm, m, (n_arms, dim); None: the grapple points then."""
    end_velocities: tuple[tuple[float, ...], ...] | None = None
    """EE velocities at the stage end per arm, m/s; None: the grapple-point velocities when
    ``end_positions`` is None, else zero."""
    end_orientations: tuple[float, ...] | None = None
    """Planar EE world angles at the stage end, rad (independent ω only); None: unchanged."""
    end_rates: tuple[float, ...] | None = None
    """Planar EE angular rates at the stage end, rad/s (independent ω only); None: 0."""
    independent: tuple[str, ...] | None = None
    """Independent task velocities; None: the translational ones."""
    xi_dot: tuple[float, ...] | None = None
    """Null-space velocity ξ̇ of (15), one per dependent velocity; None: 0."""


@dataclass(frozen=True)
class JointStage:
    """A joint-level stage, eq. (17)."""

    end_time: float
    """Stage end time, s."""
    dependent: tuple[str, ...]
    """Dependent joints φ^d (``phi1`` or model names); at least one per reactionless row."""
    targets: tuple[tuple[str, float], ...] = ()
    """(joint, angle in rad) at the stage end for independent joints; unlisted ones end where they started."""
    end_rates: tuple[tuple[str, float], ...] = ()
    """(joint, rate in rad/s) at the stage end for independent joints; unlisted ones end at rest."""
    xi_dot: tuple[float, ...] | None = None
    """Null-space velocity ξ̇ of (17), rad/s, one per dependent joint; None: 0."""
    start_at_rest: bool = True
    """True: the independent joints start the stage at rest, so unlisted joints stay fixed (the
    paper's Table III; the planned rates jump at the stage start, unless ``blend_window`` > 0).
    False: they start with the rates the previous stage ended with (continuous rates; unlisted
    joints move and return)."""
    blend_window: float = 0.0
    """Blend window w, s (0: none). With ``start_at_rest``, the stage starts with the previous
    stage's end rates and blends them out over [t0, t0 + w] by :func:`blend_weight` (zero integral),
    so its rates are continuous and it follows the at-rest profile from t0 + w on."""


def blend_weight(s: float | np.ndarray) -> np.ndarray:
    """Weight of the previous stage's end rates in a blend window.

    ``g(s) = 1 − 18 s² + 32 s³ − 15 s⁴`` (0 beyond s = 1): g(0) = 1, g(1) = 0, g'(0) = g'(1) = 0 and
    ∫₀¹ g ds = 0, so the blended rates are continuous with continuous derivatives at both ends of
    the window and add no net displacement over it.

    Parameters
    ----------
    s : float or ndarray
        Normalized time (t − t0)/w in the window (dimensionless); clipped to [0, 1].

    Returns
    -------
    ndarray, shape of ``s``
        g(s), dimensionless.
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return np.where(s < 1.0, 1.0 - 18.0 * s**2 + 32.0 * s**3 - 15.0 * s**4, 0.0)


def joint_index(robot, name: str, field: str) -> int:
    """Index in φ of a joint named ``phiK`` (1-based over all arms) or by its model name."""
    names = [j for arm in robot.arms for j in arm.joint_names]
    if isinstance(name, str) and name in names:
        return names.index(name)
    if isinstance(name, str) and name.startswith("phi") and name[3:].isdigit():
        k = int(name[3:])
        if 1 <= k <= robot.n_phi:
            return k - 1
    raise InputError(f"{field}: unknown joint {name!r} (use phi1..phi{robot.n_phi} or {', '.join(names)})")


class JointSegment(Segment):
    """A joint-level segment (17).

    Parameters
    ----------
    nm : NumericModel
    dep, ind : ndarray of int
        Dependent and independent joint indices in φ.
    profile : QuinticProfile
        Profile (12) of the independent joint angles (rad).
    xi_dot : ndarray, shape (len(dep),), optional
        Null-space joint velocity, rad/s.
    blend_rates : ndarray, shape (len(ind),), optional
        Rates blended out over the first ``blend_window`` seconds (:func:`blend_weight`), rad/s.
    blend_window : float
        Length of the blend window, s.
    """

    def __init__(self, nm: NumericModel, t0: float, t1: float, label: str, dep: np.ndarray, ind: np.ndarray,
                 profile: QuinticProfile, xi_dot: np.ndarray | None = None,
                 blend_rates: np.ndarray | None = None, blend_window: float = 0.0):
        super().__init__(nm, t0, t1, label)
        self.dep, self.ind, self.profile, self.xi_dot = dep, ind, profile, xi_dot
        self.blend_rates, self.blend_window = blend_rates, float(blend_window)

    def independent_rates(self, t: float) -> np.ndarray:
        """Rates of the independent joints at ``t`` (s): the profile's, plus the blend, rad/s."""
        rates = self.profile.velocity(t)
        if self.blend_rates is not None and self.blend_window > 0:
            rates = rates + self.blend_rates * blend_weight((t - self.t0) / self.blend_window)
        return rates

    def end_error(self, q):
        phi = q[self.nm.robot.nqb:]
        return float(np.abs(phi[self.ind] - self.profile.x_end).max())

    def joint_rates(self, t, terms):
        H = terms["H_bm_tilde"]
        Hd, Hi = H[:, self.dep], H[:, self.ind]
        dphi = np.zeros(H.shape[1])
        dphi[self.ind] = self.independent_rates(t)
        dphi[self.dep] = dependent_rates(Hd, Hi, dphi[self.ind], self.xi_dot, exact=False)
        return (dphi, terms["Jg"] @ dphi, float(singularity_measure(Hd, NumpyOps)),
                float(singularity_measure(H, NumpyOps)), square_sign(Hd))


def joint_segment_spec(problem, stage: JointStage, label: str) -> SegmentSpec:
    """Recipe of a :class:`JointSegment` starting where the plan is at its start time."""
    robot = problem.robot
    nm = NumericModel(robot)
    dep = np.array([joint_index(robot, n, "dependent") for n in stage.dependent])
    ind = np.array([i for i in range(robot.n_phi) if i not in set(dep.tolist())])
    targets = {joint_index(robot, n, "targets"): float(v) for n, v in stage.targets}
    rates = {joint_index(robot, n, "end_rates"): float(v) for n, v in stage.end_rates}
    xi = None if stage.xi_dot is None else np.asarray(stage.xi_dot, dtype=float)

    def build(t0, q0, xh0, v0):
        phi0 = q0[robot.nqb:]
        x_start = phi0[ind]
        x_end = np.array([targets.get(i, phi0[i]) for i in ind])
        v_start = np.zeros(len(ind)) if stage.start_at_rest else v0[robot.nb:][ind]
        v_end = np.array([rates.get(i, 0.0) for i in ind])
        prof = QuinticProfile(t0=t0, duration=stage.end_time - t0, x_start=x_start, x_end=x_end,
                              v_start=v_start, v_end=v_end)
        blend = v0[robot.nb:][ind].copy() if (stage.start_at_rest and stage.blend_window > 0) else None
        return JointSegment(nm, t0, stage.end_time, label, dep, ind, prof, xi, blend, stage.blend_window)

    return SegmentSpec(end_time=float(stage.end_time), build=build, label=label)


def _stage_spec(problem, stage, label: str) -> SegmentSpec:
    if isinstance(stage, JointStage):
        return joint_segment_spec(problem, stage, label)
    vel = stage.end_velocities
    if vel is None and stage.end_positions is not None:
        vel = np.zeros((problem.robot.n_arms, problem.target.dim))
    ind = stage.independent if stage.independent is not None else translational_names(problem.robot)
    return task_segment_spec(problem, ind, float(stage.end_time), label, exact=False,
                             end_positions=stage.end_positions, end_velocities=vel,
                             end_orientations=stage.end_orientations, end_rates=stage.end_rates,
                             xi_dot=stage.xi_dot)


@dataclass(frozen=True)
class StrategyCSettings:
    """Settings of ``strategy-c``, the hybrid planner of IV-C."""

    method: ClassVar[str] = "strategy-c"

    stages: tuple[TaskStage | JointStage, ...] = ()
    """Stages in time order, the last ending at T; empty: one task-level stage to the grapple points."""
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
    """Stop as singular when a stage's (S(H^d)/S(H))^(1/na) falls below this value (dimensionless,
    in [0, 1]; H = H̃bh in task stages, H̃bm in joint stages)."""
    step: float = DEFAULT_STEP
    """Largest integrator step, s."""
    sample_dt: float = DEFAULT_SAMPLE_DT
    """Sampling interval of the returned plan, s."""

    def resolved_stages(self, problem) -> tuple[TaskStage | JointStage, ...]:
        """The stages this run uses."""
        return self.stages if self.stages else (TaskStage(end_time=float(problem.T)),)

    def validate(self, problem) -> None:
        """Raise InputError (one line naming the field) for bad stages or a singular start pose."""
        check_integration(self)
        if not isinstance(self.stages, tuple):
            raise InputError(f"{self.method}.stages must be a tuple of TaskStage/JointStage")
        stages = self.resolved_stages(problem)
        last = 0.0
        na = len(problem.robot.base_angular)
        for j, st in enumerate(stages):
            field = f"{self.method}.stages[{j}]"
            if not isinstance(st, (TaskStage, JointStage)):
                raise InputError(f"{field} must be a TaskStage or a JointStage, got {type(st).__name__}")
            t = check_number(st.end_time, f"{field}.end_time")
            if t <= last:
                raise InputError(f"{field}.end_time must be greater than "
                                 f"{'0' if j == 0 else 'the previous stage end'} ({last:g} s), got {t:g} s")
            if isinstance(st, JointStage) and isinstance(st.blend_window, (int, float)) \
                    and st.blend_window > t - last:
                raise InputError(f"{field}.blend_window ({st.blend_window:g} s) is longer than the stage "
                                 f"({t - last:g} s)")
            last = t
            if isinstance(st, TaskStage):
                ind = st.independent if st.independent is not None else translational_names(problem.robot)
                nm = check_partition(problem, ind, f"{field}.independent", square=False)
                check_task_targets(problem, field, st.end_positions, st.end_velocities, st.end_orientations,
                                   st.end_rates, len(nm.layout.dependent), st.xi_dot)
            else:
                self._check_joint_stage(problem, st, field, na)
        if abs(last - problem.T) > 1e-9 * max(1.0, problem.T):
            raise InputError(f"{self.method}.stages: the last stage must end at T = {problem.T:g} s, "
                             f"got {last:g} s")
        first = _stage_spec(problem, stages[0], "stage 1").build(
            0.0, problem.q0, np.zeros(len(problem.robot.task_names)), np.zeros(problem.robot.nv))
        check_start_regular(first, problem.q0, self.singularity_threshold, f"{self.method}.stages[0]",
                            "its dependent variables")

    @staticmethod
    def _check_joint_stage(problem, st: JointStage, field: str, na: int) -> None:
        robot = problem.robot
        if isinstance(st.dependent, str) or not isinstance(st.dependent, tuple):
            raise InputError(f"{field}.dependent must be a tuple of joint names")
        dep = [joint_index(robot, n, f"{field}.dependent") for n in st.dependent]
        if len(set(dep)) != len(dep):
            raise InputError(f"{field}.dependent names a joint twice")
        if len(dep) < na:
            raise InputError(f"{field}.dependent needs at least {na} joint(s), got {len(dep)}")
        if len(dep) >= robot.n_phi:
            raise InputError(f"{field}.dependent leaves no independent joint")
        for key in ("targets", "end_rates"):
            pairs = getattr(st, key)
            if not isinstance(pairs, tuple):
                raise InputError(f"{field}.{key} must be a tuple of (joint, value) pairs")
            seen = set()
            for pair in pairs:
                if not (isinstance(pair, tuple) and len(pair) == 2):
                    raise InputError(f"{field}.{key} must be a tuple of (joint, value) pairs, got {pair!r}")
                i = joint_index(robot, pair[0], f"{field}.{key}")
                if i in dep:
                    raise InputError(f"{field}.{key}: joint {pair[0]!r} is dependent; give only independent joints")
                if i in seen:
                    raise InputError(f"{field}.{key} names joint {pair[0]!r} twice")
                seen.add(i)
                check_number(pair[1], f"{field}.{key}[{pair[0]}]", positive=False)
        if not isinstance(st.start_at_rest, bool):
            raise InputError(f"{field}.start_at_rest must be True or False")
        w = check_number(st.blend_window, f"{field}.blend_window", allow_zero=True)
        if w > 0 and not st.start_at_rest:
            raise InputError(f"{field}.blend_window needs start_at_rest=True (it blends the previous "
                             "stage's rates into the at-rest profile)")
        if st.xi_dot is not None:
            arr = np.asarray(st.xi_dot, dtype=float) if np.ndim(st.xi_dot) == 1 else None
            if arr is None or arr.shape != (len(dep),) or not np.all(np.isfinite(arr)):
                raise InputError(f"{field}.xi_dot must be {len(dep)} finite numbers, one per dependent joint")


@register("strategy-c")
class StrategyCPlanner(Planner):
    """Strategy C (IV-C), hybrid stages; the contract is in :mod:`rlocp.planners.base`."""

    settings_class = StrategyCSettings

    def segments(self, problem, s):
        stages = s.resolved_stages(problem)
        n = len(stages)
        kind = {JointStage: "joint level (17)", TaskStage: "task level (15)"}
        return [_stage_spec(problem, st, f"stage {j}/{n} ({kind[type(st)]})") for j, st in enumerate(stages, start=1)]
