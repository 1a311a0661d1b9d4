"""A faster spin than the paper's: the object spins at 0.04 rad/s, grapple points (Table II) at T = 120 s.

Otherwise as problems/spinning.py (III-C / IV-A). The grapple points move at ∓0.02 m/s in x at T.
The task-level planner meets the H̃bh^d singularity sooner than at 0.02 rad/s; the OCPs either
succeed or report Ipopt's reason.
"""

from rlocp import PAPER_START_PHI, Problem, paper_robot, paper_target
from rlocp.planners import StrategyASettings, TaskLevelSettings

problem = Problem(
    name="fast_spin",
    robot=paper_robot(),
    target=paper_target(spin=0.04),
    phi0=tuple(PAPER_START_PHI),
    T=120.0,
    independent=("vE1x", "vE1y", "vE2x", "vE2y", "wE2"),
    methods=(
        TaskLevelSettings(),
        StrategyASettings(independent=("vE1x", "vE1y", "vE2x", "vE2y")),
    ),
)
