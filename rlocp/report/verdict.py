"""The verdict of a run: which plan to fly, by a stated rule, and why each other plan lost.

One definition, used twice: the runner writes :func:`judge`'s result into ``run.json`` and the
report shows what ``run.json`` holds (or judges the stored files itself for a folder written before
the verdict existed). Nothing here imports matplotlib or solves anything.

The rule (:data:`RULE`) ranks the plans by class, then by energy:

0. captured (``metrics.json``'s ``captured``: the simulation met the grapple points within the
   tolerances, inside the joint limits), no link in the target, and every singularity bound of the
   run held over the whole *simulation* (not only at the OCP's nodes);
1. captured and collision-free, but a singularity bound broken between (or at) the nodes;
2. captured, but a link entered the target;
3. not captured.

Within a class the lower energy ∫‖τ‖² dt of the simulation wins. The recommended plan is the first
of class 0 or 1 (class 1 with a caveat); when the best plan is of class 2 or 3 none is recommended.
The run's singularity bounds are those an OCP in the run imposed (``singularity_threshold`` on S
and ``gjm_thresholds`` on the GJM indices in its solver statistics); they apply to every plan, the
heuristics included, since a plan to fly must keep the same distance from a singularity whichever
method made it. The heuristics' own threshold is on the *normalized* index; a heuristic that
breaks it stops (status ``singular``) and is of class 3.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from rlocp.results import SolverStats

#: Relative slack on a bound before it counts as broken (the OCP holds it to Ipopt's tolerance).
BOUND_RTOL = 1e-3

#: The rule as the report states it.
RULE = ("Plans are ranked by class, then by energy ∫‖τ‖² dt of the simulation: (0) captured, "
        "collision-free and every singularity bound of the run held over the whole simulation; "
        "(1) captured and collision-free, but a bound broken in the simulation; (2) captured with a "
        "link in the target; (3) not captured. The first plan of class 0 or 1 is recommended "
        "(class 1 with a caveat). The bounds are the OCP's (S and the GJM indices, to a relative "
        f"{BOUND_RTOL:g}), applied to every plan; the OCP imposes them at its nodes only.")

CLASS_NAMES = ("meets every criterion", "a bound broken in simulation", "collision", "not captured")


def run_bounds(solvers: Sequence[SolverStats | Mapping | None]) -> dict:
    """The singularity bounds of a run: the largest S bound and per-arm GJM bounds that an OCP
    among the methods imposed (an OCP's statistics are those of an NLP solve, :attr:`SolverStats.nlp`;
    a mapping is read by :meth:`SolverStats.from_mapping`).

    Returns
    -------
    dict
        ``singularity`` (float or None, the bound on S), ``gjm`` (list of float per arm, or None).
    """
    s, g = None, None
    for st in map(SolverStats.from_mapping, solvers):
        if not st.nlp:
            continue
        if st.singularity_threshold is not None:
            s = max(s or 0.0, float(st.singularity_threshold))
        if st.gjm_thresholds:
            new = [float(x) for x in st.gjm_thresholds]
            g = new if g is None else [max(a, b) for a, b in zip(g, new)]
    return {"singularity": s, "gjm": g}


def _lowest(t: np.ndarray, values: np.ndarray) -> tuple[float, float] | None:
    """(smallest finite value, its time in s), or None without samples."""
    values = np.asarray(values, dtype=float)
    ok = np.isfinite(values)
    if not ok.any():
        return None
    i = int(np.argmin(np.where(ok, values, np.inf)))
    return float(values[i]), float(t[i])


def node_minimum(plan: Mapping | None, solver: SolverStats | Mapping | None) -> float | None:
    """The smallest planned S at an OCP's N + 1 grid nodes (where its bound is imposed), or None
    for a method that is not an OCP or a plan without samples.

    Parameters
    ----------
    plan : mapping or None
        ``t`` (K,) in s and ``singularity_index`` (K,), as in ``plan.npz``.
    solver : SolverStats, mapping or None
        The method's solver statistics (an OCP's hold ``N``).
    """
    solver = SolverStats.from_mapping(solver)
    if not plan or not solver.nlp or not solver.N:
        return None
    t = np.asarray(plan.get("t", []), dtype=float)
    S = np.asarray(plan.get("singularity_index", []), dtype=float).ravel()
    if t.size < 2 or S.size != t.size:
        return None
    nodes = np.linspace(t[0], t[-1], int(solver.N) + 1)
    return float(np.min(np.interp(nodes, t, S)))


def broken_bounds(sim: Mapping, bounds: Mapping, at_nodes: float | None = None) -> list[str]:
    """The singularity bounds a simulation breaks, one phrase each (empty: all held).

    Parameters
    ----------
    sim : mapping
        ``t`` (K,) in s, ``singularity_index`` (K,) and ``gjm_index`` (K, n_arms), as in ``sim.npz``.
    bounds : mapping
        :func:`run_bounds`.
    at_nodes : float, optional
        The plan's smallest S at its OCP nodes (:func:`node_minimum`): the phrase then says
        whether the bound holds there, so that the break is between the nodes.
    """
    t = np.asarray(sim.get("t", []), dtype=float)
    if t.size == 0:
        return []
    out = []
    s = bounds.get("singularity")
    low = _lowest(t, sim["singularity_index"]) if s is not None else None
    if low is not None and low[0] < s * (1 - BOUND_RTOL):
        where = ""
        if at_nodes is not None:
            where = (f", between the OCP's nodes (at the nodes S ≥ {at_nodes:.3g})"
                     if at_nodes >= s * (1 - BOUND_RTOL) else f" (at the OCP's nodes too: {at_nodes:.3g})")
        out.append(f"S falls to {low[0]:.3g} at t = {low[1]:.1f} s, below the bound {s:.3g}{where}")
    g = bounds.get("gjm")
    if g:
        gjm = np.asarray(sim["gjm_index"], dtype=float).reshape(len(t), -1)
        for k, gk in enumerate(g[: gjm.shape[1]]):
            low = _lowest(t, gjm[:, k])
            if low is not None and low[0] < gk * (1 - BOUND_RTOL):
                out.append(f"the GJM index of arm {k + 1} falls to {low[0]:.3g} at t = {low[1]:.1f} s, "
                           f"below the bound {gk:.3g}")
    return out


def plan_class(metrics: Mapping, broken: Sequence[str]) -> int:
    """The class of a plan under :data:`RULE` (0 best, 3 worst)."""
    if not metrics.get("captured"):
        return 3
    if not metrics.get("collision_free", True) or (metrics.get("min_target_clearance") or 0.0) < 0:
        return 2
    return 1 if broken else 0


def _pct(x: float) -> str:
    """A percentage for a sentence: two significant digits below 10 %, whole numbers above."""
    return f"{x:.2g} %" if abs(x) < 10 else f"{x:.0f} %"


def _energy(metrics: Mapping) -> float:
    e = metrics.get("energy")
    return float(e) if e is not None and math.isfinite(e) else math.inf


def _why_class(metrics: Mapping, cls: int, broken: Sequence[str], sim: Mapping) -> str:
    """Why a plan is of its class (classes 1–3), one clause."""
    if cls == 3:
        ft = metrics.get("failure_time")
        status = metrics.get("status", "failed")
        if status == "singular" and ft is not None:
            return f"singular at t = {ft:.2f} s (its planner's normalized index), so it does not capture the target"
        if not metrics.get("joint_limits_ok", True):
            return f"beyond a joint limit by {metrics.get('max_joint_limit_violation') or 0.0:.2g} rad"
        if ft is not None:
            return f"{status} at t = {ft:.2f} s, so it does not capture the target"
        pos = metrics.get("terminal_position_error")
        tail = f" (position error {pos:.2g} m at the end)" if pos is not None else ""
        return f"does not capture the target: {status}{tail}"
    if cls == 2:
        depth = -float(metrics.get("min_target_clearance") or 0.0)
        t = np.asarray(sim.get("t", []), dtype=float)
        c = sim.get("target_clearance")
        when = ""
        if c is not None and t.size:
            low = _lowest(t, c)
            when = f" at t = {low[1]:.1f} s" if low else ""
        return f"captures, but a link enters the target by {depth:.3g} m{when}"
    return "; ".join(broken)


def judge(entries: Sequence[Mapping]) -> dict:
    """The verdict of a run under :data:`RULE`.

    Parameters
    ----------
    entries : sequence of mapping
        One per method: ``name``, ``metrics`` (``metrics.json``), ``solver`` (its
        :class:`~rlocp.results.SolverStats`, a mapping of ``solver.json``, or None), ``sim`` (mapping with the arrays ``t``, ``singularity_index``, ``gjm_index`` and
        ``target_clearance`` of ``sim.npz``) and optionally ``plan`` (``t`` and
        ``singularity_index`` of ``plan.npz``, for :func:`node_minimum`).

    Returns
    -------
    dict
        JSON-ready: ``rule`` (:data:`RULE`), ``bounds`` (:func:`run_bounds`), ``ranking`` (names,
        best first), ``classes`` (name to class 0–3), ``recommended`` (name or None),
        ``meets_every_criterion`` (bool), ``runner_up`` (name or None), ``margin`` (one phrase,
        or None), ``energy_margin_percent`` (float or None: the runner-up's energy over the
        recommended's, when both are of one class), ``headline`` (one sentence) and ``reasons``
        (name to one sentence: why it was chosen or why it lost).
    """
    entries = list(entries)
    bounds = run_bounds([e.get("solver") for e in entries])
    rows = []
    for i, e in enumerate(entries):
        broken = broken_bounds(e.get("sim") or {}, bounds, node_minimum(e.get("plan"), e.get("solver")))
        rows.append({"name": e["name"], "metrics": e["metrics"], "sim": e.get("sim") or {}, "broken": broken,
                     "cls": plan_class(e["metrics"], broken), "energy": _energy(e["metrics"]), "order": i})
    rows.sort(key=lambda r: (r["cls"], r["energy"], r["order"]))
    best = rows[0] if rows else None
    recommended = best if best is not None and best["cls"] <= 1 else None
    runner = rows[1] if len(rows) > 1 else None
    reasons, margin, percent = {}, None, None
    for r in rows:
        why = _why_class(r["metrics"], r["cls"], r["broken"], r["sim"]) if r["cls"] else ""
        if r is recommended:
            text = ("recommended: captured, collision-free, every bound held in simulation"
                    if r["cls"] == 0 else f"recommended with a caveat: captured and collision-free, but {why}")
            text += f"; energy {r['energy']:.4g}" + (" (the lowest of its class)" if runner and runner["cls"] == r["cls"] else "")
        elif r is best:
            text = f"ranked first but not recommended: {why}"
        elif r["cls"] == best["cls"] and r["cls"] <= 2 and math.isfinite(best["energy"]):
            more = 100.0 * (r["energy"] - best["energy"]) / best["energy"] if best["energy"] > 0 else math.inf
            text = f"lost to {best['name']} on energy: higher by {_pct(more)} ({r['energy']:.4g} against {best['energy']:.4g})"
            if why:
                text += f"; and like it, {why}" if r["cls"] == 1 else f"; {why}"
        else:
            text = f"lost on class {r['cls']} ({CLASS_NAMES[r['cls']]}): {why}"
        reasons[r["name"]] = text[0].upper() + text[1:] + "."
    if best is not None and runner is not None:
        if runner["cls"] == best["cls"] and math.isfinite(best["energy"]) and best["energy"] > 0:
            percent = 100.0 * (runner["energy"] - best["energy"]) / best["energy"]
            margin = f"{runner['name']} has {_pct(percent)} more energy ({runner['energy']:.4g} against {best['energy']:.4g})"
        else:
            margin = f"{runner['name']} is of a worse class ({CLASS_NAMES[runner['cls']]})"
    if recommended is None:
        headline = ("No plan is recommended: none captures the target without a collision."
                    if rows else "No plan is recommended: the run has no method.")
    elif recommended["cls"] == 0:
        headline = f"Recommended: {recommended['name']}, which meets every criterion of the rule."
    else:
        headline = (f"Recommended with a caveat: {recommended['name']}. No plan meets every criterion: "
                    f"{'; '.join(recommended['broken'])}.")
    return {"rule": RULE, "bounds": bounds, "ranking": [r["name"] for r in rows],
            "classes": {r["name"]: r["cls"] for r in rows},
            "recommended": recommended["name"] if recommended else None,
            "meets_every_criterion": bool(recommended and recommended["cls"] == 0),
            "runner_up": runner["name"] if runner else None, "margin": margin,
            "energy_margin_percent": percent, "headline": headline, "reasons": reasons}


#: The arrays of ``sim.npz`` and of ``plan.npz`` that the verdict reads.
SIM_KEYS = ("t", "singularity_index", "gjm_index", "target_clearance")
PLAN_KEYS = ("t", "singularity_index")


def evidence(arrays: Mapping | None, keys: Sequence[str] = SIM_KEYS) -> dict:
    """The arrays of a simulation or a plan (``arrays()`` or the ``.npz``) that :func:`judge` reads."""
    return {k: np.asarray(arrays[k]) for k in keys if arrays is not None and k in arrays
            and arrays[k] is not None}


def judge_runs(runs: Sequence) -> dict:
    """:func:`judge` of a run's methods in memory (the runner's :class:`~rlocp.runner.MethodRun`
    objects: ``name``, ``plan``, ``sim``, ``metrics``), as ``run.json`` records it."""
    return judge([{"name": r.name, "metrics": r.metrics, "solver": r.plan.stats,
                   "sim": evidence(r.sim.arrays()), "plan": evidence(r.plan.arrays(), PLAN_KEYS)} for r in runs])


def verdict_lines(verdict: Mapping) -> list[str]:
    """The verdict (:func:`judge`'s result, as ``run.json`` holds it) as lines of the terminal
    summary: the headline, the runner-up and the margin, then one line per method that was not
    recommended, with why (best first)."""
    lines = [f"verdict: {verdict['headline']}"]
    if verdict.get("runner_up"):
        lines.append(f"  runner-up: {verdict['runner_up']}; margin: {verdict['margin']}")
    for name in verdict["ranking"]:
        if name != verdict.get("recommended"):
            lines.append(f"  {name}: {verdict['reasons'][name]}")
    return lines
