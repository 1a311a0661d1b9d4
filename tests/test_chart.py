"""The branch-free root-joint chart (rlocp.dynamics.chart) against numeric Pinocchio, and the exact
second derivatives that the bridge's integrate lacks near a zero rotation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from rlocp.dynamics.chart import RootChart

from conftest import random_configurations


@pytest.fixture(scope="module", params=["planar", "urdf"])
def robot(request, planar_robot, urdf_robot):
    return planar_robot if request.param == "planar" else urdf_robot


def _fd_hessian(grad, x, d=1e-5):
    """Central finite differences of a gradient callable at x."""
    H = np.zeros((x.size, x.size))
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = d
        H[:, i] = (grad(x + e) - grad(x - e)) / (2 * d)
    return H


def test_rate_matches_pinocchio_integrate(robot):
    """(retract-free) d/dt of the coordinates: (integrate(q, v·dt) − q)/dt → rate(q, v)."""
    chart = RootChart(robot)
    rng = np.random.default_rng(0)
    for q in random_configurations(robot, 5):
        v = rng.normal(size=robot.nv)
        dt = 1e-7
        fd = (pin.integrate(robot.model, q, v * dt) - q) / dt
        np.testing.assert_allclose(np.asarray(chart.rate(q, v)).ravel(), fd, atol=1e-5)


def test_retract_and_error_agree_with_pinocchio_to_first_order(robot):
    """retract(q, δ) and error(q_a, q_b) equal pinocchio's integrate and difference up to O(|δ|²),
    and error inverts retract at first order (zero exactly at δ = 0)."""
    chart = RootChart(robot)
    rng = np.random.default_rng(1)
    q = random_configurations(robot, 1, seed=3)[0]
    np.testing.assert_allclose(np.asarray(chart.error(q, q)).ravel(), 0.0, atol=1e-14)
    for scale in (1e-2, 1e-3):
        d = scale * rng.normal(size=robot.nv)
        qr = np.asarray(chart.retract(q, d)).ravel()
        qp = pin.integrate(robot.model, q, d)
        assert np.abs(qr - qp).max() < 10 * scale ** 2
        e = np.asarray(chart.error(q, qp)).ravel()
        assert np.abs(e - pin.difference(robot.model, q, qp)).max() < 10 * scale ** 2
        assert np.abs(np.asarray(chart.error(q, qr)).ravel() - d).max() < 10 * scale ** 2


def test_chart_hessians_are_exact_at_zero_rotation(robot):
    """The chart's second derivatives match finite differences of its gradient at δ = 0, where an
    OCP holding the base attitude sits; the bridge's integrate (Pinocchio's small-angle Taylor
    branch) does not there, which is why the transcription uses the chart."""
    chart = RootChart(robot)
    q = random_configurations(robot, 1, seed=4)[0]
    d = ca.SX.sym("d", robot.nv)
    w = np.random.default_rng(2).normal(size=robot.nq)
    v = np.random.default_rng(3).normal(size=robot.nv)
    scalars = (ca.dot(w, chart.retract(q, d)),
               ca.dot(w, chart.normalize(chart.retract(q, d) + 1e-3 * chart.rate(q, v))),
               ca.dot(w[:robot.nv], chart.error(q, chart.retract(q, d))))
    for f in scalars:
        H = np.asarray(ca.Function("H", [d], [ca.hessian(f, d)[0]])(np.zeros(robot.nv)))
        grad = ca.Function("g", [d], [ca.gradient(f, d)])
        Hfd = _fd_hessian(lambda x: np.asarray(grad(x)).ravel(), np.zeros(robot.nv))
        np.testing.assert_allclose(H, Hfd, atol=1e-6)


def test_bridge_integrate_hessian_is_wrong_at_zero_rotation(planar_robot):
    """Documents the reason for the chart (docs/notes/ocp-measurements.md,
    "Why the full transcription did not converge before"): at a zero rotation the bridge's
    Hessian of integrate differs from finite differences by a large fraction of its size. If a
    future Pinocchio fixes its expansion, this test fails and the note can go."""
    from rlocp import bridge
    fns = bridge.build_functions(planar_robot.model, [])
    q = random_configurations(planar_robot, 1, seed=5)[0]
    d = ca.SX.sym("d", planar_robot.nv)
    w = np.random.default_rng(0).normal(size=planar_robot.nq)
    f = ca.dot(w, fns["integrate"](q, d))
    H = np.asarray(ca.Function("H", [d], [ca.hessian(f, d)[0]])(np.zeros(planar_robot.nv)))
    grad = ca.Function("g", [d], [ca.gradient(f, d)])
    Hfd = _fd_hessian(lambda x: np.asarray(grad(x)).ravel(), np.zeros(planar_robot.nv), d=1e-3)
    assert np.abs(H - Hfd).max() > 0.1 * np.abs(Hfd).max()
