"""Joint trajectories: the interpolated PD reference, the sampled outputs of a simulation, and a
plan built from joint samples.

- :class:`JointReference` turns a plan's samples into φ_d(t), φ̇_d(t) for the PD law (13).
- :func:`sample_outputs` computes, from the simulated states, everything a :class:`SimResult`
  reports: base pose and twist, end-effector poses and velocities, torques, momentum, the paper's
  indices and the target clearance (the grasping ends exempt while grasping:
  :func:`~rlocp.simulation.collision.grasping_mask`).
- :func:`plan_from_joint_trajectory` makes a :class:`~rlocp.results.PlanResult` from arm joint
  samples alone (the base follows from zero momentum), to simulate a joint motion that no planner
  produced (tests, benchmarks, hand-made motions).
"""

from __future__ import annotations

import bisect
from typing import Sequence

import numpy as np
import pinocchio as pin

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, base_twist, floating_base_terms, layout_of
from rlocp.models.robot import BASE_FRAME
from rlocp.results import STATUS_SUCCESS, PlanResult
from rlocp.simulation.collision import arms_shape_clearance, grasping_mask


class JointReference:
    """Piecewise-polynomial φ_d(t), φ̇_d(t) through a plan's joint samples.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Strictly increasing sample times, s.
    phi : ndarray, shape (K, n)
        Joint angles at the samples, rad.
    dphi : ndarray, shape (K, n)
        Joint rates at the samples, rad/s.
    mode : {"quintic", "hermite", "linear"}
        ``"quintic"``: quintic Hermite through the angles, the planned rates and accelerations
        estimated from the rates (second-order differences), so φ_d is C² and the PD torque has
        no kinks at the samples. ``"hermite"``: cubic Hermite through angles and rates (C¹).
        ``"linear"``: angles and rates each interpolated linearly. φ̇_d is the derivative of
        φ_d except for ``"linear"``.
        Outside [t[0], t[-1]] the end values are held.
    """

    def __init__(self, t: np.ndarray, phi: np.ndarray, dphi: np.ndarray, mode: str = "quintic"):
        if mode not in ("quintic", "hermite", "linear"):
            raise ValueError(f"unknown interpolation {mode!r}")
        self.t = np.asarray(t, dtype=float)
        self._t_list = self.t.tolist()
        phi, dphi = np.asarray(phi, dtype=float), np.asarray(dphi, dtype=float)
        K, n = phi.shape
        self.n = n
        # [φ_d, φ̇_d](s) = Σ_i s^i · CD[k, i] on interval k, with s = (t − t_k)/h_k in [0, 1]
        CD = np.zeros((max(K - 1, 1), 6, 2 * n))
        if K == 1:
            CD[0, 0, :n] = phi[0]
            self._h = [1.0]
        else:
            h = np.diff(self.t)[:, None]
            p0, p1, m0, m1 = phi[:-1], phi[1:], h * dphi[:-1], h * dphi[1:]  # slopes in s
            C = CD[:, :, :n]
            if mode == "quintic":
                acc = _sample_accelerations(self.t, dphi)
                a0, a1 = h * h * acc[:-1], h * h * acc[1:]
                C[:, 0], C[:, 1], C[:, 2] = p0, m0, 0.5 * a0
                C[:, 3] = 10 * (p1 - p0) - 6 * m0 - 4 * m1 - 1.5 * a0 + 0.5 * a1
                C[:, 4] = -15 * (p1 - p0) + 8 * m0 + 7 * m1 + 1.5 * a0 - a1
                C[:, 5] = 6 * (p1 - p0) - 3 * (m0 + m1) - 0.5 * a0 + 0.5 * a1
            elif mode == "hermite":
                C[:, 0], C[:, 1] = p0, m0
                C[:, 2] = 3 * (p1 - p0) - 2 * m0 - m1
                C[:, 3] = 2 * (p0 - p1) + m0 + m1
            if mode == "linear":
                C[:, 0], C[:, 1] = p0, p1 - p0
                CD[:, 0, n:], CD[:, 1, n:] = dphi[:-1], dphi[1:] - dphi[:-1]
            else:
                for i in range(5):  # the derivative, d/dt = (1/h) d/ds
                    CD[:, i, n:] = (i + 1) * C[:, i + 1] / h
            self._h = h[:, 0].tolist()
        self._CD = CD
        self._k = 0  # last interval, a hint for the next look-up

    def stacked(self, t: float) -> np.ndarray:
        """``[φ_d; φ̇_d]`` at time ``t`` (s), shape (2n,), rad and rad/s."""
        tl, k = self._t_list, self._k
        if not (tl[k] <= t < tl[k + 1] if k + 1 < len(tl) else False):
            k = min(max(bisect.bisect_right(tl, t) - 1, 0), len(self._h) - 1)
            self._k = k
        s = (t - tl[k]) / self._h[k]
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        s2 = s * s
        return np.array((1.0, s, s2, s2 * s, s2 * s2, s2 * s2 * s)) @ self._CD[k]

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """φ_d (rad) and φ̇_d (rad/s) at time ``t`` (s), each shape (n,)."""
        r = self.stacked(t)
        return r[: self.n], r[self.n:]

    def eval_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """φ_d and φ̇_d at many times, each shape (len(t), n)."""
        out = np.array([self.stacked(float(ti)) for ti in np.asarray(t, dtype=float)]).reshape(-1, 2 * self.n)
        return out[:, : self.n], out[:, self.n:]


