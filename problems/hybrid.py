"""Paper IV-C: strategy C, hybrid task-level / joint-level stages (Table III), spinning object.

- Stage 1 (0–40 s), task level (15): to (1.4, 1.4) m and (1.5, 0.0) m, arriving with the IV-B
  intermediate velocities (−0.008, 0) and (+0.008, 0) m/s. With zero end velocities instead, the
  t = 40 s joint angles miss Table III by about 0.12 rad (model-notes.md).
- Stage 2 (40–80 s), joint level (17): φ2 from −0.5331 to +0.5331 rad, φ3…φ6 held, φ1 dependent,
  on the at-rest profile of Table III, ending at rest. It starts with stage 1's end rates and blends
  them out over its first 20 s (``blend_window``), so the planned rates do not jump at 40 s and from
  60 s on the joints are on the at-rest profile again: Table III is kept (3.7e-4 m at 80 s), and
  the simulated max |ω_base| drops from 4.7e-4 to 1.3e-4 rad/s under the PD law alone.
- Stage 3 (80–120 s), task level (15): to the grapple points with their velocities.

The simulation adds the plan's inverse-dynamics feedforward to the paper's PD law (13) (same gains):
what was left of |ω_base| was the PD law's tracking lag after 80 s, and with the feedforward the
simulated max |ω_base| is O(1e-7), below the paper's O(1e-5), with Table III unchanged (the plan is
the same; docs/paper-comparison.md).
"""

from rlocp import PAPER_START_PHI, Problem, paper_robot, paper_target
from rlocp.planners import JointStage, StrategyCSettings, TaskStage
from rlocp.simulation import SimulationSettings

problem = Problem(
    name="hybrid",
    robot=paper_robot(),
    target=paper_target(spin=0.02),
    phi0=tuple(PAPER_START_PHI),
    T=120.0,
    independent=("vE1x", "vE1y", "vE2x", "vE2y"),
    simulation=SimulationSettings(plan_feedforward="inverse-dynamics", feedforward="linear"),
    methods=(
        StrategyCSettings(stages=(
            TaskStage(end_time=40.0, end_positions=((1.4, 1.4), (1.5, 0.0)),
                      end_velocities=((-0.008, 0.0), (0.008, 0.0))),
            JointStage(end_time=80.0, dependent=("phi1",), targets=(("phi2", 0.5331),), blend_window=20.0),
            TaskStage(end_time=120.0),
        )),
    ),
)
