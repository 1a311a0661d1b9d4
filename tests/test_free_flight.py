"""Free flight: the OCP's symbolic dynamics and the simulator's plant are the same zero-gravity
free-floating system, for URDF robots of two structures.

- The bridge's symbolic ``aba`` (what the OCP integrates) against the simulator's own right-hand
  side (``_FreeFloatingPlant``, numeric Pinocchio, which zeroes gravity itself) at random states
  with non-zero velocities and torques, the base unactuated: generalized force ``[0_base; τ]``.
- The plant's accelerations conserve the momentum (no gravity, no base wrench).
- A robot built from a URDF has zero gravity in its numeric model, and the symbolic
  ``rnea(q, 0, 0)`` (the gravity torque) is zero.

Robots: two UR5 (6 joints each, ``tests/conftest.py``) and two xArm7 (7 joints, a different chain
with tight joint limits, a tool centre point 0.1 m beyond ``link_eef``), both on a free flyer.
Run with ``-s`` to see the measured figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.symbolic import SymbolicModel
from rlocp import dual_arm_from_urdf
from rlocp.simulation import JointReference, SimulationSettings
from rlocp.simulation.simulator import _FreeFloatingPlant

from conftest import example_urdf, random_configurations

N_STATES = 20
REL_TOL = 1e-9


def xarm7_urdf() -> Path:
    """example-robot-data's xArm7 URDF."""
    return example_urdf("xarm_description/urdf/xarm7.urdf")


@pytest.fixture(scope="module")
def xarm_robot():
    return dual_arm_from_urdf(xarm7_urdf(), ee_frame="link_eef", tcp_offset=(0.0, 0.0, 0.1))


@pytest.fixture(scope="module", params=["urdf_robot", "xarm_robot"])
def robot(request):
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="module")
def symbolic(robot):
    return SymbolicModel(robot)


def random_states(robot, seed: int = 0):
    """``N_STATES`` states (q, v) and joint torques τ (N·m): base near the origin with a random
    attitude, arm angles in [−π, π], v ~ N(0, 1) (m/s, rad/s), τ ~ N(0, 10²)."""
    rng = np.random.default_rng(seed)
    for q in random_configurations(robot, N_STATES, seed=seed):
        yield q, rng.normal(size=robot.nv), rng.normal(scale=10.0, size=robot.n_phi)


def plant_acceleration(robot, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """v̇ from the simulator's plant at (q, v) with joint torques τ.

    The PD gains are zero and τ is the feedforward (held), so the plant applies exactly
    ``[0_base; τ]``. The plant's base chart is anchored at q, so its state maps back to q.
    """
    n = robot.n_phi
    ref = JointReference(np.array([0.0, 1.0]), np.zeros((2, n)), np.zeros((2, n)))
    plant = _FreeFloatingPlant(robot, SimulationSettings(kp=0.0, kd=0.0), ref, np.tile(tau, (2, 1)),
                               np.array([0.0, 1.0]), q)
    plant.set_segment(0.0)
    y = plant.initial_state(q, v)
    np.testing.assert_allclose(plant.configuration(y), q, atol=1e-15)
    return plant(0.0, y)[plant.ns:]


def test_urdf_robot_has_zero_gravity(robot, symbolic):
    """The numeric model (and NumericModel's) has zero gravity, Pinocchio's numeric gravity torque
    is zero, and so is the symbolic rnea(q, 0, 0) that the OCP's Functions are built from."""
    assert np.all(robot.model.gravity.vector == 0)
    assert np.all(NumericModel(robot).model.gravity.vector == 0)
    data = robot.model.createData()
    zero = np.zeros(robot.nv)
    worst_num = worst_sym = 0.0
    for q in random_configurations(robot, N_STATES, seed=1):
        worst_num = max(worst_num, np.max(np.abs(pin.rnea(robot.model, data, q, zero, zero))))
        worst_sym = max(worst_sym, np.max(np.abs(np.asarray(symbolic["rnea"](q, zero, zero)))))
    print(f"\n{robot.name}: max |rnea(q, 0, 0)| numeric {worst_num:.1e}, symbolic {worst_sym:.1e} N·m")
    assert worst_num == 0.0 and worst_sym == 0.0
    # a real URDF arm weighs something: the same model under Earth gravity has a gravity torque
    heavy = pin.Model(robot.model)
    heavy.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
    assert np.max(np.abs(pin.rnea(heavy, heavy.createData(), q, zero, zero))) > 1.0


def test_symbolic_aba_matches_the_simulator_plant(robot, symbolic):
    """aba(q, v, [0_base; τ]) of the bridge equals the plant's v̇ to 1e-9 relative at 20 random
    states with non-zero velocities and torques."""
    aba = symbolic["aba"]
    worst = 0.0
    for q, v, tau in random_states(robot):
        a_plant = plant_acceleration(robot, q, v, tau)
        a_sym = np.asarray(aba(q, v, np.concatenate([np.zeros(robot.nb), tau]))).ravel()
        assert np.linalg.norm(a_plant) > 1e-3  # a state that really accelerates
        worst = max(worst, np.linalg.norm(a_sym - a_plant) / np.linalg.norm(a_plant))
    print(f"\n{robot.name}: symbolic aba against the plant, max relative error {worst:.1e} "
          f"over {N_STATES} states")
    assert worst < REL_TOL


def test_plant_accelerations_conserve_momentum(robot):
    """ḣ = A_g(q)·v̇ + Ȧ_g(q, v)·v = 0 for the plant's v̇: no gravity and no wrench on the base
    (under gravity the linear part would be m·g, about 5e3 N for a 500 kg base)."""
    data = robot.model.createData()
    worst, scale = 0.0, 0.0
    for q, v, tau in random_states(robot, seed=2):
        a = plant_acceleration(robot, q, v, tau)
        dAg = pin.computeCentroidalMapTimeVariation(robot.model, data, q, v)
        Ag = data.Ag
        hdot = Ag @ a + dAg @ v
        worst = max(worst, np.max(np.abs(hdot)))
        scale = max(scale, np.max(np.abs(Ag @ a)))
    print(f"\n{robot.name}: max |dh/dt| {worst:.1e} (N, N·m) against |A_g v̇| up to {scale:.1e}")
    assert scale > 1.0 and worst < 1e-9 * scale
