"""The OCPs under refinement and against the heuristics (issues 4 and 9): N = 50 → 100 → 200 on
problems/spinning.py, the energy against strategy B on problems/intermediate.py, and the faster
spin of problems/fast_spin.py, all checked in the forward simulation. (A file of its own, so that
the two test workers share the long OCP solves: README.)"""

from __future__ import annotations

import numpy as np
import pytest

from rlocp.ocp import FullOcp, OcpReducedSettings, ReducedOcp
from rlocp import load_problem

from conftest import PROBLEMS
from ocp_checks import FULL_FAST, OMEGA_TOL, check as _check, simulated as _simulated


@pytest.fixture(scope="module")
def spinning():
    return load_problem(PROBLEMS / "spinning.py")


def test_refinement_shrinks(spinning):
    """Refining N 50 → 100 → 200 changes the optimal cost and terminal state by shrinking amounts.

    Each refined grid starts from the coarser optimum. With a fixed tip margin at every node
    before T, N = 100 started 7 mm inside it at T − h and ended Infeasible_Problem_Detected; the
    tip margin now shrinks over the last seconds (``Formulation.tip_margins``), independently of
    N (docs/notes/ocp-measurements.md, "Open after issue 9")."""
    costs, finals, plan = [], [], None
    for N in (50, 100, 200):
        # each grid starts from the coarser solution (continuation), so all follow one local optimum
        plan = ReducedOcp(OcpReducedSettings(N=N)).run(spinning, initial_plan=plan)
        assert plan.success, plan.message
        costs.append(plan.stats.objective)
        finals.append(np.concatenate([plan.q[-1], plan.v[-1]]))
    dc = [abs(costs[1] - costs[0]), abs(costs[2] - costs[1])]
    dx = [np.linalg.norm(finals[1] - finals[0]), np.linalg.norm(finals[2] - finals[1])]
    assert dc[1] < dc[0], (costs, dc)
    assert dx[1] < dx[0], dx


# --- the OCP against the heuristics: energy in the forward simulation -----------------------------


def test_ocp_energy_below_strategy_b_on_intermediate():
    """problems/intermediate.py: strategy B reaches and stays out of the target, but it flips arm
    1's elbow (det Jg1 changes sign), so it does not meet the default GJM bound. Both OCPs under
    the default bounds, and ``ocp-reduced`` under strategy B's own constraints (singularity bounds
    off, no clearance margin, warm-started from strategy B), use less energy in simulation."""
    from rlocp.planners import StrategyBPlanner
    problem = load_problem(PROBLEMS / "intermediate.py")
    b_plan = StrategyBPlanner(problem.settings_for("strategy-b")).run(problem)
    b = _simulated(problem, b_plan)
    assert b["success"] and b["min_target_clearance"] >= 0.0, b
    red_st = OcpReducedSettings(N=50)
    red = ReducedOcp(red_st).run(problem)
    m_red = _check(problem, red, red_st)
    full = FullOcp(FULL_FAST).run(problem, initial_plan=red)
    m_full = _check(problem, full, FULL_FAST)
    own = OcpReducedSettings(N=50, singularity_bound=False, gjm_bound=False, clearance_margin=0.0)
    red_own = ReducedOcp(own).run(problem, initial_plan=b_plan)
    assert red_own.success, red_own.message
    m_own = _simulated(problem, red_own)
    assert m_own["min_target_clearance"] >= 0.0 and m_own["max_base_angular_velocity"] <= OMEGA_TOL, m_own
    for m in (m_red, m_full, m_own):
        assert m["energy"] <= b["energy"], (m["method"], m["energy"], b["energy"])


def test_fast_spin_ocp_succeeds_where_task_level_fails_sooner(spinning):
    """problems/fast_spin.py (0.04 rad/s): task-level meets the singularity sooner than at
    0.02 rad/s; both OCPs capture reactionlessly in simulation, ``ocp-reduced`` with its defaults
    and ``ocp`` with the problem's settings (6 pieces per interval: with the default 4 the
    simulated max |ω_b| was 1.05e-5 rad/s, above the bound;
    docs/notes/ocp-measurements.md, "Open after issue 9")."""
    from rlocp.planners import TaskLevelPlanner
    fast = load_problem(PROBLEMS / "fast_spin.py")
    t_fail = [TaskLevelPlanner(p.settings_for("task-level")).run(p).failure_time for p in (fast, spinning)]
    assert t_fail[0] is not None and t_fail[1] is not None and t_fail[0] < t_fail[1], t_fail
    red = ReducedOcp(OcpReducedSettings()).run(fast)
    _check(fast, red, OcpReducedSettings())
    full_st = fast.settings_for("ocp")
    assert full_st.substeps == 6
    full = FullOcp(full_st).run(fast, initial_plan=red)
    _check(fast, full, full_st)
