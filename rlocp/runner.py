"""Run methods on a problem, check each by forward simulation, and write the results atomically.

Layout of a results folder ``DIR``::

    DIR/run.json                 problem hash, versions, command line, timestamps
    DIR/<method>/plan.npz        the planned trajectory (PlanResult arrays)
    DIR/<method>/sim.npz         the forward simulation (SimResult arrays)
    DIR/<method>/metrics.json    the scores (docs/metrics.md)
    DIR/<method>/solver.json     the solver statistics (OCP methods)
    DIR/<method>/*.png           figures

Everything is written into a hidden temporary folder beside ``DIR`` and renamed into place at the
end, so an interrupted run leaves neither a half-written ``DIR`` nor a damaged earlier one.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from rlocp.errors import InputError
from rlocp.ocp.progress import report_progress
from rlocp.registry import get_method

#: Methods whose failure makes ``rlocp solve`` exit with code 3.
OCP_METHODS = ("ocp-reduced", "ocp")  # in this order, so that ocp can start from the ocp-reduced plan


@dataclass
class MethodRun:
    """One method's plan, its simulation and its metrics."""

    name: str
    plan: object
    sim: object
    metrics: dict


def default_methods(problem) -> list[str]:
    """The methods ``rlocp solve`` runs without ``--methods``: every configured heuristic, then the OCPs."""
    names = [m.method for m in problem.methods if m.method not in OCP_METHODS]
    return names + [m for m in OCP_METHODS]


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


def run_method(problem, name: str, log: Callable[[str], None] = print,
               earlier: dict | None = None) -> MethodRun:
    """Plan with one method, simulate the plan, and score it.

    Parameters
    ----------
    problem : Problem
    name : str
        Registry name of the method.
    log : callable
        Progress sink.
    earlier : dict of str to PlanResult, optional
        Plans already made in this run. A method whose ``warm_start`` names one of them that
        succeeded starts from it instead of planning it again (the same method with the same
        settings gives the same plan).
    """
    from rlocp.simulation import compute_metrics, simulate  # noqa: PLC0415

    cls = get_method(name)
    settings = problem.settings_for(name)
    if settings is None and hasattr(cls, "default_settings"):
        settings = cls.default_settings(problem)
    log(f"[{name}] planning ...")
    t0 = time.perf_counter()
    warm = getattr(settings, "warm_start", None)
    reuse = (earlier or {}).get(warm) if warm else None
    with report_progress(log):
        if reuse is not None and reuse.success:
            log(f"[{name}] warm start from this run's {warm} plan")
            plan = cls(settings).run(problem, initial_plan=reuse)
        else:
            plan = cls(settings).run(problem)
    wall = time.perf_counter() - t0
    log(f"[{name}] {plan.status}: {plan.message} ({wall:.2f} s); simulating ...")
    sim = simulate(problem, plan, problem.simulation)
    metrics = compute_metrics(problem, plan, sim, wall_time=wall)
    return MethodRun(name=name, plan=plan, sim=sim, metrics=metrics)


def _write_json(path: Path, obj) -> None:
    path.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serializable: {type(o).__name__}")


def write_method(folder: Path, problem, run: MethodRun, figures: bool = True) -> None:
    """Write one method's files into ``folder`` (created)."""
    folder.mkdir(parents=True)
    np.savez(folder / "plan.npz", **run.plan.arrays())
    np.savez(folder / "sim.npz", **run.sim.arrays())
    _write_json(folder / "metrics.json", run.metrics)
    if run.plan.stats:
        _write_json(folder / "solver.json", run.plan.stats)
    if figures:
        from rlocp.report.animation import write_animation  # noqa: PLC0415
        from rlocp.report.figures import write_figures  # noqa: PLC0415
        write_figures(folder, problem, run.plan, run.sim)
        write_animation(folder / "capture.gif", problem, run.sim, label=run.name)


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


def problem_parameters(problem) -> dict:
    """The problem's parameters for ``run.json`` and the report: model summary, target, T, methods."""
    from dataclasses import asdict, is_dataclass  # noqa: PLC0415

    from rlocp.cli import model_info  # noqa: PLC0415
    t = problem.target
    return {"model": model_info(problem), "phi0": [float(x) for x in problem.phi0],
            "target": {"center": list(t.center), "radius": t.radius, "spin": t.spin,
                       "grapple_points": [list(p) for p in t.grapple_points], "points_at": t.points_at},
            "tolerances": asdict(problem.tolerances),
            "methods": {m.method: (asdict(m) if is_dataclass(m) else repr(m)) for m in problem.methods}}


def solve(problem_path: str | Path, problem, methods: Sequence[str], out_dir: Path, force: bool = False,
          figures: bool = True, argv: Sequence[str] | None = None,
          log: Callable[[str], None] = print) -> list[MethodRun]:
    """Run ``methods`` on ``problem`` and write ``out_dir`` atomically.

    Raises
    ------
    InputError
        If ``out_dir`` exists and ``force`` is false.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not force:
        raise InputError(f"results folder {out_dir} exists; pass --force to overwrite it")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.parent / f".{out_dir.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    started = datetime.now(timezone.utc).isoformat()
    runs = []
    try:
        for name in methods:
            run = run_method(problem, name, log=log, earlier={r.name: r.plan for r in runs})
            log(f"[{name}] writing its results{', figures and animation' if figures else ''} ...")
            write_method(tmp / name, problem, run, figures=figures)
            runs.append(run)
        if figures and runs:
            from rlocp.report.figures import write_comparison_figures  # noqa: PLC0415
            log("writing the comparison figures ...")
            write_comparison_figures(tmp / "comparison", [(r.name, problem, r.plan, r.sim) for r in runs])
        _write_json(tmp / "run.json", {
            "problem_file": str(Path(problem_path).resolve()), "problem_sha256": file_hash(problem_path),
            "problem": problem.name, "methods": list(methods), "command": list(argv or sys.argv),
            "started": started, "finished": datetime.now(timezone.utc).isoformat(),
            "environment": environment(), "problem_parameters": problem_parameters(problem)})
        from rlocp.report.html import write_report  # noqa: PLC0415
        log("writing report.html and report.md ...")
        write_report(tmp)
        if out_dir.exists():
            old = out_dir.parent / f".{out_dir.name}.old-{os.getpid()}"
            out_dir.rename(old)
            tmp.rename(out_dir)
            shutil.rmtree(old)
        else:
            tmp.rename(out_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return runs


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
