"""After the grasp: the robot and the captured target as one closed chain (docs/detumble.md).

- :mod:`~rlocp.postcapture.settings`: the payload's mass properties, the grasps, the wheels, the
  simulator's settings;
- :mod:`~rlocp.postcapture.closed_chain`: the combined Pinocchio model and its constrained dynamics;
- :mod:`~rlocp.postcapture.simulator`: the grasp impact, the forward simulation and the brakes.
"""

from rlocp.postcapture.closed_chain import ClosedChain
from rlocp.postcapture.settings import GraspSettings, Payload, PostCaptureSettings, WheelSettings
from rlocp.postcapture.simulator import (GraspState, PostCaptureResult, brake_state, grasp_from_simulation,
                                         grasp_state, simulate_post_capture)

__all__ = ["ClosedChain", "GraspSettings", "Payload", "PostCaptureSettings", "WheelSettings", "GraspState",
           "PostCaptureResult", "brake_state", "grasp_from_simulation", "grasp_state", "simulate_post_capture"]
