"""Numeric floating-base quantities from numeric Pinocchio (the reference for the bridge)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin

from rlocp.dynamics.quantities import NumpyOps, base_twist, floating_base_terms, layout_of
from rlocp.models.robot import BASE_FRAME, Robot


@dataclass
class NumericPrimitives:
    """Numeric Pinocchio results at one configuration.

    Attributes
    ----------
    M : ndarray, shape (nv, nv)
        Symmetric joint-space inertia.
    ee_jacobians : list of ndarray, shape (6, nv)
        LOCAL_WORLD_ALIGNED Jacobians of the end-effector frames.
    R_base : ndarray, shape (3, 3)
        Base rotation.
    Ag : ndarray, shape (6, nv)
        Centroidal momentum matrix (linear rows first, about the system CoM).
    """

    M: np.ndarray
    ee_jacobians: list
    R_base: np.ndarray
    Ag: np.ndarray


class NumericModel:
    """Numeric evaluator of a robot's kinematics, dynamics and the paper's quantities.

    Parameters
    ----------
    robot : Robot
    independent : sequence of str, optional
        Independent task velocities of the coordinate partition (10).
    """

    def __init__(self, robot: Robot, independent: Sequence[str] | None = None):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.layout = layout_of(robot, independent)
        self._ee_ids = [self.model.getFrameId(f) for f in robot.ee_frames]
        self._base_id = self.model.getFrameId(BASE_FRAME)

    def primitives(self, q: np.ndarray) -> NumericPrimitives:
        """Evaluate the Pinocchio primitives at ``q``, shape (nq,)."""
        m, d = self.model, self.data
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        J = [pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED).copy() for f in self._ee_ids]
        Ag = pin.computeCentroidalMap(m, d, q).copy()
        return NumericPrimitives(M=M, ee_jacobians=J, R_base=d.oMf[self._base_id].rotation.copy(), Ag=Ag)

    def terms(self, q: np.ndarray) -> dict:
        """All matrices of :func:`rlocp.dynamics.quantities.floating_base_terms` at ``q``."""
        p = self.primitives(q)
        return floating_base_terms(p.M, p.ee_jacobians, p.R_base, self.layout, NumpyOps)

    def base_twist(self, q: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """World-aligned base twist ẋ_b from momentum conservation, shape (nb,)."""
        t = self.terms(q)
        return base_twist(t["Hb"], t["Hbm"], np.asarray(dphi, dtype=float), NumpyOps)

    def base_velocity(self, q: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Full generalized velocity ``v = [ν_b; φ̇]`` with the base from zero momentum, shape (nv,)."""
        t = self.terms(q)
        xb = base_twist(t["Hb"], t["Hbm"], np.asarray(dphi, dtype=float), NumpyOps)
        return np.concatenate([t["T"] @ xb, dphi])

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Centroidal momentum ``Ag(q)·v``: linear (N·s) then angular (N·m·s) about the CoM, shape (6,)."""
        return pin.computeCentroidalMap(self.model, self.data, q) @ v

    def ee_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector positions (n_arms, 3) in m and rotations (n_arms, 3, 3)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        P = np.array([self.data.oMf[f].translation for f in self._ee_ids])
        R = np.array([self.data.oMf[f].rotation for f in self._ee_ids])
        return P, R

    def ee_task_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Task velocities of the end-effectors (planar: vx, vy, ω per arm), shape (m,)."""
        p = self.primitives(q)
        rows = list(self.robot.task_rows)
        return np.concatenate([J[rows] @ v for J in p.ee_jacobians])

    def frame_positions(self, q: np.ndarray, frames: Sequence[str]) -> np.ndarray:
        """World positions of named frames, shape (len(frames), 3), m."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMf[self.model.getFrameId(f)].translation for f in frames])
