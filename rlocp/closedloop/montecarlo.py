"""Monte Carlo of closed-loop capture on Dask: N seeded runs of one scenario under one error model.

Each run (one seed) executes the problem's plan open loop and closed loop on the same draws
(:func:`rlocp.closedloop.execute`) and gives two rows of the sweep engine's Parquet table
(:mod:`rlocp.store.table`), keyed by the seed and the mode. The guarantees are the sweep's
(docs/sweep.md): a row is written atomically as soon as its run finishes; a run whose worker dies
is run once more on another worker, and if that one dies too it is recorded as
``worker-lost``; a bug in a run is retried once, then recorded as ``error``; a resumed run skips
the seeds whose rows are in the table. The nominal plan is made once per worker process.

``DIR/montecarlo.json`` records the problem, the method, the settings and the seeds;
``DIR/table/`` holds the rows; :func:`rlocp.closedloop.report.write_report` reads them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np

from rlocp.closedloop.execute import execute
from rlocp.closedloop.settings import ClosedLoopSettings, EstimateErrors, PlantErrors
from rlocp.errors import InputError
from rlocp.sweep.engine import OUTCOME_ERROR, OUTCOME_WORKER_LOST, ProblemSource, empty_row, open_client, outcome_of
from rlocp.store.table import cell_id, cell_key, done_keys, write_row
from rlocp.sweep.variants import load_base

#: The execution modes, one row each per seed.
MODES = ("open-loop", "closed-loop")

_PLANS: dict = {}


def _key(seed: int, mode: str) -> str:
    return cell_key({"seed": int(seed)}, mode)


def nominal_plan(source: ProblemSource, method: str):
    """The method's plan of the base problem, made once per process (and problem and method)."""
    k = (source.sha256, method)
    if k not in _PLANS:
        from rlocp.registry import get_method  # noqa: PLC0415
        problem = load_base(source.path, source.text, source.sha256).problem
        _PLANS[k] = get_method(method)(problem.settings_for(method)).run(problem)
    return _PLANS[k]


def run_seed(source: ProblemSource, method: str, settings: ClosedLoopSettings, seed: int) -> list[dict]:
    """Both executions of one seed where this is called (a Dask worker, or this process): two rows."""
    t0, c0 = time.perf_counter(), time.process_time()
    problem = load_base(source.path, source.text, source.sha256).problem
    plan = nominal_plan(source, method)
    T = float(problem.T)
    if not plan.success:
        return [empty_row({"seed": seed}, mode, str(plan.status), f"the nominal plan failed: {plan.message}", T)
                for mode in MODES]
    res = execute(problem, plan, settings, seed=seed)
    rows = []
    for mode in MODES:
        e = res[mode]
        walls = [float(w) for w in e.stats["replan_walls"]]
        row = dict(e.metrics)
        row.update({"param.seed": int(seed)}, key=_key(seed, mode), method=mode, outcome=outcome_of(e.metrics),
                   plan_status=str(plan.status), plan_message=f"{method}: {plan.message}", solver_return_status=None,
                   solver_iterations=None, cell_time=time.perf_counter() - t0, cell_cpu_time=time.process_time() - c0,
                   worker=_worker(), finished=datetime.now(timezone.utc).isoformat(),
                   replans=e.stats.get("replanned", 0), replans_skipped=e.stats.get("skipped", 0),
                   replans_failed=e.stats.get("failed", 0), deadline_misses=e.stats.get("missed", 0),
                   estimates=e.stats.get("estimates", 0), replan_walls=walls, execution_time=e.stats["wall_time"])
        rows.append(row)
    return rows


def _worker() -> str:
    try:
        from distributed import get_worker  # noqa: PLC0415
        w = get_worker()
        return str(w.name if w.name is not None else w.address)
    except (ImportError, ValueError):
        return f"local-{os.getpid()}"


def parse_errors(text: str | None, cls):
    """``"omega=0.05,inertia_ratios=0.05"`` as ``cls`` (EstimateErrors or PlantErrors); one-line errors."""
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for item in filter(None, (s.strip() for s in (text or "").split(","))):
        name, sep, val = item.partition("=")
        if not sep or name.strip() not in names:
            raise InputError(f"unknown error field {item!r}; expected NAME=VALUE with NAME one of {', '.join(sorted(names))}")
        try:
            kwargs[name.strip()] = None if val.strip().lower() == "none" else float(val)
        except ValueError:
            raise InputError(f"error field {name.strip()!r}: {val!r} is not a number") from None
    return cls(**kwargs)


