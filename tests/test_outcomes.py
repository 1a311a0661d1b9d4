"""Outcomes that say what happened (issue 13, items 1 and 2b): captured and collision-free apart,
the collision status in the summary and the report, the singular start pose, the planner's
singularity message, the simulator's budget, progress and wall time, warm starts."""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from rlocp import InputError, PlanResult, load_problem
from rlocp.method import Method
from rlocp.planners import TaskLevelPlanner
from rlocp.simulation import SimulationSettings, compute_metrics, simulate

from conftest import PROBLEMS, run_cli


@pytest.fixture(scope="module")
def spinning():
    return load_problem(PROBLEMS / "spinning.py")


# --- captured, collision_free, success and the collision status ----------------------------------
def test_collision_outcome_through_the_cli_summary_and_report(tmp_path):
    """strategy-a on spinning.py captures but arm 1 crosses the object (IV-A): status collision, not a
    success, exit code 0 (only a failed OCP exits 3); its row is marked apart from a success and a
    failure in report.html and report.md; the simulation's wall time is recorded."""
    out = tmp_path / "res"
    proc = run_cli("solve", str(PROBLEMS / "spinning.py"), "--methods", "task-level,strategy-a", "--no-figures",
                   "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    a = json.loads((out / "strategy-a" / "metrics.json").read_text())
    t = json.loads((out / "task-level" / "metrics.json").read_text())
    assert a["captured"] is True and a["collision_free"] is False and a["success"] is False
    assert a["status"] == "collision" and a["min_target_clearance"] < 0
    assert t["captured"] is False and t["success"] is False and t["status"] == "singular"
    for m in (a, t):
        assert m["success"] == (m["captured"] and m["collision_free"])
        assert m["collision_free"] == (m["min_target_clearance"] >= 0)
        assert m["sim_wall_time"] > 0 and m["sim_steps"] > 0
    summary = {ln.split()[0]: ln for ln in proc.stdout.splitlines() if ln.startswith(("task-level ", "strategy-a "))}
    assert summary["strategy-a"].split()[1] == "COLLISION" and summary["task-level"].split()[1] == "FAILED"
    assert "simulated in" in summary["strategy-a"]
    html = (out / "report.html").read_text()
    rows = dict(re.findall(r'<tr class="(\w+)"><th>([\w-]+)', html)[i][::-1] for i in range(2))
    assert rows == {"task-level": "fail", "strategy-a": "collision"}
    colours = {c: re.search(rf"tr\.{c} {{ background: (#\w+); }}", html).group(1) for c in ("ok", "fail", "collision")}
    assert len(set(colours.values())) == 3, colours
    md = {ln.split("|")[1].strip(): ln for ln in (out / "report.md").read_text().splitlines() if ln.startswith("| ")}
    a_cell = next(k for k in md if "strategy-a" in k)
    t_cell = next(k for k in md if "task-level" in k)
    assert "collision" in a_cell and a_cell.split()[0] != t_cell.split()[0]  # a mark of its own


def test_a_collision_free_capture_is_a_success():
    """strategy-b on intermediate.py (IV-B): captured and clear of the object, so a success."""
    problem = load_problem(PROBLEMS / "intermediate.py")
    from rlocp.planners import StrategyBPlanner  # noqa: PLC0415
    plan = StrategyBPlanner(problem.settings_for("strategy-b")).run(problem)
    sim = simulate(problem, plan, problem.simulation)
    m = compute_metrics(problem, plan, sim, 0.0)
    assert m["captured"] and m["collision_free"] and m["success"] and m["status"] == "success", m["message"]
    assert m["sim_wall_time"] == pytest.approx(sim.stats["wall_time"]) and m["sim_steps"] == sim.stats["n_steps"]


# --- the start pose is checked by the problem -----------------------------------------------------
def test_singular_start_pose_is_refused_by_the_problem_in_the_users_terms(spinning):
    """Arms stretched out (φ = 0): the GJM is singular; a bent pose with det H̃bh^d ≈ 0: the partition
    is singular. Both are refused by Problem.validate with a line that says which, whatever the
    methods configure."""
    stretched = dataclasses.replace(spinning, phi0=(0.0,) * 6, methods=())
    with pytest.raises(InputError) as e:
        stretched.validate()
    msg = str(e.value)
    assert "\n" not in msg and "start pose" in msg and "arm1" in msg and "generalized Jacobian" in msg
    bent = dataclasses.replace(spinning, phi0=(0.5, 0.0, 0.0, 0.5, 0.0, 0.0), methods=())
    with pytest.raises(InputError) as e:
        bent.validate()
    msg = str(e.value)
    assert "partition" in msg and "wE1" in msg and "det H̃bh^d" in msg and "< 0.01" in msg
    assert bent.start_singularity() == msg and spinning.start_singularity() is None
    bent.validate(check_start=False)  # rlocp info accepts it


# --- the planner names the real trigger ------------------------------------------------------------
def test_planner_message_names_a_sign_change_of_det_H(spinning):
    """With threshold 0 only the sign change of det H̃bh^d can stop the III-C plan: the message says so
    and does not claim that the index reached the threshold."""
    s = dataclasses.replace(spinning.settings_for("task-level"), singularity_threshold=0.0)
    plan = TaskLevelPlanner(s).run(spinning)
    assert plan.status == "singular" and plan.failure_time == pytest.approx(62.1, abs=0.05)
    assert "det H̃bh^d changed sign" in plan.message and "below the threshold" not in plan.message
    assert "at or above the threshold 0" in plan.message


def test_planner_message_names_a_threshold_crossing(spinning):
    """With the default threshold the normalized index falls below 0.01 first: the message says that,
    with a value shown distinct from the threshold, and no sign change."""
    plan = TaskLevelPlanner(spinning.settings_for("task-level")).run(spinning)
    assert "fell below the threshold 0.01" in plan.message and "changed sign" not in plan.message
    shown = float(re.search(r"threshold 0\.01 to ([0-9.e-]+)", plan.message).group(1))
    assert shown < 0.01


# --- the simulator: budget for a failed plan, progress, wall time -----------------------------------
def test_simulation_of_a_failed_plan_is_bounded(spinning):
    """A failed plan gets failed_plan_max_steps; a successful one keeps max_steps."""
    failed = TaskLevelPlanner(spinning.settings_for("task-level")).run(spinning)
    settings = SimulationSettings(failed_plan_max_steps=50)
    sim = simulate(spinning, failed, settings)
    assert not sim.success and sim.status == "simulation-failed"
    assert sim.stats["n_steps"] + sim.stats["n_rejected"] <= 50 and "failed_plan_max_steps" in sim.message
    assert sim.t[-1] < failed.t[-1]
    m = compute_metrics(spinning, failed, sim, 0.0)
    assert m["status"] == "singular" and m["simulation_status"] == "simulation-failed"
    assert m["sim_steps"] == sim.stats["n_steps"] and m["sim_wall_time"] > 0
    stationary = load_problem(PROBLEMS / "stationary.py")
    ok = TaskLevelPlanner(stationary.settings_for("task-level")).run(stationary)
    sim_ok = simulate(stationary, ok, settings)
    assert sim_ok.success and sim_ok.stats["n_steps"] > 50
    with pytest.raises(InputError, match="failed_plan_max_steps"):
        SimulationSettings(failed_plan_max_steps=0).validate()


def test_simulation_progress_lines(spinning):
    """With a log and progress_every = 0, a simulation reports its time as it goes, in order."""
    from rlocp.planners import StrategyAPlanner  # noqa: PLC0415
    plan = StrategyAPlanner(spinning.settings_for("strategy-a")).run(spinning)
    lines: list[str] = []
    sim = simulate(spinning, plan, SimulationSettings(progress_every=0.0), log=lines.append)
    assert sim.success and lines
    times = [float(re.match(r"\[strategy-a\] simulating: t = ([0-9.e+-]+) of 120 s", ln).group(1)) for ln in lines]
    assert times == sorted(times) and 0 < times[-1] <= 120.0


# --- warm starts: no hidden re-run ---------------------------------------------------------------------
@dataclass(frozen=True)
class _WarmSettings:
    method: ClassVar[str] = "test-warm-ocp"
    warm_start: str | None = "test-heuristic"

    def validate(self, problem=None) -> None:
        pass


def _rest_plan(problem, method: str, success: bool = True) -> PlanResult:
    """Two samples at rest at the start pose, 1 s apart."""
    q0, nv, m = problem.q0, problem.robot.nv, len(problem.robot.task_names)
    return PlanResult(method=method, success=success, status="success" if success else "solver-failed",
                      message="at rest", t=np.array([0.0, 1.0]), q=np.array([q0, q0]), v=np.zeros((2, nv)),
                      task_velocities=np.zeros((2, m)), singularity_index=np.ones(2))


class _WarmMethod(Method):
    """Records the warm start it was built with and the initial plan it was given."""

    settings_class = _WarmSettings
    name = "test-warm-ocp"
    calls: list = []

    def run(self, problem, initial_plan=None):
        _WarmMethod.calls.append((self.resolve_settings(problem).warm_start, initial_plan))
        return _rest_plan(problem, self.name)


@dataclass(frozen=True)
class _HeuristicSettings:
    method: ClassVar[str] = "test-heuristic"

    def validate(self, problem=None) -> None:
        pass


class _Heuristic(Method):
    """The warm start of ``test-warm-ocp``: counts its runs."""

    settings_class = _HeuristicSettings
    name = "test-heuristic"
    runs = 0

    def run(self, problem, initial_plan=None):
        _Heuristic.runs += 1
        return _rest_plan(problem, self.name)


def test_a_failed_warm_start_plan_is_not_run_again(monkeypatch, spinning):
    """`ocp` warm-starts from this run's `ocp-reduced`: when that plan failed, the runner says so and
    drops the warm start instead of letting the method run the failed method again inside. A
    warm start that is not among this run's plans is run once, by the runner, and announced once."""
    from rlocp import registry, runner  # noqa: PLC0415
    registry.get_method("task-level")  # load the built-in methods first
    monkeypatch.setitem(registry.METHODS, "test-warm-ocp", _WarmMethod)
    monkeypatch.setitem(registry.METHODS, "test-heuristic", _Heuristic)
    _WarmMethod.calls.clear()
    _Heuristic.runs = 0
    lines: list[str] = []
    failed = _rest_plan(spinning, "test-heuristic", success=False)
    runner.run_method(spinning, "test-warm-ocp", log=lines.append, earlier={"test-heuristic": failed})
    assert _WarmMethod.calls[-1] == (None, None)
    assert any("plan failed" in ln and "does not run test-heuristic again" in ln for ln in lines), lines
    good = _rest_plan(spinning, "test-heuristic")
    runner.run_method(spinning, "test-warm-ocp", log=lines.append, earlier={"test-heuristic": good})
    assert _WarmMethod.calls[-1] == ("test-heuristic", good)
    assert _Heuristic.runs == 0
    lines.clear()
    runner.run_method(spinning, "test-warm-ocp", log=lines.append, earlier={})
    warm, plan = _WarmMethod.calls[-1]
    assert warm == "test-heuristic" and plan.method == "test-heuristic" and _Heuristic.runs == 1
    assert sum("warm start" in ln for ln in lines) == 1, lines
    assert any("running test-heuristic first" in ln for ln in lines), lines


# --- rlocp info names a URDF robot -------------------------------------------------------------------
def test_model_info_names_a_urdf_robot():
    """The URDF robot's name is printed (it was empty), and a robot without one falls back to its model's."""
    from rlocp.model_info import model_info  # noqa: PLC0415
    problem = load_problem(PROBLEMS / "ur5_pair.py")
    assert model_info(problem)["robot"] == problem.robot.name != ""
    unnamed = dataclasses.replace(problem, robot=dataclasses.replace(problem.robot, name=""))
    assert model_info(unnamed)["robot"] not in ("", None)


# --- OCP progress lines: one label per grid, counts that agree ----------------------------------------
@pytest.mark.parametrize("bounds, restoration", [((-10.0, 10.0), False), ((-2.0, -1.0), True)])
def test_progress_lines_are_labelled_per_grid_and_close_with_ipopts_count(bounds, restoration):
    """Rosenbrock with x1² + x2² in the bounds (the second case is infeasible, through Ipopt's
    restoration phase): every line carries the grid's label, the lines count 0, 1, ..., and the
    closing line gives Ipopt's own count, with the number of calls when the two differ."""
    import casadi as ca  # noqa: PLC0415

    from rlocp.ocp.nlp.progress import IterationReporter, finish, rebind, solve_label  # noqa: PLC0415
    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] ** 2 + x[1] ** 2}
    lines: list[str] = []
    rep = IterationReporter("ocp", 2, 1, [bounds[0]], [bounds[1]], 1.0, None, 0.0)
    solver = ca.nlpsol("s", "ipopt", nlp, {"iteration_callback": rep, "print_time": False, "ipopt.sb": "yes",
                                          "ipopt.print_level": 0})
    rebind(rep, solve_label("ocp", 25), 1.0, sink=lines.append)
    solver(x0=[-1.2, 1.0], lbg=bounds[0], ubg=bounds[1])
    st = solver.stats()
    closing = finish(rep, st["return_status"], st["iter_count"])
    assert all(ln.startswith("[ocp, N = 25] ") for ln in lines) and closing == lines[-1]
    counted = [int(re.search(r"iteration (\d+):", ln).group(1)) for ln in lines[:-1]]
    assert counted == list(range(len(counted)))
    assert f"{st['return_status']} after {st['iter_count']} iterations" in closing
    assert (counted[-1] != st["iter_count"]) == restoration
    assert ("calls back" in closing) == restoration and (f"numbered 0 to {counted[-1]}" in closing) == restoration


def test_report_table_says_collision_in_its_success_column():
    """A captured plan that penetrates reads COLLISION in the table's success column, as in the
    summary line; a success reads ok and a failure FAILED."""
    from rlocp.report import COLUMNS  # noqa: PLC0415
    from rlocp.report.html import table_cells  # noqa: PLC0415
    col = [k for k, _, _ in COLUMNS].index("success")
    assert table_cells({"success": False, "status": "collision"})[col] == "COLLISION"
    assert table_cells({"success": True, "status": "success"})[col] == "ok"
    assert table_cells({"success": False, "status": "singular"})[col] == "FAILED"
