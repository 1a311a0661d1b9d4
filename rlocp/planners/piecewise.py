"""Strategy B (IV-B): the piecewise task-level planner (16) through intermediate points.

The motion from the start to the grapple points is split at p intermediate points into p + 1 legs.
On leg j the independent velocities follow the profile (12) from point j − 1 to point j, with the
velocities prescribed at both points, and the dependent ones follow (16), which is (15) per leg::

    ẋ_hj^d = −(H̃bh^d)⁺·H̃bh^i·ẋ_hj^i + (E − (H̃bh^d)⁺·H̃bh^d)·ξ̇_j ,   j = 1 … p + 1

(model-notes: the printed "(E − H̃bh^d + H̃bh^i)" is the projector E − (H̃bh^d)⁺·H̃bh^d). Each leg
starts at the configuration and the velocities where the previous one ended, so the plan has
continuous velocities. The paper gives the points but not the times; docs/planners.md explains
the times that problems/intermediate.py uses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rlocp.errors import InputError
from rlocp.planners.validation import check_number, check_points, check_reach
from rlocp.planners.task_level import (StrategyAPlanner, StrategyASettings, check_task_targets,
                                       task_segment_spec)
from rlocp.registry import register


@dataclass(frozen=True)
class Waypoint:
    """An intermediate point that both end-effectors pass at the same time."""

    time: float
    """Time at which the EEs pass the point, s; 0 < time < T."""
    positions: tuple[tuple[float, ...], ...]
    """EE positions per arm, m, shape (n_arms, dim)."""
    velocities: tuple[tuple[float, ...], ...] | None = None
    """EE velocities there per arm, m/s, shape (n_arms, dim); None: zero."""
    orientations: tuple[float, ...] | None = None
    """Planar EE world angles there, rad, per arm (used for independent ω only); None: unchanged."""
    rates: tuple[float, ...] | None = None
    """Planar EE angular rates there, rad/s, per arm (independent ω only); None: 0."""


@dataclass(frozen=True)
class StrategyBSettings(StrategyASettings):
    """Settings of ``strategy-b``, eq. (16): strategy A's law, piecewise through ``waypoints``.

    The last leg ends at T with ``end_positions``/``end_velocities`` (default the grapple points).
    Without waypoints the plan is strategy A's.
    """

    method: ClassVar[str] = "strategy-b"

    waypoints: tuple[Waypoint, ...] = ()
    """Intermediate points in time order (the paper's IV-B has one)."""

    def validate(self, problem) -> None:
        """Strategy A's checks, plus: waypoint times positive and increasing below T, points in reach."""
        super().validate(problem)
        if not isinstance(self.waypoints, tuple):
            raise InputError(f"{self.method}.waypoints must be a tuple of Waypoint")
        last = 0.0
        for j, wp in enumerate(self.waypoints, start=1):
            field = f"{self.method}.waypoints[{j - 1}]"
            if not isinstance(wp, Waypoint):
                raise InputError(f"{field} must be a Waypoint, got {type(wp).__name__}")
            t = check_number(wp.time, f"{field}.time")
            if t <= last:
                raise InputError(f"{field}.time must be greater than {'0' if j == 1 else 'the previous one'} "
                                 f"({last:g} s), got {t:g} s")
            if t >= problem.T:
                raise InputError(f"{field}.time must be less than T = {problem.T:g} s, got {t:g} s")
            last = t
            P = check_points(problem, wp.positions, f"{field}.positions", allow_none=False)
            check_reach(problem, P, f"{field}.positions")
            check_points(problem, wp.velocities, f"{field}.velocities")
            check_task_targets(problem, field, None, None, wp.orientations, wp.rates)


@register("strategy-b")
class StrategyBPlanner(StrategyAPlanner):
    """Strategy B (IV-B), eq. (16); the contract is in :mod:`rlocp.planners.base`."""

    settings_class = StrategyBSettings

    def segments(self, problem, s):
        ind = s.partition(problem)
        xi = s.xi_dot
        specs = []
        n_legs = len(s.waypoints) + 1
        for j, wp in enumerate(s.waypoints, start=1):
            vel = wp.velocities if wp.velocities is not None else np.zeros((problem.robot.n_arms,
                                                                            problem.target.dim))
            specs.append(task_segment_spec(problem, ind, float(wp.time), f"strategy-B leg {j}/{n_legs} (16)",
                                           exact=False, end_positions=wp.positions, end_velocities=vel,
                                           end_orientations=wp.orientations, end_rates=wp.rates, xi_dot=xi))
        specs.append(task_segment_spec(problem, ind, problem.T, f"strategy-B leg {n_legs}/{n_legs} (16)",
                                       exact=False, end_positions=s.end_positions,
                                       end_velocities=s.end_velocities, end_orientations=s.end_orientations,
                                       end_rates=s.end_rates, xi_dot=xi))
        return specs