@dataclass(frozen=True)
class MonteCarloSummary:
    """What :func:`run_montecarlo` did: the folder, the seeds run now and skipped, failures, wall time (s)."""

    out: Path
    ran: int
    skipped: int
    failed: int
    wall_time: float


def run_montecarlo(problem_path, out, runs: int, settings: ClosedLoopSettings, method: str = "strategy-a",
                   seed0: int = 0, workers: int | None = None, scheduler: str | None = None,
                   on_row: Callable | None = None, progress: bool = False) -> MonteCarloSummary:
    """Run seeds ``seed0 .. seed0 + runs − 1`` on Dask and write their rows to ``out/table``.

    Parameters
    ----------
    problem_path : str or Path
        The problem file (the truth).
    out : str or Path
        The folder; an existing one with another problem, method or settings is refused, one with
        the same is resumed (seeds already in the table are skipped).
    runs : int
        Number of seeds (≥ 1).
    settings : ClosedLoopSettings
    method : str
        Registry name of the planner of the nominal plan.
    workers, scheduler
        A LocalCluster of ``workers`` processes, or the Dask scheduler at ``scheduler``.
    on_row : callable, optional
        ``on_row(row, client)`` after each row is written (tests).

    Raises
    ------
    InputError
        Bad settings, ``runs`` < 1, or a folder of another Monte Carlo (one line).
    """
    from distributed import as_completed  # noqa: PLC0415
    from distributed.scheduler import KilledWorker  # noqa: PLC0415
    from rlocp.problem import load_problem  # noqa: PLC0415
    from rlocp.registry import get_method  # noqa: PLC0415

    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise InputError(f"--runs must be a positive integer, got {runs!r}")
    path = Path(problem_path).resolve()
    problem = load_problem(path)
    settings.validate(problem)
    get_method(method)  # an unknown method: one line, before anything runs
    out = Path(out)
    text = path.read_text()
    source = ProblemSource(path=str(path), sha256=hashlib.sha256(path.read_bytes()).hexdigest(), text=text)
    record = {"kind": "rlocp-montecarlo", "problem": str(path), "problem_sha256": source.sha256, "method": method,
              "settings": _jsonable(dataclasses.asdict(settings))}
    meta = out / "montecarlo.json"
    if meta.exists():
        old = json.loads(meta.read_text())
        if {k: old.get(k) for k in record} != record:
            raise InputError(f"{out} holds a Monte Carlo of another problem, method or settings; choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(seed0, seed0 + runs))
    old_seeds = json.loads(meta.read_text()).get("seeds", []) if meta.exists() else []
    tmp = meta.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(dict(record, seeds=sorted(set(old_seeds) | set(seeds))), indent=1))
    os.replace(tmp, meta)
    table = out / "table"
    done = done_keys(table)
    todo = [s for s in seeds if not all(_key(s, m) in done for m in MODES)]
    t0 = time.perf_counter()
    failed = 0
    if not todo:
        return MonteCarloSummary(out=out, ran=0, skipped=len(seeds), failed=0, wall_time=time.perf_counter() - t0)
    with open_client(workers, scheduler) as client:
        futures = {client.submit(run_seed, source, method, settings, s, key=f"rlocp-mc-{cell_id(_key(s, 'run'))}",
                                 retries=1, pure=False): s for s in todo}
        for fut in as_completed(futures):
            s = futures[fut]
            try:
                rows = fut.result()
            except KilledWorker as exc:
                rows = [empty_row({"seed": s}, m, OUTCOME_WORKER_LOST, f"the worker running this seed died twice ({exc})",
                                  float(problem.T)) for m in MODES]
            except Exception as exc:  # noqa: BLE001 - a bug in one run is recorded, the others go on
                first = str(exc).splitlines()[0] if str(exc) else ""
                rows = [empty_row({"seed": s}, m, OUTCOME_ERROR, f"{type(exc).__name__}: {first}", float(problem.T))
                        for m in MODES]
            for row in rows:
                row["key"] = _key(s, row["method"])
                write_row(table, row)
                failed += not row["success"]
                if on_row is not None:
                    on_row(row, client)
            if progress:
                print(f"[montecarlo] seed {s} done ({len(todo)} to run)", flush=True)
    return MonteCarloSummary(out=out, ran=len(todo), skipped=len(seeds) - len(todo), failed=failed,
                             wall_time=time.perf_counter() - t0)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


__all__ = ["run_montecarlo", "run_seed", "parse_errors", "MonteCarloSummary", "EstimateErrors", "PlantErrors"]
