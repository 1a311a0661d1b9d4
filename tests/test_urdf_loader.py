"""URDF arms "as they come": locked off-chain joints, mimic and continuous joints, clashing frame
names, TCP offsets, planar roots; the problem's start-pose checks and default partition.

Most tests write small URDFs of their own (tmp_path) and compare the built robot with numeric
Pinocchio on the unreduced model of the same file; a few load real arms from example-robot-data.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rlocp import (InputError, PAPER_START_PHI, Problem, Target, bridge, dual_arm_from_urdf, load_problem, paper_robot,
                   paper_target)
from rlocp.dynamics.numeric import NumericModel
from rlocp.models.urdf import default_mounts

from conftest import PROBLEMS, assert_one_line_error, run_cli, ur5_urdf


# --- a tiny URDF writer -------------------------------------------------------------------------
def _link(name: str, mass: float = 1.0) -> str:
    return (f'<link name="{name}"><inertial><origin xyz="0.05 0 0"/><mass value="{mass}"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limit=(-2.0, 2.0),
           effort_velocity=(10, 1), mimic=None) -> str:
    out = [f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>',
           '<origin xyz="{} {} {}" rpy="{} {} {}"/>'.format(*xyz, *rpy)]
    if kind != "fixed":
        out.append('<axis xyz="{} {} {}"/>'.format(*axis))
    if kind in ("revolute", "prismatic"):
        out.append(f'<limit lower="{limit[0]}" upper="{limit[1]}" effort="{effort_velocity[0]}" '
                   f'velocity="{effort_velocity[1]}"/>')
    elif kind == "continuous" and effort_velocity is not None:
        out.append(f'<limit effort="{effort_velocity[0]}" velocity="{effort_velocity[1]}"/>')
    if mimic is not None:
        out.append('<mimic joint="{}" multiplier="{}" offset="{}"/>'.format(*mimic))
    return "".join(out) + "</joint>"


def _write(tmp_path: Path, name: str, links, joints) -> Path:
    p = tmp_path / f"{name}.urdf"
    p.write_text(f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(
        [_link(n) for n in links] + list(joints)) + "\n</robot>\n")
    return p


@pytest.fixture
def gripper_arm(tmp_path) -> Path:
    """3-DOF arm with a two-finger gripper (finger_b mimics finger_a) and a camera pan joint."""
    return _write(tmp_path, "gripper_arm",
                  ["base", "l1", "l2", "l3", "flange", "tool", "fa", "fb", "cam"],
                  [_joint("j1", "revolute", "base", "l1", xyz=(0, 0, 0.1), limit=(-3, 3)),
                   _joint("j2", "revolute", "l1", "l2", xyz=(0, 0, 0.2), axis=(0, 1, 0)),
                   _joint("j3", "revolute", "l2", "l3", xyz=(0.4, 0, 0), axis=(0, 1, 0)),
                   _joint("flange_joint", "fixed", "l3", "flange", xyz=(0.3, 0, 0)),
                   _joint("tool_joint", "fixed", "flange", "tool", xyz=(0.05, 0, 0)),
                   _joint("finger_a", "prismatic", "flange", "fa", axis=(0, 1, 0), limit=(0, 0.04)),
                   _joint("finger_b", "prismatic", "flange", "fb", axis=(0, -1, 0), limit=(0, 0.04),
                          mimic=("finger_a", 0.5, 0.005)),
                   _joint("cam_pan", "revolute", "l1", "cam", xyz=(0, 0.1, 0), limit=(0.2, 1.0))])


def _urdf_placement(path: Path, q_by_name: dict, frame: str, frame_type=pin.FrameType.BODY) -> pin.SE3:
    """Placement of a frame in the unreduced fixed-base model of ``path`` at named joint values."""
    m = pin.buildModelFromUrdf(str(path))
    d = m.createData()
    q = pin.neutral(m)
    for name, val in q_by_name.items():
        q[m.joints[m.getJointId(name)].idx_q] = val
    pin.framesForwardKinematics(m, d, q)
    return d.oMf[m.getFrameId(frame, frame_type)]


def _placement(robot, q, frame) -> pin.SE3:
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    return d.oMf[robot.model.getFrameId(frame)]


def _assert_unique_frames(robot):
    names = [f.name for f in robot.model.frames]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


# --- 1. joints off the chain are locked ----------------------------------------------------------
def test_off_chain_joints_are_locked_at_their_defaults(gripper_arm):
    robot = dual_arm_from_urdf(gripper_arm, ee_frame="tool")
    assert robot.name == robot.model.name == "dual gripper_arm"
    arm = robot.arms[0]
    assert arm.joint_names == ("arm1_j1", "arm1_j2", "arm1_j3")
    assert arm.link_frames == ("arm1_j1", "arm1_j2", "arm1_j3", "arm1_tool")
    assert robot.n_phi == 6 and robot.nv == 12
    # fingers at 0 (finger_b by its mimic formula 0.5·0 + 0.005), the pan clamped into [0.2, 1]
    assert dict(arm.locked_joints) == pytest.approx({"arm1_finger_a": 0.0, "arm1_finger_b": 0.005,
                                                     "arm1_cam_pan": 0.2})
    phi = np.array([0.3, -0.4, 0.7, -0.2, 0.5, 0.1])
    q = robot.configuration(phi)
    mount = default_mounts((1, 1, 1), planar=False)[0]
    values = {"j1": 0.3, "j2": -0.4, "j3": 0.7, "finger_a": 0.0, "finger_b": 0.005, "cam_pan": 0.2}
    for frame in ("tool", "fb", "cam"):
        ref = mount * _urdf_placement(gripper_arm, values, frame)
        assert np.allclose(_placement(robot, q, f"arm1_{frame}").homogeneous, ref.homogeneous, atol=1e-12)
    _assert_unique_frames(robot)


def test_locked_values_and_mimic_formula(gripper_arm):
    robot = dual_arm_from_urdf(gripper_arm, ee_frame="tool", locked={"finger_a": 0.03, "cam_pan": 0.5})
    assert dict(robot.arms[1].locked_joints) == pytest.approx(
        {"arm2_finger_a": 0.03, "arm2_finger_b": 0.5 * 0.03 + 0.005, "arm2_cam_pan": 0.5})
    q = robot.configuration(np.zeros(6))
    mount = default_mounts((1, 1, 1), planar=False)[1]
    ref = mount * _urdf_placement(gripper_arm, {"finger_a": 0.03, "finger_b": 0.02}, "fb")
    assert np.allclose(_placement(robot, q, "arm2_fb").homogeneous, ref.homogeneous, atol=1e-12)


def test_locking_a_chain_joint_takes_it_out_of_the_arm(gripper_arm):
    robot = dual_arm_from_urdf(gripper_arm, ee_frame="tool", locked={"j3": 0.5})
    arm = robot.arms[0]
    assert arm.joint_names == ("arm1_j1", "arm1_j2")
    # the locked chain joint's origin stays a link frame, as a FIXED_JOINT frame
    assert arm.link_frames == ("arm1_j1", "arm1_j2", "arm1_j3", "arm1_tool")
    fid = robot.model.getFrameId("arm1_j3")
    assert robot.model.frames[fid].type == pin.FrameType.FIXED_JOINT
    q = robot.configuration([0.1, 0.2, 0.0, 0.0])
    mount = default_mounts((1, 1, 1), planar=False)[0]
    ref = mount * _urdf_placement(gripper_arm, {"j1": 0.1, "j2": 0.2, "j3": 0.5, "finger_b": 0.005,
                                                "cam_pan": 0.2}, "tool")
    assert np.allclose(_placement(robot, q, "arm1_tool").homogeneous, ref.homogeneous, atol=1e-12)


def test_explicit_arm_joints(gripper_arm):
    robot = dual_arm_from_urdf(gripper_arm, ee_frame="tool", arm_joints=("j3", "j1"), locked={"j2": -0.3})
    arm = robot.arms[0]
    assert arm.joint_names == ("arm1_j1", "arm1_j3")  # chain order, whatever the given order
    assert arm.link_frames == ("arm1_j1", "arm1_j2", "arm1_j3", "arm1_tool")
    assert dict(arm.locked_joints)["arm1_j2"] == pytest.approx(-0.3)
    assert robot.n_phi == 4


@pytest.mark.parametrize("kwargs, needles", [
    (dict(arm_joints=("j1", "cam_pan")), ("arm joint 'cam_pan' is not on the chain", "'tool'", "j1, j2, j3")),
    (dict(arm_joints=("j1", "finger_a")), ("arm joint 'finger_a' is not on the chain",)),
    (dict(arm_joints=("flange_joint",)), ("arm joint 'flange_joint' is a fixed joint",)),
    (dict(arm_joints=("nope",)), ("arm joint 'nope' is not a joint",)),
    (dict(arm_joints="j1"), ("not one string",)),
    (dict(arm_joints=("j1", "j1")), ("duplicate",)),
    (dict(arm_joints=("j1",), locked={"j1": 0.0}), ("both in arm_joints and in locked",)),
    (dict(locked={"nope": 0.0}), ("locked joint 'nope' is not a joint",)),
    (dict(locked={"tool_joint": 0.0}), ("'tool_joint' is a fixed joint",)),
    (dict(locked={"cam_pan": 2.0}), ("locked value 2 of joint 'cam_pan' is outside its limits [0.2, 1]",)),
    (dict(locked={"cam_pan": "wide"}), ("must be a number",)),
    (dict(locked={"j1": 0, "j2": 0, "j3": 0}), ("no arm joint on the chain",)),
    (dict(ee_frame="fb"), ("joint 'finger_b' on the chain to 'fb' mimics 'finger_a'",)),
    (dict(ee_frame="fa"), ("joint 'finger_a' on the chain to 'fa' is a PY joint", "must be revolute")),
    (dict(ee_frame="no_such_tool"), ("frame 'no_such_tool' is not in",)),
    (dict(tcp_offset=(0.0, 0.1)), ("tcp_offset must be", "shape (2,)")),
    (dict(mounts=(pin.SE3.Identity(), "up")), ("mounts must be",)),
    (dict(base_size=(1.0, -1.0, 1.0)), ("base_size",)),
    (dict(link_radius=float("nan")), ("link_radius",)),
    (dict(root="floating"), ("root must be",)),
])
def test_bad_arm_inputs_are_one_line_errors(gripper_arm, kwargs, needles):
    kwargs = dict(kwargs)
    ee = kwargs.pop("ee_frame", "tool")
    with pytest.raises(InputError) as info:
        dual_arm_from_urdf(gripper_arm, ee_frame=ee, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, msg


def test_mimic_on_the_chain_is_one_line_through_the_cli(gripper_arm, tmp_path):
    p = tmp_path / "mimic.py"
    p.write_text(textwrap.dedent(f"""
        from rlocp import dual_arm_from_urdf
        robot = dual_arm_from_urdf({str(gripper_arm)!r}, ee_frame="fb")
    """))
    assert_one_line_error(run_cli("info", str(p)), "mimics 'finger_a'")


# --- 3. continuous joints ------------------------------------------------------------------------
def test_continuous_joints_become_unbounded_revolute_joints(tmp_path):
    path = _write(tmp_path, "continuous", ["base", "l1", "l2", "tip"],
                  [_joint("c1", "continuous", "base", "l1", xyz=(0, 0, 0.1), effort_velocity=None),
                   _joint("c2", "continuous", "l1", "l2", xyz=(0.3, 0, 0), axis=(0, 1, 0), effort_velocity=(5, 1.5)),
                   _joint("r3", "revolute", "l2", "tip", xyz=(0.3, 0, 0), axis=(0, 1, 0), limit=(-1, 1))])
    robot = dual_arm_from_urdf(path, ee_frame="tip")
    assert robot.nq == 7 + 6 and robot.nv == 6 + 6
    lo, hi = robot.phi_limits
    assert np.array_equal(lo, [-np.inf, -np.inf, -1, -np.inf, -np.inf, -1])
    assert np.array_equal(hi, [np.inf, np.inf, 1, np.inf, np.inf, 1])
    m = robot.model
    iv = [m.joints[m.getJointId(f"arm1_{n}")].idx_v for n in ("c1", "c2")]
    assert np.isinf(m.effortLimit[iv[0]]) and np.isinf(m.velocityLimit[iv[0]])
    assert m.effortLimit[iv[1]] == 5 and m.velocityLimit[iv[1]] == 1.5
    # the angle is not wrapped: 4 rad is 4 rad, with the kinematics of Pinocchio's own (cos, sin) joint
    phi = np.array([4.0, -2.5, 0.3, -7.0, 1.0, -0.2])
    q = robot.configuration(phi)
    raw = pin.buildModelFromUrdf(str(path))
    assert raw.joints[1].shortname() == "JointModelRUBZ"
    d = raw.createData()
    for k, (a, b, c) in enumerate((phi[:3], phi[3:])):
        pin.framesForwardKinematics(raw, d, np.array([np.cos(a), np.sin(a), np.cos(b), np.sin(b), c]))
        ref = default_mounts((1, 1, 1), planar=False)[k] * d.oMf[raw.getFrameId("tip", pin.FrameType.BODY)]
        assert np.allclose(_placement(robot, q, f"arm{k + 1}_tip").homogeneous, ref.homogeneous, atol=1e-12)
    NumericModel(robot).primitives(q)  # numeric Pinocchio runs on it


# --- 4. frames resolved by name and type --------------------------------------------------------
def test_a_joint_and_a_link_with_the_same_name(tmp_path):
    path = _write(tmp_path, "clash", ["base", "shoulder", "elbow", "tip"],
                  [_joint("shoulder", "revolute", "base", "shoulder", xyz=(0, 0, 0.1)),
                   _joint("elbow", "revolute", "shoulder", "elbow", xyz=(0.4, 0, 0), axis=(0, 1, 0)),
                   _joint("tip", "fixed", "elbow", "tip", xyz=(0.3, 0, 0))])
    raw = pin.buildModelFromUrdf(str(path))
    with pytest.raises(Exception, match="Several frames"):
        raw.getFrameId("elbow")  # what the bridge tripped on before
    robot = dual_arm_from_urdf(path, ee_frame="tip")
    _assert_unique_frames(robot)
    m, arm = robot.model, robot.arms[0]
    assert arm.ee_frame == "arm1_tip"
    assert m.frames[m.getFrameId("arm1_tip")].type == pin.FrameType.BODY  # the link, not the fixed joint
    assert m.existFrame("arm1_tip_joint")
    assert arm.link_frames == ("arm1_shoulder_joint", "arm1_elbow_joint", "arm1_tip")
    q = robot.configuration([0.2, -0.5, 0.3, 0.4])
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    for name in arm.link_frames[:2]:
        f = m.frames[m.getFrameId(name)]
        assert f.type == pin.FrameType.JOINT
        assert np.allclose(d.oMf[m.getFrameId(name)].translation, d.oMi[f.parentJoint].translation)
    F = bridge.build_functions(m, robot.all_frames)
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    for name in robot.all_frames:
        p, R = F[f"placement_{name}"](q)
        assert np.allclose(p.full().ravel(), d.oMf[m.getFrameId(name)].translation, atol=1e-12)
        J = pin.getFrameJacobian(m, d, m.getFrameId(name), pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(F[f"jacobian_{name}"](q).full(), J, atol=1e-12)


# --- 5. TCP offset -------------------------------------------------------------------------------
@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.12), pin.SE3(pin.utils.rotate("y", 0.5), np.array([0.02, 0, 0.1]))])
def test_tcp_offset_adds_an_operational_frame(gripper_arm, offset):
    robot = dual_arm_from_urdf(gripper_arm, ee_frame="tool", tcp_offset=offset)
    M_off = offset if isinstance(offset, pin.SE3) else pin.SE3(np.eye(3), np.array(offset))
    for k, arm in enumerate(robot.arms, start=1):
        assert arm.ee_frame == f"arm{k}_tcp" and arm.link_frames[-1] == f"arm{k}_tcp"
        assert robot.model.frames[robot.model.getFrameId(arm.ee_frame)].type == pin.FrameType.OP_FRAME
    q = robot.configuration([0.3, 0.2, -0.4, 0.1, -0.2, 0.5])
    ref = _placement(robot, q, "arm2_tool") * M_off
    assert np.allclose(_placement(robot, q, "arm2_tcp").homogeneous, ref.homogeneous, atol=1e-12)


# --- 6. planar root ------------------------------------------------------------------------------
@pytest.fixture
def planar_arm(tmp_path) -> Path:
    return _write(tmp_path, "planar3", ["base", "l1", "l2", "l3", "tip"],
                  [_joint("p1", "revolute", "base", "l1", limit=(-3, 3)),
                   _joint("p2", "revolute", "l1", "l2", xyz=(0.5, 0, 0), limit=(-3, 3)),
                   _joint("p3", "revolute", "l2", "l3", xyz=(0.5, 0, 0), limit=(-3, 3)),
                   _joint("tip_joint", "fixed", "l3", "tip", xyz=(0.5, 0, 0))])


def test_planar_root_with_z_axis_arms(planar_arm):
    robot = dual_arm_from_urdf(planar_arm, ee_frame="tip", root="planar")
    assert robot.planar and robot.n_phi == 6
    assert robot.default_independent == ("vE1x", "vE1y", "vE2x", "vE2y", "wE2")
    P, _ = NumericModel(robot).ee_poses(robot.configuration(np.zeros(6)))
    # default planar mounts: the URDF x axis points out of the ±y faces, in the plane
    assert np.allclose(P, [[0, 0.5 + 1.5, 0], [0, -0.5 - 1.5, 0]], atol=1e-12)


def test_planar_root_refuses_out_of_plane_joints(planar_arm, gripper_arm):
    with pytest.raises(InputError, match=r"arm1's joint 'j2' turns about \[-?1\.0, 0\.0, 0\.0\]") as info:
        dual_arm_from_urdf(gripper_arm, ee_frame="tool", root="planar")
    assert "\n" not in str(info.value)
    tilted = pin.SE3(pin.utils.rotate("x", 0.3), np.array([0, 0.5, 0]))
    with pytest.raises(InputError, match="arm1's joint 'p1'"):
        dual_arm_from_urdf(planar_arm, ee_frame="tip", root="planar", mounts=(tilted, tilted))


# --- 7. the target at t = 0 ----------------------------------------------------------------------
def _paper_problem(**target):
    t = dict(center=(2.0, 1.0), radius=0.5, spin=0.02, grapple_points=((2.0, 1.5), (2.0, 0.5)))
    t.update(target)
    return Problem(robot=paper_robot(), target=Target(**t), phi0=tuple(PAPER_START_PHI), T=120.0)


def test_target_intersecting_the_base_is_one_line():
    p = _paper_problem(center=(0.7, 0.0), radius=0.3)
    assert p.start_clearances()["base"] == pytest.approx(0.2 - 0.3)
    with pytest.raises(InputError, match=r"intersects the robot's base at t = 0 \(overlap 0.1 m\)"):
        p.validate()


def test_target_intersecting_an_arm_link_is_one_line():
    robot = paper_robot()
    P = NumericModel(robot).frame_positions(robot.configuration(PAPER_START_PHI), robot.arms[1].link_frames)
    mid = (P[1, :2] + P[2, :2]) / 2
    p = _paper_problem(center=tuple(mid + [0.05, 0.0]), radius=0.2)
    with pytest.raises(InputError, match=r"arm2 link 2 \(arm2_joint2 → arm2_joint3\) at t = 0") as info:
        p.validate()
    assert "\n" not in str(info.value)


def test_base_box_clearance_against_brute_force(urdf_robot):
    """The box–sphere clearance equals the minimum over a fine grid of the box's surface."""
    robot = urdf_robot
    g = np.linspace(-0.5, 0.5, 201)
    A, B = np.meshgrid(g, g)
    faces = []
    for axis in range(3):
        for s in (-0.5, 0.5):
            cols = [A.ravel(), B.ravel()]
            cols.insert(axis, np.full(A.size, s))
            faces.append(np.stack(cols, axis=1))
    surface = np.concatenate(faces)
    for center in [(1.3, -0.9, 0.7), (0.0, 0.0, 1.1), (0.8, 0.2, -0.3)]:
        p = Problem(robot=robot, target=Target(center=center, radius=0.1, spin=(0, 0, 0.01),
                                                grapple_points=((1, 0, 0), (1, 0, 0))),
                    phi0=(0.0,) * 12, T=10.0)
        brute = np.min(np.linalg.norm(surface - np.array(center), axis=1)) - 0.1
        assert p.start_clearances()["base"] == pytest.approx(brute, abs=5e-3)
    inside = Problem(robot=robot, target=Target(center=(0.3, 0.1, 0.0), radius=0.1, spin=(0, 0, 0.01),
                                                grapple_points=((1, 0, 0), (1, 0, 0))), phi0=(0.0,) * 12, T=10.0)
    assert inside.start_clearances()["base"] == pytest.approx(-(0.5 - 0.3) - 0.1)


