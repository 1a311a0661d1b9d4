"""The ``rlocp sweep`` subcommand: :func:`add_sweep_parser` and :func:`cmd_sweep`."""

from __future__ import annotations

import argparse
import sys

from rlocp.errors import InputError

#: Exit code after Ctrl-C (finished cells are kept), as the rest of the CLI.
EXIT_INTERRUPTED = 130


def add_sweep_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``sweep`` to the CLI's subparsers (``ArgumentParser.add_subparsers()``) and return its parser."""
    p = subparsers.add_parser("sweep", help="run a grid of problem variants × methods on Dask (capture envelopes)")
    p.add_argument("problem", help="base problem file (.py defining `problem`)")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=SPEC",
                   help="vary a parameter: spin, T, center.x/y/z, grapple (point lists), grapple.dx/dy/dz, "
                        "grapple.angle, phi0 (index into PHI0_POSES); SPEC is start:stop:count or a comma "
                        "list (repeatable; docs/sweep.md)")
    p.add_argument("--methods", help="comma-separated method names (default: as `rlocp solve`)")
    p.add_argument("--out", help="sweep folder (default: results/sweep-<problem file stem>/); an existing "
                   "sweep of the same file is resumed")
    p.add_argument("--workers", type=int, help="worker processes of the local Dask cluster (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="connect to a running Dask scheduler instead "
                   "(e.g. tcp://login1:8786)")
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.add_argument("--no-report", action="store_true", help="do not write report.html at the end")
    return p


def outcome_counts(outcomes) -> str:
    """`` (4 success, 6 collision, 2 singular)``: the cells of a run by outcome, success first, the
    others by count (a collision is a capture that touched the target, not a missed capture);
    empty for no cells."""
    items = sorted(outcomes.items(), key=lambda kv: (kv[0] != "success", -kv[1], kv[0]))
    return " (" + ", ".join(f"{n} {o}" for o, n in items) + ")" if items else ""


def table_note(out) -> str:
    """Where the sweep's table is, or that there is none yet (no cell ever finished)."""
    from pathlib import Path  # noqa: PLC0415

    from rlocp.store.table import TABLE_DIR  # noqa: PLC0415
    table = Path(out) / TABLE_DIR
    return f"table in {table}/" if table.is_dir() else f"no table yet in {out}/ (no cell finished)"


def cmd_sweep(args) -> int:
    """Run ``rlocp sweep``; return 0, or 130 after Ctrl-C (finished cells kept)."""
    from rlocp.sweep.driver import run_sweep  # noqa: PLC0415

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise InputError("--workers sizes the local cluster; it cannot be combined with --scheduler")
    summary = run_sweep(args.problem, args.vary, methods=args.methods, out=args.out, workers=args.workers,
                        scheduler=args.scheduler, progress=not args.no_progress, report=not args.no_report,
                        argv=sys.argv, log=lambda s: print(s, flush=True))
    print(f"{summary.written} cells run{outcome_counts(summary.outcomes)}, {summary.skipped} skipped as done, "
          f"of {summary.total}; {summary.wall_time:.1f} s; " + table_note(summary.out))
    return EXIT_INTERRUPTED if summary.interrupted else 0
