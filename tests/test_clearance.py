"""The one clearance module (rlocp.dynamics.clearance): the exact capsule distances of the
simulator's metric and the start check, the tip rule, and the OCP's C¹ rows, whose numpy and
CasADi evaluations must agree (the same ops) on the planar paper robot and a spatial UR5 pair.

Every check compares against an independent computation: hand-made geometry, brute-force
sampling along the segments, or numeric Pinocchio against the symbolic bridge.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from rlocp.dynamics.clearance import (arm_margins, arms_clearance, capsule_clearance, cut_point, grasping_mask,
                                      tip_cut_fraction, tip_margins)
from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import CasadiOps, NumpyOps
from rlocp.dynamics.symbolic import symbolic_model
from rlocp.models import Sphere
from rlocp import load_problem

from conftest import PROBLEMS, random_configurations


@pytest.fixture(scope="module")
def stationary():
    return load_problem(PROBLEMS / "stationary.py")


def ball(a, b, c, r, link_radius=0.0):
    """:func:`capsule_clearance` of capsules [a, b] from a ball (a disc in 2-D) of radius r about c."""
    return capsule_clearance(np.asarray(a, float), np.asarray(b, float), Sphere(r), np.asarray(c, float), None,
                             link_radius)


def polyline(P, c, r, link_radius=0.0):
    """The clearance of every link of the chain P (n, dim) from the ball, shape (n − 1,)."""
    P = np.asarray(P, float)
    return ball(P[..., :-1, :], P[..., 1:, :], c, r, link_radius)


def arms(pts, radii, c, r, tip_lengths=None, grasping=None):
    """:func:`arms_clearance` from a ball at rest about c: ``pts`` per arm (n, dim) → (n_arms,), or
    (K, n, dim) → (K, n_arms)."""
    one = all(np.ndim(P) == 2 for P in pts)
    pts = [np.asarray(P, float)[None] if one else np.asarray(P, float) for P in pts]
    K, dim = pts[0].shape[0], pts[0].shape[-1]
    out = arms_clearance(pts, radii, Sphere(r), np.broadcast_to(np.asarray(c, float), (K, dim)),
                         np.broadcast_to(np.eye(3), (K, 3, 3)), tip_lengths=tip_lengths, grasping=grasping)
    return out[0] if one else out


# --- the exact distances (the simulator's metric and the start check) ---------------------------
def test_clearance_hand_made_cases():
    c, r = np.array([2.0, 1.0]), 0.5
    # a segment through the centre: the whole radius inside
    assert ball([1.0, 1.0], [3.0, 1.0], c, r) == pytest.approx(-0.5)
    # a chord 0.3 m from the centre: 0.2 m deep
    assert ball([1.0, 1.3], [3.0, 1.3], c, r) == pytest.approx(-0.2)
    # far away, the nearest point an end point: sqrt(1 + 4) − r
    assert ball([3.0, 3.0], [4.0, 4.0], c, r) == pytest.approx(math.sqrt(5.0) - 0.5)
    # far away, nearest point inside the segment
    assert ball([0.0, -1.0], [0.0, 3.0], c, r) == pytest.approx(1.5)
    # touching from outside and a degenerate segment (a point)
    assert ball([2.5, -1.0], [2.5, 3.0], c, r) == pytest.approx(0.0, abs=1e-15)
    assert ball([2.0, 1.2], [2.0, 1.2], c, r) == pytest.approx(-0.3)
    # 3-D capsule (radius 0.2) against a sphere (radius 0.3)
    a, b = np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0])
    assert ball(a, b, [1.0, 0.0, 0.0], 0.3, link_radius=0.2) == pytest.approx(0.5)
    assert ball(a, b, [0.5, 0.0, 0.0], 0.3, link_radius=0.2) == pytest.approx(0.0, abs=1e-15)
    assert ball(a, b, [0.1, 0.0, 2.0], 0.3, link_radius=0.2) == pytest.approx(
        math.hypot(0.1, 1.0) - 0.5)
    # a polyline: the minimum is on its second segment
    P = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 1.0]])
    assert polyline(P, c, r).tolist() == pytest.approx([1.0 - 0.5, -0.5])  # (1, 1) is 1 m away


@pytest.mark.parametrize("dim", [2, 3])
def test_segment_distance_matches_dense_sampling(dim):
    rng = np.random.default_rng(dim)
    a, b, p = (rng.normal(size=(200, dim)) for _ in range(3))
    s = np.linspace(0.0, 1.0, 20001)
    pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    brute = np.min(np.linalg.norm(pts - p[:, None, :], axis=-1), axis=1)
    exact = ball(a, b, p, 0.0)
    assert np.all(exact <= brute + 1e-12)
    assert np.max(brute - exact) < 1e-3 * np.max(np.linalg.norm(b - a, axis=1)) / 20000 * 20


def test_arm_clearance_of_the_paper_robot(stationary):
    """The start pose is clear of the target; moving the target onto a link makes it negative."""
    robot = stationary.robot
    nm = NumericModel(robot)
    q0 = stationary.q0
    pts = [nm.frame_positions(q0, arm.link_frames)[:, :2] for arm in robot.arms]
    c, r = np.asarray(stationary.target.center), stationary.target.radius
    got = arms(pts, [0.0, 0.0], c, r)
    brute = [min(np.min(np.linalg.norm(P[i] + np.linspace(0, 1, 5001)[:, None] * (P[i + 1] - P[i]) - c, axis=1))
                 for i in range(len(P) - 1)) - r for P in pts]
    assert got == pytest.approx(brute, abs=1e-6)
    assert np.all(got > 0)
    mid = 0.5 * (pts[0][1] + pts[0][2])  # the middle of arm 1's second link
    assert arms(pts, [0.0, 0.0], mid, 0.1)[0] == pytest.approx(-0.1)


def test_tip_cut_fraction():
    """The exempt fraction of the last link: tip_length of it, at most half."""
    assert tip_cut_fraction(1.0, 0.1) == pytest.approx(0.1) and isinstance(tip_cut_fraction(1.0, 0.1), float)
    assert tip_cut_fraction(0.1, 0.1) == 0.5 and tip_cut_fraction(0.0823, 0.1) == 0.5  # capped at half
    assert tip_cut_fraction(1.0, 0.0) == 0.0 and tip_cut_fraction(0.0, 0.1) == 0.0
    np.testing.assert_allclose(tip_cut_fraction(np.array([2.0, 0.1, 0.0]), 0.1), [0.05, 0.5, 0.0])


def test_capsule_clearance_with_a_radius_at_a_known_distance():
    """Capsules of radius 0.05: the sphere's centre is 0.5 m from the first link (its nearest point
    inside the link) and farther from the second, so the clearance is 0.5 − R − r exactly."""
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    c, R, r = np.array([0.5, 0.4, 0.3]), 0.2, 0.05
    assert polyline(P, c, R, r).tolist() == pytest.approx([0.5 - R - r, math.hypot(0.5, 0.3) - R - r],
                                                                       abs=1e-15)
    assert arms([P], [r], c, R)[0] == pytest.approx(0.25, abs=1e-15)
    assert arms([P], [0.3], c, R)[0] == pytest.approx(0.0, abs=1e-15)  # touching
    assert arms([P], [0.4], c, R)[0] == pytest.approx(-0.1, abs=1e-15)  # overlapping
    # one call scores every sample of every arm: shape (K, n_arms)
    got = arms([np.stack([P, P + [0.0, 0.0, 1.0]]), np.stack([P, P])], [r, 0.0], c, R)
    assert got.shape == (2, 2)
    np.testing.assert_allclose(got, [[0.25, 0.3], [math.hypot(0.4, 0.7) - R - r, 0.3]], atol=1e-15)


@pytest.mark.parametrize("last,depth,tip_length,r,expected", [
    (1.0, 0.05, 0.1, 0.0, 0.05),     # the tip inside by less than tip_length: clear by the difference
    (1.0, 0.15, 0.1, 0.0, -0.05),    # inside beyond it: the link's body cuts the sphere
    (1.0, 0.05, 0.02, 0.0, -0.03),   # a shorter grasping end exempts less
    (1.0, 0.05, 0.0, 0.0, -0.05),    # no grasping end: the whole link counts
    (1.0, 0.02, 0.1, 0.05, 0.03),    # a capsule: its round end reaches r beyond the cut point
    (0.1, 0.08, 0.1, 0.0, -0.03),    # a 0.1 m last link: only its half (0.05 m) is exempt
])
def test_tip_exemption_uses_tip_length(last, depth, tip_length, r, expected):
    """The last link [0, last] along x points at the centre of a sphere of radius 0.3 with its tip
    ``depth`` m inside: only the last min(tip_length, last/2) m of it are exempt."""
    P = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [last, 0.0, 0.0]])
    R = 0.3
    c = np.array([last + R - depth, 0.0, 0.0])
    assert arms([P], [r], c, R)[0] == pytest.approx(-depth - r, abs=1e-12)
    got = arms([P], [r], c, R, tip_lengths=[tip_length])[0]
    assert got == pytest.approx(expected, abs=1e-12)
    assert bool(got < 0) == (depth + r > min(tip_length, 0.5 * last))
    # where the arm is not grasping, its grasping end counts like the rest of the link
    both = arms([np.stack([P, P])], [r], c, R, tip_lengths=[tip_length], grasping=[[True], [False]])
    assert both[:, 0] == pytest.approx([expected, -depth - r], abs=1e-12)


def test_grasping_mask():
    ee = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    g = np.array([[[0.05, 0.0], [1.0, 0.2]]])
    assert grasping_mask(ee, g, [0.1, 0.1]).tolist() == [[True, False]]
    assert grasping_mask(ee, g, [0.01, 0.3]).tolist() == [[False, True]]




# --- the OCP's rows: numpy and CasADi through the same ops ------------------------------------------
def _rows_numeric_and_symbolic(problem, q, t, final, margin=0.01):
    """:func:`arm_margins` at ``q`` and time ``t`` from numeric Pinocchio (NumpyOps) and from the
    bridge's SX placements (CasadiOps) evaluated at the same ``q``."""
    robot, target = problem.robot, problem.target
    T = float(problem.T)
    centers, rotations = target.poses(np.array([t]))
    c3 = np.zeros(3)
    c3[:centers.shape[1]] = centers[0]
    grapple = [np.pad(g, (0, 3 - len(g))) for g in np.asarray(target.grapple_positions(t), float)]
    dim, size = target.dim, target.shape.size_vector()
    nm = NumericModel(robot)
    lengths = [np.linalg.norm(np.diff(nm.frame_positions(problem.q0, a.link_frames), axis=0), axis=1).tolist()
               for a in robot.arms]
    tip = float(tip_margins(T, [t], margin)[0])
    extra = dict(body_margin=margin, tip_offset=0.0) if final is None else {}
    num_pts = [list(nm.frame_positions(q, a.link_frames)[:, :dim]) for a in robot.arms]
    num = arm_margins(robot.arms, num_pts, lengths, target.shape, c3, rotations[0], size, margin, grapple, tip,
                      final, ops=NumpyOps, **extra)
    sym = symbolic_model(robot)
    qs = ca.SX.sym("q", robot.nq)
    sym_pts = [[sym[f"placement_{f}"](qs)[0][:dim] for f in a.link_frames] for a in robot.arms]
    rows = arm_margins(robot.arms, sym_pts, lengths, target.shape, ca.DM(c3), ca.DM(rotations[0]), ca.DM(size),
                       margin, [ca.DM(g) for g in grapple], tip, final, ops=CasadiOps, **extra)
    got = np.asarray(ca.Function("rows", [qs], [ca.vertcat(*rows)])(q)).ravel()
    return np.array([float(x) for x in num]), got


