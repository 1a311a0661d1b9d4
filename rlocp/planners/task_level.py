"""Task-level reactionless planners: ``task-level`` (10)–(12) and ``strategy-a`` (15).

Both prescribe the independent task velocities ẋ_h^i with the profile (12) and take the dependent
ones from the reactionless constraint (10), ``H̃bh^d·ẋ_h^d + H̃bh^i·ẋ_h^i = 0``:

- ``task-level``, eq. (11): ``ẋ_h^d = −(H̃bh^d)⁻¹·H̃bh^i·ẋ_h^i``, DOR independent velocities (the
  paper: vE1x, vE1y, vE2x, vE2y, ωE2), so H̃bh^d is square. S (14) = |det H̃bh^d|.
- ``strategy-a``, eq. (15) as model-notes reads it: ``ẋ_h^d = −(H̃bh^d)⁺·H̃bh^i·ẋ_h^i +
  (E − (H̃bh^d)⁺·H̃bh^d)·ξ̇`` with fewer independent velocities (default the translational ones,
  leaving ωE1 and ωE2 dependent) and ξ̇ = 0 by default. S = sqrt(det(H̃bh^d·H̃bh^dᵀ)).

The joint rates are ``φ̇ = Jg⁻¹·ẋ_h`` (8), and the base follows from momentum conservation
(:mod:`rlocp.planners.base`). H̃bh, Jg and S come from :meth:`NumericModel.terms`.

Coordinates of the profile: for a linear velocity ``vEkx`` the EE position ``pEkx``; for a planar
``wEk`` the world angle of arm k's last link. Without settings, an independent position ends at
the grapple point at the segment's end time with the grapple point's velocity; an independent
planar angle ends where it started with zero rate, as in the paper's Table II (φE2 1.0472 →
1.0472 rad).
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
from rlocp.planners.segment import (Segment, SegmentSpec, dependent_rates, solve_gjm, square_sign,
                                    task_coordinates, translational_names, wrap_angle)
from rlocp.planners.profile import QuinticProfile
from rlocp.planners.validation import (check_integration, check_partition, check_points, check_reach,
                                       check_start_regular)
from rlocp.registry import register


class TaskSegment(Segment):
    """A task-level segment: profile (12) on ẋ_h^i, (11) or (15) for ẋ_h^d, φ̇ = Jg⁻¹·ẋ_h.

    Parameters
    ----------
    nm : NumericModel
        Built with the segment's partition (its ``terms`` give H̃bh^d, H̃bh^i, S).
    profile : QuinticProfile
        Profile of the independent coordinates, in ``nm.layout.independent`` order.
    exact : bool
        True: (11) with the inverse; False: (15) with the pseudo-inverse and ``xi_dot``.
    xi_dot : ndarray, shape (n_dependent,), optional
        Null-space velocity ξ̇ of (15), in the dependent velocities' units.
    """

    dependent_matrix = "H̃bh^d"

    def __init__(self, nm: NumericModel, t0: float, t1: float, label: str, profile: QuinticProfile,
                 exact: bool, xi_dot: np.ndarray | None = None):
        super().__init__(nm, t0, t1, label)
        self.profile, self.exact, self.xi_dot = profile, exact, xi_dot
        self.ind = np.array(nm.layout.independent)
        self.dep = np.array(nm.layout.dependent)

    def end_error(self, q):
        err = task_coordinates(self.nm, q)[self.ind] - self.profile.x_end
        angular = np.array([not _coordinate_kind(self.nm.robot, i)[2] for i in self.ind], dtype=bool)
        err[angular] = wrap_angle(err[angular])
        return float(np.abs(err).max())

    def joint_rates(self, t, terms):
        x_i = self.profile.velocity(t)
        x_d = dependent_rates(terms["H_bh_d"], terms["H_bh_i"], x_i, self.xi_dot, self.exact)
        xh = np.zeros(len(self.ind) + len(self.dep))
        xh[self.ind], xh[self.dep] = x_i, x_d
        # det H̃bh^d has poles where det Jg = 0 (H̃bh = H̃bm·Jg⁻¹) and changes sign through them; the
        # product with sign(det Jg)^na changes sign only through a zero of det H̃bh^d.
        Hd = terms["H_bh_d"]
        sign = square_sign(Hd) * square_sign(terms["Jg"]) ** Hd.shape[0]
        S_full = float(singularity_measure(terms["H_bh_tilde"], NumpyOps))
        return solve_gjm(terms["Jg"], xh), xh, float(np.ravel(terms["S"])[0]), S_full, sign


def _coordinate_kind(robot, index: int) -> tuple[int, int, bool]:
    """(arm, component, is_linear) of task index ``index``."""
    k, c = divmod(index, robot.task_dim)
    return k, c, c < (2 if robot.planar else 3)


def task_segment_spec(problem, independent, end_time: float, label: str, exact: bool,
                      end_positions=None, end_velocities=None, end_orientations=None, end_rates=None,
                      xi_dot=None) -> SegmentSpec:
    """Recipe of a :class:`TaskSegment` that starts wherever the plan is at its start time.

    The profile starts at the current EE coordinates with the current task velocities (zero at
    t = 0), so consecutive segments join with continuous velocity. ``end_positions`` and
    ``end_velocities`` (n_arms, dim) default to the grapple points and their velocities at
    ``end_time``; planar ``end_orientations`` (rad) default to the orientations at the segment
    start, ``end_rates`` (rad/s) to zero.
    """
    robot = problem.robot
    nm = NumericModel(robot, tuple(independent))
    ind = nm.layout.independent
    P_F = (problem.target.grapple_positions(end_time) if end_positions is None
           else np.asarray(end_positions, dtype=float))
    V_F = (problem.target.grapple_velocities(end_time) if end_velocities is None
           else np.asarray(end_velocities, dtype=float))
    xi = None if xi_dot is None else np.asarray(xi_dot, dtype=float)

    def build(t0, q0, xh0, v0):
        x0 = task_coordinates(nm, q0)
        xI, vI = x0[list(ind)], xh0[list(ind)]
        xF, vF = np.empty(len(ind)), np.empty(len(ind))
        for j, i in enumerate(ind):
            k, c, linear = _coordinate_kind(robot, i)
            if linear:
                xF[j], vF[j] = P_F[k, c], V_F[k, c]
            else:  # an angle: planar end orientation (shortest way), else zero displacement
                target = end_orientations[k] if (robot.planar and end_orientations is not None) else xI[j]
                xF[j] = xI[j] + wrap_angle(target - xI[j])
                vF[j] = 0.0 if end_rates is None else end_rates[k]
        prof = QuinticProfile(t0=t0, duration=end_time - t0, x_start=xI, x_end=xF, v_start=vI, v_end=vF)
        return TaskSegment(nm, t0, end_time, label, prof, exact, xi)

    return SegmentSpec(end_time=float(end_time), build=build, label=label)


def check_task_targets(problem, prefix: str, end_positions, end_velocities, end_orientations, end_rates,
                       n_dependent: int | None = None, xi_dot=None) -> None:
    """Validate the optional end conditions of a task-level segment (InputError naming the field)."""
    P = check_points(problem, end_positions, f"{prefix}.end_positions")
    if P is not None:
        check_reach(problem, P, f"{prefix}.end_positions")
    check_points(problem, end_velocities, f"{prefix}.end_velocities")
    n_arms = problem.robot.n_arms
    for name, val in (("end_orientations", end_orientations), ("end_rates", end_rates)):
        if val is None:
            continue
        if not problem.robot.planar:
            raise InputError(f"{prefix}.{name} is for planar robots only")
        arr = np.asarray(val, dtype=float) if np.ndim(val) == 1 else None
        if arr is None or arr.shape != (n_arms,) or not np.all(np.isfinite(arr)):
            raise InputError(f"{prefix}.{name} must be {n_arms} finite numbers (rad or rad/s)")
    if xi_dot is not None:
        arr = np.asarray(xi_dot, dtype=float) if np.ndim(xi_dot) == 1 else None
        if arr is None or arr.shape != (n_dependent,) or not np.all(np.isfinite(arr)):
            raise InputError(f"{prefix}.xi_dot must be {n_dependent} finite numbers, one per dependent velocity")


@dataclass(frozen=True)
class TaskLevelSettings:
    """Settings of the ``task-level`` planner, eqs. (10)–(12)."""

    method: ClassVar[str] = "task-level"

    independent: tuple[str, ...] | None = None
    """Independent task velocities ẋ_h^i (DOR of them); None: the problem's ``independent``."""
    end_positions: tuple[tuple[float, ...], ...] | None = None
    """EE positions at T per arm, m, shape (n_arms, dim); None: the grapple points at T."""
    end_velocities: tuple[tuple[float, ...], ...] | None = None
    """EE velocities at T per arm, m/s, shape (n_arms, dim); None: the grapple-point velocities at T."""
    end_orientations: tuple[float, ...] | None = None
    """Planar EE world angles at T, rad, per arm (used for independent ω); None: the start angles."""
    end_rates: tuple[float, ...] | None = None
    """Planar EE angular rates at T, rad/s, per arm (used for independent ω); None: 0."""
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
    """Stop as singular when (S(H̃bh^d)/S(H̃bh))^(1/na) falls below this value (dimensionless, in [0, 1])."""
    step: float = DEFAULT_STEP
    """Largest integrator step, s."""
    sample_dt: float = DEFAULT_SAMPLE_DT
    """Sampling interval of the returned plan, s."""

    def partition(self, problem) -> tuple[str, ...]:
        """The independent velocities this run uses."""
        return tuple(self.independent) if self.independent is not None else tuple(problem.independent)

    #: (11) needs a square H̃bh^d.
    _exact: ClassVar[bool] = True

    def validate(self, problem) -> None:
        """Raise InputError (one line naming the field) for bad settings or a singular start pose."""
        check_integration(self)
        nm = check_partition(problem, self.partition(problem), f"{self.method}.independent", square=self._exact)
        check_task_targets(problem, self.method, self.end_positions, self.end_velocities, self.end_orientations,
                           self.end_rates, len(nm.layout.dependent), getattr(self, "xi_dot", None))
        first = _single_segment(problem, self, self.method).build(
            0.0, problem.q0, np.zeros(len(problem.robot.task_names)), np.zeros(problem.robot.nv))
        check_start_regular(first, problem.q0, self.singularity_threshold, f"{self.method}.independent",
                            f"the partition ({', '.join(self.partition(problem))})")


