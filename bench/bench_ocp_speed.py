"""Speed of the capture OCPs (issue 10): cold and warm wall times, the naive baseline, scaling.

It prints four tables, all measured in this one run (the machine is shared: compare ratios):

1. **cold / warm** for each problem and method at the problem's settings: ``cold`` with an empty
   solver cache and no template in the process (build, code generation and compiling included);
   ``warm (disk)`` a new template whose compiled library is loaded from the cache, as a second
   process would; ``warm (process)`` the same template and solver again, as a sweep's worker
   runs its cells. ``ocp`` includes its warm start (an ``ocp-reduced`` run) in every column.
2. **per iteration against the naive baseline** on the planar spinning problem at N = 100:
   ``naive`` is the same reduced NLP written with ``casadi.Opti`` and MX symbols, the bridge's
   Functions called once per piece and node (no stage Function, no map, no expand, no compiled
   code), from the same guess, with Ipopt's default options and at most ``--naive-iterations``
   iterations; with the settings' default ``lift_singularity`` it has the same lifted S bound.
3. **N scaling**: ``ocp-reduced`` on the planar problem at N = 50 … 400 (two pieces each), the
   time per iteration warm (process), at most ``--scaling-iterations`` iterations from the
   interpolation (the same cap in every row, so the rows compare the same early iterations).
4. **joint scaling**: ``ocp-reduced`` per iteration on the planar pair (6 joints), the UR5 pair
   (12) and the xArm7 pair (14) at N = 25, with the same cap.
5. **derivatives**: the stage-wise derivatives against CasADi's derivatives of the whole
   (expanded) graph, each cell in a fresh process (cold: no template, empty cache) at the
   problem's settings (``ocp`` with its warm start, which uses the same derivatives): the wall
   time, the build of the final solve (template, derivatives, code generation and compiling),
   its Ipopt iterations and time, the objective and the process's peak resident memory.

Usage::

    python bench/bench_ocp_speed.py [--tables 1 2 3 4 5] [--problems spinning ur5_pair]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from rlocp.ocp import BuildSettings, FullOcp, OcpReducedSettings, ReducedOcp, SolverSettings
from rlocp.ocp.transcription.guess import interpolation_guess
from rlocp.ocp.transcription.kinematic import KinematicReduced
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.nlp.template import clear_templates
from rlocp.ocp.formulation import functions
from rlocp.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
METHODS = {"ocp-reduced": ReducedOcp, "ocp": FullOcp}


def settings(problem, method: str, solver: dict | None = None, build: dict | None = None, **changes):
    """The problem's settings of ``method`` with ``changes``, and ``solver`` and ``build`` changes
    to its nested settings."""
    cls = METHODS[method]
    st = problem.settings_for(method) or cls.settings_class()
    return replace(st, solver=replace(st.solver, **(solver or {})), build=replace(st.build, **(build or {})),
                   **changes)


def timed(cls, st, problem) -> dict:
    t0 = time.perf_counter()
    plan = cls(st).run(problem)
    s = plan.stats.to_dict()
    return {"wall": time.perf_counter() - t0, "status": s["return_status"], "iterations": s["iterations"],
            "t_solve": s["t_solve"], "ms_per_it": 1e3 * s["t_solve"] / max(s["iterations"], 1),
            "compiled": s.get("compiled"), "cache": s.get("solver_cache"), "objective": s["objective"],
            **split(s)}


def split(stats: dict) -> dict:
    """Where a solve's time went: ms per call of the Hessian and of the constraint Jacobian, and
    Ipopt's own time per iteration (the solve less every function evaluation: the KKT
    factorizations, with their inertia corrections, and the line search's bookkeeping)."""
    it = max(stats["iterations"], 1)
    evals = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))

    def per_call(name):
        return 1e3 * stats.get(f"t_wall_{name}", 0.0) / max(stats.get(f"n_call_{name}", 0), 1)

    return {"ms_hess": per_call("nlp_hess_l"), "ms_jac": per_call("nlp_jac_g"),
            "ms_ipopt": 1e3 * (stats["t_solve"] - evals) / it}


