"""Fatrop against Ipopt (MUMPS) on the same ``ocp-reduced`` NLP (issue 10's last candidate).

Fatrop is a structure-exploiting interior-point solver for optimal control that CasADi ships. It
needs the NLP in stage order: the decisions as ``x_0, u_0, x_1, u_1, …, x_M`` and the constraints
stage by stage, each piece's continuity rows (``x_{k+1} − F(x_k, u_k) = 0``, found by
``structure_detection="auto"``) before the stage's path rows. rlocp's template stores its decisions block by block (all φ, all
φ̇, all u, all a_b), so this script permutes the template's own decisions and rows into stage
order, with the parameters fixed at one problem's values, and gives the *same* permuted NLP, with
the same guess and bounds, to both solvers. Both get CasADi's derivatives of the expanded graph, so
the difference is the solver alone. The lifted S bound is off here: its variables live at the
nodes only and would make the controls' size vary from stage to stage.

Per stage, with n joints, nb base coordinates and nl base linear-velocity coordinates: the state
is (φ, φ̇/v_s) (2n), the control (φ̈/a_s, a_b/a_s, v_b/v_s) (n + nb + nl).

Usage::

    python bench/bench_fatrop.py [--problem spinning] [--N 25] [--substeps 4] [--max-iter 1000]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from rlocp.ocp import ReducedOcp
from rlocp.ocp.transcription.guess import interpolation_guess
from rlocp.ocp.settings import DEFAULT_IPOPT_OPTIONS
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]


def stage_order(n: int, nb: int, nl: int, M: int) -> list[np.ndarray]:
    """Indices into the template's decision vector, stage by stage: for k < M the state
    (φ_k, φ̇_k) and the control (u_k, a_b,k, v_b,k), for k = M the state alone (``nl``: the
    base's linear velocity coordinates, a decision per piece)."""
    o_dp, o_u = n * (M + 1), 2 * n * (M + 1)
    o_ab = o_u + n * M
    o_vb = o_ab + nb * M
    stages = []
    for k in range(M + 1):
        idx = [np.arange(k * n, (k + 1) * n), o_dp + np.arange(k * n, (k + 1) * n)]
        if k < M:
            idx += [o_u + np.arange(k * n, (k + 1) * n), o_ab + np.arange(k * nb, (k + 1) * nb),
                    o_vb + np.arange(k * nl, (k + 1) * nl)]
        stages.append(np.concatenate(idx))
    return stages


def staged_nlp(tpl, vals, n: int, nb: int, nl: int, M: int):
    """The template's NLP at ``vals.p`` with decisions and rows in stage order.

    Returns
    -------
    nlp : dict
        ``x``, ``f``, ``g`` (MX) for ``nlpsol``.
    x0, lbx, ubx, lbg, ubg : numpy.ndarray
        Permuted guess and bounds.
    equality : list of bool
        Which rows are equalities.
    perm : numpy.ndarray
        ``x_template = x_staged[inverse(perm)]``, i.e. ``x_staged = x_template[perm]``.
    """
    stages = stage_order(n, nb, nl, M)
    perm = np.concatenate(stages)
    if tpl.x.numel() != perm.size:
        raise SystemExit(f"the template has {tpl.x.numel()} decisions, the stage order {perm.size}: "
                         "lift_singularity must be off")
    inv = np.argsort(perm)
    xs = ca.MX.sym("x", perm.size)
    fg = ca.Function("fg", [tpl.x, tpl.p], [tpl.f, tpl.g])
    f, g = fg(xs[inv.tolist()], vals.p)
    stage_of = np.repeat(np.arange(M + 1), [len(s) for s in stages])  # of each staged decision
    jac = ca.jacobian_sparsity(g, xs)
    rows, colind = np.array(jac.row()), np.array(jac.colind())
    lo, hi = np.full(g.numel(), M + 1), np.full(g.numel(), -1)
    for c in range(perm.size):
        r = rows[colind[c]:colind[c + 1]]
        lo[r] = np.minimum(lo[r], stage_of[c])
        hi[r] = np.maximum(hi[r], stage_of[c])
    if np.any(hi < 0) or np.any(hi - lo > 1):
        raise SystemExit("a constraint row touches no decision, or more than two stages")
    order = []
    for k in range(M + 1):  # Fatrop's block order: the continuity rows into stage k + 1, then stage k's path rows
        order += list(np.flatnonzero((lo == k) & (hi == k + 1))) + list(np.flatnonzero((lo == k) & (hi == k)))
    lbg, ubg = np.asarray(tpl.lbg, float), np.asarray(tpl.ubg, float)
    order = np.array(order)
    lbx, ubx = vals.lbx[perm].copy(), vals.ubx[perm].copy()
    # the start state, fixed by equal bounds in the template, as equality rows of stage 0 (after its
    # continuity rows): an interior-point method cannot keep x strictly inside lbx = ubx
    fixed = np.flatnonzero(lbx == ubx)
    if np.any(stage_of[fixed] != 0):
        raise SystemExit("a decision other than the start state is fixed by its bounds")
    n_gap0 = int(np.sum((lo == 0) & (hi == 1)))
    start = xs[fixed.tolist()] - lbx[fixed]
    blocks = [g[order[:n_gap0].tolist()], start, g[order[n_gap0:].tolist()]]
    lbg = np.concatenate([lbg[order[:n_gap0]], np.zeros(fixed.size), lbg[order[n_gap0:]]])
    ubg = np.concatenate([ubg[order[:n_gap0]], np.zeros(fixed.size), ubg[order[n_gap0:]]])
    lbx[fixed], ubx[fixed] = -np.inf, np.inf
    nlp = {"x": xs, "f": f, "g": ca.vertcat(*blocks)}
    return nlp, vals.x0[perm], lbx, ubx, lbg, ubg, list(lbg == ubg), perm


def solve(name: str, nlp, opts, x0, lbx, ubx, lbg, ubg) -> dict:
    solver = ca.nlpsol(name, name, nlp, opts)
    t0 = time.perf_counter()
    out = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    t = time.perf_counter() - t0
    st = solver.stats()
    it = int(st.get("iter_count", st.get("iterations", -1)) or -1)
    x = np.asarray(out["x"]).ravel()
    g = np.asarray(out["g"]).ravel()
    viol = max(float(np.max(np.maximum(lbg - g, 0.0), initial=0.0)), float(np.max(np.maximum(g - ubg, 0.0), initial=0.0)),
               float(np.max(np.maximum(lbx - x, 0.0), initial=0.0)), float(np.max(np.maximum(x - ubx, 0.0), initial=0.0)))
    if "fatrop" in st:
        print("  fatrop:", {k: (round(v, 3) if isinstance(v, float) else v) for k, v in st["fatrop"].items()})
    return {"status": st.get("return_status", "?"), "success": bool(st.get("success")), "iterations": it,
            "t": t, "f": float(out["f"]), "x": x, "violation": viol}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="spinning")
    ap.add_argument("--N", type=int, default=25)
    ap.add_argument("--substeps", type=int, default=4)
    ap.add_argument("--max-iter", type=int, default=1000)
    args = ap.parse_args(argv)
    problem = load_problem(ROOT / "problems" / f"{args.problem}.py")
    base = problem.settings_for("ocp-reduced") or ReducedOcp.settings_class()
    st = replace(base, N=args.N, substeps=args.substeps, lift_singularity=False,
                 solver=replace(base.solver, coarse_N=None, warm_start=None))
    method = ReducedOcp(st)
    fns = Formulation(problem, st)
    tpl, _ = method.template(fns)
    guess = interpolation_guess(fns, np.linspace(0.0, float(problem.T), st.N + 1))
    vals = method.values(fns, tpl, guess)
    n, nb, M = fns.sizes.n, fns.sizes.nb, st.N * st.substeps
    nl = tpl.data["kin"].n_lin
    t0 = time.perf_counter()
    nlp, x0, lbx, ubx, lbg, ubg, eq, perm = staged_nlp(tpl, vals, n, nb, nl, M)
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores)")
    print(f"{args.problem}, ocp-reduced, N = {st.N} x {st.substeps} ({M} stages), {perm.size} decisions, "
          f"{len(lbg)} rows ({sum(eq)} equalities), direct S bound; staged in {time.perf_counter() - t0:.1f} s")
    ipopt_opts = dict(DEFAULT_IPOPT_OPTIONS, max_iter=args.max_iter)
    runs = {
        "ipopt": {"expand": True, "print_time": False, "error_on_fail": False,
                  "ipopt": dict(ipopt_opts, sb="yes")},
        "fatrop": {"expand": True, "print_time": False, "error_on_fail": False, "structure_detection": "auto",
                   "equality": eq, "fatrop": {"print_level": 0, "max_iter": args.max_iter, "tol": ipopt_opts["tol"]}},
    }
    print(f"{'solver':<8} {'status':<28} {'iter':>5} {'solve s':>8} {'ms/iter':>8} {'objective (scaled)':>19} "
          f"{'violation':>10}")
    res = {}
    for name, opts in runs.items():
        try:
            r = solve(name, nlp, opts, x0, lbx, ubx, lbg, ubg)
        except RuntimeError as exc:
            print(f"{name:<8} failed: {str(exc).strip().splitlines()[-1]}")
            continue
        res[name] = r
        print(f"{name:<8} {r['status']:<28} {r['iterations']:>5} {r['t']:>8.2f} "
              f"{1e3 * r['t'] / max(r['iterations'], 1):>8.1f} {r['f']:>19.10g} {r['violation']:>10.2e}", flush=True)
    if len(res) == 2:
        d = np.max(np.abs(res["ipopt"]["x"] - res["fatrop"]["x"]))
        print(f"largest difference between the two solutions (scaled decisions): {d:.2e}")
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
