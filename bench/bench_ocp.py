"""Benchmark of the capture OCPs on problems/spinning.py: ``ocp``, ``ocp-reduced`` and a naive baseline.

For each N it prints the solve time, the Ipopt iterations, the time per iteration, the Ipopt
return status and the share of the time spent in the Hessian of the Lagrangian, for

- ``ocp-reduced`` from its default guess (the interpolation, through the grid continuation;
  ``solve s`` and ``iter`` are the last grid's, ``total s`` everything);
- ``ocp`` warm-started from the ``ocp-reduced`` plan (its default); ``total s`` counts the warm start;
- ``naive``: casadi.Opti with MX symbols, the bridge's ``aba`` called per RK4 stage of every
  interval (no stage Function, no map, no expand), Ipopt's default options, and a
  linear-interpolation guess (joint angles linear from φ(0) to the IK solution at T, rates constant,
  torques zero). It is the same NLP as ``ocp``'s defaults: two RK4 steps per interval with a
  torque each, (3b) at the nodes and between the steps, the singularity and clearance bounds
  at the nodes, the terminal, torque and joint-rate constraints; but the configuration is
  Pinocchio's (``integrate``, equality of the coordinates).

Every solve is bounded by Ipopt's ``max_cpu_time`` (``--time-limit``, s). A run that hits it is
reported with its status, and its time is a lower bound.

Usage::

    python bench/bench_ocp.py [--N 50 100 200 400] [--time-limit 300] [--methods ocp-reduced ocp naive]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import casadi as ca
import numpy as np

from rlocp.ocp import FullOcp, OcpReducedSettings, OcpSettings, ReducedOcp
from rlocp.ocp.guess import terminal_joint_angles
from rlocp.ocp.stages import RK4, OcpFunctions
from rlocp.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]


def naive(problem, N: int, time_limit: float) -> dict:
    """The naive baseline (module docstring); returns the same stats keys as the OCP methods."""
    fns = OcpFunctions(problem, OcpSettings(N=N))
    sz, sym = fns.sizes, fns.sym
    nq, nv, nb, n = sz.nq, sz.nv, sz.nb, sz.n
    T = float(problem.T)
    h = T / N
    t0 = time.perf_counter()
    opti = ca.Opti()
    m = fns.settings.substeps  # RK4 steps per interval, one torque each, as in ``ocp``
    Q, V, U = opti.variable(nq, N + 1), opti.variable(nv, N + 1), opti.variable(n, N * m)
    aba, integ = sym["aba"], sym["integrate"]
    react = fns.reactionless_constraint()
    A, b, _ = RK4
    opti.subject_to(Q[:, 0] == fns.q0)
    opti.subject_to(V[:, 0] == 0)
    cost, dt = 0, h / m
    for k in range(N):
        q, v = Q[:, k], V[:, k]
        for j in range(m):
            tau = ca.vertcat(ca.MX.zeros(nb), U[:, k * m + j])
            kq, kv = [], []
            for i in range(4):
                dq = sum((A[i][l] * kq[l] for l in range(i)), ca.MX.zeros(nv))
                dv = sum((A[i][l] * kv[l] for l in range(i)), ca.MX.zeros(nv))
                qi = integ(q, dt * dq) if i else q
                vi = v + dt * dv
                kq.append(vi)
                kv.append(aba(qi, vi, tau))
            q = integ(q, dt * sum(b[i] * kq[i] for i in range(4)))
            v = v + dt * sum(b[i] * kv[i] for i in range(4))
            cost = cost + dt * ca.sumsqr(U[:, k * m + j])
            if j < m - 1:
                opti.subject_to(react(q, v) == 0)
        opti.subject_to(Q[:, k + 1] == q)
        opti.subject_to(V[:, k + 1] == v)
    for k in range(1, N + 1):
        r, _, sing, clear = fns.node_constraints(k == N)(Q[:, k], V[:, k])
        opti.subject_to(r == 0)
        opti.subject_to(sing >= 0)
        opti.subject_to(clear >= 0)
    perr, verr, _ = fns.terminal()(Q[:, N], V[:, N])
    opti.subject_to(perr == 0)
    opti.subject_to(verr == 0)
    lo, hi = fns.settings.torque_bounds
    opti.subject_to(opti.bounded(lo, ca.vec(U), hi))
    dlo, dhi = fns.settings.joint_velocity_bounds
    opti.subject_to(opti.bounded(dlo, ca.vec(V[nb:, :]), dhi))
    opti.minimize(cost)
    phiF = terminal_joint_angles(fns)
    s = np.linspace(0, 1, N + 1)
    phi = np.asarray(problem.phi0) + np.outer(s, phiF - np.asarray(problem.phi0))
    qg = np.tile(fns.q0[:, None], N + 1)
    qg[nq - n:, :] = phi.T
    vg = np.zeros((nv, N + 1))
    vg[nb:, :] = ((phiF - np.asarray(problem.phi0)) / T)[:, None]
    opti.set_initial(Q, qg)
    opti.set_initial(V, vg)
    opti.set_initial(U, 0)
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False},
                {"print_level": 0, "sb": "yes", "max_cpu_time": time_limit})
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        sol = opti.solve_limited()
    except RuntimeError:  # Opti raises on some failures even in solve_limited; the stats remain
        sol = opti.debug
    t_solve = time.perf_counter() - t0
    st = sol.stats()
    return {"return_status": st["return_status"], "iterations": int(st["iter_count"]), "t_solve": t_solve,
            "t_total": t_setup + t_solve,
            "t_setup": t_setup, "t_wall_nlp_hess_l": float(st.get("t_wall_nlp_hess_l", 0.0)),
            "objective": float(sol.value(cost))}


def run_ocp(problem, method: str, N: int, time_limit: float) -> dict:
    """Solve with ``ocp-reduced`` or ``ocp`` (the latter warm-started from ``ocp-reduced``);
    ``t_total`` is the wall time of everything, the warm start and the grid continuation included."""
    opts = {"max_cpu_time": time_limit}
    red = ReducedOcp(OcpReducedSettings(N=N, ipopt_options=opts))
    t0 = time.perf_counter()
    warm = red.run(problem)
    t_red = time.perf_counter() - t0
    if method == "ocp-reduced":
        return dict(warm.stats, t_total=t_red)
    t0 = time.perf_counter()
    st = FullOcp(OcpSettings(N=N, ipopt_options=opts)).run(problem, initial_plan=warm).stats
    return dict(st, t_total=t_red + time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=[50, 100, 200, 400])
    ap.add_argument("--time-limit", type=float, default=300.0, help="Ipopt max_cpu_time per solve, s")
    ap.add_argument("--methods", nargs="+", default=["ocp-reduced", "ocp", "naive"])
    ap.add_argument("--problem", default=str(ROOT / "problems" / "spinning.py"))
    ap.add_argument("--json", help="also write the rows to this JSON file")
    args = ap.parse_args(argv)
    problem = load_problem(args.problem)
    rows = []
    print(f"{'method':<12} {'N':>4} {'status':<28} {'iter':>5} {'solve s':>9} {'s/iter':>8} {'hess %':>7} "
          f"{'objective':>11} {'total s':>8}")
    for N in args.N:
        for m in args.methods:
            st = naive(problem, N, args.time_limit) if m == "naive" else run_ocp(problem, m, N, args.time_limit)
            it = max(st["iterations"], 1)
            hess = 100 * st.get("t_wall_nlp_hess_l", 0.0) / st["t_solve"] if st["t_solve"] > 0 else 0.0
            row = dict(method=m, N=N, status=st["return_status"], iterations=st["iterations"],
                       t_solve=st["t_solve"], t_per_iteration=st["t_solve"] / it, hessian_share=hess,
                       objective=st["objective"], t_total=st["t_total"])
            rows.append(row)
            print(f"{m:<12} {N:>4} {row['status']:<28} {row['iterations']:>5} {row['t_solve']:>9.2f} "
                  f"{row['t_per_iteration']:>8.3f} {hess:>6.0f}% {row['objective']:>11.5g} "
                  f"{row['t_total']:>8.2f}", flush=True)
    by = {(r["method"], r["N"]): r for r in rows}
    print("\nratios naive / method, total wall time (warm start, continuation and setup included):")
    for N in args.N:
        nv_ = by.get(("naive", N))
        if nv_ is None:
            continue
        parts = [f"{m}: {nv_['t_total'] / by[(m, N)]['t_total']:.1f}x" for m in ("ocp", "ocp-reduced") if (m, N) in by]
        ok = nv_["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        print(f"  N = {N}: " + ", ".join(parts) + ("" if ok else f" (naive did not converge: {nv_['status']}; a lower bound)"))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
