"""Thin Ipopt wrapper: constraint blocks, the template's scales, a cached solver per template, one
solve, and the statistics of the result."""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rlocp.ocp.progress import IterationReporter, finish, rebind
from rlocp.ocp.stagewise import StageCalls, stagewise_derivatives
from rlocp.ocp.template import NlpTemplate, NlpValues, ParameterLayout

#: Ipopt return statuses that count as success.
SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass
class SolveOutcome:
    """What one Ipopt solve returned.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        The last iterate.
    success : bool
        Ipopt's return status is one of :data:`SUCCESS_STATUSES`.
    return_status : str
    stats : dict
        JSON-serializable: ``return_status``, ``iterations``, ``t_solve`` (wall, s),
        ``t_proc_*``/``t_wall_*`` timings of the function evaluations, ``constraint_violation``
        (max violation of the scaled bounds and constraints at ``x``), ``objective`` (physical).
    g : ndarray, shape (ng,)
        The constraint values at ``x`` (scaled rows).
    """

    x: np.ndarray
    success: bool
    return_status: str
    stats: dict
    g: np.ndarray | None = None


class Constraints:
    """Accumulates scaled constraint blocks with their bounds."""

    def __init__(self):
        self.g, self.lb, self.ub, self.count, self.blocks = [], [], [], {}, []

    def add(self, name: str, expr, lb: float, ub: float, scale=1.0):
        """Add ``lb ≤ expr ≤ ub`` as ``expr/scale``; ``scale`` is a number or an MX expression of
        the parameters (then the bounds must be 0 or infinite, which scaling leaves alone)."""
        n = expr.numel()
        if n == 0:
            return
        symbolic = isinstance(scale, (ca.MX, ca.SX))
        if symbolic and any(np.isfinite(b) and b != 0 for b in (lb, ub)):
            raise ValueError(f"constraint block {name!r}: a parametric scale needs bounds 0 or ±inf")
        self.g.append(expr / scale)
        self.lb.append(np.full(n, lb if symbolic or not np.isfinite(lb) else lb / scale))
        self.ub.append(np.full(n, ub if symbolic or not np.isfinite(ub) else ub / scale))
        self.count[name] = self.count.get(name, 0) + n
        self.blocks.append((name, n))

    def add_dynamics(self, base_rows, tau, torque_scale, torque_bounds) -> None:
        """The inverse-dynamics blocks of both transcriptions: RNEA's base rows ``= 0`` (divided
        by ``torque_scale``), and the joint torques within ``torque_bounds`` (lower, upper; None
        is unbounded) when either is set."""
        self.add("base_dynamics", ca.vec(base_rows), 0.0, 0.0, torque_scale)
        tlo, thi = torque_bounds
        if tlo is not None or thi is not None:
            self.add("torque", ca.vec(tau), -np.inf if tlo is None else tlo, np.inf if thi is None else thi)

    def add_terminal(self, terminal_outputs, velocity_scale) -> None:
        """The terminal blocks from ``OcpFunctions.terminal()`` outputs: position and velocity
        errors ``= 0`` (the velocity rows divided by ``velocity_scale``), orientation ``≥ 0``."""
        perr, verr, ori = terminal_outputs
        self.add("terminal_position", perr, 0.0, 0.0)
        self.add("terminal_velocity", verr, 0.0, 0.0, velocity_scale)
        self.add("terminal_orientation", ori, 0.0, np.inf)

    def add_lift(self, lift_rows) -> None:
        """Add the lifted singularity equalities ``G(q)·Z − B = 0`` (the ``lift`` outputs of the
        node calls, one matrix per call; none when the bound is not lifted)."""
        if lift_rows:
            self.add("singularity_lift", ca.vertcat(*[ca.vec(r) for r in lift_rows]), 0.0, 0.0)

    def build(self):
        return ca.vertcat(*self.g), np.concatenate(self.lb), np.concatenate(self.ub)


def lift_inputs(fns, Z) -> tuple:
    """The lifted variables ``Z`` (lift_size, N) as the extra input of the node calls (nodes
    1..N); empty when the singularity bound is not lifted."""
    return (Z,) if fns.lifted else ()


