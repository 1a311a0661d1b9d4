"""The retry ladder of a failed OCP solve (rlocp/ocp/ladder.py): a cell that fails from the
interpolation and succeeds from a neighbour's plan, its record in solver.json, the diagnosis of
a solve that no attempt rescues, and the time budget's bad input through the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import pytest

from rlocp import InputError, load_problem, store
from rlocp.ocp import BuildSettings, OcpReducedSettings, ReducedOcp, SolverSettings
from rlocp.simulation import compute_metrics, simulate

from conftest import PROBLEMS, assert_one_line_error, run_cli

#: Enough iterations from a neighbour's optimum (18 at N = 10), too few from the interpolation (45).
MAX_ITER = 25


@pytest.fixture(scope="module")
def cells():
    """A neighbour (spin 0.012 rad/s, solved as usual) and the cell (0.0125 rad/s) with an
    iteration limit that the interpolation cannot meet."""
    base = load_problem(PROBLEMS / "spinning.py")
    st = OcpReducedSettings(N=10, solver=SolverSettings(coarse_N=None), build=BuildSettings(compiled=False),
                            between_node_rounds=0)
    neighbour = ReducedOcp(st).run(base)
    cell = replace(base, target=replace(base.target, spin=0.0125))
    tight = replace(st, solver=replace(st.solver, ipopt_options={"max_iter": MAX_ITER}))
    return base, cell, neighbour, tight


def test_a_cell_failing_from_the_interpolation_succeeds_from_a_neighbour(cells, tmp_path):
    _, cell, neighbour, tight = cells
    assert neighbour.success, neighbour.message
    alone = ReducedOcp(replace(tight, solver=replace(tight.solver, retry=False))).run(cell)
    assert not alone.success and alone.stats.return_status == "Maximum_Iterations_Exceeded"
    plan = ReducedOcp(tight).run(cell, fallback_plans=(neighbour,))
    assert plan.success, plan.message
    att = plan.stats.attempts
    assert [a["guess"] for a in att] == ["interpolation", "ocp-reduced"], att
    assert att[0]["return_status"] == "Maximum_Iterations_Exceeded" and att[0]["iterations"] == MAX_ITER
    assert att[1]["return_status"] == "Solve_Succeeded" and 0 < att[1]["iterations"] <= MAX_ITER
    assert all(a["t_solve"] > 0 for a in att)
    sim = simulate(cell, plan, cell.simulation)
    m = compute_metrics(cell, plan, sim, wall_time=0.0)
    assert m["success"], m["message"]
    store.write_method(tmp_path / "ocp-reduced", plan, sim, m)
    written = json.loads((tmp_path / "ocp-reduced" / store.SOLVER_FILE).read_text())
    assert written["attempts"] == att


def test_no_attempt_solves_it_the_message_says_which_block_and_when(cells):
    """A capture that cannot happen (T = 5 s for a 120 s motion): every attempt fails within its
    limit, the result names the violated block with a time, and its failure time is set."""
    base, _, _, tight = cells
    short = replace(base, T=5.0)
    plan = ReducedOcp(replace(tight, solver=replace(tight.solver, time_budget=60.0))).run(short)
    assert not plan.success
    att = plan.stats.attempts
    assert len(att) == 2 and att[-1]["mu_strategy"] == "adaptive", att  # interpolation, then adaptive
    assert all(a["iterations"] <= MAX_ITER for a in att)
    assert "no attempt of the retry ladder solved it" in plan.message
    assert "still violated at the best iterate:" in plan.message and "near t = " in plan.message, plan.message
    assert plan.failure_time is not None and 0 < plan.failure_time < plan.t[-1], plan.failure_time
    sim = simulate(short, plan, short.simulation)  # not past where it clearly failed
    assert sim.t[-1] < plan.t[-1] and "stopped at the failed plan's failure time" in sim.message, sim.message


def test_time_budget_must_be_positive():
    with pytest.raises(InputError, match="time_budget"):
        OcpReducedSettings(solver=SolverSettings(time_budget=0.0)).validate()
    with pytest.raises(InputError, match="retry"):
        OcpReducedSettings(solver=SolverSettings(retry=1)).validate()


def test_bad_time_budget_is_one_line_and_exit_code_2_through_the_cli(tmp_path):
    src = tmp_path / "bad.py"
    src.write_text("from dataclasses import replace\n"
                   "from rlocp import load_problem\n"
                   "from rlocp.ocp import OcpReducedSettings, SolverSettings\n"
                   f"problem = replace(load_problem({str(PROBLEMS / 'spinning.py')!r}),\n"
                   "                  methods=(OcpReducedSettings(solver=SolverSettings(time_budget=-1.0)),))\n")
    r = run_cli("solve", str(src), "--methods", "ocp-reduced", "--out", str(tmp_path / "out"))
    assert_one_line_error(r, "time_budget")
    assert not (tmp_path / "out").exists()
