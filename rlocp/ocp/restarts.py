"""Multi-start of an OCP (``OcpSettings.solver.restarts = K``): K solves from K guesses, the best kept.

Start 0 is the ordinary solve (its guess, grid continuation and retry ladder, as with K = 1).
Start i ≥ 1 solves from the same guess with its joint path bent by a seeded bump
(:func:`perturbed_guess`): the start pose, the terminal IK angles and rest at both ends stay,
only the path between them differs, so each start tries another way to the same grapple
points, and the local optima the starts reach show how local the answer is. Starts i ≥ 1 run
without the retry ladder (a start that fails counts as infeasible in the spread).

The best feasible optimum (the least objective among the successful starts) is the result;
without one, start 0's result (its ladder's best iterate). ``stats.restarts`` records the spread
(:func:`spread`); the message says it in one phrase. The starts run in parallel on the Dask
cluster this process is a client of, if any (not inside a Dask worker: a sweep cell runs its
starts one after another), else one after another, all within ``solver.time_budget``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import replace

import numpy as np

from rlocp.ocp.transcription.guess import Guess, reactionless_rates

#: Standard deviation of the bump's height per joint, as a share of the guess's largest joint
#: travel (at least 0.1 rad): 0.25 bends the path visibly without leaving the workspace of the
#: paper's arms, whose joints travel about 1 rad in a capture.
BUMP_SCALE = 0.25

#: Two feasible objectives within this relative distance are the same optimum.
SAME_OPTIMUM_REL = 1e-3


def perturbed_guess(form, guess: Guess, seed: int, start: int) -> Guess:
    """``guess`` with each joint's path raised by a bump ``a_j·16τ²(1 − τ)²`` (τ = t/T), zero with
    zero slope at both ends; ``a_j`` normal with standard deviation :data:`BUMP_SCALE` × the
    largest joint travel, drawn from ``numpy.random.default_rng((seed, start))``. The angles are
    clipped to the joint bounds and the rates projected onto the reaction null space again.

    Parameters
    ----------
    form : Formulation
    guess : Guess
        The start's unperturbed guess (nodes ``t``, shape (N + 1,), s).
    seed, start : int
        ``solver.restart_seed`` and the start's index (≥ 1).

    Returns
    -------
    Guess
        Source ``"<source>+start<i>"``; without torques (they belonged to the unbent path).
    """
    t = np.asarray(guess.t, dtype=float)
    T = float(t[-1])
    tau = t / T
    bump = 16.0 * tau ** 2 * (1.0 - tau) ** 2
    dbump = 32.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T
    travel = max(float(np.max(np.abs(guess.phi[-1] - guess.phi[0]))), 0.1)
    a = np.random.default_rng((int(seed), int(start))).normal(0.0, BUMP_SCALE * travel, guess.phi.shape[1])
    lo, hi = (np.asarray(b, dtype=float) for b in form.phi_bounds())
    phi = np.clip(guess.phi + np.outer(bump, a), lo, hi)
    phi[0] = guess.phi[0]
    dphi = reactionless_rates(form, phi, guess.dphi + np.outer(dbump, a))
    return Guess(t=t, phi=phi, dphi=dphi, source=f"{guess.source}+start{start}", note=guess.note)


def distinct_optima(objectives, rel: float = SAME_OPTIMUM_REL) -> int:
    """How many distinct values ``objectives`` holds, two within ``rel`` relative being one."""
    vals = sorted(float(v) for v in objectives)
    count, first = 0, None
    for v in vals:
        if first is None or abs(v - first) > rel * max(abs(v), abs(first)):
            count, first = count + 1, v
    return count


def spread(plans, seed: int, skipped: int = 0) -> dict:
    """The record ``stats.restarts`` of the starts' ``plans`` (PlanResult, or None if skipped).

    Returns
    -------
    dict
        ``starts`` (K), ``seed``, ``feasible`` (successful starts), ``distinct`` (distinct optima
        among them, to :data:`SAME_OPTIMUM_REL`), ``objective_min``, ``objective_median``,
        ``objective_max`` (over the feasible starts; None without one), ``best`` (the index kept),
        ``skipped`` (starts the time budget left out) and ``runs``: per start ``start``,
        ``guess``, ``return_status``, ``success``, ``objective``, ``iterations``, ``t_solve``.
    """
    runs, feas = [], []
    for i, p in enumerate(plans):
        if p is None:
            runs.append({"start": i, "guess": None, "return_status": "skipped: time budget spent",
                         "success": False, "objective": None, "iterations": 0, "t_solve": 0.0})
            continue
        s = p.stats
        runs.append({"start": i, "guess": s.warm_start, "return_status": s.return_status, "success": p.success,
                     "objective": s.objective, "iterations": s.iterations, "t_solve": s.t_solve})
        if p.success and s.objective is not None:
            feas.append((float(s.objective), i))
    objs = [o for o, _ in feas]
    return {"starts": len(plans), "seed": int(seed), "feasible": len(feas), "distinct": distinct_optima(objs),
            "objective_min": min(objs) if objs else None,
            "objective_median": float(np.median(objs)) if objs else None,
            "objective_max": max(objs) if objs else None,
            "best": min(feas)[1] if feas else 0, "skipped": skipped, "runs": runs}


def phrase(record: dict) -> str:
    """The message's phrase for a :func:`spread` record."""
    head = f"multi-start: {record['feasible']} of {record['starts']} starts feasible"
    if not record["feasible"]:
        return head
    lo, hi = record["objective_min"], record["objective_max"]
    return (f"{head}, {record['distinct']} distinct optima, objectives {lo:.4g} … {hi:.4g} "
            f"(kept start {record['best']})")


