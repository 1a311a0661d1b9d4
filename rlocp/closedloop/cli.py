"""The ``rlocp montecarlo`` subcommand: :func:`add_montecarlo_parser` and :func:`cmd_montecarlo`."""

from __future__ import annotations

import argparse
from pathlib import Path

from rlocp.errors import InputError


def add_montecarlo_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``montecarlo`` to the CLI's subparsers and return its parser."""
    p = subparsers.add_parser("montecarlo", help="closed- and open-loop execution of one scenario under "
                              "seeded plant and estimate errors, on Dask (docs/closed-loop.md)")
    p.add_argument("problem", help="problem file (.py defining `problem`): the truth")
    p.add_argument("--runs", type=int, required=True, help="number of seeded runs")
    p.add_argument("--errors", default="", metavar="NAME=X,...", help="estimate errors (half-widths): omega, "
                   "attitude, center, velocity, inertia_ratios, convergence_time (s)")
    p.add_argument("--plant", default="", metavar="NAME=X,...", help="true-plant errors: mass, inertia, com, "
                   "encoder_noise, torque_limit (N m)")
    p.add_argument("--method", default="strategy-a", help="planner of the nominal plan (default strategy-a)")
    p.add_argument("--controller", default="pd", help="pd (the paper's law (13)) or computed-torque")
    p.add_argument("--estimate-period", type=float, default=1.0, help="s between estimates (default 1)")
    p.add_argument("--replan-budget", type=float, default=0.5, help="wall-clock budget of one replan, s")
    p.add_argument("--seed", type=int, default=0, help="first seed (the runs use seed … seed + runs − 1)")
    p.add_argument("--out", help="folder (default results/montecarlo-<problem stem>/); the same run is resumed")
    p.add_argument("--workers", type=int, help="worker processes of the local Dask cluster (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="connect to a running Dask scheduler instead")
    return p


def cmd_montecarlo(args) -> int:
    """Run ``rlocp montecarlo``; print one line and write the report; return 0."""
    from rlocp.closedloop.montecarlo import parse_errors, run_montecarlo  # noqa: PLC0415
    from rlocp.closedloop.report import summarize, write_report  # noqa: PLC0415
    from rlocp.closedloop.settings import ClosedLoopSettings, EstimateErrors, PlantErrors  # noqa: PLC0415

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise InputError("--workers sizes the local cluster; it cannot be combined with --scheduler")
    settings = ClosedLoopSettings(estimate_period=args.estimate_period, replan_budget=args.replan_budget,
                                  controller=args.controller, estimate_errors=parse_errors(args.errors, EstimateErrors),
                                  plant_errors=parse_errors(args.plant, PlantErrors))
    out = Path(args.out) if args.out else Path("results") / f"montecarlo-{Path(args.problem).stem}"
    summary = run_montecarlo(args.problem, out, args.runs, settings, method=args.method, seed0=args.seed,
                             workers=args.workers, scheduler=args.scheduler, progress=True)
    report = write_report(out)
    s = summarize(out)["modes"]
    print(f"{summary.ran} runs ({summary.skipped} skipped as done), {summary.wall_time:.1f} s; success open loop "
          f"{s['open-loop']['success_rate']:.0%}, closed loop {s['closed-loop']['success_rate']:.0%}; {report}")
    return 0