def bounds(pair, n: int):
    """``(lower, upper)`` with None as ±inf, as two arrays of shape (n,)."""
    lo, hi = pair
    return np.full(n, -np.inf if lo is None else lo), np.full(n, np.inf if hi is None else hi)


def finish_template(x, p, views, layout, J, constraints: Constraints, normalize: bool, t_start: float,
                    calls: StageCalls | None = None, **info) -> NlpTemplate:
    """The :class:`NlpTemplate` of decision vector ``x``, parameters ``p`` and objective ``J``.

    The objective is multiplied by the ``objective_scale`` parameter (``1/J`` at the guess, see
    :func:`scale_values`); with ``normalize`` every constraint row by the ``row_scale``
    parameter (:func:`scale_values`). ``t_start`` (``time.perf_counter()``) dates the build.
    With ``calls`` (:class:`rlocp.ocp.stagewise.StageCalls`), ``J`` and the constraints are in
    terms of its placeholders: the template's ``f`` and ``g`` get the real outputs, and the
    placeholder forms are kept for the stage-wise derivatives (:func:`stagewise_functions`).
    """
    g, lbg, ubg = constraints.build()
    g_raw = g
    if normalize:  # one more parameter block, now that the number of rows is known
        rows = ca.MX.sym("row_scale", g.numel())
        p = ca.vertcat(p, rows)
        layout = ParameterLayout(layout.blocks + [("row_scale", (g.numel(), 1))])
        g = g * rows
    f = views["objective_scale"] * J
    if calls is not None:
        lin = (f, g)
        f, g, J, g_raw = calls.substitute([f, g, J, g_raw])
    tpl = NlpTemplate(x=x, p=p, f=f, g=g, lbg=lbg, ubg=ubg, layout=layout,
                      info={"constraints": constraints.count, "constraint_blocks": constraints.blocks, **info})
    if calls is not None:
        tpl.data["stagewise"] = (lin, calls)
    tpl.data["J_expr"] = J
    tpl.data["g_raw"] = g_raw
    tpl.t_build = time.perf_counter() - t_start
    return tpl


def scale_values(tpl: NlpTemplate, x0: np.ndarray, pvals: dict, normalize: bool, floor: float = 1e-8) -> dict:
    """Fill the ``objective_scale`` (and ``row_scale``) blocks of ``pvals`` at the guess ``x0``.

    ``objective_scale`` is ``1/J(x0)`` (1 if J ≤ 0). ``row_scale`` scales up every constraint row
    whose gradient at the guess has a norm below 1 to norm 1 (Ipopt's gradient-based scaling only
    scales rows down; rows with tiny gradients otherwise stall its restoration phase).

    Returns
    -------
    pvals : dict
        ``pvals`` with the scale blocks filled.
    info : dict
        ``{"objective_at_guess": J0, "rows_scaled_up": count}`` for the stats.
    """
    pvals = dict(pvals, objective_scale=1.0)
    if normalize:
        pvals["row_scale"] = np.ones(tpl.g.numel())
    p0 = tpl.layout.pack(pvals)
    J0 = float(tpl.objective_function(x0, p0))
    out = {"objective_at_guess": J0}
    pvals["objective_scale"] = 1.0 / J0 if J0 > 0 else 1.0
    if normalize:
        if "jac_g" not in tpl.data:
            tpl.data["jac_g"] = ca.Function("jac_g", [tpl.x, tpl.p], [ca.jacobian(tpl.data["g_raw"], tpl.x)])
        Jg = ca.sparsify(tpl.data["jac_g"](x0, p0))
        norms = np.sqrt(np.asarray(ca.sum2(Jg * Jg)).ravel())
        scale = 1.0 / np.clip(norms, floor, 1.0)
        scale[norms == 0] = 1.0
        pvals["row_scale"] = scale
        out["rows_scaled_up"] = int(np.sum(scale > 1.0))
    return pvals, out


