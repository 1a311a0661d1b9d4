"""The assembled robot as a tree of bodies, read from its Pinocchio model: what the URDF and MJCF
writers (:mod:`rlocp.export.urdf`, :mod:`rlocp.export.mjcf`) both write.

Each Pinocchio joint after the root is one body: its placement in the parent body's frame
(``model.jointPlacements``), its one-DOF joint (axis, limits, armature, effort limit) at the body's
origin, and the inertia that Pinocchio holds for it (every link merged onto that joint). The root
body is the base, with the free-flyer or planar root joint left to the writer. The end-effector
frames become sites (MJCF) or massless links on fixed joints (URDF), and consecutive
``Arm.link_frames`` give the capsules drawn in MuJoCo's viewer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError

#: Pinocchio joint types of the arm joints, by kind: (MJCF type, URDF type when limited).
_REVOLUTE = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
_PRISMATIC = {"JointModelPX": (1, 0, 0), "JointModelPY": (0, 1, 0), "JointModelPZ": (0, 0, 1)}
#: Pinocchio stores "no limit" as ±max double (or other values this large).
_NO_LIMIT = 1e9


@dataclass(frozen=True)
class Body:
    """One body of the exported tree.

    Attributes
    ----------
    name : str
        Link name (the model's body frame on the joint, else ``<joint>_link``).
    parent : int
        Index of the parent body in :attr:`RobotTree.bodies` (-1 for the base).
    placement : pinocchio.SE3
        Pose of the body frame (the joint frame) in the parent body's frame at zero joint value.
    joint : str
        Joint name (the model's).
    kind : str
        ``"hinge"`` or ``"slide"`` (``"root"`` for the base).
    axis : ndarray, shape (3,)
        Joint axis in the body frame (unit).
    limits : tuple of float or None
        (lower, upper) in rad or m, or None for an unlimited joint.
    effort : float or None
        Effort limit, N·m or N, None where the model has none.
    armature : float
        Rotor inertia added to the joint's diagonal, kg·m² (kg for a slide).
    inertia : pinocchio.Inertia
        Mass, centre of mass and rotational inertia about it, in the body frame.
    """

    name: str
    parent: int
    placement: pin.SE3
    joint: str
    kind: str
    axis: np.ndarray
    limits: tuple[float, float] | None
    effort: float | None
    armature: float
    inertia: pin.Inertia


@dataclass(frozen=True)
class RobotTree:
    """The robot as bodies in Pinocchio's joint order (parents first; the base is ``bodies[0]``),
    with its sites (name, body index, placement in the body) and capsules (body index, from, to
    in the body frame in m, radius in m)."""

    name: str
    planar: bool
    bodies: tuple[Body, ...]
    sites: tuple[tuple[str, int, pin.SE3], ...]
    capsules: tuple[tuple[int, np.ndarray, np.ndarray, float], ...]
    base_half_extents: tuple[float, float, float] | None


def _limit(lo: float, hi: float) -> tuple[float, float] | None:
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo <= -_NO_LIMIT or hi >= _NO_LIMIT:
        return None
    return float(lo), float(hi)


def _joint_kind(joint) -> tuple[str, np.ndarray]:
    short = joint.shortname()
    if short in _REVOLUTE:
        return "hinge", np.array(_REVOLUTE[short], dtype=float)
    if short in _PRISMATIC:
        return "slide", np.array(_PRISMATIC[short], dtype=float)
    if short == "JointModelRevoluteUnaligned":
        return "hinge", np.asarray(joint.extract().axis, dtype=float).copy()
    if short == "JointModelPrismaticUnaligned":
        return "slide", np.asarray(joint.extract().axis, dtype=float).copy()
    raise InputError(f"cannot export a {short[len('JointModel'):]} joint (arm joints must be revolute or prismatic, "
                     "one coordinate each)")


def _link_name(model: pin.Model, j: int, taken: set[str]) -> str:
    """The first body frame on joint ``j`` at the joint's origin, else ``<joint>_link``, made unique."""
    name = f"{model.names[j]}_link"
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == j and f.placement.isIdentity(1e-12):
            name = f.name
            break
    base, k = name, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def robot_tree(robot) -> RobotTree:
    """The exported tree of an rlocp :class:`~rlocp.models.robot.Robot`.

    Raises
    ------
    InputError
        A joint that neither writer can express (not a one-DOF revolute or prismatic joint).
    """
    model = robot.model
    taken: set[str] = set()
    bodies = []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if j == 1:
            kind, axis, limits, effort, arm = "root", np.zeros(3), None, None, 0.0
        else:
            if jm.nq != 1 or jm.nv != 1:
                raise InputError(f"cannot export joint '{model.names[j]}': {jm.nq} coordinates (arm joints need one)")
            kind, axis = _joint_kind(jm)
            limits = _limit(model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q])
            e = float(model.effortLimit[jm.idx_v])
            effort = e if np.isfinite(e) and e < _NO_LIMIT else None
            arm = float(model.armature[jm.idx_v])
        bodies.append(Body(name=_link_name(model, j, taken), parent=model.parents[j] - 1,
                           placement=pin.SE3(model.jointPlacements[j]), joint=model.names[j], kind=kind,
                           axis=axis / np.linalg.norm(axis) if kind != "root" else axis, limits=limits,
                           effort=effort, armature=arm, inertia=pin.Inertia(model.inertias[j])))
    if model.njoints < 2:
        raise InputError("the robot has no root joint")
    sites, capsules = [], []
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    for arm in robot.arms:
        f = model.frames[model.getFrameId(arm.ee_frame)]
        sites.append((arm.ee_frame, f.parentJoint - 1, pin.SE3(f.placement)))
        radius = float(arm.link_radius) or 0.03
        for a, b in zip(arm.link_frames[:-1], arm.link_frames[1:]):
            fa = model.frames[model.getFrameId(a)]
            body_pose = data.oMi[fa.parentJoint]
            pa = body_pose.actInv(data.oMf[model.getFrameId(a)].translation)
            pb = body_pose.actInv(data.oMf[model.getFrameId(b)].translation)
            if np.linalg.norm(pb - pa) > 1e-6:
                capsules.append((fa.parentJoint - 1, pa, pb, radius))
    return RobotTree(name=str(robot.name), planar=bool(robot.planar), bodies=tuple(bodies), sites=tuple(sites),
                     capsules=tuple(capsules), base_half_extents=robot.base_half_extents)


def fmt(values) -> str:
    """Numbers as text that reads back to the same doubles (``%.17g``), space-separated."""
    return " ".join(f"{float(x):.17g}" for x in np.ravel(values))


def inertia_about_com(inertia: pin.Inertia) -> np.ndarray:
    """The rotational inertia about the centre of mass in the body axes, kg·m², shape (3, 3)."""
    return np.asarray(inertia.inertia, dtype=float)