@pytest.mark.parametrize("path", sorted(PROBLEMS.glob("*.py")), ids=lambda p: p.stem)
def test_shipped_problems_still_validate(path):
    problem = load_problem(path)
    assert min(problem.start_clearances().values()) > 0


# --- 8. default partition ------------------------------------------------------------------------
def test_default_partition_planar_is_the_papers():
    p = Problem(robot=paper_robot(), target=paper_target(), phi0=tuple(PAPER_START_PHI), T=120.0)
    assert p.independent == ("vE1x", "vE1y", "vE2x", "vE2y", "wE2")
    p = Problem(robot=paper_robot(), target=paper_target(), phi0=tuple(PAPER_START_PHI), T=120.0,
                independent=["vE1x", "vE1y", "vE2x", "vE2y"])
    assert p.independent == ("vE1x", "vE1y", "vE2x", "vE2y")


def test_default_partition_spatial_validates(urdf_robot):
    phi0 = (0.3, -1.2, 1.8, -0.6, -1.57, 0.2, -0.3, -1.2, 1.8, -0.6, 1.57, -0.2)
    p = Problem(robot=urdf_robot, phi0=phi0, T=60.0,
                target=Target(center=(1.0, 0.0, 0.0), radius=0.15, spin=(0, 0, 0.01),
                              grapple_points=((0.9, 0.1, 0.0), (0.9, -0.1, 0.0))))
    assert p.independent == ("vE1x", "vE1y", "vE1z", "vE2x", "vE2y", "vE2z", "wE2x", "wE2y", "wE2z")
    p.validate()
    terms = NumericModel(urdf_robot, p.independent).terms(p.q0)
    assert terms["S"] > 1e-3  # H̃bh^d (3×3) is regular at this start pose
    with pytest.raises(InputError, match="problem.independent must be a tuple"):
        Problem(robot=urdf_robot, target=p.target, phi0=phi0, T=60.0, independent="vE1x").validate()


