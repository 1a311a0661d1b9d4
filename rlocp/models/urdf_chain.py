"""One arm out of a URDF model: the chain to the end-effector, the locked joints, unique frame names.

A URDF "as it comes" holds more than the serial chain that rlocp plans for: gripper fingers,
mimic joints, sensors, links and joints that share a name. :func:`extract_arm` turns the
fixed-base Pinocchio model of such a URDF into the model of one arm:

1. the end-effector frame is resolved by name *and* type (operational frame, then body, then
   fixed joint, then joint);
2. the arm joints are the movable joints on the kinematic chain from the URDF root to that frame
   (or the subset the user names);
3. every other movable joint is locked at a reference value with
   ``pinocchio.buildReducedModel`` (it becomes a ``FIXED_JOINT`` frame);
4. an optional tool-centre-point offset adds an operational frame ``tcp``;
5. every frame name is made unique, so that ``Model.getFrameId(name)`` (numeric Pinocchio and the
   C++ bridge) always finds exactly one frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError

#: Frame types in the order in which a user's frame name is resolved.
FRAME_PRIORITY = (pin.FrameType.OP_FRAME, pin.FrameType.BODY, pin.FrameType.FIXED_JOINT,
                  pin.FrameType.JOINT, pin.FrameType.SENSOR)
#: Suffix given to a frame whose name is taken by a frame of higher priority.
_RENAME_SUFFIX = {pin.FrameType.JOINT: "_joint", pin.FrameType.FIXED_JOINT: "_joint",
                  pin.FrameType.BODY: "_link", pin.FrameType.OP_FRAME: "_frame",
                  pin.FrameType.SENSOR: "_sensor"}
#: Short names of the Pinocchio joint models an arm joint may be (1-DOF revolute).
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
#: Name of the tool-centre-point frame (before the arm prefix).
TCP_FRAME = "tcp"


@dataclass(frozen=True)
class Mimic:
    """A URDF ``<mimic>`` element: ``q = multiplier · q_joint + offset``."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class ArmModel:
    """One arm, reduced to its chain (the result of :func:`extract_arm`).

    Attributes
    ----------
    model : pinocchio.Model
        Fixed-base model whose joints are exactly the arm joints, in chain order.
    joint_names : tuple of str
        The arm joints from shoulder to wrist.
    ee_frame : str
        The end-effector frame (the TCP frame when an offset was given).
    link_frames : tuple of str
        Joint-origin frames of every joint on the chain (arm joints and locked ones), then the
        end-effector frame.
    locked : tuple of (str, float)
        Each locked 1-DOF joint and the value it is locked at (rad, or m for a prismatic joint).
    """

    model: pin.Model
    joint_names: tuple[str, ...]
    ee_frame: str
    link_frames: tuple[str, ...]
    locked: tuple[tuple[str, float], ...]


def resolve_frame(model: pin.Model, name: str, source: str = "the URDF") -> int:
    """Index of the frame called ``name``, preferring the types of :data:`FRAME_PRIORITY`.

    Parameters
    ----------
    model : pinocchio.Model
    name : str
        Frame name as the user wrote it.
    source : str
        How the message names the model.

    Returns
    -------
    int
        Frame index.

    Raises
    ------
    InputError
        If no frame has that name.
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        names = ", ".join(dict.fromkeys(f.name for f in model.frames if f.name != "universe"))
        raise InputError(f"frame '{name}' is not in {source} (frames: {names})")
    return min(matches, key=lambda i: FRAME_PRIORITY.index(model.frames[i].type))


def chain_to(model: pin.Model, frame_id: int) -> list[int]:
    """Joint indices on the kinematic chain from the root to a frame, root first (no universe)."""
    out, j = [], model.frames[frame_id].parentJoint
    while j > 0:
        out.append(j)
        j = model.parents[j]
    return out[::-1]


def _locked_value(model: pin.Model, jid: int, locked: Mapping[str, float], mimic: Mapping[str, Mimic],
                  seen: tuple[str, ...] = ()) -> float:
    """Reference value of a 1-DOF joint to lock: the user's, its mimic formula, or 0 clamped."""
    name = model.names[jid]
    if name in locked:
        return float(locked[name])
    if name in mimic and name not in seen and model.existJointName(mimic[name].joint):
        mm = mimic[name]
        parent = _locked_value(model, model.getJointId(mm.joint), locked, mimic, (*seen, name))
        return mm.multiplier * parent + mm.offset
    iq = model.joints[jid].idx_q
    return float(np.clip(0.0, model.lowerPositionLimit[iq], model.upperPositionLimit[iq]))


