"""The results folder of ``rlocp solve``: this module alone writes and reads its layout.

Layout of a results folder ``DIR``::

    DIR/run.json                 problem hash, versions, command line, timestamps, parameters
    DIR/<method>/plan.npz        the planned trajectory (``PlanResult.arrays()``)
    DIR/<method>/sim.npz         the forward simulation (``SimResult.arrays()``)
    DIR/<method>/metrics.json    the scores (docs/metrics.md)
    DIR/<method>/solver.json     the solver statistics (``PlanResult.stats.to_dict()``, when there are any)
    DIR/<method>/*.png           figures
    DIR/comparison/*.png         the methods overlaid
    DIR/comparison/view3d.json   the 3-D view of every plan (:mod:`rlocp.report.view3d`)
    DIR/report.html, report.md   the report (:mod:`rlocp.report.html`)

A run writes everything into :func:`temp_folder` beside ``DIR`` and :func:`publish` renames it into
place at the end, so an interrupted run leaves neither a half-written ``DIR`` nor a damaged
earlier one. A folder counts as a results folder when it holds ``run.json``
(:func:`is_results_folder`); ``--force`` replaces nothing else (:func:`check_out_dir`). As in
do-mpc's ``data.py``, writing and reading live together here, so the runner and the report cannot
disagree on a name.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any, Callable

import numpy as np

from rlocp.errors import InputError
from rlocp.results import SolverStats

RUN_FILE = "run.json"
PLAN_FILE = "plan.npz"
SIM_FILE = "sim.npz"
METRICS_FILE = "metrics.json"
SOLVER_FILE = "solver.json"
COMPARISON_FOLDER = "comparison"
VIEW_FILE = "view3d.json"


# --- names -------------------------------------------------------------------------------------
def temp_folder(out_dir: str | Path, pid: int | None = None) -> Path:
    """The hidden folder beside ``out_dir`` that process ``pid`` (default: this one) writes into."""
    out_dir = Path(out_dir)
    return out_dir.parent / f".{out_dir.name}.tmp-{os.getpid() if pid is None else pid}"


def _old_folder(out_dir: Path) -> Path:
    """Where :func:`publish` moves the results it replaces, until the new ones are in place."""
    return out_dir.parent / f".{out_dir.name}.old-{os.getpid()}"


def is_results_folder(path: str | Path) -> bool:
    """True for a folder that ``rlocp solve`` wrote (it holds ``run.json``)."""
    return (Path(path) / RUN_FILE).is_file()


def check_out_dir(out_dir: str | Path, force: bool = False) -> None:
    """Refuse a results folder that cannot be written or must not be replaced.

    ``force`` replaces only a results folder (:func:`is_results_folder`): an existing file, or a
    folder without ``run.json``, is refused, and so is a location whose nearest existing parent
    is not a writable folder.

    Raises
    ------
    InputError
        One line naming the folder and the reason.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() or out_dir.is_symlink():
        if not out_dir.is_dir():
            raise InputError(f"results folder {out_dir} is a file, not a folder; choose another --out")
        if not force:
            raise InputError(f"results folder {out_dir} exists; pass --force to overwrite it")
        if not is_results_folder(out_dir):
            raise InputError(f"{out_dir} is not an rlocp results folder (no {RUN_FILE}); --force replaces only "
                             "a results folder, so choose another --out or remove it yourself")
    parent = out_dir.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"cannot write results folder {out_dir}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write results folder {out_dir}: no permission to write in {parent}")


def missing_parents(folder: str | Path) -> list[Path]:
    """The parents of ``folder`` that do not exist yet, deepest first (those a run would create)."""
    missing = []
    p = Path(folder).absolute().parent
    while not p.exists():
        missing.append(p)
        p = p.parent
    return missing


def remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) as long as they are empty: undo :func:`missing_parents`'s
    creations after an error, never touching a folder that holds anything."""
    for d in folders:
        try:
            d.rmdir()
        except OSError:
            break


# --- writing -----------------------------------------------------------------------------------
def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serializable: {type(o).__name__}")


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented, key-sorted JSON (numpy scalars and arrays as numbers and lists)."""
    Path(path).write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def write_method(folder: str | Path, plan, sim, metrics: dict) -> Path:
    """Write one method's plan, simulation, metrics and solver statistics into ``folder`` (created).

    Parameters
    ----------
    folder : str or Path
        ``<temp folder>/<method>``; it must not exist.
    plan : PlanResult
    sim : SimResult
    metrics : dict
        :func:`rlocp.simulation.compute_metrics` of the two.

    Returns
    -------
    Path
        The folder (figures go beside these files).
    """
    folder = Path(folder)
    folder.mkdir(parents=True)
    np.savez(folder / PLAN_FILE, **plan.arrays())
    np.savez(folder / SIM_FILE, **sim.arrays())
    write_json(folder / METRICS_FILE, metrics)
    if not plan.stats.empty:
        write_json(folder / SOLVER_FILE, plan.stats.to_dict())
    return folder


def publish(tmp: str | Path, out_dir: str | Path) -> None:
    """Rename the finished ``tmp`` to ``out_dir``, replacing an earlier results folder there.

    The earlier folder is moved aside first and deleted only once the new one is in place.
    Callers check ``out_dir`` with :func:`check_out_dir` before the run.
    """
    tmp, out_dir = Path(tmp), Path(out_dir)
    if out_dir.exists():
        old = _old_folder(out_dir)
        out_dir.rename(old)
        tmp.rename(out_dir)
        shutil.rmtree(old)
    else:
        tmp.rename(out_dir)


# --- reading -----------------------------------------------------------------------------------
def read_run(folder: str | Path) -> dict:
    """``run.json`` of a results folder.

    Raises
    ------
    InputError
        If ``folder`` does not exist, or is not a results folder.
    """
    folder = Path(folder)
    if not folder.exists():
        raise InputError(f"{folder} does not exist")
    if not folder.is_dir():
        raise InputError(f"{folder} is a file, not a results folder")
    if not is_results_folder(folder):
        raise InputError(f"{folder} is not an rlocp results folder (no {RUN_FILE})")
    return json.loads((folder / RUN_FILE).read_text())


def read_method(folder: str | Path, name: str, figure_key: Callable[[Path], Any] | None = None) -> dict:
    """One method's stored files.

    Parameters
    ----------
    folder : str or Path
        The results folder.
    name : str
        The method's name (its subfolder).
    figure_key : callable, optional
        Sort key of the figure paths (default: by name).

    Returns
    -------
    dict
        ``name``, ``metrics`` (dict), ``solver`` (:class:`~rlocp.results.SolverStats` of
        ``solver.json``, or None without one), ``figures`` (PNG paths), ``folder`` (Path).

    Raises
    ------
    InputError
        If the method's ``metrics.json`` is missing.
    """
    sub = Path(folder) / name
    metrics = sub / METRICS_FILE
    if not metrics.is_file():
        raise InputError(f"{folder}: method {name!r} has no {METRICS_FILE}")
    solver = sub / SOLVER_FILE
    return {"name": name, "metrics": json.loads(metrics.read_text()),
            "solver": SolverStats.from_mapping(json.loads(solver.read_text())) if solver.is_file() else None,
            "figures": sorted(sub.glob("*.png"), key=figure_key), "folder": sub}


def read_arrays(folder: str | Path, name: str, which: str = "plan") -> dict[str, np.ndarray]:
    """The arrays of a method's ``plan.npz`` (``which="plan"``) or ``sim.npz`` (``"sim"``)."""
    files = {"plan": PLAN_FILE, "sim": SIM_FILE}
    if which not in files:
        raise InputError(f"which must be 'plan' or 'sim', not {which!r}")
    with np.load(Path(folder) / name / files[which]) as data:
        return {k: data[k] for k in data.files}


def load_results(folder: str | Path, figure_key: Callable[[Path], Any] | None = None) -> dict:
    """``run.json`` and every method's files, in the order of ``run.json``'s ``methods``.

    Returns
    -------
    dict
        ``{"run": run.json, "methods": [read_method(...), ...], "folder": Path,
        "comparison": [PNG paths of the overlaid figures]}``.
    """
    folder = Path(folder)
    run = read_run(folder)
    methods = [read_method(folder, name, figure_key) for name in run["methods"]]
    comparison = sorted((folder / COMPARISON_FOLDER).glob("*.png"))
    return {"run": run, "methods": methods, "folder": folder, "comparison": comparison}
