"""Run methods on a problem, check each by forward simulation, and write the results atomically.

The results folder's layout (run.json, each method's plan, simulation, metrics, solver
statistics and figures) belongs to :mod:`rlocp.store`, which writes and reads it. Everything is
written into a hidden temporary folder beside the results folder and renamed into place at the
end, so an interrupted run leaves neither a half-written folder nor a damaged earlier one.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import shutil
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterator, Sequence

from rlocp import store
from rlocp.errors import InputError
from rlocp.method import validate_once, warm_start_of
from rlocp.ocp.nlp.progress import report_progress
from rlocp.registry import check_warm_chain, get_method, kind_of, resolve_warm_start, run_order


#: Figure jobs drawn at once beside the planning (:class:`rlocp.report.background.BackgroundJobs`):
#: with one, a method's submit waited for the previous method's figures (5–7 s each on
#: problems/spinning.py), and the comparison figures for the last method's.
FIGURE_JOBS = 2


@dataclass
class MethodRun:
    """One method's plan, its simulation and its metrics."""

    name: str
    plan: object
    sim: object
    metrics: dict


def default_methods(problem) -> list[str]:
    """The methods ``rlocp solve`` runs without ``--methods``: every configured heuristic, then every
    OCP (:attr:`rlocp.method.Method.kind`), in :func:`rlocp.registry.run_order`."""
    names = [m.method for m in problem.methods if kind_of(m.method) != "ocp"]
    return run_order(names + [n for n in run_order() if kind_of(n) == "ocp"])


def parse_methods(text: str | None, problem) -> list[str]:
    """Split a ``--methods`` value and check every name against the registry."""
    if text is None:
        names = default_methods(problem)
    else:
        names = [n.strip() for n in text.split(",") if n.strip()]
        if not names:
            raise InputError("--methods is empty")
    for n in names:
        get_method(n)
    if len(set(names)) != len(names):
        raise InputError("--methods names a method twice")
    return names


def check_methods(problem, methods: Sequence[str]) -> dict:
    """Resolve and validate, once per run, the settings of every method before any runs, and of
    the warm starts they will run themselves (the defaults of a method that the problem does not
    configure included), so that bad settings or a start pose they refuse stop the run at once
    instead of after the earlier methods' work. Each method's settings are
    :meth:`rlocp.method.Method.resolve_settings`'s, validated by :func:`rlocp.method.validate_once`.

    Returns
    -------
    dict of str to settings
        The run's settings per method: ``methods`` in order, then the warm starts. The run plans,
        records and warm-starts with these objects, so nothing is resolved or validated again.

    Raises
    ------
    InputError
        The first method's settings that fail validation, one line.
    """
    resolved: dict = {}
    names = list(methods)
    for name in names:
        settings = get_method(name)(None).resolve_settings(problem)
        validate_once(settings, problem)
        check_warm_chain(problem, name, settings)
        resolved[name] = settings
        warm = warm_start_of(settings)
        if warm is not None and warm not in names:
            names.append(warm)  # run inside by resolve_warm_start: check it now too
    return resolved


#: The results folder's names and checks, owned by :mod:`rlocp.store` (kept here for callers).
temp_folder = store.temp_folder
check_out_dir = store.check_out_dir


def _make_parents(folder: Path) -> list[Path]:
    """Create the missing parents of ``folder``; return those created, deepest first."""
    missing = store.missing_parents(folder)
    for d in reversed(missing):
        d.mkdir()
    return missing


def run_method(problem, name: str, log: Callable[[str], None] = print,
               earlier: dict | None = None, resolved: dict | None = None, runtime=None) -> MethodRun:
    """Plan with one method, simulate the plan, and score it.

    Parameters
    ----------
    problem : Problem
    name : str
        Registry name of the method.
    log : callable
        Progress sink.
    earlier : dict of str to PlanResult, optional
        Plans already made in this run. The method's warm start is resolved once, here, by
        :func:`rlocp.registry.resolve_warm_start`: from these plans if its ``warm_start`` is among
        them (a failed one is not run again: the method then starts without it), else by
        running that method first; the log says which, in one line. The method's wall time
        includes a warm start run for it.
    resolved : dict of str to settings, optional
        This run's settings per method (:func:`check_methods`); None: resolved and validated
        now for ``name`` and its warm start.
    runtime : RuntimeConfig, optional
        Handed to the method (:class:`rlocp.method.Method`; a sweep's workers get the sweep's);
        None: the process's.
    """
    from rlocp.simulation import compute_metrics, simulate  # noqa: PLC0415

    cls = get_method(name)
    resolved = resolved if resolved is not None and name in resolved else check_methods(problem, [name])
    settings = resolved[name]
    log(f"[{name}] planning ...")
    t0 = time.perf_counter()
    with report_progress(log):
        initial_plan, settings = resolve_warm_start(problem, name, settings, earlier or {}, log, resolved, runtime)
        # an OCP that fails from its guess retries from this run's successful plans (rlocp.ocp.ladder)
        extra = ({"fallback_plans": tuple(p for p in (earlier or {}).values() if p is not None and p.success)}
                 if cls.kind == "ocp" else {})
        plan = cls(settings, runtime=runtime).run(problem, initial_plan=initial_plan, **extra)
    wall = time.perf_counter() - t0
    log(f"[{name}] {plan.status}: {plan.message} ({wall:.2f} s); simulating ...")
    sim = simulate(problem, plan, problem.simulation, log=log)
    metrics = compute_metrics(problem, plan, sim, wall_time=wall)
    return MethodRun(name=name, plan=plan, sim=sim, metrics=metrics)


