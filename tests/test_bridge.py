"""The bridge's symbolic Functions equal numeric Pinocchio at random configurations (to 1e-10)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rlocp import BridgeVersionError, InputError, bridge
from rlocp.models import BASE_FRAME

from conftest import random_configurations

TOL = 1e-10
N_CONFIGS = 20


def _close(a, b, tol=TOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.abs(b).max()))
    assert a.shape == b.shape, (a.shape, b.shape)
    err = float(np.abs(a - b).max()) / scale
    assert err < tol, err


@pytest.fixture(scope="module", params=["planar", "urdf"])
def case(request, planar_robot, urdf_robot):
    robot = planar_robot if request.param == "planar" else urdf_robot
    return robot, bridge.build_functions(robot.model, robot.all_frames)


def test_bridge_functions_equal_numeric_pinocchio(case):
    robot, F = case
    m = robot.model
    d = m.createData()
    rng = np.random.default_rng(1)
    for q in random_configurations(robot, N_CONFIGS, seed=2):
        v, tau, a = rng.normal(size=(3, m.nv))
        _close(F["aba"](q, v, tau).full().ravel(), pin.aba(m, d, q, v, tau))
        M = pin.crba(m, d, q)
        _close(F["crba"](q).full(), np.triu(M) + np.triu(M, 1).T)
        _close(F["nle"](q, v).full().ravel(), pin.nonLinearEffects(m, d, q, v))
        _close(F["rnea"](q, v, a).full().ravel(), pin.rnea(m, d, q, v, a))
        _close(F["com"](q).full().ravel(), pin.centerOfMass(m, d, q))
        _close(F["centroidal_map"](q).full(), pin.computeCentroidalMap(m, d, q))
        dq = rng.normal(size=m.nv)
        _close(F["integrate"](q, dq).full().ravel(), pin.integrate(m, q, dq))
        q1 = pin.integrate(m, q, 0.3 * dq)
        _close(F["difference"](q, q1).full().ravel(), pin.difference(m, q, q1))
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        for name in robot.all_frames:
            fid = m.getFrameId(name)
            p, R = F[f"placement_{name}"](q)
            _close(p.full().ravel(), d.oMf[fid].translation)
            _close(R.full(), d.oMf[fid].rotation)
            _close(F[f"jacobian_{name}"](q).full(), pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED))


def test_aba_inverts_rnea_symbolically(case):
    """A self-consistency check that does not use numeric Pinocchio: aba(q, v, rnea(q, v, a)) = a."""
    robot, F = case
    rng = np.random.default_rng(3)
    q = random_configurations(robot, 1, seed=4)[0]
    v, a = rng.normal(size=(2, robot.nv))
    _close(F["aba"](q, v, F["rnea"](q, v, a)).full().ravel(), a, tol=1e-9)


def test_unknown_frame_is_a_one_line_error(planar_robot):
    with pytest.raises(InputError, match="frame 'no_such_frame' is not in the model"):
        bridge.build_functions(planar_robot.model, ["no_such_frame", BASE_FRAME])


def test_version_mismatch_is_reported():
    built = bridge.built_versions()
    bridge.check_versions(built, dict(built))  # the installed pair matches
    with pytest.raises(BridgeVersionError, match=r"casadi 0\.0\.1 is installed but the bridge was built against casadi"):
        bridge.check_versions(built, {"pin": built["pin"], "casadi": "0.0.1"})
    assert built == bridge.runtime_versions()


def test_armature_and_gravity_reach_the_bridge(planar_robot):
    """The model reaches the bridge as flat arrays (bridge.model_spec): a field left out there
    would go unnoticed on the shipped robots, whose armature and gravity are zero."""
    m = pin.Model(planar_robot.model)
    rng = np.random.default_rng(5)
    m.armature = rng.uniform(0.1, 1.0, size=m.nv)
    m.gravity = pin.Motion(rng.normal(size=3), np.zeros(3))
    F = bridge.build_functions(m, [])
    d = m.createData()
    q = random_configurations(planar_robot, 1, seed=6)[0]
    v, tau, a = rng.normal(size=(3, m.nv))
    _close(F["aba"](q, v, tau).full().ravel(), pin.aba(m, d, q, v, tau))
    M = pin.crba(m, d, q)
    _close(F["crba"](q).full(), np.triu(M) + np.triu(M, 1).T)
    _close(F["rnea"](q, v, a).full().ravel(), pin.rnea(m, d, q, v, a))
