"""Settings of the post-grasp phase: the payload's mass properties, the grasps, the wheels and
the closed-chain simulator (docs/detumble.md states each field once).

Every class is a frozen dataclass with a ``validate()`` that raises a one-line
:class:`rlocp.errors.InputError` naming the bad field.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlocp.errors import InputError

#: Grasp constraint kinds: a rigid weld (6-D spatial, 3-D planar: x, y, θ) or a point (3-D, 2-D).
GRASP_KINDS = ("weld", "point")


def _positive(value, what: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise InputError(f"{what} must be {'non-negative' if allow_zero else 'positive'} and finite, got {value!r}")
    return value


@dataclass(frozen=True)
class Payload:
    """Mass properties of the captured target (the capture phase only needs its motion).

    Attributes
    ----------
    mass : float or None
        Target mass, kg (required: None is refused).
    inertia : tuple or None
        Inertia about the centre of mass in the target's body axes, kg·m²: 3 principal moments or a
        3×3 matrix. None: the target's own (``TumblingTarget.inertia``); a planar ``Target`` has
        none, so it must be given (only I_zz acts in the plane).
    """

    mass: float | None = None
    inertia: tuple | None = None

    def validate(self, target=None) -> None:
        """Check the fields (and that ``target`` or ``inertia`` supplies an inertia)."""
        if self.mass is None:
            raise InputError("payload.mass is missing: the detumble needs the target's mass in kg")
        _positive(self.mass, "payload.mass (kg)")
        self.inertia_matrix(target)

    def inertia_matrix(self, target=None) -> np.ndarray:
        """The body-axes inertia about the CoM, shape (3, 3), kg·m²; InputError unless SPD."""
        source = self.inertia
        if source is None:
            if target is None or not hasattr(target, "inertia_matrix"):
                raise InputError("payload.inertia is missing: the target has no inertia of its own "
                                 "(give 3 principal moments in kg·m²)")
            return target.inertia_matrix()
        try:
            I = np.asarray(source, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"payload.inertia must be numbers (kg·m²), got {source!r}") from None
        if I.shape == (3,):
            I = np.diag(I)
        if I.shape != (3, 3) or not np.all(np.isfinite(I)) or np.abs(I - I.T).max() > 1e-9 * max(np.abs(I).max(), 1):
            raise InputError("payload.inertia must be 3 principal moments or a symmetric 3×3 matrix in kg·m²")
        if np.linalg.eigvalsh(I)[0] <= 0:
            raise InputError("payload.inertia is not positive definite")
        return 0.5 * (I + I.T)


@dataclass(frozen=True)
class GraspSettings:
    """The grasp constraints between each gripper and the target.

    Attributes
    ----------
    kind : {"weld", "point"}
        ``"weld"``: the gripper frame is rigidly fixed to the target (6-D; planar 3-D: x, y, θ).
        ``"point"``: only the gripper's origin is fixed to the target's point (3-D; planar 2-D),
        the gripper may turn about it.
    spatial : bool or None
        Declares the constraint spatial (True) or planar (False); None: that of the robot. A spatial
        constraint on a planar robot is refused.
    baumgarte : float
        Baumgarte stabilization rate α, 1/s: the constraint acceleration is
        ``−J̇v − 2α·(Jv) − α²·e`` (critically damped drift, e the position/rotation error).
    arms : tuple of int or None
        Indices of the arms that grasp (None: every arm).
    """

    kind: str = "weld"
    spatial: bool | None = None
    baumgarte: float = 2.0
    arms: tuple[int, ...] | None = None

    def validate(self, planar: bool | None = None) -> None:
        """Check the fields, and the constraint's dimension against a planar robot."""
        if self.kind not in GRASP_KINDS:
            raise InputError(f"grasp.kind must be one of {', '.join(GRASP_KINDS)}, not {self.kind!r}")
        if self.spatial is not None and not isinstance(self.spatial, bool):
            raise InputError(f"grasp.spatial must be True, False or None, got {self.spatial!r}")
        if planar and self.spatial:
            raise InputError("grasp.spatial=True on a planar robot: a spatial grasp constraint needs a "
                             "spatial model (use spatial=None or False)")
        _positive(self.baumgarte, "grasp.baumgarte (1/s)", allow_zero=True)
        if self.arms is not None and (not isinstance(self.arms, tuple) or not self.arms
                                      or len(set(self.arms)) != len(self.arms)
                                      or not all(isinstance(k, int) and k >= 0 for k in self.arms)):
            raise InputError(f"grasp.arms must be a tuple of distinct arm indices, got {self.arms!r}")

    def arm_indices(self, n_arms: int) -> tuple[int, ...]:
        """The grasping arms' indices for a robot of ``n_arms`` arms."""
        arms = tuple(range(n_arms)) if self.arms is None else self.arms
        if max(arms) >= n_arms:
            raise InputError(f"grasp.arms {arms} names an arm the robot does not have ({n_arms} arms)")
        return arms

    def rows(self, planar: bool) -> tuple[int, ...]:
        """Rows of a LOCAL_WORLD_ALIGNED frame Jacobian (linear first) that the grasp fixes."""
        if planar:
            return (0, 1, 5) if self.kind == "weld" else (0, 1)
        return (0, 1, 2, 3, 4, 5) if self.kind == "weld" else (0, 1, 2)


@dataclass(frozen=True)
class WheelSettings:
    """Reaction wheels on the base: one per base angular axis (3 spatial, 1 planar, about z).

    Attributes
    ----------
    capacity : float
        Largest stored momentum per axis, N·m·s (the wheels' saturation).
    max_torque : float
        Largest wheel torque per axis, N·m (the rate of change of the stored momentum).
    """

    capacity: float = 50.0
    max_torque: float = 1.0

    def validate(self) -> None:
        """Check that both bounds are positive."""
        _positive(self.capacity, "wheels.capacity (N·m·s)")
        _positive(self.max_torque, "wheels.max_torque (N·m)")


@dataclass(frozen=True)
class PostCaptureSettings:
    """The closed-chain simulator of the post-grasp phase.

    Attributes
    ----------
    duration : float
        Simulated time after the grasp, s.
    dt : float
        Output sample spacing, s (the integrator re-anchors its chart at every sample).
    rtol, atol : float
        DOP853 tolerances on the chart state (tangent coordinates, velocities, wheel momentum).
    kp, kd : float
        PD gains on the arm joints towards the reference of the control law, N·m/rad and
        N·m·s/rad (the capture simulator's defaults).
    """

    duration: float = 60.0
    dt: float = 0.5
    rtol: float = 1e-11
    atol: float = 1e-12
    kp: float = 49.0
    kd: float = 16.0

    def validate(self) -> None:
        """Check that every field is a positive (gains: non-negative) finite number."""
        for name in ("duration", "dt", "rtol", "atol"):
            _positive(getattr(self, name), f"post-capture {name}")
        for name in ("kp", "kd"):
            _positive(getattr(self, name), f"post-capture {name}", allow_zero=True)