# --- real arms from example-robot-data -----------------------------------------------------------
def _erd(rel: str) -> Path:
    path = ur5_urdf().parents[2] / rel
    if not path.is_file():
        pytest.skip(f"example-robot-data's {rel} is not installed")
    return path


def test_panda_fingers_and_mimic_are_locked():
    robot = dual_arm_from_urdf(_erd("panda_description/urdf/panda.urdf"), ee_frame="panda_hand_tcp")
    arm = robot.arms[0]
    assert arm.joint_names == tuple(f"arm1_panda_joint{i}" for i in range(1, 8))
    assert dict(arm.locked_joints) == {"arm1_panda_finger_joint1": 0.0, "arm1_panda_finger_joint2": 0.0}
    assert robot.n_phi == 14
    lo, hi = robot.phi_limits
    assert hi[3] == pytest.approx(-0.0698)  # the URDF's limits survive the reduction
    _assert_unique_frames(robot)


def test_kinova_continuous_joints():
    robot = dual_arm_from_urdf(_erd("kinova_description/robots/kinova.urdf"), ee_frame="j2s6s200_end_effector")
    lo, hi = robot.phi_limits
    assert np.isinf(lo[[0, 3, 5]]).all() and np.isinf(hi[[0, 3, 5]]).all()
    assert np.isfinite(lo[[1, 2, 4]]).all()
    phi = np.tile([0.0, 3.0, 2.0, 0.0, 3.0, 0.0], 2)
    NumericModel(robot, robot.default_independent).terms(robot.configuration(phi))