def write_method_figures(folder: Path, problem, run: MethodRun) -> None:
    """Write one method's figures into its existing results ``folder`` (its motion is in the 3-D view)."""
    from rlocp.report.figures import write_figures  # noqa: PLC0415
    write_figures(folder, problem, run.plan, run.sim)


def file_hash(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def environment() -> dict:
    """Versions of rlocp, pin, casadi, Ipopt (as shipped in casadi), numpy, scipy and Python."""
    import importlib.metadata as md  # noqa: PLC0415
    import casadi  # noqa: PLC0415
    import rlocp  # noqa: PLC0415
    out = {"rlocp": rlocp.__version__, "python": sys.version.split()[0], "casadi": casadi.__version__}
    for pkg in ("pin", "numpy", "scipy", "matplotlib"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    out["ipopt"] = "bundled with casadi " + casadi.__version__
    return out


def resolved_settings(problem, methods: Sequence[str] = (), resolved: dict | None = None) -> dict:
    """Every method's settings as the run used them, for ``run.json``: those of ``methods``, of
    the warm starts they run, and of every method the problem configures. A method the problem
    does not configure runs with its defaults (:meth:`rlocp.method.Method.resolve_settings`), and
    these are written too, so that the run can be reproduced from the record alone. ``resolved``:
    the run's settings (:func:`check_methods`), used as they are."""
    from dataclasses import asdict, is_dataclass  # noqa: PLC0415
    names = list(methods) + [m.method for m in problem.methods if m.method not in methods]
    out = {}
    for name in names:
        settings = (resolved or {}).get(name) or get_method(name)(None).resolve_settings(problem)
        out[name] = asdict(settings) if is_dataclass(settings) else repr(settings)
        warm = warm_start_of(settings)
        if warm is not None and warm not in names:
            names.append(warm)
    return out


def problem_parameters(problem, methods: Sequence[str] = (), resolved: dict | None = None) -> dict:
    """The problem's parameters for ``run.json`` and the report: model summary, target, T, the
    settings of every method run (:func:`resolved_settings`) and of the simulator."""
    from dataclasses import asdict  # noqa: PLC0415

    from rlocp.model_info import model_info  # noqa: PLC0415
    from rlocp.simulation import SimulationSettings  # noqa: PLC0415
    t = problem.target
    return {"model": model_info(problem), "phi0": [float(x) for x in problem.phi0], "T": float(problem.T),
            "target": t.parameters(),
            "tolerances": asdict(problem.tolerances),
            "methods": resolved_settings(problem, methods, resolved),
            "configured_methods": [m.method for m in problem.methods],
            "simulation": asdict(problem.simulation or SimulationSettings())}


def solve(problem_path: str | Path, problem, methods: Sequence[str], out_dir: Path, force: bool = False,
          figures: bool = True, argv: Sequence[str] | None = None,
          log: Callable[[str], None] = print, resolved: dict | None = None) -> list[MethodRun]:
    """Run ``methods`` on ``problem`` and write ``out_dir`` atomically.

    Nothing is left behind on an error: neither the temporary folder nor parent folders that
    this call created. ``resolved``: the run's settings from :func:`check_methods` if the caller
    checked them already (``rlocp solve`` does, before it forks the solving process).

    Raises
    ------
    InputError
        If ``out_dir`` may not be written or replaced (:func:`check_out_dir`), if a method's
        settings fail validation (:func:`check_methods`, before any method runs), or if writing
        the results fails (a full disk, a permission), one line.
    """
    out_dir = Path(out_dir)
    check_out_dir(out_dir, force)
    resolved = resolved if resolved is not None else check_methods(problem, methods)
    created: list[Path] = []
    tmp = temp_folder(out_dir)
    done = False
    try:
        try:
            created = _make_parents(out_dir)
            shutil.rmtree(tmp, ignore_errors=True)
            tmp.mkdir()
        except OSError as exc:
            raise InputError(f"cannot write results folder {out_dir}: {exc.strerror or exc}") from None
        runs = _run_and_write(problem_path, problem, methods, out_dir, tmp, figures, argv, log, resolved)
        done = True
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if not done:
            store.remove_empty(created)
    return runs


def _run_and_write(problem_path, problem, methods, out_dir: Path, tmp: Path, figures: bool, argv,
                   log: Callable[[str], None], resolved: dict) -> list[MethodRun]:
    """The body of :func:`solve`: run each method into ``tmp``, then rename ``tmp`` to ``out_dir``."""
    from rlocp.report.background import BackgroundJobs  # noqa: PLC0415
    started = datetime.now(timezone.utc).isoformat()
    runs = []
    # A method's figures are drawn in a forked child while the next method plans.
    with BackgroundJobs(max_running=FIGURE_JOBS if figures else 0) as drawing:
        for name in methods:
            run = run_method(problem, name, log=log, earlier={r.name: r.plan for r in runs}, resolved=resolved)
            log(f"[{name}] writing its results{' (figures in the background)' if figures else ''} ...")
            with _writing(tmp):
                store.write_method(tmp / name, run.plan, run.sim, run.metrics)
            if figures:
                drawing.submit(f"the figures of {name}", functools.partial(write_method_figures, tmp / name, problem, run))
            runs.append(run)
        if figures and runs:
            from rlocp.report.figures import write_comparison_figures  # noqa: PLC0415
            log("writing the comparison figures ...")
            drawing.submit("the comparison figures", functools.partial(
                write_comparison_figures, tmp / store.COMPARISON_FOLDER, [(r.name, problem, r.plan, r.sim) for r in runs]))
            from rlocp.report.view3d import write_view  # noqa: PLC0415
            drawing.submit("the 3-D view", functools.partial(
                write_view, tmp / store.COMPARISON_FOLDER / store.VIEW_FILE, problem, [(r.name, r.sim) for r in runs]))
    from rlocp.report.verdict import judge_runs  # noqa: PLC0415
    with _writing(tmp):
        store.write_json(tmp / store.RUN_FILE, {
            "problem_file": str(Path(problem_path).resolve()), "problem_sha256": file_hash(problem_path),
            "problem": problem.name, "methods": list(methods), "command": list(argv or sys.argv),
            "started": started, "finished": datetime.now(timezone.utc).isoformat(),
            "environment": environment(), "problem_parameters": problem_parameters(problem, methods, resolved),
            "verdict": judge_runs(runs)})
        from rlocp.report.html import write_report  # noqa: PLC0415
        log("writing report.html and report.md ...")
        write_report(tmp)
    with _writing(out_dir):
        store.publish(tmp, out_dir)
    return runs


@contextlib.contextmanager
def _writing(folder: Path) -> Iterator[None]:
    """Turn a file-system error (a full disk, a permission) while writing ``folder`` into one line."""
    try:
        yield
    except OSError as exc:
        what = f" ({exc.filename})" if exc.filename else ""
        raise InputError(f"could not write the results in {folder}: {exc.strerror or exc}{what}") from None


def _fmt(value, spec: str) -> str:
    """``value`` formatted by ``spec``, or ``—`` for a missing value (an empty simulation)."""
    return "—" if value is None else format(value, spec)


def summary_line(m: dict) -> str:
    """One line of the terminal summary for a metrics dict.

    The head word is ``ok`` for a success (captured and collision-free), ``COLLISION`` for a plan
    that captures but penetrates the target, and ``FAILED`` for anything else.
    """
    if m["success"]:
        head = "ok       "
    elif m.get("captured") and not m.get("collision_free", True):
        head = "COLLISION"
    else:
        head = "FAILED   "
    ft = f" at t = {m['failure_time']:.2f} s" if m.get("failure_time") is not None else ""
    clearance = m.get("min_target_clearance")
    coll = "  COLLISION" if (clearance is not None and clearance < 0 and head != "COLLISION") else ""
    if not m.get("joint_limits_ok", True):
        coll += f"  JOINT LIMIT (+{m['max_joint_limit_violation'] or float('inf'):.2g} rad)"
    sim = f", simulated in {m['sim_wall_time']:.1f} s" if m.get("sim_wall_time") is not None else ""
    return (f"{m['method']:<12} {head} {m['status']}{ft}: pos err {_fmt(m['terminal_position_error'], '.2e')} m, "
            f"vel err {_fmt(m['terminal_velocity_error'], '.2e')} m/s, "
            f"max|w_b| {_fmt(m['max_base_angular_velocity'], '.1e')} rad/s, "
            f"min S {_fmt(m['min_singularity_index'], '.3g')}, clearance {_fmt(clearance, '+.2g')} m, "
            f"energy {_fmt(m['energy'], '.3g')}, {m['wall_time']:.2f} s{sim}{coll}")
