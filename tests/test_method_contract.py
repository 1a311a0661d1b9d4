"""One method contract and one warm-start resolution (issue 13, item 6).

Every registered class is a :class:`rlocp.method.Method`; ``X(None)`` resolves its settings the same
way for every method (the problem's, else the defaults); a wrong settings type is one line; a warm
start is resolved, run and announced once, and an unusable one falls back to the interpolation
through one specific exception.
"""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from rlocp import InputError, PlanResult, load_problem, registry
from rlocp.errors import WarmStartUnavailable
from rlocp.method import Method
from rlocp.ocp import BuildSettings, FullOcp, OcpReducedSettings, OcpSettings, ReducedOcp, SolverSettings
from rlocp.ocp.nlp.progress import report_progress
from rlocp.registry import get_method, resolve_warm_start

from conftest import PROBLEMS, run_cli

#: Small, fast OCP settings: the test checks which settings ran, not the optimum.
TINY_SOLVER = SolverSettings(coarse_N=None, ipopt_options={"max_iter": 2}, retry=False)
TINY_OCP = dict(N=4, substeps=1, solver=TINY_SOLVER, build=BuildSettings(compiled=False))

#: Coarse planner settings (a fast plan; its accuracy does not matter here).
COARSE = dict(sample_dt=0.5, step=0.5)

#: For each registered method: a problem file that configures it and the change that marks the
#: problem's settings, so that the plan shows which settings it ran with.
CONFIGURED = {
    "task-level": ("stationary.py", COARSE),
    "strategy-a": ("spinning.py", COARSE),
    "strategy-b": ("intermediate.py", COARSE),
    "strategy-c": ("hybrid.py", COARSE),
    "ocp-reduced": ("stationary.py", TINY_OCP),
    "ocp": ("stationary.py", dict(TINY_OCP, solver=dataclasses.replace(TINY_SOLVER, warm_start=None))),
}


def _configure(problem, settings):
    """``problem`` with ``settings`` in place of its own for that method."""
    others = tuple(m for m in problem.methods if m.method != settings.method)
    return dataclasses.replace(problem, methods=others + (settings,))


def _rest_plan(problem, method: str, success: bool = True) -> PlanResult:
    """At rest at the start pose over [0, T]; a failed one says "made to fail"."""
    q0, nv, m = problem.q0, problem.robot.nv, len(problem.robot.task_names)
    return PlanResult(method=method, success=success, status="success" if success else "singular",
                      message="at rest" if success else "made to fail", t=np.array([0.0, problem.T]),
                      q=np.array([q0, q0]), v=np.zeros((2, nv)), task_velocities=np.zeros((2, m)),
                      singularity_index=np.ones(2))


def test_every_registered_method_is_a_method_and_is_listed_here():
    get_method("task-level")  # load the built-in methods
    assert set(registry.METHODS) == set(CONFIGURED)
    for name, cls in registry.METHODS.items():
        assert issubclass(cls, Method) and cls.name == name
        assert cls.settings_class.method == name


def test_the_registry_takes_only_methods():
    with pytest.raises(TypeError, match="Method"):
        registry.register("test-not-a-method")(type("NotAMethod", (), {}))
    assert "test-not-a-method" not in registry.METHODS
    with pytest.raises(InputError) as exc:
        get_method(dict)
    assert "\n" not in str(exc.value) and "not a method class" in str(exc.value)


@pytest.mark.parametrize("name", sorted(CONFIGURED))
def test_none_settings_are_the_problems_for_every_method(name):
    """``X(None)`` on a problem that configures X runs with the problem's settings (OcpMethod(None)
    used to take the dataclass defaults, Planner(None) the problem's)."""
    path, marker = CONFIGURED[name]
    problem = load_problem(PROBLEMS / path)
    cls = get_method(name)
    own = dataclasses.replace(cls(None).resolve_settings(problem), **marker)
    problem = _configure(problem, own)
    assert cls(None).resolve_settings(problem) is own
    assert cls(own).resolve_settings(problem) is own
    plan = cls(None).run(problem)
    if isinstance(own, OcpSettings):
        assert plan.stats.N == own.N == 4
    else:
        assert plan.stats.sample_dt == own.sample_dt == 0.5
        assert np.allclose(np.diff(plan.t[:3]), 0.5)


