"""Benchmark of ``rlocp sweep``'s engine: the same cells serially in one process and on a
2-worker Dask LocalCluster, in one run.

Run from the repository root::

    .venv/bin/python bench/bench_sweep.py [--cells 24] [--workers 2] [--methods task-level,strategy-a]

The cells are ``problems/spinning.py`` over evenly spaced spin rates from 0 to 0.06 rad/s, times
the methods (default: the two heuristics, 12 spins × 2 methods = 24 cells). It prints

- the serial wall time (one process, :func:`rlocp.sweep.engine.run_cell` in a loop, the base
  problem loaded once, as a worker does);
- the cluster's start time and its wall time from the first submit to the last row written;
- the speed-up (serial / cluster, cluster start excluded), against the ideal of ``--workers``,
  and the CPU share each run got (Σ CPU time of the cells / wall time × cores): on a machine that
  other processes load, the speed-up per core obtained (speed-up × serial share / cluster share)
  tells the engine's scaling apart from the competition for the cores;
- the scheduler's overhead per cell, two ways: the round trip of a no-op task (submit to
  result, 200 of them), and (workers × cluster wall − Σ cell time on the workers) / cells,
  which also counts idle workers at the end of the queue;
- ``uptime``'s load average before and after, since other load slows both runs.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from rlocp.sweep.engine import Cell, ProblemSource, open_client, run_cell, run_cells

ROOT = Path(__file__).resolve().parents[1]


def _noop(i: int) -> int:
    return i


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--methods", default="task-level,strategy-a")
    args = parser.parse_args()

    path = ROOT / "problems" / "spinning.py"
    source = ProblemSource(path=str(path.resolve()), sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
                           text=path.read_text())
    methods = args.methods.split(",")
    spins = np.linspace(0.0, 0.06, int(np.ceil(args.cells / len(methods))))
    cells = [Cell(params={"spin": float(s)}, method=m) for s in spins for m in methods][: args.cells]
    print(f"{len(cells)} cells of {path.name}: spin {spins[0]:g} … {spins[-1]:g} rad/s × {', '.join(methods)}")
    print(f"load average before: {_load()}")

    t0 = time.perf_counter()
    serial_rows = [run_cell(source, c.params, c.method) for c in cells]
    serial = time.perf_counter() - t0
    serial_cpu = sum(r["cell_cpu_time"] for r in serial_rows)
    print(f"serial, one process: {serial:.1f} s ({serial / len(cells):.2f} s per cell, "
          f"Σ cell time {sum(r['cell_time'] for r in serial_rows):.1f} s, Σ CPU time {serial_cpu:.1f} s)")

    t0 = time.perf_counter()
    with open_client(workers=args.workers) as client:
        client.wait_for_workers(args.workers)
        start = time.perf_counter() - t0
        rtt = []
        for i in range(200):
            t1 = time.perf_counter()
            client.submit(_noop, i, pure=False).result()
            rtt.append(time.perf_counter() - t1)
        with tempfile.TemporaryDirectory() as tmp:
            res = run_cells(client, source, cells, Path(tmp) / "table", progress=False)
            from rlocp.store.table import read_rows  # noqa: PLC0415
            rows = read_rows(Path(tmp) / "table")
    wall = res.wall_time
    busy = sum(r["cell_time"] for r in rows)
    print(f"LocalCluster({args.workers} workers): start {start:.1f} s; cells {wall:.1f} s "
          f"({wall / len(cells):.2f} s per cell, Σ cell time on the workers {busy:.1f} s)")
    cpu = sum(r["cell_cpu_time"] for r in rows)
    print(f"Σ CPU time on the workers {cpu:.1f} s; the workers got {cpu / (args.workers * wall):.0%} of "
          f"{args.workers} cores (the rest went to other processes on the machine, or to idling)")
    share_serial = serial_cpu / serial
    share = cpu / (args.workers * wall)
    print(f"speed-up {serial / wall:.2f} (ideal {args.workers}); the serial run got {share_serial:.0%} of one core; "
          f"per core obtained, {serial / wall * share_serial / share:.2f}")
    print(f"scheduler overhead per cell: no-op round trip median {1e3 * statistics.median(rtt):.1f} ms; "
          f"(workers × wall − Σ cell time) / cells = {1e3 * (args.workers * wall - busy) / len(cells):.0f} ms")
    same = sum(a["outcome"] == b["outcome"] for a, b in zip(sorted(serial_rows, key=lambda r: r["key"]), rows))
    print(f"outcomes equal serial vs cluster: {same} of {len(cells)}")
    print(f"load average after: {_load()}")


if __name__ == "__main__":
    main()
