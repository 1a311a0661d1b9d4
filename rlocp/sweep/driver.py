"""``rlocp sweep`` as a function: plan the grid, skip what is done, run the rest, write the report.

The sweep folder's layout (``sweep.json``, ``table/``) is :mod:`rlocp.store.table`'s; the envelope
report (``report.html``, ``sweep-*.png``) is :mod:`rlocp.sweep.report`'s, rebuilt by ``rlocp report DIR``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from rlocp.errors import InputError, RlocpError
from rlocp.sweep.engine import Cell, ProblemSource, open_client, run_cells, worker_runtime
from rlocp.sweep.spec import VarySpec, grid, parse_all
from rlocp.store.table import SWEEP_FILE, TABLE_DIR, done_keys, is_sweep_folder, read_sweep_file, write_sweep_file
from rlocp.sweep.variants import BaseProblem, check_supported, load_base


@dataclass(frozen=True)
class SweepPlan:
    """The cells of a sweep before it runs.

    Attributes
    ----------
    source : ProblemSource
    base : BaseProblem
    specs : tuple of VarySpec
    methods : tuple of str
    cells : tuple of Cell
        Every (variant, method), variants in :func:`rlocp.sweep.spec.grid` order, methods inside.
    """

    source: ProblemSource
    base: BaseProblem
    specs: tuple[VarySpec, ...]
    methods: tuple[str, ...]
    cells: tuple[Cell, ...]


@dataclass(frozen=True)
class SweepSummary:
    """The result of :func:`run_sweep`: cell counts, whether Ctrl-C stopped it, wall time in s
    (cluster start included), the report written (None when skipped), and the cells written in
    this run counted by outcome (``{"success": 4, "collision": 6, ...}``; ``failed`` counts every
    outcome but ``success``)."""

    out: Path
    total: int
    skipped: int
    written: int
    failed: int
    interrupted: bool
    wall_time: float
    report: Path | None
    outcomes: Mapping[str, int] = field(default_factory=dict)


def plan_sweep(problem_path: str | Path, vary: Sequence[str], methods: str | None = None) -> SweepPlan:
    """Load the problem file, parse ``--vary`` and ``--methods``, and list the cells.

    Raises
    ------
    InputError
        A bad problem file, ``--vary`` spec or method name (one line).
    """
    from rlocp.runner import parse_methods  # noqa: PLC0415

    path = Path(problem_path)
    if not path.is_file():
        raise InputError(f"problem file not found: {path}")
    with_poses = any(v.partition("=")[0].strip() == "phi0" for v in vary)
    base = load_base(path, with_poses=with_poses)
    problem = base.problem
    if with_poses and not base.poses:
        raise InputError(f"--vary phi0 needs a module-level PHI0_POSES list in {path}")
    specs = parse_all(vary, n_grapple_coords=problem.robot.n_arms * problem.target.dim,
                      n_poses=len(base.poses) if with_poses else None, dim=problem.target.dim)
    check_supported(problem, [s.name for s in specs])
    names = tuple(parse_methods(methods, problem))
    cells = tuple(Cell(params=p, method=m) for p in grid(specs) for m in names)
    source = ProblemSource(path=base.path, sha256=base.sha256, text=Path(base.path).read_text(),
                           with_poses=with_poses)
    return SweepPlan(source=source, base=base, specs=specs, methods=names, cells=cells)


def _sweep_record(out: Path, plan: SweepPlan, argv: Sequence[str] | None) -> dict:
    """The sweep.json to write before running; checks a resumed folder is the same sweep."""
    names = [s.name for s in plan.specs]
    record = {"problem_file": plan.source.path, "problem_sha256": plan.source.sha256,
              "problem": plan.base.problem.name, "params": names,
              "values": {s.name: list(s.values) for s in plan.specs},
              "vary": [s.text for s in plan.specs], "methods": list(plan.methods), "runs": []}
    if (out / SWEEP_FILE).is_file():
        old = read_sweep_file(out)
        if old.get("problem_sha256") != plan.source.sha256:
            raise InputError(f"{out} holds a sweep of another problem file (SHA-256 "
                             f"{str(old.get('problem_sha256'))[:12]}…, this one {plan.source.sha256[:12]}…); "
                             "choose another --out")
        if old.get("params") != names:
            raise InputError(f"{out} holds a sweep over {', '.join(old.get('params') or ['nothing'])}; "
                             f"this one varies {', '.join(names) or 'nothing'}; choose another --out")
        values = {k: list(v) for k, v in old.get("values", {}).items()}
        for s in plan.specs:  # a resumed sweep may add values; the report shows all of them
            values[s.name] = list(values.get(s.name, [])) + [v for v in s.values if v not in values.get(s.name, [])]
        record.update(values=values, runs=old.get("runs", []),
                      methods=list(old.get("methods", [])) + [m for m in plan.methods
                                                              if m not in old.get("methods", [])])
    record["command"] = list(argv if argv is not None else sys.argv)
    return record


def _check_out(out: Path) -> None:
    """Create the sweep folder, or accept an existing sweep folder or an empty one; else
    :class:`InputError`."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file, not a folder")
    if out.is_dir() and not is_sweep_folder(out) and any(out.iterdir()):
        raise InputError(f"--out {out} exists and is not a sweep folder (no {SWEEP_FILE}); choose another")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the sweep folder {out}: {exc.strerror or exc}") from None


