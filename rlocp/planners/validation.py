"""Validation helpers of the planners' settings: each raises :class:`InputError` with one line
naming the bad field (the contract of :mod:`rlocp.planners.base`)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.singularity import is_regular
from rlocp.errors import InputError


def check_number(value, field: str, positive: bool = True, allow_zero: bool = False) -> float:
    """``value`` as a finite float, else :class:`InputError` naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{field} must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v):
        raise InputError(f"{field} must be finite, got {v}")
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise InputError(f"{field} must be {'non-negative' if allow_zero else 'positive'}, got {v:g}")
    return v


def check_points(problem, points, field: str, allow_none: bool = True) -> np.ndarray | None:
    """Per-arm points of shape (n_arms, dim) as an array (m or m/s), else InputError naming ``field``."""
    if points is None:
        if allow_none:
            return None
        raise InputError(f"{field} is required")
    dim, n_arms = problem.target.dim, problem.robot.n_arms
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{field} must be {n_arms} points of {dim} numbers") from None
    if arr.shape != (n_arms, dim):
        raise InputError(f"{field} must have shape ({n_arms}, {dim}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{field} contains NaN or inf")
    return arr


def check_reach(problem, points: np.ndarray, field: str) -> None:
    """InputError if a point lies beyond its arm's reach from the arm's shoulder at t = 0
    (:meth:`rlocp.problem.Problem.check_reach` for any points)."""
    problem.check_reach(points, what=f"{field}: point")


def check_partition(problem, independent: Sequence[str], field: str, square: bool):
    """The layout of a partition, else InputError naming ``field``.

    ``square`` requires as many dependent velocities as reactionless rows, so that H̃bh^d of (11)
    is square.
    """
    if isinstance(independent, str) or not all(isinstance(n, str) for n in independent):
        raise InputError(f"{field} must be a tuple of task-velocity names")
    try:
        nm = NumericModel(problem.robot, tuple(independent))
    except InputError as exc:
        raise InputError(f"{field}: {exc}") from None
    na = len(problem.robot.base_angular)
    nd = len(nm.layout.dependent)
    if square and nd != na:
        raise InputError(f"{field}: eq. (11) needs exactly {na} dependent task velocit{'y' if na == 1 else 'ies'}, "
                         f"got {nd} (use strategy-a for fewer independent velocities)")
    if nd < na:
        raise InputError(f"{field}: needs at least {na} dependent task velocities, got {nd}")
    return nm


def check_start_regular(segment, q0: np.ndarray, threshold: float, field: str, what: str) -> None:
    """InputError if the start pose is singular for the first segment (its normalized index not
    :func:`rlocp.dynamics.singularity.is_regular`, or a matrix that cannot be inverted): the
    problem's start check (:func:`~rlocp.dynamics.singularity.start_singularity`) for the law of
    the planner's own first segment."""
    r = segment.evaluate(0.0, q0)
    if not (r.ok and is_regular(r.ratio, threshold)):
        raise InputError(f"{field}: the start pose is singular for {what}, so its dependent velocities cannot "
                         f"be solved from the reactionless constraint (10): {segment.irregularity(r, threshold)} "
                         f"(singularity_threshold)")


def check_integration(settings) -> None:
    """Validate the integrator fields every planner's settings carry."""
    m = settings.method
    thr = check_number(settings.singularity_threshold, f"{m}.singularity_threshold", allow_zero=True)
    if thr >= 1.0:
        raise InputError(f"{m}.singularity_threshold is a normalized index in [0, 1), got {thr:g}")
    check_number(settings.step, f"{m}.step")
    check_number(settings.sample_dt, f"{m}.sample_dt")