@pytest.mark.parametrize("name", sorted(CONFIGURED))
def test_without_configured_settings_a_method_resolves_its_defaults(name):
    problem = load_problem(PROBLEMS / "stationary.py")
    problem = dataclasses.replace(problem, methods=())
    cls = get_method(name)
    assert cls(None).resolve_settings(problem) == cls.default_settings(problem)


@pytest.mark.parametrize("name", sorted(CONFIGURED))
def test_a_wrong_settings_type_is_one_line(name):
    cls = get_method(name)
    others = [get_method(n).settings_class for n in CONFIGURED if get_method(n).settings_class is not cls.settings_class]
    for wrong in [object()] + [s() for s in others]:
        with pytest.raises(InputError) as exc:
            cls(wrong)
        msg = str(exc.value)
        assert "\n" not in msg and cls.settings_class.__name__ in msg and type(wrong).__name__ in msg


# --- warm starts --------------------------------------------------------------------------------
@pytest.mark.parametrize("warm, needle", [("strategy-z", "strategy-z"), ("ocp", "itself")])
def test_an_unknown_or_self_warm_start_is_one_line(warm, needle):
    problem = load_problem(PROBLEMS / "stationary.py")
    with pytest.raises(InputError) as exc:
        OcpSettings(solver=SolverSettings(warm_start=warm)).validate(problem)
    msg = str(exc.value)
    assert "\n" not in msg and "warm_start" in msg and needle in msg


def test_an_unusable_initial_plan_falls_back_to_the_interpolation():
    """A failed plan raises WarmStartUnavailable where it is found unusable; the OCP then starts
    from the interpolation and says so in its result."""
    from rlocp.ocp.transcription.guess import plan_guess  # noqa: PLC0415
    from rlocp.ocp.formulation.formulation import Formulation  # noqa: PLC0415
    problem = load_problem(PROBLEMS / "stationary.py")
    st = OcpReducedSettings(**TINY_OCP)
    failed = _rest_plan(problem, "task-level", success=False)
    with pytest.raises(WarmStartUnavailable, match="made to fail"):
        plan_guess(Formulation(problem, st), np.linspace(0.0, problem.T, st.N + 1), failed)
    plan = ReducedOcp(st).run(problem, initial_plan=failed)
    assert plan.stats.warm_start == "interpolation"
    assert "initial plan unusable (task-level failed: made to fail); used the interpolation" in plan.message


def test_a_warm_start_the_ocp_runs_itself_is_announced_once():
    problem = load_problem(PROBLEMS / "stationary.py")
    reduced = OcpReducedSettings(N=4, substeps=1, solver=SolverSettings(coarse_N=None),  # converges: a usable plan
                                 build=BuildSettings(compiled=False))
    problem = _configure(_configure(problem, reduced), OcpSettings(**TINY_OCP))
    lines: list[str] = []
    with report_progress(lines.append, every=1e9):
        plan = FullOcp(None).run(problem)
    assert plan.stats.warm_start == "ocp-reduced" and plan.stats.N == 4
    warm = [ln for ln in lines if "warm start" in ln]
    assert len(warm) == 1 and "running ocp-reduced first" in warm[0], lines


def test_resolve_warm_start_uses_this_runs_plan_without_running_again(monkeypatch):
    problem = load_problem(PROBLEMS / "stationary.py")
    earlier = _rest_plan(problem, "task-level")
    st = OcpSettings(solver=SolverSettings(warm_start="task-level"))
    monkeypatch.setattr(get_method("task-level"), "run", lambda *a, **k: pytest.fail("ran task-level again"))
    lines: list[str] = []
    plan, out = resolve_warm_start(problem, "ocp", st, {"task-level": earlier}, lines.append)
    assert plan is earlier and out is st and lines == ["[ocp] warm start from this run's task-level plan"]
    none = OcpSettings(solver=SolverSettings(warm_start=None))
    assert resolve_warm_start(problem, "ocp", none, {}, lines.append) == (None, none)