def _sample_accelerations(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """φ̈ at the samples from the rates: the slope of the parabola through three neighbouring
    samples (second order on a non-uniform grid), one-sided at the ends. Shape (K, n)."""
    K = len(t)
    if K == 2:
        a = (v[1] - v[0]) / (t[1] - t[0])
        return np.stack([a, a])
    out = np.empty_like(v)
    h0 = (t[1:-1] - t[:-2])[:, None]
    h1 = (t[2:] - t[1:-1])[:, None]
    out[1:-1] = (-h1 / (h0 * (h0 + h1))) * v[:-2] + ((h1 - h0) / (h0 * h1)) * v[1:-1] + (h0 / (h1 * (h0 + h1))) * v[2:]
    for end, (i0, i1, i2) in ((0, (0, 1, 2)), (K - 1, (K - 1, K - 2, K - 3))):
        d1, d2 = t[i1] - t[i0], t[i2] - t[i0]
        # derivative at t[i0] of the parabola through the three samples nearest the end
        out[end] = (-(d1 + d2) / (d1 * d2)) * v[i0] + (d2 / (d1 * (d2 - d1))) * v[i1] - (d1 / (d2 * (d2 - d1))) * v[i2]
    return out


class _Batch:
    """A stack of K equal-shaped matrices, data shape (K, r, c), that behaves like one r×c matrix
    under ``@``, ``+``, ``-``, ``.T`` and ``.shape``, so that the one definition
    :func:`~rlocp.dynamics.quantities.floating_base_terms` evaluates a whole trajectory at once."""

    __slots__ = ("a",)

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)

    @property
    def shape(self):
        return self.a.shape[-2:]

    @property
    def T(self):
        return _Batch(np.swapaxes(self.a, -1, -2))

    def __matmul__(self, other):
        return _Batch(self.a @ _raw(other))

    def __rmatmul__(self, other):
        return _Batch(_raw(other) @ self.a)

    def __add__(self, other):
        return _Batch(self.a + _raw(other))

    def __sub__(self, other):
        return _Batch(self.a - _raw(other))

    def __neg__(self):
        return _Batch(-self.a)


def _raw(x):
    return x.a if isinstance(x, _Batch) else np.asarray(x, dtype=float)


