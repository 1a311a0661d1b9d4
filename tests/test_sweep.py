"""`rlocp sweep` (issue 12): variants, the atomic table, the Dask engine, resume, a killed worker,
Ctrl-C, bad --vary specs, an unreachable variant, and the envelope report."""

from __future__ import annotations

import hashlib
import json
import os
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import PROBLEMS, busy_worker_killer
from rlocp.cli import main
from rlocp import InputError, load_problem
from rlocp.simulation import METRIC_KEYS
from rlocp.sweep.driver import plan_sweep
from rlocp.sweep import make_variant, run_sweep
from rlocp.sweep.engine import Cell, ProblemSource, run_cell, run_cells
from rlocp.sweep.spec import grid, parse_all, parse_vary
from rlocp.store import read_rows, write_row
from rlocp.sweep.variants import STATUS_UNREACHABLE, VariantError

SPINNING = PROBLEMS / "spinning.py"

#: The paper's problem with an ocp-reduced at small N (about 3 s a solve instead of 20–40 s).
SMALL_OCP = f'''
from dataclasses import replace
from rlocp.ocp.settings import BuildSettings, OcpReducedSettings
from rlocp.problem import load_problem
_base = load_problem({str(SPINNING)!r})
problem = replace(_base, name="spinning-small-ocp",
                  methods=_base.methods + (OcpReducedSettings(N=10, substeps=2,
                                                              build=BuildSettings(compiled=False)),))
'''


@pytest.fixture(scope="module")
def base():
    return load_problem(SPINNING)


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """Spin 0.02, 0.04, 0.06 × task-level, strategy-a, ocp-reduced (N = 10) on 2 workers: 9 cells."""
    d = tmp_path_factory.mktemp("sweep")
    problem_file = d / "small_ocp.py"
    problem_file.write_text(SMALL_OCP)
    out = d / "out"
    args = ["sweep", str(problem_file), "--vary", "spin=0.02:0.06:3", "--methods",
            "task-level,strategy-a,ocp-reduced", "--workers", "2", "--out", str(out), "--no-progress"]
    # the interpreted solver (build.compiled=False above): compiling the NLP to C (rlocp.ocp.nlp.compiled)
    # took 6 min per worker on a loaded 2-core machine, and this test is about the sweep, not the solver
    code = main(args)
    return {"code": code, "out": out, "args": args, "rows": read_rows(out / "table")}


