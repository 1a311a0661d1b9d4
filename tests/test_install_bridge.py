"""The bridge's trimmed joint collection (issue 13, item 5): it is compiled for the joint types of
rlocp's robots only, every shipped problem's model is made of them, and a model with another joint
type is refused in one line. (That the trimmed build's Functions equal the old build's, numerically
to 0.0 at random inputs and bit for bit for most of them, is checked across two builds by
bench/bridge_functions.py.)"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rlocp import InputError, bridge, load_problem

from conftest import PROBLEMS


@pytest.fixture(scope="module")
def joint_types():
    core = bridge._load_core()
    if not hasattr(core, "joint_types"):
        pytest.skip("the installed bridge predates the trimmed joint collection (reinstall rlocp)")
    return set(core.joint_types)


@pytest.mark.parametrize("name", sorted(p.stem for p in PROBLEMS.glob("*.py")))
def test_every_shipped_problem_uses_only_the_bridged_joint_types(name, joint_types):
    model = load_problem(PROBLEMS / f"{name}.py").robot.model
    used = {model.joints[j].shortname() for j in range(1, model.njoints)}
    assert used <= joint_types, used - joint_types


def test_a_model_with_another_joint_type_is_refused_in_one_line(joint_types):
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    jid = model.addJoint(1, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    with pytest.raises(InputError, match=r"joint type the bridge does not build .*JointModelSpherical") as err:
        bridge.build_functions(model, [])
    assert "\n" not in str(err.value).strip()


def test_a_bridged_model_still_builds(joint_types):
    """A free-flyer root with a revolute and an unaligned revolute joint: the Functions agree with
    numeric Pinocchio (the full check on the robots is tests/test_bridge.py)."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(1, pin.Inertia.FromBox(10.0, 1.0, 1.0, 1.0), pin.SE3.Identity())
    j2 = model.addJoint(1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.5, 0, 0])), "a")
    model.appendBodyToJoint(j2, pin.Inertia.FromCylinder(1.0, 0.05, 0.5), pin.SE3.Identity())
    j3 = model.addJoint(j2, pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])),
                        pin.SE3(np.eye(3), np.array([0, 0, 0.5])), "b")
    model.appendBodyToJoint(j3, pin.Inertia.FromCylinder(1.0, 0.05, 0.5), pin.SE3.Identity())
    F = bridge.build_functions(model, [])
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    v, tau = rng.normal(size=(2, model.nv))
    np.testing.assert_allclose(F["aba"](q, v, tau).full().ravel(), pin.aba(model, model.createData(), q, v, tau),
                               rtol=1e-10, atol=1e-10)
