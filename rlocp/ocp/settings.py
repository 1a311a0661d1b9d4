"""Settings of the reactionless capture OCPs (`ocp` and `ocp-reduced`).

Both transcriptions share :class:`OcpSettings`; :class:`OcpReducedSettings` only changes the
registry name and a few defaults. :class:`OcpSettings` holds the formulation (the transcription's
grid, the physics' bounds, margins and clearance: what the plan must satisfy); two nested objects
hold how it is solved and built, and do not change the NLP:
``OcpSettings(N=25, solver=SolverSettings(ipopt_options=...), build=BuildSettings(compiled=False))``.

- :class:`SolverSettings` (``.solver``): Ipopt's options, the initial guess (warm start, grid
  continuation), the retry ladder, its time budget and the multi-start.
- :class:`BuildSettings` (``.build``): how the NLP's derivatives are built, compiled to C and
  evaluated (threads); the environment fills what they leave open (:mod:`rlocp.runtime`).

``between_node_rounds`` stays with the formulation: its re-solves raise the nodes' singularity
thresholds, so it decides which bounds the plan satisfies between the nodes. ``normalize_rows``
stays too: it scales the NLP's constraint rows, a part of the template that is built once.

Every field has a default, so a problem that does not configure an OCP still runs. The settings
are frozen; mappings given by the user (objective weights, Ipopt options) are stored as sorted
tuples of pairs, so nothing mutable hides in a default. A field given at the old flat place
(``OcpSettings(ipopt_options=...)``) is refused in one line that names its new place.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace
from types import MappingProxyType
from typing import Any, ClassVar, Mapping

from rlocp.errors import InputError
from rlocp.runtime import RuntimeConfig, current

#: Objective terms and what they integrate over [0, T]: ‖τ‖² (N²·m²·s), ‖φ̈‖² (rad²/s³), ‖φ⃛‖² (rad²/s⁵),
#: ‖φ̇‖² (rad²/s).
OBJECTIVE_TERMS = ("energy", "acceleration", "jerk", "rate")

#: Ipopt options every solve gets unless the settings override them. ``mumps_mem_percent`` is
#: MUMPS's workspace beyond its estimate (Ipopt's default 1000 %; Ipopt doubles it and factorizes
#: again if MUMPS runs short). It changes no iterate; the tenfold workspace cost system time in every
#: factorization: warm, the dual xArm7's ``ocp-reduced`` took 9.46 s against 10.17 s and the planar
#: N = 400 grid 7.85 s against 9.63 s (docs/notes/ocp-measurements.md,
#: "The first grid's slow start").
DEFAULT_IPOPT_OPTIONS = (("print_level", 0), ("max_iter", 1000), ("tol", 1e-8),
                         ("constr_viol_tol", 1e-9), ("acceptable_tol", 1e-6),
                         ("max_cpu_time", 600.0), ("mumps_mem_percent", 100))

#: Ipopt options added when the guess is a plan (a warm start), unless the settings set them. With
#: Ipopt's default μ₀ = 0.1 the barrier first pushed the full transcription far from the reduced
#: optimum (262 iterations at N = 100); with 1e-4, 14 iterations to the same optimum
#: (docs/notes/ocp-measurements.md, "ocp: full dynamics").
WARM_START_IPOPT_OPTIONS = (("mu_init", 1e-4),)

#: Ipopt options that replace those when the guess is the same method's optimum on another grid
#: (the grid continuation, a refinement study), unless the settings set them. From the N = 25
#: optimum, the N = 50 solves of the five planar problems took 16, 13, 14, 14 and 11 iterations
#: instead of 19, 22, 23, 23 and 11, to the same optima
#: (docs/notes/ocp-measurements.md, "Compiler flags by size").
REFINE_IPOPT_OPTIONS = (("mu_init", 1e-5),)


def _pairs(value, name: str) -> tuple[tuple[str, Any], ...]:
    """A mapping or a sequence of (key, value) pairs as a sorted tuple of pairs."""
    if isinstance(value, (Mapping, MappingProxyType)):
        items = list(value.items())
    else:
        try:
            items = [(k, v) for k, v in value]
        except (TypeError, ValueError):
            raise InputError(f"{name} must be a mapping or a sequence of (name, value) pairs") from None
    keys = [k for k, _ in items]
    if len(set(keys)) != len(keys):
        raise InputError(f"{name} names an option twice")
    if not all(isinstance(k, str) for k in keys):
        raise InputError(f"{name} keys must be strings")
    return tuple(sorted(items))


def _finite(value, name: str, positive: bool = False, nonneg: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise InputError(f"{name} must be positive, got {value!r}")
    if nonneg and value < 0:
        raise InputError(f"{name} must be non-negative, got {value!r}")


def _moved_fields() -> dict[str, str]:
    """The fields that moved from :class:`OcpSettings` into its nested settings: name → new place."""
    return {**{f.name: f"solver.{f.name}" for f in fields(SolverSettings)},
            **{f.name: f"build.{f.name}" for f in fields(BuildSettings)}}


def _keywords_checked(cls):
    """Make ``cls(...)`` (and ``dataclasses.replace``) refuse an unknown keyword in one line, naming
    the new place of a field that moved out of :class:`OcpSettings`."""
    init = cls.__init__

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        known = {f.name for f in fields(cls)}
        for key in kwargs:
            if key not in known:
                moved = _moved_fields().get(key) if "solver" in known else None
                where = f": it is {cls.__name__}.{moved} now" if moved else ""
                raise InputError(f"{cls.__name__} has no field {key!r}{where}")
        init(self, *args, **kwargs)

    cls.__init__ = __init__
    return cls


def _integer(value, name: str, least: int, none: bool = True) -> None:
    if not (none and value is None) and (isinstance(value, bool) or not isinstance(value, int) or value < least):
        raise InputError(f"{name} must be {'None or ' * none}an integer of at least {least}, got {value!r}")


@_keywords_checked
@dataclass(frozen=True)
class SolverSettings:
    """How Ipopt solves an OCP (``OcpSettings.solver``): its options, the initial guess, the retry
    ladder and the time budget. None of them changes the NLP; they choose the path to its optimum."""

    ipopt_options: tuple = ()
    """Ipopt options as (name, value) pairs or a mapping; they override ``DEFAULT_IPOPT_OPTIONS``."""
    warm_start: str | None = "default"
    """Registry name of a method whose plan is the initial guess (run with the problem's settings
    for it, or its defaults): a heuristic such as ``"strategy-a"``, or ``"ocp-reduced"`` (the
    default of ``ocp``: the full dynamics then start from the reduced optimum, torques included).
    ``"default"`` (the default) is the method's own, set when the :class:`OcpSettings` is built:
    ``"ocp-reduced"`` for ``ocp``, None for ``ocp-reduced``.
    It is resolved once, by :func:`rlocp.registry.resolve_warm_start`. An unknown name is an input
    error. If it is None, or its plan fails or does not cover [0, T], the guess is the
    interpolation of :func:`rlocp.ocp.transcription.guess.interpolation_guess`. A heuristic plan
    that leaves the feasible side of a singularity bound makes a poor guess (docs/ocp.md,
    "Guesses, warm start and grid continuation")."""
    coarse_N: int | None = 25
    """Grid continuation: when the guess is the interpolation and N > ``coarse_N``, solve first at
    ``coarse_N``, then at twice that and so on below N, each grid starting from the previous
    solution, and start N from the last. None turns it off. On problems/spinning.py (reduced)
    it took 9 s to N = 50 against 36 s directly, and 25 s to N = 200, where the direct solve
    did not converge in 150 s (docs/notes/ocp-measurements.md, "Warm start and guesses")."""
    retry: bool = True
    """On a failed solve, try again from other guesses and with the adaptive barrier (the retry
    ladder of :mod:`rlocp.ocp.ladder`: the interpolation, the caller's fallback plans, then
    ``mu_strategy = adaptive``), each attempt recorded in the statistics' ``attempts``."""
    time_budget: float = 600.0
    """Wall time for all the attempts of one solve, s: no attempt starts after it, and each gets
    at most the time left (Ipopt's ``max_cpu_time``, rounded up to 10 s). The grid continuation's
    coarse solves and the warm start's method come before it."""
    restarts: int = 1
    """Multi-start: solves from this many guesses, the best feasible optimum kept (:mod:`rlocp.ocp.restarts`)."""
    restart_seed: int = 0
    """Seed of the multi-start's bumped guesses: the same seed, the same guesses and record."""

    def __post_init__(self):
        object.__setattr__(self, "ipopt_options", _pairs(self.ipopt_options, "ipopt_options"))

    def ipopt(self, warm: bool = False, refine: bool = False) -> dict[str, Any]:
        """The Ipopt options to pass: defaults (and, for a ``warm`` start,
        ``WARM_START_IPOPT_OPTIONS``; for a ``refine`` start, from the same method's optimum on
        another grid, ``REFINE_IPOPT_OPTIONS``) updated by ``ipopt_options``."""
        out = dict(DEFAULT_IPOPT_OPTIONS)
        if warm or refine:
            out.update(dict(WARM_START_IPOPT_OPTIONS))
        if refine:
            out.update(dict(REFINE_IPOPT_OPTIONS))
        out.update(dict(self.ipopt_options))
        return out

    def validate(self, method: str | None = None) -> None:
        """Check every field; raise :class:`InputError` with a one-line message naming it.

        Parameters
        ----------
        method : str, optional
            Registry name of the method these settings belong to (a warm start may not name it).
        """
        tag = f"{method or 'ocp'} settings: solver"
        for k, v in self.ipopt_options:
            if isinstance(v, float) and math.isnan(v):
                raise InputError(f"{tag}: Ipopt option {k} is NaN")
        _finite(self.time_budget, f"{tag}.time_budget", positive=True)
        _integer(self.restarts, f"{tag}.restarts", 1, none=False)
        _integer(self.restart_seed, f"{tag}.restart_seed", 0, none=False)
        if not isinstance(self.retry, bool):
            raise InputError(f"{tag}.retry must be True or False")
        _integer(self.coarse_N, f"{tag}.coarse_N", 2)
        if self.warm_start is not None:
            if not isinstance(self.warm_start, str):
                raise InputError(f"{tag}.warm_start must be a method name or None")
            if self.warm_start == "default":
                return  # the method's own, set by OcpSettings
            if self.warm_start == method:
                raise InputError(f"{tag}.warm_start names {method} itself")
            from rlocp.registry import get_method  # noqa: PLC0415
            try:
                get_method(self.warm_start)
            except InputError as exc:
                raise InputError(f"{tag}.warm_start: {exc}") from None


