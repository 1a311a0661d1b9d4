"""`rlocp solve` end to end: bad input, atomic results, reproducibility, the report's numbers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import PROBLEMS, assert_one_line_error, run_cli

SPINNING = (PROBLEMS / "spinning.py").read_text()


def _variant(tmp_path: Path, old: str, new: str, name: str = "variant.py") -> Path:
    """A copy of problems/spinning.py with one text replacement (which must apply)."""
    assert old in SPINNING, old
    p = tmp_path / name
    p.write_text(SPINNING.replace(old, new))
    return p


def _no_results(out: Path) -> None:
    assert not out.exists()
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    assert not leftovers, leftovers


@pytest.mark.parametrize("case, needle", [
    ("missing", "problem file not found"),
    ("syntax", "syntax error"),
    ("no-problem", "does not define a module-level `problem`"),
    ("wrong-type", "problem.T must be a number"),
    ("wrong-shape", "problem.phi0 must have 6 entries"),
    ("nan", "problem.phi0 contains NaN"),
    ("negative-time", "problem.T must be a positive"),
    ("unreachable", "out of arm2's reach"),
    ("unknown-method", "unknown method 'warp-drive'"),
])
def test_bad_input_is_one_line_exit_2_and_leaves_no_results(tmp_path, case, needle):
    out = tmp_path / "res"
    methods = ["--methods", "task-level"]
    if case == "missing":
        path = tmp_path / "nope.py"
    elif case == "syntax":
        path = tmp_path / "syntax.py"
        path.write_text("problem = Problem(\n")
    elif case == "no-problem":
        path = tmp_path / "empty.py"
        path.write_text("x = 1\n")
    elif case == "wrong-type":
        path = _variant(tmp_path, "T=120.0", 'T="120"')
    elif case == "wrong-shape":
        path = _variant(tmp_path, "phi0=tuple(PAPER_START_PHI)", "phi0=tuple(PAPER_START_PHI)[:5]")
    elif case == "nan":
        path = _variant(tmp_path, "phi0=tuple(PAPER_START_PHI)", "phi0=(float('nan'),) + tuple(PAPER_START_PHI)[1:]")
    elif case == "negative-time":
        path = _variant(tmp_path, "T=120.0", "T=-5.0")
    elif case == "unreachable":
        path = _variant(tmp_path, "(2.0, 1.5), (2.0, 0.5))", "(2.0, 1.5), (3.0, -0.2))")
    else:
        path = PROBLEMS / "spinning.py"
        methods = ["--methods", "task-level,warp-drive"]
    proc = run_cli("solve", str(path), *methods, "--out", str(out))
    assert_one_line_error(proc, needle)
    _no_results(out)


def test_existing_results_are_not_overwritten_without_force(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "keep.txt").write_text("earlier results")
    proc = run_cli("solve", str(PROBLEMS / "stationary.py"), "--methods", "task-level", "--out", str(out))
    assert_one_line_error(proc, "exists", "--force")
    assert (out / "keep.txt").read_text() == "earlier results"


TIMING_KEYS = {"wall_time", "sim_wall_time"}  # the method's and the simulation's own wall times


def _metrics(folder: Path, method: str) -> dict:
    return json.loads((folder / method / "metrics.json").read_text())


def test_solve_writes_results_and_is_reproducible(tmp_path):
    """Two runs give identical metrics.json apart from the timing fields; the report table
    shows the stored numbers."""
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        proc = run_cli("solve", str(PROBLEMS / "spinning.py"), "--methods", "task-level,strategy-a",
                       "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        for name in ("run.json", "report.html", "report.md", "task-level/plan.npz", "task-level/sim.npz",
                     "task-level/metrics.json", "strategy-a/metrics.json"):
            assert (out / name).is_file(), name
    for method in ("task-level", "strategy-a"):
        a, b = (_metrics(o, method) for o in outs)
        for k in TIMING_KEYS:
            a.pop(k), b.pop(k)
        assert a == b
    # the summary ends with run.json's verdict: headline, runner-up and margin, a line per loser
    from rlocp.report import verdict_lines  # noqa: PLC0415
    verdict = json.loads((outs[0] / "run.json").read_text())["verdict"]
    lines = verdict_lines(verdict)
    assert proc.stdout.rstrip("\n").splitlines()[-len(lines):] == lines
    assert lines[0].startswith("verdict: ") and verdict["runner_up"] in lines[1] and verdict["margin"] in lines[1]
    losers = [n for n in verdict["ranking"] if n != verdict["recommended"]]
    assert losers and [ln.split(":")[0].strip() for ln in lines[2:]] == losers
    # the task-level plan fails at the singularity: a result, not an error
    assert _metrics(outs[0], "task-level")["success"] is False
    assert _metrics(outs[0], "task-level")["failure_time"] is not None
    _check_report_table(outs[0])


def _check_report_table(folder: Path) -> None:
    from rlocp.report import COLUMNS, load_results  # noqa: PLC0415
    from rlocp.report.html import format_value, row_class  # noqa: PLC0415
    import re  # noqa: PLC0415
    html = (folder / "report.html").read_text()
    table = html.split('<table id="metrics">')[1].split("</table>")[0]
    rows = re.findall(r"<tr class=\"\w+\"><th>([^<]+?)(?: ⚠ collision)?</th>(.*?)</tr>", table)
    stored = {m["name"]: m["metrics"] for m in load_results(folder)["methods"]}
    assert {r[0] for r in rows} == set(stored)
    for name, cells in rows:
        values = re.findall(r"<td>(.*?)</td>", cells)
        met = stored[name]
        outcome = {"ok": "ok", "collision": "COLLISION", "fail": "FAILED"}[row_class(met)]
        expected = [outcome if k == "success" else format_value(k, met.get(k), f) for k, _, f in COLUMNS]
        import html as _h  # noqa: PLC0415
        assert [_h.unescape(v) for v in values] == expected
    # regenerate without solving: same table
    proc = run_cli("report", str(folder))
    assert proc.returncode == 0, proc.stderr
    assert (folder / "report.html").read_text().split('<table id="metrics">')[1].split("</table>")[0] == table


def test_sigint_during_the_ocp_leaves_earlier_results_intact(tmp_path):
    """Interrupting a run (SIGINT during the OCP) writes nothing and keeps the previous results."""
    out = tmp_path / "res"
    out.mkdir()
    (out / "keep.txt").write_text("earlier results")
    (out / "run.json").write_text("{}")  # an rlocp results folder: --force may replace it
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "rlocp", "solve", str(PROBLEMS / "spinning.py"),
                             "--methods", "ocp", "--out", str(out), "--force"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            # as a foreground command: a CI job started in the background inherits
                            # SIGINT ignored, and Python then keeps ignoring it
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # wait until the OCP is running
    deadline = time.time() + 300
    seen = ""
    while time.time() < deadline:
        line = proc.stdout.readline()
        seen += line
        if "[ocp] planning" in line or not line:
            break
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, (proc.returncode, seen, err)
    assert "Traceback" not in err
    assert (out / "keep.txt").read_text() == "earlier results"
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", "run.json"]
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".res.")]
    assert not leftovers, leftovers
