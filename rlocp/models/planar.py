"""The paper's planar dual-arm system (Table I and ../shared/model-notes.md) built in code."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rlocp.models.robot import BASE_FRAME, Arm, Robot
from rlocp.models.target import Target

#: Table I and model-notes: base 500 kg, 1 m × 1 m, Izz 83.61 kg·m².
BASE_MASS = 500.0
BASE_IZZ = 83.61
#: Table I: the base is a 1 m × 1 m square; its depth along z is not given (1 m here, which only
#: matters out of the plane, where nothing of the planar system is).
BASE_SIZE = (1.0, 1.0, 1.0)
#: Each link: 1 m, 10 kg, CoM at mid-link, Izz 1.05 (Ixx 0.01, Iyy 1.05 from the simulator input).
LINK_LENGTH = 1.0
LINK_MASS = 10.0
LINK_INERTIA = (0.01, 1.05, 1.05)
#: Shoulders at ±0.5 m along the base x axis (world +y at zero base angle).
SHOULDER_OFFSET = 0.5
#: model-notes: joint angles that reproduce Table II, rad.
PAPER_START_PHI = np.array([0.873604, -1.476038, -2.015562, 2.423100, 1.750347, 1.586141])


def paper_robot(link_lengths=(1.0, 1.0, 1.0), link_mass: float = LINK_MASS,
                base_mass: float = BASE_MASS, base_izz: float = BASE_IZZ) -> Robot:
    """Build the paper's planar 6-DOF dual-arm robot on a free-floating base.

    The base is a Pinocchio planar joint whose frame is rotated +90° from the world, so the base
    x axis is world +y. Arm 1's shoulder is at +0.5 m on base x (world (0, 0.5)), arm 2's at −0.5.
    φ1 and φ4 are measured from the base x axis, the others from the previous link.

    Parameters
    ----------
    link_lengths : sequence of float, shape (3,)
        Link lengths of each arm in m.
    link_mass : float
        Mass of every link in kg.
    base_mass, base_izz : float
        Base mass in kg and its inertia about z at its CoM in kg·m².

    Returns
    -------
    Robot
        Planar robot, nq = 10 (x, y, cos θ, sin θ, φ1..φ6), nv = 9.
    """
    model = pin.Model()
    model.name = "paper_dual_arm"
    root_placement = pin.SE3(pin.utils.rotate("z", np.pi / 2), np.zeros(3))
    root = model.addJoint(0, pin.JointModelPlanar(), root_placement, "base")
    model.appendBodyToJoint(root, pin.Inertia(base_mass, np.zeros(3),
                                              np.diag([base_izz / 2, base_izz / 2, base_izz])),
                            pin.SE3.Identity())
    model.addFrame(pin.Frame(BASE_FRAME, root, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    arms = []
    for k, sign in ((1, 1.0), (2, -1.0)):
        parent, placement, names, links = root, pin.SE3(np.eye(3), np.array([sign * SHOULDER_OFFSET, 0, 0])), [], []
        for j, length in enumerate(link_lengths, start=1):
            name = f"arm{k}_joint{j}"
            jid = model.addJoint(parent, pin.JointModelRZ(), placement, name)
            lc = np.array([length / 2, 0.0, 0.0])
            model.appendBodyToJoint(jid, pin.Inertia(link_mass, lc, np.diag(LINK_INERTIA)), pin.SE3.Identity())
            model.addFrame(pin.Frame(name, jid, pin.SE3.Identity(), pin.FrameType.JOINT))
            names.append(name)
            links.append(name)  # the joint frame sits at the joint origin
            parent, placement = jid, pin.SE3(np.eye(3), np.array([length, 0.0, 0.0]))
        ee = f"ee{k}"
        model.addFrame(pin.Frame(ee, parent, placement, pin.FrameType.OP_FRAME))
        arms.append(Arm(name=f"arm{k}", joint_names=tuple(names), ee_frame=ee, link_frames=(*links, ee)))
    return Robot(model=model, arms=tuple(arms), planar=True, name="paper planar dual-arm",
                 base_half_extents=tuple(s / 2 for s in BASE_SIZE))


def paper_target(spin: float = 0.02, points_at: str = "capture") -> Target:
    """The paper's object: centre (2, 1) m, 1 m diameter, grapple points (2, 1.5) and (2, 0.5) m.

    Parameters
    ----------
    spin : float
        Rate about z in rad/s (the paper: 0 in III-B, 0.02 from III-C on).
    points_at : {"capture", "start"}
        Epoch of the grapple points (the paper's are at the capture time T).
    """
    return Target(center=(2.0, 1.0), radius=0.5, spin=spin, grapple_points=((2.0, 1.5), (2.0, 0.5)),
                  points_at=points_at)
