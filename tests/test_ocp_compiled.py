"""Issue 10: the parametrized NLP template, its compiled solver and the on-disk cache.

Small grids (N = 8, two pieces) keep the compile times of these tests to seconds. The small
spinning library is compiled once for the module (:func:`compiled_once`, the cache's miss); a
test that needs it copies that entry into a cache folder of its own (:func:`warm_cache`), so no
test sees another's entries and the session cache of ``conftest.py`` hides no miss.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rlocp.ocp import BuildSettings, OcpReducedSettings, OcpSettings, FullOcp, ReducedOcp, SolverSettings
from rlocp.ocp.nlp.compiled import OPTIMIZE_UP_TO, CompileWarning, cache_dir, resolve_flags, stage_instructions
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.nlp.template import clear_templates
from rlocp import load_problem
from rlocp.runtime import RuntimeConfig

from conftest import PROBLEMS

NO_GUESS = SolverSettings(coarse_N=None, warm_start=None)
SMALL = dict(N=8, substeps=2, solver=NO_GUESS)
#: A smaller structure still (no singularity bounds), for the test that compiles in two processes.
TINY = dict(N=4, substeps=1, solver=NO_GUESS, singularity_bound=False, gjm_bound=False)


def solve_and_print_cache(settings: dict) -> str:
    """Python code for a new process: a small compiled solve of spinning.py with ``settings``,
    which prints how the solver was obtained."""
    return ("from dataclasses import replace\n"
            "from rlocp.problem import load_problem\n"
            "from rlocp.ocp import BuildSettings, ReducedOcp, OcpReducedSettings, SolverSettings\n"
            f"p = load_problem({str(PROBLEMS / 'spinning.py')!r})\n"
            f"s = replace(OcpReducedSettings(), build=BuildSettings(compiled=True), **{settings!r})\n"
            "print(ReducedOcp(s).run(p).stats.solver_cache)\n")


def at(folder, **changes) -> RuntimeConfig:
    """The runtime configuration of solves that cache in ``folder``: one thread, the compiler on
    PATH and the automatic flags, as users get them (``changes`` override them)."""
    return RuntimeConfig(cache_dir=str(folder), threads=1, **changes)


def subprocess_env(folder) -> dict:
    """The environment of a new process that caches in ``folder``, with the automatic flags and the
    compiler on PATH (without the test session's ``RLOCP_COMPILER_FLAGS``, tests/conftest.py)."""
    env = {k: v for k, v in os.environ.items() if k not in ("CC", "RLOCP_COMPILER_FLAGS")}
    return dict(env, RLOCP_CACHE_DIR=str(folder))


@pytest.fixture()
def cache(tmp_path):
    """A fresh cache folder (pass :func:`at` of it to the solves) and no templates kept from
    earlier tests."""
    folder = tmp_path / "cache"
    clear_templates()
    yield folder
    clear_templates()


@pytest.fixture(scope="module")
def spinning():
    return load_problem(PROBLEMS / "spinning.py")


@pytest.fixture(scope="module")
def compiled_once(tmp_path_factory, spinning):
    """``(folder, plan)``: the small spinning library compiled into an empty cache folder, and
    the plan of that first (missing) solve."""
    folder = tmp_path_factory.mktemp("compiled") / "cache"
    clear_templates()
    plan = solve(spinning, runtime=at(folder), compiled=True)  # the automatic flags, as users get them
    clear_templates()
    return folder, plan


@pytest.fixture()
def warm_cache(cache, compiled_once):
    """A cache folder of this test's own that holds a copy of :func:`compiled_once`'s entry."""
    shutil.copytree(compiled_once[0], cache)
    return cache


def rotated_target(problem, angle: float, spin: float, T: float):
    """``problem`` with its grapple points turned by ``angle`` (rad) about the centre, another
    spin rate (rad/s) and capture time (s)."""
    c = np.asarray(problem.target.center)
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    pts = tuple(tuple(c + R @ (np.asarray(p) - c)) for p in problem.target.grapple_points)
    return replace(problem, target=replace(problem.target, grapple_points=pts, spin=spin), T=T)


def solve(problem, cls=ReducedOcp, runtime=None, **build):
    """``cls`` on ``problem`` at :data:`SMALL` with the build settings ``build`` and ``runtime``."""
    settings = replace(cls.settings_class(), **SMALL, build=BuildSettings(**build))
    return cls(settings, runtime=runtime).run(problem)


def test_cache_dir_follows_the_environment(tmp_path):
    both = {"RLOCP_CACHE_DIR": str(tmp_path / "x"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert cache_dir(RuntimeConfig.from_environment(both)) == tmp_path / "x"
    assert cache_dir(RuntimeConfig.from_environment({"XDG_CACHE_HOME": str(tmp_path / "xdg")})) == \
        tmp_path / "xdg" / "rlocp"
    assert cache_dir(RuntimeConfig.from_environment({})) == Path.home() / ".cache" / "rlocp"


def test_a_miss_compiles_one_entry(compiled_once):
    folder, first = compiled_once
    assert first.success, first.message
    assert first.stats.compiled and first.stats.solver_cache == "miss"
    assert first.stats.t_compile > 0
    assert first.stats.compiler_flags == "-O2"  # the planar model's stage Functions are small
    entries = [p for p in folder.iterdir() if p.is_dir()]
    assert len(entries) == 1 and (entries[0] / "nlp.so").is_file() and (entries[0] / "meta.json").is_file()


def test_a_new_template_hits_the_cache(warm_cache, spinning, compiled_once):
    """As a new process would: the template is built again and the library loaded."""
    second = solve(spinning, runtime=at(warm_cache), compiled=True)
    assert second.stats.solver_cache == "hit" and second.stats.t_compile is None
    np.testing.assert_array_equal(second.q, compiled_once[1].q)


def test_a_corrupt_entry_is_rebuilt(warm_cache, spinning, compiled_once):
    entry, = [p for p in warm_cache.iterdir() if p.is_dir()]
    lib = entry / "nlp.so"
    lib.write_bytes(b"not a shared library" + lib.read_bytes()[:100])
    third = solve(spinning, runtime=at(warm_cache), compiled=True)
    assert third.stats.solver_cache == "rebuilt", third.stats.solver_cache
    assert third.success
    np.testing.assert_allclose(third.q, compiled_once[1].q, atol=1e-10)
    assert (entry / "nlp.so").stat().st_size > 1000


def test_second_process_hits_the_cache(warm_cache):
    """The cache key (the serialized NLP's hash) is the same in a new process."""
    # run outside the checkout: ``python -c`` puts the working folder first on sys.path, and the
    # checkout's rlocp has no compiled bridge in a non-editable install
    out = subprocess.run([sys.executable, "-c", solve_and_print_cache(SMALL)], capture_output=True, text=True,
                         timeout=600, env=subprocess_env(warm_cache), cwd=str(warm_cache))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "hit"


def test_compiled_and_interpreted_solvers_agree(cache, spinning, compiled_once):
    """The compiled library evaluates the same MX graph as the interpreted MX solver (same
    iterates up to round-off); the SX-expanded solver takes another path to the same optimum."""
    a = compiled_once[1]
    b = solve(spinning, compiled=False, expand=False)
    c = solve(spinning, compiled=False, expand=True)
    assert a.success and b.success and c.success
    assert a.stats.iterations == b.stats.iterations
    np.testing.assert_allclose(a.stats.objective, b.stats.objective, rtol=1e-8)
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)
    np.testing.assert_allclose(a.stats.objective, c.stats.objective, rtol=1e-5)


def test_no_compiler_falls_back_with_one_warning(cache, spinning):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = solve(spinning, runtime=at(cache, cc=str(cache / "no-such-compiler")), compiled=True)
    mine = [w for w in caught if issubclass(w.category, CompileWarning)]
    assert len(mine) == 1 and "no C compiler" in str(mine[0].message)
    assert plan.success and plan.stats.compiled is False and plan.stats.solver_cache == "no-compiler"


def test_failing_compiler_falls_back_and_leaves_no_entry(cache, spinning, tmp_path):
    cc = tmp_path / "bad-cc"
    cc.write_text("#!/bin/sh\necho 'bad-cc: internal error' >&2\nexit 1\n")
    cc.chmod(cc.stat().st_mode | stat.S_IXUSR)
    with pytest.warns(CompileWarning, match="compiling the OCP failed"):
        plan = solve(spinning, runtime=at(cache, cc=str(cc)), compiled=True)
    assert plan.success and plan.stats.solver_cache == "compile-failed"
    assert not any(p.is_dir() and (p / "nlp.so").exists() for p in cache.iterdir()) if cache.exists() else True


@pytest.mark.parametrize("cls", [ReducedOcp, FullOcp])
def test_one_built_solver_serves_two_targets(warm_cache, spinning, cls):
    """One template and compiled library solve two targets (other grapple points, spin and T);
    each plan equals that of a solver built for its target alone (interpreted MX: the SX-expanded
    solver may take another path to another local optimum). ``ocp`` starts from the reduced plan
    of each target."""
    variants = [rotated_target(spinning, 0.0, 0.02, 120.0), rotated_target(spinning, 0.15, 0.03, 100.0)]
    starts = [solve(v, ReducedOcp, at(warm_cache), compiled=True) if cls is FullOcp else None for v in variants]

    def run(v, start, **kw):
        st = replace(cls.settings_class(), **SMALL, build=BuildSettings(**kw))
        return cls(st, runtime=at(warm_cache)).run(v, initial_plan=start)

    shared = [run(v, s0, compiled=True) for v, s0 in zip(variants, starts)]
    assert not shared[0].stats.template_reused and shared[1].stats.template_reused
    assert shared[1].stats.solver_cache == "process"
    for v, s0, plan in zip(variants, starts, shared):
        clear_templates()
        alone = run(v, s0, compiled=False, expand=False)
        assert plan.success and alone.success, (plan.message, alone.message)
        np.testing.assert_allclose(plan.stats.objective, alone.stats.objective, rtol=1e-6)
        np.testing.assert_allclose(plan.q, alone.q, atol=1e-6)
        assert abs(plan.t[-1] - v.T) < 1e-9
    # the two targets really differ
    assert abs(shared[0].stats.objective - shared[1].stats.objective) > 1e-3 * shared[0].stats.objective


def test_node_parameters_carry_the_target_pose(spinning):
    """The node parameters hold the target's pose at each node time (a rotating frame)."""
    fns = Formulation(spinning, OcpSettings(**SMALL))
    t = np.linspace(0.0, spinning.T, 5)
    vals = fns.node_values(t)
    for j, tj in enumerate(t):
        c, R = spinning.target.pose(tj)
        node = fns.node_layout.views(vals[:, j])
        np.testing.assert_allclose(node["centre"][:2, 0], c)
        np.testing.assert_allclose(node["rotation"], R)


def test_spatial_problem_through_the_compiled_path(cache):
    """The UR5 pair through compiled code (a coarse grid, without the singularity bounds: their
    stage Hessians alone took 103 s of gcc, too long for CI;
    docs/notes/ocp-measurements.md, "Stage-wise derivatives"): the library's solve
    equals the interpreted solve of the same stage-wise derivatives, iteration for iteration, and a
    second template loads the library from the cache."""
    p = load_problem(PROBLEMS / "ur5_pair.py")
    st = replace(OcpReducedSettings(), N=4, substeps=1, solver=NO_GUESS, singularity_bound=False, gjm_bound=False)
    a = ReducedOcp(replace(st, build=BuildSettings(compiled=True)), runtime=at(cache)).run(p)
    assert a.stats.compiled and a.stats.solver_cache == "miss"
    assert a.stats.compiler_flags == "-O0"  # the automatic flags: a spatial arm's stages are large
    b = ReducedOcp(replace(st, build=BuildSettings(compiled=False, expand=False))).run(p)
    assert a.success and b.success, (a.message, b.message)
    assert a.stats.iterations == b.stats.iterations
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)
    clear_templates()
    c = ReducedOcp(replace(st, build=BuildSettings(compiled=True)), runtime=at(cache)).run(p)
    assert c.stats.solver_cache == "hit"
    np.testing.assert_array_equal(c.q, a.q)


def test_two_processes_compile_one_library(cache, spinning):
    """Two processes that need the same library at once: one compiles it, the other waits for it
    and loads it (a sweep's workers)."""
    code = solve_and_print_cache(TINY)
    env = subprocess_env(cache)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env, cwd=str(cache.parent)) for _ in range(2)]
    outs = [p.communicate(timeout=900) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in outs]
    states = sorted(o[0].strip().splitlines()[-1] for o in outs)
    assert states == ["hit", "miss"], states


