"""The newcomer trips of issue 30: SIGTERM ends `rlocp solve` and `rlocp sweep` as Ctrl-C does, an
interrupted compile leaves nothing in the cache, the sweep names its outcomes, run.json holds the
settings of every method, `rlocp report` on a missing folder, and docs that match the code."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

import pytest

from conftest import PROBLEMS, ROOT, assert_one_line_error, run_cli

DOCS = ROOT / "docs"

#: The paper's problem with a small ocp-reduced grid (its compile starts after a few seconds).
SMALL_OCP = f"""
from dataclasses import replace
from rlocp.ocp.settings import OcpReducedSettings, SolverSettings
from rlocp.problem import load_problem
problem = replace(load_problem({str(PROBLEMS / 'spinning.py')!r}), name="small",
                  methods=(OcpReducedSettings(N=8, substeps=1, solver=SolverSettings(coarse_N=None)),))
"""


# --- processes -------------------------------------------------------------------------------
def _children() -> dict[int, int]:
    """pid → parent pid of every running process (from /proc)."""
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] != "Z":
                out[int(d.name)] = int(fields[1])
    return out


def _descendants(pid: int) -> set[int]:
    parents = _children()
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parents.items() if pp == p} - found
        found |= kids
        todo.extend(kids)
    return found


def _alive(pids: set[int]) -> set[int]:
    running = _children()
    return {p for p in pids if p in running}


def _start(args: list[str], cwd: Path, env_extra: dict | None = None) -> subprocess.Popen:
    env = dict(os.environ, MPLBACKEND="Agg", **(env_extra or {}))
    return subprocess.Popen([sys.executable, "-m", "rlocp", *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            # a foreground command: a background CI job inherits SIGINT ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    """Send ``sig`` to the command's process group, as ``timeout`` does and as a terminal does
    for Ctrl-C (the forked solve is in a group of its own and does not get it)."""
    os.killpg(proc.pid, sig)


def _wait_for(proc: subprocess.Popen, needle: str, timeout: float = 300) -> tuple[str, set[int]]:
    """Read stdout until a line holds ``needle``; return what was read and the process's
    descendants seen meanwhile."""
    seen, pids, deadline = "", set(), time.time() + timeout
    while time.time() < deadline:
        line = proc.stdout.readline()
        seen += line
        pids |= _descendants(proc.pid)
        if needle in line or not line:
            break
    assert needle in seen, seen
    return seen, pids


def _gone(pids: set[int], timeout: float = 20) -> set[int]:
    deadline = time.time() + timeout
    while _alive(pids) and time.time() < deadline:
        time.sleep(0.2)
    return _alive(pids)


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_the_compile_leaves_no_process_results_or_cache_folder(tmp_path, sig, code):
    """SIGTERM (``timeout``, Slurm, systemd) ends a solve as Ctrl-C does: the forked solve and its
    compiler die with it, nothing is published later, one line, exit 143; neither leaves the
    compile's temporary folder in the cache."""
    cache = tmp_path / "cache"  # empty: the OCP is compiled
    out = tmp_path / "res"
    problem = tmp_path / "small.py"  # a small grid: a few seconds of code generation
    problem.write_text(SMALL_OCP)
    proc = _start(["solve", str(problem), "--methods", "ocp-reduced", "--out", str(out)],
                  tmp_path, {"RLOCP_CACHE_DIR": str(cache), "RLOCP_COMPILE": "planar"})
    try:
        seen, pids = _wait_for(proc, "compiling the NLP to C")
        more, more_pids = _wait_for(proc, "MB of C")  # the code is generated: the C compiler runs now
        seen, pids = seen + more, pids | more_pids
        assert re.search(r"generated [\d.]+ MB of C in \d+ s; \S+ -O\d needs about \d+ s for it", more), more
        assert list(cache.glob("*.tmp-*")), "the compile never started"
        time.sleep(0.5)
        pids |= _descendants(proc.pid)
        _signal_group(proc, sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, (proc.returncode, seen, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "no results were written" in lines[0], err
    assert pids, "the solve ran in a child process"
    assert not _gone(pids), "processes left behind"
    time.sleep(1.0)  # an orphan would publish the results later
    assert not out.exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".res")]
    assert not list(cache.glob("*.tmp-*")), list(cache.iterdir())


def test_sigterm_ends_a_sweep_as_ctrl_c_does(tmp_path):
    """A terminated sweep: exit 143, its Dask processes gone, no leaked-semaphore warning, and it
    does not point at a table that was never written."""
    out = tmp_path / "sw"
    proc = _start(["sweep", str(PROBLEMS / "stationary.py"), "--vary", "T=100,110,120", "--methods", "task-level",
                   "--workers", "1", "--no-progress", "--out", str(out)], tmp_path)
    try:
        seen, pids = _wait_for(proc, "Dask workers")
        time.sleep(1.0)
        pids |= _descendants(proc.pid)
        _signal_group(proc, signal.SIGTERM)
        rest, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    seen += rest
    assert proc.returncode == 143, (proc.returncode, seen, err)
    assert "leaked" not in err and "Traceback" not in err, err
    assert [ln for ln in err.splitlines() if ln.strip()] == ["rlocp: terminated (SIGTERM); finished cells are kept"]
    assert not _gone(pids), "processes left behind"
    if not (out / "table").is_dir():
        assert "table/" not in seen and "no table yet" in seen, seen


