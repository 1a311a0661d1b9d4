"""Errors, not tracebacks, and no silent deletion (issue 13, item 2; the start check of item 1).

Every bad ``--out`` is refused in one line with exit code 2 before any method runs, ``--force``
replaces only an rlocp results folder, and nothing is left behind on an error.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from conftest import PROBLEMS, assert_one_line_error, run_cli

STATIONARY = str(PROBLEMS / "stationary.py")

#: A problem with the arms stretched out (φ = 0, a singular start pose) and no method settings.
STRETCHED = """\
from rlocp import Problem, Target, paper_robot

problem = Problem(name="stretched", robot=paper_robot(),
                  target=Target(center=(2.0, 1.0), radius=0.5, spin=0.02,
                                grapple_points=((2.0, 1.5), (2.0, 0.5)), points_at="capture"),
                  phi0=(0.0,) * 6, T=120.0)
"""


def _no_leftovers(folder: Path) -> None:
    hidden = [p.name for p in folder.iterdir() if p.name.startswith(".")]
    assert not hidden, hidden


def _as_unprivileged_user() -> list[str]:
    """The command prefix that runs rlocp as a non-root user: none for a non-root user; as root,
    ``setpriv`` to nobody (root may write into a read-only folder); the test is skipped without it."""
    if os.geteuid() != 0:
        return []
    import shutil  # noqa: PLC0415
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv: root may write into a read-only folder (the case "
                    "under a regular file covers an unwritable --out for root)")
    return ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]


def test_unwritable_out_is_one_line():
    """A read-only folder as the parent of --out: one line, exit 2, nothing written."""
    prefix = _as_unprivileged_user()
    locked = Path(tempfile.mkdtemp(prefix="rlocp-locked-"))  # in the world-traversable temp folder
    locked.chmod(0o555)
    try:
        proc = subprocess.run([*prefix, sys.executable, "-m", "rlocp", "solve", STATIONARY, "--methods", "task-level",
                               "--out", str(locked / "res")], capture_output=True, text=True,
                              cwd=tempfile.gettempdir(), env=dict(os.environ, MPLBACKEND="Agg"), timeout=600)
        assert_one_line_error(proc, "cannot write results folder", "permission")
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)
        locked.rmdir()


def test_out_below_a_regular_file_is_one_line(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("not a folder")
    proc = run_cli("solve", STATIONARY, "--methods", "task-level", "--out", str(f / "res"))
    assert_one_line_error(proc, "cannot write results folder", "is a file")
    assert f.read_text() == "not a folder"


def test_force_on_a_regular_file_is_refused(tmp_path):
    f = tmp_path / "res"
    f.write_text("a file, not results")
    proc = run_cli("solve", STATIONARY, "--methods", "task-level", "--out", str(f), "--force")
    assert_one_line_error(proc, "is a file")
    assert f.read_text() == "a file, not results"
    assert "results in" not in proc.stdout
    _no_leftovers(tmp_path)


def test_force_on_a_folder_without_run_json_is_refused(tmp_path):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "holiday.jpg").write_text("unrelated")
    proc = run_cli("solve", STATIONARY, "--methods", "task-level", "--out", str(out), "--force")
    assert_one_line_error(proc, "not an rlocp results folder", "run.json")
    assert sorted(p.name for p in out.iterdir()) == ["holiday.jpg"]
    _no_leftovers(tmp_path)


def test_force_replaces_a_results_folder(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "run.json").write_text("{}")
    (out / "stale.txt").write_text("from an older run")
    proc = run_cli("solve", STATIONARY, "--methods", "task-level", "--no-figures", "--out", str(out), "--force")
    assert proc.returncode == 0, proc.stderr
    assert not (out / "stale.txt").exists()
    assert json.loads((out / "run.json").read_text())["methods"] == ["task-level"]
    _no_leftovers(tmp_path)


def test_solve_help_lists_the_methods_in_run_order():
    """The heuristics in registration order, then the OCPs: ocp after ocp-reduced, whose plan its
    default warm_start names (the method kind and the warm start decide, not a list of names)."""
    from rlocp.registry import METHODS, get_method  # noqa: PLC0415
    get_method("task-level")  # loads the built-in methods
    assert get_method("ocp").default_settings().solver.warm_start == "ocp-reduced"
    expected = [n for n in METHODS if METHODS[n].kind == "heuristic"] + ["ocp-reduced", "ocp"]
    assert sorted(expected) == sorted(METHODS)
    proc = run_cli("solve", "--help")
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())
    assert "methods, in the order they run: " + ", ".join(expected) + "." in text, text
    positions = [text.index(n + ",") if n != expected[-1] else text.index(n + ".") for n in expected]
    assert positions == sorted(positions)


def test_info_into_a_closed_pipe_has_no_traceback():
    """``rlocp info … | head -1``: the reader closes the pipe before rlocp writes."""
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "rlocp", "info", STATIONARY], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tempfile.gettempdir(), env=env)
    proc.stdout.close()  # rlocp is still importing: every write it makes meets a closed pipe
    err = proc.stderr.read().decode()
    proc.wait(timeout=300)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert proc.returncode == 141


def test_singular_start_is_refused_before_any_method_and_leaves_no_results(tmp_path):
    """The start check runs in the problem's validation: one line in the user's terms, no method
    runs, and the default results/ parent is not created."""
    p = tmp_path / "stretched.py"
    p.write_text(STRETCHED)
    proc = run_cli("solve", str(p), "--methods", "strategy-a,task-level", cwd=tmp_path)
    assert_one_line_error(proc, "start pose", "singular", "arm1", "generalized jacobian")
    assert "planning" not in proc.stdout
    assert not (tmp_path / "results").exists()


def test_info_prints_a_singular_start_with_a_warning(tmp_path):
    p = tmp_path / "stretched.py"
    p.write_text(STRETCHED)
    proc = run_cli("info", str(p))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("problem stretched: paper planar dual-arm (planar)")
    warnings = [ln for ln in proc.stdout.splitlines() if "warning:" in ln]
    assert len(warnings) == 1 and "singular" in warnings[0] and "arm1" in warnings[0]
    info = json.loads(run_cli("info", str(p), "--json").stdout)
    assert len(info["warnings"]) == 1 and "singular" in info["warnings"][0]


def test_an_error_inside_the_run_leaves_no_folders(tmp_path, monkeypatch):
    """runner.solve removes its temporary folder and the parents it created when a method raises."""
    from rlocp import InputError, load_problem, runner  # noqa: PLC0415

    def broken(*args, **kwargs):
        raise InputError("broken on purpose")

    monkeypatch.setattr(runner, "run_method", broken)
    problem = load_problem(STATIONARY)
    out = tmp_path / "a" / "b" / "res"
    with pytest.raises(InputError, match="broken on purpose"):
        runner.solve(STATIONARY, problem, ["task-level"], out, figures=False, log=lambda s: None)
    assert list(tmp_path.iterdir()) == []


def test_store_writes_and_reads_the_layout(tmp_path):
    """rlocp.store owns the results folder: what write_method and publish write, load_results reads
    back (arrays bit for bit, metrics and solver statistics as JSON), in run.json's order."""
    import numpy as np  # noqa: PLC0415

    from rlocp import PlanResult, load_problem, store  # noqa: PLC0415
    from rlocp.simulation import compute_metrics, simulate  # noqa: PLC0415

    problem = load_problem(STATIONARY)
    q0, nv, m = problem.q0, problem.robot.nv, len(problem.robot.task_names)
    plan = PlanResult(method="rest", success=True, status="success", message="at rest", t=np.array([0.0, 1.0]),
                      q=np.array([q0, q0]), v=np.zeros((2, nv)), task_velocities=np.zeros((2, m)),
                      singularity_index=np.ones(2), stats={"iterations": np.int64(3)})
    sim = simulate(problem, plan)
    metrics = compute_metrics(problem, plan, sim, 0.5)
    out = tmp_path / "res"
    tmp = store.temp_folder(out)
    for name in ("b-method", "a-method"):
        store.write_method(tmp / name, plan, sim, metrics)
    store.write_json(tmp / store.RUN_FILE, {"methods": ["b-method", "a-method"]})
    assert not store.is_results_folder(out)
    store.publish(tmp, out)
    assert store.is_results_folder(out) and not tmp.exists()
    res = store.load_results(out)
    assert [r["name"] for r in res["methods"]] == ["b-method", "a-method"]
    got = res["methods"][0]
    assert got["metrics"] == json.loads(json.dumps(metrics)) and got["solver"].to_dict() == {"iterations": 3}
    arrays = store.read_arrays(out, "b-method", "plan")
    assert set(arrays) == set(plan.arrays()) and all(np.array_equal(arrays[k], v) for k, v in plan.arrays().items())
    assert np.array_equal(store.read_arrays(out, "a-method", "sim")["q"], sim.q)
    # publishing again replaces the earlier results and leaves nothing beside them
    tmp2 = store.temp_folder(out)
    store.write_method(tmp2 / "c-method", plan, sim, metrics)
    store.write_json(tmp2 / store.RUN_FILE, {"methods": ["c-method"]})
    store.publish(tmp2, out)
    assert sorted(p.name for p in out.iterdir()) == ["c-method", "run.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]
