"""Load a user's arm URDF "as it comes" and mount two copies on a box-shaped free-floating base.

The URDF is read with ElementTree first. Continuous joints are rewritten to revolute joints with
no position limit (Pinocchio would make them 2-coordinate joints), and the ``<mimic>`` elements
are collected. Pinocchio then parses the result. :mod:`rlocp.models.urdf_chain` cuts each arm
down to its chain to the end-effector, and :func:`dual_arm_from_urdf` mounts the copies.
docs/robots.md is the user's guide.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError
from rlocp.models.robot import BASE_FRAME, Arm, Robot
from rlocp.models.urdf_chain import Mimic, extract_arm

#: Position limit that Pinocchio itself uses for "unbounded" (the free flyer's translation).
_UNBOUNDED = float(np.finfo(float).max)


@dataclass(frozen=True)
class UrdfInfo:
    """What rlocp reads from the URDF XML besides Pinocchio's model.

    Attributes
    ----------
    continuous : tuple of str
        Continuous joints, rewritten to revolute joints with no position limit.
    mimic : dict of str to Mimic
        The mimic joints by name.
    fixed : tuple of str
        The fixed joints.
    """

    continuous: tuple[str, ...]
    mimic: dict
    fixed: tuple[str, ...]


def _read_xml(p: Path) -> ET.Element:
    if not p.is_file():
        raise InputError(f"URDF file not found: {p}")
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise InputError(f"cannot parse URDF {p}: not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise InputError(f"cannot parse URDF {p}: the root element is <{root.tag}>, not <robot>")
    return root


def _number(text: str | None, default: float, what: str, p: Path) -> float:
    if text is None:
        return default
    try:
        return float(text)
    except ValueError:
        raise InputError(f"cannot parse URDF {p}: {what} is {text!r}, not a number") from None


def _preprocess(root: ET.Element, p: Path) -> tuple[UrdfInfo, list[tuple[str, str]]]:
    """Rewrite continuous joints in place and collect mimic and fixed joints.

    Also returns the (joint, "effort" | "velocity") limits that the URDF leaves out on a
    continuous joint: urdfdom needs a number there, so they get 0 now and +inf after parsing.
    """
    continuous, mimic, fixed, unlimited = [], {}, [], []
    for joint in root.iter("joint"):
        name, kind = joint.get("name", ""), joint.get("type", "")
        if kind == "fixed":
            fixed.append(name)
        elif kind == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit")
            limit.attrib.pop("lower", None)
            limit.attrib.pop("upper", None)
            for attr in ("effort", "velocity"):
                if limit.get(attr) is None:
                    limit.set(attr, "0")
                    unlimited.append((name, attr))
            continuous.append(name)
        m = joint.find("mimic")
        if m is not None and kind != "fixed":
            mimic[name] = Mimic(joint=m.get("joint", ""),
                                multiplier=_number(m.get("multiplier"), 1.0, f"the mimic multiplier of '{name}'", p),
                                offset=_number(m.get("offset"), 0.0, f"the mimic offset of '{name}'", p))
    return UrdfInfo(continuous=tuple(continuous), mimic=mimic, fixed=tuple(fixed)), unlimited


def _parse(xml: str, p: Path) -> pin.Model:
    try:
        with _silenced_stderr():  # urdfdom prints its own diagnostics on fd 2
            return pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError with multi-line text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"cannot parse URDF {p}: {first}") from None


def read_urdf(path: str | Path) -> tuple[pin.Model, UrdfInfo]:
    """Parse a URDF file into a fixed-base Pinocchio model and the XML facts rlocp needs.

    Continuous joints become revolute joints (one coordinate, the angle in rad, not wrapped)
    whose position limits are ±``float max`` (Pinocchio's "unbounded"); their effort and velocity
    limits are kept, or are +inf when the URDF has none.

    Parameters
    ----------
    path : str or Path
        URDF file.

    Returns
    -------
    model : pinocchio.Model
    info : UrdfInfo

    Raises
    ------
    InputError
        If the file is missing or Pinocchio cannot parse it.
    """
    p = Path(path)
    root = _read_xml(p)
    info, unlimited = _preprocess(root, p)
    model = _parse(ET.tostring(root, encoding="unicode"), p)
    for name in info.continuous:
        iq = model.joints[model.getJointId(name)].idx_q
        model.lowerPositionLimit[iq] = -_UNBOUNDED
        model.upperPositionLimit[iq] = _UNBOUNDED
    for name, attr in unlimited:
        iv = model.joints[model.getJointId(name)].idx_v
        (model.effortLimit if attr == "effort" else model.velocityLimit)[iv] = np.inf
    return model, info


def load_urdf_model(path: str | Path) -> pin.Model:
    """Parse a URDF file into a fixed-base Pinocchio model (continuous joints made revolute).

    Parameters
    ----------
    path : str or Path
        URDF file.

    Returns
    -------
    pinocchio.Model
        See :func:`read_urdf`.

    Raises
    ------
    InputError
        If the file is missing or Pinocchio cannot parse it.
    """
    return read_urdf(path)[0]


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


def _positive(value, what: str, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{what} must be a {'non-negative' if allow_zero else 'positive'} finite number, got {v:g}")
    return v


def default_mounts(base_size: Sequence[float], planar: bool) -> tuple[pin.SE3, pin.SE3]:
    """The default arm mounts: the centres of the base's +y and −y faces, arms pointing outwards.

    Parameters
    ----------
    base_size : sequence of float, shape (3,)
        Box edge lengths in m.
    planar : bool
        Spatial (False): the URDF's z axis (the usual "up" of an arm's base) points along ±y.
        Planar (True): the URDF's z axis stays the world z axis, and the URDF's x axis points
        along ±y, so a planar arm drawn along x in its URDF extends outwards in the plane.

    Returns
    -------
    tuple of pinocchio.SE3
        Pose of arm 1's and arm 2's URDF root in the base frame.
    """
    half = float(base_size[1]) / 2
    if planar:
        return (pin.SE3(pin.utils.rotate("z", np.pi / 2), np.array([0.0, half, 0.0])),
                pin.SE3(pin.utils.rotate("z", -np.pi / 2), np.array([0.0, -half, 0.0])))
    return (pin.SE3(pin.utils.rotate("x", -np.pi / 2), np.array([0.0, half, 0.0])),
            pin.SE3(pin.utils.rotate("x", np.pi / 2), np.array([0.0, -half, 0.0])))


def check_planar_arms(model: pin.Model, arms: Sequence[Arm], tol: float = 1e-9) -> None:
    """Raise :class:`InputError` unless every arm joint moves in the world x–y plane.

    At the neutral configuration, each arm joint's motion in the world (its column of the WORLD
    joint Jacobian, ``[v; ω]``) must have its angular part along z and no linear z part; then it
    stays so at every configuration of a chain of such joints.

    Parameters
    ----------
    model : pinocchio.Model
        The dual model with its planar root joint.
    arms : sequence of Arm
    tol : float
        Tolerance on the out-of-plane components (rad/s and m/s per unit joint rate).
    """
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    for arm in arms:
        for jn in arm.joint_names:
            jid = model.getJointId(jn)
            col = pin.getJointJacobian(model, data, jid, pin.WORLD)[:, model.joints[jid].idx_v]
            v, w = col[:3], col[3:]
            if abs(w[0]) > tol or abs(w[1]) > tol or abs(v[2]) > tol:
                axis = (np.round(w / (np.linalg.norm(w) or 1.0), 3) + 0.0).tolist()
                raise InputError(f"root='planar' needs every arm joint to turn about the world z axis, but "
                                 f"{arm.name}'s joint '{jn.removeprefix(arm.name + '_')}' turns about {axis} in the world at the neutral "
                                 "configuration (check the URDF's axes and the mounts)")


def dual_arm_from_urdf(urdf: str | Path, ee_frame: str, mounts: Sequence[pin.SE3] | None = None,
                       base_size: Sequence[float] = (1.0, 1.0, 1.0), base_mass: float = 500.0,
                       root: str = "free-flyer", link_radius: float = 0.05, name: str | None = None, *,
                       arm_joints: Sequence[str] | None = None, locked: Mapping[str, float] | None = None,
                       tcp_offset=None, tip_length: float = 0.1) -> Robot:
    """Build a dual-arm robot from one arm URDF mounted twice on a box base.

    The URDF may hold more than the arm: every movable joint off the chain from the URDF root to
    ``ee_frame`` (gripper fingers, mimic joints, other branches) is locked, as in Pinocchio's
    reduced models. Continuous joints become revolute joints with no position limit (the angle
    is not wrapped). Frame names are made unique; see :mod:`rlocp.models.urdf_chain`.

    Parameters
    ----------
    urdf : str or Path
        URDF of one arm (its root link is fixed to the mount).
    ee_frame : str
        End-effector frame in the URDF (e.g. ``"tool0"``): a link, or a joint's name. When a link
        and a joint share the name, the link is meant.
    mounts : sequence of pinocchio.SE3, optional
        Pose of each arm's URDF root in the base frame, one per arm; default
        :func:`default_mounts`.
    base_size : sequence of float, shape (3,)
        Box edge lengths in m.
    base_mass : float
        Box mass in kg.
    root : {"free-flyer", "planar"}
        Root joint: a free flyer (spatial system) or a planar joint (motion in the world x–y plane;
        every arm joint must then turn about the world z axis).
    link_radius : float
        Capsule radius of the links for collision checks, m.
    name : str, optional
        Label of the robot.
    arm_joints : sequence of str, optional
        The arm joints (URDF names), all on the chain to ``ee_frame``; every other joint is locked.
        Default: every movable joint on the chain that ``locked`` does not name.
    locked : mapping of str to float, optional
        Value, rad (m for a prismatic joint), at which to lock a joint (URDF names). Naming a chain
        joint here takes it out of the arm. Unnamed locked joints: a mimic joint at
        ``multiplier · value of its joint + offset``, any other at 0 clamped into its limits.
    tcp_offset : pinocchio.SE3 or array_like, shape (3,), optional
        Tool centre point in ``ee_frame`` (an SE3, or a translation in m). Adds the operational
        frame ``armk_tcp``, which becomes the arm's end-effector and last link frame.
    tip_length : float
        Grasping length at the tip of each arm, m (:attr:`Arm.tip_length`).

    Returns
    -------
    Robot
        Frames and joints of arm ``k`` are prefixed ``armk_``; ``base_half_extents`` is half of
        ``base_size``.

    Raises
    ------
    InputError
        One line naming the bad argument, frame or joint.
    """
    if root not in ("free-flyer", "planar"):
        raise InputError(f"root must be 'free-flyer' or 'planar', not {root!r}")
    try:
        size = tuple(float(s) for s in base_size)
    except (TypeError, ValueError):
        raise InputError(f"base_size must be 3 edge lengths in m, got {base_size!r}") from None
    if len(size) != 3:
        raise InputError(f"base_size must be 3 edge lengths in m, got {len(size)}")
    for s in size:
        _positive(s, "each base_size entry")
    base_mass = _positive(base_mass, "base_mass")
    link_radius = _positive(link_radius, "link_radius", allow_zero=True)
    tip_length = _positive(tip_length, "tip_length", allow_zero=True)
    planar = root == "planar"
    mounts = default_mounts(size, planar) if mounts is None else tuple(mounts)
    if not mounts or not all(isinstance(m, pin.SE3) for m in mounts):
        raise InputError("mounts must be a non-empty sequence of pinocchio.SE3, one per arm")
    source = str(urdf)
    urdf_model, info = read_urdf(urdf)
    arm_model = extract_arm(urdf_model, ee_frame, arm_joints=arm_joints, locked=locked, mimic=info.mimic,
                            fixed_joints=info.fixed, tcp_offset=tcp_offset, source=source)

    label = name or f"dual {Path(urdf).stem}"
    model = pin.Model()
    joint = pin.JointModelPlanar() if planar else pin.JointModelFreeFlyer()
    rid = model.addJoint(0, joint, pin.SE3.Identity(), "base")
    model.appendBodyToJoint(rid, _box_inertia(base_mass, size), pin.SE3.Identity())
    base_fid = model.addFrame(pin.Frame(BASE_FRAME, rid, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    arms = []
    for k, mount in enumerate(mounts, start=1):
        prefix = f"arm{k}_"
        copy = arm_model.model.copy()
        for j in range(1, copy.njoints):
            copy.names[j] = prefix + copy.names[j]
        for f in range(len(copy.frames)):
            if copy.frames[f].name != "universe":
                copy.frames[f].name = prefix + copy.frames[f].name
        model = pin.appendModel(model, copy, base_fid, mount)
        arms.append(Arm(name=f"arm{k}", joint_names=tuple(prefix + n for n in arm_model.joint_names),
                        ee_frame=prefix + arm_model.ee_frame,
                        link_frames=tuple(prefix + n for n in arm_model.link_frames),
                        link_radius=link_radius, tip_length=tip_length,
                        locked_joints=tuple((prefix + n, v) for n, v in arm_model.locked)))
    model.name = label  # appendModel returns a model without the name
    if planar:
        check_planar_arms(model, arms)
    return Robot(model=model, arms=tuple(arms), planar=planar, name=label,
                 base_half_extents=tuple(s / 2 for s in size), urdf=str(Path(urdf).resolve()))


def example_robot_urdf(relative: str) -> Path:
    """Path of a URDF that example-robot-data ships (a runtime dependency of rlocp).

    Parameters
    ----------
    relative : str
        Path below its ``robots/`` folder, e.g. ``"ur_description/urdf/ur5_robot.urdf"``.

    Raises
    ------
    InputError
        If example-robot-data is not installed or has no such file.
    """
    from importlib.metadata import PackageNotFoundError, distribution  # noqa: PLC0415
    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        raise InputError("example-robot-data is not installed: pip install example-robot-data") from None
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/" + relative))
    if not path.is_file():
        raise InputError(f"example-robot-data has no {relative}")
    return path
