"""Command-line interface: ``rlocp info``, ``solve``, ``report``, ``sweep`` and ``export``.

Bad input raises :class:`rlocp.errors.RlocpError`; :func:`main` prints it as one line on stderr
and returns exit code 2. A failed OCP exits 3, an interrupt 130 (Ctrl-C) or 143 (SIGTERM, as sent
by ``timeout``, Slurm at a time limit or systemd; handled as Ctrl-C), and a closed stdout
(``| head``) 141 without a traceback. Nothing else is caught, so a bug still shows its traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from typing import Sequence

import numpy as np

import rlocp
from rlocp.errors import RlocpError
from rlocp.model_info import model_info

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
#: Exit code after SIGTERM, as for a process killed by it.
EXIT_TERMINATED = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM (:func:`_on_sigterm`): a ``KeyboardInterrupt``, so every
    path that cleans up after Ctrl-C cleans up after SIGTERM too."""


#: Whether SIGTERM arrived during this :func:`main` (a sweep catches the interrupt itself).
_SIGTERM_SEEN = {"seen": False}


def _on_sigterm(signum, frame):  # noqa: ARG001 - signal handler API
    _SIGTERM_SEEN["seen"] = True
    raise Terminated()


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit code 2."""

    #: A callable giving the epilog when the help is shown (so that it may import heavy modules).
    lazy_epilog = None

    def error(self, message):  # noqa: D401 - argparse API
        raise RlocpError(message)

    def format_help(self):
        if self.lazy_epilog is not None:
            self.epilog = self.lazy_epilog()
        return super().format_help()


def method_names_in_run_order() -> list[str]:
    """Every registered method, in the order ``rlocp solve`` runs them (:func:`rlocp.registry.run_order`)."""
    from rlocp.registry import run_order  # noqa: PLC0415
    return run_order()


def _solve_epilog() -> str:
    """The ``solve`` help's list of the registered methods."""
    return ("methods, in the order they run: " + ", ".join(method_names_in_run_order())
            + ". Without --methods: the heuristics the problem configures, then ocp-reduced and ocp.")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rlocp", description="Reactionless trajectory optimization for "
                     "free-floating dual-arm space robots.")
    parser.add_argument("--version", action="version", version=f"rlocp {rlocp.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    info = sub.add_parser("info", help="print the model of a problem file")
    info.add_argument("problem", help="problem file (.py defining `problem`)")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    solve = sub.add_parser("solve", help="run methods on a problem, simulate and score each")
    solve.lazy_epilog = _solve_epilog
    solve.add_argument("problem", help="problem file (.py defining `problem`)")
    solve.add_argument("--methods", help="comma-separated method names, run in the order given (listed "
                       "below; default: every heuristic the problem configures, then ocp-reduced and ocp)")
    solve.add_argument("--out", help="results folder (default: results/<problem file stem>/)")
    solve.add_argument("--force", action="store_true", help="replace an existing results folder (only one "
                       "that rlocp wrote: it holds run.json)")
    solve.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    report = sub.add_parser("report", help="regenerate report.html and report.md from stored results")
    report.add_argument("folder", help="results folder written by `rlocp solve` or `rlocp sweep`")
    from rlocp.sweep.cli import add_sweep_parser  # noqa: PLC0415
    add_sweep_parser(sub)
    from rlocp.export.folder import add_export_parser  # noqa: PLC0415
    add_export_parser(sub)
    from rlocp.closedloop.cli import add_montecarlo_parser  # noqa: PLC0415
    add_montecarlo_parser(sub)
    return parser


def _cmd_info(args) -> int:
    from rlocp.problem import load_problem  # noqa: PLC0415
    info = model_info(load_problem(args.problem, check_start=False))
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"problem {info['problem']}: {info['robot']} ({'planar' if info['planar'] else 'spatial'})")
    print(f"  DOF: nq = {info['nq']}, nv = {info['nv']}, {info['n_arms']} arms, {info['n_joints']} joints")
    print(f"  mass: base {info['base_mass']:.3f} kg, total {info['total_mass']:.3f} kg")
    print(f"  DOR = {info['dor']}; independent {', '.join(info['independent'])}; "
          f"dependent {', '.join(info['dependent'])}")
    print(f"  S(H_bh^d) at start = {info['singularity_index']:.6g}; GJM indices "
          + ", ".join(f"{g:.6g}" for g in info["gjm_index"]))
    for k, (p, o) in enumerate(zip(info["ee_positions"], info["ee_orientations"]), start=1):
        ori = f"{o:+.6f} rad" if info["planar"] else "R = " + json.dumps(np.round(o, 6).tolist())
        print(f"  EE{k}: position {np.round(p, 6).tolist()} m, orientation {ori}")
    for w in info["warnings"]:
        print(f"  warning: {w} (rlocp solve refuses it)")
    return 0


