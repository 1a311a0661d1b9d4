"""Where a detumble OCP's time goes: the dynamics, one RK4 interval and its Jacobian, side by side.

Run from the repository root (the grasp state comes from a capture simulation cached by
``python -m rlocp.postcapture.run ... --out DIR``, in ``DIR/captures``)::

    PYTHONPATH=. python bench/bench_detumble_cost.py --case slow-no-wheels --captures DIR/captures
    PYTHONPATH=. python bench/bench_detumble_cost.py --case planar-no-wheels --captures DIR/captures --expand

It builds the reduced closed chain of the case (docs/detumble.md) and prints, each the best of
``--repeat`` evaluations: the SX instructions and the evaluation time of the dynamics, of one
shooting interval (the planner's MX graph of RK4 calls), of that interval's Jacobian (what
Ipopt's constraint Jacobian is made of, once per interval and iteration), of the grasp wrenches'
Jacobian, and with ``--expand`` the same interval expanded into one SX Function and its SX
Jacobian (build time and instructions too), and the interval's explicit chain-rule Jacobian
(``interval_function(..., jacobian="chain")``) with its difference from the AD one. The load (``os.getloadavg``) is printed: timings
on a shared machine are only comparable within one run.
"""

from __future__ import annotations

import argparse
import os
import runpy
import time
from pathlib import Path

import casadi as ca
import numpy as np

from rlocp.postcapture.detumble import _rk4, interval_function
from rlocp.postcapture.reduced import ReducedChain
from rlocp.postcapture.run import _Capture
from rlocp.postcapture.simulator import grasp_from_simulation

ROOT = Path(__file__).resolve().parents[1]


def best(f, *args, repeat=3):
    """The best wall time of ``repeat`` calls of ``f(*args)`` after one warm-up call, s."""
    f(*args)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f(*args)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="slow-no-wheels")
    ap.add_argument("--captures", required=True, help="folder of the cached capture npz files")
    ap.add_argument("--problem-file", default=str(ROOT / "problems" / "tumbling_detumble.py"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--expand", action="store_true", help="also the SX-expanded interval (slow to build)")
    args = ap.parse_args()
    case = {c.name: c for c in runpy.run_path(args.problem_file)["cases"]}[args.case]
    z = np.load(Path(args.captures) / f"{case.problem.name}-strategy-a.npz")
    sim = _Capture(True, "", z["t"], z["q"], z["v"])
    s = case.detumble
    state = grasp_from_simulation(case.problem, sim, case.payload, case.grasp, wheels=s.wheels is not None)
    print(f"case {args.case}, load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    red = ReducedChain(state, s.baumgarte)
    fun = red.functions()
    dyn, out = fun["dynamics"], fun["outputs"]
    nx, nu = dyn.size1_in(0), dyn.size1_in(1)
    x0 = np.concatenate([state.q[:red.nq], state.v[:red.nv], np.zeros(red.nw)])
    u0 = np.zeros(nu)
    h = s.horizon / s.N
    xs, us = ca.MX.sym("x", nx), ca.MX.sym("u", nu)
    step = ca.Function("step", [xs, us], [_rk4(dyn, fun["normalize"], xs, us, h / s.substeps, s.substeps, red.nq)])
    t0 = time.perf_counter()
    jac = step.jacobian()
    t_jac = time.perf_counter() - t0
    jout = out.jacobian()
    rows = [("dynamics", dyn.n_instructions(), best(dyn, x0, u0, repeat=args.repeat)),
            (f"interval ({s.substeps} RK4 steps, MX)", None, best(step, x0, u0, repeat=args.repeat)),
            (f"interval Jacobian (MX, built in {t_jac:.1f} s)", None,
             best(jac, x0, u0, np.zeros(nx), repeat=args.repeat)),
            ("wrench outputs Jacobian (SX)", out.n_instructions(),
             best(jout, x0, u0, np.zeros(3), np.zeros(out.size1_out(1)), repeat=args.repeat))]
    t0 = time.perf_counter()
    chain = interval_function(fun, h / s.substeps, s.substeps, red.nq, jacobian="chain")
    jch = chain.jacobian()
    t_ch = time.perf_counter() - t0
    ref = np.hstack([np.array(b) for b in jac(x0, u0, np.zeros(nx))])
    err = np.abs(np.hstack([np.array(b) for b in jch(x0, u0, np.zeros(nx))]) - ref).max() / np.abs(ref).max()
    rows.append((f"interval Jacobian (chain rule, built in {t_ch:.1f} s; rel. diff {err:.1e})", None,
                 best(jch, x0, u0, np.zeros(nx), repeat=args.repeat)))
    if args.expand:
        t0 = time.perf_counter()
        sx = step.expand()
        xe, ue = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        jsx = ca.Function("jsx", [xe, ue], [ca.jacobian(sx(xe, ue), ca.vertcat(xe, ue))])
        rows.append((f"interval Jacobian (SX expanded, built in {time.perf_counter() - t0:.1f} s)",
                     jsx.n_instructions(), best(jsx, x0, u0, repeat=args.repeat)))
    print(f"nx = {nx}, nu = {nu}, N = {s.N}: Ipopt's constraint Jacobian holds N interval Jacobians")
    for name, n_instr, t in rows:
        print(f"  {name:<60s} {'' if n_instr is None else f'{n_instr:>10d} instr':>17s} {1e3 * t:10.2f} ms")
    print(f"load at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
