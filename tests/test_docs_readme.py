"""The README: its Python example runs as written, its test command is the one .ci/run runs, its
links resolve, and it stays a front door (at most about 100 lines)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from conftest import ROOT

README = ROOT / "README.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", README.read_text(), re.M | re.S)


def test_readme_python_example_runs(tmp_path):
    (block,) = _blocks("python")
    script = tmp_path / "readme_example.py"
    script.write_text(block)
    # from the repository root, as a reader runs it, but importing the installed rlocp (PYTHONSAFEPATH);
    # interpreted (RLOCP_COMPILE=0): CI's compiled cache is empty, and the example's solve is small
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONSAFEPATH="1", RLOCP_COMPILE="0")
    proc = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, env=env,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("True "), proc.stdout  # the plan succeeded
    assert "success: True" in lines, proc.stdout      # and the simulation accepted it


def test_readme_test_command_is_what_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    install = re.search(r"^\.venv/bin/pip install (.+)$", ci, re.M).group(1)
    pytest_line = re.search(r"^(\.venv/bin/pytest .+)$", ci, re.M).group(1)
    commands = [b.strip() for b in _blocks("bash")]
    expected = f"python3 -m venv .venv && .venv/bin/pip install {install} && MPLBACKEND=Agg {pytest_line}"
    assert expected in commands, f"README's test command differs from .ci/run's: {expected}"
    assert "MPLBACKEND=Agg" in ci and "python3 -m venv .venv" in ci


def test_readme_links_resolve():
    missing = [link for link in re.findall(r"\]\(([^)#]+)\)", README.read_text())
               if not link.startswith("http") and not (ROOT / link).exists()]
    assert not missing, f"README links to missing files: {missing}"


def test_readme_stays_short():
    assert len(README.read_text().splitlines()) <= 120, "the README is the front door; details go to docs/"
