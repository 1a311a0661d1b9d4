"""``rlocp export DIR``: every plan of a results folder as CSV, and the robot as URDF and MJCF.

Layout of the export folder (default ``DIR/export/``)::

    export.json      what was exported: the results folder, the rate, the columns, the torques' source
    <method>.csv     each plan (rlocp.export.plan_csv)
    robot.urdf       the assembled robot, its base the root link (rlocp.export.urdf)
    robot.xml        the same as MJCF, free-floating, zero gravity (rlocp.export.mjcf)

The robot comes from the run's problem file (``run.json``), which must be the file the run used
(its SHA-256). The folder is written beside its place and renamed into it, so an interrupted
export leaves nothing half-written; ``force`` replaces only an earlier export folder.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path
from typing import Callable

from rlocp import store
from rlocp.errors import InputError
from rlocp.export.plan_csv import check_rate, header, write_plan_csv

EXPORT_FILE = "export.json"
URDF_FILE = "robot.urdf"
MJCF_FILE = "robot.xml"


def _problem_of(run: dict, folder: Path, problem_file: str | Path | None):
    """The run's problem, loaded from its file (or ``problem_file``), checked against the hash."""
    from rlocp.problem import load_problem  # noqa: PLC0415
    path = Path(problem_file) if problem_file is not None else Path(str(run.get("problem_file", "")))
    if not path.is_file():
        raise InputError(f"the problem file of {folder}, {path}, is missing; pass --problem FILE (the file the run used)")
    recorded = run.get("problem_sha256")
    actual = hashlib.sha256(path.read_bytes()).hexdigest()
    if recorded and actual != recorded:
        raise InputError(f"{path} changed since the run in {folder} (SHA-256 {actual[:12]}…, the run's "
                         f"{str(recorded)[:12]}…): its robot may not be the one planned; pass --problem with the "
                         "file the run used")
    return load_problem(path, check_start=False)


def _check_out(out: Path, force: bool) -> None:
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise InputError(f"{out} is a file, not a folder; choose another --out")
        if not force:
            raise InputError(f"{out} exists; pass --force to replace it")
        if not (out / EXPORT_FILE).is_file():
            raise InputError(f"{out} is not an rlocp export folder (no {EXPORT_FILE}); --force replaces only "
                             "an export folder, so choose another --out")


def export_results(folder: str | Path, out: str | Path | None = None, rate: float | None = None,
                   force: bool = False, problem_file: str | Path | None = None,
                   log: Callable[[str], None] = print) -> Path:
    """Export a results folder of ``rlocp solve`` (module docstring).

    Parameters
    ----------
    folder : str or Path
        The results folder.
    out : str or Path, optional
        The export folder (default ``folder/export``).
    rate : float, optional
        CSV samples per second, Hz (default: each plan's own samples).
    force : bool
        Replace an earlier export folder at ``out``.
    problem_file : str or Path, optional
        The run's problem file, when it is no longer where ``run.json`` says.
    log : callable
        Message sink.

    Returns
    -------
    Path
        The export folder.

    Raises
    ------
    InputError
        A missing folder or one that is not a results folder, a rate ≤ 0, a changed or missing
        problem file, or an ``out`` that may not be written, one line.
    """
    from rlocp.export.mjcf import robot_mjcf  # noqa: PLC0415
    from rlocp.export.tree import robot_tree  # noqa: PLC0415
    from rlocp.export.urdf import robot_urdf  # noqa: PLC0415

    folder = Path(folder)
    run = store.read_run(folder)
    check_rate(rate)
    out = Path(out) if out is not None else folder / "export"
    _check_out(out, force)
    robot = _problem_of(run, folder, problem_file).robot
    tree = robot_tree(robot)
    tmp = store.temp_folder(out)
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            tmp.mkdir(parents=True)
        except OSError as exc:
            raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
        (tmp / URDF_FILE).write_text(robot_urdf(tree))
        (tmp / MJCF_FILE).write_text(robot_mjcf(tree))
        plans = {}
        for name in run.get("methods", []):
            if not (folder / name / store.PLAN_FILE).is_file():
                log(f"[{name}] has no {store.PLAN_FILE}; skipped")
                continue
            info = write_plan_csv(tmp / f"{name}.csv", robot, store.read_arrays(folder, name), rate)
            plans[name] = dict(info, file=f"{name}.csv")
            log(f"[{name}] {info['rows']} rows, torques from {info['torques']}")
        store.write_json(tmp / EXPORT_FILE, {
            "results_folder": str(folder.resolve()), "problem": run.get("problem"),
            "problem_sha256": run.get("problem_sha256"), "rate_hz": rate, "plans": plans,
            "columns": header(robot), "urdf": URDF_FILE, "mjcf": MJCF_FILE,
            "conventions": "docs/export.md: qpos = world pose of the base, then the joints; qvel = base "
                           "velocity (world linear, base-frame angular for a free base), then joint rates; "
                           "tau = joint torques (N·m); SI units, rad"})
        store.publish(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def add_export_parser(subparsers) -> None:
    """Add ``export`` to the CLI's subparsers."""
    p = subparsers.add_parser("export", help="write each plan as CSV and the robot as URDF and MJCF "
                              "(replay in MuJoCo, Drake, Basilisk)")
    p.add_argument("folder", help="results folder written by `rlocp solve`")
    p.add_argument("--rate", type=float, help="CSV samples per second, Hz (default: each plan's own samples)")
    p.add_argument("--out", help="export folder (default: FOLDER/export/)")
    p.add_argument("--force", action="store_true", help="replace an earlier export folder")
    p.add_argument("--problem", help="the run's problem file, if it moved since the run")


def cmd_export(args) -> int:
    """Run ``rlocp export``; return 0."""
    out = export_results(args.folder, out=args.out, rate=args.rate, force=args.force, problem_file=args.problem,
                         log=lambda s: print(s, flush=True))
    print(f"wrote {out}/ ({URDF_FILE}, {MJCF_FILE}, one CSV per plan; {EXPORT_FILE} says what is in it)")
    return 0


def export_manifest(out: str | Path) -> dict:
    """``export.json`` of an export folder."""
    return json.loads((Path(out) / EXPORT_FILE).read_text())