class BatchOps:
    """The linear algebra of :class:`~rlocp.dynamics.quantities.NumpyOps` on :class:`_Batch` stacks.

    A determinant is returned as a stack of 1×1 matrices, so ``vcat`` of them is a column.
    """

    @staticmethod
    def solve(A, B):
        return _Batch(np.linalg.solve(_raw(A), _raw(B)))

    @staticmethod
    def det(A):
        return _Batch(np.linalg.det(_raw(A))[..., None, None])

    @staticmethod
    def sqrt(A):
        return _Batch(np.sqrt(_raw(A)))

    @staticmethod
    def fabs(A):
        return _Batch(np.abs(_raw(A)))

    @staticmethod
    def sub(A, rows, cols):
        return _Batch(_raw(A)[..., list(rows), :][..., list(cols)])

    @staticmethod
    def blkdiag(*blocks):
        raw = [_raw(b) for b in blocks]
        lead = np.broadcast_shapes(*(b.shape[:-2] for b in raw))
        n, m = sum(b.shape[-2] for b in raw), sum(b.shape[-1] for b in raw)
        out, i, j = np.zeros(lead + (n, m)), 0, 0
        for b in raw:
            out[..., i:i + b.shape[-2], j:j + b.shape[-1]] = b
            i, j = i + b.shape[-2], j + b.shape[-1]
        return _Batch(out)

    @staticmethod
    def vcat(blocks):
        raw = [_raw(b) for b in blocks]
        lead = np.broadcast_shapes(*(b.shape[:-2] for b in raw))
        return _Batch(np.concatenate([np.broadcast_to(b, lead + b.shape[-2:]) for b in raw], axis=-2))

    @staticmethod
    def hcat(blocks):
        raw = [_raw(b) for b in blocks]
        lead = np.broadcast_shapes(*(b.shape[:-2] for b in raw))
        return _Batch(np.concatenate([np.broadcast_to(b, lead + b.shape[-2:]) for b in raw], axis=-1))

    @staticmethod
    def eye(n):
        return _Batch(np.eye(n)[None])

    @staticmethod
    def zeros(r, c):
        return _Batch(np.zeros((1, r, c)))


def batch_indices(robot, layout, M: np.ndarray, ee_jacobians: np.ndarray, R_base: np.ndarray) -> dict:
    """S (14) and the GJM indices at K configurations, from their Pinocchio primitives.

    Evaluates :func:`~rlocp.dynamics.quantities.floating_base_terms` (the one definition) on
    stacks, which is about 50 times faster than K calls of ``NumericModel.terms``.

    Parameters
    ----------
    M : ndarray, shape (K, nv, nv)
        Joint-space inertia matrices.
    ee_jacobians : ndarray, shape (K, n_arms, 6, nv)
        LOCAL_WORLD_ALIGNED end-effector Jacobians.
    R_base : ndarray, shape (K, 3, 3)
        Base rotations.

    Returns
    -------
    dict
        ``S`` (K,) (NaN without a partition) and ``gjm_index`` (K, n_arms). Where Jg is singular
        both are NaN (H̃bh is then undefined).
    """
    K = len(M)
    try:
        terms = floating_base_terms(_Batch(M), [_Batch(ee_jacobians[:, i]) for i in range(robot.n_arms)],
                                    _Batch(R_base), layout, BatchOps)
    except np.linalg.LinAlgError:  # one singular Jg in the stack: evaluate one by one
        out = [batch_indices(robot, layout, M[k:k + 1], ee_jacobians[k:k + 1], R_base[k:k + 1])
               if _invertible_jg(robot, layout, M[k], ee_jacobians[k], R_base[k])
               else {"S": np.full(1, np.nan), "gjm_index": np.full((1, robot.n_arms), np.nan)}
               for k in range(K)]
        return {"S": np.concatenate([o["S"] for o in out]),
                "gjm_index": np.concatenate([o["gjm_index"] for o in out])}
    S = terms["S"].a.reshape(K) if "S" in terms else np.full(K, np.nan)
    return {"S": S, "gjm_index": terms["gjm_index"].a.reshape(K, robot.n_arms)}


def _invertible_jg(robot, layout, M, J, R) -> bool:
    try:
        floating_base_terms(M, list(J), R, layout, NumpyOps)
    except np.linalg.LinAlgError:
        return False
    return True


