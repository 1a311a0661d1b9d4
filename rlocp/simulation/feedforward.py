"""Feedforward joint torques from a plan's own motion, by free-floating inverse dynamics.

A heuristic plan is kinematic: it gives φ(t) and φ̇(t), no torques, so the PD law (13) alone must
drive the arms, and its tracking lag is what disturbs the base (docs/paper-comparison.md, IV-C).
:func:`inverse_dynamics_feedforward` gives the torques that make the free-floating robot (no base
wrench, zero gravity) follow the plan exactly: with φ̈ from the plan's rates,

    a_b = −M_bb⁻¹ (M_bm φ̈ + c_b),    τ = M_mb a_b + M_mm φ̈ + c_m,

where M = crba(q) and c = nle(q, v) are numeric Pinocchio's at the plan's samples. The simulator
adds these to the PD law when ``SimulationSettings.plan_feedforward == "inverse-dynamics"`` and the
plan has no ``tau_ff`` of its own (the OCPs' plans carry theirs).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

#: The values of ``SimulationSettings.plan_feedforward``.
PLAN_FEEDFORWARDS = ("none", "inverse-dynamics")


def joint_accelerations(t: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """φ̈ at the samples by second-order finite differences of the rates.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Strictly increasing sample times, s (K ≥ 2).
    dphi : ndarray, shape (K, n)
        Joint rates, rad/s.

    Returns
    -------
    ndarray, shape (K, n)
        Joint accelerations, rad/s² (one-sided at the ends; zero for K < 3 and a constant rate).
    """
    t, dphi = np.asarray(t, dtype=float), np.asarray(dphi, dtype=float)
    if t.size < 2:
        return np.zeros_like(dphi)
    return np.gradient(dphi, t, axis=0, edge_order=2 if t.size >= 3 else 1)


def inverse_dynamics_feedforward(robot, t: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Joint torques that make the free-floating ``robot`` follow the sampled motion.

    Parameters
    ----------
    robot : Robot
        Its Pinocchio model (zero gravity, a planar or free-flyer root of ``robot.nb`` velocity rows).
    t : ndarray, shape (K,)
        Strictly increasing sample times, s.
    q : ndarray, shape (K, nq)
        Configurations (base on its manifold, then φ).
    v : ndarray, shape (K, nv)
        Generalized velocities (Pinocchio's root velocity in the base frame, then φ̇).

    Returns
    -------
    ndarray, shape (K, n)
        Feedforward joint torques, N·m (the base rows of the dynamics carry no wrench).
    """
    model = robot.model
    data = model.createData()
    nb = robot.nb
    ddphi = joint_accelerations(t, np.asarray(v)[:, nb:])
    tau = np.zeros_like(ddphi)
    for k in range(len(t)):
        M = pin.crba(model, data, q[k])
        M = np.triu(M) + np.triu(M, 1).T
        c = pin.nonLinearEffects(model, data, q[k], v[k])
        a_b = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ ddphi[k] + c[:nb])
        tau[k] = M[nb:, :nb] @ a_b + M[nb:, nb:] @ ddphi[k] + c[nb:]
    return tau
