"""Paper IV-B: strategy B, the spinning-object capture of IV-A through one intermediate point per arm.

The paper gives the points, (1.2, 1.8) m for arm 1 and (1.5, −0.3) m for arm 2, and the x velocities
there, −0.008 and +0.008 m/s; the y velocities there are zero. It does not give the time at which the
EEs pass the points: this file uses the middle of the manoeuvre, t = 60 s (two 60 s legs; the
choice is discussed in docs/planners.md).
"""

from rlocp import PAPER_START_PHI, Problem, paper_robot, paper_target
from rlocp.planners import StrategyBSettings, Waypoint

problem = Problem(
    name="intermediate",
    robot=paper_robot(),
    target=paper_target(spin=0.02),
    phi0=tuple(PAPER_START_PHI),
    T=120.0,
    independent=("vE1x", "vE1y", "vE2x", "vE2y"),
    methods=(
        StrategyBSettings(
            independent=("vE1x", "vE1y", "vE2x", "vE2y"),
            waypoints=(Waypoint(time=60.0, positions=((1.2, 1.8), (1.5, -0.3)),
                                velocities=((-0.008, 0.0), (0.008, 0.0))),),
        ),
    ),
)
