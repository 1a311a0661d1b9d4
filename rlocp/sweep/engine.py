"""Run the cells of a sweep on Dask distributed and append every finished cell to the table.

A cell is one variant of the problem (one value per varied parameter) and one method. Each cell
runs :func:`run_cell` on a worker: the base problem file is loaded once per worker process
(:func:`rlocp.sweep.variants.load_base`), the variant is built from it, and the method is planned,
simulated and scored by :func:`rlocp.runner.run_method`, exactly as ``rlocp solve`` does. The
client writes each row as soon as its future completes (:mod:`rlocp.store.table`), so nothing
finished is lost when a worker dies, the client is interrupted or the cluster goes away.

Failure semantics (docs/sweep.md):

- a variant that fails validation is a row with outcome ``unreachable`` or ``invalid``;
- a worker that dies during a cell: the scheduler runs the cell again on another worker (once,
  ``allowed_failures=1`` on a local cluster); if that worker dies too, the row has outcome
  ``worker-lost``;
- an exception in a cell (a bug) is retried once (``retries=1``), then recorded as ``error`` with
  the exception's type and message;
- Ctrl-C cancels the cells not finished, closes the cluster and keeps every finished row.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from typing import Any, Callable, Iterator, Mapping, Sequence

from rlocp.errors import RlocpError
from rlocp.runtime import RuntimeConfig, available_cpus, current
from rlocp.store.table import cell_id, cell_key, write_row
from rlocp.sweep.variants import VariantError, load_base, make_variant

#: Seconds to wait for ``--scheduler ADDRESS`` to answer.
CONNECT_TIMEOUT = 20

#: Outcomes of cells that did not finish on a worker.
OUTCOME_ERROR = "error"
OUTCOME_WORKER_LOST = "worker-lost"
#: A capture that succeeded but whose simulation touched the target (``metrics["collision"]``).
OUTCOME_COLLISION = "collision"


@dataclass(frozen=True)
class ProblemSource:
    """What a worker needs to load the base problem: its path, hash and text.

    Attributes
    ----------
    path : str
        The problem file on the client, absolute (used when the worker sees the same file).
    sha256 : str
        Hex SHA-256 of its bytes (the cache key).
    text : str
        Its source, for a worker that does not see the file.
    with_poses : bool
        Whether the sweep varies ``phi0`` (the worker then reads ``PHI0_POSES``).
    """

    path: str
    sha256: str
    text: str
    with_poses: bool = False


@dataclass(frozen=True)
class Cell:
    """One cell: parameter values and a method name; ``key`` is :func:`cell_key` of the two."""

    params: Mapping[str, Any]
    method: str

    @property
    def key(self) -> str:
        """The cell's identity in the table."""
        return cell_key(self.params, self.method)


def _worker_name() -> str:
    try:
        from distributed import get_worker  # noqa: PLC0415
        worker = get_worker()
    except (ImportError, ValueError):  # not inside a Dask worker: a serial run
        return f"local-{os.getpid()}"
    return str(worker.name if worker.name is not None else worker.address)


def outcome_of(metrics: Mapping[str, Any]) -> str:
    """The outcome a sweep records for a metrics dict: ``"success"``, ``"collision"`` (captured
    but the simulation touched the target) or the failure status (``singular``, ``solver-failed``,
    ``missed``, ``joint-limit``, ``simulation-failed``, ...)."""
    if not metrics.get("success"):
        return str(metrics.get("status"))
    return OUTCOME_COLLISION if metrics.get("collision") else "success"