def sample_outputs(problem, plant, t: np.ndarray, Q: np.ndarray, V: np.ndarray) -> dict:
    """Everything a SimResult reports, from the simulated states.

    Parameters
    ----------
    problem : Problem
    plant : _FreeFloatingPlant
        Supplies the zero-gravity model, the gains, the reference and the feedforward.
    t : ndarray, shape (K,)
        Sample times, s.
    Q : ndarray, shape (K, nq)
        Configurations.
    V : ndarray, shape (K, nv)
        Generalized velocities.

    Returns
    -------
    dict
        The array fields of :class:`SimResult` other than ``t``, ``q``, ``v`` (see there for
        shapes and units).
    """
    robot, target = problem.robot, problem.target
    model = plant.model
    data = model.createData()
    K, nb, nqb, nv = len(t), robot.nb, robot.nqb, robot.nv
    dim = 2 if robot.planar else 3
    rows = list(robot.task_rows)
    base_id = model.getFrameId(BASE_FRAME)
    ee_ids = [model.getFrameId(f) for f in robot.ee_frames]
    link_ids = [[model.getFrameId(f) for f in arm.link_frames] for arm in robot.arms]
    base_pose = np.zeros((K, 3 if robot.planar else 7))
    base_tw = np.zeros((K, nb))
    ee_p = np.zeros((K, robot.n_arms, dim))
    ee_v = np.zeros((K, robot.n_arms, robot.task_dim))
    momentum = np.zeros((K, 6))
    M = np.zeros((K, nv, nv))
    J = np.zeros((K, robot.n_arms, 6, nv))
    R = np.zeros((K, 3, 3))
    links = [np.zeros((K, len(ids), dim)) for ids in link_ids]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(K):
        q, v = Q[k], V[k]
        pin.computeJointJacobians(model, data, q)  # also the joint placements
        pin.updateFramePlacements(model, data)
        oMb = data.oMf[base_id]
        R[k] = oMb.rotation
        vb = pin.getFrameJacobian(model, data, base_id, lwa) @ v  # [linear; angular], world axes
        if robot.planar:
            base_pose[k, :2] = oMb.translation[:2]
            base_tw[k] = vb[[0, 1, 5]]
        else:
            base_pose[k] = pin.SE3ToXYZQUAT(oMb)
            base_tw[k] = vb
        for i, fid in enumerate(ee_ids):
            ee_p[k, i] = data.oMf[fid].translation[:dim]
            J[k, i] = pin.getFrameJacobian(model, data, fid, lwa)
            ee_v[k, i] = (J[k, i] @ v)[rows]
        for a, ids in enumerate(link_ids):
            for j, fid in enumerate(ids):
                links[a][k, j] = data.oMf[fid].translation[:dim]
        with np.errstate(over="ignore", invalid="ignore"):  # the last samples of a blown-up run
            momentum[k] = pin.computeCentroidalMap(model, data, q) @ v  # as NumericModel.momentum
        M[k] = pin.crba(model, data, q)
    M = np.triu(M) + np.swapaxes(np.triu(M, 1), -1, -2)
    if robot.planar and K:
        base_pose[:, 2] = np.unwrap(np.arctan2(Q[:, 3], Q[:, 2]))
    layout = layout_of(robot, problem.independent)
    idx = batch_indices(robot, layout, M, J, R) if K else {"S": np.zeros(0), "gjm_index": np.zeros((0, robot.n_arms))}
    phi_ref, dphi_ref = plant.ref.eval_many(t)
    tau = plant.kp * (phi_ref - Q[:, nqb:]) + plant.kd * (dphi_ref - V[:, nb:]) + plant.feedforward(t)
    tips = [arm.tip_length for arm in robot.arms]
    goals = np.array([target.grapple_positions(float(tk), float(problem.T)) for tk in t]).reshape(K, robot.n_arms, dim)
    if K:
        centers, rotations = target.poses(t, float(problem.T))
        per_arm = arms_shape_clearance(links, [arm.link_radius for arm in robot.arms], target.shape, centers,
                                       rotations, tip_lengths=tips, grasping=grasping_mask(ee_p, goals, tips))
    else:
        per_arm = np.zeros((0, robot.n_arms))
    return dict(base_pose=base_pose, base_twist=base_tw, ee_positions=ee_p, ee_velocities=ee_v, tau=tau,
                momentum=momentum, singularity_index=idx["S"], gjm_index=idx["gjm_index"],
                target_clearance=per_arm.min(axis=1) if K else np.zeros(0),
                target_clearance_per_arm=per_arm, phi_ref=phi_ref, dphi_ref=dphi_ref)


