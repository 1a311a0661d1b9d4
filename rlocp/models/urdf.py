"""Load a user's arm URDF twice and mount the two copies on a box-shaped free-floating base."""

from __future__ import annotations

import contextlib
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError
from rlocp.models.robot import BASE_FRAME, Arm, Robot


def load_urdf_model(path: str | Path) -> pin.Model:
    """Parse a URDF file into a fixed-base Pinocchio model.

    Parameters
    ----------
    path : str or Path
        URDF file.

    Returns
    -------
    pinocchio.Model

    Raises
    ------
    InputError
        If the file is missing or Pinocchio cannot parse it.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"URDF file not found: {p}")
    try:
        ET.parse(p)
    except ET.ParseError as exc:
        raise InputError(f"cannot parse URDF {p}: not well-formed XML ({exc})") from None
    try:
        with _silenced_stderr():  # urdfdom prints its own diagnostics on fd 2
            return pin.buildModelFromUrdf(str(p))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError with multi-line text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"cannot parse URDF {p}: {first}") from None


@contextlib.contextmanager
def _silenced_stderr():
    """Send C-level writes to fd 2 into a temporary file for the duration of the block."""
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def _box_inertia(mass: float, size: Sequence[float]) -> pin.Inertia:
    a, b, c = size
    return pin.Inertia(mass, np.zeros(3), np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12.0)


def dual_arm_from_urdf(urdf: str | Path, ee_frame: str, mounts: Sequence[pin.SE3] | None = None,
                       base_size: Sequence[float] = (1.0, 1.0, 1.0), base_mass: float = 500.0,
                       root: str = "free-flyer", link_radius: float = 0.05,
                       name: str | None = None) -> Robot:
    """Build a dual-arm robot from one arm URDF mounted twice on a box base.

    Parameters
    ----------
    urdf : str or Path
        URDF of one arm (its root link is fixed to the mount).
    ee_frame : str
        Name of the end-effector frame in the URDF (e.g. ``"tool0"``).
    mounts : sequence of pinocchio.SE3, optional
        Pose of each arm's URDF root in the base frame; default on the ±y faces of the box,
        arms pointing outwards.
    base_size : sequence of float, shape (3,)
        Box edge lengths in m.
    base_mass : float
        Box mass in kg.
    root : {"free-flyer", "planar"}
        Root joint: a free flyer (spatial system) or a planar joint (motion in the x–y plane).
    link_radius : float
        Capsule radius of the links for collision checks, m.
    name : str, optional
        Label of the robot.

    Returns
    -------
    Robot
        Frames and joints of arm ``k`` are prefixed ``armk_``.
    """
    if root not in ("free-flyer", "planar"):
        raise InputError(f"root must be 'free-flyer' or 'planar', not {root!r}")
    arm_model = load_urdf_model(urdf)
    if not arm_model.existFrame(ee_frame):
        raise InputError(f"frame '{ee_frame}' is not in {urdf} (frames: "
                         + ", ".join(f.name for f in arm_model.frames) + ")")
    if mounts is None:
        half = base_size[1] / 2
        mounts = (pin.SE3(pin.utils.rotate("x", -np.pi / 2), np.array([0.0, half, 0.0])),
                  pin.SE3(pin.utils.rotate("x", np.pi / 2), np.array([0.0, -half, 0.0])))
    model = pin.Model()
    model.name = name or f"dual {Path(urdf).stem}"
    joint = pin.JointModelFreeFlyer() if root == "free-flyer" else pin.JointModelPlanar()
    rid = model.addJoint(0, joint, pin.SE3.Identity(), "base")
    model.appendBodyToJoint(rid, _box_inertia(base_mass, base_size), pin.SE3.Identity())
    base_fid = model.addFrame(pin.Frame(BASE_FRAME, rid, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    arms = []
    for k, mount in enumerate(mounts, start=1):
        prefix = f"arm{k}_"
        copy = arm_model.copy()
        for j in range(1, copy.njoints):
            copy.names[j] = prefix + copy.names[j]
        for f in range(len(copy.frames)):
            if copy.frames[f].name != "universe":
                copy.frames[f].name = prefix + copy.frames[f].name
        model = pin.appendModel(model, copy, base_fid, mount)
        joints = tuple(prefix + arm_model.names[j] for j in range(1, arm_model.njoints)
                       if arm_model.joints[j].nv == 1)
        arms.append(Arm(name=f"arm{k}", joint_names=joints, ee_frame=prefix + ee_frame,
                        link_frames=(*joints, prefix + ee_frame), link_radius=link_radius))
    return Robot(model=model, arms=tuple(arms), planar=(root == "planar"), name=model.name)
