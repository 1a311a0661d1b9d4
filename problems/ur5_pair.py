"""Two UR5 arms (example-robot-data) on a 500 kg free-flying base capture a sphere spinning about a
tilted axis. docs/spatial-problems.md explains every choice below.

The arms are mounted on the base's +x face, 0.8 m apart, pointing +x; the sphere (radius 0.2 m)
sits 1.1 m ahead and 0.25 m up, off both shoulder-pan axes, and spins at 0.02 rad/s about the
unit axis (0.3, 0.4, 0.866). The grapple points are on its ±y sides at T = 60 s. The start pose
is a pre-grasp: each tool (a 0.15 m TCP offset on ``tool0``, a gripper) out along the grapple
normal, pointing at it, on the same branch of every singularity measure as the capture pose
(S = 0.038, GJM indices 0.040).
"""

import numpy as np
import pinocchio as pin

from rlocp import Problem, Target, dual_arm_from_urdf
from rlocp.models.urdf import example_robot_urdf
from rlocp.ocp import OcpReducedSettings, OcpSettings
from rlocp.planners import StrategyASettings, StrategyBSettings, StrategyCSettings, TaskLevelSettings


_MOUNTS = tuple(pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([0.5, y, 0.0])) for y in (0.4, -0.4))
_SPIN_AXIS = np.array([0.3, 0.4, 0.866]) / np.linalg.norm([0.3, 0.4, 0.866])

problem = Problem(
    name="ur5_pair",
    robot=dual_arm_from_urdf(example_robot_urdf("ur_description/urdf/ur5_robot.urdf"), "tool0", mounts=_MOUNTS,
                             tcp_offset=(0.0, 0.0, 0.15), name="dual UR5"),
    target=Target(center=(1.1, 0.0, 0.25), radius=0.2, spin=tuple(0.02 * _SPIN_AXIS),
                  grapple_points=((1.1, 0.2, 0.25), (1.1, -0.2, 0.25)), points_at="capture"),
    phi0=(1.9502, 4.8419, 0.9529, 0.4884, -1.1914, 0.0, 1.1914, -1.7003, -0.9529, 2.6532, 1.1914, 0.0),
    T=60.0,
    # the heuristics at their defaults (no intermediate points or stages: B and C follow A's path), so
    # that `rlocp solve` compares them with the OCPs; docs/spatial-problems.md has their results
    methods=(TaskLevelSettings(), StrategyASettings(), StrategyBSettings(), StrategyCSettings(),
             OcpReducedSettings(N=25, substeps=4), OcpSettings(N=25, substeps=4)),
)