def _in_worker() -> bool:
    try:
        from distributed import get_worker  # noqa: PLC0415
        get_worker()
    except (ImportError, ValueError):
        return False
    return True


def _client():
    """The Dask client this process holds, None if none or inside a worker (no nested cluster)."""
    if _in_worker():
        return None
    try:
        from distributed import default_client  # noqa: PLC0415
        return default_client()
    except (ImportError, ValueError):
        return None


def _run_start(cls, settings, problem, initial_plan, fallback_plans, start, runtime=None):
    return cls(settings, runtime=runtime).run(problem, initial_plan=initial_plan, fallback_plans=fallback_plans,
                                              start=start)


def multi_start(method, problem, st, initial_plan, fallback_plans, log=lambda _line: None):
    """Run ``st.solver.restarts`` starts of ``method`` on ``problem`` (module docstring) and
    return the best plan, its statistics' ``restarts`` the :func:`spread`.

    Parameters
    ----------
    method : OcpMethod
    problem : Problem
    st : OcpSettings
        Validated settings with ``solver.restarts`` = K ≥ 2.
    initial_plan : PlanResult or None
        The plan every start's guess comes from (its warm start resolved already), or None.
    fallback_plans : sequence of PlanResult
        Start 0's retry ladder's plans.
    log : callable
        Sink of the one line per start.
    """
    K, seed, budget = st.solver.restarts, st.solver.restart_seed, st.solver.time_budget
    one = replace(st, solver=replace(st.solver, restarts=1))
    later = replace(one, solver=replace(one.solver, retry=False))
    cls, t0 = type(method), time.perf_counter()
    client = _client()
    plans: list = [None] * K
    if client is not None:
        log(f"[{method.name}] multi-start: {K} starts on the Dask cluster")
        futures = [client.submit(_run_start, cls, one if i == 0 else later, problem, initial_plan,
                                 tuple(fallback_plans) if i == 0 else (), i, method.runtime, pure=False)
                   for i in range(K)]
        plans = client.gather(futures)
    else:
        for i in range(K):
            remaining = budget - (time.perf_counter() - t0)
            if remaining <= 0:
                continue
            log(f"[{method.name}] multi-start: start {i + 1} of {K}")
            sti = one if i == 0 else later
            sti = replace(sti, solver=replace(sti.solver, time_budget=remaining))
            plans[i] = _run_start(cls, sti, problem, initial_plan, tuple(fallback_plans) if i == 0 else (), i,
                                  method.runtime)
    record = spread(plans, seed, skipped=sum(p is None for p in plans))
    best = plans[record["best"]]
    best.stats = dataclasses.replace(best.stats, restarts=record)
    best.message += f"; {phrase(record)}"
    return best
