"""A faster spin than the paper's: the object spins at 0.04 rad/s, grapple points (Table II) at T = 120 s.

Otherwise as problems/spinning.py (III-C / IV-A). The grapple points move at ∓0.02 m/s in x at T.
The task-level planner meets the H̃bh^d singularity sooner than at 0.02 rad/s; the OCPs either
succeed or report Ipopt's reason.

``ocp`` uses 6 pieces per interval here, (3b) every 0.4 s: at its default 4 (every 0.6 s) the
simulated max |ω_base| was 1.05e-5 rad/s against the 1e-5 aimed at, with 6 it was 4.9e-6
(docs/notes/ocp-measurements.md, "Open after issue 9"). The spin is twice the paper's, and the arms move faster.
"""

from rlocp import PAPER_START_PHI, Problem, paper_robot, paper_target
from rlocp.ocp import OcpSettings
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
        OcpSettings(substeps=6),
    ),
)