@dataclass(frozen=True)
class StrategyASettings(TaskLevelSettings):
    """Settings of ``strategy-a``, eq. (15): fewer independent velocities and a pseudo-inverse."""

    method: ClassVar[str] = "strategy-a"
    _exact: ClassVar[bool] = False

    independent: tuple[str, ...] | None = None
    """Independent task velocities; None: the translational ones (vE1x, vE1y, vE2x, vE2y)."""
    xi_dot: tuple[float, ...] | None = None
    """Null-space velocity ξ̇ of (15), one per dependent velocity, in its units (rad/s); None: 0."""

    def partition(self, problem) -> tuple[str, ...]:
        return tuple(self.independent) if self.independent is not None else translational_names(problem.robot)


def _single_segment(problem, s: TaskLevelSettings, label: str) -> SegmentSpec:
    """The one segment of a task-level or strategy-A plan, from 0 to T."""
    return task_segment_spec(problem, s.partition(problem), problem.T, label, exact=s._exact,
                             end_positions=s.end_positions, end_velocities=s.end_velocities,
                             end_orientations=s.end_orientations, end_rates=s.end_rates,
                             xi_dot=getattr(s, "xi_dot", None))


@register("task-level")
class TaskLevelPlanner(Planner):
    """Task-level reactionless planner (10)–(12); the contract is in :mod:`rlocp.planners.base`."""

    settings_class = TaskLevelSettings
    #: Segment label in messages.
    label = "task-level plan (11)"

    def segments(self, problem, s):
        return [_single_segment(problem, s, self.label)]


@register("strategy-a")
class StrategyAPlanner(TaskLevelPlanner):
    """Strategy A (IV-A), eq. (15); the contract is in :mod:`rlocp.planners.base`."""

    settings_class = StrategyASettings
    label = "strategy-A plan (15)"
