"""Variants of a base problem: :func:`make_variant`, and the per-process cache of base problems.

A variant shares the base problem's :class:`~rlocp.models.robot.Robot` object, so the Pinocchio
model, the bridge Functions and everything the robot caches are built once per worker process
and reused by every cell it runs.
"""

from __future__ import annotations

import hashlib
import os
import runpy
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from rlocp.errors import InputError
from rlocp.problem import Problem, load_problem

#: Statuses of a variant that never ran: the grapple points are out of reach, or another check failed.
STATUS_UNREACHABLE = "unreachable"
STATUS_INVALID = "invalid"


class VariantError(InputError):
    """A variant that fails validation; ``status`` is :data:`STATUS_UNREACHABLE` or :data:`STATUS_INVALID`."""

    def __init__(self, message: str, status: str):
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class BaseProblem:
    """A problem file loaded once: its ``problem`` and its ``PHI0_POSES``.

    Attributes
    ----------
    path : str
        The file, absolute.
    sha256 : str
        Hex SHA-256 of its bytes.
    problem : Problem
        The validated base problem.
    poses : tuple of tuple of float
        The module-level ``PHI0_POSES`` (joint angles in rad), empty when the file has none.
    """

    path: str
    sha256: str
    problem: Problem
    poses: tuple[tuple[float, ...], ...]


#: Base problems loaded in this process, keyed by (path, sha256).
_BASES: dict[tuple[str, str], BaseProblem] = {}


def _poses(path: Path, n_phi: int) -> tuple[tuple[float, ...], ...]:
    namespace = runpy.run_path(str(path), run_name="rlocp_problem")
    raw = namespace.get("PHI0_POSES", ())
    try:
        poses = tuple(tuple(float(x) for x in p) for p in raw)
    except (TypeError, ValueError):
        raise InputError(f"{path}: PHI0_POSES must be a sequence of joint-angle sequences (rad)") from None
    for i, p in enumerate(poses):
        if len(p) != n_phi or not np.all(np.isfinite(p)):
            raise InputError(f"{path}: PHI0_POSES[{i}] must hold {n_phi} finite joint angles (rad)")
    return poses


def load_base(path: str | Path, source: str | None = None, sha256: str | None = None,
              with_poses: bool = False) -> BaseProblem:
    """Load a problem file once per process and return the cached :class:`BaseProblem`.

    Parameters
    ----------
    path : str or Path
        The problem file.
    source : str, optional
        The file's text, for a worker on another machine: when ``path`` is missing or holds other
        bytes than ``sha256``, the text is written to a temporary file and loaded from there.
    sha256 : str, optional
        The hash the caller read; the cache key (default: the hash of ``path``'s bytes).
    with_poses : bool
        Also read ``PHI0_POSES`` (runs the file a second time).

    Raises
    ------
    InputError
        As :func:`rlocp.problem.load_problem`.
    """
    path = Path(path).resolve()
    here = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None
    sha = sha256 or here
    if sha is None:
        raise InputError(f"problem file not found: {path}")
    key = (str(path), sha)
    cached = _BASES.get(key)
    if cached is not None and (cached.poses or not with_poses):
        return cached
    load_from = path
    if here != sha:
        if source is None:
            raise InputError(f"{path} changed since the sweep started (its SHA-256 differs)")
        fd, tmp = tempfile.mkstemp(suffix=".py", prefix="rlocp-problem-")
        with os.fdopen(fd, "w") as fh:
            fh.write(source)
        load_from = Path(tmp)
    try:
        problem = load_problem(load_from)
        poses = _poses(load_from, problem.robot.n_phi) if with_poses else ()
    finally:
        if load_from != path:
            load_from.unlink()
    base = BaseProblem(path=str(path), sha256=sha, problem=problem, poses=poses)
    _BASES[key] = base
    return base


