"""The singularity index defined once (rlocp.dynamics.singularity): the normalized index that the
planners stop on and the start check judges, and the one start check that the problem and the OCPs
call, on the planar paper robot and the spatial UR5 pair.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.singularity import is_regular, normalized_index, start_singularity
from rlocp import InputError, load_problem
from rlocp.ocp import OcpReducedSettings, ReducedOcp
from rlocp.planners import TaskLevelPlanner

from conftest import PROBLEMS, random_configurations


@pytest.mark.parametrize("name", ["spinning.py", "ur5_pair.py"])
def test_normalized_index_is_the_share_of_the_dependent_columns(name):
    """s = (S(H^d)/S(H))^(1/na) with S(A) = sqrt(det AAᵀ); since HHᵀ = H^dH^dᵀ + H^iH^iᵀ, s ∈ [0, 1]."""
    problem = load_problem(PROBLEMS / name)
    nm = NumericModel(problem.robot, problem.independent)
    na = len(problem.robot.base_angular)
    for q in random_configurations(problem.robot, 5, seed=2):
        t = nm.terms(q)
        H, Hd = np.asarray(t["H_bh_tilde"]), np.asarray(t["H_bh_d"])
        want = (np.linalg.det(Hd @ Hd.T) / np.linalg.det(H @ H.T)) ** (0.5 / na)
        s = normalized_index(float(np.ravel(t["S"])[0]), float(np.sqrt(np.linalg.det(H @ H.T))), na)
        # rel 1e-6: at random poses the UR5's H̃bh is ill-conditioned (det HHᵀ and S differ at 1e-9)
        assert 0.0 <= s <= 1.0 + 1e-12 and s == pytest.approx(want, rel=1e-6)
    assert np.isnan(normalized_index(1.0, 0.0, na)) and np.isnan(normalized_index(1.0, np.inf, na))
    assert not is_regular(np.nan, 0.0) and not is_regular(0.0, 0.0) and is_regular(0.5, 0.5)


def test_the_planner_stops_on_the_same_index():
    """The task-level plan's last regular point has the normalized index of the start check's formula."""
    spinning = load_problem(PROBLEMS / "spinning.py")
    plan = TaskLevelPlanner(spinning.settings_for("task-level")).run(spinning)
    assert plan.status == "singular"
    nm = NumericModel(spinning.robot, spinning.independent)
    t = nm.terms(plan.q[-1])
    H = np.asarray(t["H_bh_tilde"])
    s = normalized_index(float(np.ravel(t["S"])[0]), float(np.sqrt(np.linalg.det(H @ H.T))), 1)
    assert plan.stats.min_normalized_singularity_index == pytest.approx(s, rel=1e-6)


def test_one_start_check_for_the_problem_and_the_ocp():
    """A bent start with det H̃bh^d ≈ 0: the problem's validation and ocp-reduced (given the problem
    unchecked) refuse it with the same line, the OCP's naming itself."""
    spinning = load_problem(PROBLEMS / "spinning.py")
    bent = dataclasses.replace(spinning, phi0=(0.5, 0.0, 0.0, 0.5, 0.0, 0.0), methods=())
    why = bent.start_singularity()
    assert why and why == start_singularity(bent.robot, bent.q0, bent.independent, 0.01)
    with pytest.raises(InputError) as e:
        bent.validate()
    assert str(e.value) == why
    with pytest.raises(InputError) as e:
        ReducedOcp(OcpReducedSettings(N=10)).run(bent)
    msg = str(e.value)
    assert msg.startswith("ocp-reduced: the start pose problem.phi0 is singular") and "det H̃bh^d" in msg
    # a stretched arm: the GJM condition, in the same words for both
    stretched = dataclasses.replace(spinning, phi0=(0.0,) * 6, methods=())
    why = stretched.start_singularity()
    assert "generalized Jacobian" in why
    with pytest.raises(InputError) as e:
        ReducedOcp(OcpReducedSettings(N=10)).run(stretched)
    assert str(e.value) == f"ocp-reduced: {why}"
