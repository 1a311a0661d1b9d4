"""The torque-free tumbling target: conservation, closed forms against integration, the constant-spin
reduction to Target, the problem file, and bad input."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rlocp import InputError, Target
from rlocp.models import Box, Cylinder, Sphere, TumblingTarget
from rlocp.models.tumbling import quaternion_to_matrix

ROOT = Path(__file__).resolve().parents[1]
GENERAL_INERTIA = ((120.0, 10.0, 5.0), (10.0, 150.0, -8.0), (5.0, -8.0, 170.0))
#: (inertia, body ω0 rad/s, expected closed form): both polhode families, symmetric tops, a full tensor
CASES = [((100.0, 140.0, 190.0), (0.02, 0.01, 0.03), "elliptic"),   # L² > 2E·I2: circles the major axis
         ((100.0, 140.0, 190.0), (0.03, 0.01, 0.005), "elliptic"),  # L² < 2E·I2: circles the minor axis
         ((100.0, 100.0, 190.0), (0.02, 0.01, 0.03), "symmetric"),  # oblate top
         ((100.0, 190.0, 190.0), (0.02, -0.01, 0.03), "symmetric"),  # prolate top
         (GENERAL_INERTIA, (0.02, -0.01, 0.03), "elliptic")]
CASE_IDS = ["major", "minor", "oblate", "prolate", "full-tensor"]


def _target(inertia, omega, propagation="closed-form", attitude=None, frame="body", **kw):
    q = np.array([0.3, -0.5, 0.2, 0.78]) if attitude is None else attitude
    return TumblingTarget(inertia=inertia, attitude=tuple(q / np.linalg.norm(q)), omega=tuple(omega),
                          omega_frame=frame, center=(1.0, 0.2, -0.3),
                          grapple_points=((0.0, 0.2, 0.0), (0.0, -0.2, 0.05)),
                          normals=((0.0, 1.0, 0.0), (0.0, -1.0, 0.0)), shape=Box((0.3, 0.2, 0.1)),
                          propagation=propagation, **kw)


def _momentum_energy(target, ts):
    _, R, w_world = target.states(ts)
    I_world = R @ target.inertia_matrix() @ np.swapaxes(R, 1, 2)
    L = np.einsum("kij,kj->ki", I_world, w_world)
    return L, 0.5 * np.einsum("ki,ki->k", L, w_world)


TIMES = np.linspace(-40.0, 400.0, 221)


@pytest.mark.parametrize("propagation", ["closed-form", "integrate"])
@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_world_momentum_and_energy_are_conserved(case, propagation):
    inertia, omega, _ = case
    L, E = _momentum_energy(_target(inertia, omega, propagation), TIMES)
    tol = 1e-13 if propagation == "closed-form" else 1e-10  # closed forms: round-off; DOP853: rtol 1e-12
    assert np.abs(L - L[0]).max() <= tol * np.linalg.norm(L[0])
    assert np.abs(E - E[0]).max() <= tol * E[0]


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_closed_form_equals_numerical_integration(case):
    inertia, omega, kind = case
    a, b = _target(inertia, omega), _target(inertia, omega, "integrate")
    assert a.motion.kind == kind and b.motion.kind == "integrated"
    ca_, Ra, wa = a.states(TIMES)
    _, Rb, wb = b.states(TIMES)
    assert np.abs(Ra - Rb).max() < 1e-9
    assert np.abs(wa - wb).max() < 1e-9 * np.linalg.norm(omega)
    # and it tumbles: the world angular velocity turns by more than 10 degrees over the times
    cosang = wa @ wa[0] / (np.linalg.norm(wa, axis=1) * np.linalg.norm(wa[0]))
    assert np.degrees(np.arccos(cosang.min())) > 10.0


@pytest.mark.parametrize("case", CASES[:3], ids=CASE_IDS[:3])
def test_closed_form_satisfies_euler_and_attitude_kinematics(case):
    """Central differences of the closed form: I·ω̇ = (I·ω) × ω and Ṙ = R·[ω]×."""
    inertia, omega, _ = case
    tg = _target(inertia, omega)
    I = tg.inertia_matrix()
    ts, h = np.linspace(0.0, 300.0, 13), 1e-3
    wb = tg.omega_body(ts)
    dw = (tg.omega_body(ts + h) - tg.omega_body(ts - h)) / (2 * h)
    euler = np.linalg.solve(I, np.cross(wb @ I.T, wb).T).T
    assert np.abs(dw - euler).max() < 1e-9 * np.linalg.norm(omega) ** 2
    R = tg.poses(ts)[1]
    dR = (tg.poses(ts + h)[1] - tg.poses(ts - h)[1]) / (2 * h)
    hat = np.zeros((len(ts), 3, 3))
    hat[:, 0, 1], hat[:, 0, 2], hat[:, 1, 2] = -wb[:, 2], wb[:, 1], -wb[:, 0]
    hat -= np.swapaxes(hat, 1, 2)
    assert np.abs(dR - R @ hat).max() < 1e-8 * np.linalg.norm(omega)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("points_at", ["start", "capture"])
def test_principal_spin_reproduces_the_constant_spin_target(axis, points_at):
    inertia = (100.0, 140.0, 190.0)
    q = np.array([0.1, 0.7, -0.3, 0.5])
    q /= np.linalg.norm(q)
    R0 = quaternion_to_matrix(q)
    w_body = 0.04 * np.eye(3)[axis]
    c = np.array([1.0, 0.2, -0.3])
    r = np.array([[0.0, 0.2, 0.0], [0.0, -0.2, 0.05]])
    state_at = "start" if points_at == "start" else "capture"
    T = 25.0  # both bound to the capture time
    tg = replace(_target(inertia, w_body, attitude=q), state_at=state_at,
                 normals=tuple(map(tuple, r / np.linalg.norm(r, axis=1, keepdims=True)))).at_epoch(T)
    ref = Target(center=tuple(c), radius=0.3, spin=tuple(R0 @ w_body),
                 grapple_points=tuple(map(tuple, c + r @ R0.T)), points_at=points_at).at_epoch(T)
    assert tg.motion.kind == "principal spin"
    for t in (0.0, 3.7, 25.0, 61.0):
        for name in ("grapple_positions", "grapple_velocities", "grapple_normals"):
            assert np.abs(getattr(tg, name)(t) - getattr(ref, name)(t)).max() < 1e-14, name
        assert np.abs(tg.pose(t)[1] - ref.pose(t)[1] @ R0).max() < 1e-14
        assert np.abs(tg.angular_velocity(t) - ref.angular_velocity(t)).max() < 1e-17


def test_frames_epochs_and_linear_velocity():
    inertia, w = (100.0, 140.0, 190.0), np.array([0.02, 0.01, 0.03])
    tg = _target(inertia, w)
    R0 = tg.initial_rotation()
    world = _target(inertia, R0 @ w, frame="world")
    ts = np.linspace(0.0, 50.0, 6)
    assert np.abs(world.poses(ts)[1] - tg.poses(ts)[1]).max() < 1e-14
    moving = replace(tg, velocity=(0.01, 0.0, -0.02), state_at="capture")
    with pytest.raises(InputError, match="at_epoch"):  # stated at T, but no T given
        moving.pose(9.0)
    moving = moving.at_epoch(9.0)
    c, R = moving.pose(9.0)
    assert np.allclose(c, tg.center, atol=1e-15) and np.allclose(R, R0, atol=1e-15)
    assert np.allclose(moving.pose(0.0)[0], np.array(tg.center) - 9.0 * np.array([0.01, 0.0, -0.02]))
    # grapple velocities: v_c + ω × (p − c), against central differences of the positions
    h = 1e-4
    fd = (moving.grapple_positions(4.0 + h) - moving.grapple_positions(4.0 - h)) / (2 * h)
    assert np.abs(moving.grapple_velocities(4.0) - fd).max() < 1e-9
    n = moving.grapple_normals(4.0)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(n, np.array(tg.normals) @ moving.pose(4.0)[1].T)


def _bad(**changes):
    tg = _target((100.0, 140.0, 190.0), (0.02, 0.01, 0.03))
    return replace(tg, **changes)


@pytest.mark.parametrize("changes, words", [
    (dict(inertia=(100.0, -140.0, 190.0)), "not positive definite"),
    (dict(inertia=((100.0, 1.0, 0.0), (0.0, 140.0, 0.0), (0.0, 0.0, 190.0))), "symmetric positive-definite"),
    (dict(inertia=(10.0, 10.0, 190.0)), "triangle inequality"),
    (dict(attitude=(0.0, 0.0, 0.1, 1.0)), "unit norm"),
    (dict(attitude=np.eye(3) * 1.1), "not a rotation"),
    (dict(omega=(0.0, float("nan"), 0.0)), "NaN"),
    (dict(center=(1.0, float("inf"), 0.0)), "NaN"),
    (dict(grapple_points=((0.0, 0.25, 0.0), (0.0, -0.2, 0.0))), "off the shape's surface"),
    (dict(normals=((0.0, -1.0, 0.0), (0.0, -1.0, 0.0))), "does not point out"),
    (dict(omega_frame="inertial"), "omega_frame"),
    (dict(shape=Cylinder(0.2, -0.1)), "shape.half_length"),
    (dict(grapple_points=((0.0, 0.2, 0.0),)), "grapple_points must have shape (2, 3)"),
])
def test_bad_input_is_one_line(changes, words):
    with pytest.raises(InputError) as err:
        _bad(**changes).validate(False, 2)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_planar_problems_refuse_a_tumbling_target():
    with pytest.raises(InputError, match="spatial"):
        _bad().validate(True, 2)


def test_bad_problem_file_exits_2_with_one_line(tmp_path):
    text = (ROOT / "problems" / "tumbling.py").read_text()
    assert "attitude=(0.0, 0.0, 0.0, 1.0)" in text
    bad = tmp_path / "bad_tumbling.py"
    bad.write_text(text.replace("attitude=(0.0, 0.0, 0.0, 1.0)", "attitude=(0.0, 0.0, 0.0, 1.1)"))
    for args in (["info", str(bad)], ["solve", str(bad), "--methods", "task-level", "--out", str(tmp_path / "out")]):
        out = subprocess.run([sys.executable, "-m", "rlocp", *args], capture_output=True, text=True, timeout=300,
                             cwd=str(tmp_path))  # outside the checkout: a non-editable install
        assert out.returncode == 2, args
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and "unit norm" in lines[0], args
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def tumbling_problem():
    from rlocp import load_problem  # noqa: PLC0415
    return load_problem(ROOT / "problems" / "tumbling.py")


def test_tumbling_problem_nutates_and_starts_clear(tumbling_problem):
    p = tumbling_problem
    tg = p.target
    assert isinstance(tg, TumblingTarget) and isinstance(tg.shape, Box) and tg.motion.kind == "elliptic"
    J = np.linalg.eigvalsh(tg.inertia_matrix())
    assert 1.3 < J[1] / J[0] < 1.5 and 1.8 < J[2] / J[0] < 2.0  # small-satellite-bus ratios
    w = tg.states(np.linspace(0.0, p.T, 31))[2]
    assert np.degrees(np.abs(w).max()) < 5.0  # a few deg/s at most
    assert np.abs(w - w[0]).max() > 0.2 * np.linalg.norm(w[0])  # ω is not constant: it nutates
    assert min(p.start_clearances().values()) > 0.05
    # grapple points on opposite faces, outward normals opposite
    n = tg.grapple_normals(p.T)
    assert n[0] @ n[1] == pytest.approx(-1.0)


def test_simulator_clearance_uses_the_moving_shape(tumbling_problem):
    """The metric follows the box's pose: a link held still is scored against the box at each time."""
    from rlocp.dynamics.clearance import arms_clearance  # noqa: PLC0415
    p = tumbling_problem
    tg = p.target
    ts = np.linspace(0.0, p.T, 7)
    c, R = tg.poses(ts)
    corner = c[0] + R[0] @ np.array([0.25, 0.2, 0.12])  # a corner of the box at t = 0
    link = np.tile(np.stack([corner + [0.0, 0.0, 0.3], corner + [0.0, 0.0, 0.5]]), (len(ts), 1, 1))
    got = arms_clearance([link], [0.0], tg.shape, c, R)[:, 0]
    want = [float(tg.shape.segment_distance(R[k].T @ (link[k, 0] - c[k]), R[k].T @ (link[k, 1] - c[k])))
            for k in range(len(ts))]
    assert np.allclose(got, want, atol=1e-15) and np.ptp(got) > 0.01
    sphere = arms_clearance([link], [0.0], Sphere(0.2), c, R)[:, 0]
    s = np.linspace(0.0, 1.0, 20001)[:, None]
    dense = [np.min(np.linalg.norm(link[k, 0] + s * (link[k, 1] - link[k, 0]) - c[k], axis=1)) - 0.2
             for k in range(len(ts))]
    assert np.allclose(sphere, dense, atol=1e-9)


