"""Importing rlocp from a source checkout without the compiled bridge says what is happening.

From the repository root, ``python -c "import rlocp"`` imports the checkout (the current directory
is first on ``sys.path``), which has no ``rlocp/_core``: the message names the shadowing and the way
out, instead of asking for a reinstall that would not change it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

from conftest import ROOT
from rlocp.bridge import load_failure_message


def _checkout(tmp_path, with_core: bool = False):
    pkg = tmp_path / "rlocp"
    (pkg / "_bridge").mkdir(parents=True)
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'rlocp'\n")
    if with_core:
        (pkg / "_core.cpython-311-x86_64-linux-gnu.so").write_bytes(b"")
    return pkg


def test_message_names_the_shadowing_checkout(tmp_path):
    msg = load_failure_message(ImportError("No module named 'rlocp._core'"), _checkout(tmp_path))
    assert "source checkout" in msg and "shadows the installed rlocp" in msg
    assert "another directory" in msg and ".venv/bin/pytest" in msg
    assert "\n" not in msg


def test_message_outside_a_checkout_asks_for_a_reinstall(tmp_path):
    site = tmp_path / "site-packages" / "rlocp"
    site.mkdir(parents=True)
    msg = load_failure_message(ImportError("undefined symbol"), site)
    assert "reinstall" in msg and "undefined symbol" in msg and "checkout" not in msg
    # a checkout whose bridge is built in place but does not load: a reinstall is the right advice
    msg = load_failure_message(ImportError("undefined symbol"), _checkout(tmp_path / "built", with_core=True))
    assert "reinstall" in msg and "checkout" not in msg


def test_import_from_a_checkout_without_the_bridge(tmp_path):
    """End to end: a copy of the source tree without ``_core``, imported from its root."""
    shutil.copytree(ROOT / "rlocp", tmp_path / "rlocp",
                    ignore=shutil.ignore_patterns("_core*", "__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSAFEPATH")}
    proc = subprocess.run([sys.executable, "-c", "import rlocp.bridge"], cwd=tmp_path, capture_output=True,
                          text=True, env=env, timeout=120)
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert "BridgeVersionError" in last and "source checkout" in last and str(tmp_path / "rlocp") in last, last