EXIT_OCP_FAILED = 3


def _solve_in_this_process(args, problem, methods, out, resolved) -> int:
    from rlocp import runner  # noqa: PLC0415

    runs = runner.solve(args.problem, problem, methods, out, force=args.force,
                        figures=not args.no_figures, argv=sys.argv,
                        log=lambda s: print(s, flush=True), resolved=resolved)
    print(f"results in {out}/")
    for run in runs:
        print(runner.summary_line(run.metrics))
    from rlocp import store  # noqa: PLC0415
    from rlocp.report.verdict import verdict_lines  # noqa: PLC0415
    for line in verdict_lines(store.read_run(out)["verdict"]):  # the verdict run.json holds
        print(line)
    from rlocp.registry import kind_of  # noqa: PLC0415
    failed_ocp = [r.name for r in runs if kind_of(r.name) == "ocp" and not r.plan.success]
    return EXIT_OCP_FAILED if failed_ocp else 0


def _own_process_group(pid: int) -> None:
    """Make ``pid`` (0: this process) the leader of its own process group, so that the solve's
    background figure writers (rlocp/report/background.py) can be killed with it."""
    try:
        os.setpgid(pid, 0)
    except OSError:  # already done by the other side, or the child has exited
        pass


def _kill_group(child) -> None:
    """SIGKILL the solve child and every process of its group (its background figure writers)."""
    try:
        os.killpg(child.pid, signal.SIGKILL)
    except OSError:  # the group does not exist (yet): kill the child alone
        child.kill()


