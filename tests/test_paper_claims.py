"""The paper's claims, checked end to end: plan, PD forward simulation (13), metrics.

Each test names the paper's section. The kinematic plans alone are checked in test_planners.py;
here the plan is tracked by the independent simulator of the full free-floating dynamics.
"""

from __future__ import annotations

import numpy as np
import pytest

from rlocp import load_problem
from rlocp.registry import get_method
from rlocp.simulation import compute_metrics, simulate

from conftest import PROBLEMS


def _run(problem_file: str, method: str):
    problem = load_problem(PROBLEMS / problem_file)
    plan = get_method(method)(problem.settings_for(method)).run(problem)
    sim = simulate(problem, plan, problem.simulation)
    return problem, plan, sim, compute_metrics(problem, plan, sim, wall_time=0.0)


def test_III_B_stationary_task_level_is_reactionless_in_pd_simulation():
    """III-B: both grapple points reached with zero final velocity; |ω_b| O(1e-6), momentum O(1e-7)."""
    problem, plan, sim, m = _run("stationary.py", "task-level")
    # captured: within the tolerances at T (the paper makes no clearance claim in III-B; a
    # penetration would be status "collision", not "success")
    assert plan.success and m["captured"], m["message"]
    assert m["status"] == ("success" if m["collision_free"] else "collision")
    assert m["terminal_position_error"] <= problem.tolerances.position
    assert np.abs(sim.ee_velocities[-1, :, :2]).max() <= problem.tolerances.velocity
    assert m["max_base_angular_velocity"] < 1e-5
    assert m["max_linear_momentum_change"] < 1e-6 and m["max_angular_momentum_change"] < 1e-6


def test_III_C_spinning_task_level_fails_at_the_singularity():
    """III-C: the planner stops at the H̃bh^d singularity near t = 62.1 s (rlocp: 62.08 s, the
    threshold fires just before S reaches 0 at 62.105 s; docs/planners.md)."""
    _, plan, sim, m = _run("spinning.py", "task-level")
    assert not m["success"] and not m["captured"] and m["status"] == "singular"
    assert m["failure_time"] == pytest.approx(62.1, abs=0.1)
    assert sim.t[-1] == pytest.approx(m["failure_time"], abs=1e-9)


def test_IV_A_strategy_a_reaches_with_matched_velocity_but_arm_1_crosses_the_object():
    """IV-A: within 1 mm and 1 mm/s of the moving points (∓0.01 m/s), arm 1's path crosses the object."""
    problem, plan, sim, m = _run("spinning.py", "strategy-a")
    # it captures (the tolerances at T), and because arm 1 crosses the object it is no success
    assert m["captured"], m["message"]
    assert not m["collision_free"] and not m["success"] and m["status"] == "collision"
    assert m["terminal_position_error"] <= 1e-3 and m["terminal_velocity_error"] <= 1e-3
    np.testing.assert_allclose(sim.ee_velocities[-1, :, 0], [-0.01, 0.01], atol=1e-3)
    assert m["min_target_clearance_per_arm"][0] < 0
    assert m["max_base_angular_velocity"] < 1e-4


def test_IV_B_strategy_b_reaches_and_arm_1_stays_out_of_the_object():
    """IV-B: through (1.2, 1.8) and (1.5, −0.3), the grapple points are reached and arm 1 is clear."""
    _, _, _, m = _run("intermediate.py", "strategy-b")
    assert m["captured"] and m["collision_free"] and m["success"], m["message"]
    assert m["min_target_clearance_per_arm"][0] >= 0


def test_IV_C_strategy_c_captures_in_pd_simulation():
    """IV-C: the hybrid plan (Table III stages) captures in the PD simulation. (The paper makes no
    clearance claim here, so `captured` is asserted, not `collision_free`.)"""
    _, _, _, m = _run("hybrid.py", "strategy-c")
    assert m["captured"], m["message"]
    assert m["max_base_angular_velocity"] < 1e-3