@_keywords_checked
@dataclass(frozen=True)
class BuildSettings:
    """How an OCP's NLP is built and evaluated (``OcpSettings.build``): its derivatives, the C
    compilation and the threads. What they leave open (None) the process's runtime configuration
    fills (:mod:`rlocp.runtime`). All of them reach the same optimum, to round-off."""

    derivatives: str | None = None
    """How the constraint Jacobian and the Hessian of the Lagrangian are built: ``"stagewise"``,
    one SX Jacobian and Hessian per stage Function mapped over the grid (:mod:`rlocp.ocp.nlp.stagewise`;
    the NLP itself is not expanded), or ``"graph"``, CasADi's derivatives of the whole NLP (expanded
    to one SX graph with ``expand``). Both are exact, to round-off. None (the default): stage-wise
    for every robot. On the dual UR5 ``ocp-reduced`` took 17 s and 0.34 GB from scratch against
    93 s and 5.1 GB; on the compiled planar spinning problem at N = 100 an iteration cost 65
    against 91 ms (docs/notes/ocp-measurements.md, "Stage-wise derivatives"). Until the lifted S bound,
    planar robots kept the graph, because the stationary problem's ``ocp`` at N = 50 stalled with
    stage-wise derivatives; with the lifted bound it converges at N = 40, 50 and 60."""
    expand: bool = True
    """Interpreted solver with ``derivatives="graph"``: expand the MX NLP into one SX graph before solving.
    Slower to build, faster per iteration; both reach the same optimum by different round-off
    paths (docs/notes/ocp-measurements.md, "The MX graph and the SX expansion")."""

    compiled: bool | None = None
    """Generate C for the NLP and its derivatives, compile it and cache the library on disk
    (:mod:`rlocp.ocp.nlp.compiled`; ``$RLOCP_CACHE_DIR`` moves the cache). None (the default)
    compiles every robot, once per robot, grid and structural settings; the environment's
    ``RLOCP_COMPILE`` narrows that: ``0`` never compiles, ``planar`` only planar robots. A
    spatial robot's first solve then takes the compile (the dual xArm7's ``ocp-reduced``: 2 min
    on this 2-core machine), and every later one a third of the interpreted time per iteration
    (docs/notes/ocp-measurements.md, "Derivatives that scale, continued"). Without a working compiler the
    interpreted solver is used after one warning."""
    compiler_flags: str | None = None
    """Flags of the C compiler for ``compiled`` (besides ``-shared -fPIC``). None (the default):
    ``$RLOCP_COMPILER_FLAGS`` if set, else -O2 for small stage Functions (the planar paper model)
    and -O0 for large ones (the spatial dual arms), by
    :func:`rlocp.ocp.nlp.compiled.resolve_flags`. On the planar spinning problem -O2 made the
    evaluations about 4× faster (N = 50 × 4: 0.39 → 0.10 s in 19 iterations) for 13 s more of gcc;
    on a spatial arm pair it would add minutes to the first solve (docs/notes/ocp-measurements.md,
    "Compiler flags by size")."""
    threads: int | None = None
    """Threads that evaluate the mapped stage-wise Jacobians and Hessians of an interpreted solver
    (CasADi's ``map(K, "thread", threads)``); the compiled path evaluates them in one thread. None
    (the default): ``$RLOCP_THREADS``, else the CPUs this process may use, at most
    :data:`MAX_THREADS`. On the dual xArm7 at N = 25 × 4, two threads took Ipopt from 40.8 to 25.3 s
    (the Hessian 27.6 → 14.6 s) on the idle 2-core machine, to the same iterates
    (docs/notes/ocp-measurements.md, "The grasping tip's radius").
    A sweep's workers run with one thread each."""

    def use_derivatives(self) -> str:
        """``derivatives``, or ``"stagewise"`` for None (see ``derivatives``)."""
        return self.derivatives if self.derivatives is not None else "stagewise"

    def use_compiled(self, problem=None, runtime: RuntimeConfig | None = None) -> bool:
        """Whether to compile: ``compiled``; for None, any ``problem``'s robot, as the runtime
        configuration (default :func:`rlocp.runtime.current`, ``$RLOCP_COMPILE``) allows."""
        if self.compiled is not None:
            return bool(self.compiled)
        runtime = runtime or current()
        return problem is not None and runtime.compiles(problem.robot.planar)

    def use_threads(self, runtime: RuntimeConfig | None = None) -> int:
        """``threads``, or for None the runtime configuration's (default :func:`rlocp.runtime.current`:
        ``$RLOCP_THREADS``, else the CPUs this process may use, at most
        :data:`rlocp.runtime.MAX_THREADS`)."""
        if self.threads is not None:
            return int(self.threads)
        return (runtime or current()).default_threads()

    def use_flags(self, runtime: RuntimeConfig | None = None) -> str | None:
        """``compiler_flags``, or for None the runtime configuration's (``$RLOCP_COMPILER_FLAGS``);
        None still: chosen by the NLP's size (:func:`rlocp.ocp.nlp.compiled.resolve_flags`)."""
        if self.compiler_flags is not None:
            return self.compiler_flags
        return (runtime or current()).compiler_flags

    def validate(self, method: str | None = None) -> None:
        """Check every field; raise :class:`InputError` with a one-line message naming it.

        Parameters
        ----------
        method : str, optional
            Registry name of the method these settings belong to (named in the message).
        """
        tag = f"{method or 'ocp'} settings: build"
        if self.compiled is not None and not isinstance(self.compiled, bool):
            raise InputError(f"{tag}.compiled must be True, False or None, got {self.compiled!r}")
        if self.derivatives not in (None, "stagewise", "graph"):
            raise InputError(f"{tag}.derivatives must be None, 'stagewise' or 'graph', got {self.derivatives!r}")
        if not isinstance(self.expand, bool):
            raise InputError(f"{tag}.expand must be True or False, got {self.expand!r}")
        if self.compiler_flags is not None and not isinstance(self.compiler_flags, str):
            raise InputError(f"{tag}.compiler_flags must be None or a string such as '-O1', "
                             f"got {self.compiler_flags!r}")
        _integer(self.threads, f"{tag}.threads", 1)


