"""Plans built from joint samples alone, for motions that no planner produced.

- :func:`plan_from_joint_trajectory` makes a :class:`~rlocp.results.PlanResult` from arm joint
  samples (the base follows from zero momentum), to simulate a hand-made joint motion;
- :func:`null_space_joint_plan` makes a smooth reactionless (or free) test motion, the reference
  motion of the simulator's tests and benchmark.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pinocchio as pin

from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.quantities import NumpyOps, base_twist
from rlocp.results import STATUS_SUCCESS, PlanResult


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

