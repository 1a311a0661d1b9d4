"""Stage-wise derivatives (issue 10, :mod:`rlocp.ocp.nlp.stagewise`): the constraint Jacobian and the
Hessian of the Lagrangian built stage by stage equal CasADi's derivatives of the whole NLP, on the
planar paper model and on the dual UR5, for both transcriptions; a transcription that breaks the
premises (inputs affine in the decisions, the NLP linear in the stage outputs) is refused."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from rlocp.ocp import FullOcp, ReducedOcp
from rlocp.ocp.transcription.guess import interpolation_guess
from rlocp.ocp.nlp.solve import stagewise_functions
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.nlp.stagewise import StageCalls, stagewise_derivatives
from rlocp import load_problem

from conftest import PROBLEMS


def _dense(m) -> np.ndarray:
    return np.asarray(ca.densify(ca.DM(m)))


def _template_at_random_point(name: str, cls, N: int, substeps: int, seed: int = 0):
    problem = load_problem(PROBLEMS / f"{name}.py")
    base = problem.settings_for(cls.name) or cls.settings_class()
    st = replace(base, N=N, substeps=substeps, build=replace(base.build, compiled=False),
                 solver=replace(base.solver, coarse_N=None, warm_start=None))
    method = cls(st)
    fns = Formulation(problem, st)
    tpl = method.build(fns)
    vals = method.values(fns, tpl, interpolation_guess(fns, np.linspace(0.0, float(problem.T), N + 1)))
    rng = np.random.default_rng(seed)
    x = vals.x0 + 0.05 * rng.standard_normal(vals.x0.size)  # away from the guess's structure
    lam_g = rng.standard_normal(tpl.g.numel())
    return tpl, vals, x, lam_g


@pytest.mark.parametrize("name,cls,N,substeps", [
    ("spinning", ReducedOcp, 6, 2),
    ("spinning", FullOcp, 6, 2),
    ("ur5_pair", ReducedOcp, 2, 2),
    ("ur5_pair", FullOcp, 2, 2),
])
def test_stagewise_derivatives_equal_the_whole_graphs(name, cls, N, substeps):
    tpl, vals, x, lam_g = _template_at_random_point(name, cls, N, substeps)
    sw = stagewise_functions(tpl)
    graph = ca.nlpsol("graph", "ipopt", {"x": tpl.x, "p": tpl.p, "f": tpl.f, "g": tpl.g}, {"expand": True})
    g1, J1 = sw["jac_g"](x, vals.p)
    g2, J2 = graph.get_function("nlp_jac_g")(x, vals.p)
    H1 = sw["hess_lag"](x, vals.p, 0.7, lam_g)
    H2 = graph.get_function("nlp_hess_l")(x, vals.p, 0.7, lam_g)
    J1, J2, H1, H2 = map(_dense, (J1, J2, H1, H2))
    assert np.array_equal(_dense(g1), _dense(g2))
    assert np.abs(J2).max() > 0 and np.abs(H2).max() > 0
    assert np.abs(J1 - J2).max() <= 1e-10 * np.abs(J2).max()
    assert np.abs(H1 - H2).max() <= 1e-10 * np.abs(H2).max()
    assert not np.tril(H1, -1).any()  # Ipopt's upper triangle


def test_threaded_maps_give_the_same_derivatives():
    """``threads`` (OcpSettings.build.threads) maps the stage derivatives on threads: the same numbers as
    the serial maps, to the last bit, on the dual UR5; the solver key and the stats carry it."""
    tpl, vals, x, lam_g = _template_at_random_point("ur5_pair", ReducedOcp, 3, 2)
    one, two = stagewise_functions(tpl, 1), stagewise_functions(tpl, 2)
    assert one is not two and stagewise_functions(tpl, 2) is two
    for a, b in ((one["jac_g"](x, vals.p)[1], two["jac_g"](x, vals.p)[1]),
                 (one["hess_lag"](x, vals.p, 0.7, lam_g), two["hess_lag"](x, vals.p, 0.7, lam_g))):
        assert np.array_equal(_dense(a), _dense(b))
    from rlocp.ocp.nlp.solve import solver_for
    s1, _, i1 = solver_for(tpl, {"max_iter": 0}, False, True, threads=1)
    s2, _, i2 = solver_for(tpl, {"max_iter": 0}, False, True, threads=2)
    assert s1 is not s2 and (i1["threads"], i2["threads"]) == (1, 2)


def test_threads_setting_resolves_and_is_validated():
    from rlocp import InputError  # noqa: PLC0415
    from rlocp.ocp import BuildSettings, OcpSettings
    from rlocp.runtime import MAX_THREADS, RuntimeConfig
    assert 1 <= BuildSettings().use_threads(RuntimeConfig.from_environment({})) <= MAX_THREADS
    assert BuildSettings(threads=3).use_threads(RuntimeConfig.from_environment({"RLOCP_THREADS": "1"})) == 3
    assert BuildSettings().use_threads(RuntimeConfig.from_environment({"RLOCP_THREADS": "1"})) == 1
    with pytest.raises(InputError, match="RLOCP_THREADS"):
        RuntimeConfig.from_environment({"RLOCP_THREADS": "two"})
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(InputError, match="build.threads"):
            OcpSettings(build=BuildSettings(threads=bad)).validate()


def test_derivatives_setting_chooses_the_solver_derivatives():
    tpl, vals, _, _ = _template_at_random_point("spinning", ReducedOcp, 4, 2)
    from rlocp.ocp.nlp.solve import solver_for
    _, _, info_sw = solver_for(tpl, {"max_iter": 0}, False, True, derivatives="stagewise")
    _, _, info_gr = solver_for(tpl, {"max_iter": 0}, False, True, derivatives="graph")
    assert (info_sw["derivatives"], info_gr["derivatives"]) == ("stagewise", "graph")


def _toy_stage():
    z, s = ca.SX.sym("z", 2), ca.SX.sym("s")
    return ca.Function("toy", [z, s], [ca.vertcat(ca.sin(z[0]) * z[1], s * z[0] ** 2)], ["z", "s"], ["out"])


def test_stagewise_derivatives_of_a_toy_nlp_match_casadi():
    F = _toy_stage()
    x, p = ca.MX.sym("x", 2, 3), ca.MX.sym("p")
    calls = StageCalls()
    y, = calls(F, 3, 2.0 * p * x, p)  # inputs scaled by a parameter: still affine in x
    f_lin = ca.sum2(y[1, :]) + ca.sumsqr(x[:, 1:] - x[:, :-1])
    g_lin = ca.vertcat(ca.vec(y[0, :]) - ca.vec(x[0, :]), x[1, 0])
    d = stagewise_derivatives(ca.vec(x), p, f_lin, g_lin, calls)
    f, g = calls.substitute([f_lin, g_lin])
    xs, ps = ca.vec(x), p
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    ref_J = ca.Function("J", [xs, ps], [ca.jacobian(g, xs)])
    ref_H = ca.Function("H", [xs, ps, lf, lg], [ca.triu(ca.hessian(lf * f + ca.dot(lg, g), xs)[0])])
    rng = np.random.default_rng(3)
    xv, pv, lgv = rng.standard_normal(6), 0.8, rng.standard_normal(g.numel())
    assert np.allclose(_dense(d["jac_g"](xv, pv)[1]), _dense(ref_J(xv, pv)), atol=1e-12)
    assert np.allclose(_dense(d["hess_lag"](xv, pv, 1.3, lgv)), _dense(ref_H(xv, pv, 1.3, lgv)), atol=1e-12)


def test_inputs_not_affine_in_the_decisions_are_refused():
    F = _toy_stage()
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    calls = StageCalls()
    y, = calls(F, 1, ca.sin(x), p)
    with pytest.raises(ValueError, match="not affine"):
        stagewise_derivatives(x, p, ca.sum1(y), y, calls)


def test_an_nlp_not_linear_in_the_stage_outputs_is_refused():
    F = _toy_stage()
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    calls = StageCalls()
    y, = calls(F, 1, x, p)
    with pytest.raises(ValueError, match="not linear"):
        stagewise_derivatives(x, p, ca.sumsqr(y), y, calls)


def test_planar_spinning_solves_with_stagewise_derivatives_compiled(tmp_path):
    """Both transcriptions on problems/spinning.py with ``derivatives="stagewise"`` through the
    compiled path: accepted in the forward simulation, and the objectives equal those of the
    whole-graph derivatives (the same optimum, by another round-off path)."""
    from rlocp.ocp import BuildSettings, OcpReducedSettings, OcpSettings
    from rlocp.ocp.nlp.template import clear_templates
    from ocp_checks import check
    from rlocp.runtime import current
    rt = replace(current(), cache_dir=str(tmp_path))
    spinning = load_problem(PROBLEMS / "spinning.py")
    red_st = OcpReducedSettings(N=50, build=BuildSettings(derivatives="stagewise", compiled=True))
    red = ReducedOcp(red_st, runtime=rt).run(spinning)
    assert red.stats.derivatives == "stagewise" and red.stats.compiled is True
    check(spinning, red, red_st)
    full_st = OcpSettings(N=50, substeps=4, build=BuildSettings(derivatives="stagewise", compiled=True))
    full = FullOcp(full_st, runtime=rt).run(spinning, initial_plan=red)
    assert full.stats.derivatives == "stagewise"
    check(spinning, full, full_st)
    clear_templates()
    ref = ReducedOcp(replace(red_st, build=BuildSettings(derivatives="graph", compiled=False))).run(spinning)
    assert ref.stats.derivatives == "graph"
    assert abs(red.stats.objective - ref.stats.objective) <= 1e-6 * ref.stats.objective
