"""The runtime configuration (rlocp/runtime.py): the environment read in one module, once per
process, bad values refused in one line (in Python and through the CLI), and handed to the OCP
build explicitly."""

from __future__ import annotations

import re

import pytest

from rlocp.errors import InputError
from rlocp.ocp import BuildSettings
from rlocp.runtime import MAX_THREADS, RuntimeConfig, current

from conftest import PROBLEMS, ROOT, assert_one_line_error, run_cli


def test_the_environment_is_read_in_one_module():
    """``os.environ`` and ``os.getenv`` appear in rlocp/runtime.py only."""
    readers = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "rlocp").rglob("*.py")
                     if re.search(r"\bos\.(environ|getenv)\b|\bgetenv\(", p.read_text()))
    assert readers == ["rlocp/runtime.py"], readers


def test_an_empty_environment_is_the_default():
    assert RuntimeConfig.from_environment({}) == RuntimeConfig()
    rt = RuntimeConfig()
    assert rt.compiles(True) and rt.compiles(False) and 1 <= rt.default_threads() <= MAX_THREADS


def test_each_variable_reaches_its_field(tmp_path):
    env = {"RLOCP_COMPILE": " Planar ", "RLOCP_THREADS": "3", "RLOCP_CACHE_DIR": str(tmp_path / "c"),
           "XDG_CACHE_HOME": str(tmp_path / "x"), "CC": "no-such-cc", "RLOCP_COMPILER_FLAGS": " -O1 "}
    rt = RuntimeConfig.from_environment(env)
    assert rt == RuntimeConfig(compile="planar", threads=3, cache_dir=str(tmp_path / "c"),
                               xdg_cache_home=str(tmp_path / "x"), cc="no-such-cc", compiler_flags="-O1")
    assert rt.compiles(True) and not rt.compiles(False) and rt.default_threads() == 3
    assert rt.cache_folder() == tmp_path / "c" and rt.compiler() is None
    assert RuntimeConfig.from_environment({"RLOCP_COMPILE": "off"}).compile == "none"
    assert RuntimeConfig.from_environment({"RLOCP_COMPILER_FLAGS": "  "}).compiler_flags is None


@pytest.mark.parametrize("env, needle", [
    ({"RLOCP_COMPILE": "sometimes"}, "RLOCP_COMPILE must be 0, planar or 1, got 'sometimes'"),
    ({"RLOCP_THREADS": "two"}, "RLOCP_THREADS must be a positive integer, got 'two'"),
    ({"RLOCP_THREADS": "0"}, "RLOCP_THREADS must be a positive integer, got 0"),
    ({"RLOCP_THREADS": "-2"}, "RLOCP_THREADS must be a positive integer, got -2"),
])
def test_a_bad_value_is_one_line(env, needle):
    with pytest.raises(InputError) as exc:
        RuntimeConfig.from_environment(env)
    assert str(exc.value) == needle


def test_a_bad_value_stops_the_cli_in_one_line(tmp_path):
    r = run_cli("solve", str(PROBLEMS / "stationary.py"), "--methods", "task-level", "--no-figures",
                "--out", str(tmp_path / "out"), env_extra={"RLOCP_THREADS": "many"})
    assert_one_line_error(r, "RLOCP_THREADS must be a positive integer")
    assert not (tmp_path / "out").exists()


def test_the_process_reads_it_once():
    assert current() is current()


def test_the_build_settings_take_the_configuration_they_are_given():
    """What BuildSettings leave open comes from the configuration passed in, not the process's."""
    from rlocp.problem import load_problem
    p = load_problem(PROBLEMS / "spinning.py")
    off, on = RuntimeConfig(compile="none", threads=2, compiler_flags="-O1"), RuntimeConfig(compile="all")
    assert not BuildSettings().use_compiled(p, off) and BuildSettings().use_compiled(p, on)
    assert BuildSettings(compiled=True).use_compiled(p, off)
    assert BuildSettings().use_threads(off) == 2 and BuildSettings(threads=1).use_threads(off) == 1
    assert BuildSettings().use_flags(off) == "-O1" and BuildSettings(compiler_flags="-O3").use_flags(off) == "-O3"


def test_an_ocp_solves_with_the_configuration_it_is_given(tmp_path):
    """``ReducedOcp(settings, runtime=...)``: with compiling off in the configuration, the solve is
    interpreted whatever this process's environment says; nothing is written to its cache."""
    from rlocp.ocp import OcpReducedSettings, ReducedOcp, SolverSettings
    from rlocp.problem import load_problem
    p = load_problem(PROBLEMS / "spinning.py")
    st = OcpReducedSettings(N=4, substeps=1, solver=SolverSettings(coarse_N=None, ipopt_options={"max_iter": 3},
                                                                  retry=False), between_node_rounds=0)
    rt = RuntimeConfig(compile="none", threads=1, cache_dir=str(tmp_path / "cache"))
    plan = ReducedOcp(st, runtime=rt).run(p)
    assert plan.stats.compiled is False and plan.stats.solver_cache == "off" and plan.stats.threads == 1
    assert not (tmp_path / "cache").exists()