def test_one_built_solver_serves_two_spatial_targets(cache):
    """The UR5 pair: one template solves two targets (another spin vector and T); each plan
    equals that of a solver built for its target alone (coarse grid, no singularity bounds,
    interpreted MX, so the test builds in seconds)."""
    p = load_problem(PROBLEMS / "ur5_pair.py")
    spin = np.asarray(p.target.spin)
    variants = [p, replace(p, target=replace(p.target, spin=tuple(1.5 * spin)), T=50.0)]
    st = replace(OcpReducedSettings(), N=4, substeps=1, solver=NO_GUESS, singularity_bound=False,
                 gjm_bound=False, build=BuildSettings(compiled=False, expand=False))
    shared = [ReducedOcp(st).run(v) for v in variants]
    assert not shared[0].stats.template_reused and shared[1].stats.template_reused
    for v, plan in zip(variants, shared):
        clear_templates()
        alone = ReducedOcp(st).run(v)
        assert plan.success and alone.success, (plan.message, alone.message)
        np.testing.assert_allclose(plan.stats.objective, alone.stats.objective, rtol=1e-6)
        np.testing.assert_allclose(plan.q, alone.q, atol=1e-6)
    assert abs(shared[0].stats.objective - shared[1].stats.objective) > 1e-3 * shared[0].stats.objective