def violation(lbx, ubx, lbg, ubg, x: np.ndarray, g: np.ndarray) -> float:
    """Max violation of the bounds and constraints at ``x`` (scaled units)."""
    vx = np.maximum(np.maximum(lbx - x, x - ubx), 0.0)
    vg = np.maximum(np.maximum(lbg - g, g - ubg), 0.0)
    return float(max(vx.max(initial=0.0), vg.max(initial=0.0)))


def stagewise_functions(tpl: NlpTemplate, threads: int = 1) -> dict | None:
    """The template's stage-wise ``jac_g`` and ``hess_lag`` Functions
    (:func:`rlocp.ocp.stagewise.stagewise_derivatives`) with their maps on ``threads`` threads,
    built once per thread count; None for a template whose transcription did not record its
    stage calls."""
    if "stagewise" not in tpl.data:
        return None
    built = tpl.data.setdefault("stagewise_functions", {})
    if threads not in built:
        (f_lin, g_lin), calls = tpl.data["stagewise"]
        t0 = time.perf_counter()
        built[threads] = stagewise_derivatives(tpl.x, tpl.p, f_lin, g_lin, calls, threads=threads)
        tpl.data["t_stagewise"] = time.perf_counter() - t0
    return built[threads]


#: The statistics that say how a solve's solver was obtained (:func:`solver_for`), not what it did.
BUILD_KEYS = ("t_solver_build", "compiled", "solver_cache", "t_codegen", "t_compile", "library",
              "compiler_flags")


def solver_for(tpl: NlpTemplate, ipopt_options: dict, compiled: bool, expand: bool, flags: str | None = None,
               derivatives: str = "stagewise", threads: int = 1, label: str = "ocp"):
    """The Ipopt solver of ``tpl`` for these options, built once per option set.

    Parameters
    ----------
    tpl : NlpTemplate
    ipopt_options : dict
        Passed to Ipopt as ``ipopt.<name>``.
    compiled : bool
        Generate C for the NLP's Functions and their derivatives, compile and cache it
        (:mod:`rlocp.ocp.compiled`); falls back to the interpreted solver with one warning.
    expand : bool
        Interpreted solver: expand the MX NLP to SX first.
    flags : str or None
        Compiler optimization flags; None chooses them by the size of the stage Functions
        (:func:`rlocp.ocp.compiled.resolve_flags`).
    derivatives : {"stagewise", "graph"}
        ``stagewise``: the constraint Jacobian and the Hessian of the Lagrangian from one SX
        Jacobian and Hessian per stage Function (:mod:`rlocp.ocp.stagewise`), with the MX NLP
        not expanded; ``graph``: CasADi's derivatives of the whole NLP graph (expanded to SX with
        ``expand``).
    threads : int
        Threads of the interpreted solver's stage-wise maps (the compiled path uses one).
    label : str
        Names the solve in the note that a library is being compiled.

    Returns
    -------
    solver : casadi.Function
    reporter : IterationReporter
        Its progress callback, rebound per solve.
    info : dict
        How the solver was obtained (``compiled``, ``cache``, build and compile times, s).
    """
    stagewise = derivatives == "stagewise" and "stagewise" in tpl.data
    threads = max(1, int(threads)) if stagewise and not compiled else 1
    if compiled:  # resolved now, so that the process's solver cache tells flags apart
        from rlocp.ocp.compiled import resolve_flags  # noqa: PLC0415
        flags = resolve_flags(flags, tpl)
    key = (repr(sorted(ipopt_options.items())), bool(compiled), bool(expand), flags, stagewise, threads)
    if key in tpl.solvers:
        solver, reporter, info = tpl.solvers[key]
        return solver, reporter, dict(info, cache="process")
    reporter = IterationReporter("ocp", int(tpl.x.numel()), int(tpl.g.numel()), tpl.lbg, tpl.ubg, 1.0, None, 5.0)
    opts = {"print_time": False, "ipopt.sb": "yes", "error_on_fail": False, "iteration_callback": reporter}
    opts.update({f"ipopt.{k}": v for k, v in ipopt_options.items()})
    t0 = time.perf_counter()
    solver, info = None, {"compiled": False, "cache": "off"}
    if compiled:  # the library holds the derivatives; they are built only to generate it
        from rlocp.ocp.compiled import compiled_solver, compiler  # noqa: PLC0415
        failed = tpl.data.setdefault("compile_failed", {})  # one warning per compiler and flags
        attempt = (compiler(), flags)
        if attempt in failed:
            info = {"compiled": False, "cache": failed[attempt]}
        else:
            solver, info = compiled_solver(tpl, opts, flags, variant="stagewise" if stagewise else "graph",
                                           derivatives=(lambda: stagewise_functions(tpl)) if stagewise else None,
                                           label=label)
            if solver is None:
                failed[attempt] = info["cache"]
    if solver is None:
        nlp = {"x": tpl.x, "p": tpl.p, "f": tpl.f, "g": tpl.g}
        if stagewise:
            opts.update(stagewise_functions(tpl, threads))
        solver = ca.nlpsol("ocp", "ipopt", nlp, dict(opts, expand=expand and not stagewise))
    info = dict(info, t_solver_build=time.perf_counter() - t0, derivatives="stagewise" if stagewise else "graph",
                threads=threads)
    tpl.solvers[key] = (solver, reporter, info)
    return solver, reporter, info


