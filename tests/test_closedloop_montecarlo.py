"""The closed-loop Monte Carlo on Dask: rows in the sweep's table, a killed worker, resume, the
report, and the CLI's bad input. Small: a 20 s planar capture, 3 seeds, 2 workers."""

from __future__ import annotations

import json

import pytest

from rlocp.cli import main
from rlocp.closedloop import ClosedLoopSettings, EstimateErrors
from rlocp.closedloop.montecarlo import MODES, run_montecarlo
from rlocp.closedloop.report import summarize, write_report
from rlocp.store import read_rows

from conftest import PROBLEMS, busy_worker_killer

SETTINGS = ClosedLoopSettings(estimate_errors=EstimateErrors(center=0.005, convergence_time=3.0))


@pytest.fixture(scope="module")
def short_problem(tmp_path_factory):
    path = tmp_path_factory.mktemp("mc") / "short.py"
    path.write_text("import dataclasses\nfrom rlocp.problem import load_problem\n"
                    f"problem = dataclasses.replace(load_problem({str(PROBLEMS / 'stationary.py')!r}), T=12.0, "
                    "name='short')\n")
    return path


def test_killed_worker_and_resume(short_problem, tmp_path):
    """SIGKILL a busy worker after the first row: every seed still gets both rows (the killed run is
    run again, or recorded as worker-lost), earlier rows are untouched; a second call runs nothing
    new, and a larger --runs runs only the new seeds. Three seeds on two workers, so that when the
    first row arrives a worker is still busy (with two, both could have finished by then)."""
    out = tmp_path / "mc"
    kill_busy_worker, killed, snapshot = busy_worker_killer(out / "table")

    s = run_montecarlo(short_problem, out, 3, SETTINGS, method="task-level", workers=2, on_row=kill_busy_worker)
    assert killed, "no busy worker was found to kill"
    rows = read_rows(out / "table")
    assert s.ran == 3 and len(rows) == 6
    assert sorted((int(r["param.seed"]), r["method"]) for r in rows) == [(i, m) for i in range(3) for m in sorted(MODES)]
    for name, data in snapshot.items():
        assert (out / "table" / name).read_bytes() == data
    for r in rows:
        assert r["outcome"] == "worker-lost" and "died" in r["message"] or r["terminal_position_error"] is not None
    closed = [r for r in rows if r["method"] == "closed-loop" and r["outcome"] != "worker-lost"]
    assert closed and all(r["estimates"] > 5 and len(r["replan_walls"]) >= r["replans"] for r in closed)
    again = run_montecarlo(short_problem, out, 3, SETTINGS, method="task-level", workers=1)
    assert again.ran == 0 and again.skipped == 3
    more = run_montecarlo(short_problem, out, 4, SETTINGS, method="task-level", workers=1)
    assert more.ran == 1 and len(read_rows(out / "table")) == 8
    summary = summarize(out)
    assert summary["runs"] == 4 and set(summary["modes"]) == set(MODES)
    report = write_report(out)
    assert "closed loop" in report.read_text() and (out / "montecarlo.png").is_file()
    assert json.loads((out / "montecarlo.json").read_text())["seeds"] == [0, 1, 2, 3]
    with pytest.raises(Exception, match="another problem, method or settings"):
        run_montecarlo(short_problem, out, 1, ClosedLoopSettings(), method="task-level", workers=1)


@pytest.mark.parametrize("argv, needle", [
    (["--runs", "0"], "--runs"),
    (["--runs", "2", "--errors", "omega=nan"], "estimate_errors.omega"),
    (["--runs", "2", "--errors", "velocity=0.01"], "velocity"),
    (["--runs", "2", "--plant", "mass=-0.1"], "plant_errors.mass"),
    (["--runs", "2", "--controller", "lqr"], "controller"),
    (["--runs", "2", "--replan-budget", "0"], "replan_budget"),
    (["--runs", "2", "--estimate-period", "200"], "longer than T"),
    (["--runs", "2", "--errors", "spin=1"], "unknown error field"),
])
def test_bad_input_is_one_line_exit_2(argv, needle, capsys, tmp_path):
    code = main(["montecarlo", str(PROBLEMS / "spinning.py"), "--out", str(tmp_path / "x"), *argv])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()
