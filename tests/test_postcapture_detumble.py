"""The detumble OCP on a small planar grid, executed by the closed-chain simulator
(docs/detumble.md), and the bad input of a detumble phase."""

from __future__ import annotations

import numpy as np
import pytest

from rlocp.postcapture import (GraspSettings, Payload, PostCaptureSettings, WheelSettings, grasp_state,
                               simulate_post_capture)
from rlocp.postcapture.detumble import DetumbleSettings, TrackDetumble, plan_detumble
from rlocp.postcapture.run import base_excursion_deg, braked_metrics, main, post_metrics
from rlocp import load_problem

from conftest import PROBLEMS

PAYLOAD = Payload(mass=80.0, inertia=(5.0, 5.0, 10.0))  # a 1 m disc of 80 kg, I_zz = m r²/2
SMALL = DetumbleSettings(horizon=20.0, N=4, substeps=1)


@pytest.fixture(scope="module")
def planar():
    return load_problem(PROBLEMS / "spinning.py")


@pytest.mark.parametrize("wheels", [False, True], ids=["no-wheels", "wheels"])
def test_planar_detumble_reaches_rest_in_the_simulator(planar, wheels):
    """The plan's terminal condition (carrier arm at rest; with wheels also the base) holds in the
    closed-chain simulator: relative rate < 1e-4 rad/s from the end of the plan on, bounds kept."""
    r = planar.robot
    wheel = WheelSettings(capacity=1.0, max_torque=0.1) if wheels else None
    state = grasp_state(planar, planar.q0, np.zeros(r.nv), planar.T, PAYLOAD, wheels=wheels)
    settings = DetumbleSettings(horizon=20.0, N=4, substeps=1, wheels=wheel)
    plan = plan_detumble(state, settings)
    assert plan.success, plan.message
    assert np.abs(plan.tau).max() <= settings.tau_max + 1e-9
    res = simulate_post_capture(state, TrackDetumble(plan, r), PostCaptureSettings(duration=60.0, dt=4.0),
                                breaks=plan.t)
    assert res.success, res.message
    m = post_metrics(state, res)
    assert res.relative_rate[0] > 1e-4  # there was a tumble to remove
    assert np.all(res.relative_rate[res.t >= settings.horizon] < 1e-4)
    assert m["momentum_drift"] <= 1e-9 and m["grasp_drift"] <= 1e-6
    if wheels:
        assert m["base_excursion_deg"] <= settings.base_excursion_deg + 0.05
        assert m["peak_wheel_momentum"] <= wheel.capacity
        assert np.abs(res.omega_base[-1]).max() < 1e-4
    else:
        # the system ends as one rigid body turning at I_c⁻¹ L; here L = 0.2 N·m·s, ω_c ≈ 3e-4 rad/s,
        # and the PD-held joints' residual motion after 40 s bounds the agreement at ~1e-6 of it
        assert m["rigid_rate_error"] <= 1e-5
        # braked at the end, the detumbled chain turns at I_c⁻¹ L of the grasp to 1e-6 relative
        b = braked_metrics(state, res, duration=10.0)
        assert b["success"] and b["momentum_drift"] <= 1e-9
        assert b["rigid_rate_error_max"] <= 1e-6


