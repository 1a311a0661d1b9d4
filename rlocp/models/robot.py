"""The robot description shared by every layer: a Pinocchio model plus the dual-arm layout."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError

#: Frame that every rlocp robot carries on its root joint, with identity placement.
BASE_FRAME = "rlocp_base"


@dataclass(frozen=True)
class Arm:
    """One manipulator arm of the robot.

    Attributes
    ----------
    name : str
        Label used in reports (``"arm1"``).
    joint_names : tuple of str
        The arm's one-DOF joints, from shoulder to wrist.
    ee_frame : str
        Frame at the end-effector tip.
    link_frames : tuple of str
        Frames along the chain (joint origins, then the tip). Consecutive pairs are the link
        segments used for collision checks.
    link_radius : float
        Capsule radius of every link in m (0 for the planar segments).
    tip_length : float
        Length in m at the tip of the last link that is the grasping end: it touches the grapple
        point at capture, so the OCP's clearance at T and the simulator's clearance metric both
        leave it out (never more than half the last link).
    locked_joints : tuple of (str, float)
        Joints of the source model (URDF) that are not arm joints, with the value each is locked
        at (rad, m for a prismatic joint); informative, the model no longer has them as joints.
    """

    name: str
    joint_names: tuple[str, ...]
    ee_frame: str
    link_frames: tuple[str, ...]
    link_radius: float = 0.0
    tip_length: float = 0.1
    locked_joints: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        for attr in ("joint_names", "link_frames", "locked_joints"):
            value = getattr(self, attr)
            if isinstance(value, str):
                raise InputError(f"{self.name}.{attr} must be a sequence, not one string")
            object.__setattr__(self, attr, tuple(value))
        if not self.joint_names:
            raise InputError(f"{self.name} has no joints")
        if len(self.link_frames) < 2:
            raise InputError(f"{self.name}.link_frames needs at least 2 frames (one link), got {len(self.link_frames)}")
        for attr in ("link_radius", "tip_length"):
            value = getattr(self, attr)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
                raise InputError(f"{self.name}.{attr} must be a non-negative length in m, got {value!r}")


@dataclass(frozen=True, eq=False)
class Robot:
    """A free-floating multi-arm robot: Pinocchio model, arms and the planar/spatial flag.

    The model's velocity vector must be ordered ``[base (nb), arm 1, arm 2, ...]``, the
    paper's ``[ẋ_b; φ̇]``, and every non-root joint must belong to an arm.

    Attributes
    ----------
    model : pinocchio.Model
        Numeric model whose root joint is a planar joint (planar systems) or a free flyer.
    arms : tuple of Arm
        The arms, in velocity order.
    planar : bool
        True for motion in the world x–y plane (one reactionless row), False for space (three).
    name : str
        Label used in reports.
    base_half_extents : tuple of float, shape (3,), or None
        Half edge lengths in m of the base's box, centred on and aligned with the base frame
        ``rlocp_base``; None when the base's shape is unknown (then no clearance check uses it).
    urdf : str or None
        The arm URDF the robot was built from (:func:`rlocp.models.urdf.dual_arm_from_urdf`), whose
        meshes the report's 3-D view draws; None for a robot built otherwise.
    """

    model: pin.Model
    arms: tuple[Arm, ...]
    planar: bool
    name: str = "robot"
    base_half_extents: tuple[float, float, float] | None = None
    urdf: str | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        m = self.model
        m.gravity = pin.Motion.Zero()  # free flight: every layer (numeric, bridge, OCP) sees no gravity
        root = m.joints[1].shortname() if m.njoints > 1 else ""
        want = "JointModelPlanar" if self.planar else "JointModelFreeFlyer"
        if root != want:
            raise InputError(f"robot '{self.name}': the root joint is {root or 'missing'}, "
                             f"expected {want} for a {'planar' if self.planar else 'spatial'} system")
        if not m.existFrame(BASE_FRAME):
            raise InputError(f"robot '{self.name}': no frame '{BASE_FRAME}' on the root joint")
        expected = list(range(self.nb, m.nv))
        if self.phi_indices.tolist() != expected:
            raise InputError(f"robot '{self.name}': the arms' joints must fill the velocity vector "
                             f"after the base in arm order; got indices {self.phi_indices.tolist()}")
        for arm in self.arms:
            for fname in (arm.ee_frame, *arm.link_frames):
                if not m.existFrame(fname):
                    raise InputError(f"robot '{self.name}': frame '{fname}' of {arm.name} is not in the model")
                if sum(f.name == fname for f in m.frames) > 1:
                    raise InputError(f"robot '{self.name}': several frames are named '{fname}' ({arm.name}); "
                                     "frame names must be unique")
        if self.base_half_extents is not None:
            try:
                h = tuple(float(x) for x in self.base_half_extents)
            except (TypeError, ValueError):
                raise InputError(f"robot '{self.name}': base_half_extents must be 3 lengths in m") from None
            if len(h) != 3 or not all(np.isfinite(x) and x > 0 for x in h):
                raise InputError(f"robot '{self.name}': base_half_extents must be 3 positive lengths in m, got {h}")
            object.__setattr__(self, "base_half_extents", h)

    # --- dimensions -------------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Configuration dimension of the whole system."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Velocity dimension of the whole system."""
        return self.model.nv

    @property
    def nb(self) -> int:
        """Base velocity dimension: 3 planar (vx, vy, ω), 6 spatial (v, ω)."""
        return 3 if self.planar else 6

    @property
    def nqb(self) -> int:
        """Base configuration dimension: 4 planar (x, y, cos θ, sin θ), 7 spatial (p, quaternion)."""
        return 4 if self.planar else 7

    @property
    def n_arms(self) -> int:
        """Number of arms."""
        return len(self.arms)

    @property
    def n_phi(self) -> int:
        """Number of arm joints ``n`` (the paper's φ dimension)."""
        return self.nv - self.nb

    @cached_property
    def arm_v_indices(self) -> tuple[np.ndarray, ...]:
        """Velocity indices of each arm's joints in ``v``, shape (n_k,) each."""
        out = []
        for arm in self.arms:
            idx = []
            for jn in arm.joint_names:
                if not self.model.existJointName(jn):
                    raise InputError(f"robot '{self.name}': joint '{jn}' of {arm.name} is not in the model")
                j = self.model.joints[self.model.getJointId(jn)]
                if j.nv != 1:
                    raise InputError(f"robot '{self.name}': joint '{jn}' has {j.nv} DOF; arms need 1-DOF joints")
                idx.append(j.idx_v)
            out.append(np.array(idx, dtype=int))
        return tuple(out)

    @cached_property
    def phi_indices(self) -> np.ndarray:
        """Velocity indices of all arm joints in arm order, shape (n,)."""
        return np.concatenate(self.arm_v_indices)

    @cached_property
    def phi_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint position limits ``(lower, upper)`` of φ in rad, shape (n,) each, from the model
        (the URDF's ``<limit>``); ±inf where a joint has no finite limit."""
        lo = np.asarray(self.model.lowerPositionLimit, dtype=float)
        hi = np.asarray(self.model.upperPositionLimit, dtype=float)
        iq = [self.model.joints[self.model.getJointId(jn)].idx_q for arm in self.arms for jn in arm.joint_names]
        lo, hi = lo[iq].copy(), hi[iq].copy()
        # Pinocchio stores "no limit" as ±max double (or ±1e10 and similar large values)
        lo[~np.isfinite(lo) | (lo <= -1e9)] = -np.inf
        hi[~np.isfinite(hi) | (hi >= 1e9)] = np.inf
        return lo, hi

    @cached_property
    def arm_phi_slices(self) -> tuple[slice, ...]:
        """Slices of each arm's joints inside φ (not inside v)."""
        out, start = [], 0
        for idx in self.arm_v_indices:
            out.append(slice(start, start + len(idx)))
            start += len(idx)
        return tuple(out)

    @property
    def task_dim(self) -> int:
        """Task velocity dimension per end-effector: 3 planar (vx, vy, ω), 6 spatial."""
        return 3 if self.planar else 6

    @property
    def task_rows(self) -> tuple[int, ...]:
        """Rows of a LOCAL_WORLD_ALIGNED frame Jacobian that make one task velocity."""
        return (0, 1, 5) if self.planar else (0, 1, 2, 3, 4, 5)

    @cached_property
    def task_names(self) -> tuple[str, ...]:
        """Names of the task velocities, e.g. ``vE1x, vE1y, wE1, vE2x, ...`` (planar)."""
        per = ("vE{k}x", "vE{k}y", "wE{k}") if self.planar else (
            "vE{k}x", "vE{k}y", "vE{k}z", "wE{k}x", "wE{k}y", "wE{k}z")
        return tuple(p.format(k=k + 1) for k in range(self.n_arms) for p in per)

    @property
    def default_independent(self) -> tuple[str, ...]:
        """The default partition (10): every task velocity except arm 1's angular velocity.

        Planar, two arms: the paper's ``(vE1x, vE1y, vE2x, vE2y, wE2)``, dependent ``wE1``
        (H̃bh^d is 1×1). Spatial: dependent ``wE1x, wE1y, wE1z`` (H̃bh^d is 3×3). As many
        dependent velocities as the base has angular ones, so H̃bh^d is square; docs/robots.md
        explains how to choose another.
        """
        k = len(self.base_angular)
        return tuple(n for i, n in enumerate(self.task_names) if not self.task_dim - k <= i < self.task_dim)

    @property
    def base_linear(self) -> tuple[int, ...]:
        """Linear components of the base twist: (0, 1) planar, (0, 1, 2) spatial."""
        return (0, 1) if self.planar else (0, 1, 2)

    @property
    def base_angular(self) -> tuple[int, ...]:
        """Angular components of the base twist: (2,) planar, (3, 4, 5) spatial."""
        return (2,) if self.planar else (3, 4, 5)

    @property
    def ee_frames(self) -> tuple[str, ...]:
        """End-effector frame of each arm."""
        return tuple(a.ee_frame for a in self.arms)

    @cached_property
    def all_frames(self) -> tuple[str, ...]:
        """Every frame the symbolic layer needs: base, end-effectors and link frames."""
        names = [BASE_FRAME]
        for arm in self.arms:
            for n in (arm.ee_frame, *arm.link_frames):
                if n not in names:
                    names.append(n)
        return tuple(names)

    # --- configurations -----------------------------------------------------------------
    def configuration(self, phi: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """Full configuration from joint angles.

        Parameters
        ----------
        phi : ndarray, shape (n,)
            Arm joint angles in rad, arm order.
        base : ndarray, shape (nqb,), optional
            Base configuration; default the neutral one (origin, zero attitude).

        Returns
        -------
        ndarray, shape (nq,)
        """
        phi = np.asarray(phi, dtype=float).ravel()
        if phi.shape != (self.n_phi,):
            raise InputError(f"joint angles have {phi.size} entries, the robot has {self.n_phi} arm joints")
        if not np.all(np.isfinite(phi)):
            raise InputError("joint angles contain NaN or inf")
        q = pin.neutral(self.model)
        if base is not None:
            q[: self.nqb] = np.asarray(base, dtype=float)
        q[self.nqb:] = phi
        return q

    def total_mass(self) -> float:
        """Total mass of the system in kg."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def base_mass(self) -> float:
        """Mass of the bodies on the root joint in kg."""
        return float(self.model.inertias[1].mass)
