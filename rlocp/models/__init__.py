"""Robots and targets: the paper's planar model, URDF dual arms, the tumbling target."""

from rlocp.models.planar import PAPER_START_PHI, paper_robot, paper_target
from rlocp.models.robot import BASE_FRAME, Arm, Robot
from rlocp.models.shapes import Box, Cylinder, Shape, Sphere
from rlocp.models.target import MovingTarget, Target
from rlocp.models.tumbling import TumblingTarget
from rlocp.models.urdf import dual_arm_from_urdf, load_urdf_model

__all__ = ["Arm", "Robot", "BASE_FRAME", "MovingTarget", "Target", "TumblingTarget", "Shape", "Sphere", "Box", "Cylinder",
           "paper_robot", "paper_target", "PAPER_START_PHI", "dual_arm_from_urdf", "load_urdf_model"]
