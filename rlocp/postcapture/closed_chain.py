"""The robot and the grasped target as one closed-chain system, in full coordinates.

The target is a rigid body on its own root joint (a free flyer, or a planar joint for the planar
model), appended to a copy of the robot's Pinocchio model; each grasp is a bilateral constraint
between the gripper frame and a frame fixed on the target where the gripper closed. With the
grasp Jacobian ``J = J_ee − J_g`` (LOCAL_WORLD_ALIGNED rows of :meth:`GraspSettings.rows`), the
dynamics are the KKT system (Lagrange multipliers λ: the wrench on the gripper, world axes, about
its origin; the target feels −λ)

    M a + c = τ + Jᵀ λ,      J a = −J̇v − 2α J v − α² e       (Baumgarte, rate α),

solved by the Schur complement ``(J M⁻¹ Jᵀ) λ = γ − J M⁻¹ (τ − c)`` with a Cholesky factor of M.
The grasp wrenches are internal forces, so the total momentum is conserved whatever α is.
"""

from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
from scipy.linalg import cho_factor, cho_solve

from rlocp.errors import InputError
from rlocp.models.robot import BASE_FRAME
from rlocp.postcapture.settings import GraspSettings, Payload

#: Name of the target's root joint in the combined model.
TARGET_JOINT = "rlocp_target"

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _se3_planar(R: np.ndarray, c) -> np.ndarray:
    """Planar joint configuration (x, y, cos θ, sin θ) of a pose about z."""
    return np.array([c[0], c[1], R[0, 0], R[1, 0]])


