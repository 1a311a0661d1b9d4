"""Shared fixtures: the paper's planar robot and a URDF dual arm (two UR5 from example-robot-data)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rlocp import dual_arm_from_urdf, paper_robot

ROOT = Path(__file__).resolve().parents[1]

# One cache of compiled OCP solvers for the whole session (tests of the cache itself use their
# own folders): a second test of the same robot and settings loads the library.
os.environ.setdefault("RLOCP_CACHE_DIR", tempfile.mkdtemp(prefix="rlocp-test-cache-"))
# the two xdist workers already use both cores: one OCP thread each (OcpSettings.build.threads; the
# threaded maps give the same derivatives bit for bit, tests/test_stagewise.py)
os.environ.setdefault("RLOCP_THREADS", "1")
# spatial robots are compiled by default (OcpSettings.build.compiled), about 2 min of gcc per grid and
# settings: the tests keep them interpreted, except the ones that test the compiled path
os.environ.setdefault("RLOCP_COMPILE", "planar")
# the planar libraries would be compiled with -O2 (OcpSettings.build.compiler_flags): 3× the gcc time
# for the same iterates; the tests compile -O0, except the one of the automatic flags
os.environ.setdefault("RLOCP_COMPILER_FLAGS", "-O0")
PROBLEMS = ROOT / "problems"


def example_urdf(relative: str) -> Path:
    """Path of a URDF of example-robot-data (real URDFs that nobody here wrote), below its
    ``robots/`` folder; the test is skipped if it is not installed."""
    from rlocp import InputError  # noqa: PLC0415
    from rlocp.models.urdf import example_robot_urdf
    try:
        return example_robot_urdf(relative)
    except InputError as exc:
        pytest.skip(str(exc))


def ur5_urdf() -> Path:
    """Path of example-robot-data's UR5 URDF."""
    return example_urdf("ur_description/urdf/ur5_robot.urdf")


@pytest.fixture(scope="session")
def planar_robot():
    return paper_robot()


@pytest.fixture(scope="session")
def urdf_robot():
    return dual_arm_from_urdf(ur5_urdf(), ee_frame="tool0")


def random_configurations(robot, n: int, seed: int = 0) -> list[np.ndarray]:
    """n configurations with the base near the origin and arm angles in [−π, π]."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        dq = np.zeros(robot.nv)
        dq[: robot.nb] = rng.normal(scale=0.5, size=robot.nb)
        q = pin.integrate(robot.model, pin.neutral(robot.model), dq)
        q[robot.nqb:] = rng.uniform(-np.pi, np.pi, size=robot.n_phi)
        out.append(q)
    return out


def run_cli(*args: str, cwd: Path | None = None, env_extra: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m rlocp ARGS`` in a subprocess and capture its output.

    The default working directory is a scratch folder, not the source tree, so that ``-m``
    imports the installed package (with its compiled bridge) and not the checkout.
    """
    env = dict(os.environ, MPLBACKEND="Agg", **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "rlocp", *args], capture_output=True, text=True,
                          cwd=cwd or tempfile.gettempdir(), env=env, timeout=1800)


def assert_one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    """Exit code 2, one line on stderr naming the problem, no traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for n in needles:
        assert n.lower() in lines[0].lower(), lines[0]


@pytest.fixture(autouse=True, scope="module")
def _forget_ocp_templates():
    """Each test module starts without the OCP templates of the previous ones (they hold built
    solvers: several GB over the whole suite)."""
    yield
    from rlocp.ocp.nlp.template import clear_templates
    clear_templates()


def busy_worker_killer(table: Path):
    """An ``on_row(row, client)`` callback for the Dask sweep engine that SIGKILLs one busy worker,
    once, after taking a snapshot of the rows already in ``table`` (a folder of ``*.parquet``).

    Returns ``(on_row, killed, snapshot)``: ``killed`` gets the worker's ``addr`` and the ``keys``
    it was running, ``snapshot`` maps each earlier row file's name to its bytes.
    """
    import signal

    killed, snapshot = {}, {}

    def on_row(row, client):
        if killed:
            return
        busy = {w: keys for w, keys in client.processing().items() if keys}
        if not busy:
            return
        addr, keys = next(iter(busy.items()))
        pid = client.run(os.getpid, workers=[addr])[addr]
        snapshot.update({p.name: p.read_bytes() for p in table.glob("*.parquet")})
        os.kill(pid, signal.SIGKILL)
        killed.update(addr=addr, keys=list(keys))

    return on_row, killed, snapshot