# --- the sweep's words ---------------------------------------------------------------------------
class _Client:
    """Stands in for a Dask client where the cells themselves are faked."""

    scheduler = type("Scheduler", (), {"address": "inproc://test"})()

    def scheduler_info(self):
        return {"workers": {"w": {}}}


@contextmanager
def _no_cluster(workers, scheduler):
    yield _Client()


def test_sweep_summary_names_collisions_as_captures(monkeypatch, tmp_path, capsys):
    """Cells that captured with a collision are counted as collisions, not as "not captured"."""
    from rlocp.cli import main
    from rlocp.sweep import driver
    from rlocp.sweep.engine import EngineResult

    def fake_cells(client, source, cells, table_dir, progress=True, on_row=None, runtime=None):
        table_dir.mkdir()
        return EngineResult(written=len(cells), failed=len(cells) - 1, interrupted=False, wall_time=0.1,
                            outcomes={"collision": len(cells) - 1, "success": 1})

    monkeypatch.setattr(driver, "open_client", _no_cluster)
    monkeypatch.setattr(driver, "run_cells", fake_cells)
    code = main(["sweep", str(PROBLEMS / "stationary.py"), "--vary", "T=100,110,120", "--methods", "task-level",
                 "--no-report", "--out", str(tmp_path / "s")])
    out = capsys.readouterr().out
    assert code == 0
    assert "3 cells run (1 success, 2 collision)" in out, out
    assert "not captured" not in out
    assert f"table in {tmp_path / 's' / 'table'}/" in out


def test_interrupted_sweep_without_rows_points_at_no_table(monkeypatch, tmp_path, capsys):
    from rlocp.cli import main
    from rlocp.sweep import driver
    from rlocp.sweep.engine import EngineResult

    monkeypatch.setattr(driver, "open_client", _no_cluster)
    monkeypatch.setattr(driver, "run_cells", lambda *a, **k: EngineResult(0, 0, True, 0.1, {}))
    code = main(["sweep", str(PROBLEMS / "stationary.py"), "--vary", "T=100,120", "--methods", "task-level",
                 "--no-report", "--out", str(tmp_path / "s")])
    out = capsys.readouterr().out
    assert code == 130
    assert not (tmp_path / "s" / "table").exists()
    assert "table/" not in out and "no table yet" in out, out


# --- records and reports -----------------------------------------------------------------------
def test_run_json_holds_the_settings_of_methods_the_problem_does_not_configure(tmp_path):
    """stationary.py configures only task-level: run.json must still hold strategy-a's settings
    (its defaults) and the simulator's, so the run can be reproduced from the record."""
    from rlocp.planners import StrategyASettings
    from rlocp import load_problem  # noqa: PLC0415
    from rlocp.registry import get_method
    from rlocp.simulation import SimulationSettings
    problem = load_problem(PROBLEMS / "stationary.py")
    assert problem.settings_for("strategy-a") is None
    out = tmp_path / "res"
    proc = run_cli("solve", str(PROBLEMS / "stationary.py"), "--methods", "strategy-a", "--no-figures",
                   "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    params = json.loads((out / "run.json").read_text())["problem_parameters"]
    resolved = get_method("strategy-a")(None).resolve_settings(problem)
    assert isinstance(resolved, StrategyASettings)
    assert params["methods"]["strategy-a"] == json.loads(json.dumps(asdict(resolved)))
    assert params["methods"]["task-level"] == json.loads(json.dumps(asdict(problem.settings_for("task-level"))))
    assert params["configured_methods"] == ["task-level"]
    assert params["simulation"] == json.loads(json.dumps(asdict(problem.simulation or SimulationSettings())))


def test_run_json_holds_the_warm_start_settings_too():
    from rlocp import load_problem  # noqa: PLC0415
    from rlocp.runner import resolved_settings
    settings = resolved_settings(load_problem(PROBLEMS / "spinning.py"), ["ocp"])
    assert settings["ocp"]["solver"]["warm_start"] == "ocp-reduced"
    assert "ocp-reduced" in settings and {"task-level", "strategy-a"} <= set(settings)


def test_report_on_a_missing_folder_says_it_does_not_exist(tmp_path):
    assert_one_line_error(run_cli("report", str(tmp_path / "nowhere")), "does not exist")
    (tmp_path / "empty").mkdir()
    assert_one_line_error(run_cli("report", str(tmp_path / "empty")), "not an rlocp results folder")


# --- docs that match the code --------------------------------------------------------------------
def test_problem_files_doc_lists_every_shipped_problem():
    text = (DOCS / "problem-files.md").read_text()
    section = text.split("## Shipped problems", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"`problems/(\w+\.py)`", section))
    shipped = {p.name for p in PROBLEMS.glob("*.py")}
    assert listed == shipped, (sorted(shipped - listed), sorted(listed - shipped))