def test_the_template_cache_drops_the_least_recently_used(spinning, monkeypatch):
    """With room for two templates, a third drops the least recently used one; a hit counts as a
    use. One of them is the dual UR5's."""
    import rlocp.ocp.nlp.template as template
    monkeypatch.setattr(template, "MAX_TEMPLATES", 2)
    clear_templates()
    ur5 = load_problem(PROBLEMS / "ur5_pair.py")

    def get(problem, N):
        st = OcpReducedSettings(N=N, solver=SolverSettings(coarse_N=None))
        return ReducedOcp(st).template(Formulation(problem, st))

    a, reused = get(spinning, 3)
    assert not reused
    b, reused = get(ur5, 3)
    assert not reused
    again, reused = get(spinning, 3)  # a hit: spinning is now the most recent
    assert reused and again is a
    get(spinning, 4)                  # a third: drops the UR5's, the least recently used
    assert len(template._TEMPLATES) == 2
    assert get(spinning, 3) == (a, True)
    b2, reused = get(ur5, 3)
    assert not reused and b2 is not b
    assert len(template._TEMPLATES) == 2
    clear_templates()


def test_the_default_compiles_every_robot_as_the_environment_allows(spinning):
    """``compiled=None``: every robot unless ``RLOCP_COMPILE`` says 0 (none) or planar (the
    planar ones); an explicit setting wins, and an unknown value is a one-line input error."""
    from rlocp import InputError  # noqa: PLC0415
    ur5 = load_problem(PROBLEMS / "ur5_pair.py")
    st = BuildSettings()
    for env, want in (("", (True, True)), ("1", (True, True)), ("planar", (True, False)), ("0", (False, False))):
        rt = RuntimeConfig.from_environment({"RLOCP_COMPILE": env})
        assert (st.use_compiled(spinning, rt), st.use_compiled(ur5, rt)) == want, env
        assert BuildSettings(compiled=True).use_compiled(ur5, rt)
        assert not BuildSettings(compiled=False).use_compiled(spinning, rt)
    with pytest.raises(InputError, match="^RLOCP_COMPILE must be 0, planar or 1, got 'sometimes'$"):
        RuntimeConfig.from_environment({"RLOCP_COMPILE": "sometimes"})


