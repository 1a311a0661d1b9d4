"""The OCP's multi-start (rlocp/ocp/restarts.py): the spread of the K objectives, its record in
solver.json, reproducibility from the seed, and the bad input of restarts and warm-start chains."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from rlocp import store
from rlocp.errors import InputError
from rlocp.ocp import BuildSettings, OcpReducedSettings, ReducedOcp, SolverSettings
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.restarts import distinct_optima, perturbed_guess
from rlocp.ocp.transcription.guess import interpolation_guess
from rlocp.problem import load_problem

from conftest import PROBLEMS, assert_one_line_error, run_cli

K = 3


@pytest.fixture(scope="module")
def spinning():
    return load_problem(PROBLEMS / "spinning.py")


@pytest.fixture(scope="module")
def settings():
    return OcpReducedSettings(N=10, between_node_rounds=0, build=BuildSettings(compiled=False),
                              solver=SolverSettings(coarse_N=None, restarts=K, restart_seed=0))


@pytest.fixture(scope="module")
def multi(spinning, settings):
    return ReducedOcp(settings).run(spinning)


def test_bumped_guesses_keep_the_ends_and_follow_the_seed(spinning, settings):
    fns = Formulation(spinning, settings)
    g = interpolation_guess(fns, np.linspace(0.0, spinning.T, settings.N + 1))
    a, b = perturbed_guess(fns, g, 0, 1), perturbed_guess(fns, g, 0, 1)
    c, d = perturbed_guess(fns, g, 0, 2), perturbed_guess(fns, g, 1, 1)
    np.testing.assert_array_equal(a.phi, b.phi)
    np.testing.assert_array_equal(a.dphi, b.dphi)
    assert np.abs(a.phi - c.phi).max() > 1e-2 and np.abs(a.phi - d.phi).max() > 1e-2
    np.testing.assert_allclose(a.phi[[0, -1]], g.phi[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(a.dphi[[0, -1]], 0.0, atol=1e-12)
    assert np.abs(a.phi - g.phi).max() > 1e-2 and a.source == "interpolation+start1"


def test_multi_start_keeps_the_best_feasible_and_records_the_spread(multi, tmp_path):
    r = multi.stats.restarts
    assert r["starts"] == K and r["seed"] == 0 and len(r["runs"]) == K and r["skipped"] == 0
    assert [run["guess"] for run in r["runs"]] == ["interpolation"] + [f"interpolation+start{i}" for i in (1, 2)]
    feas = [run["objective"] for run in r["runs"] if run["success"]]
    assert r["feasible"] == len(feas) >= 1
    assert r["objective_min"] == min(feas) == multi.stats.objective and r["objective_max"] == max(feas)
    assert r["objective_median"] == float(np.median(feas)) and r["distinct"] == distinct_optima(feas)
    assert multi.success and r["runs"][r["best"]]["objective"] == multi.stats.objective
    assert f"multi-start: {r['feasible']} of {K} starts feasible" in multi.message, multi.message
    store.write_json(tmp_path / store.SOLVER_FILE, multi.stats.to_dict())  # as rlocp solve writes it
    assert json.loads((tmp_path / store.SOLVER_FILE).read_text())["restarts"] == r


def test_a_start_is_reproduced_from_its_seed(spinning, settings, multi):
    """Start 2 solved alone, from the same seed, reaches the recorded objective and iterations."""
    r = multi.stats.restarts
    alone = ReducedOcp(replace(settings, solver=replace(settings.solver, restarts=1, retry=False))).run(
        spinning, start=2)
    assert alone.stats.warm_start == "interpolation+start2"
    assert alone.stats.iterations == r["runs"][2]["iterations"]
    assert alone.stats.objective == r["runs"][2]["objective"]


def test_distinct_optima_counts_to_the_relative_tolerance():
    assert distinct_optima([1.0, 1.0005, 1.002, 2.0]) == 3
    assert distinct_optima([]) == 0


@pytest.mark.parametrize("value", [0, -1, 2.0, True, "3"])
def test_restarts_must_be_a_positive_integer(value):
    with pytest.raises(InputError, match="restarts must be an integer of at least 1"):
        OcpReducedSettings(solver=SolverSettings(restarts=value)).validate()


def _bad_problem(tmp_path, settings_src: str):
    src = tmp_path / "bad.py"
    src.write_text("from dataclasses import replace\n"
                   "from rlocp import load_problem\n"
                   "from rlocp.ocp import OcpReducedSettings, SolverSettings\n"
                   f"problem = replace(load_problem({str(PROBLEMS / 'spinning.py')!r}),\n"
                   f"                  methods=({settings_src},))\n")
    return src


def test_bad_restarts_is_one_line_and_exit_code_2_through_the_cli(tmp_path):
    src = _bad_problem(tmp_path, "OcpReducedSettings(solver=SolverSettings(restarts=0))")
    r = run_cli("solve", str(src), "--methods", "ocp-reduced", "--out", str(tmp_path / "out"))
    assert_one_line_error(r, "restarts")
    assert not (tmp_path / "out").exists()


def test_a_warm_start_loop_is_one_line_and_exit_code_2_before_solving(tmp_path):
    """ocp-reduced warm-started by ocp, whose default warm start is ocp-reduced: each would run
    the other first, without end."""
    src = _bad_problem(tmp_path, "OcpReducedSettings(solver=SolverSettings(warm_start='ocp'))")
    r = run_cli("solve", str(src), "--methods", "strategy-a,ocp-reduced", "--out", str(tmp_path / "out"))
    assert_one_line_error(r, "ocp-reduced → ocp → ocp-reduced")
    assert not (tmp_path / "out").exists()


def test_a_spatial_bumped_guess_stays_in_the_joint_bounds_and_keeps_the_ends():
    """The dual UR5: the bump keeps the start pose and the terminal IK angles, rest at both ends,
    the joint bounds, and the reaction null space (3b) at every node."""
    from rlocp.ocp.formulation import functions
    problem = load_problem(PROBLEMS / "ur5_pair.py")
    form = Formulation(problem, OcpReducedSettings(N=8, build=BuildSettings(compiled=False)))
    g = interpolation_guess(form, np.linspace(0.0, problem.T, 9))
    b = perturbed_guess(form, g, 0, 1)
    lo, hi = form.phi_bounds()
    assert np.all(b.phi >= lo - 1e-12) and np.all(b.phi <= hi + 1e-12)
    np.testing.assert_allclose(b.phi[[0, -1]], g.phi[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(b.dphi[[0, -1]], 0.0, atol=1e-12)
    assert np.abs(b.phi - g.phi).max() > 1e-2
    q_of_phi = functions.q_of_phi0(form)
    for phi, dphi in zip(b.phi, b.dphi):
        H = np.atleast_2d(np.asarray(form.reaction_map(q_of_phi(phi))))
        assert np.abs(H @ dphi).max() < 1e-10