def test_docs_state_the_relative_default_bounds():
    """The OCP's default bounds are relative to the start (bound_fraction), not S ≥ 1."""
    from rlocp.ocp import OcpReducedSettings, SolverSettings  # noqa: PLC0415
    default = OcpReducedSettings()
    assert default.singularity_threshold is None and default.gjm_threshold is None
    text = (DOCS / "robots.md").read_text()
    assert "threshold` of 1.0" not in text
    stated = re.search(r"`bound_fraction` \(([\d.]+)\)", text)
    assert stated and float(stated.group(1)) == default.bound_fraction


def test_getting_started_states_the_measured_build_memory():
    """One figure for the bridge build's memory: about 1.2 GB per compiler process, 2 at once."""
    text = " ".join((DOCS / "getting-started.md").read_text().split())
    assert not re.search(r"(?<![\d.])5 GB", text) and "2.8 GB" not in text
    assert "1.2 GB each" in text


# --- progress while compiling ------------------------------------------------------------------
def test_compile_ticks_name_the_elapsed_and_the_expected_time():
    from rlocp.ocp.nlp.progress import report_progress, ticking
    lines = []
    with report_progress(lines.append):
        with ticking("[ocp] compiling", every=0.05, expected=42.0):
            time.sleep(0.33)
    assert len(lines) >= 3, lines
    assert all(re.fullmatch(r"\[ocp\] compiling: \d+ s \(about 42 s expected\)", ln) for ln in lines), lines
    n = len(lines)
    time.sleep(0.15)
    assert len(lines) == n  # the ticks stop with the compile
    with ticking("[ocp] compiling", every=0.01):  # no sink: no thread, no lines
        time.sleep(0.05)


def test_compile_estimate_uses_the_caches_measured_rate(tmp_path, monkeypatch):
    """The estimate is the size times the median rate of the cache's earlier compiles of the same
    kind (scaled by the load they ran at), else the built-in rate; times the load now."""
    from rlocp.ocp.nlp import compiled
    monkeypatch.setattr(compiled.os, "getloadavg", lambda: (0.5, 0.5, 0.5))  # idle: no load factor
    assert compiled.expected_compile_time(2_000_000, "-O0", tmp_path) == pytest.approx(
        2 * compiled.COMPILE_SECONDS_PER_MB["-O0"])
    for k, (flags, t, mb, load) in enumerate([("-O2", 30.0, 3.0, 0.2), ("-O2", 60.0, 3.0, 0.3),
                                               ("-O2 -march=native", 90.0, 3.0, 0.1), ("-O0", 9.0, 3.0, 0.1)]):
        (tmp_path / str(k)).mkdir()
        (tmp_path / str(k) / "meta.json").write_text(json.dumps(
            {"flags": flags, "t_compile": t, "c_bytes": mb * 1e6, "load": load}))
    assert compiled.expected_compile_time(1_000_000, "-O2", tmp_path) == pytest.approx(20.0)  # median of 10, 20, 30
    assert compiled.expected_compile_time(1_000_000, "-O0", tmp_path) == pytest.approx(3.0)
    ncpu = compiled.os.cpu_count()
    monkeypatch.setattr(compiled.os, "getloadavg", lambda: (4.0 * ncpu, 0, 0))  # 4 runnable per core: 4x
    assert compiled.expected_compile_time(1_000_000, "-O0", tmp_path) == pytest.approx(12.0)


def test_a_killed_solve_process_is_one_line_and_leaves_nothing(tmp_path):
    """The forked solve killed from outside (the OOM killer's SIGKILL): one line, 128 + 9, no results."""
    out = tmp_path / "res"
    proc = _start(["solve", str(PROBLEMS / "spinning.py"), "--methods", "ocp-reduced", "--out", str(out)],
                  tmp_path, {"RLOCP_COMPILE": "0"})
    try:
        seen, pids = _wait_for(proc, "[ocp-reduced] planning")
        deadline = time.time() + 60
        while not _descendants(proc.pid) and time.time() < deadline:
            time.sleep(0.1)
        child = min(_descendants(proc.pid))  # the forked solve (its figure writers come later)
        os.kill(child, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + 9, (proc.returncode, seen, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "killed by SIGKILL" in lines[0], err
    assert not out.exists() and not [p.name for p in tmp_path.iterdir() if p.name.startswith(".res")]


def test_the_next_compile_removes_build_folders_of_dead_processes(tmp_path):
    """A sweep worker killed while compiling leaves its build folder; the next compile removes it,
    and never the folder of a process that still runs."""
    from rlocp.ocp.nlp import compiled
    dead = subprocess.Popen(["true"])
    dead.wait()
    gone = tmp_path / f"abc{compiled._temp_prefix(dead.pid)}x1"
    running = tmp_path / f"abc{compiled._temp_prefix(os.getpid())}x2"
    for d in (gone, running):
        d.mkdir()
        (d / "nlp.c").write_text("/* half */")
    compiled._remove_stale_temp_entries(tmp_path)
    assert not gone.exists() and running.exists()
    compiled.remove_temp_entries(os.getpid(), tmp_path)
    assert not running.exists()
