"""The typed solver statistics (rlocp.SolverStats): a method's mapping in, the same mapping out.

``solver.json`` keeps its keys: a documented key becomes a field, CasADi's counters go to
``evaluations``, any other key to ``extras``, and a key recorded as null stays null while an unset
field is not written. Read back, the file gives equal statistics.
"""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest

from rlocp import PlanResult, SolverStats, store

#: Statistics as an OCP records them, with a null, a counter, a nested record and an unknown key.
OCP_LIKE = {"method": "ocp-reduced", "N": 6, "return_status": "Solve_Succeeded", "iterations": 12,
            "objective": 0.25, "t_stagewise": None, "t_wall_nlp_hess_l": 0.01, "n_call_nlp_f": 14,
            "attempts": [{"guess": "interpolation", "iterations": 12}], "a_new_key": [1, 2]}


def _plan(stats) -> PlanResult:
    z = np.zeros((2, 1))
    return PlanResult(method="x", success=True, status="success", message="ok", t=np.array([0.0, 1.0]), q=z, v=z,
                      task_velocities=z, singularity_index=np.ones(2), stats=stats)


def test_a_mapping_becomes_fields_and_comes_back_unchanged():
    st = SolverStats.from_mapping(OCP_LIKE)
    assert st.objective == 0.25 and st.iterations == 12 and st.N == 6 and st.nlp
    assert st.evaluations == {"t_wall_nlp_hess_l": 0.01, "n_call_nlp_f": 14}
    assert st.extras == {"a_new_key": [1, 2]}
    assert st.t_stagewise is None and st.wall_time is None
    out = st.to_dict()
    assert out == OCP_LIKE and "t_stagewise" in out and "wall_time" not in out
    assert SolverStats.from_mapping(st) is st


def test_statistics_are_frozen_and_a_planner_is_not_an_nlp():
    st = SolverStats.from_mapping({"integrator": "CF4", "n_steps": 10, "singularity_threshold": 0.01})
    assert not st.nlp and not st.empty and SolverStats().empty
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.n_steps = 11


def test_a_plan_converts_its_mapping_and_the_store_keeps_solver_json(tmp_path):
    """PlanResult(stats=dict) holds SolverStats; write_method writes its to_dict() and read_method
    returns equal statistics (a plan without statistics writes no solver.json)."""
    plan = _plan(dict(OCP_LIKE))
    assert isinstance(plan.stats, SolverStats) and plan.stats.objective == 0.25
    assert isinstance(_plan(None).stats, SolverStats) and _plan({}).stats.empty
    sim = SimpleNamespace(arrays=lambda: {"t": plan.t})  # write_method stores sim.arrays()
    for name, p in (("with", plan), ("without", _plan({}))):
        store.write_method(tmp_path / name, p, sim, {"success": True})
    assert json.loads((tmp_path / "with" / store.SOLVER_FILE).read_text()) == OCP_LIKE
    assert not (tmp_path / "without" / store.SOLVER_FILE).exists()
    assert store.read_method(tmp_path, "with")["solver"] == plan.stats
    assert store.read_method(tmp_path, "without")["solver"] is None