def solve_template(tpl: NlpTemplate, values: NlpValues, ipopt_options: dict, compiled: bool = False,
                   expand: bool = True, flags: str | None = None, label: str = "ocp",
                   derivatives: str = "stagewise", threads: int = 1) -> SolveOutcome:
    """Solve ``tpl`` with the numbers ``values`` (Ipopt with MUMPS) and collect the statistics.

    Parameters
    ----------
    tpl : NlpTemplate
    values : NlpValues
    ipopt_options, compiled, expand, flags, derivatives, threads
        See :func:`solver_for`.
    label : str
        Name in the progress lines (:mod:`rlocp.ocp.progress`), written if a sink is set.
    """
    solver, reporter, info = solver_for(tpl, ipopt_options, compiled, expand, flags, derivatives, threads, label)
    scale = float(tpl.layout.unpack(values.p, "objective_scale")[0, 0])
    rebind(reporter, label, scale)
    t0 = time.perf_counter()
    sol = solver(x0=values.x0, p=values.p, lbx=values.lbx, ubx=values.ubx, lbg=tpl.lbg, ubg=tpl.ubg)
    t_solve = time.perf_counter() - t0
    st = solver.stats()
    finish(reporter, str(st.get("return_status", "unknown")), int(st.get("iter_count", -1)))
    rebind(reporter, label, scale, sink=None)
    x = np.asarray(sol["x"]).ravel()
    g = np.asarray(sol["g"]).ravel()
    status = str(st.get("return_status", "unknown"))
    stats = {"return_status": status, "iterations": int(st.get("iter_count", -1)),
             "t_solve": t_solve, "t_solver_build": info["t_solver_build"],
             "compiled": info.get("compiled", False), "solver_cache": info.get("cache"),
             "derivatives": info["derivatives"], "threads": info["threads"],
             "t_stagewise": tpl.data.get("t_stagewise") if info["derivatives"] == "stagewise" else None,
             "constraint_violation": violation(values.lbx, values.ubx, tpl.lbg, tpl.ubg, x, g),
             "objective": float(sol["f"]) / scale,
             "nx": int(tpl.x.numel()), "ng": int(tpl.g.numel()), "np": int(tpl.p.numel())}
    for k in ("t_codegen", "t_compile", "library"):
        if k in info:
            stats[k] = info[k]
    if "flags" in info:
        stats["compiler_flags"] = info["flags"]
    for k, v in st.items():
        if k.startswith(("t_wall_", "t_proc_", "n_call_")) and isinstance(v, (int, float)):
            stats[k] = float(v) if k.startswith("t_") else int(v)
    it = stats["iterations"]
    stats["t_per_iteration"] = t_solve / it if it > 0 else None
    ok = status in SUCCESS_STATUSES and bool(st.get("success", False))
    return SolveOutcome(x=x, success=ok, return_status=status, stats=stats, g=g)
