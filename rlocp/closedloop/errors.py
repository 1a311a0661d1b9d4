"""The seeded draws of one run: the true plant and the target estimates.

:func:`draw_errors` draws everything a run needs from one seed: each body's mass, inertia and
CoM error, one bias per estimate field, and the stream of encoder noise. So a run is
reproducible, and the open-loop and closed-loop executions of a seed see the same draws.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rlocp.models.robot import Robot
from rlocp.models.target import Target


@dataclass
class ErrorDraw:
    """One run's draws (unit draws ``U(−1, 1)``, scaled by the settings where used).

    Attributes
    ----------
    seed : int
    body_mass, body_inertia : ndarray, shape (njoints,)
        Relative factors ``1 + ε`` of every body's mass and rotational inertia, per joint (index 0: the universe).
    body_com : ndarray, shape (njoints, 3)
        CoM offsets, m.
    estimate : dict of str to ndarray, shape (3,)
        Unit biases of the estimate fields (``omega``, ``attitude``, ``center``, ``velocity``,
        ``inertia_ratios``).
    noise : numpy.random.Generator
        The encoder-noise stream.
    """

    seed: int
    body_mass: np.ndarray
    body_inertia: np.ndarray
    body_com: np.ndarray
    estimate: dict
    noise: np.random.Generator


def draw_errors(robot: Robot, settings, seed: int) -> ErrorDraw:
    """Draw one run's errors for ``robot`` under ``settings`` (ClosedLoopSettings) from ``seed``."""
    rng = np.random.default_rng([int(seed), 27])
    nb = robot.model.njoints
    pe = settings.plant_errors
    mass = 1.0 + pe.mass * rng.uniform(-1, 1, nb)
    inertia = 1.0 + pe.inertia * rng.uniform(-1, 1, nb)
    com = pe.com * rng.uniform(-1, 1, (nb, 3))
    est = {k: rng.uniform(-1, 1, 3) for k in ("omega", "attitude", "center", "velocity", "inertia_ratios")}
    return ErrorDraw(seed=int(seed), body_mass=mass, body_inertia=inertia, body_com=com, estimate=est,
                     noise=np.random.default_rng([int(seed), 28]))


def true_robot(robot: Robot, draw: ErrorDraw) -> Robot:
    """The robot with every body's mass, CoM and rotational inertia perturbed by ``draw``."""
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        I = model.inertias[i]
        model.inertias[i] = pin.Inertia(float(I.mass * draw.body_mass[i]), I.lever + draw.body_com[i],
                                        I.inertia * draw.body_inertia[i])
    return dataclasses.replace(robot, model=model, _cache={})


def _embed(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return np.concatenate([x, np.zeros(3 - x.shape[-1])]) if x.shape[-1] < 3 else x


def _small_rotation(axis_angle: np.ndarray) -> np.ndarray:
    return pin.exp3(np.asarray(axis_angle, dtype=float))


def estimate_target(target, errors, draw: ErrorDraw, t: float, T: float, planar: bool):
    """The target as estimated at time ``t`` (s): a target of the same class whose epoch is ``t``.

    Its time runs from the estimate (``state_at``/``points_at`` ``"start"``), so the predictions at
    the capture are at ``T − t``. ``errors`` is the EstimateErrors; their factor is ``errors.scale(t)``.

    Returns
    -------
    target : Target or TumblingTarget
    horizon : float
        ``T − t``, s.
    """
    f = errors.scale(t)
    e = {k: f * getattr(errors, k) * v for k, v in draw.estimate.items()}
    if planar:
        e["attitude"] = np.array([0.0, 0.0, e["attitude"][2]])
        e["center"] = np.array([e["center"][0], e["center"][1], 0.0])
    if isinstance(target, Target):
        c = _embed(target.center)
        pts = np.array([_embed(p) for p in target.grapple_positions(t)])
        dR = _small_rotation(e["attitude"])
        c_est = c + e["center"]
        pts = c_est + (pts - c) @ dR.T
        w = target.omega_vector()
        spin = float(w[2] * (1 + e["omega"][2])) if planar else tuple(w * (1 + e["omega"]))
        dim = target.dim
        est = Target(center=tuple(c_est[:dim]), radius=target.radius, spin=spin,
                     grapple_points=tuple(tuple(p[:dim]) for p in pts), points_at="start")
        return est, float(T - t)
    c, R, w = (x[0] for x in target.states([t]))
    R_est = R @ _small_rotation(e["attitude"])
    moments, axes = np.linalg.eigh(target.inertia_matrix())
    I_est = axes @ np.diag(moments * (1 + e["inertia_ratios"])) @ axes.T
    est = dataclasses.replace(target, inertia=tuple(map(tuple, I_est)), attitude=tuple(map(tuple, R_est)),
                              omega=tuple(w * (1 + e["omega"])), omega_frame="world", center=tuple(c + e["center"]),
                              velocity=tuple(np.asarray(target.velocity, dtype=float) + e["velocity"]),
                              state_at="start")
    return est, float(T - t)


def predicted_grapple(target, errors, draw: ErrorDraw, t: float, T: float, planar: bool):
    """Grapple positions (n_arms, dim), m, and velocities (n_arms, dim), m/s, at T as predicted by
    the estimate issued at ``t``."""
    est, H = estimate_target(target, errors, draw, t, T, planar)
    return est.grapple_positions(H), est.grapple_velocities(H)