def run_sweep(problem_path: str | Path, vary: Sequence[str], methods: str | None = None,
              out: str | Path | None = None, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, report: bool = True, argv: Sequence[str] | None = None,
              log: Callable[[str], None] = print,
              on_row: Callable[[dict, Any], None] | None = None, runtime=None) -> SweepSummary:
    """Run a sweep: every cell of the grid not yet in ``out``'s table, on Dask.

    Parameters
    ----------
    problem_path : str or Path
        The base problem file.
    vary : sequence of str
        ``NAME=SPEC`` options (:mod:`rlocp.sweep.spec`).
    methods : str, optional
        Comma-separated method names, as ``rlocp solve --methods`` (default: the same as solve).
    out : str or Path, optional
        The sweep folder (default ``results/sweep-<problem file stem>``); an existing one of the
        same problem file and varied names is resumed.
    workers : int, optional
        Size of the LocalCluster (default: one worker process per core).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); ``workers`` is then ignored.
    progress : bool
        Show the progress line.
    report : bool
        Write ``report.html`` at the end (also after Ctrl-C).
    argv : sequence of str, optional
        The command line to record.
    log : callable
        Message sink.
    on_row : callable, optional
        ``on_row(row, client)`` after each row is written (:func:`rlocp.sweep.engine.run_cells`).
    runtime : RuntimeConfig, optional
        The configuration handed to a LocalCluster's cells (:func:`rlocp.sweep.engine.worker_runtime`);
        None: this process's, with one OCP thread per worker.

    Returns
    -------
    SweepSummary
    """
    t0 = time.perf_counter()
    plan = plan_sweep(problem_path, vary, methods)
    out = Path(out) if out is not None else Path("results") / f"sweep-{Path(problem_path).stem}"
    _check_out(out)
    record = _sweep_record(out, plan, argv)
    table_dir = out / TABLE_DIR
    done = done_keys(table_dir)
    todo = [c for c in plan.cells if c.key not in done]
    skipped = len(plan.cells) - len(todo)
    log(f"sweep of {plan.source.path}: {len(plan.cells)} cells ({len(plan.cells) // max(len(plan.methods), 1)} "
        f"variants × {len(plan.methods)} methods)")
    if skipped:
        log(f"resuming: {skipped} of {len(plan.cells)} cells are already done, skipping them")
    run_info: dict[str, Any] = {"started": datetime.now(timezone.utc).isoformat(), "cells": len(todo),
                                "skipped": skipped, "scheduler": scheduler}
    record["runs"].append(run_info)
    write_sweep_file(out, record)
    written = failed = 0
    outcomes: dict[str, int] = {}
    interrupted = False
    if todo:
        try:
            with open_client(workers, scheduler) as client:
                run_info["workers"] = len(client.scheduler_info().get("workers", {}))
                log(f"running {len(todo)} cells on {run_info['workers']} Dask workers ({client.scheduler.address})")
                res = run_cells(client, plan.source, todo, table_dir, progress=progress, on_row=on_row,
                                runtime=worker_runtime(scheduler, runtime))
                written, failed, interrupted, outcomes = res.written, res.failed, res.interrupted, res.outcomes
                run_info["engine_wall_time"] = res.wall_time
        except KeyboardInterrupt:  # during the cluster's start or shutdown
            interrupted = True
        except RlocpError as exc:  # no scheduler at --scheduler ADDRESS
            run_info.update(finished=datetime.now(timezone.utc).isoformat(), written=0, error=str(exc))
            write_sweep_file(out, record)
            raise
    run_info.update(finished=datetime.now(timezone.utc).isoformat(), written=written, failed=failed,
                    outcomes=dict(outcomes), interrupted=interrupted, wall_time=time.perf_counter() - t0)
    write_sweep_file(out, record)
    if interrupted:
        if table_dir.is_dir():
            log(f"interrupted: {written} cells finished in this run and are kept in {table_dir}/; "
                "rerun the same command to resume")
        else:
            log("interrupted before any cell finished (no table yet); rerun the same command to start again")
    report_path = None
    if report:
        from rlocp.sweep.report import write_sweep_report  # noqa: PLC0415
        report_path = write_sweep_report(out)
        log(f"wrote {report_path}")
    return SweepSummary(out=out, total=len(plan.cells), skipped=skipped, written=written, failed=failed,
                        outcomes=dict(outcomes), interrupted=interrupted, wall_time=time.perf_counter() - t0, report=report_path)

