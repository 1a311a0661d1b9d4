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
    """

    name: str
    joint_names: tuple[str, ...]
    ee_frame: str
    link_frames: tuple[str, ...]
    link_radius: float = 0.0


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
    """

    model: pin.Model
    arms: tuple[Arm, ...]
    planar: bool
    name: str = "robot"
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        m = self.model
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
