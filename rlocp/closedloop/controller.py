"""The tracking controllers: the paper's PD law (13) and computed torque.

- ``"pd"``: τ = Kp (φ_d − φ) + Kd (φ̇_d − φ̇) + τ_ff, with the plan's own feedforward (an OCP's;
  none for a heuristic's plan), as :func:`rlocp.simulation.simulate` does.
- ``"computed-torque"``: the same PD plus the inverse dynamics of the *planning* model on the
  reference, :func:`computed_torque`. With zero momentum (every capture starts at rest) the base
  velocity of the reference is ``ν_b = −M_bb⁻¹ M_bm φ̇_d``; the base carries no wrench, so

      a_b = −M_bb⁻¹ (M_bm φ̈_d + c_b),   τ_ff = M_mb a_b + M_mm φ̈_d + c_m,

  with M = crba and c = nle of numeric Pinocchio at q = (identity base, φ_d) (the free-floating
  dynamics do not depend on the base pose). This is RNEA at (q, ν, [a_b; φ̈_d]) with zero base
  rows. The simulator holds it linearly between the grid nodes it is evaluated at.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rlocp.simulation.reference import JointReference


def reference_accelerations(ref: JointReference, t: np.ndarray) -> np.ndarray:
    """φ̈_d at times ``t`` (M,), s: the derivative of the reference's rate polynomial, shape (M, n), rad/s²."""
    t = np.asarray(t, dtype=float)
    t_k, inv_h, CD = ref.pieces(t)
    s = np.clip((t - t_k) * inv_h, 0.0, 1.0)
    n = ref.n
    powers = np.stack([i * s ** max(i - 1, 0) for i in range(6)], axis=1)  # d/ds of s^i
    return np.einsum("mi,min->mn", powers, CD[:, :, n:]) * inv_h[:, None]


def computed_torque(robot, ref: JointReference, t: np.ndarray) -> np.ndarray:
    """The planning model's free-floating inverse dynamics on the reference at times ``t`` (M,), s.

    Parameters
    ----------
    robot : Robot
        The planning model.
    ref : JointReference
        φ_d(t), φ̇_d(t).

    Returns
    -------
    ndarray, shape (M, n)
        Joint torques, N·m.
    """
    t = np.asarray(t, dtype=float)
    phi, dphi = ref.eval_many(t)
    ddphi = reference_accelerations(ref, t)
    model = robot.model
    data = model.createData()
    nb = robot.nb
    out = np.empty_like(phi)
    for k in range(len(t)):
        q = robot.configuration(phi[k])
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        v = np.concatenate([-np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ dphi[k]), dphi[k]])
        c = pin.nonLinearEffects(model, data, q, v)
        a_b = -np.linalg.solve(M[:nb, :nb], M[:nb, nb:] @ ddphi[k] + c[:nb])
        out[k] = M[nb:, :nb] @ a_b + M[nb:, nb:] @ ddphi[k] + c[nb:]
    return out
