"""The OCP settings' three parts (formulation, ``solver``, ``build``): the old flat fields are refused in
one line that names their new place, in Python, in a problem file and through the CLI; the nested
parts validate themselves; the split changes no default."""

from __future__ import annotations

import dataclasses

import pytest

from rlocp import InputError, load_problem
from rlocp.ocp import BuildSettings, OcpReducedSettings, OcpSettings, SolverSettings

from conftest import PROBLEMS, assert_one_line_error, run_cli

#: Every field that moved out of OcpSettings, and its new place.
MOVED = {"ipopt_options": "solver", "warm_start": "solver", "coarse_N": "solver", "retry": "solver",
         "time_budget": "solver", "derivatives": "build", "expand": "build", "compiled": "build",
         "compiler_flags": "build", "threads": "build",
         "restarts": "solver", "restart_seed": "solver"}  # new, never flat, named at their place too


@pytest.mark.parametrize("cls", [OcpSettings, OcpReducedSettings])
@pytest.mark.parametrize("name", sorted(MOVED))
def test_a_flat_field_names_its_new_place(cls, name):
    with pytest.raises(InputError) as exc:
        cls(**{name: None})
    msg = str(exc.value)
    assert msg == f"{cls.__name__} has no field {name!r}: it is {cls.__name__}.{MOVED[name]}.{name} now"
    with pytest.raises(InputError, match=f"{MOVED[name]}.{name} now"):
        dataclasses.replace(cls(), **{name: None})


def test_the_moved_fields_are_those_of_the_nested_settings():
    nested = {f.name: "solver" for f in dataclasses.fields(SolverSettings)}
    nested.update({f.name: "build" for f in dataclasses.fields(BuildSettings)})
    assert nested == MOVED
    assert not set(MOVED) & {f.name for f in dataclasses.fields(OcpSettings)}


def test_an_unknown_field_is_one_line():
    for cls in (OcpSettings, SolverSettings, BuildSettings):
        with pytest.raises(InputError, match=f"^{cls.__name__} has no field 'colour'$"):
            cls(colour=1)


def test_each_method_keeps_its_warm_start_default():
    """``SolverSettings()`` stands for the method's own warm start, so giving other solver settings
    does not drop ``ocp``'s start from ``ocp-reduced``."""
    assert OcpSettings().solver.warm_start == "ocp-reduced"
    assert OcpReducedSettings().solver.warm_start is None
    assert OcpSettings(solver=SolverSettings(retry=False)).solver.warm_start == "ocp-reduced"
    assert OcpSettings(solver=SolverSettings(warm_start=None)).solver.warm_start is None
    assert OcpSettings(solver=SolverSettings(warm_start="task-level")).solver.warm_start == "task-level"
    assert OcpSettings() == OcpSettings(solver=SolverSettings(), build=BuildSettings())


@pytest.mark.parametrize("settings, needle", [
    (OcpSettings(solver=SolverSettings(time_budget=0.0)), "ocp settings: solver.time_budget must be positive"),
    (OcpReducedSettings(solver=SolverSettings(coarse_N=1)), "ocp-reduced settings: solver.coarse_N"),
    (OcpSettings(solver=SolverSettings(warm_start="ocp")), "solver.warm_start names ocp itself"),
    (OcpSettings(build=BuildSettings(derivatives="finite")), "ocp settings: build.derivatives"),
    (OcpSettings(build=BuildSettings(threads=0)), "ocp settings: build.threads"),
    (OcpSettings(solver=BuildSettings()), "solver must be SolverSettings"),
])
def test_the_nested_settings_validate_in_one_line(settings, needle):
    with pytest.raises(InputError) as exc:
        settings.validate()
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_a_flat_style_problem_file_is_one_line(tmp_path):
    """A problem file written before the split: one line through load_problem and the CLI (exit 2)."""
    src = tmp_path / "flat.py"
    src.write_text("from dataclasses import replace\n"
                   "from rlocp import load_problem\n"
                   "from rlocp.ocp import OcpReducedSettings\n"
                   f"problem = replace(load_problem({str(PROBLEMS / 'spinning.py')!r}),\n"
                   "                  methods=(OcpReducedSettings(N=10, ipopt_options={'max_iter': 5}),))\n")
    want = "OcpReducedSettings has no field 'ipopt_options': it is OcpReducedSettings.solver.ipopt_options now"
    with pytest.raises(InputError) as exc:
        load_problem(src)
    assert str(exc.value) == f"{src}: {want}"
    r = run_cli("info", str(src))
    assert_one_line_error(r, want)


def test_one_solve_validates_each_methods_settings_once(monkeypatch, tmp_path):
    """Loading a problem and solving it (the runner's check before any method runs, each method's
    run, ``ocp``'s warm start from this run's ``ocp-reduced``, the grid continuation's coarser grid)
    validates each method's settings once: it was four times (issue 29)."""
    from collections import Counter

    from rlocp import runner
    from rlocp.planners import TaskLevelSettings
    base = load_problem(PROBLEMS / "stationary.py")
    calls: Counter = Counter()
    for cls in (OcpSettings, TaskLevelSettings):
        real = cls.validate
        monkeypatch.setattr(cls, "validate", lambda self, problem=None, _real=real: (
            calls.update([self.method]), _real(self, problem))[1])
    tiny = dict(N=6, substeps=1, build=BuildSettings(compiled=False),
                solver=SolverSettings(coarse_N=3, ipopt_options={"max_iter": 30}, retry=False))
    problem = dataclasses.replace(base, methods=base.methods + (OcpReducedSettings(**tiny), OcpSettings(**tiny)))
    problem.validate()  # as load_problem does: the configured methods (task-level and the OCPs)
    runner.solve(PROBLEMS / "stationary.py", problem, ["task-level", "ocp-reduced", "ocp"], tmp_path / "out",
                 figures=False, log=lambda _line: None)
    assert dict(calls) == {"task-level": 1, "ocp-reduced": 1, "ocp": 1}
