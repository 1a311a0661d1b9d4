"""Two 7-joint xArm7 arms (example-robot-data; redundant) on a 500 kg free-flying base capture a
sphere spinning about a tilted axis. docs/spatial-problems.md explains every choice below.

Each arm's tool is a 0.2 m TCP offset along ``link_eef``'s z axis (the xArm7's flange sits at
its last joint's origin). The mounts, the sphere and its spin are those of problems/ur5_pair.py;
the start pose is a pre-grasp with each tool about 0.3 m out along the grapple normal, on the
same branch of every singularity measure as the capture pose (S = 0.050, GJM indices 0.037, 0.072).

The PD law's damping is kd = 0.2 N·m·s/rad, not the paper's 16: the xArm7's wrist roll (joint 7)
carries 1.4e-4 kg·m², so kd = 16 made a closed-loop pole of 1.2e5 1/s, the explicit simulator
needed 35,000 steps per simulated second and ran out of its 2e6-step budget at t ≈ 57 s. With
kd = 0.2 that joint is about critically damped (kd ≈ 2·sqrt(kp·I)) at the paper's kp = 49.
"""

import numpy as np
import pinocchio as pin

from rlocp import Problem, Target, dual_arm_from_urdf
from rlocp.models.urdf import example_robot_urdf
from rlocp.ocp import OcpReducedSettings, OcpSettings
from rlocp.planners import StrategyASettings, StrategyBSettings, StrategyCSettings, TaskLevelSettings
from rlocp.simulation import SimulationSettings


_MOUNTS = tuple(pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([0.5, y, 0.0])) for y in (0.4, -0.4))
_SPIN_AXIS = np.array([0.3, 0.4, 0.866]) / np.linalg.norm([0.3, 0.4, 0.866])

problem = Problem(
    name="xarm7_pair",
    robot=dual_arm_from_urdf(example_robot_urdf("xarm_description/urdf/xarm7.urdf"), "link_eef", mounts=_MOUNTS,
                             tcp_offset=(0.0, 0.0, 0.2), name="dual xArm7"),
    target=Target(center=(1.1, 0.0, 0.25), radius=0.2, spin=tuple(0.02 * _SPIN_AXIS),
                  grapple_points=((1.1, 0.2, 0.25), (1.1, -0.2, 0.25)), points_at="capture"),
    phi0=(1.7852, 1.2946, 2.4677, 2.0627, 3.1416, -1.69, 0.0, 1.1873, -1.906, 0.1651, 1.494, 0.4395, 1.7431, 0.0),
    T=60.0,
    # the heuristics at their defaults (no intermediate points or stages: B and C follow A's path), so
    # that `rlocp solve` compares them with the OCPs; docs/spatial-problems.md has their results
    methods=(TaskLevelSettings(), StrategyASettings(), StrategyBSettings(), StrategyCSettings(),
             OcpReducedSettings(N=25, substeps=4), OcpSettings(N=25, substeps=4)),
    simulation=SimulationSettings(kd=0.2),
)