def _solve_worker(args, problem, methods, out, resolved) -> None:
    """Child process body: solve and exit with the CLI's code."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a SIGTERM sent to the child alone ends it at once
    _own_process_group(0)
    try:
        code = _solve_in_this_process(args, problem, methods, out, resolved)
    except RlocpError as exc:
        print(f"rlocp: error: {exc}", file=sys.stderr, flush=True)
        code = EXIT_BAD_INPUT
    sys.stdout.flush()
    os._exit(code)


def _cmd_solve(args) -> int:
    """Validate in this process, then solve in a forked child.

    Ipopt and CasADi's compiled code do not return to Python while they run, so a SIGINT would
    wait for the whole solve. The parent stays responsive: on Ctrl-C or SIGTERM it kills the
    child's process group (the child, its compiler and figure writers), removes the child's
    temporary results folder, its compile folders in the cache and the parent folders it created
    (if empty), and exits with code 130 or 143, leaving earlier results intact. A child killed
    from outside (the OOM killer) is reported in one line, with exit code 128 + its signal.
    """
    import multiprocessing as mp  # noqa: PLC0415
    import shutil  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    from rlocp import runner, store  # noqa: PLC0415
    from rlocp.problem import load_problem  # noqa: PLC0415

    problem = load_problem(args.problem)
    methods = runner.parse_methods(args.methods, problem)
    out = Path(args.out) if args.out else Path("results") / Path(args.problem).stem
    store.check_out_dir(out, args.force)
    resolved = runner.check_methods(problem, methods)  # the settings' one resolution and validation
    sys.stdout.flush()
    created = store.missing_parents(out)  # the child creates these; removed again if it is killed
    child = mp.get_context("fork").Process(target=_solve_worker, args=(args, problem, methods, out, resolved))

    def clean_up() -> None:  # what the killed child could not remove itself
        from rlocp.ocp.nlp.compiled import remove_temp_entries  # noqa: PLC0415
        shutil.rmtree(store.temp_folder(out, child.pid), ignore_errors=True)
        remove_temp_entries(child.pid)
        store.remove_empty(created)

    try:
        child.start()
        _own_process_group(child.pid)  # also set in the child: whichever runs first
        while child.is_alive():
            child.join(0.2)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (Terminated)
        if child.pid is not None:
            _kill_group(child)
            child.join()
            clean_up()
        raise
    if child.exitcode is not None and child.exitcode >= 0:
        return child.exitcode
    _kill_group(child)  # the child was killed by a signal: its figure writers go too
    clean_up()
    if child.exitcode is None:
        return EXIT_INTERRUPTED
    name = signal.Signals(-child.exitcode).name if -child.exitcode in signal.valid_signals() else str(-child.exitcode)
    why = " (out of memory?)" if -child.exitcode == signal.SIGKILL else ""
    print(f"rlocp: the solve process was killed by {name}{why}; no results were written", file=sys.stderr)
    return 128 - child.exitcode


def _cmd_report(args) -> int:
    from rlocp.store.table import is_sweep_folder  # noqa: PLC0415
    if is_sweep_folder(args.folder):
        from rlocp.sweep.report import write_sweep_report  # noqa: PLC0415
        print(f"wrote {write_sweep_report(args.folder)}")
        return 0
    from rlocp.report.html import write_report  # noqa: PLC0415
    html_path, md_path = write_report(args.folder)
    print(f"wrote {html_path} and {md_path}")
    return 0


def _cmd_sweep(args) -> int:
    from rlocp.sweep.cli import cmd_sweep  # noqa: PLC0415
    return cmd_sweep(args)


def _cmd_export(args) -> int:
    from rlocp.export.folder import cmd_export  # noqa: PLC0415
    return cmd_export(args)


def _cmd_montecarlo(args) -> int:
    from rlocp.closedloop.cli import cmd_montecarlo  # noqa: PLC0415
    return cmd_montecarlo(args)


_COMMANDS = {"info": _cmd_info, "solve": _cmd_solve, "report": _cmd_report, "sweep": _cmd_sweep,
             "export": _cmd_export, "montecarlo": _cmd_montecarlo}


#: Exit code when stdout is closed early (``rlocp info … | head``), as for a process killed by SIGPIPE.
EXIT_BROKEN_PIPE = 128 + 13


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 ok, 2 bad input, 3 a failed OCP, 130 interrupted,
    143 terminated by SIGTERM, 141 stdout closed early)."""
    previous = _handle_sigterm()
    _SIGTERM_SEEN["seen"] = False
    args = None
    try:
        args = _build_parser().parse_args(argv)
        import rlocp.bridge  # noqa: F401, PLC0415  (checks the bridge against pin/casadi)
        from rlocp.runtime import current  # noqa: PLC0415
        current()  # the environment, read once: a bad value stops here, in one line
        code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        if code == EXIT_INTERRUPTED and _SIGTERM_SEEN["seen"]:  # a sweep, which kept its finished cells
            print("rlocp: terminated (SIGTERM); finished cells are kept", file=sys.stderr)
            return EXIT_TERMINATED
        return code
    except RlocpError as exc:
        print(f"rlocp: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        what = "terminated (SIGTERM)" if terminated else "interrupted"
        kept = ("finished cells are kept" if getattr(args, "command", None) == "sweep"
                else "no results were written")
        print(f"rlocp: {what}; {kept}", file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (``| head``): silence the rest, as the Python docs advise
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _handle_sigterm():
    """Make SIGTERM raise :class:`Terminated` in the main thread; return the previous handler
    (None when this is not the main thread, where signals cannot be handled)."""
    import threading  # noqa: PLC0415
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _on_sigterm)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