def _check_locked(model: pin.Model, locked: Mapping[str, float], fixed: Sequence[str], source: str) -> None:
    """One-line errors for ``locked`` entries that name no movable joint or an impossible value."""
    for name, value in locked.items():
        if name in fixed:
            raise InputError(f"locked joint '{name}' is a fixed joint in {source}; only movable joints can be locked")
        if not model.existJointName(name) or name == "universe":
            raise InputError(f"locked joint '{name}' is not a joint of {source}")
        j = model.joints[model.getJointId(name)]
        if j.nq != 1:
            raise InputError(f"locked joint '{name}' has {j.nq} configuration entries; only 1-DOF joints take "
                             "a locked value (the others are locked at their neutral configuration)")
        try:
            val = float(value)
        except (TypeError, ValueError):
            raise InputError(f"locked value of joint '{name}' must be a number, got {value!r}") from None
        lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
        if not np.isfinite(val) or not lo - 1e-9 <= val <= hi + 1e-9:
            raise InputError(f"locked value {val:g} of joint '{name}' is outside its limits [{lo:g}, {hi:g}]")


def _select_arm_joints(model: pin.Model, chain: list[int], ee_name: str, arm_joints: Sequence[str] | None,
                       locked: Mapping[str, float], mimic: Mapping[str, Mimic], fixed: Sequence[str],
                       source: str) -> list[int]:
    """Joint indices of the arm joints, in chain order (see :func:`extract_arm`)."""
    movable = [j for j in chain if model.joints[j].nv > 0]
    on_chain = [model.names[j] for j in movable]
    if arm_joints is None:
        chosen = [j for j in movable if model.names[j] not in locked]
    else:
        if isinstance(arm_joints, str):
            raise InputError("arm_joints must be a sequence of joint names, not one string")
        names = list(arm_joints)
        for n in names:
            if n in locked:
                raise InputError(f"joint '{n}' is both in arm_joints and in locked")
            if n not in on_chain:
                where = ("a fixed joint" if n in fixed else
                         "not on the chain" if model.existJointName(n) and n != "universe" else "not a joint")
                raise InputError(f"arm joint '{n}' is {where} from the root of {source} to '{ee_name}' "
                                 f"(chain: {', '.join(on_chain) or 'none'})")
        if len(set(names)) != len(names):
            raise InputError("arm_joints contains a duplicate")
        chosen = [j for j in movable if model.names[j] in names]
    for j in chosen:
        name, kind = model.names[j], model.joints[j].shortname()
        if name in mimic:
            raise InputError(f"joint '{name}' on the chain to '{ee_name}' mimics '{mimic[name].joint}'; "
                             "an arm joint cannot be a mimic joint (lock it, or choose another ee_frame)")
        if kind not in _REVOLUTE:
            raise InputError(f"joint '{name}' on the chain to '{ee_name}' is a {kind[len('JointModel'):]} joint; "
                             "arm joints must be revolute (lock it with locked= or leave it out of arm_joints)")
    if not chosen:
        raise InputError(f"no arm joint on the chain from the root of {source} to '{ee_name}'")
    return chosen


def make_frame_names_unique(model: pin.Model) -> None:
    """Rename frames in place so that no two share a name.

    Of the frames that share a name, the one of highest :data:`FRAME_PRIORITY` keeps it; each other
    gets a type suffix (``_joint`` for joint frames, ``_link`` for bodies, ...) and, if that is
    taken too, a number.
    """
    names = [f.name for f in model.frames]
    taken = set(names)
    for name in dict.fromkeys(names):
        ids = [i for i, n in enumerate(names) if n == name]
        if len(ids) < 2:
            continue
        ids.sort(key=lambda i: FRAME_PRIORITY.index(model.frames[i].type))
        for i in ids[1:]:
            new, k = name + _RENAME_SUFFIX[model.frames[i].type], 2
            while new in taken:
                new, k = f"{name}{_RENAME_SUFFIX[model.frames[i].type]}{k}", k + 1
            model.frames[i].name = new
            taken.add(new)


