"""The examples in docs/examples run as written (from the repository root, MPLBACKEND=Agg)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import ROOT

EXAMPLES = sorted((ROOT / "docs" / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path):
    # run from a copy of the working directory layout, but import the installed rlocp
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONSAFEPATH="1")
    proc = subprocess.run([sys.executable, str(path)], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