def table_cold_warm(problems) -> None:
    print("\n1. cold / warm wall time, s (problem settings; 'ocp' includes its ocp-reduced warm start)")
    print(f"{'problem':<12} {'method':<12} {'compiled':<9} {'cold':>8} {'warm disk':>10} {'warm proc':>10} "
          f"{'iter':>5} {'ms/iter':>8} status")
    for name in problems:
        problem = load_problem(ROOT / "problems" / f"{name}.py")
        for method in ("ocp-reduced", "ocp"):
            with tempfile.TemporaryDirectory() as cache:
                os.environ["RLOCP_CACHE_DIR"] = cache
                clear_templates()
                st = settings(problem, method)
                cold = timed(METHODS[method], st, problem)
                clear_templates()
                disk = timed(METHODS[method], st, problem)
                proc = timed(METHODS[method], st, problem)
            print(f"{name:<12} {method:<12} {str(cold['compiled']):<9} {cold['wall']:>8.1f} {disk['wall']:>10.1f} "
                  f"{proc['wall']:>10.1f} {proc['iterations']:>5} {proc['ms_per_it']:>8.1f} {proc['status']}",
                  flush=True)


def naive_reduced(problem, N: int, substeps: int, max_iter: int) -> dict:
    """The naive baseline of table 2 (module docstring)."""
    st = OcpReducedSettings(N=N, substeps=substeps, solver=SolverSettings(warm_start=None, coarse_N=None),
                            build=BuildSettings(compiled=False))
    fns = Formulation(problem, st)
    kin = KinematicReduced(fns)
    n, nb, M = fns.sizes.n, fns.sizes.nb, N * substeps
    T = float(problem.T)
    hp = T / M
    q_of_phi, rnea = functions.q_of_phi0(fns), fns.sym["rnea"]
    term_p, goal = functions.terminal(fns), ca.DM(fns.goal_values())
    t0 = time.perf_counter()
    opti = ca.Opti()
    PHI, DP, U, AB = (opti.variable(n, M + 1), opti.variable(n, M + 1), opti.variable(n, M),
                      opti.variable(nb, M))
    velocity = kin.velocity
    cost = 0
    opti.subject_to(PHI[:, 0] == np.asarray(problem.phi0))
    opti.subject_to(DP[:, 0] == 0)
    times = np.linspace(0.0, T, N + 1)
    lifted = []
    for i in range(M):
        phi, dphi, u = PHI[:, i], DP[:, i], U[:, i]
        qm = q_of_phi(phi + 0.5 * hp * dphi + 0.125 * hp ** 2 * u)
        r = rnea(qm, velocity(qm, dphi + 0.5 * hp * u), ca.vertcat(AB[:, i], u))
        opti.subject_to(r[:nb] == 0)
        cost = cost + hp * ca.sumsqr(r[nb:])
        opti.subject_to(PHI[:, i + 1] == phi + hp * dphi + 0.5 * hp ** 2 * u)
        opti.subject_to(DP[:, i + 1] == dphi + hp * u)
        q1 = q_of_phi(PHI[:, i + 1])
        v1 = ca.vertcat(ca.MX.zeros(nb), DP[:, i + 1])
        if (i + 1) % substeps == 0:
            k = (i + 1) // substeps
            pn = fns.node_values(np.array([times[k]]))[:, 0]
            if fns.lifted:  # the same lifted S bound as rlocp's NLP (OcpSettings.lift_singularity)
                Z = opti.variable(fns.lift_size)
                lifted.append((Z, (i + 1)))
                react, sing, clear, lift = functions.path(fns, k == N)(q1, v1, pn, Z)
                opti.subject_to(lift == 0)
            else:
                react, sing, clear = functions.path(fns, k == N)(q1, v1, pn)
            opti.subject_to(sing >= 0)
            opti.subject_to(clear >= 0)
        else:
            react = functions.reactionless(fns)(q1, v1)
        opti.subject_to(react == 0)
    perr, verr, _ = term_p(q_of_phi(PHI[:, M]), velocity(q_of_phi(PHI[:, M]), DP[:, M]), goal)
    opti.subject_to(perr == 0)
    opti.subject_to(verr == 0)
    lo, hi = fns.robot.phi_limits
    opti.subject_to(opti.bounded(lo[:, None] @ np.ones((1, M + 1)), PHI, hi[:, None] @ np.ones((1, M + 1))))
    opti.minimize(cost)
    g = interpolation_guess(fns, times)
    tp = np.linspace(0.0, T, M + 1)
    phi_p = np.column_stack([np.interp(tp, g.t, g.phi[:, j]) for j in range(n)])
    dphi_p = np.column_stack([np.interp(tp, g.t, g.dphi[:, j]) for j in range(n)])
    opti.set_initial(PHI, phi_p.T)
    opti.set_initial(DP, dphi_p.T)
    opti.set_initial(U, (np.diff(dphi_p, axis=0) / hp).T)
    for Z, i in lifted:
        opti.set_initial(Z, fns.lift_value(np.asarray(q_of_phi(phi_p[i])).ravel()))
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False},
                {"print_level": 0, "sb": "yes", "max_iter": max_iter})
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        sol = opti.solve_limited()
    except RuntimeError:
        sol = opti.debug
    t_solve = time.perf_counter() - t0
    it = int(sol.stats()["iter_count"])
    return {"t_setup": t_setup, "t_solve": t_solve, "iterations": it, "ms_per_it": 1e3 * t_solve / max(it, 1),
            "status": sol.stats()["return_status"]}