def as_se3(offset, what: str = "tcp_offset") -> pin.SE3:
    """A ``pinocchio.SE3`` from an SE3 or a 3-vector (a pure translation in m)."""
    if isinstance(offset, pin.SE3):
        return pin.SE3(offset)
    try:
        p = np.asarray(offset, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a pinocchio.SE3 or 3 numbers in m, got {type(offset).__name__}") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"{what} must be a pinocchio.SE3 or 3 finite numbers in m, got shape {p.shape}")
    return pin.SE3(np.eye(3), p)


def extract_arm(model: pin.Model, ee_frame: str, *, arm_joints: Sequence[str] | None = None,
                locked: Mapping[str, float] | None = None, mimic: Mapping[str, Mimic] | None = None,
                fixed_joints: Sequence[str] = (), tcp_offset=None, source: str = "the URDF") -> ArmModel:
    """Reduce a fixed-base URDF model to the serial arm that ends at ``ee_frame``.

    Parameters
    ----------
    model : pinocchio.Model
        Fixed-base model of the URDF (continuous joints already made revolute); not modified.
    ee_frame : str
        End-effector frame; a link, an operational frame or a joint of the URDF. When several
        frames have that name, an operational frame wins over a link, a link over a joint.
    arm_joints : sequence of str, optional
        The arm joints; each must be on the chain from the URDF root to ``ee_frame``. Default:
        every movable joint on that chain that ``locked`` does not name.
    locked : mapping of str to float, optional
        Values (rad, m for a prismatic joint) at which to lock joints. Every movable joint that is
        not an arm joint is locked; a joint not named here is locked by its mimic formula
        ``multiplier · value of the mimicked joint + offset``, else at 0 clamped into its limits
        (multi-DOF joints at their neutral configuration).
    mimic : mapping of str to Mimic, optional
        The URDF's mimic joints by name.
    fixed_joints : sequence of str
        Names of the URDF's fixed joints (for the messages).
    tcp_offset : pinocchio.SE3 or array_like, shape (3,), optional
        Pose (or translation in m) of the tool centre point in ``ee_frame``; adds an operational
        frame :data:`TCP_FRAME` that becomes the end-effector.
    source : str
        How messages name the URDF.

    Returns
    -------
    ArmModel

    Raises
    ------
    InputError
        One line naming the frame or joint that does not fit.
    """
    locked = dict(locked or {})
    mimic = dict(mimic or {})
    _check_locked(model, locked, fixed_joints, source)
    fid = resolve_frame(model, ee_frame, source)
    ee_type = model.frames[fid].type
    chain = chain_to(model, fid)
    arm = _select_arm_joints(model, chain, ee_frame, arm_joints, locked, mimic, fixed_joints, source)
    chain_names = [model.names[j] for j in chain if model.joints[j].nv > 0]
    lock_ids = [j for j in range(1, model.njoints) if model.joints[j].nv > 0 and j not in arm]
    q_ref = pin.neutral(model)
    values = []
    for j in lock_ids:
        if model.joints[j].nq == 1:
            val = _locked_value(model, j, locked, mimic)
            q_ref[model.joints[j].idx_q] = val
            values.append((model.names[j], val))
    reduced = pin.buildReducedModel(model, lock_ids, q_ref) if lock_ids else model.copy()
    reduced.name = model.name

    ee_id = min((i for i, f in enumerate(reduced.frames) if f.name == ee_frame),
                key=lambda i: (reduced.frames[i].type != ee_type, FRAME_PRIORITY.index(reduced.frames[i].type)))
    if tcp_offset is not None:
        name = TCP_FRAME
        while reduced.existFrame(name):
            name += "_rlocp"
        ee = reduced.frames[ee_id]
        ee_id = reduced.addFrame(pin.Frame(name, ee.parentJoint, ee_id, ee.placement * as_se3(tcp_offset),
                                           pin.FrameType.OP_FRAME))
    origin_ids = []
    for n in chain_names:
        kind = pin.FrameType.JOINT if reduced.existJointName(n) else pin.FrameType.FIXED_JOINT
        ids = [i for i, f in enumerate(reduced.frames) if f.name == n and f.type == kind]
        if not ids:  # a model built without joint frames: add one at the joint origin
            jid = reduced.getJointId(n)
            ids = [reduced.addFrame(pin.Frame(n, jid, 0, pin.SE3.Identity(), pin.FrameType.JOINT))]
        origin_ids.append(ids[0])
    make_frame_names_unique(reduced)
    return ArmModel(model=reduced, joint_names=tuple(model.names[j] for j in arm),
                    ee_frame=reduced.frames[ee_id].name,
                    link_frames=tuple(reduced.frames[i].name for i in (*origin_ids, ee_id)),
                    locked=tuple(values))
