"""Result objects shared by every method: they carry success, status and message, never hide failure."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Mapping

import numpy as np

#: Status strings used across rlocp.
STATUS_SUCCESS = "success"
STATUS_SINGULAR = "singular"       # a planner met a singularity (S below its threshold)
STATUS_SOLVER_FAILED = "solver-failed"  # the OCP's solver did not converge / infeasible
STATUS_MISSED = "missed"           # ran to T but missed the grapple tolerances
STATUS_COLLISION = "collision"     # captured within the tolerances, but a link penetrated the target

#: Statuses of a simulated plan that captured the target (``metrics["captured"]``): only
#: ``success`` is also collision-free.
CAPTURED_STATUSES = (STATUS_SUCCESS, STATUS_COLLISION)


#: Key prefixes of CasADi's per-function evaluation counters (:attr:`SolverStats.evaluations`).
EVALUATION_PREFIXES = ("t_wall_", "t_proc_", "n_call_")


@dataclass(frozen=True)
class SolverStats:
    """A method's solver statistics (``PlanResult.stats``; ``rlocp solve`` writes them as
    ``<method>/solver.json``). A field a method does not record is None; the OCPs' fields are in
    :data:`OCP_FIELDS` (their table in docs/ocp.md, "Result and solver statistics", is tested
    against it), the heuristic planners' in :data:`PLANNER_FIELDS`. Times in s (wall clock).

    Attributes
    ----------
    method : str
        OCP: the method's name.
    N, substeps, pieces : int
        OCP: the grid's intervals, the integrator substeps and the pieces per interval.
    return_status : str
        OCP: Ipopt's return status (its presence marks an NLP solve: :attr:`nlp`).
    iterations : int
        OCP: Ipopt's iteration count.
    objective, objective_at_guess : float
        OCP: the objective at the solution and at the guess, physical units.
    constraint_violation : float
        OCP: largest violation of the (scaled) constraints and bounds at the solution.
    t_solve, t_per_iteration : float
        OCP: Ipopt's wall time, and per iteration (None without iterations).
    t_setup, t_guess, t_template : float
        OCP: building the stage Functions, the guess (and any warm start run for it), the NLP
        template (0 when reused).
    template_reused : bool
        OCP: whether the process already had the template.
    t_solver_build, t_stagewise : float
        OCP: building the solver, and of that the stage-wise derivatives (None for ``graph``).
    compiled : bool
        OCP: whether a compiled library was used.
    solver_cache : str
        OCP: ``off``, ``process``, ``hit``, ``miss``, ``rebuilt``, ``no-compiler`` or ``compile-failed``.
    compiler_flags, library : str
        OCP, compiled only: the C compiler's flags and the library's path.
    t_codegen, t_compile : float
        OCP, compiled on a cache miss only: the C generation and compile times.
    derivatives : str
        OCP: ``stagewise`` or ``graph``.
    threads : int
        OCP: the threads of the interpreted maps.
    nx, ng, np : int
        OCP: decisions, constraint rows, parameters.
    constraints : dict
        OCP: rows per constraint block (``continuity``, ``reactionless``, ``clearance``...).
    constraint_blocks : list
        OCP: ``[name, rows]`` of every block, in the order of the constraint vector.
    evaluations : dict
        OCP: CasADi's evaluation times (wall and CPU, s) and call counts per function, under their
        own keys ``t_wall_*``, ``t_proc_*``, ``n_call_*`` (``nlp_f``, ``nlp_g``, ``nlp_grad``,
        ``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l``, ``callback_fun``); solver.json holds them flat.
    warm_start, warm_start_note : str
        OCP: the guess's source (``interpolation``, ``grid-continuation`` or a method name), and
        why a requested plan was not used (``""`` if it was).
    mu_init : float
        OCP: the barrier parameter μ₀ given to Ipopt (None: Ipopt's default).
    continuation : list of dict
        OCP: per coarse grid solved first: ``N``, ``return_status``, ``iterations``, ``t_solve``,
        ``t_solver_build``, ``t_template``.
    attempts : list of dict
        OCP: per attempt of the solve (the retry ladder): ``guess``, ``mu_strategy``,
        ``return_status``, ``iterations``, ``t_solve``, ``constraint_violation``.
    between_node_rounds : list of dict
        OCP: per re-solve with the nodes' bounds raised: ``dip`` (relative), ``return_status``,
        ``iterations``, ``t_solve``, ``t_solver_build``, ``solver_cache``.
    restarts : dict
        OCP with ``solver.restarts`` > 1: the multi-start's spread (:func:`rlocp.ocp.restarts.spread`):
        ``starts``, ``seed``, ``feasible``, ``distinct``, ``objective_min``/``_median``/``_max``,
        ``best``, ``skipped``, ``runs``.
    rate_bound_share : dict
        OCP: per joint riding its rate bound, the share of the plan's time.
    singularity_threshold : float
        The bound actually imposed: an OCP's on S (None without the bound), a heuristic planner's
        on the normalized index s.
    gjm_thresholds : list of float
        OCP: the GJM bounds imposed per arm (None without them).
    min_singularity_index : float
        The smallest S on the plan's grid.
    min_gjm_index : float
        OCP: the smallest GJM index on the plan's grid.
    torque_scale : float
        OCP: the torque rows' scale.
    rows_scaled_up : int
        OCP with ``normalize_rows``: how many constraint rows were scaled up.
    integrator : str
        Planner: the integrator's name.
    step, sample_dt : float
        Planner: the integrator step and the plan's sampling interval.
    n_steps : int
        Planner: the integrator steps taken.
    segments : list of str
        Planner: the label of each segment.
    segment_end_times : list of float
        Planner: when each segment ends.
    segment_end_errors : list of float
        Planner: each finished segment's distance from its targets at its end.
    end_error_tolerance : float
        Planner: the largest segment end error of a plan that is not ``missed``.
    min_normalized_singularity_index : float
        Planner: the smallest normalized index s on the plan.
    planned_position_error, planned_velocity_error : float
        Planner with grapple targets: the plan's distance from the grapple points at T, m and
        m/s, max over the arms.
    planned_position_errors, planned_velocity_errors : list of float
        The same per arm.
    wall_time : float
        Planner: its planning time.
    extras : dict
        Any other key a method recorded (method-specific, not part of this contract).
    nulls : frozenset of str
        The fields recorded as None (written as JSON null; an unset field is not written).
    """

    method: str | None = None
    N: int | None = None
    substeps: int | None = None
    pieces: int | None = None
    return_status: str | None = None
    iterations: int | None = None
    objective: float | None = None
    objective_at_guess: float | None = None
    constraint_violation: float | None = None
    t_solve: float | None = None
    t_per_iteration: float | None = None
    t_setup: float | None = None
    t_guess: float | None = None
    t_template: float | None = None
    template_reused: bool | None = None
    t_solver_build: float | None = None
    t_stagewise: float | None = None
    compiled: bool | None = None
    solver_cache: str | None = None
    compiler_flags: str | None = None
    library: str | None = None
    t_codegen: float | None = None
    t_compile: float | None = None
    derivatives: str | None = None
    threads: int | None = None
    nx: int | None = None
    ng: int | None = None
    np: int | None = None
    constraints: dict | None = None
    constraint_blocks: list | None = None
    evaluations: dict | None = None
    warm_start: str | None = None
    warm_start_note: str | None = None
    mu_init: float | None = None
    continuation: list | None = None
    attempts: list | None = None
    between_node_rounds: list | None = None
    restarts: dict | None = None
    rate_bound_share: dict | None = None
    singularity_threshold: float | None = None
    gjm_thresholds: list | None = None
    min_singularity_index: float | None = None
    min_gjm_index: float | None = None
    torque_scale: float | None = None
    rows_scaled_up: int | None = None
    integrator: str | None = None
    step: float | None = None
    sample_dt: float | None = None
    n_steps: int | None = None
    segments: list | None = None
    segment_end_times: list | None = None
    segment_end_errors: list | None = None
    end_error_tolerance: float | None = None
    min_normalized_singularity_index: float | None = None
    planned_position_error: float | None = None
    planned_velocity_error: float | None = None
    planned_position_errors: list | None = None
    planned_velocity_errors: list | None = None
    wall_time: float | None = None
    extras: dict = field(default_factory=dict)
    nulls: frozenset = field(default=frozenset(), repr=False)

    @classmethod
    def from_mapping(cls, stats: Mapping | None) -> SolverStats:
        """The statistics of a mapping (a method's dict, or a ``solver.json`` read back): the
        documented keys into their fields, CasADi's counters into :attr:`evaluations`, every other
        key into :attr:`extras`. A :class:`SolverStats` is returned as it is."""
        if isinstance(stats, SolverStats):
            return stats
        known, evaluations, extras = {}, {}, {}
        for key, value in (stats or {}).items():
            if key in _FIELDS:
                known[key] = value
            elif key.startswith(EVALUATION_PREFIXES):
                evaluations[key] = value
            else:
                extras[key] = value
        nulls = frozenset(k for k, v in known.items() if v is None)
        return cls(**known, evaluations=evaluations or None, extras=extras, nulls=nulls)

    def to_dict(self) -> dict:
        """The statistics as the flat, JSON-serializable mapping that ``solver.json`` holds (the
        inverse of :meth:`from_mapping`)."""
        out = {k: getattr(self, k) for k in _FIELDS if getattr(self, k) is not None or k in self.nulls}
        out.update(self.evaluations or {})
        out.update(self.extras)
        return out

    @property
    def empty(self) -> bool:
        """True if the method recorded nothing (``rlocp solve`` then writes no ``solver.json``)."""
        return not self.to_dict()

    @property
    def nlp(self) -> bool:
        """True for the statistics of an NLP solve (an OCP's: Ipopt's ``return_status`` recorded)."""
        return self.return_status is not None


#: Names of the documented fields (every field but ``extras``, ``nulls``, ``evaluations``).
_FIELDS = tuple(f.name for f in fields(SolverStats) if f.name not in ("extras", "nulls", "evaluations"))
#: The fields a heuristic planner records (:mod:`rlocp.planners`); with ``evaluations``, the rest are the OCPs'.
PLANNER_FIELDS = ("integrator", "step", "sample_dt", "n_steps", "segments", "segment_end_times",
                  "segment_end_errors", "end_error_tolerance", "min_normalized_singularity_index",
                  "planned_position_error", "planned_velocity_error", "planned_position_errors",
                  "planned_velocity_errors", "wall_time")
#: The fields an OCP records (docs/ocp.md's table); ``singularity_threshold`` and ``min_singularity_index``
#: are also a planner's.
OCP_FIELDS = tuple(k for k in _FIELDS if k not in PLANNER_FIELDS) + ("evaluations",)


@dataclass
class PlanResult:
    """A planned trajectory from any method (heuristic planner or OCP).

    Attributes
    ----------
    method : str
        Registry name of the method (``"task-level"``, ``"ocp"``...).
    success : bool
        True if the method ran to T without failure.
    status : str
        One of the ``STATUS_*`` strings.
    message : str
        Human-readable reason, one line.
    t : ndarray, shape (K,)
        Sample times in s, increasing, from 0 to T (or to the failure time).
    q : ndarray, shape (K, nq)
        Configurations (base on its manifold, then φ).
    v : ndarray, shape (K, nv)
        Generalized velocities (Pinocchio's root velocity in the base frame, then φ̇).
    task_velocities : ndarray, shape (K, m)
        EE task velocities (planar: vx, vy, ω per arm) in world axes.
    singularity_index : ndarray, shape (K,)
        S (14) of the problem's partition along the plan.
    failure_time : float or None
        Time of failure in s (for instance where S fell below its threshold), else None.
    tau_ff : ndarray, shape (K, n), optional
        Feedforward joint torques in N·m (the OCP's), else None.
    stats : SolverStats
        The solver statistics; a mapping given here (a method's dict of them) is converted by
        :meth:`SolverStats.from_mapping`.
    """

    method: str
    success: bool
    status: str
    message: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    task_velocities: np.ndarray
    singularity_index: np.ndarray
    failure_time: float | None = None
    tau_ff: np.ndarray | None = None
    stats: SolverStats = field(default_factory=SolverStats)

    def __post_init__(self):
        if not isinstance(self.stats, SolverStats):
            self.stats = SolverStats.from_mapping(self.stats)

    def arrays(self) -> dict[str, np.ndarray]:
        """The array fields, for ``np.savez`` (``plan.npz``)."""
        out = {k: getattr(self, k) for k in ("t", "q", "v", "task_velocities", "singularity_index")}
        if self.tau_ff is not None:
            out["tau_ff"] = self.tau_ff
        return out