def table_naive(N: int, max_iter: int) -> None:
    print(f"\n2. per Ipopt iteration at N = {N} on problems/spinning.py (ocp-reduced's NLP, 2 pieces)")
    problem = load_problem(ROOT / "problems" / "spinning.py")
    base = settings(problem, "ocp-reduced", N=N, substeps=2, solver=dict(warm_start=None, coarse_N=None))
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        os.environ["RLOCP_CACHE_DIR"] = cache
        for label, comp, der in (("compiled, graph", True, "graph"), ("compiled, stagewise", True, "stagewise"),
                                 ("interp., graph", False, "graph"), ("interp., stagewise", False, "stagewise")):
            clear_templates()
            st = replace(base, build=replace(base.build, compiled=comp, derivatives=der))
            timed(ReducedOcp, st, problem)  # build (and compile) once
            r = timed(ReducedOcp, st, problem)
            rows.append((label, r["iterations"], r["t_solve"], r["ms_per_it"], r["status"]))
    nv = naive_reduced(problem, N, 2, max_iter)
    rows.append(("naive Opti/MX", nv["iterations"], nv["t_solve"], nv["ms_per_it"], nv["status"]))
    print(f"{'solver':<20} {'iter':>5} {'solve s':>8} {'ms/iter':>8}  naive/this  status")
    for label, it, ts, ms, status in rows:
        print(f"{label:<20} {it:>5} {ts:>8.2f} {ms:>8.1f}  {nv['ms_per_it'] / ms:>9.1f}x  {status}", flush=True)


def capped(st, max_iter: int | None):
    """``st`` with Ipopt's ``max_iter`` set to ``max_iter`` (None: unchanged)."""
    if max_iter is None:
        return st
    return replace(st, solver=replace(st.solver, ipopt_options=dict(st.solver.ipopt_options, max_iter=max_iter)))


def table_n_scaling(Ns, max_iter: int | None = None) -> None:
    print("\n3. ocp-reduced per iteration against N (problems/spinning.py, 2 pieces, warm in the process, "
          f"at most {max_iter} iterations)")
    problem = load_problem(ROOT / "problems" / "spinning.py")
    print(f"{'N':>5} {'iter':>5} {'solve s':>8} {'ms/iter':>8} {'ms/iter/N':>10} {'hess ms':>8} {'jac ms':>7} "
          f"{'ipopt ms/it':>11} status")
    for N in Ns:
        st = capped(settings(problem, "ocp-reduced", N=N, substeps=2, solver=dict(warm_start=None, coarse_N=None)),
                    max_iter)
        timed(ReducedOcp, st, problem)
        r = timed(ReducedOcp, st, problem)
        print(f"{N:>5} {r['iterations']:>5} {r['t_solve']:>8.2f} {r['ms_per_it']:>8.1f} {r['ms_per_it'] / N:>10.3f} "
              f"{r['ms_hess']:>8.1f} {r['ms_jac']:>7.1f} {r['ms_ipopt']:>11.1f} {r['status']}", flush=True)


def table_joint_scaling(names, max_iter: int | None = None) -> None:
    print("\n4. ocp-reduced per iteration against the number of joints (N = 25, 2 pieces, warm in the process, "
          f"at most {max_iter} iterations)")
    print(f"{'problem':<12} {'joints':>6} {'iter':>5} {'ms/iter':>8} {'hess ms':>8} {'jac ms':>7} {'ipopt ms/it':>11} "
          f"{'compiled':<9} status")
    for name in names:
        problem = load_problem(ROOT / "problems" / f"{name}.py")
        st = capped(settings(problem, "ocp-reduced", N=25, substeps=2, solver=dict(coarse_N=None)), max_iter)
        timed(ReducedOcp, st, problem)
        r = timed(ReducedOcp, st, problem)
        print(f"{name:<12} {problem.robot.n_phi:>6} {r['iterations']:>5} {r['ms_per_it']:>8.1f} {r['ms_hess']:>8.1f} "
              f"{r['ms_jac']:>7.1f} {r['ms_ipopt']:>11.1f} {str(r['compiled']):<9} {r['status']}", flush=True)