def test_heuristics_run_on_the_tumbling_problem_through_the_runner(tumbling_problem):
    """task-level reports its outcome as a status; strategy-b captures the moving grapple points
    (the tumbling target's, at T) without touching the box, checked by the forward simulation."""
    from rlocp.runner import run_method  # noqa: PLC0415
    p = tumbling_problem
    logs = []
    task = run_method(p, "task-level", log=logs.append)
    assert task.metrics["status"] == task.plan.status and np.isfinite(task.metrics["min_target_clearance"])
    run = run_method(p, "strategy-b", log=logs.append)
    assert run.plan.success and run.metrics["captured"], run.metrics["message"]
    goal = p.target.grapple_positions(p.T)
    assert np.abs(run.sim.ee_positions[-1] - goal).max() < p.tolerances.position
    v_goal = p.target.grapple_velocities(p.T)
    assert np.abs(run.sim.ee_velocities[-1][:, :3] - v_goal).max() < p.tolerances.velocity
    assert run.metrics["min_target_clearance"] > 0


def test_a_problem_binds_its_target_to_its_capture_time():
    """Both targets implement MovingTarget; a Problem binds its target to its T (again after a
    replace of T), so the grapple points stated at the capture are there at the new T."""
    from rlocp.models import MovingTarget  # noqa: PLC0415
    from rlocp import load_problem  # noqa: PLC0415
    from conftest import PROBLEMS  # noqa: PLC0415
    p = load_problem(PROBLEMS / "spinning.py")
    assert isinstance(p.target, MovingTarget) and p.target.points_at == "capture" and p.target.epoch == p.T
    later = replace(p, T=p.T + 30.0)
    assert later.target.epoch == p.T + 30.0 and "epoch" not in later.target.parameters()
    np.testing.assert_allclose(later.target.grapple_positions(later.T), p.target.grapple_points, atol=1e-12)
    assert np.abs(later.target.grapple_positions(p.T) - p.target.grapple_positions(p.T)).max() > 1e-3
    t = load_problem(PROBLEMS / "tumbling.py")
    assert isinstance(t.target, TumblingTarget) and isinstance(t.target, MovingTarget) and t.target.epoch == t.T
