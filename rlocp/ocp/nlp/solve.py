"""The Ipopt call: a solver per template and option set (interpreted or compiled, with stage-wise
or CasADi's graph derivatives), built once and kept on the template, one solve, and the statistics
of the result. How a transcription assembles its NLP is :mod:`rlocp.ocp.nlp.assembly`."""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rlocp.ocp.nlp.progress import IterationReporter, finish, rebind
from rlocp.ocp.nlp.stagewise import stagewise_derivatives
from rlocp.ocp.nlp.template import NlpTemplate, NlpValues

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


def violation(lbx, ubx, lbg, ubg, x: np.ndarray, g: np.ndarray) -> float:
    """Max violation of the bounds and constraints at ``x`` (scaled units)."""
    vx = np.maximum(np.maximum(lbx - x, x - ubx), 0.0)
    vg = np.maximum(np.maximum(lbg - g, g - ubg), 0.0)
    return float(max(vx.max(initial=0.0), vg.max(initial=0.0)))


def stagewise_functions(tpl: NlpTemplate, threads: int = 1) -> dict | None:
    """The template's stage-wise ``jac_g`` and ``hess_lag`` Functions
    (:func:`rlocp.ocp.nlp.stagewise.stagewise_derivatives`) with their maps on ``threads`` threads,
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
               derivatives: str = "stagewise", threads: int = 1, label: str = "ocp", runtime=None):
    """The Ipopt solver of ``tpl`` for these options, built once per option set.

    Parameters
    ----------
    tpl : NlpTemplate
    ipopt_options : dict
        Passed to Ipopt as ``ipopt.<name>``.
    compiled : bool
        Generate C for the NLP's Functions and their derivatives, compile and cache it
        (:mod:`rlocp.ocp.nlp.compiled`); falls back to the interpreted solver with one warning.
    expand : bool
        Interpreted solver: expand the MX NLP to SX first.
    flags : str or None
        Compiler optimization flags; None chooses them by the size of the stage Functions
        (:func:`rlocp.ocp.nlp.compiled.resolve_flags`).
    derivatives : {"stagewise", "graph"}
        ``stagewise``: the constraint Jacobian and the Hessian of the Lagrangian from one SX
        Jacobian and Hessian per stage Function (:mod:`rlocp.ocp.nlp.stagewise`), with the MX NLP
        not expanded; ``graph``: CasADi's derivatives of the whole NLP graph (expanded to SX with
        ``expand``).
    threads : int
        Threads of the interpreted solver's stage-wise maps (the compiled path uses one).
    label : str
        Names the solve in the note that a library is being compiled.
    runtime : RuntimeConfig, optional
        The compiler and the cache folder of a compiled solver (default :func:`rlocp.runtime.current`).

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
        from rlocp.ocp.nlp.compiled import resolve_flags  # noqa: PLC0415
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
        from rlocp.ocp.nlp.compiled import compiled_solver, compiler  # noqa: PLC0415
        failed = tpl.data.setdefault("compile_failed", {})  # one warning per compiler and flags
        attempt = (compiler(runtime), flags)
        if attempt in failed:
            info = {"compiled": False, "cache": failed[attempt]}
        else:
            solver, info = compiled_solver(tpl, opts, flags, variant="stagewise" if stagewise else "graph",
                                           derivatives=(lambda: stagewise_functions(tpl)) if stagewise else None,
                                           label=label, runtime=runtime)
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
                   derivatives: str = "stagewise", threads: int = 1, runtime=None) -> SolveOutcome:
    """Solve ``tpl`` with the numbers ``values`` (Ipopt with MUMPS) and collect the statistics.

    Parameters
    ----------
    tpl : NlpTemplate
    values : NlpValues
    ipopt_options, compiled, expand, flags, derivatives, threads, runtime
        See :func:`solver_for`.
    label : str
        Name in the progress lines (:mod:`rlocp.ocp.nlp.progress`), written if a sink is set.
    """
    solver, reporter, info = solver_for(tpl, ipopt_options, compiled, expand, flags, derivatives, threads, label,
                                        runtime)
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