@pytest.mark.parametrize("name", ["spinning.py", "tumbling.py"])
def test_ocp_rows_agree_in_numpy_and_casadi(name):
    """The planar disc and the UR5 pair's tumbling box: the same rows, to round-off, at random
    configurations, for an inner node, the final node and the one-Function form (``final`` None)."""
    problem = load_problem(PROBLEMS / name)
    T = float(problem.T)
    for q in random_configurations(problem.robot, 3, seed=4):
        for t, final in ((0.3 * T, False), (T, True), (0.9 * T, None)):
            num, sym = _rows_numeric_and_symbolic(problem, q, t, final)
            n_rows = sum(len(a.link_frames) - 1 for a in problem.robot.arms) + (0 if final else problem.robot.n_arms)
            assert len(num) >= n_rows
            np.testing.assert_allclose(sym, num, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(num).max()))


def test_ocp_rows_and_the_metric_agree_on_a_disc():
    """For a disc the row of a whole link is exact: ``≥ 0`` exactly where the metric's clearance of
    that capsule is at least the margin (the sign of ``|closest|² − (R + r + margin)²``)."""
    problem = load_problem(PROBLEMS / "spinning.py")
    robot, target = problem.robot, problem.target
    nm = NumericModel(robot)
    centers, rotations = target.poses(np.array([0.0]))
    c3 = np.append(centers[0], 0.0)
    margin, seen = 0.05, 0
    for q in random_configurations(robot, 20, seed=7):
        pts = [list(nm.frame_positions(q, a.link_frames)[:, :2]) for a in robot.arms]
        lengths = [[1.0] * (len(p) - 1) for p in pts]
        rows = arm_margins(robot.arms, pts, lengths, target.shape, c3, rotations[0], target.shape.size_vector(),
                           margin, [np.zeros(3)] * robot.n_arms, 0.0, False, ops=NumpyOps)
        k = 0
        for a, P in zip(robot.arms, pts):
            for j in range(len(P) - 2):  # the whole links (the last one is split into body and tip)
                d = ball(P[j], P[j + 1], centers[0], target.shape.radius, a.link_radius)
                assert (float(rows[k]) >= 0) == (d >= margin), (d, rows[k])
                seen += d < margin
                k += 1
            k += 2
    assert seen > 0  # some links came nearer than the margin


def test_the_cut_point_is_where_the_tip_begins():
    """The body [A, C] and the tip [C, B] of a last link share C = A + (1 − f)(B − A), f of tip_length."""
    A, B = np.array([0.0, 0.0]), np.array([0.4, 0.3])
    C = cut_point(A, B, tip_cut_fraction(0.5, 0.1))
    assert np.linalg.norm(B - C) == pytest.approx(0.1, abs=1e-15)
    assert np.linalg.norm(C - A) == pytest.approx(0.4, abs=1e-15)
