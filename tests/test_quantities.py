"""Floating-base quantities: symbolic (bridge) equals numeric, momentum conservation, paper start pose."""

from __future__ import annotations

import numpy as np
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import degree_of_redundancy
from rlocp.dynamics.symbolic import QUANTITIES, SymbolicModel
from rlocp import PAPER_START_PHI

from conftest import random_configurations

PAPER_INDEPENDENT = ("vE1x", "vE1y", "vE2x", "vE2y", "wE2")


def _partition(robot):
    return PAPER_INDEPENDENT if robot.planar else robot.task_names[:-3]


@pytest.fixture(scope="module", params=["planar", "urdf"])
def models(request, planar_robot, urdf_robot):
    robot = planar_robot if request.param == "planar" else urdf_robot
    ind = _partition(robot)
    return robot, NumericModel(robot, ind), SymbolicModel(robot, ind)


def _rel_err(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float).reshape(np.shape(a))
    return float(np.abs(a - b).max()) / max(1.0, float(np.abs(b).max()))


def test_symbolic_quantities_equal_numeric(models):
    robot, num, sym = models
    names = (*QUANTITIES, "H_bh_d", "H_bh_i", "S")
    rng = np.random.default_rng(5)
    for q in random_configurations(robot, 20, seed=6):
        ref = num.terms(q)
        for name in names:
            got = sym[name](q).full()
            assert _rel_err(got, np.atleast_2d(ref[name]).reshape(got.shape)) < 1e-10, name
        dphi = rng.normal(size=robot.n_phi)
        assert _rel_err(sym["base_twist"](q, dphi).full().ravel(), num.base_twist(q, dphi)) < 1e-10
        v = num.base_velocity(q, dphi)
        assert _rel_err(sym["base_velocity"](q, dphi).full().ravel(), v) < 1e-10
        assert _rel_err(sym["momentum"](q, v).full().ravel(), num.momentum(q, v)) < 1e-10


def test_base_velocity_from_momentum_has_zero_momentum(models):
    robot, num, _ = models
    rng = np.random.default_rng(7)
    for q in random_configurations(robot, 5, seed=8):
        v = num.base_velocity(q, rng.normal(size=robot.n_phi))
        assert np.abs(num.momentum(q, v)).max() < 1e-10 * max(1.0, np.abs(v).max())


def test_reaction_null_space_gives_zero_base_angular_velocity(models):
    """(3b): φ̇ in null(H̃bm) ⇒ ω_b = 0 through momentum conservation; φ̇ outside it ⇒ ω_b ≠ 0."""
    robot, num, _ = models
    rng = np.random.default_rng(9)
    ang = list(robot.base_angular)
    for q in random_configurations(robot, 10, seed=10):
        H = num.terms(q)["H_bm_tilde"]
        _, s, Vt = np.linalg.svd(H)
        null = Vt[len(s):].T  # orthonormal basis of null(H̃bm)
        dphi = null @ rng.normal(size=null.shape[1])
        dphi /= np.linalg.norm(dphi)
        assert np.abs(num.base_twist(q, dphi)[ang]).max() < 1e-12
        outside = Vt[0]  # a direction H̃bm does not annihilate
        assert np.abs(num.base_twist(q, outside)[ang]).max() > 1e-6


def test_jg_maps_joint_rates_to_ee_velocities_with_free_base(models):
    """(5)–(6): ẋ_h = Jg·φ̇ when the base moves by momentum conservation."""
    robot, num, _ = models
    rng = np.random.default_rng(11)
    for q in random_configurations(robot, 5, seed=12):
        dphi = rng.normal(size=robot.n_phi)
        v = num.base_velocity(q, dphi)
        assert _rel_err(num.terms(q)["Jg"] @ dphi, num.ee_task_velocities(q, v)) < 1e-10


def test_partition_solves_the_task_level_constraint(planar_robot):
    """(10)–(11): ẋ^d = −(H̃^d)⁻¹·H̃^i·ẋ^i satisfies H̃bh·ẋ_h = 0."""
    num = NumericModel(planar_robot, PAPER_INDEPENDENT)
    q = planar_robot.configuration(PAPER_START_PHI)
    t = num.terms(q)
    xi = np.array([0.1, -0.2, 0.05, 0.3, 0.01])
    xd = -np.linalg.solve(t["H_bh_d"], t["H_bh_i"] @ xi)
    xh = np.zeros(6)
    xh[list(num.layout.independent)] = xi
    xh[list(num.layout.dependent)] = xd
    assert abs((t["H_bh_tilde"] @ xh).item()) < 1e-12


def test_paper_start_pose(planar_robot):
    """Section III-B, Table II: DOR = 5, S > 0, EE positions and orientations to 1e-5."""
    num = NumericModel(planar_robot, PAPER_INDEPENDENT)
    q = planar_robot.configuration(PAPER_START_PHI)
    assert degree_of_redundancy(num.layout, len(planar_robot.task_names)) == 5
    assert num.terms(q)["S"] > 0
    P, R = num.ee_poses(q)
    np.testing.assert_allclose(P[:, :2], [[0.3, 1.1], [0.7, -0.9]], atol=1e-5)
    angles = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    np.testing.assert_allclose(angles, [-1.0472, 1.0472], atol=1e-5)
    np.testing.assert_allclose(P[:, 2], 0.0, atol=1e-15)


def test_spatial_model_has_three_reactionless_rows(urdf_robot):
    num = NumericModel(urdf_robot)
    q = random_configurations(urdf_robot, 1, seed=13)[0]
    t = num.terms(q)
    assert t["H_bm_tilde"].shape == (3, urdf_robot.n_phi)
    assert t["Jg"].shape == (12, 12)
    assert degree_of_redundancy(num.layout, len(urdf_robot.task_names)) == 9


def test_centroidal_form_equals_the_crba_form_numerically(models):
    """:func:`centroidal_base_map` with numpy (the symbolic layer's form) gives the same Jg, H̃bm
    and singularity measures as the CRBA form, on the planar model and the dual UR5."""
    import pinocchio as pin
    from rlocp.dynamics.quantities import CentroidalInputs, NumpyOps, floating_base_terms
    from rlocp.models import BASE_FRAME  # noqa: PLC0415
    robot, num, _ = models
    m, d = robot.model, robot.model.createData()
    base = m.getFrameId(BASE_FRAME)
    for q in random_configurations(robot, 5, seed=13):
        p = num.primitives(q)
        pin.framesForwardKinematics(m, d, q)
        c = CentroidalInputs(Ag=p.Ag, com=pin.centerOfMass(m, d, q), base_position=d.oMf[base].translation,
                             mass=pin.computeTotalMass(m))
        got = floating_base_terms(p.M, p.ee_jacobians, p.R_base, num.layout, NumpyOps, c)
        ref = num.terms(q)
        for name in ("Jg", "H_bm_tilde", "H_bh_tilde", "gjm_index", "S"):
            assert _rel_err(got[name], np.atleast_2d(ref[name]).reshape(np.shape(got[name]))) < 1e-10, name