def test_planned_dynamics_agree_with_the_simulator(planar):
    """The planner's reduced chain (target on arm 1, one loop closure) against the simulator's
    full-coordinate chain: accelerations and both grasp wrenches at a moving state."""
    from rlocp.postcapture.reduced import ReducedChain

    r = planar.robot
    v = np.zeros(r.nv)
    v[r.nb:] = 0.01 * np.arange(1, r.n_phi + 1)
    st = grasp_state(planar, planar.q0, v, planar.T, PAYLOAD, wheels=True)
    fun = ReducedChain(st).functions()
    tau, h, uw = np.linspace(-0.3, 0.2, r.n_phi), np.array([0.4]), np.array([0.05])
    a, lam = st.chain.accelerations(st.q, st.v, tau, h, uw)
    x = np.concatenate([st.q[: r.nq], st.v[: r.nv], h])
    u = np.concatenate([tau, uw])
    xdot = np.array(fun["dynamics"](x, u)).ravel()
    assert np.abs(xdot[r.nq: r.nq + r.nv] - a[: r.nv]).max() <= 1e-10 * max(1.0, np.abs(a).max())
    w_rel, wrench = (np.array(y).ravel() for y in fun["outputs"](x, u))
    wb, wt = st.chain.angular_velocities(st.q, st.v)
    assert np.abs(w_rel - (wt - wb)).max() <= 1e-12
    assert np.abs(wrench + lam).max() <= 1e-10 * max(1.0, np.abs(lam).max())


def test_base_excursion_of_a_planar_turn(planar):
    q = np.tile(planar.q0, (2, 1))
    q[1, 2:4] = np.cos(0.01), np.sin(0.01)
    q[0, 2:4] = 1.0, 0.0
    assert base_excursion_deg(planar.robot, q)[1] == pytest.approx(np.degrees(0.01), rel=1e-12)


@pytest.mark.parametrize("bad, word", [
    ("DetumbleSettings(force_max=0.0)", "force_max"),
    ("DetumbleSettings(moment_max=-1.0)", "moment_max"),
    ("DetumbleSettings(wheels=WheelSettings(capacity=0.0))", "capacity"),
    ("DetumbleSettings(final_spin='minor-axis')", "final_spin"),
    ("DetumbleSettings(final_spin='major-axis', wheels=WheelSettings())", "without wheels"),
    ("DetumbleSettings(final_spin='major-axis')", "spatial model"),  # the file's problem is planar
    ("DetumbleSettings(jacobian='numeric')", "jacobian"),
])
def test_bad_detumble_settings_exit_2_in_one_line(tmp_path, capsys, bad, word):
    path = tmp_path / "bad.py"
    path.write_text(
        "from rlocp.postcapture import GraspSettings, Payload, WheelSettings\n"
        "from rlocp.postcapture.detumble import DetumbleSettings\n"
        "from rlocp.postcapture.run import DetumbleCase\n"
        "from rlocp.problem import load_problem\n"
        f"problem = load_problem({str(PROBLEMS / 'spinning.py')!r})\n"
        f"cases = (DetumbleCase('bad', problem, Payload(mass=1.0, inertia=(1, 1, 1)), GraspSettings(), {bad}),)\n")
    assert main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert word in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_the_planner_refuses_a_point_grasp(planar):
    from rlocp import InputError  # noqa: PLC0415

    st = grasp_state(planar, planar.q0, np.zeros(planar.robot.nv), planar.T, PAYLOAD, GraspSettings(kind="point"))
    with pytest.raises(InputError, match="weld"):
        plan_detumble(st, SMALL)


def test_major_axis_angle():
    """The angle to the combined body's major axis: 0 along it, 90° across it, either sign."""
    from rlocp.postcapture.run import major_axis_angle_deg

    problem = load_problem(PROBLEMS / "tumbling.py")
    st = grasp_state(problem, problem.q0, np.zeros(problem.robot.nv), problem.T, Payload(mass=80.0))
    _, axes = np.linalg.eigh(st.chain.combined_inertia(st.q))
    assert major_axis_angle_deg(st.chain, st.q, -0.01 * axes[:, 2]) == pytest.approx(0.0, abs=1e-6)
    assert major_axis_angle_deg(st.chain, st.q, axes[:, 0]) == pytest.approx(90.0, abs=1e-6)
    tilt = np.cos(0.1) * axes[:, 2] + np.sin(0.1) * axes[:, 1]
    assert major_axis_angle_deg(st.chain, st.q, tilt) == pytest.approx(np.degrees(0.1), rel=1e-9)