def empty_row(params: Mapping[str, Any], method: str, outcome: str, message: str, T: float | None) -> dict:
    """A row for a cell that has no metrics: every metrics key None, ``success`` False,
    ``status`` and ``outcome`` the given outcome."""
    from rlocp.simulation.metrics import METRIC_KEYS  # noqa: PLC0415
    row: dict[str, Any] = {k: None for k in METRIC_KEYS}
    row.update(method=method, success=False, status=outcome, message=message, T=T)
    row.update({f"param.{k}": v for k, v in params.items()}, key=cell_key(params, method), outcome=outcome,
               plan_status=None, plan_message=None, solver_return_status=None, solver_iterations=None,
               cell_time=None, cell_cpu_time=None, worker=None, finished=datetime.now(timezone.utc).isoformat())
    return row


def run_cell(source: ProblemSource, params: Mapping[str, Any], method: str,
             runtime: RuntimeConfig | None = None) -> dict:
    """Run one cell where this is called (a Dask worker, or this process) and return its row.

    Parameters
    ----------
    source : ProblemSource
        The base problem file (loaded once per process and cached).
    params : mapping of str to value
        The variant's parameters (:func:`rlocp.sweep.variants.make_variant`).
    method : str
        Registry name of the method.
    runtime : RuntimeConfig, optional
        The configuration the sweep hands its workers (:func:`worker_runtime`); None: this
        process's environment (:func:`rlocp.runtime.current`).

    Returns
    -------
    dict
        A table row (:mod:`rlocp.store.table`): ``param.*``, every metrics key, the outcome,
        the plan's and solver's status, ``cell_time`` and ``cell_cpu_time`` in s and the worker's name.
    """
    from rlocp.runner import run_method  # noqa: PLC0415

    t0, c0 = time.perf_counter(), time.process_time()
    base = load_base(source.path, source.text, source.sha256, with_poses=source.with_poses)
    try:
        problem = make_variant(base.problem, params, base.poses)
    except VariantError as exc:
        row = empty_row(params, method, exc.status, str(exc), float(params.get("T", base.problem.T)))
        row.update(cell_time=time.perf_counter() - t0, cell_cpu_time=time.process_time() - c0, worker=_worker_name())
        return row
    run = run_method(problem, method, log=lambda _line: None, runtime=runtime)
    stats = run.plan.stats
    row = dict(run.metrics)
    row.update({f"param.{k}": v for k, v in params.items()})
    iters = stats.iterations
    row.update(key=cell_key(params, method), outcome=outcome_of(run.metrics), plan_status=str(run.plan.status),
               plan_message=str(run.plan.message),
               solver_return_status=None if stats.return_status is None else str(stats.return_status),
               solver_iterations=None if iters is None else float(iters),
               cell_time=time.perf_counter() - t0, cell_cpu_time=time.process_time() - c0, worker=_worker_name(),
               finished=datetime.now(timezone.utc).isoformat())
    return row


def worker_runtime(scheduler: str | None = None, runtime: RuntimeConfig | None = None) -> RuntimeConfig | None:
    """The runtime configuration a sweep hands each cell (:func:`run_cell`).

    On a LocalCluster: ``runtime`` (default this process's, :func:`rlocp.runtime.current`), with
    one OCP thread unless it names a count, as the workers already share the cores. With an
    external ``scheduler``: None, and each worker reads its own environment (its machine's
    compiler, cache folder and cores).
    """
    if scheduler:
        return None
    runtime = runtime or current()
    return runtime if runtime.threads is not None else replace(runtime, threads=1)


def default_workers() -> int:
    """The number of cores this process may use (the default LocalCluster size)."""
    return available_cpus()


@contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: connected to ``scheduler`` if given, else to a new LocalCluster of
    ``workers`` single-threaded worker processes (default :func:`default_workers`), closed on exit.

    On the local cluster a cell whose worker dies is run once more (``allowed_failures=1``); an
    external scheduler keeps its own ``distributed.scheduler.allowed-failures`` setting.
    """
    from distributed import Client, LocalCluster  # noqa: PLC0415

    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, ValueError) as exc:  # unreachable, or not an address
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise RlocpError(f"cannot connect to the Dask scheduler at {scheduler}: {first}") from None
        try:
            yield client
        finally:
            client.close()
        return
    # the worker processes inherit an ignored SIGINT, so a Ctrl-C reaches only this process, which
    # cancels the cells and closes the cluster (a worker the nanny restarts later does not inherit it);
    # their runtime configuration is handed to each cell (worker_runtime), not through the environment
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
    try:
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR,
                               scheduler_kwargs={"allowed_failures": 1})
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


@dataclass(frozen=True)
class EngineResult:
    """What :func:`run_cells` did: cells written, failures among them (every outcome but
    ``success``), whether it was interrupted, its wall time in s, and the written cells counted by
    outcome (``{"success": 4, "collision": 6, ...}``)."""

    written: int
    failed: int
    interrupted: bool
    wall_time: float
    outcomes: Mapping[str, int] = field(default_factory=dict)


def run_cells(client, source: ProblemSource, cells: Sequence[Cell], table_dir, progress: bool = True,
              on_row: Callable[[dict, Any], None] | None = None, runtime: RuntimeConfig | None = None) -> EngineResult:
    """Submit ``cells`` to ``client`` and write each row to ``table_dir`` as it completes.

    Parameters
    ----------
    client : distributed.Client
    source : ProblemSource
    cells : sequence of Cell
    table_dir : str or Path
        The table folder (:func:`rlocp.store.table.write_row`).
    progress : bool
        Show one updating tqdm line: cells done of the total, failures so far, time left.
    on_row : callable, optional
        Called as ``on_row(row, client)`` after each row is written (tests and tools).
    runtime : RuntimeConfig, optional
        Handed to every cell as an argument (:func:`worker_runtime`); None: each worker's own
        environment.

    Returns
    -------
    EngineResult
        ``interrupted`` is True after a Ctrl-C (``KeyboardInterrupt``): the cells not finished
        are cancelled and every written row is kept.
    """
    from distributed import as_completed  # noqa: PLC0415
    from distributed.scheduler import KilledWorker  # noqa: PLC0415
    from tqdm import tqdm  # noqa: PLC0415

    t0 = time.perf_counter()
    futures = {}
    for cell in cells:
        fut = client.submit(run_cell, source, dict(cell.params), cell.method, runtime,
                            key=f"rlocp-cell-{cell_id(cell.key)}", retries=1, pure=False)
        futures[fut] = cell
    written = failed = 0
    outcomes: Counter = Counter()
    interrupted = False
    bar = tqdm(total=len(cells), unit="cell", desc="sweep", disable=not progress, dynamic_ncols=True)
    try:
        for fut in as_completed(futures):
            cell = futures[fut]
            try:
                row = fut.result()
            except KilledWorker as exc:
                row = empty_row(cell.params, cell.method, OUTCOME_WORKER_LOST,
                                f"the worker running this cell died twice ({exc})", _T(cell, source))
            except Exception as exc:  # noqa: BLE001 - a bug in one cell is recorded, the sweep goes on
                first = str(exc).splitlines()[0] if str(exc) else ""
                row = empty_row(cell.params, cell.method, OUTCOME_ERROR, f"{type(exc).__name__}: {first}",
                                _T(cell, source))
            write_row(table_dir, row)
            written += 1
            failed += not row["success"]
            outcomes[str(row.get("outcome"))] += 1
            bar.update(1)
            bar.set_postfix(failed=failed, refresh=False)
            if on_row is not None:
                on_row(row, client)
    except KeyboardInterrupt:
        interrupted = True
        client.cancel([f for f in futures if not f.done()], force=True)
    finally:
        bar.close()
    return EngineResult(written=written, failed=failed, interrupted=interrupted, wall_time=time.perf_counter() - t0,
                        outcomes=dict(outcomes))


def _T(cell: Cell, source: ProblemSource) -> float | None:
    if "T" in cell.params:
        return float(cell.params["T"])
    return float(load_base(source.path, source.text, source.sha256).problem.T)