def test_solve_announces_the_warm_start_once(tmp_path):
    """`rlocp solve --methods ocp`: ocp runs ocp-reduced first, and the log says so once (it said so
    twice, once from the runner and once from the OCP's guess)."""
    problem_file = tmp_path / "warm.py"
    problem_file.write_text(textwrap.dedent(f"""\
        import dataclasses
        from rlocp.ocp import OcpReducedSettings, OcpSettings, SolverSettings
        from rlocp.problem import load_problem

        base = load_problem({str(PROBLEMS / "stationary.py")!r})
        small = dict(N=6, substeps=2, solver=SolverSettings(coarse_N=None))
        problem = dataclasses.replace(base, name="warm-once",
                                      methods=(OcpReducedSettings(**small), OcpSettings(**small)))
        """))
    proc = run_cli("solve", str(problem_file), "--methods", "ocp", "--out", str(tmp_path / "out"), "--no-figures",
                   env_extra={"RLOCP_COMPILE": "0"})
    assert proc.returncode in (0, 3), proc.stderr
    warm = [ln for ln in proc.stdout.splitlines() if "warm start" in ln]
    assert len(warm) == 1 and "running ocp-reduced first" in warm[0], proc.stdout
    assert (tmp_path / "out" / "run.json").is_file()


@pytest.mark.parametrize("first_grid_converges", [True, False])
@pytest.mark.parametrize("problem_file", ["stationary.py", "ur5_pair.py"])
def test_the_grid_continuation_builds_one_interpolation(monkeypatch, problem_file, first_grid_converges):
    """From no plan, ``N > coarse_N``: the first grid's interpolation is the only one (one IK),
    unless that grid fails; then the run starts from the interpolation at N, and says so. On the
    planar model and on the dual UR5."""
    import rlocp.ocp.transcription.guess as guess_module
    problem = load_problem(PROBLEMS / problem_file)
    iterations = {} if first_grid_converges else {"max_iter": 2}
    st = OcpReducedSettings(N=8, substeps=1, build=BuildSettings(compiled=False),
                            solver=SolverSettings(coarse_N=4, warm_start=None, ipopt_options=iterations, retry=False))
    calls = []
    real = guess_module.terminal_joint_angles
    monkeypatch.setattr(guess_module, "terminal_joint_angles", lambda fns: calls.append(fns.settings.N) or real(fns))
    plan = ReducedOcp(st).run(problem)
    assert [r["N"] for r in plan.stats.continuation] == [4]
    # the coarser grid's build is recorded, and the report's build column adds it to the final grid's
    from rlocp.report.tables import time_cells
    rec = plan.stats.continuation[0]
    assert rec["t_solver_build"] > 0 and rec["t_template"] >= 0
    build = plan.stats.t_solver_build + plan.stats.t_template + rec["t_solver_build"] + rec["t_template"]
    assert float(time_cells({"wall_time": 1e3}, plan.stats)[0]) == pytest.approx(build, abs=0.006)
    if first_grid_converges:
        assert plan.success and calls == [4], calls
        assert plan.stats.warm_start == "grid-continuation"
        assert plan.stats.mu_init == 1e-5  # from its own optimum on the coarser grid (REFINE_IPOPT_OPTIONS)
        again = ReducedOcp(dataclasses.replace(st, N=12, solver=dataclasses.replace(st.solver, coarse_N=None))).run(
            problem, initial_plan=plan)
        assert again.stats.warm_start == "ocp-reduced" and again.stats.mu_init == 1e-5
        mine = ReducedOcp(dataclasses.replace(st, N=12, solver=dataclasses.replace(
            st.solver, coarse_N=None, ipopt_options={"mu_init": 1e-3})))
        assert mine.run(problem, initial_plan=plan).stats.mu_init == 1e-3  # the settings win
        full = FullOcp(OcpSettings(N=8, substeps=1, build=BuildSettings(compiled=False),
                                   solver=SolverSettings(warm_start=None, ipopt_options={"max_iter": 2}, retry=False)))
        assert full.run(problem, initial_plan=plan).stats.mu_init == 1e-4  # another method's plan
    else:
        assert calls == [4, 8], calls
        assert plan.stats.warm_start == "interpolation" and plan.stats.mu_init is None
        assert "grid continuation failed at N = 4; started from the interpolation" in plan.message