def _rotate_z(points: np.ndarray, center: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    d = points - center
    out = d.copy()
    out[:, 0] = c * d[:, 0] - s * d[:, 1]
    out[:, 1] = s * d[:, 0] + c * d[:, 1]
    return out + center


#: Parameters that change the target (a constant-spin :class:`~rlocp.models.target.Target` only).
TARGET_PARAMS = ("center.x", "center.y", "center.z", "grapple", "grapple.dx", "grapple.dy", "grapple.dz",
                 "grapple.angle", "spin")


def check_supported(problem: Problem, names) -> None:
    """Raise :class:`InputError` if ``problem`` cannot vary ``names``: the target parameters need
    the constant-spin ``Target`` (a ``TumblingTarget`` has no single spin rate to vary)."""
    from rlocp.models.target import Target  # noqa: PLC0415
    touched = [n for n in names if n in TARGET_PARAMS]
    if touched and not isinstance(problem.target, Target):
        raise InputError(f"--vary {touched[0]} needs a constant-spin Target; this problem's target is a "
                         f"{type(problem.target).__name__} (T and phi0 can be varied)")


def make_variant(base: Problem, params: Mapping[str, Any],
                 poses: Sequence[Sequence[float]] = ()) -> Problem:
    """Build and validate the variant of ``base`` that ``params`` describe.

    The parameters are applied in the order of :data:`rlocp.sweep.spec.NAMES`: the centre first
    (it moves the grapple points with it), then the grapple points, then ``spin``, ``T`` and
    ``phi0``. The variant is a :func:`dataclasses.replace` of the frozen ``Problem`` and
    ``Target``; its robot, methods, tolerances and simulation settings are the base's objects.

    Parameters
    ----------
    base : Problem
        The validated base problem.
    params : mapping of str to value
        ``--vary`` names (docs/sweep.md, :mod:`rlocp.sweep.spec`) to one value each: floats in
        rad/s (``spin``), s (``T``), m (``center.*``, ``grapple.d*``), rad (``grapple.angle``);
        ``grapple`` a ``/``-joined coordinate list; ``phi0`` an index into ``poses``.
    poses : sequence of sequence of float
        The problem file's ``PHI0_POSES``, rad, for ``phi0``.

    Returns
    -------
    Problem
        The validated variant.

    Raises
    ------
    VariantError
        If the variant fails :meth:`Problem.validate`; ``status`` is ``"unreachable"`` when a
        grapple point at T is out of its arm's reach, else ``"invalid"``; the message is the
        validation's one line.
    InputError
        For an unknown name or a ``phi0`` index without a pose.
    """
    from rlocp.sweep.spec import NAMES  # noqa: PLC0415

    unknown = sorted(set(params) - set(NAMES))
    if unknown:
        raise InputError(f"unknown sweep parameter {unknown[0]!r} (known: {', '.join(NAMES)})")
    check_supported(base, params)
    changes: dict[str, Any] = {}
    if any(n in params for n in TARGET_PARAMS):
        changes["target"] = _vary_target(base.target, params)
    if "T" in params:
        changes["T"] = float(params["T"])
    if "phi0" in params:
        i = int(params["phi0"])
        if not 0 <= i < len(poses):
            raise InputError(f"phi0 index {i} has no pose (the problem file lists {len(poses)} in PHI0_POSES)")
        changes["phi0"] = tuple(float(x) for x in poses[i])
    variant = replace(base, **changes)
    try:
        variant.validate()
    except InputError as exc:
        raise VariantError(str(exc), _classify(variant)) from None
    return variant


def _vary_target(t, params: Mapping[str, Any]):
    """The constant-spin target ``t`` with the centre, grapple points and spin of ``params``."""
    dim = t.dim
    center = np.asarray(t.center, dtype=float)
    points = np.asarray(t.grapple_points, dtype=float)
    for k, axis in enumerate("xyz"[:dim]):
        if f"center.{axis}" in params:
            shift = float(params[f"center.{axis}"]) - center[k]
            center[k] += shift
            points[:, k] += shift
    if "grapple" in params:
        coords = [float(x) for x in str(params["grapple"]).split("/")]
        if len(coords) != points.size:
            raise InputError(f"grapple point list needs {points.size} coordinates, got {len(coords)}")
        points = np.array(coords).reshape(points.shape)
    for k, axis in enumerate("xyz"[:dim]):
        if f"grapple.d{axis}" in params:
            points[:, k] += float(params[f"grapple.d{axis}"])
    if "grapple.angle" in params:
        points = _rotate_z(points, center, float(params["grapple.angle"]))
    target = replace(t, center=tuple(float(x) for x in center),
                     grapple_points=tuple(tuple(float(x) for x in p) for p in points))
    if "spin" in params:
        rate = float(params["spin"])
        if dim == 2:
            target = replace(target, spin=rate)
        else:
            w = np.asarray(t.spin, dtype=float)
            if np.linalg.norm(w) == 0:
                raise InputError("spin: the base problem's target does not spin, so it has no axis to scale")
            target = replace(target, spin=tuple(float(x) for x in rate * w / np.linalg.norm(w)))
    return target


def _classify(variant: Problem) -> str:
    """``"unreachable"`` if a grapple point at T is out of reach, else ``"invalid"``."""
    try:
        variant.check_reach()
    except InputError:
        return STATUS_UNREACHABLE
    return STATUS_INVALID