def plan_from_joint_trajectory(problem, t: Sequence[float], phi: np.ndarray, dphi: np.ndarray,
                               method: str = "joint-trajectory") -> PlanResult:
    """A plan from arm joint samples, with the base from zero momentum.

    The base velocity at each sample is ``ẋ_b = −Hb⁻¹·Hbm·φ̇`` (zero momentum); the base
    configuration is integrated over the samples with Heun's rule on the manifold, starting at
    ``problem.q0``'s base. Only ``q[0]``, ``v[0]`` and the arm parts are used by the simulator,
    so the base's second-order accuracy is informational.

    Parameters
    ----------
    problem : Problem
    t : sequence of float, shape (K,)
        Increasing times, s.
    phi : ndarray, shape (K, n)
        Arm joint angles, rad.
    dphi : ndarray, shape (K, n)
        Arm joint rates, rad/s (consistent with ``phi`` for a meaningful plan).
    method : str
        Label stored in the plan.

    Returns
    -------
    PlanResult
        ``success`` True, status ``"success"``, with task velocities and S along the samples.
    """
    robot = problem.robot
    nm = NumericModel(robot, problem.independent)
    t = np.asarray(t, dtype=float)
    phi, dphi = np.asarray(phi, dtype=float), np.asarray(dphi, dtype=float)
    K = t.size

    def velocity(q, dp):
        terms = nm.terms(q)
        xb = base_twist(terms["Hb"], terms["Hbm"], dp, NumpyOps)
        return np.concatenate([terms["T"] @ xb, dp]), terms, xb

    Q = np.zeros((K, robot.nq))
    V = np.zeros((K, robot.nv))
    X = np.zeros((K, robot.task_dim * robot.n_arms))
    S = np.zeros(K)
    Q[0] = robot.configuration(phi[0], base=problem.q0[: robot.nqb])
    for k in range(K):
        V[k], terms, xb = velocity(Q[k], dphi[k])
        X[k] = terms["Jb"] @ xb + terms["Jm"] @ dphi[k]
        S[k] = float(np.ravel(terms["S"])[0])
        if k + 1 < K:
            h = t[k + 1] - t[k]
            q_pred = pin.integrate(robot.model, Q[k], h * V[k])
            q_pred[robot.nqb:] = phi[k + 1]
            v_b = velocity(q_pred, dphi[k + 1])[0]
            step = np.zeros(robot.nv)
            step[: robot.nb] = 0.5 * h * (V[k, : robot.nb] + v_b[: robot.nb])
            Q[k + 1] = pin.integrate(robot.model, Q[k], step)
            Q[k + 1, robot.nqb:] = phi[k + 1]
    return PlanResult(method=method, success=True, status=STATUS_SUCCESS,
                      message=f"joint trajectory of {K} samples over {t[-1] - t[0]:.6g} s",
                      t=t, q=Q, v=V, task_velocities=X, singularity_index=S)


def null_space_joint_plan(problem, T: float, K: int, scale: float = 0.3, seed: int = 1,
                          project: bool = True, method: str | None = None) -> PlanResult:
    """A smooth test motion: φ̇ = P(φ)·d·b(t), P the projector on null(H̃bm), from rest to rest.

    ``d`` is a random direction (``seed``) of norm ``scale`` rad and ``b(t) = 30 s²(1 − s)²/T``
    with ``s = t/T`` (it integrates to 1), so the joints move by about ``scale`` rad. With
    ``project`` the motion is reactionless (3b); without it P = I and the base turns. The rates
    are integrated with classical RK4 between the ``K`` samples on [0, T] and passed to
    :func:`plan_from_joint_trajectory`. Used by the simulator's tests and benchmark as a
    reference motion that no planner made.

    Returns
    -------
    PlanResult
        Labelled ``method``, by default ``"reactionless"`` or ``"free"``.
    """
    robot = problem.robot
    nm = NumericModel(robot, problem.independent)
    d = np.random.default_rng(seed).normal(size=robot.n_phi)
    d *= scale / np.linalg.norm(d)

    def rate(phi, t):
        s = t / T
        bump = 30.0 * s * s * (1.0 - s) ** 2 / T
        if not project:
            return d * bump
        H = nm.terms(robot.configuration(phi))["H_bm_tilde"]
        return (d - np.linalg.pinv(H) @ (H @ d)) * bump

    t = np.linspace(0.0, T, K)
    phi = np.zeros((K, robot.n_phi))
    dphi = np.zeros_like(phi)
    phi[0] = problem.phi0
    for k in range(K):
        dphi[k] = rate(phi[k], t[k])
        if k + 1 < K:
            h, y = t[k + 1] - t[k], phi[k]
            k2 = rate(y + 0.5 * h * dphi[k], t[k] + 0.5 * h)
            k3 = rate(y + 0.5 * h * k2, t[k] + 0.5 * h)
            k4 = rate(y + h * k3, t[k] + h)
            phi[k + 1] = y + h / 6.0 * (dphi[k] + 2 * k2 + 2 * k3 + k4)
    label = method or ("reactionless" if project else "free")
    return plan_from_joint_trajectory(problem, t, phi, dphi, method=label)
