"""Initial guesses of the OCPs: a heuristic plan resampled on the OCP's grid, or an interpolation.

A guess is the joint motion only, ``(φ_k, φ̇_k)`` at the N + 1 nodes; each transcription completes
it (base from the fixed CoM and zero momentum, torques from inverse dynamics) in its own variables.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rlocp.errors import WarmStartUnavailable
from rlocp.ocp.formulation import functions


@dataclass
class Guess:
    """Joint motion on the node grid.

    Attributes
    ----------
    t : ndarray, shape (N + 1,)
        Node times, s.
    phi : ndarray, shape (N + 1, n)
        Joint angles, rad.
    dphi : ndarray, shape (N + 1, n)
        Joint rates, rad/s, projected onto the reaction null space.
    source : str
        ``"interpolation"`` or the registry name of the heuristic that gave it.
    note : str
        Why the interpolation was used, when a heuristic was asked for; else "".
    tau : ndarray, shape (N, n), optional
        Mean joint torque over each interval, N·m, when the source plan has feedforward torques
        (an OCP's plan).
    """

    t: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    source: str
    note: str = ""
    tau: np.ndarray | None = None


def terminal_joint_angles(form) -> np.ndarray:
    """Joint angles that put each EE on its grapple point at T, nearest to φ(0) (least squares).

    The base is placed by the fixed CoM with its start attitude (as in the reduced model). The
    OCP's final-node singularity and clearance bounds are constraints of this IK, so the guess
    does not end infeasible. For a spatial robot the IK also turns each EE's approach axis
    towards the inward grapple normal (a penalty of weight 10 per arm on 1 − cos of the angle):
    without it a 6-joint wrist ended inside the target.

    Parameters
    ----------
    form : Formulation

    Returns
    -------
    ndarray, shape (n,)
        rad. If the IK does not converge, its last iterate (the OCP then decides).
    """
    n, d = form.sizes.n, form.sizes.dim
    phi = ca.SX.sym("phi", n)
    q = functions.q_of_phi0(form)(phi)
    p, _, ax = functions.ee_state(form)(q, ca.SX.zeros(form.sizes.nv))
    phi0 = np.asarray(form.problem.phi0, dtype=float)
    _, sing, clear = functions.path_at(form, final=True)(q, ca.SX.zeros(form.sizes.nv))
    f = ca.sumsqr(phi - phi0)
    goal = form.goal_layout.views(form.goal_values())
    if not form.robot.planar:
        f = f + 10.0 * sum(1.0 + ca.dot(ax[i * d:(i + 1) * d], ca.DM(goal["normals"][:, i]))
                           for i in range(form.sizes.n_arms))
    res = p - ca.DM(goal["positions"].ravel("F"))
    g = ca.vertcat(res, sing, clear)
    lbg = np.concatenate([np.zeros(res.numel()), np.zeros(sing.numel() + clear.numel())])
    ubg = np.concatenate([np.zeros(res.numel()), np.full(sing.numel() + clear.numel(), np.inf)])
    lo, hi = form.phi_bounds()
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 300}
    solver = ca.nlpsol("ik", "ipopt", {"x": phi, "f": f, "g": g}, opts)
    sol = solver(x0=np.clip(phi0, lo, hi), lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
    if not solver.stats()["success"]:
        # the positions alone first, then the bounds from there: from φ(0) directly, the IK with
        # the bounds hit its iteration limit 0.31 m from the grapple points on
        # problems/intermediate.py; in two steps it converged in 8 + 5 iterations
        first = ca.nlpsol("ik_positions", "ipopt", {"x": phi, "f": f, "g": res}, opts)
        x0 = np.asarray(first(x0=np.clip(phi0, lo, hi), lbx=lo, ubx=hi, lbg=0.0, ubg=0.0)["x"]).ravel()
        again = solver(x0=x0, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
        if solver.stats()["success"]:
            sol = again
    return np.asarray(sol["x"]).ravel()


def reactionless_rates(form, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """Joint rates ``dphi`` (K, n), rad/s, projected onto null(H̃bm(q(φ))) row by row, at the
    angles ``phi`` (K, n), rad: rates that satisfy (3b) at every sample."""
    q_of_phi = functions.q_of_phi0(form)
    out = np.empty_like(dphi)
    for k in range(phi.shape[0]):
        H = np.atleast_2d(np.asarray(form.reaction_map(q_of_phi(phi[k]))))
        out[k] = dphi[k] - H.T @ np.linalg.solve(H @ H.T, H @ dphi[k])
    return out


def interpolation_guess(form, t: np.ndarray) -> Guess:
    """The documented interpolation: φ(t) = φ(0) + (φ_F − φ(0))·s(t/T), with the quintic
    ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` (at rest at both ends) and φ_F from
    :func:`terminal_joint_angles`; the rates are projected onto the reaction null space.

    Parameters
    ----------
    form : Formulation
    t : ndarray, shape (N + 1,)
        Node times, s, from 0 to T.
    """
    T = float(t[-1])
    phi0 = np.asarray(form.problem.phi0, dtype=float)
    phiF = terminal_joint_angles(form)
    tau = t / T
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    ds = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / T
    phi = phi0 + np.outer(s, phiF - phi0)
    dphi = np.outer(ds, phiF - phi0)
    return Guess(t=t, phi=phi, dphi=reactionless_rates(form, phi, dphi), source="interpolation")


def lift_guess(form, configurations) -> np.ndarray:
    """The lifted singularity variables at the guess: ``vec(Z)`` at each configuration, stacked
    (:meth:`rlocp.ocp.formulation.formulation.Formulation.lift_value`); empty when the bound is not lifted.

    Parameters
    ----------
    form : Formulation
    configurations : sequence of ndarray, each shape (nq,)
        The node configurations 1..N.

    Returns
    -------
    ndarray, shape (N·lift_size,)
    """
    if not form.lifted:
        return np.zeros(0)
    return np.concatenate([form.lift_value(np.asarray(q, dtype=float).ravel()) for q in configurations])


def plan_guess(form, t: np.ndarray, plan) -> Guess:
    """Resample a plan's joint motion at the times ``t`` (linear interpolation;
    :meth:`rlocp.ocp.base.OcpMethod.guess_times`).

    Raises
    ------
    WarmStartUnavailable
        If the plan did not succeed or does not cover [0, T].
    """
    if not plan.success:
        raise WarmStartUnavailable(f"{plan.method} failed: {plan.message}")
    pt = np.asarray(plan.t, dtype=float)
    if pt[0] > 1e-9 or pt[-1] < t[-1] - 1e-6:
        raise WarmStartUnavailable(f"{plan.method}'s plan covers [{pt[0]:g}, {pt[-1]:g}] s, not [0, {t[-1]:g}] s")
    nqb, nb = form.robot.nqb, form.robot.nb
    Q, V = np.asarray(plan.q), np.asarray(plan.v)
    phi = np.column_stack([np.interp(t, pt, Q[:, nqb + j]) for j in range(form.sizes.n)])
    dphi = np.column_stack([np.interp(t, pt, V[:, nb + j]) for j in range(form.sizes.n)])
    phi[0] = np.asarray(form.problem.phi0, dtype=float)
    tau = None
    if plan.tau_ff is not None:
        F = np.asarray(plan.tau_ff, dtype=float)
        # interval means from 16 midpoint samples per interval
        s = (np.arange(16) + 0.5) / 16
        tf = (t[:-1, None] + s[None, :] * np.diff(t)[:, None]).ravel()
        tau = np.column_stack([np.interp(tf, pt, F[:, j]).reshape(len(t) - 1, 16).mean(axis=1)
                               for j in range(form.sizes.n)])
    return Guess(t=t, phi=phi, dphi=reactionless_rates(form, phi, dphi), source=plan.method, tau=tau)


def usable_plan_guess(form, t: np.ndarray, plan) -> tuple[Guess | None, str]:
    """:func:`plan_guess` of ``plan`` at ``t``, or None and why it is unusable.

    Returns
    -------
    guess : Guess or None
        None when ``plan`` is None, failed or does not cover [0, T].
    note : str
        "" or ``"initial plan unusable (<why>); used the interpolation"``.
    """
    if plan is None:
        return None, ""
    try:
        return plan_guess(form, t, plan), ""
    except WarmStartUnavailable as exc:
        return None, f"initial plan unusable ({str(exc).splitlines()[0]}); used the interpolation"