@_keywords_checked
@dataclass(frozen=True)
class OcpSettings:
    """Settings of the full-dynamics transcription ``ocp`` (also the base of ``ocp-reduced``).

    Bounds are given as ``(lower, upper)`` pairs; ``None`` for one side means unbounded. The
    solver's and the build's settings are the nested ``solver`` and ``build`` (module docstring).
    """

    method: ClassVar[str] = "ocp"
    #: The warm start that ``SolverSettings(warm_start="default")`` stands for.
    default_warm_start: ClassVar[str | None] = "ocp-reduced"

    N: int = 50
    """Number of shooting intervals (nodes carry the singularity and clearance bounds) on [0, T].
    For ``ocp`` 50 with 4 pieces, as ``ocp-reduced``: (3b) every 0.6 s at T = 120 s. With 100
    intervals of 2 pieces (the same spacing) the re-simulated max |ω_base| on problems/spinning.py
    was 2.1e-5 rad/s against 1e-5 aimed at (docs/notes/ocp-measurements.md,
    "The transcriptions since issue 9")."""
    substeps: int = 4
    """Pieces per interval, each its own shooting interval with a constant acceleration; (3b)
    holds at every piece boundary and RNEA (torques, unactuated base) at every piece midpoint."""
    midpoint_reactionless: bool | None = None
    """Also impose (3b) at every piece's midpoint, and give each piece a constant jerk along its
    na momentum directions (the rows of H̃bm at the guess) for the na degrees of freedom that
    takes: (3b) then holds at three points of each piece instead of two, and the momentum the
    plan carries between them falls from second to third order in the piece length. Without the
    jerk, (3b) at the midpoint over-constrains the quadratic piece (docs/ocp.md, "Between the
    nodes"). None (the default): on for planar robots, off for spatial ones, where the dual UR5's
    ``ocp-reduced`` at N = 25 did not converge with it in 1000 iterations and its base rates were
    8e-8 rad/s without it."""
    output_dt: float = 0.1
    """Largest sample step of the returned plan, s: each interval is re-integrated with its
    optimal control in ``ceil(h/output_dt)`` RK4 steps, so the simulator's interpolation of the
    plan and its zero-order-hold feedforward follow the optimal trajectory closely."""
    objective: str | tuple = "energy"
    """``"energy"`` (∫‖τ‖² dt, N²·m²·s), ``"acceleration"`` (∫‖φ̈‖² dt), ``"jerk"`` (∫‖φ⃛‖² dt),
    ``"rate"`` (∫‖φ̇‖² dt, rad²/s), or weights of a sum, as pairs or a mapping, e.g.
    ``(("energy", 1.0), ("jerk", 1e3))``."""
    torque_bounds: tuple[float | None, float | None] = (-10.0, 10.0)
    """Joint torque bounds, N·m, for every joint."""
    joint_velocity_bounds: tuple[float | None, float | None] = (-0.2, 0.2)
    """Joint rate bounds φ̇, rad/s, for every joint."""
    singularity_bound: bool = True
    """Impose S(H̃bh^d) ≥ ``singularity_threshold`` (14) for the problem's partition at every node."""
    singularity_threshold: float | None = None
    """Lower bound on S of H̃bh^d, in S's own units (which depend on the robot: 59 at the paper's
    start pose, 0.016 on the dual UR5). None (the default): ``bound_fraction`` × S at the start
    pose, so the default fits any robot."""
    lift_singularity: bool = True
    """Impose the S bound through a lifted variable per node, ``Z = Jg⁺·E_d`` with the equality
    ``G(q)·Z = B(q)`` (:func:`rlocp.dynamics.singularity.lifted_singularity`), instead of the
    symbolic inverse of Jg, whose poles make S a rational function of q. From the interpolation
    at N = 25 × 4, ``ocp-reduced`` on the paper's problems took 83 against 122 iterations
    (spinning), 91 against 175 (intermediate), 56 against 76 (stationary) and 98 against 100
    (fast_spin); docs/notes/ocp-measurements.md ("The lifted singularity bound")."""
    gjm_bound: bool = True
    """Impose sqrt(det(Jg_i Jg_iᵀ)) ≥ ``gjm_threshold`` for each arm's GJM at every node."""
    gjm_threshold: float | None = None
    """Lower bound on each arm's GJM index (planar: |det Jg_i|, m²; 0.65 at the paper's start).
    None (the default): ``bound_fraction`` × that arm's index at the start pose."""
    bound_fraction: float = 0.01
    """Scale-free default of both singularity bounds: this fraction of the start pose's index
    (on the paper's problems S ≥ 0.59 and GJM ≥ 0.0065; docs/ocp.md, "The problem")."""
    between_node_rounds: int = 3
    """Most re-solves that hold the singularity bounds between the nodes: where the plan's S or
    a GJM index dips below its bound between two nodes, the two nodes' thresholds rise by 1.25 ×
    the dip and the OCP solves again from its solution (:mod:`rlocp.ocp.between`). 0 holds the
    bounds at the nodes only."""
    clearance: bool = True
    """Impose a minimum distance between every arm link segment and the target disc at every node."""
    clearance_margin: float = 0.02
    """Minimum clearance between a link segment and the target's surface, m."""
    joint_limit_margin: float = 0.01
    """Distance kept from each joint's position limits (``Robot.phi_limits``), rad: the plan's
    angles at the piece boundaries stay in ``[lower + margin, upper − margin]`` (or no closer than
    the start pose, where it is closer). The bounds hold at the boundaries only; between them φ
    is quadratic, and the simulator's PD tracking adds its error. With the bare limits the
    xArm7 pair's plan overshot a limit it rode by 1.6e-4 rad between two boundaries, where the
    simulator allows 1e-6 rad (docs/spatial-problems.md). No effect on unlimited joints."""
    orientation_tolerance: float | None = None
    """If set, at T each EE's approach axis must be within this angle of the inward grapple
    normal, rad; None leaves the orientation free."""
    approach_axis: tuple[float, float, float] | None = None
    """EE-frame axis that must point into the target for ``orientation_tolerance`` (and that the
    spatial initial guess turns towards the inward normal). None (the default) follows the tool:
    the direction of each arm's last link, from its last joint origin to the EE, in the EE frame
    at the start pose (x for the paper's model, z for a UR ``tool0``)."""
    normalize_rows: bool = False
    """Scale up constraint rows whose gradient norm at the guess is below 1 (Ipopt only scales
    down); tried for the full transcription's attitude rows, it did not make Ipopt converge."""
    hold_attitude: bool = False
    """Full transcription: also hold the base attitude at its start value at every node (bounds).
    Off by default: with (3b) at the nodes it is a nearly repeated constraint (each interval's
    torques move the base's angle and rate through one scalar to first order), the constraint
    Jacobian's smallest singular values fall to 1e-6 and Ipopt stalls
    (docs/notes/ocp-measurements.md, "Why the full transcription did not converge before")."""
    solver: SolverSettings = SolverSettings()
    """How Ipopt solves it: options, initial guess, retries, time budget (:class:`SolverSettings`)."""
    build: BuildSettings = BuildSettings()
    """How the NLP is built and evaluated: derivatives, C compilation, threads (:class:`BuildSettings`)."""

    def __post_init__(self):
        if not isinstance(self.objective, str):
            object.__setattr__(self, "objective", _pairs(self.objective, "objective"))
        if isinstance(self.solver, SolverSettings) and self.solver.warm_start == "default":
            object.__setattr__(self, "solver", replace(self.solver, warm_start=self.default_warm_start))

    # --- derived --------------------------------------------------------------------
    def objective_weights(self) -> dict[str, float]:
        """The objective as ``{term: weight}``."""
        if isinstance(self.objective, str):
            return {self.objective: 1.0}
        return dict(self.objective)

    def use_midpoint(self, robot) -> bool:
        """``midpoint_reactionless``, or for None whether ``robot`` is planar (see there)."""
        if self.midpoint_reactionless is not None:
            return bool(self.midpoint_reactionless)
        return bool(robot.planar)

    # --- checks ---------------------------------------------------------------------
    def validate(self, problem=None) -> None:
        """Check every field; raise :class:`InputError` with a one-line message naming it.

        Parameters
        ----------
        problem : Problem, optional
            Needed for nothing yet but accepted, as :meth:`rlocp.problem.Problem.validate` passes it.
        """
        tag = f"{self.method} settings"
        for name in ("N", "substeps"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int):
                raise InputError(f"{tag}: {name} must be an integer, got {val!r}")
        if self.N < 2:
            raise InputError(f"{tag}: N must be at least 2, got {self.N}")
        if self.substeps < 1:
            raise InputError(f"{tag}: substeps must be at least 1, got {self.substeps}")
        weights = self.objective_weights()
        for term, w in weights.items():
            if term not in OBJECTIVE_TERMS:
                raise InputError(f"{tag}: unknown objective term {term!r} (known: {', '.join(OBJECTIVE_TERMS)})")
            _finite(w, f"{tag}: objective weight of {term}", nonneg=True)
        if not any(w > 0 for w in weights.values()):
            raise InputError(f"{tag}: the objective needs a positive weight")
        for name in ("torque_bounds", "joint_velocity_bounds"):
            val = getattr(self, name)
            if not isinstance(val, (tuple, list)) or len(val) != 2:
                raise InputError(f"{tag}: {name} must be a (lower, upper) pair")
            lo, hi = val
            for side, x in (("lower", lo), ("upper", hi)):
                if x is not None and (isinstance(x, bool) or not isinstance(x, (int, float)) or math.isnan(x)):
                    raise InputError(f"{tag}: {name} {side} bound must be a number or None, got {x!r}")
            if lo is not None and hi is not None and lo > hi:
                raise InputError(f"{tag}: {name} has lower bound {lo} > upper bound {hi}")
            if lo is not None and hi is not None and not (lo <= 0 <= hi):
                raise InputError(f"{tag}: {name} must contain 0 (the start is at rest), got ({lo}, {hi})")
        for name in ("singularity_threshold", "gjm_threshold"):
            if getattr(self, name) is not None:
                _finite(getattr(self, name), f"{tag}: {name}", positive=True)
        _finite(self.bound_fraction, f"{tag}: bound_fraction", positive=True)
        if self.bound_fraction >= 1.0:
            raise InputError(f"{tag}: bound_fraction must be below 1 (the start pose must be feasible), "
                             f"got {self.bound_fraction}")
        _finite(self.clearance_margin, f"{tag}: clearance_margin", nonneg=True)
        _finite(self.joint_limit_margin, f"{tag}: joint_limit_margin", nonneg=True)
        _finite(self.output_dt, f"{tag}: output_dt", positive=True)
        if self.orientation_tolerance is not None:
            _finite(self.orientation_tolerance, f"{tag}: orientation_tolerance", nonneg=True)
            if self.orientation_tolerance >= math.pi:
                raise InputError(f"{tag}: orientation_tolerance must be below π rad")
        ax = self.approach_axis
        if ax is not None and (len(ax) != 3 or not all(isinstance(a, (int, float)) and math.isfinite(a) for a in ax)
                               or math.hypot(*ax) == 0):
            raise InputError(f"{tag}: approach_axis must be None or a non-zero 3-vector")
        r = self.between_node_rounds
        if isinstance(r, bool) or not isinstance(r, int) or r < 0:
            raise InputError(f"{tag}: between_node_rounds must be an integer ≥ 0, got {r!r}")
        if self.midpoint_reactionless is not None and not isinstance(self.midpoint_reactionless, bool):
            raise InputError(f"{tag}: midpoint_reactionless must be None, True or False")
        if not isinstance(self.solver, SolverSettings) or not isinstance(self.build, BuildSettings):
            raise InputError(f"{tag}: solver must be SolverSettings and build BuildSettings")
        self.solver.validate(self.method)
        self.build.validate(self.method)


@_keywords_checked
@dataclass(frozen=True)
class OcpReducedSettings(OcpSettings):
    """Settings of the momentum-reduced transcription ``ocp-reduced`` (same fields as
    :class:`OcpSettings`, other defaults)."""

    method: ClassVar[str] = "ocp-reduced"
    default_warm_start: ClassVar[str | None] = None

    N: int = 50
    """Number of shooting intervals on [0, T] (the nodes of the singularity and clearance bounds)."""
    substeps: int = 4
    """Pieces per interval (:mod:`rlocp.ocp.transcription.reduced`): (3b) every T/(N·substeps), 0.6 s at
    T = 120 s; with 2 the re-simulated max |ω_base| reached 3.7e-5 rad/s on problems/spinning.py."""
