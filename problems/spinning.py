"""Paper III-C / IV-A: the object spins at 0.02 rad/s; grapple points (Table II) are at T = 120 s."""

from rlocp import PAPER_START_PHI, Problem, Target, paper_robot
from rlocp.planners import StrategyASettings, TaskLevelSettings

problem = Problem(
    name="spinning",
    robot=paper_robot(),
    target=Target(center=(2.0, 1.0), radius=0.5, spin=0.02, grapple_points=((2.0, 1.5), (2.0, 0.5)),
                  points_at="capture"),
    phi0=tuple(PAPER_START_PHI),
    T=120.0,
    independent=("vE1x", "vE1y", "vE2x", "vE2y", "wE2"),
    methods=(
        # III-C: the task-level planner (11) with the end velocities of the grapple points, ∓0.01 m/s in x,
        # and ωE2 = 0 at T. It meets the H̃bh^d singularity near t = 62.1 s.
        TaskLevelSettings(),
        # IV-A: (15) with the translational velocities independent, ωE1 and ωE2 dependent, ξ̇ = 0.
        StrategyASettings(independent=("vE1x", "vE1y", "vE2x", "vE2y")),
    ),
)
