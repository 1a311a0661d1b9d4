"""The retry ladder of a failed OCP solve, and the diagnosis of one that no attempt solves.

:meth:`rlocp.ocp.base.OcpMethod.run` solves from its guess; if Ipopt fails, it tries in turn
(while ``OcpSettings.solver.time_budget`` lasts, each attempt within its own iteration limit):

1. the interpolation guess, when the first guess was a plan;
2. each fallback plan the caller has (``rlocp solve``: this run's successful heuristic plans;
   a sweep cell: its finished neighbours' plans), in the order given;
3. the first guess again with Ipopt's adaptive barrier (``mu_strategy = adaptive``).

Each attempt is one record of ``plan.stats.attempts`` (``rlocp solve`` writes it to
``solver.json``). If none succeeds, :func:`diagnosis` names the constraint blocks that stay
violated at the best iterate (the one of least violation) and where in time.
"""

from __future__ import annotations

import math

import numpy as np

#: Violations (scaled rows) below this are not named in a diagnosis.
VIOLATION_TOL = 1e-6

#: What a user can do about each constraint block that stays violated.
ADVICE = {
    "terminal_position": "the grapple points may be out of reach in T: a longer T or a start nearer the target",
    "terminal_velocity": "the arms cannot match the grapple points' velocity: a longer T or a slower spin",
    "terminal_orientation": "loosen orientation_tolerance",
    "singularity": "the singularity bounds: a lower bound_fraction or another start pose or partition",
    "lift": "the singularity bounds: a lower bound_fraction or another start pose or partition",
    "clearance": "the arms cannot keep clear of the target: a smaller clearance_margin or another start pose",
    "torque": "the torque bounds: wider torque_bounds or a longer T",
    "reactionless": "(3b): the motion cannot stay reactionless; a longer T or another start pose",
    "base_dynamics": "the dynamics: a longer T or wider joint rate bounds",
    "continuity": "the dynamics: a longer T or wider joint rate bounds",
    "momentum": "the dynamics: a longer T or wider joint rate bounds",
}


def attempt_record(guess: str, options: dict, out) -> dict:
    """One attempt of the ladder for ``plan.stats.attempts``: the guess's source, the barrier
    strategy, Ipopt's status, iterations, wall time (s) and constraint violation."""
    return {"guess": guess, "mu_strategy": options.get("mu_strategy", "monotone"),
            "return_status": out.return_status, "iterations": out.stats["iterations"],
            "t_solve": out.stats["t_solve"], "constraint_violation": out.stats["constraint_violation"]}


def cpu_limit(options: dict, remaining: float) -> dict:
    """``options`` with ``max_cpu_time`` at most ``remaining`` s, rounded up to whole 10 s (a solver
    is built per option set, so the limits stay few)."""
    cap = max(10.0, 10.0 * math.ceil(remaining / 10.0))
    return dict(options, max_cpu_time=min(float(options.get("max_cpu_time", cap)), cap))


def diagnosis(tpl, g: np.ndarray, T: float, top: int = 3) -> str:
    """The blocks of ``tpl``'s constraints most violated at ``g`` (the constraint values, scaled)
    and where in [0, T] s, with what to try; ``""`` if none exceeds :data:`VIOLATION_TOL`."""
    g = np.asarray(g, dtype=float).ravel()
    lbg, ubg = np.asarray(tpl.lbg, dtype=float), np.asarray(tpl.ubg, dtype=float)
    viol = np.maximum(np.maximum(lbg - g, g - ubg), 0.0)
    worst: dict[str, tuple[float, float]] = {}
    k = 0
    for name, n in tpl.info["constraint_blocks"]:
        v = viol[k:k + n]
        if n and v.max() > VIOLATION_TOL:
            i = int(np.argmax(v))
            when = T if name.startswith("terminal") else T * (i + 1) / n
            if v[i] > worst.get(name, (0.0, 0.0))[0]:
                worst[name] = (float(v[i]), when)
        k += n
    if not worst:
        return ""
    named = sorted(worst.items(), key=lambda kv: -kv[1][0])[:top]
    parts = [f"{name} {v:.1e} (near t = {when:.3g} s)" for name, (v, when) in named]
    advice = ADVICE.get(named[0][0].split(":")[0], "")
    return ("still violated at the best iterate: " + ", ".join(parts)
            + (f"; try: {advice}" if advice else ""))


def earliest_violation(tpl, g: np.ndarray, T: float) -> float | None:
    """The earliest time, s, at which a constraint block other than the terminal ones is
    violated by more than 1e-3 (scaled) at ``g``: where a failed plan has clearly failed; None
    if nowhere."""
    g = np.asarray(g, dtype=float).ravel()
    viol = np.maximum(np.maximum(np.asarray(tpl.lbg) - g, g - np.asarray(tpl.ubg)), 0.0)
    times, k = [], 0
    for name, n in tpl.info["constraint_blocks"]:
        v = viol[k:k + n]
        if n and not name.startswith("terminal"):
            bad = np.flatnonzero(v > 1e-3)
            if bad.size:
                times.append(T * (bad[0] + 1) / n)
        k += n
    return min(times) if times else None
