"""Two Franka Panda arms (example-robot-data; 7 joints each) on a free-flying base capture a sphere
spinning about a tilted axis: a robot that rlocp does not ship, for bench/bench_between_nodes.py.

Built as problems/ur5_pair.py is (its mounts and spin), with the sphere 0.3 m farther out (the
Panda's hand is long: from 1.1 m the pre-grasp was out of reach). The start pose is a pre-grasp
found by damped least squares (each ``panda_hand_tcp`` 0.3 m out along the grapple normal, its
z axis pointing at the grapple point).
"""

import numpy as np
import pinocchio as pin

from rlocp import Problem, Target, dual_arm_from_urdf
from rlocp.models.urdf import example_robot_urdf
from rlocp.ocp import OcpReducedSettings, OcpSettings

_MOUNTS = tuple(pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([0.5, y, 0.0])) for y in (0.4, -0.4))
_SPIN_AXIS = np.array([0.3, 0.4, 0.866]) / np.linalg.norm([0.3, 0.4, 0.866])

problem = Problem(
    name="panda_pair",
    robot=dual_arm_from_urdf(example_robot_urdf("panda_description/urdf/panda.urdf"), "panda_hand_tcp",
                             mounts=_MOUNTS, name="dual Panda"),
    target=Target(center=(1.4, 0.0, 0.25), radius=0.2, spin=tuple(0.02 * _SPIN_AXIS),
                  grapple_points=((1.4, 0.2, 0.25), (1.4, -0.2, 0.25)), points_at="capture"),
    phi0=(-0.784, -1.5213, 0.0871, -1.5075, -0.7898, 1.4994, -0.3056,
          0.5606, -1.4757, -0.2719, -1.4833, 1.018, 1.3445, 1.775),
    T=60.0,
    methods=(OcpReducedSettings(N=25, substeps=4), OcpSettings(N=25, substeps=4)),
)
