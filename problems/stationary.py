"""Paper III-B: capture of a stationary object (Table II), T = 120 s."""

from rlocp import PAPER_START_PHI, Problem, Target, paper_robot
from rlocp.planners import TaskLevelSettings

problem = Problem(
    name="stationary",
    robot=paper_robot(),
    target=Target(center=(2.0, 1.0), radius=0.5, spin=0.0, grapple_points=((2.0, 1.5), (2.0, 0.5))),
    phi0=tuple(PAPER_START_PHI),
    T=120.0,
    independent=("vE1x", "vE1y", "vE2x", "vE2y", "wE2"),
    # III-B: (10)–(12) with the five independent velocities above, ωE1 dependent; zero start and end
    # velocities, φE2 back at its start angle (Table II).
    methods=(TaskLevelSettings(),),
)
