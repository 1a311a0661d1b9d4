"""The grasping tip's clearance bound before T (rlocp.dynamics.clearance, the OCP's rows): its capsule radius relaxes as
the EE nears its grapple point, where the simulator's metric exempts the tip, and it is the full
capsule clearance from ``tip_length`` on. docs/notes/ocp-measurements.md
("The grasping tip's radius") has the solves.
"""

from __future__ import annotations

import numpy as np
import pytest

from rlocp.dynamics.clearance import arm_margins, capsule_clearance, tip_cut_fraction, tip_radius_share
from rlocp.dynamics.quantities import NumpyOps
from rlocp.models import Sphere
from rlocp.ocp import OcpSettings
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.formulation import functions
from rlocp import load_problem

from conftest import PROBLEMS


def test_tip_radius_share_is_one_from_the_tip_length_and_c1():
    ell = 0.1
    f = lambda d: float(tip_radius_share(d * d, ell))  # noqa: E731
    assert f(0.0) == 0.0
    for d in (0.1, 0.1 + 1e-9, 0.2, 3.0):
        assert f(d) == 1.0
    ds = np.linspace(0.0, 0.0999, 200)
    vals = np.array([f(d) for d in ds])
    assert np.all(np.diff(vals) > 0) and vals.max() < 1.0
    slope = (f(ell) - f(ell - 1e-6)) / 1e-6  # C¹ at ℓ: the slope from below tends to 0
    assert abs(slope) < 1e-3, slope  # against 15 /m at d = ℓ/2
    assert tip_radius_share(0.0, 0.0) == 1.0  # no exempt tip, no relaxation


def _tip_rows(fns, p, q, grapple):
    """The two grasping-tip rows of a node before T, with the given grapple points (world)."""
    pts = [[np.asarray(fns.sym[f"placement_{f}"](q)[0]).ravel() for f in a.link_frames] for a in p.robot.arms]
    rows = np.array(arm_margins(p.robot.arms, pts, fns.start.link_lengths, fns.shape, np.asarray(p.target.center, float),
                                np.eye(3), fns.shape.size_vector(), 0.0, [np.asarray(g, float) for g in grapple],
                                0.0, False, ops=NumpyOps), dtype=float)
    per_arm = len(rows) // p.robot.n_arms
    return rows[per_arm - 1::per_arm]


@pytest.mark.parametrize("name", ["ur5_pair", "xarm7_pair"])
def test_tip_keeps_its_full_radius_away_from_its_grapple_point(name):
    """From tip_length on, the tip row is the simulator's capsule clearance with the full link
    radius; at the grapple point itself, the clearance of the bare segment (radius 0)."""
    p = load_problem(PROBLEMS / f"{name}.py")
    fns = Formulation(p, OcpSettings(clearance_margin=0.0))
    Rt = p.target.radius
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = p.robot.configuration(np.asarray(p.phi0) + rng.normal(scale=0.3, size=p.robot.n_phi))
        tips, ees = [], []
        for arm in p.robot.arms:
            P = [np.asarray(fns.sym[f"placement_{f}"](q)[0]).ravel() for f in arm.link_frames]
            a, b = P[-2], P[-1]
            cut = a + (1 - tip_cut_fraction(np.linalg.norm(b - a), arm.tip_length)) * (b - a)
            tips.append((cut, b, arm.link_radius))
            ees.append(b)
        far = [e + np.array([0.0, 0.0, 0.1 + 1e-6]) for e in ees]  # just beyond tip_length
        rows = _tip_rows(fns, p, q, far)  # each |closest point − centre|² − (R + need)²
        assert rows.size == p.robot.n_arms
        for g, (a, b, r) in zip(rows, tips):
            want = capsule_clearance(a, b, Sphere(Rt), np.asarray(p.target.center), None, r)
            np.testing.assert_allclose(np.sqrt(g + (Rt + r) ** 2) - Rt - r, want, atol=1e-9)
        for g, (a, b, _) in zip(_tip_rows(fns, p, q, ees), tips):
            want = capsule_clearance(a, b, Sphere(Rt), np.asarray(p.target.center), None, 0.0)
            np.testing.assert_allclose(np.sqrt(g + Rt ** 2) - Rt, want, atol=1e-9)


def test_spatial_energy_converges_under_refinement():
    """The dual UR5's ``ocp-reduced`` optimum changes by under 2 % from N = 25 to 50 (× 4 pieces).
    With the tip's full radius kept up to T − h, it grew 6-fold (7.9e-4 → 4.8e-3 N²·m²·s), since
    the tip had to cover its 5 cm radius within h (docs/notes/ocp-measurements.md, "The grasping tip's radius")."""
    from dataclasses import replace

    from rlocp.ocp import ReducedOcp
    p = load_problem(PROBLEMS / "ur5_pair.py")
    st = p.settings_for("ocp-reduced")
    base = replace(st, solver=replace(st.solver, coarse_N=None))
    J = []
    for N in (25, 50):
        plan = ReducedOcp(replace(base, N=N)).run(p)
        assert plan.success, plan.message
        J.append(plan.stats.objective)
    assert abs(J[1] - J[0]) <= 0.02 * J[0], J


@pytest.mark.parametrize("name", ["spinning", "ur5_pair"])
def test_one_node_function_gives_the_inner_and_the_final_rows(name):
    """The transcriptions' node Function (``final`` None) takes the final node from its
    parameters: before T its clearance rows equal the inner node's, and at T the final node's
    with every grasping-tip row lifted by ``tip_offset`` (so it holds at any pose)."""
    from rlocp.ocp import ReducedOcp
    p = load_problem(PROBLEMS / f"{name}.py")
    fns = Formulation(p, p.settings_for("ocp-reduced") or ReducedOcp.settings_class())
    one = functions.path(fns, lift=False)
    inner, final = functions.path(fns, False, lift=False), functions.path(fns, True, lift=False)
    rng = np.random.default_rng(7)
    T = float(p.T)
    for _ in range(3):
        q = p.robot.configuration(np.asarray(p.phi0) + rng.normal(scale=0.3, size=p.robot.n_phi))
        v = np.zeros(p.robot.nv)
        before = fns.node_values(np.array([0.7 * T]))[:, 0]
        at_T = fns.node_values(np.array([T]))[:, 0]
        np.testing.assert_array_equal(np.asarray(one(q, v, before)[2]), np.asarray(inner(q, v, before)[2]))
        rows, want = np.asarray(one(q, v, at_T)[2]).ravel(), np.asarray(final(q, v, at_T)[2]).ravel()
        per_arm, per_arm_final = len(rows) // p.robot.n_arms, len(want) // p.robot.n_arms
        tip = per_arm - per_arm_final  # the tip rows close each arm's block
        assert tip >= 1
        for i in range(p.robot.n_arms):
            block = rows[i * per_arm:(i + 1) * per_arm]
            np.testing.assert_allclose(block[:per_arm_final], want[i * per_arm_final:(i + 1) * per_arm_final],
                                       rtol=1e-12, atol=1e-12)
            assert np.all(block[per_arm_final:] > 0.0)
