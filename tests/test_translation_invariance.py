"""The OCPs' stage Functions drop the base translation where the physics does not see it.

``Formulation.untranslated`` zeroes the base translation before the momentum maps, the generalized
Jacobian, the singularity measures and RNEA are evaluated (a free-floating system in zero gravity
does not change under a translation of the whole), and the symbolic layer takes ``Jg`` and ``H̃bm``
from the centroidal map. These tests check both premises against numeric Pinocchio's CRBA form, on
the planar paper model and the dual UR5.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp.ocp.transcription.kinematic import KinematicReduced
from rlocp.ocp.formulation.formulation import Formulation
from rlocp import load_problem

from conftest import PROBLEMS, random_configurations

INVARIANT = ("Jg", "H_bm_tilde", "H_bh_tilde", "gjm_index", "S")


@pytest.fixture(scope="module", params=["spinning", "ur5_pair"])
def fns(request):
    problem = load_problem(PROBLEMS / f"{request.param}.py")
    from rlocp.ocp import ReducedOcp  # noqa: PLC0415
    return Formulation(problem, problem.settings_for("ocp-reduced") or ReducedOcp.settings_class())


def _translated(robot, q, shift):
    out = np.array(q, dtype=float)
    out[:len(robot.base_linear)] += shift
    return out


def test_momentum_maps_and_rnea_do_not_see_a_base_translation(fns):
    robot, sym = fns.robot, fns.sym
    num = NumericModel(robot, fns.problem.independent)
    rng = np.random.default_rng(3)
    k = len(robot.base_linear)
    for q in random_configurations(robot, 6, seed=4):
        q2 = _translated(robot, q, rng.normal(scale=3.0, size=k))
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        ref = num.terms(q2)  # the CRBA form, at the translated pose
        for name in INVARIANT:
            got = np.asarray(sym[name](q)).reshape(np.shape(np.atleast_1d(ref[name])))
            assert np.allclose(got, ref[name], rtol=1e-9, atol=1e-10), name
        r1 = np.asarray(sym["rnea"](q, v, a)).ravel()
        r2 = pin.rnea(robot.model, robot.model.createData(), q2, v, a)
        assert np.allclose(r1, r2, rtol=1e-9, atol=1e-9)
        qi = np.asarray(ca.DM(fns.untranslated(ca.DM(q)))).ravel()
        assert np.all(qi[:k] == 0.0) and np.array_equal(qi[k:], q[k:])


def test_reduced_velocity_has_zero_momentum_and_no_base_rotation(fns):
    """``KinematicReduced.velocity`` (closed form, m·R_b) equals the momentum-conserving base
    velocity for reactionless joint rates."""
    robot = fns.robot
    num = NumericModel(robot, fns.problem.independent)
    kin = KinematicReduced(fns)
    rng = np.random.default_rng(5)
    for q in random_configurations(robot, 5, seed=6):
        H = num.terms(q)["H_bm_tilde"]
        _, s, Vt = np.linalg.svd(np.atleast_2d(H))
        dphi = Vt[len(s):].T @ rng.normal(size=robot.n_phi - len(s))
        v = np.asarray(kin.velocity(q, dphi)).ravel()
        assert np.abs(num.momentum(q, v)).max() < 1e-10 * max(1.0, np.abs(dphi).max())
        assert np.allclose(v, num.base_velocity(q, dphi), rtol=1e-9, atol=1e-12)
