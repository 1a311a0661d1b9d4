"""Two UR5 arms (example-robot-data) on a 500 kg free-flying base capture a tumbling box-shaped
satellite bus. docs/targets.md explains the model; the robot is that of problems/ur5_pair.py.

The bus is a box of half extents (0.25, 0.2, 0.12) m with principal moments 100 : 140 : 190 kg·m²
about its body x, y, z axes (a small satellite bus: 1 : 1.4 : 1.9). Its state is given at the
capture time T = 60 s (an estimate propagated to the capture, ``state_at="capture"``): centre
1.1 m ahead of the base and 0.25 m up, body axes along the world axes, and an angular velocity
of 0.03 rad/s (1.7 deg/s) off the principal axes, so it nutates. The grapple points are the
centres of its ±y faces, (1.1, ±0.2, 0.25) m at T as in ur5_pair, and the start pose is
ur5_pair's pre-grasp. Measured (docs/targets.md): strategy A captures; task-level meets a
singularity at t = 34.6 s, as on ur5_pair; ocp-reduced captures.
"""

import numpy as np
import pinocchio as pin

from rlocp import Problem, dual_arm_from_urdf
from rlocp.models import Box, TumblingTarget
from rlocp.models.urdf import example_robot_urdf
from rlocp.ocp import OcpReducedSettings, OcpSettings
from rlocp.planners import StrategyASettings, TaskLevelSettings

_MOUNTS = tuple(pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([0.5, y, 0.0])) for y in (0.4, -0.4))
_HALF = (0.25, 0.2, 0.12)
_OMEGA = 0.03 * np.array([0.5, 0.3, 0.81]) / np.linalg.norm([0.5, 0.3, 0.81])  # body axes at T, rad/s

problem = Problem(
    name="tumbling",
    robot=dual_arm_from_urdf(example_robot_urdf("ur_description/urdf/ur5_robot.urdf"), "tool0", mounts=_MOUNTS,
                             tcp_offset=(0.0, 0.0, 0.15), name="dual UR5"),
    target=TumblingTarget(inertia=(100.0, 140.0, 190.0), attitude=(0.0, 0.0, 0.0, 1.0), omega=tuple(_OMEGA),
                          omega_frame="body", center=(1.1, 0.0, 0.25),
                          grapple_points=((0.0, _HALF[1], 0.0), (0.0, -_HALF[1], 0.0)),
                          normals=((0.0, 1.0, 0.0), (0.0, -1.0, 0.0)), shape=Box(_HALF), state_at="capture"),
    phi0=(1.9502, 4.8419, 0.9529, 0.4884, -1.1914, 0.0, 1.1914, -1.7003, -0.9529, 2.6532, 1.1914, 0.0),
    T=60.0,
    methods=(
        # the heuristics with their defaults (strategies B and C without waypoints or stages are A)
        TaskLevelSettings(),
        StrategyASettings(),
        OcpReducedSettings(N=25, substeps=4),
        OcpSettings(N=25, substeps=4),
    ),
)
