"""Problem definition and the loader of problem files.

A problem file is plain Python that defines a module-level ``problem``, an instance of
:class:`Problem`. The CLI, the tests and the docs all load the shipped files in ``problems/``
through :func:`load_problem`. docs/problem-files.md documents every field.
"""

from __future__ import annotations

import runpy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rlocp.errors import InputError
from rlocp.method import validate_once
from rlocp.models.robot import Robot
from rlocp.models.shapes import Sphere
from rlocp.models.target import MovingTarget


@dataclass(frozen=True)
class Tolerances:
    """Capture tolerances used to judge success.

    Attributes
    ----------
    position : float
        Max distance between each EE and its grapple point at T, m.
    velocity : float
        Max EE–grapple-point velocity mismatch at T, m/s.
    """

    position: float = 1e-3
    velocity: float = 1e-3

    def validate(self) -> None:
        """Raise :class:`InputError` unless both tolerances are positive and finite."""
        for name in ("position", "velocity"):
            val = getattr(self, name)
            if not isinstance(val, (int, float)) or not np.isfinite(val) or val <= 0:
                raise InputError(f"tolerances.{name} must be a positive number, got {val!r}")


@dataclass(frozen=True)
class Problem:
    """A reactionless capture scenario.

    Attributes
    ----------
    robot : Robot
        The free-floating dual-arm system.
    target : MovingTarget
        The tumbling object and its grapple points (a :class:`Target`, constant spin, or a
        :class:`TumblingTarget`, the torque-free rigid body of docs/targets.md), bound to T after
        construction (``target.at_epoch(T)``), so its queries take the time alone.
    phi0 : tuple of float
        Arm joint angles at t = 0, rad (base at the origin, zero attitude, zero momentum).
    T : float
        Capture time, s.
    independent : tuple of str
        Independent task velocities of the problem's coordinate partition (10); S (14) is
        taken for this partition. Default (None): ``robot.default_independent``, every task
        velocity except arm 1's angular one (planar: the paper's vE1x, vE1y, vE2x, vE2y, wE2;
        spatial: dependent wE1x, wE1y, wE1z). Always a tuple after construction.
    name : str
        Label used in reports.
    tolerances : Tolerances
        Success tolerances at T.
    methods : tuple
        Method settings objects (planners, OCPs) the problem configures; see the later layers.
    simulation : SimulationSettings or None
        Settings of the forward simulator that checks every method (None: its defaults).
    """

    robot: Robot
    target: MovingTarget
    phi0: tuple[float, ...]
    T: float
    independent: tuple[str, ...] | None = None
    name: str = "problem"
    tolerances: Tolerances = field(default_factory=Tolerances)
    methods: tuple[Any, ...] = ()
    simulation: Any = None

    def __post_init__(self):
        ind = self.independent
        if ind is None and isinstance(self.robot, Robot):
            ind = self.robot.default_independent
        elif isinstance(ind, (list, tuple)):
            ind = tuple(ind)
        object.__setattr__(self, "independent", ind)
        T = self.T
        if (isinstance(self.target, MovingTarget) and not isinstance(T, bool) and isinstance(T, (int, float))
                and np.isfinite(T) and self.target.epoch != float(T)):
            object.__setattr__(self, "target", self.target.at_epoch(T))  # bound to this problem's T

    def validate(self, check_start: bool = True) -> None:
        """Check every field; raise :class:`InputError` with a one-line message naming it.

        Parameters
        ----------
        check_start : bool
            Refuse a start pose that is singular for the problem's partition
            (:meth:`start_singularity`), before any method runs. False (``rlocp info``) accepts
            it; the methods' settings, whose checks would refuse the same pose, are then not
            validated.
        """
        if not isinstance(self.robot, Robot):
            raise InputError(f"problem.robot must be an rlocp Robot, got {type(self.robot).__name__}")
        if not isinstance(self.target, MovingTarget):
            raise InputError("problem.target must be an rlocp Target or TumblingTarget (a MovingTarget), "
                             f"got {type(self.target).__name__}")
        if isinstance(self.T, bool) or not isinstance(self.T, (int, float)):
            raise InputError(f"problem.T must be a number of seconds, got {type(self.T).__name__}")
        if not np.isfinite(self.T) or self.T <= 0:
            raise InputError(f"problem.T must be a positive, finite time in s, got {self.T}")
        try:
            phi0 = np.asarray(self.phi0, dtype=float)
        except (TypeError, ValueError):
            raise InputError("problem.phi0 must be a sequence of numbers (rad)") from None
        if phi0.shape != (self.robot.n_phi,):
            raise InputError(f"problem.phi0 must have {self.robot.n_phi} entries, got shape {phi0.shape}")
        if not np.all(np.isfinite(phi0)):
            raise InputError("problem.phi0 contains NaN or inf")
        self.target.validate(self.robot.planar, self.robot.n_arms)
        self.tolerances.validate()
        if not (isinstance(self.independent, tuple) and all(isinstance(n, str) for n in self.independent)):
            raise InputError("problem.independent must be a tuple of task-velocity names, e.g. "
                             f"{self.robot.default_independent}, got {self.independent!r}")
        from rlocp.dynamics.quantities import layout_of  # noqa: PLC0415
        layout_of(self.robot, self.independent)
        self.check_start_clearance()
        self.check_reach()
        singular = self.start_singularity()
        if singular is not None and check_start:
            raise InputError(singular)
        seen = set()
        for m in self.methods:
            name = getattr(m, "method", None)
            if name is None:
                raise InputError(f"problem.methods holds {type(m).__name__}, which is not a method settings object")
            if name in seen:
                raise InputError(f"problem.methods configures {name!r} twice")
            seen.add(name)
            if singular is None:
                validate_once(m, self)
        if self.simulation is not None:
            self.simulation.validate()

    def settings_for(self, method: str):
        """The settings object in ``methods`` whose class attribute ``method`` equals ``method``,
        or None when the problem does not configure that method."""
        for m in self.methods:
            if getattr(m, "method", None) == method:
                return m
        return None

    @property
    def q0(self) -> np.ndarray:
        """Initial configuration, shape (nq,)."""
        return self.robot.configuration(np.asarray(self.phi0, dtype=float))

    def arm_reach(self) -> np.ndarray:
        """Reach of each arm in m: the summed lengths of its link segments, shape (n_arms,)."""
        from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
        nm = NumericModel(self.robot)
        out = []
        for arm in self.robot.arms:
            P = nm.frame_positions(self.q0, arm.link_frames)
            out.append(float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))))
        return np.array(out)

    def start_clearances(self) -> dict[str, float]:
        """Clearance of the base and of every arm link from the target at t = 0, m.

        The base is the box ``robot.base_half_extents`` about the base frame (left out when
        None); link i of an arm is the capsule between its ``link_frames[i]`` and
        ``link_frames[i + 1]`` at ``q0``, radius ``Arm.link_radius``. The target is its shape
        (``target.shape``; the disc of a planar problem lies in the x–y plane) at its pose at
        t = 0 (``target.pose(0)``).

        Returns
        -------
        dict of str to float
            ``"base"`` and ``"arm1 link 1 (frame a → frame b)"``-style keys; a value ≤ 0 means
            the two intersect (minus the penetration depth).
        """
        import pinocchio as pin  # noqa: PLC0415

        from rlocp.models.robot import BASE_FRAME  # noqa: PLC0415
        from rlocp.dynamics.clearance import box_clearance, capsule_clearance  # noqa: PLC0415
        robot, dim = self.robot, self.target.dim
        center, R = self.target.pose(0.0)
        shape = self.target.shape
        model, data = robot.model, robot.model.createData()
        pin.framesForwardKinematics(model, data, self.q0)
        out = {}
        if robot.base_half_extents is not None:
            M = data.oMf[model.getFrameId(BASE_FRAME)]
            c3 = np.zeros(3)
            c3[:dim] = center
            out["base"] = box_clearance(np.asarray(robot.base_half_extents, dtype=float), M.translation,
                                        M.rotation, shape, c3, R)
        for arm in robot.arms:
            P = np.array([data.oMf[model.getFrameId(f)].translation for f in arm.link_frames])[:, :dim]
            for i in range(len(P) - 1):
                key = f"{arm.name} link {i + 1} ({arm.link_frames[i]} → {arm.link_frames[i + 1]})"
                out[key] = float(capsule_clearance(P[i], P[i + 1], shape, center, R, arm.link_radius))
        return out

    def check_start_clearance(self) -> None:
        """Raise :class:`InputError` if the target intersects the base or an arm link at t = 0
        (see :meth:`start_clearances`)."""
        for what, clearance in self.start_clearances().items():
            if clearance <= 0:
                shape = self.target.shape
                size = (f"radius {shape.radius:g} m" if isinstance(shape, Sphere) else
                        f"{type(shape).__name__.lower()} {np.round(shape.size_vector(), 4).tolist()} m")
                center = self.target.pose(0.0)[0]
                raise InputError(f"the target (centre {np.round(center, 4).tolist()} m, {size}) intersects "
                                 f"the robot's {what} at t = 0 (overlap {-clearance:.3g} m)")

    def start_singularity(self) -> str | None:
        """Why the start pose is singular for the problem's partition, in one line; None if regular
        (:func:`rlocp.dynamics.singularity.start_singularity`, with the lowest
        ``singularity_threshold`` of the planners the problem configures, default 0.01, on the
        normalized index)."""
        from rlocp.dynamics.singularity import DEFAULT_SINGULARITY_THRESHOLD, start_singularity  # noqa: PLC0415
        from rlocp.registry import kind_of  # noqa: PLC0415
        thr = min([DEFAULT_SINGULARITY_THRESHOLD] + [
            float(m.singularity_threshold) for m in self.methods
            if kind_of(getattr(m, "method", None)) == "heuristic"
            and isinstance(getattr(m, "singularity_threshold", None), (int, float))])
        return start_singularity(self.robot, self.q0, self.independent, thr, reach=self.arm_reach())

    def check_reach(self, points: np.ndarray | None = None, what: str | None = None) -> None:
        """Raise :class:`InputError` if a point lies beyond its arm's reach, measured from the
        arm's shoulder at t = 0.

        Parameters
        ----------
        points : ndarray, shape (n_arms, dim), optional
            One point per arm in m; default the grapple points at T.
        what : str, optional
            How the message names the points (default ``"grapple point k at T = ... s"``).
        """
        from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
        nm = NumericModel(self.robot)
        reach = self.arm_reach()
        goals = self.target.grapple_positions(self.T) if points is None else np.asarray(points, float)
        for k, arm in enumerate(self.robot.arms):
            shoulder = nm.frame_positions(self.q0, arm.link_frames[:1])[0][: self.target.dim]
            dist = float(np.linalg.norm(goals[k] - shoulder))
            if dist > reach[k]:
                name = what or f"grapple point {k + 1} at T = {self.T:g} s"
                raise InputError(f"{name}, {np.round(goals[k], 4).tolist()}, is out of {arm.name}'s reach: "
                                 f"{dist:.3f} m from its shoulder, reach {reach[k]:.3f} m")


def load_problem(path: str | Path, check_start: bool = True) -> Problem:
    """Run a problem file and return its validated ``problem``.

    Parameters
    ----------
    path : str or Path
        A ``.py`` file defining a module-level ``problem``.
    check_start : bool
        Passed to :meth:`Problem.validate` (False: accept a singular start pose).

    Raises
    ------
    InputError
        One line naming what is wrong: a missing file, a syntax error, an exception while the
        file runs, no ``problem``, a wrong type, or a field that fails validation.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"problem file not found: {p}")
    try:
        namespace = runpy.run_path(str(p), run_name="rlocp_problem")
    except SyntaxError as exc:
        raise InputError(f"{p}:{exc.lineno}: syntax error: {exc.msg}") from None
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None
    except Exception as exc:  # the user's code failed: report it in one line
        raise InputError(f"{p}: the problem file raised {type(exc).__name__}: {exc}") from None
    if "problem" not in namespace:
        raise InputError(f"{p} does not define a module-level `problem`")
    problem = namespace["problem"]
    if not isinstance(problem, Problem):
        raise InputError(f"{p}: `problem` must be an rlocp.Problem, got {type(problem).__name__}")
    problem.validate(check_start=check_start)
    return problem
