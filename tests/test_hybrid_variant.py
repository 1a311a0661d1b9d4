"""Strategy C's joint stage with a blend window (issue 13, item 4): the blend weight's properties,
continuous planned rates at the stage start, Table III kept, and a lower simulated base rate than
the at-rest start (docs/paper-comparison.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rlocp import InputError, load_problem
from rlocp.planners import JointStage
from rlocp.planners.hybrid import blend_weight
from rlocp.registry import get_method
from rlocp.simulation import SimulationSettings, simulate

from conftest import PROBLEMS

#: Table III at t = 80 s: EE1 and EE2 positions in m.
TABLE_III_EE_80 = np.array([[1.5761, 1.9794], [1.4942, -0.0035]])


def test_blend_weight_is_one_to_zero_with_flat_ends_and_zero_integral():
    s = np.linspace(0.0, 1.0, 20001)
    g = blend_weight(s)
    assert g[0] == 1.0 and abs(g[-1]) < 1e-15
    dg = np.gradient(g, s)
    assert abs(dg[0]) < 1e-3 and abs(dg[-1]) < 1e-3  # one-sided differences, O(h)
    assert abs(np.trapezoid(g, s)) < 1e-8  # no net displacement over the window
    assert np.all(blend_weight(np.array([1.0, 1.5, 3.0])) == 0.0)


@pytest.fixture(scope="module")
def hybrid():
    problem = load_problem(PROBLEMS / "hybrid.py")
    shipped = problem.settings_for("strategy-c")
    blended = [st for st in shipped.stages if isinstance(st, JointStage)]
    assert blended and blended[0].blend_window > 0, "problems/hybrid.py ships the blend window"
    at_rest = dataclasses.replace(shipped, stages=tuple(
        dataclasses.replace(st, blend_window=0.0) if isinstance(st, JointStage) else st for st in shipped.stages))
    method = get_method("strategy-c")
    return problem, method(shipped).run(problem), method(at_rest).run(problem)


def _rate_step_at(plan, t: float) -> float:
    """Largest change of a planned joint rate between the samples either side of t (rad/s)."""
    k = int(np.searchsorted(plan.t, t))
    return float(np.abs(plan.v[k + 1, 3:] - plan.v[k - 1, 3:]).max())


def test_blended_stage_starts_with_the_previous_rates(hybrid):
    problem, blended, at_rest = hybrid
    assert blended.success and at_rest.success
    jump, smooth = _rate_step_at(at_rest, 40.0), _rate_step_at(blended, 40.0)
    assert jump > 1e-3, jump  # the at-rest start stops the joints at 40 s
    assert smooth < jump / 20, (smooth, jump)
    # after the window the independent joints are on the at-rest plan again (zero-integral blend)
    k70 = int(np.searchsorted(blended.t, 70.0))
    np.testing.assert_allclose(blended.q[k70, problem.robot.nqb + 1:], at_rest.q[k70, problem.robot.nqb + 1:],
                               atol=1e-6)


def test_blended_stage_keeps_table_III_at_80_s(hybrid):
    from rlocp.dynamics.numeric import NumericModel
    problem, blended, _ = hybrid
    k80 = int(np.argmin(np.abs(blended.t - 80.0)))
    P80, _ = NumericModel(problem.robot).ee_poses(blended.q[k80])
    assert np.abs(P80[:, :2] - TABLE_III_EE_80).max() < 1e-3


def test_blended_stage_lowers_the_simulated_base_rate(hybrid):
    """The paper's PD law (13) alone (not the shipped problem's feedforward): the at-rest start's jump
    at 40 s gives the run's peak |ω_b| (4.7e-4 rad/s measured); the blend removes it (1.3e-4 rad/s
    measured, then at stage 3's start)."""
    problem, blended, at_rest = hybrid
    peaks = {}
    for name, plan in (("blended", blended), ("at rest", at_rest)):
        sim = simulate(problem, plan, SimulationSettings())
        w = np.linalg.norm(sim.base_twist[:, list(problem.robot.base_angular)], axis=1)
        stage2 = (sim.t >= 40.0) & (sim.t <= 80.0)
        peaks[name] = (float(w[stage2].max()), float(w.max()))
    assert peaks["blended"][0] < peaks["at rest"][0] / 3, peaks
    assert peaks["blended"][1] < 2e-4 < peaks["at rest"][1], peaks


def test_blend_window_is_validated():
    problem = load_problem(PROBLEMS / "hybrid.py")
    s = problem.settings_for("strategy-c")

    def with_stage2(**kw):
        stages = tuple(dataclasses.replace(st, **kw) if isinstance(st, JointStage) else st for st in s.stages)
        return dataclasses.replace(s, stages=stages)

    with pytest.raises(InputError, match=r"stages\[1\]\.blend_window .*longer than the stage"):
        with_stage2(blend_window=50.0).validate(problem)
    with pytest.raises(InputError, match=r"blend_window needs start_at_rest=True"):
        with_stage2(start_at_rest=False).validate(problem)
    with pytest.raises(InputError, match=r"blend_window must be non-negative"):
        with_stage2(blend_window=-1.0).validate(problem)
