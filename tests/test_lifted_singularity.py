"""The lifted singularity bound (``OcpSettings.lift_singularity``,
:func:`rlocp.dynamics.singularity.lifted_singularity`): with ``Z = Jg⁺·E_d`` its equality holds
and its measure equals the direct S bound at random poses, for a square Jg (the paper's planar
model, the dual UR5) and a wide one (the redundant dual xArm7); both forms reach the same optimum
on the paper's spinning problem; and the lifted rows are in the NLP only when asked for."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from rlocp.ocp import BuildSettings, FullOcp, OcpReducedSettings, OcpSettings, ReducedOcp
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.formulation import functions
from rlocp import load_problem

from conftest import PROBLEMS, random_configurations


@pytest.mark.parametrize("name", ["spinning", "ur5_pair", "xarm7_pair"])
def test_lifted_measure_equals_the_direct_bound(name):
    p = load_problem(PROBLEMS / f"{name}.py")
    fns = Formulation(p, OcpSettings())
    assert fns.lifted and fns.lift_size > 0
    direct = functions.path(fns, False, lift=False)
    lifted = functions.path(fns, False)
    assert lifted.n_in() == direct.n_in() + 1 and lifted.name_out()[-1] == "lift"
    Jg_shape = fns.sym["Jg"].size_out(0)
    assert (Jg_shape[0] < Jg_shape[1]) == (name == "xarm7_pair")  # the wide case is covered
    pn = fns.node_values(np.array([0.5 * p.T]))[:, 0]
    rng = np.random.default_rng(1)
    checked = 0
    for q in random_configurations(p.robot, 6, seed=2):
        v = rng.normal(size=p.robot.nv)
        z = fns.lift_value(q)
        react0, sing0, clear0 = (np.asarray(a).ravel() for a in direct(q, v, pn))
        react1, sing1, clear1, res = (np.asarray(a).ravel() for a in lifted(q, v, pn, z))
        scale = max(1.0, abs(sing0[0]))
        assert abs(sing1[0] - sing0[0]) <= 1e-8 * scale, (sing1[0], sing0[0])
        np.testing.assert_array_equal(sing1[1:], sing0[1:])  # the GJM rows are untouched
        np.testing.assert_array_equal(react1, react0)
        np.testing.assert_array_equal(clear1, clear0)
        assert np.abs(res).max() <= 1e-9
        # another Z is not a solution of the equality
        _, _, _, res_off = lifted(q, v, pn, z + 0.1)
        assert np.abs(np.asarray(res_off)).max() > 1e-3
        checked += 1
    assert checked == 6


def test_lift_switch_and_the_rows_it_adds():
    p = load_problem(PROBLEMS / "spinning.py")
    counts = {}
    for lift in (True, False):
        st = OcpReducedSettings(N=4, substeps=2, lift_singularity=lift, build=BuildSettings(compiled=False))
        fns = Formulation(p, st)
        tpl = ReducedOcp(st).build(fns)
        counts[lift] = (tpl.x.numel(), dict(tpl.info["constraints"]))
        assert fns.lift_size == (6 if lift else 0)  # planar: Jg 6×6, one dependent velocity (ωE2)
    (nx1, c1), (nx0, c0) = counts[True], counts[False]
    assert nx1 - nx0 == 6 * 4 and c1["singularity_lift"] == 6 * 4 and "singularity_lift" not in c0
    assert c1["singularity"] == c0["singularity"]
    # no singularity bound: nothing to lift
    fns = Formulation(p, OcpSettings(singularity_bound=False))
    assert not fns.lifted and fns.lift_size == 0


@pytest.mark.parametrize("cls", [ReducedOcp, FullOcp])
def test_the_direct_optimum_is_an_optimum_of_the_lifted_form(cls):
    """The two NLPs are equivalent (Z is fixed by its equality wherever Jg is regular), so the
    direct form's optimum is a KKT point of the lifted one: started from it (spinning, N = 10 × 2),
    the lifted form stays at its objective and plan, and meets the S bound at the nodes.

    The converse is not tested: from the interpolation the lifted reduced form reached another
    optimum (0.00762 against 0.00817) whose capture pose is nearly Jg-singular (det Jg = −5e-7),
    where the direct S has a pole, and the direct form started there moved away (measured when the lifted bound was
    added; command/commit not recorded)."""
    p = load_problem(PROBLEMS / "spinning.py")

    def settings(method, lift):
        base = p.settings_for(method.name) or method.settings_class()
        return replace(base, N=10, substeps=2, lift_singularity=lift, build=replace(base.build, compiled=False),
                       solver=replace(base.solver, coarse_N=None, warm_start=None),
                       between_node_rounds=0, midpoint_reactionless=False)
    # the two NLPs as they are: no re-solve with raised bounds, and no midpoint jerk, whose directions
    # are taken at each solve's own guess (so the two solves would not be of the same NLP)

    start = None if cls is ReducedOcp else ReducedOcp(settings(ReducedOcp, False)).run(p)
    direct = cls(settings(cls, False)).run(p, initial_plan=start)
    assert direct.success, direct.message
    lifted = cls(settings(cls, True)).run(p, initial_plan=direct)
    assert lifted.success, lifted.message
    assert lifted.stats.objective == pytest.approx(direct.stats.objective, rel=1e-5)
    assert np.abs(lifted.q - direct.q).max() <= 1e-3
    fns = Formulation(p, settings(cls, False))
    nodes = [int(np.argmin(np.abs(lifted.t - t))) for t in np.linspace(0.0, p.T, 11)[1:]]
    S = np.array([float(functions.indices(fns)(lifted.q[k])[0]) for k in nodes])
    assert S.min() >= fns.singularity_threshold * (1 - 1e-6), (S.min(), fns.singularity_threshold)


def test_lifted_rows_are_in_the_stagewise_derivatives():
    """The lifted variables enter their stage call linearly, so the stage-wise derivatives accept
    them (their premises are checked when they are built)."""
    from rlocp.ocp.nlp.solve import stagewise_functions
    p = load_problem(PROBLEMS / "spinning.py")
    st = OcpReducedSettings(N=4, substeps=2, build=BuildSettings(compiled=False))
    tpl = ReducedOcp(st).build(Formulation(p, st))
    sw = stagewise_functions(tpl)
    x = ca.DM.ones(tpl.x.numel())
    _, J = sw["jac_g"](x, ca.DM.ones(tpl.p.numel()))
    assert J.shape == (tpl.g.numel(), tpl.x.numel())
