"""Settings of closed-loop execution: the true plant's errors, the estimate's errors, the loop.

Every magnitude is the half-width of a uniform draw: an error field ``x`` draws ``ε ~ U(−x, x)``
(relative fields are fractions: 0.05 is ±5 %). All draws come from one seeded generator
(:func:`rlocp.closedloop.errors.draw_errors`). docs/closed-loop.md describes the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from rlocp.errors import InputError

#: The controllers of :class:`ClosedLoopSettings`.
CONTROLLERS = ("pd", "computed-torque")

#: Estimate error fields that only a :class:`~rlocp.models.tumbling.TumblingTarget` has.
TUMBLING_ONLY = ("inertia_ratios", "velocity")


def _check_magnitude(owner: str, name: str, val) -> None:
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val < 0:
        raise InputError(f"{owner}.{name} must be a finite number ≥ 0, got {val!r}")


@dataclass(frozen=True)
class PlantErrors:
    """How the true robot differs from the planning model (per link, the base included)."""

    mass: float = 0.0
    """Relative error of every body's mass (fraction; 0.05: ±5 %)."""
    inertia: float = 0.0
    """Relative error of every body's rotational inertia about its CoM (fraction, one factor per body)."""
    com: float = 0.0
    """Error of every body's centre of mass, m, per axis."""
    encoder_noise: float = 0.0
    """Joint encoder noise on the measured state the replanner sees: angles (rad) and rates (rad/s), per joint."""
    torque_limit: float | None = None
    """Saturation of every joint torque, N·m (None: unlimited)."""

    def validate(self) -> None:
        """Raise :class:`InputError` naming the first bad field."""
        for name in ("mass", "inertia", "com", "encoder_noise"):
            _check_magnitude("plant_errors", name, getattr(self, name))
        if self.mass >= 1 or self.inertia >= 1:
            raise InputError("plant_errors.mass and plant_errors.inertia must be below 1 (a fraction)")
        if self.torque_limit is not None:
            _check_magnitude("plant_errors", "torque_limit", self.torque_limit)
            if self.torque_limit == 0:
                raise InputError("plant_errors.torque_limit must be positive (or None)")


@dataclass(frozen=True)
class EstimateErrors:
    """Errors of the target estimate re-issued every ``estimate_period``.

    Each run draws one error per field (a bias, as an estimator's); the estimate issued at ``t``
    carries it times ``exp(−t / convergence_time)``.
    """

    omega: float = 0.0
    """Relative error of the angular velocity (fraction, per component)."""
    attitude: float = 0.0
    """Attitude error, rad, per axis (planar: about z)."""
    center: float = 0.0
    """Error of the centre position, m, per axis."""
    velocity: float = 0.0
    """Error of the centre's velocity, m/s, per axis."""
    inertia_ratios: float = 0.0
    """Relative error of each principal moment (fraction; TumblingTarget only)."""
    convergence_time: float | None = None
    """Time constant of the errors' decay, s (None: they do not shrink)."""

    def validate(self, target=None) -> None:
        """Raise :class:`InputError` naming the first bad field (or one the ``target`` does not have)."""
        for f in fields(self):
            if f.name != "convergence_time":
                _check_magnitude("estimate_errors", f.name, getattr(self, f.name))
        if self.convergence_time is not None:
            _check_magnitude("estimate_errors", "convergence_time", self.convergence_time)
            if self.convergence_time == 0:
                raise InputError("estimate_errors.convergence_time must be positive (or None)")
        if target is not None and type(target).__name__ != "TumblingTarget":
            for name in TUMBLING_ONLY:
                if getattr(self, name):
                    raise InputError(f"estimate_errors.{name}: the target ({type(target).__name__}) has no such field "
                                     "(a Target has no inertia and a fixed centre)")

    def scale(self, t: float) -> float:
        """The factor of the errors in the estimate issued at ``t`` (s)."""
        return 1.0 if self.convergence_time is None else math.exp(-t / self.convergence_time)


@dataclass(frozen=True)
class ClosedLoopSettings:
    """Settings of :func:`rlocp.closedloop.execute` (docs/closed-loop.md)."""

    estimate_period: float = 1.0
    """Time between two target estimates, s."""
    replan_budget: float = 0.5
    """Wall-clock budget of one replan, s; the correction starts this long after its estimate, and a
    replan that takes longer is discarded (a deadline miss)."""
    min_horizon: float = 2.0
    """No replan whose correction would start less than this before T, s."""
    replan: bool = True
    """Replan at every estimate (False: open-loop execution of the t = 0 plan)."""
    controller: str = "pd"
    """``"pd"``: the paper's PD law (13) plus the plan's own feedforward; ``"computed-torque"``: PD plus
    the planning model's free-floating inverse dynamics on the reference."""
    iterations: int = 3
    """Gauss–Newton iterations of one replan (count)."""
    threshold: float = 0.1
    """A dead band: a replan is skipped when the predicted terminal errors are below this fraction of
    the problem's tolerances (dimensionless). Below it, a correction's own tracking lag costs more than
    it gains (docs/closed-loop.md)."""
    plant_errors: PlantErrors = field(default_factory=PlantErrors)
    """The true plant's errors."""
    estimate_errors: EstimateErrors = field(default_factory=EstimateErrors)
    """The target estimate's errors."""

    def validate(self, problem=None) -> None:
        """Raise :class:`InputError` naming the first bad field."""
        for name in ("estimate_period", "replan_budget", "min_horizon", "threshold"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
                raise InputError(f"closed_loop.{name} must be a positive number, got {val!r}")
        if self.controller not in CONTROLLERS:
            raise InputError(f"closed_loop.controller must be one of {', '.join(CONTROLLERS)}, not {self.controller!r}")
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 1:
            raise InputError(f"closed_loop.iterations must be a positive integer, got {self.iterations!r}")
        if not isinstance(self.plant_errors, PlantErrors) or not isinstance(self.estimate_errors, EstimateErrors):
            raise InputError("closed_loop.plant_errors and estimate_errors must be PlantErrors and EstimateErrors")
        self.plant_errors.validate()
        self.estimate_errors.validate(problem.target if problem is not None else None)
        if problem is not None and self.estimate_period > float(problem.T):
            raise InputError(f"closed_loop.estimate_period ({self.estimate_period:g} s) is longer than T "
                             f"({float(problem.T):g} s)")