# --- specs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("spec, needle", [
    ("omega=0:1:3", "unknown parameter 'omega'"),
    ("spin=", "empty range"),
    ("spin=0.01:0.01:4", "empty range"),
    ("spin=nan,0.02", "not a finite number"),
    ("T=60:inf:3", "not a finite number"),
    ("spin=0:0.06:0", "count must be at least 1"),
    ("spin=0,0", "given twice"),
    ("center.z=1,2", "needs a spatial problem"),
    ("phi0=0,1", "PHI0_POSES"),
    ("grapple=2/1.5/2", "needs 4 coordinates"),
])
def test_bad_vary_is_one_line_exit_2(spec, needle, capsys, tmp_path):
    code = main(["sweep", str(SPINNING), "--vary", spec, "--out", str(tmp_path / "o"), "--no-progress"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert needle.lower() in err[0].lower(), err[0]
    assert not (tmp_path / "o").exists()


def test_out_must_be_a_sweep_folder(tmp_path, capsys):
    (tmp_path / "solve").mkdir()
    (tmp_path / "solve" / "run.json").write_text("{}")
    (tmp_path / "file").write_text("")
    for out, needle in ((tmp_path / "solve", "not a sweep folder"), (tmp_path / "file", "is a file")):
        assert main(["sweep", str(SPINNING), "--vary", "spin=0,0.01", "--out", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err
    assert sorted(p.name for p in (tmp_path / "solve").iterdir()) == ["run.json"]


def test_unreachable_scheduler_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("rlocp.sweep.engine.CONNECT_TIMEOUT", 1)
    for address in ("tcp://127.0.0.1:1", "not-an-address"):
        code = main(["sweep", str(SPINNING), "--vary", "spin=0,0.01", "--methods", "task-level",
                     "--scheduler", address, "--out", str(tmp_path / "o"), "--no-progress", "--no-report"])
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert code == 2 and len(err) == 1 and "cannot connect to the Dask scheduler" in err[0], err


def test_specs_and_grid():
    s = parse_vary("spin=0:0.06:13")
    assert len(s.values) == 13 and s.values[0] == 0.0 and s.values[-1] == pytest.approx(0.06)
    assert np.allclose(np.diff(s.values), 0.005)
    assert parse_vary("spin=0.02:0.06:3").values == (0.02, 0.04, 0.06)  # as typed in a list
    specs = parse_all(["spin=0,0.02", "T=60,90,120"])
    g = grid(specs)
    assert len(g) == 6 and g[0] == {"spin": 0.0, "T": 60.0} and g[-1] == {"spin": 0.02, "T": 120.0}
    with pytest.raises(InputError, match="twice"):
        parse_all(["T=1,2", "T=3"])


# --- variants ---------------------------------------------------------------------------------

def test_variant_moves_the_whole_target(base):
    v = make_variant(base, {"center.x": 2.1, "spin": 0.03, "T": 90.0})
    shift = np.array(v.target.center) - np.array(base.target.center)
    assert np.allclose(shift, [0.1, 0.0])
    assert np.allclose(np.array(v.target.grapple_points) - np.array(base.target.grapple_points), shift)
    assert v.target.spin == 0.03 and v.T == 90.0
    assert v.robot is base.robot  # the model and its Functions are reused
    assert base.target.spin == 0.02 and base.T == 120.0  # the base is untouched


def test_grapple_angle_keeps_the_points_on_the_target(base):
    v = make_variant(base, {"grapple.angle": 0.3})
    c = np.array(base.target.center)
    r0 = np.linalg.norm(np.array(base.target.grapple_points) - c, axis=1)
    r1 = np.linalg.norm(np.array(v.target.grapple_points) - c, axis=1)
    assert np.allclose(r0, r1, atol=1e-12)
    d0 = np.array(base.target.grapple_points[0]) - c
    d1 = np.array(v.target.grapple_points[0]) - c
    assert np.arctan2(d1[1], d1[0]) - np.arctan2(d0[1], d0[0]) == pytest.approx(0.3)


def test_unreachable_variant_is_a_recorded_row(base):
    with pytest.raises(VariantError) as info:
        make_variant(base, {"grapple.dx": 5.0})
    assert info.value.status == STATUS_UNREACHABLE and "reach" in str(info.value)
    # a worker that does not see the file (another machine) loads it from the text sent with the cell
    source = ProblemSource(path=str(SPINNING.parent / "not-on-this-worker.py"),
                           sha256=hashlib.sha256(SPINNING.read_bytes()).hexdigest(), text=SPINNING.read_text())
    row = run_cell(source, {"grapple.dx": 5.0}, "task-level")
    assert row["outcome"] == STATUS_UNREACHABLE and row["success"] is False
    assert "out of arm1's reach" in row["message"]
    assert set(METRIC_KEYS) <= set(row)


def test_phi0_indexes_the_problem_files_poses(tmp_path, base):
    start = tuple(float(x) for x in base.phi0)
    pose = tuple(x + 0.05 for x in start)
    f = tmp_path / "poses.py"
    f.write_text(SPINNING.read_text() + f"\nPHI0_POSES = [{start!r}, {pose!r}]\n")
    plan = plan_sweep(f, ["phi0=0,1"], methods="task-level")
    assert [c.params for c in plan.cells] == [{"phi0": 0}, {"phi0": 1}]
    assert plan.base.poses[1] == pytest.approx(pose)
    v = make_variant(plan.base.problem, {"phi0": 1}, plan.base.poses)
    assert v.phi0 == pytest.approx(pose) and v.robot is plan.base.problem.robot
    with pytest.raises(InputError, match="beyond the problem file's PHI0_POSES"):
        plan_sweep(f, ["phi0=0:2:3"], methods="task-level")


# --- table ------------------------------------------------------------------------------------

def test_table_rows_are_atomic_files_and_promote_nulls(tmp_path):
    write_row(tmp_path, {"key": "a", "param.spin": 0.0, "energy": None, "success": False, "method": "m"})
    write_row(tmp_path, {"key": "b", "param.spin": 0.01, "energy": 2.5, "success": True, "method": "m"})
    write_row(tmp_path, {"key": "b", "param.spin": 0.01, "energy": 3.5, "success": True, "method": "m"})
    assert sorted(p.name.startswith(".") for p in tmp_path.iterdir()) == [False, False]  # no temporary left
    rows = read_rows(tmp_path)
    assert [(r["key"], r["energy"]) for r in rows] == [("a", None), ("b", 3.5)]


# --- a sweep on a 2-worker LocalCluster -------------------------------------------------------

def test_small_sweep_table_and_report(small_sweep):
    assert small_sweep["code"] == 0
    rows = small_sweep["rows"]
    assert len(rows) == 9
    by = {(r["method"], round(r["param.spin"], 6)): r for r in rows}
    assert set(by) == {(m, s) for m in ("task-level", "strategy-a", "ocp-reduced") for s in (0.02, 0.04, 0.06)}
    for r in rows:
        assert set(METRIC_KEYS) <= set(r), set(METRIC_KEYS) - set(r)
        assert r["outcome"] and r["worker"] is not None and r["cell_time"] > 0 and r["T"] == 120.0
    # the variants really change the spin: the paper's task-level failure times (issue 12),
    # 62.1 s at 0.02 rad/s and 46.5 s at 0.04 rad/s, come from the swept variants
    assert by[("task-level", 0.02)]["status"] == "singular"
    assert by[("task-level", 0.02)]["failure_time"] == pytest.approx(62.1, abs=0.3)
    assert by[("task-level", 0.04)]["failure_time"] == pytest.approx(46.5, abs=0.3)
    ocp = by[("ocp-reduced", 0.02)]
    assert ocp["solver_return_status"] == "Solve_Succeeded" and ocp["solver_iterations"] > 0
    assert ocp["max_base_angular_velocity"] < 1e-3  # reactionless in the forward simulation
    html = (small_sweep["out"] / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4  # boundary + one per method
    assert "Success boundary" in html and "ocp-reduced" in html
    rec = json.loads((small_sweep["out"] / "sweep.json").read_text())
    assert rec["params"] == ["spin"] and rec["runs"][-1]["written"] == 9


def test_resume_skips_done_cells(small_sweep, capsys):
    table = small_sweep["out"] / "table"
    stamps = {p.name: p.stat().st_mtime_ns for p in table.glob("*.parquet")}
    capsys.readouterr()
    assert main(small_sweep["args"]) == 0
    out = capsys.readouterr().out
    assert "resuming: 9 of 9 cells are already done" in out
    assert {p.name: p.stat().st_mtime_ns for p in table.glob("*.parquet")} == stamps  # nothing rerun


def test_report_command_rebuilds_sweep_report(small_sweep, capsys):
    report = small_sweep["out"] / "report.html"
    report.unlink()
    assert main(["report", str(small_sweep["out"])]) == 0
    assert report.is_file() and "wrote" in capsys.readouterr().out


def test_ctrl_c_keeps_finished_cells_and_resume_runs_the_rest(tmp_path):
    """Ctrl-C (a KeyboardInterrupt after the first row) keeps that row; the rerun skips it,
    runs the rest, and records the unreachable variants as rows."""
    out = tmp_path / "s"
    vary = ["spin=0.02,0.04", "grapple.dx=0,5"]

    def interrupt(row, client):
        raise KeyboardInterrupt

    lines = []
    s1 = run_sweep(SPINNING, vary, methods="task-level", out=out, workers=2, progress=False,
                   log=lines.append, on_row=interrupt)
    assert s1.interrupted and s1.written == 1 and s1.total == 4
    assert len(read_rows(out / "table")) == 1
    first_outcome = read_rows(out / "table")[0]["outcome"]
    lines.clear()
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        # the resume goes to a running scheduler (--scheduler ADDRESS)
        s2 = run_sweep(SPINNING, vary, methods="task-level", out=out, scheduler=cluster.scheduler_address,
                       progress=False, log=lines.append)
        # an exception inside a cell (here an unknown method, which the CLI would have refused) is
        # retried once, then recorded as an error row; the engine goes on
        source = ProblemSource(path=str(SPINNING), sha256=hashlib.sha256(SPINNING.read_bytes()).hexdigest(),
                               text=SPINNING.read_text())
        with Client(cluster) as client:
            res = run_cells(client, source, [Cell({"spin": 0.01}, "no-such-method")], tmp_path / "t2", progress=False)
        (err,) = read_rows(tmp_path / "t2")
        assert res.written == 1 and res.failed == 1 and res.outcomes == {"error": 1}
        assert err["outcome"] == "error" and "InputError: unknown method 'no-such-method'" in err["message"]
    assert not s2.interrupted and s2.skipped == 1 and s2.written == 3
    # the summary counts this run's cells by outcome: every row of the table but the first run's
    this_run = Counter(r["outcome"] for r in read_rows(out / "table")) - Counter([first_outcome])
    assert s2.outcomes == dict(this_run) and sum(s2.outcomes.values()) == 3, s2.outcomes
    assert any("resuming: 1 of 4 cells are already done" in ln for ln in lines), lines
    rows = read_rows(out / "table")
    assert len(rows) == 4
    assert sorted(r["outcome"] for r in rows if r["param.grapple.dx"] == 5.0) == [STATUS_UNREACHABLE] * 2


def read_rows_of(f: Path) -> tuple:
    import pyarrow.parquet as pq
    r = pq.read_table(f).to_pylist()[0]
    return r["key"], r["outcome"], r["worker"]


def test_killed_worker_loses_no_finished_cell(tmp_path):
    """SIGKILL a worker while it runs a cell: every other cell is in the table, the killed cell
    is retried on another worker or recorded as failed with the reason."""
    out = tmp_path / "k"
    kill_busy_worker, killed, snapshot = busy_worker_killer(out / "table")

    s = run_sweep(SPINNING, ["spin=0:0.06:5"], methods="task-level,strategy-a", out=out, workers=2,
                  progress=False, log=lambda _: None, on_row=kill_busy_worker)
    assert killed, "no busy worker was found to kill"
    rows = read_rows(out / "table")
    assert s.total == 10 and len(rows) == 10  # every cell has its row
    for key in killed["keys"]:  # the killed cell's row included (task keys are rlocp-cell-<cell id>)
        f = out / "table" / f"{str(key).removeprefix('rlocp-cell-')}.parquet"
        assert f.is_file()
        print("killed cell:", read_rows_of(f))
    for name, data in snapshot.items():  # rows written before the kill are untouched
        assert (out / "table" / name).read_bytes() == data
    lost = [r for r in rows if r["outcome"] == "worker-lost"]
    for r in lost:
        assert "died" in r["message"]
    ran = [r for r in rows if r["outcome"] != "worker-lost"]
    assert all(r["status"] in ("success", "singular", "missed", "collision") for r in ran), \
        [(r["key"], r["status"]) for r in ran]


def test_local_cluster_workers_get_the_runtime_configuration_as_an_argument(monkeypatch, tmp_path):
    """Each cell gets the sweep's runtime configuration as an argument: on a LocalCluster this
    process's, with one OCP thread unless it names a count (the workers already share the cores);
    None with an external scheduler (each worker's own environment). No ``RLOCP_*`` variable is
    changed: the workers' and this process's are as they were."""
    import os

    from rlocp.runtime import RuntimeConfig, current
    from rlocp.sweep import engine
    mine = RuntimeConfig(compile="none", cache_dir=str(tmp_path))
    assert engine.worker_runtime(None, mine) == RuntimeConfig(compile="none", cache_dir=str(tmp_path), threads=1)
    assert engine.worker_runtime(None, RuntimeConfig(threads=3)).threads == 3
    assert engine.worker_runtime(None) == replace(current(), threads=current().threads or 1)
    assert engine.worker_runtime("tcp://elsewhere:8786", mine) is None

    def fake_cell(source, params, method, runtime=None):  # what the worker got, in its row
        return engine.empty_row(params, method, "success", repr(runtime), 1.0)

    monkeypatch.setattr(engine, "run_cell", fake_cell)
    monkeypatch.setattr(engine, "write_row", lambda table_dir, row: None)
    def ours():  # Dask sets OMP_NUM_THREADS and the like itself; rlocp's variables are what matters
        return {k: v for k, v in os.environ.items() if k.startswith("RLOCP_")}

    before = ours()
    from distributed import Client
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0") as client:
        rows = []
        res = engine.run_cells(client, ProblemSource("p.py", "0", ""), [Cell({"spin": 0.01}, "task-level")],
                               tmp_path / "t", progress=False, on_row=lambda row, _c: rows.append(row),
                               runtime=engine.worker_runtime(None, mine))
    assert res.written == 1 and [r["message"] for r in rows] == [repr(engine.worker_runtime(None, mine))]
    with engine.open_client(workers=1) as client:
        worker_env = list(client.run(lambda: os.environ.get("RLOCP_THREADS")).values())
    assert worker_env == [os.environ.get("RLOCP_THREADS")] and ours() == before
