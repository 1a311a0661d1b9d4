"""The closed-chain post-grasp dynamics (docs/detumble.md): momentum, grasp drift, a hand-computable
single-arm weld, the impact, Pinocchio's own constrained dynamics, and bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rlocp import InputError, load_problem
from rlocp.postcapture import (ClosedChain, GraspSettings, Payload, PostCaptureSettings, brake_state, grasp_state,
                               simulate_post_capture)

from conftest import PROBLEMS

PAYLOAD = {"tumbling": Payload(mass=80.0), "spinning": Payload(mass=50.0, inertia=(4.0, 4.0, 6.25))}


@pytest.fixture(scope="module", params=["tumbling", "spinning"])
def problem(request):
    return load_problem(PROBLEMS / f"{request.param}.py")


def _moving_state(problem, kind="weld", seed=0):
    """The grasp at the start pose with some joint rates (an arbitrary post-impact state)."""
    r = problem.robot
    v = np.zeros(r.nv)
    v[r.nb:] = 0.02 * np.random.default_rng(seed).standard_normal(r.n_phi)
    return grasp_state(problem, problem.q0, v, problem.T, PAYLOAD[problem.name], GraspSettings(kind=kind))


@pytest.mark.parametrize("kind", ["weld", "point"])
def test_momentum_conserved_and_grasps_hold(problem, kind):
    """Joint torques are internal: the total momentum stays to 1e-9 relative, the grasps to 1e-6 m."""
    st = _moving_state(problem, kind)
    n = problem.robot.n_phi
    torque = 0.5 * np.cos(np.arange(n))
    res = simulate_post_capture(st, lambda t, q, v, h: (torque * np.sin(0.3 * t), np.zeros(0)),
                                PostCaptureSettings(duration=6.0, dt=1.0))
    assert res.success, res.message
    assert res.momentum_drift() <= 1e-9
    assert res.drift[:, :, 0].max() <= 1e-6
    if kind == "weld":
        assert res.drift[:, :, 1].max() <= 1e-6
    assert np.abs(res.wrench).max() > 1e-3  # the grasps do carry load


def test_braked_chain_turns_at_the_rigid_rate(problem):
    """Once one arm is braked the closed chain is one rigid body: its base turns at I_c(q)⁻¹ L at
    every sample (L of the grasp; spatial: ω changes as the body tumbles), to 1e-6 relative; the
    brakes' engagement keeps the momentum. Before the brakes the joints move and it does not hold."""
    from rlocp.postcapture.run import rigid_rate_errors

    st = _moving_state(problem)
    free = simulate_post_capture(st, None, PostCaptureSettings(duration=1.0, dt=1.0))
    h0 = free.momentum[0]
    assert rigid_rate_errors(st.chain, free, h0)[-1] > 1e-3  # internal motion: not yet rigid
    locked = brake_state(free, st.chain)
    assert np.abs(locked.chain.momentum(locked.q, locked.v) - h0).max() <= 1e-10 * np.abs(h0).max()
    rigid = simulate_post_capture(locked, None, PostCaptureSettings(duration=12.0, dt=3.0))
    assert rigid.success, rigid.message
    nb = problem.robot.nb
    assert np.abs(rigid.v[:, nb:problem.robot.nv]).max() <= 1e-9  # the joints stay locked
    assert rigid_rate_errors(locked.chain, rigid, h0).max() <= 1e-6
    if not problem.robot.planar:  # the common rotation does change along the tumble
        assert np.linalg.norm(rigid.omega_base[-1] - rigid.omega_base[0]) > 1e-4
    assert rigid.drift[:, :, 0].max() <= 1e-6


def _tree_with_payload(problem, q_r, mass, inertia):
    """The robot with the target welded to arm 1's last link analytically (one rigid body)."""
    r = problem.robot
    model = pin.Model(r.model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_r)
    ee = model.getFrameId(r.ee_frames[0])
    joint = model.frames[ee].parentJoint
    oMt = pin.SE3(np.eye(3), data.oMf[ee].translation + data.oMf[ee].rotation @ np.array([0.03, -0.02, 0.05]))
    placement = data.oMi[joint].actInv(oMt)
    model.appendBodyToJoint(joint, pin.Inertia(mass, np.zeros(3), inertia), placement)
    fid = model.addFrame(pin.Frame("payload", joint, placement, pin.FrameType.OP_FRAME))
    return model, model.createData(), fid, ee


def test_single_weld_equals_payload_on_the_link(problem):
    """One arm welded to the target = the target's inertia added to that arm's last link: same
    accelerations, and the grasp wrench is the target's Newton–Euler wrench about the grasp point."""
    r = problem.robot
    pay = PAYLOAD[problem.name]
    I_body = pay.inertia_matrix(problem.target)
    rng = np.random.default_rng(3)
    q_r = problem.q0.copy()
    q_r[r.nqb:] += 0.1 * rng.standard_normal(r.n_phi)
    v_r = 0.05 * rng.standard_normal(r.nv)
    tau = rng.standard_normal(r.n_phi)
    model, data, fid, ee = _tree_with_payload(problem, q_r, pay.mass, I_body)
    a_tree = pin.aba(model, data, q_r, v_r, np.concatenate([np.zeros(r.nb), tau]))

    chain = ClosedChain(r, pay, I_body, GraspSettings(arms=(0,)))
    pin.forwardKinematics(model, data, q_r, v_r, a_tree)
    pin.updateFramePlacements(model, data)
    oMt = data.oMf[fid]
    twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    q_t, v_t = chain.target_configuration(oMt.translation, oMt.rotation, twist.linear, twist.angular)
    q, v = np.concatenate([q_r, q_t]), np.concatenate([v_r, v_t])
    chain.close_grasps(q)
    a, lam = chain.accelerations(q, v, tau)
    assert np.abs(a[: r.nv] - a_tree).max() <= 1e-9 * max(1.0, np.abs(a_tree).max())

    acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    w, R = twist.angular, oMt.rotation
    I_w = R @ I_body @ R.T
    force = pay.mass * acc.linear
    moment = np.cross(oMt.translation - data.oMf[ee].translation, force) + I_w @ acc.angular + np.cross(w, I_w @ w)
    wrench_on_target = np.concatenate([force, moment])[list(chain.rows)]
    assert np.abs(-lam - wrench_on_target).max() <= 1e-9 * max(1.0, np.abs(wrench_on_target).max())