class ClosedChain:
    """The combined model: robot (nq_r, nv_r) followed by the target's root joint.

    Parameters
    ----------
    robot : Robot
        The capture robot (planar root or free flyer).
    payload : Payload
        The target's mass and inertia (body axes, about its CoM).
    inertia : ndarray, shape (3, 3)
        Target inertia used (from :meth:`Payload.inertia_matrix`), kg·m².
    grasp : GraspSettings
        Constraint kind and Baumgarte rate.
    wheels : bool
        Reaction wheels on the base (one per base angular axis).

    Attributes
    ----------
    model : pinocchio.Model
        Robot joints, then ``TARGET_JOINT``; zero gravity.
    nq, nv, nw : int
        Configuration, velocity and wheel dimensions (nw = 0 without wheels).
    """

    def __init__(self, robot, payload: Payload, inertia: np.ndarray, grasp: GraspSettings, wheels: bool = False):
        grasp.validate(robot.planar)
        self.robot, self.grasp, self.planar = robot, grasp, robot.planar
        model = pin.Model(robot.model)
        root = pin.JointModelPlanar() if robot.planar else pin.JointModelFreeFlyer()
        self.target_joint = model.addJoint(0, root, pin.SE3.Identity(), TARGET_JOINT)
        model.appendBodyToJoint(self.target_joint, pin.Inertia(float(payload.mass), np.zeros(3), inertia),
                                pin.SE3.Identity())
        model.addFrame(pin.Frame("rlocp_target_com", self.target_joint, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        model.gravity = pin.Motion.Zero()
        self.model, self.data = model, model.createData()
        self.nq, self.nv = model.nq, model.nv
        self.nq_r, self.nv_r = robot.nq, robot.nv
        self.nw = (1 if robot.planar else 3) if wheels else 0
        self.rows = list(grasp.rows(robot.planar))
        self.arms = grasp.arm_indices(robot.n_arms)
        self.nc = len(self.rows) * len(self.arms)
        self._ee = [model.getFrameId(robot.ee_frames[k]) for k in self.arms]
        self._base = model.getFrameId(BASE_FRAME)
        self._com = model.getFrameId("rlocp_target_com")
        self._grasp: list[int] = []
        self._lock_v = np.zeros(0, dtype=int)  # velocity indices of braked joints (with_brakes)
        self._lock_q = np.zeros(0, dtype=int)
        self._lock_phi = np.zeros(0)

    @property
    def n_lock(self) -> int:
        """Number of braked joints (rows after the grasps' ``nc`` in λ)."""
        return len(self._lock_v)

    def with_brakes(self, arm: int, q: np.ndarray) -> "ClosedChain":
        """A copy of the chain with arm ``arm``'s joints braked (locked) at their angles in ``q``.

        The brakes are bilateral constraints ``φ̇_arm = 0`` (Baumgarte on ``φ_arm − φ_lock``); their
        multipliers, after the grasps' in λ, are the brake torques (N·m). One braked arm with the
        loops closed makes the whole chain rigid (braking every arm as well would be a redundant,
        singular set). The model and the grasp frames are shared with ``self``.
        """
        if not isinstance(arm, (int, np.integer)) or not 0 <= arm < self.robot.n_arms:
            raise InputError(f"brakes: arm must be an arm index below {self.robot.n_arms}, got {arm!r}")
        other = copy.copy(self)
        other.data = self.model.createData()
        joints = [self.model.joints[self.model.getJointId(jn)] for jn in self.robot.arms[arm].joint_names]
        other._lock_v = np.array([j.idx_v for j in joints], dtype=int)
        other._lock_q = np.array([j.idx_q for j in joints], dtype=int)
        other._lock_phi = np.asarray(q, dtype=float)[other._lock_q].copy()
        return other

    # --- the state at the grasp ---------------------------------------------------------------
    def target_configuration(self, c, R: np.ndarray, v_c, omega) -> tuple[np.ndarray, np.ndarray]:
        """Joint configuration and velocity of the target's root from its pose and twist.

        Parameters
        ----------
        c : array_like, shape (dim,)
            CoM in the world, m.
        R : ndarray, shape (3, 3)
            Attitude body → world.
        v_c, omega : array_like, shape (dim,) and (3,)
            CoM velocity (m/s) and angular velocity (rad/s), world axes.

        Returns
        -------
        q_t : ndarray, shape (7,) or (4,)
        v_t : ndarray, shape (6,) or (3,)
            Pinocchio's root velocity, in the body frame.
        """
        c, v_c, omega = (np.asarray(x, dtype=float) for x in (c, v_c, omega))
        if self.planar:
            v2 = R[:2, :2].T @ v_c[:2]
            return _se3_planar(R, c), np.array([v2[0], v2[1], omega[2]])
        q = np.concatenate([c, pin.Quaternion(R).normalized().coeffs()])
        return q, np.concatenate([R.T @ v_c, R.T @ omega])

    def close_grasps(self, q: np.ndarray) -> None:
        """Fix each grasp frame on the target where the gripper is at ``q`` (the grippers close).

        The residual position error of the capture is absorbed here, so the constraint error is
        zero at the grasp; the residual velocity is removed by :meth:`impact`.
        """
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, q)
        oMt = d.oMi[self.target_joint]
        ids = []
        for k, fid in zip(self.arms, self._ee):
            name = f"rlocp_grasp{k + 1}"
            placement = oMt.actInv(d.oMf[fid])
            if m.existFrame(name):
                m.frames[m.getFrameId(name)].placement = placement
                ids.append(m.getFrameId(name))
            else:
                ids.append(m.addFrame(pin.Frame(name, self.target_joint, placement, pin.FrameType.OP_FRAME)))
        self.data = m.createData()
        self._grasp = ids

    # --- kinematics of the grasps ---------------------------------------------------------------
    def _check_closed(self):
        if not self._grasp:
            raise InputError("the grasps are not closed: call close_grasps(q) first")

    def grasp_errors(self, q: np.ndarray) -> np.ndarray:
        """Constraint errors per grasp at ``q``: position (world, m) then rotation vector (rad)."""
        self._check_closed()
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, q)
        out = []
        for fe, fg in zip(self._ee, self._grasp):
            Me, Mg = d.oMf[fe], d.oMf[fg]
            rot = Mg.rotation @ pin.log3(Mg.rotation.T @ Me.rotation)
            out.append(np.concatenate([Me.translation - Mg.translation, rot]))
        return np.array(out)

    def constraint(self, q: np.ndarray, v: np.ndarray):
        """Constraint Jacobian J (nc + n_lock, nv), drift J̇v and error e at (q, v): the grasps'
        rows, then the brakes' (:meth:`with_brakes`)."""
        self._check_closed()
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, v, np.zeros(self.nv))
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        J, drift, err = [], [], []
        for fe, fg in zip(self._ee, self._grasp):
            Je = pin.getFrameJacobian(m, d, fe, _LWA)
            Jg = pin.getFrameJacobian(m, d, fg, _LWA)
            ae = pin.getFrameClassicalAcceleration(m, d, fe, _LWA).vector
            ag = pin.getFrameClassicalAcceleration(m, d, fg, _LWA).vector
            Me, Mg = d.oMf[fe], d.oMf[fg]
            e = np.concatenate([Me.translation - Mg.translation, Mg.rotation @ pin.log3(Mg.rotation.T @ Me.rotation)])
            J.append((Je - Jg)[self.rows])
            drift.append((ae - ag)[self.rows])
            err.append(e[self.rows])
        if self.n_lock:
            J.append(np.eye(self.nv)[self._lock_v])
            drift.append(np.zeros(self.n_lock))
            err.append(np.asarray(q)[self._lock_q] - self._lock_phi)
        return np.vstack(J), np.concatenate(drift), np.concatenate(err)

    # --- dynamics -------------------------------------------------------------------------------
    def generalized_force(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h_w, u_w) -> np.ndarray:
        """``[base; τ; 0_target]`` with the wheels' reaction on the base (base frame): −(u_w + ω_b × h_w)."""
        f = np.zeros(self.nv)
        nb = self.robot.nb
        f[nb: self.nv_r] = tau
        if self.nw:
            if self.planar:
                f[2] = -float(u_w[0])
            else:
                f[3:6] = -(np.asarray(u_w) + np.cross(v[3:6], h_w))
        return f

    def accelerations(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h_w=None, u_w=None):
        """Constrained accelerations and grasp wrenches.

        Parameters
        ----------
        q, v : ndarray, shape (nq,), (nv,)
        tau : ndarray, shape (n,)
            Arm joint torques, N·m.
        h_w, u_w : ndarray, shape (nw,), optional
            Wheel momentum (base frame, N·m·s) and wheel torque (N·m).

        Returns
        -------
        a : ndarray, shape (nv,)
        lam : ndarray, shape (nc + n_lock,)
            Wrench on each gripper (the target feels −λ), world axes, rows of ``rows``; then the
            brake torques (N·m), if any.
        """
        m, d = self.model, self.data
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        rhs = self.generalized_force(q, v, tau, h_w, u_w) - pin.nle(m, d, q, v)
        J, drift, err = self.constraint(q, v)
        alpha = self.grasp.baumgarte
        gamma = -drift - 2.0 * alpha * (J @ v) - alpha ** 2 * err
        fac = cho_factor(M)
        a_free = cho_solve(fac, rhs)
        MiJt = cho_solve(fac, J.T)
        lam = np.linalg.solve(J @ MiJt, gamma - J @ a_free)
        return a_free + MiJt @ lam, lam

    def impact(self, q: np.ndarray, v: np.ndarray):
        """Perfectly plastic grasp impact: the momentum-conserving projection onto ``J v = 0``
        (with brakes, also their engagement: the braked joints' rates become zero).

        Returns
        -------
        v_plus : ndarray, shape (nv,)
        impulse : ndarray, shape (nc + n_lock,)
            Impulse on each gripper, N·s and N·m·s (the target receives its opposite); then the
            brakes' angular impulses, N·m·s.
        """
        m, d = self.model, self.data
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        J, _, _ = self.constraint(q, v)
        fac = cho_factor(M)
        MiJt = cho_solve(fac, J.T)
        impulse = -np.linalg.solve(J @ MiJt, J @ v)
        return v + MiJt @ impulse, impulse

    # --- outputs --------------------------------------------------------------------------------
    def momentum(self, q: np.ndarray, v: np.ndarray, h_w=None) -> np.ndarray:
        """Total momentum about the system CoM, linear (N·s) then angular (N·m·s), with the wheels'
        (``h_w``, base frame; None: wheels at rest)."""
        h = pin.computeCentroidalMomentum(self.model, self.data, q, v).vector.copy()
        if self.nw and h_w is not None:
            if self.planar:
                h[5] += float(h_w[0])
            else:
                R = pin.Quaternion(q[3:7]).normalized().matrix()
                h[3:6] += R @ np.asarray(h_w)
        return h

    def angular_velocities(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World angular velocities of the base and of the target, shape (3,) each, rad/s."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, v)
        pin.updateFramePlacements(m, d)
        wb = pin.getFrameVelocity(m, d, self._base, _LWA).angular
        wt = pin.getFrameVelocity(m, d, self._com, _LWA).angular
        return wb.copy(), wt.copy()

    def combined_inertia(self, q: np.ndarray) -> np.ndarray:
        """Inertia of the whole system frozen rigid at ``q``, about its CoM, world axes, (3, 3) kg·m²."""
        pin.ccrba(self.model, self.data, q, np.zeros(self.nv))
        return self.data.Ig.inertia.copy()

    def rigid_rate(self, q: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The common rotation I_c⁻¹ L of the system frozen at ``q`` with total angular momentum
        ``h[3:]`` (world, N·m·s), rad/s, shape (3,) (planar: only z is used)."""
        Ic = self.combined_inertia(q)
        if self.planar:
            return np.array([0.0, 0.0, h[5] / Ic[2, 2]])
        return np.linalg.solve(Ic, h[3:6])