def test_the_automatic_flags_optimize_small_stage_functions_only(spinning):
    """``compiler_flags=None``: -O2 up to :data:`OPTIMIZE_UP_TO` stage instructions (the planar
    model), -O0 above (a synthetic larger stage); ``$RLOCP_COMPILER_FLAGS`` overrides the
    choice, and explicit flags override both."""
    import casadi as ca
    from types import SimpleNamespace
    from rlocp.ocp.nlp.stagewise import StageCalls
    st = replace(OcpReducedSettings(), **SMALL)
    tpl, _ = ReducedOcp(st).template(Formulation(spinning, ReducedOcp(st).resolve_settings(spinning)))
    assert 0 < stage_instructions(tpl) <= OPTIMIZE_UP_TO
    assert resolve_flags(None, tpl) == "-O2"
    z = ca.SX.sym("z")
    e = z
    for k in range(OPTIMIZE_UP_TO):  # one instruction per step
        e = ca.sin(e) if k % 2 else e * 1.0001
    calls = StageCalls()
    calls(ca.Function("big", [z], [e]), 3, ca.MX.sym("x", 1, 3))
    big = SimpleNamespace(data={"stagewise": (None, calls)})
    assert stage_instructions(big) > OPTIMIZE_UP_TO and resolve_flags(None, big) == "-O0"
    assert resolve_flags(None, SimpleNamespace(data={})) == "-O0"  # nothing recorded: not optimized
    env = RuntimeConfig.from_environment({"RLOCP_COMPILER_FLAGS": " -O1 -march=native "})
    flags = BuildSettings().use_flags(env)
    assert resolve_flags(flags, tpl) == resolve_flags(flags, big) == "-O1 -march=native"
    assert BuildSettings().use_flags(RuntimeConfig()) is None
    assert resolve_flags(BuildSettings(compiler_flags="-O3").use_flags(env), big) == "-O3"
