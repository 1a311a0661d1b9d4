"""A dual UR5 from example-robot-data as a spatial capture problem (docs/robots.md).

Run from the repository root: ``python docs/examples/urdf_robot.py``. It needs example-robot-data,
which ``pip install ".[test]"`` installs.
"""

import importlib.metadata

import numpy as np

from rlocp import Problem, Target, dual_arm_from_urdf
from rlocp.dynamics.numeric import NumericModel

share = importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots")
robot = dual_arm_from_urdf(share / "ur_description/urdf/ur5_robot.urdf", ee_frame="tool0",
                           base_size=(1.0, 1.0, 1.0), base_mass=500.0, link_radius=0.05)
problem = Problem(
    name="dual-ur5",
    robot=robot,
    target=Target(center=(1.0, 0.0, 0.0), radius=0.15, spin=(0.0, 0.0, 0.01),
                  grapple_points=((0.9, 0.1, 0.0), (0.9, -0.1, 0.0))),
    phi0=(0.3, -1.2, 1.8, -0.6, -1.57, 0.2, -0.3, -1.2, 1.8, -0.6, 1.57, -0.2),
    T=60.0,
)
problem.validate()
print("arm joints:", robot.arms[0].joint_names)
print("default partition, independent:", problem.independent)

# S (14) of two candidate partitions at the start pose
for dep in (("wE1x", "wE1y", "wE1z"), ("wE2x", "wE2y", "wE2z")):
    ind = tuple(n for n in robot.task_names if n not in dep)
    print(f"dependent {', '.join(dep)}: S = {float(NumericModel(robot, ind).terms(problem.q0)['S']):.4g}")

# closest approach of the robot to the target at t = 0
clearances = problem.start_clearances()
what = min(clearances, key=clearances.get)
print(f"smallest clearance at t = 0: {clearances[what]:.3f} m ({what})")

# the tool axis of tool0 in its own frame: z (the OCP's approach_axis for this robot)
import pinocchio as pin  # noqa: E402

m, d = robot.model, robot.model.createData()
pin.framesForwardKinematics(m, d, problem.q0)
E = d.oMf[m.getFrameId(robot.arms[0].ee_frame)]
W = d.oMf[m.getFrameId(robot.arms[0].link_frames[-2])]
axis = E.rotation.T @ (E.translation - W.translation)
print("tool axis in the EE frame:", np.round(axis / np.linalg.norm(axis), 6))
