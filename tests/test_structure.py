"""Modules with one job each, and no dead test configuration (issue 13, item 6).

The simulator's outputs are computed from the simulated states alone (no read of the plant), the
torques by the plant from its settings' gains; the planners' segment law, integrator and base
are modules of their own; every pytest marker that pyproject.toml declares is used.
"""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rlocp.problem import load_problem
from rlocp.simulation import SimulationSettings, simulate
from rlocp.simulation.joint_plans import null_space_joint_plan
from rlocp.simulation.outputs import sample_outputs

from conftest import PROBLEMS, ROOT

PACKAGE = ROOT / "rlocp"


def _imports(path: Path) -> set[str]:
    """The modules that ``path`` imports (absolute names), anywhere in the file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_every_declared_marker_is_used():
    """A marker that no test carries selects nothing: ``-m "not slow"`` ran the whole suite."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    declared = [m.split(":")[0].strip() for m in config.get("markers", [])]
    sources = "\n".join(p.read_text() for p in (ROOT / "tests").glob("*.py"))
    unused = [m for m in declared if not re.search(rf"pytest\.mark\.{m}\b", sources)]
    assert not unused, f"declared in pyproject.toml but used by no test: {unused}"


def test_modules_stay_below_500_lines():
    """The style's limit (split before 800, aim for at most 500)."""
    long = {str(p.relative_to(ROOT)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long


@pytest.mark.parametrize("module, forbidden", [
    # the sampled outputs know the problem and the states, not the plant or its integrator
    ("simulation/outputs.py", ("rlocp.simulation.simulator", "rlocp.simulation.integrators")),
    ("simulation/reference.py", ("rlocp.simulation.simulator", "pinocchio")),
    ("simulation/joint_plans.py", ("rlocp.simulation.simulator",)),
    ("dynamics/batch.py", ("rlocp.simulation", "pinocchio")),
    # the segment law knows no integrator; the integrator no planner
    ("planners/segment.py", ("rlocp.planners.lie_integrator", "rlocp.planners.base", "pinocchio")),
    ("planners/lie_integrator.py", ("rlocp.planners.base", "rlocp.method")),
])
def test_split_modules_import_only_what_their_job_needs(module, forbidden):
    imported = _imports(PACKAGE / module)
    assert not [m for m in imported if m.startswith(forbidden)], imported


def test_outputs_from_the_states_and_torques_from_the_settings_gains():
    """``sample_outputs`` recomputes a simulation's outputs from its states alone, and the torques
    are PD (13) with the SimulationSettings' gains (not the defaults) on the simulated states."""
    problem = load_problem(PROBLEMS / "stationary.py")
    plan = null_space_joint_plan(problem, T=4.0, K=41)
    settings = SimulationSettings(kp=30.0, kd=9.0, dt=0.25)
    sim = simulate(problem, plan, settings)
    assert sim.success, sim.message
    out = sample_outputs(problem, sim.t, sim.q, sim.v)
    assert set(out).isdisjoint({"tau", "phi_ref", "dphi_ref"})
    for key, value in out.items():
        np.testing.assert_allclose(value, getattr(sim, key), rtol=0, atol=1e-12, err_msg=key)
    nqb, nb = problem.robot.nqb, problem.robot.nb
    pd = 30.0 * (sim.phi_ref - sim.q[:, nqb:]) + 9.0 * (sim.dphi_ref - sim.v[:, nb:])
    np.testing.assert_allclose(sim.tau, pd, rtol=0, atol=1e-12)
    # the reference is the plan's: at its samples it is the planned motion
    k = np.searchsorted(plan.t, sim.t[: len(sim.t) // 2])
    on = np.isclose(plan.t[np.minimum(k, len(plan.t) - 1)], sim.t[: len(sim.t) // 2])
    np.testing.assert_allclose(sim.phi_ref[: len(sim.t) // 2][on], plan.q[k[on], nqb:], atol=1e-12)