def test_z1_joint_and_link_named_alike_through_the_bridge():
    robot = dual_arm_from_urdf(_erd("z1_description/urdf/z1.urdf"), ee_frame="gripperStator")
    m = robot.model
    assert m.frames[m.getFrameId("arm1_gripperStator")].type == pin.FrameType.BODY
    assert dict(robot.arms[0].locked_joints) == {"arm1_jointGripper": 0.0}
    _assert_unique_frames(robot)
    F = bridge.build_functions(m, robot.all_frames)
    q = robot.configuration(np.tile([0.1, 1.0, -1.0, 0.2, 0.3, 0.4], 2))
    p, _ = F["placement_arm2_gripperStator"](q)
    assert np.allclose(p.full().ravel(), _placement(robot, q, "arm2_gripperStator").translation, atol=1e-12)


def test_xarm7_with_a_tcp_offset():
    robot = dual_arm_from_urdf(_erd("xarm_description/urdf/xarm7.urdf"), ee_frame="link_eef",
                               tcp_offset=(0.0, 0.0, 0.1))
    assert robot.n_phi == 14 and robot.ee_frames == ("arm1_tcp", "arm2_tcp")
    q = robot.configuration(np.zeros(14))
    d = _placement(robot, q, "arm1_tcp").translation - _placement(robot, q, "arm1_link_eef").translation
    assert np.linalg.norm(d) == pytest.approx(0.1)