def derivatives_cell(name: str, method: str, derivatives: str, compiled: bool) -> dict:
    """One cell of table 5, run in this (fresh) process."""
    import resource  # noqa: PLC0415
    problem = load_problem(ROOT / "problems" / f"{name}.py")
    st = settings(problem, method, build=dict(derivatives=derivatives, compiled=compiled))
    t0 = time.perf_counter()
    plan = METHODS[method](st).run(problem)
    s = plan.stats.to_dict()
    return {"wall": time.perf_counter() - t0, "build": s["t_template"] + s["t_solver_build"],
            "iterations": s["iterations"], "t_solve": s["t_solve"], "objective": s["objective"],
            "status": s["return_status"], "compiled": s["compiled"],
            "rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20}


def table_derivatives(problems) -> None:
    import json  # noqa: PLC0415
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415
    print("\n5. stage-wise against whole-graph derivatives (cold, one process per row, problem settings)")
    print(f"{'problem':<12} {'method':<12} {'derivatives':<10} {'compiled':<9} {'wall s':>7} {'build s':>8} {'iter':>5} "
          f"{'solve s':>8} {'ms/iter':>8} {'objective':>14} {'peak GB':>8} status")
    for name in problems:
        planar = load_problem(ROOT / "problems" / f"{name}.py").robot.planar
        for method in ("ocp-reduced", "ocp"):
            for der in ("stagewise", "graph"):
                with tempfile.TemporaryDirectory() as cache:
                    env = dict(os.environ, RLOCP_CACHE_DIR=cache)
                    out = subprocess.run([sys.executable, __file__, "--derivatives-cell", name, method, der,
                                          "1" if planar else "0"], capture_output=True, text=True, env=env)
                if out.returncode != 0:
                    print(f"{name:<12} {method:<12} {der:<10} failed: {(out.stderr.strip().splitlines() or ['?'])[-1]}")
                    continue
                r = json.loads(out.stdout.strip().splitlines()[-1])
                print(f"{name:<12} {method:<12} {der:<10} {str(r['compiled']):<9} {r['wall']:>7.1f} {r['build']:>8.1f} "
                      f"{r['iterations']:>5} {r['t_solve']:>8.2f} {1e3 * r['t_solve'] / max(r['iterations'], 1):>8.1f} "
                      f"{r['objective']:>14.8g} {r['rss_gb']:>8.2f} {r['status']}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tables", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--problems", nargs="+", default=["spinning", "ur5_pair"])
    ap.add_argument("--naive-N", type=int, default=100)
    ap.add_argument("--naive-iterations", type=int, default=30)
    ap.add_argument("--N", type=int, nargs="+", default=[50, 100, 200, 400])
    ap.add_argument("--scaling-iterations", type=int, default=40,
                    help="Ipopt's max_iter in tables 3 and 4 (0: no cap)")
    ap.add_argument("--joint-problems", nargs="+", default=["spinning", "ur5_pair", "xarm7_pair"])
    ap.add_argument("--derivatives-cell", nargs=4, metavar=("PROBLEM", "METHOD", "DERIVATIVES", "COMPILED"),
                    help="run one cell of table 5 and print it as JSON (used by table 5)")
    args = ap.parse_args(argv)
    if args.derivatives_cell:
        import json  # noqa: PLC0415
        name, method, der, comp = args.derivatives_cell
        print(json.dumps(derivatives_cell(name, method, der, comp == "1")))
        return 0
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores)")
    if 1 in args.tables:
        table_cold_warm(args.problems)
    if 2 in args.tables:
        table_naive(args.naive_N, args.naive_iterations)
    if 3 in args.tables:
        table_n_scaling(args.N, args.scaling_iterations or None)
    if 4 in args.tables:
        table_joint_scaling(args.joint_problems, args.scaling_iterations or None)
    if 5 in args.tables:
        table_derivatives(args.problems)
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
