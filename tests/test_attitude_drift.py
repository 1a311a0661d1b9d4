"""The spatial base attitude drift resolves tiny angles (rlocp.simulation.metrics.attitude_drift)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from rlocp.simulation.metrics import attitude_drift

SPATIAL = SimpleNamespace(planar=False)


def _poses(q0: Rotation, rotations: list[Rotation]) -> np.ndarray:
    """Base poses (K, 7): position zero, quaternions (x, y, z, w) of q0 then q0·R for each R."""
    quats = [q0.as_quat()] + [(q0 * r).as_quat() for r in rotations]
    return np.hstack([np.zeros((len(quats), 3)), np.array(quats)])


def test_drift_resolves_a_nanoradian():
    rng = np.random.default_rng(7)
    q0 = Rotation.from_rotvec(rng.normal(size=3))
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angles = [1e-9, 1e-7, 1e-4]
    drift = attitude_drift(SPATIAL, _poses(q0, [Rotation.from_rotvec(a * axis) for a in angles]))
    assert drift[0] == 0.0
    np.testing.assert_allclose(drift[1:], angles, rtol=1e-6)
    # the former 2·arccos(|q·q0|) cannot: near 1, |q·q0| is only known to about 1e-16, so the angle
    # comes out as 0 or as ~3e-8 rad (one ulp below 1), not as 1e-9
    qs = _poses(q0, [Rotation.from_rotvec(1e-9 * axis)])[:, 3:]
    old = 2.0 * np.arccos(np.clip(abs(qs[1] @ qs[0]), -1.0, 1.0))
    assert not np.isclose(old, 1e-9, rtol=0.5, atol=0.0)


def test_drift_at_large_angles_and_either_quaternion_sign():
    rng = np.random.default_rng(11)
    q0 = Rotation.from_rotvec(rng.normal(size=3))
    rots = [Rotation.from_rotvec(a * v / np.linalg.norm(v)) for a, v in
            zip([0.3, 1.5, 3.0, np.pi], rng.normal(size=(4, 3)))]
    poses = _poses(q0, rots)
    expected = [0.3, 1.5, 3.0, np.pi]
    np.testing.assert_allclose(attitude_drift(SPATIAL, poses)[1:], expected, rtol=1e-12, atol=1e-12)
    poses[2:, 3:] *= -1.0  # q and −q are the same rotation
    poses[1, 3:] *= 2.0    # and the quaternions need not be unit
    np.testing.assert_allclose(attitude_drift(SPATIAL, poses)[1:], expected, rtol=1e-12, atol=1e-12)
