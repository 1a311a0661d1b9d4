"""The paper's heuristic planners, registered by name in :mod:`rlocp.registry`.

- ``task-level``: eqs. (10)–(12), :class:`TaskLevelPlanner`;
- ``strategy-a``: eq. (15), :class:`StrategyAPlanner`;
- ``strategy-b``: eq. (16) through intermediate points, :class:`StrategyBPlanner`;
- ``strategy-c``: hybrid task/joint-level stages, eq. (17), :class:`StrategyCPlanner`.

The planners' contract is in :mod:`rlocp.planners.base` (the contract of every method:
:class:`rlocp.method.Method`); a plan is a chain of segments (:mod:`rlocp.planners.segment`)
integrated on the configuration manifold (:mod:`rlocp.planners.lie_integrator`).
docs/planners.md gives the equations as implemented.
"""

from rlocp.dynamics.singularity import DEFAULT_SINGULARITY_THRESHOLD
from rlocp.planners.base import DEFAULT_SAMPLE_DT, DEFAULT_STEP, Planner
from rlocp.planners.profile import QuinticProfile
from rlocp.planners.task_level import StrategyAPlanner, StrategyASettings, TaskLevelPlanner, TaskLevelSettings
from rlocp.planners.piecewise import StrategyBPlanner, StrategyBSettings, Waypoint
from rlocp.planners.hybrid import JointStage, StrategyCPlanner, StrategyCSettings, TaskStage

__all__ = ["Planner", "QuinticProfile", "DEFAULT_SINGULARITY_THRESHOLD", "DEFAULT_STEP", "DEFAULT_SAMPLE_DT",
           "TaskLevelPlanner", "TaskLevelSettings", "StrategyAPlanner", "StrategyASettings",
           "StrategyBPlanner", "StrategyBSettings", "Waypoint",
           "StrategyCPlanner", "StrategyCSettings", "TaskStage", "JointStage"]