def test_impact_projects_onto_the_grasps_and_keeps_momentum(problem):
    """The grasp impulse removes the relative velocity, keeps the momentum and loses energy."""
    st = _moving_state(problem)
    ch = st.chain
    J, _, _ = ch.constraint(st.q, st.v)
    assert np.abs(J @ st.v).max() <= 1e-12
    assert np.abs(ch.momentum(st.q, st.v) - ch.momentum(st.q, st.v_minus)).max() <= 1e-10
    M = pin.crba(ch.model, ch.data, st.q)
    M = np.triu(M) + np.triu(M, 1).T
    assert st.v @ M @ st.v < st.v_minus @ M @ st.v_minus
    assert np.abs(st.impulse).max() > 0


def test_weld_agrees_with_pinocchio_constraint_dynamics():
    """Spatial welds: the KKT accelerations and wrenches against pin.constraintDynamics (6-D
    rigid constraints in LOCAL frames, no Baumgarte, at a consistent state)."""
    problem = load_problem(PROBLEMS / "tumbling.py")
    st = _moving_state(problem)
    ch = st.chain
    tau = np.linspace(-1.0, 1.0, problem.robot.n_phi)
    grasp = GraspSettings(baumgarte=0.0)
    ch.grasp = grasp
    a, lam = ch.accelerations(st.q, st.v, tau)
    m, d = ch.model, ch.model.createData()
    pin.framesForwardKinematics(m, d, st.q)
    models = pin.StdVec_RigidConstraintModel()
    for fe, fg in zip(ch._ee, ch._grasp):
        fe_, fg_ = m.frames[fe], m.frames[fg]
        models.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, m, fe_.parentJoint, fe_.placement,
                                               fg_.parentJoint, fg_.placement, pin.ReferenceFrame.LOCAL))
    datas = pin.StdVec_RigidConstraintData()
    for cm in models:
        datas.append(cm.createData())
    pin.initConstraintDynamics(m, d, models, datas)
    tau_full = ch.generalized_force(st.q, st.v, tau, None, None)
    a_pin = pin.constraintDynamics(m, d, st.q, st.v, tau_full, models, datas)
    assert np.abs(a - a_pin).max() <= 1e-8 * max(1.0, np.abs(a).max())
    # the same wrench in another frame: compare the generalized constraint force Jᵀλ
    J, _, _ = ch.constraint(st.q, st.v)
    M = pin.crba(m, d, st.q)
    M = np.triu(M) + np.triu(M, 1).T
    residual = M @ a_pin + pin.nle(m, d, st.q, st.v) - tau_full
    assert np.abs(J.T @ lam - residual).max() <= 1e-8 * max(1.0, np.abs(residual).max())


def test_bad_input_is_one_line():
    planar = load_problem(PROBLEMS / "spinning.py")
    spatial = load_problem(PROBLEMS / "tumbling.py")
    q, v = planar.q0, np.zeros(planar.robot.nv)
    cases = [
        (lambda: grasp_state(planar, q, v, planar.T, PAYLOAD["spinning"], GraspSettings(spatial=True)), "planar"),
        (lambda: grasp_state(planar, q, v, planar.T, Payload(mass=50.0)), "inertia"),
        (lambda: grasp_state(spatial, spatial.q0, np.zeros(spatial.robot.nv), spatial.T, Payload()), "mass"),
        (lambda: grasp_state(spatial, spatial.q0, np.zeros(spatial.robot.nv), spatial.T, Payload(mass=-1.0)), "mass"),
        (lambda: grasp_state(planar, q, v, planar.T, PAYLOAD["spinning"], GraspSettings(kind="glue")), "kind"),
    ]
    for call, word in cases:
        with pytest.raises(InputError) as exc:
            call()
        assert word in str(exc.value) and "\n" not in str(exc.value)


def test_post_grasp_starts_from_the_simulated_capture():
    """Item 2: the closed chain starts from the capture simulation's last sample; its residual
    relative velocity at the grasp is removed by a momentum-conserving impulse."""
    from rlocp.postcapture import grasp_from_simulation
    from rlocp.registry import get_method
    from rlocp.simulation import simulate

    problem = load_problem(PROBLEMS / "spinning.py")
    plan = get_method("strategy-a")(problem.settings_for("strategy-a")).run(problem)
    sim = simulate(problem, plan)
    st = grasp_from_simulation(problem, sim, PAYLOAD["spinning"])
    nq = problem.robot.nq
    assert np.array_equal(st.q[:nq], sim.q[-1]) and np.array_equal(st.v_minus[: problem.robot.nv], sim.v[-1])
    J, _, _ = st.chain.constraint(st.q, st.v)
    assert np.abs(J @ st.v_minus).max() > 1e-4  # the capture leaves a relative velocity
    assert np.abs(J @ st.v).max() <= 1e-12
    h0, h1 = st.chain.momentum(st.q, st.v_minus), st.chain.momentum(st.q, st.v)
    assert np.abs(h1 - h0).max() <= 1e-10 * np.abs(h0).max()
