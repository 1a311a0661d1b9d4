"""Figures drawn in forked background processes (rlocp/report/background.py; issue 10's whole-solve time).

The jobs' files, their failures as one line, the overlap itself, and that Ctrl-C on ``rlocp solve``
leaves no background writer running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rlocp import InputError, RlocpError
from rlocp.report.background import BackgroundJobs

from conftest import PROBLEMS


def _write(path: Path, text: str, delay: float = 0.0) -> None:
    time.sleep(delay)
    path.write_text(text)


def test_jobs_write_their_files_and_run_at_most_max_running_at_once(tmp_path):
    t0 = time.perf_counter()
    with BackgroundJobs(max_running=2) as jobs:
        for i in range(4):
            jobs.submit(f"job {i}", lambda i=i: _write(tmp_path / f"{i}.txt", str(i), delay=0.5))
        submitted = time.perf_counter() - t0
    total = time.perf_counter() - t0
    assert [(tmp_path / f"{i}.txt").read_text() for i in range(4)] == ["0", "1", "2", "3"]
    assert submitted >= 0.45  # the third submit waited for a slot
    assert 0.95 <= total < 1.9, total  # two at a time: about 2 × 0.5 s, not 4 × 0.5 s


def test_a_job_overlaps_the_callers_work(tmp_path):
    t0 = time.perf_counter()
    with BackgroundJobs(max_running=1) as jobs:
        jobs.submit("slow job", lambda: _write(tmp_path / "a.txt", "a", delay=1.0))
        time.sleep(1.0)  # the caller's own work meanwhile
    assert time.perf_counter() - t0 < 1.8
    assert (tmp_path / "a.txt").read_text() == "a"


def test_inline_when_max_running_is_zero(tmp_path):
    jobs = BackgroundJobs(max_running=0)
    jobs.submit("inline", lambda: _write(tmp_path / "b.txt", "b"))
    assert (tmp_path / "b.txt").read_text() == "b"  # written before submit returned
    jobs.wait()


def test_a_write_error_is_one_line_input_error(tmp_path):
    target = tmp_path / "missing" / "c.txt"
    jobs = BackgroundJobs(max_running=1)
    jobs.submit("the figures of x", lambda: _write(target, "c"))
    with pytest.raises(InputError) as err:
        jobs.wait()
    msg = str(err.value)
    assert "\n" not in msg and "the figures of x" in msg and "could not write" in msg and "c.txt" in msg


def test_other_failures_name_the_job(tmp_path):
    def boom():
        raise ValueError("bad axis\nsecond line")

    def dies():
        os._exit(7)

    for job, needle in ((boom, "ValueError: bad axis"), (dies, "exit")):
        jobs = BackgroundJobs(max_running=1)
        jobs.submit("the figures of y", job)
        with pytest.raises(RlocpError) as err:
            jobs.wait()
        assert "\n" not in str(err.value) and "the figures of y" in str(err.value) and needle in str(err.value)


def test_leaving_on_an_exception_kills_the_running_jobs(tmp_path):
    with pytest.raises(KeyError):
        with BackgroundJobs(max_running=1) as jobs:
            jobs.submit("sleeper", lambda: _write(tmp_path / "late.txt", "x", delay=3.0))
            raise KeyError("planning failed")
    time.sleep(3.5)
    assert not (tmp_path / "late.txt").exists()


def _group_members(pgid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_sigint_while_figures_are_drawn_leaves_no_writer_running(tmp_path):
    out = tmp_path / "res"
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "rlocp", "solve", str(PROBLEMS / "spinning.py"),
                             "--methods", "task-level,strategy-a", "--out", str(out)],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline, seen = time.time() + 300, ""
    while time.time() < deadline:
        line = proc.stdout.readline()
        seen += line
        if "[strategy-a] planning" in line or not line:
            break  # task-level's figures are being drawn in the background now
    temp = [p for p in tmp_path.iterdir() if p.name.startswith(".res.")]
    assert temp, seen
    solver_pid = int(temp[0].name.rsplit("-", 1)[1])
    assert len(_group_members(solver_pid)) >= 2, "the solve and its background figure writer"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, seen, err)
    time.sleep(1.0)
    assert _group_members(solver_pid) == []
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".res.")]
