"""Size and cost of each stage Function's derivatives in an OCP's NLP (issue 10).

For every stage Function that the transcription maps over its grid (``StageCalls``), it prints how
often one evaluation of the NLP's Hessian calls it, the instructions of the stage Function, of its
Jacobian and of its Hessian of wᵀ·outputs (built as the stage-wise solver builds them:
:func:`rlocp.ocp.nlp.stagewise._stage_derivatives`), and the measured time of one interpreted call of
that Hessian and Jacobian at random inputs (the median of ``--repeat`` calls), times the count.

Usage::

    python bench/bench_stage_derivatives.py xarm7_pair [--N 25] [--method ocp-reduced] [--repeat 20]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from rlocp.ocp import FullOcp, ReducedOcp
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.nlp.stagewise import _stage_derivatives
from rlocp.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
METHODS = {"ocp-reduced": ReducedOcp, "ocp": FullOcp}


def median_ms(fn, args, repeat: int) -> float:
    """Median wall time of ``fn(*args)`` over ``repeat`` calls, ms."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem", help="a file name in problems/ without .py")
    ap.add_argument("--N", type=int, default=None, help="grid (default: the problem's)")
    ap.add_argument("--method", choices=sorted(METHODS), default="ocp-reduced")
    ap.add_argument("--repeat", type=int, default=20)
    a = ap.parse_args(argv)
    problem = load_problem(ROOT / "problems" / f"{a.problem}.py")
    cls = METHODS[a.method]
    st = problem.settings_for(a.method) or cls.settings_class()
    method = cls(replace(st, solver=replace(st.solver, coarse_N=None), **({} if a.N is None else {"N": a.N})))
    fns = Formulation(problem, method.resolve_settings(problem))
    tpl, _ = method.template(fns)
    _, calls = tpl.data["stagewise"]
    rng = np.random.default_rng(0)
    print(f"{a.problem}, {a.method}, N = {fns.settings.N} × {fns.settings.substeps}")
    print(f"{'stage':<22} {'calls':>5} {'f':>8} {'jacobian':>9} {'hessian':>9} {'hess ms × calls':>16} "
          f"{'jac ms × calls':>15}")
    total = [0, 0.0, 0.0]
    for c in calls.calls:
        fn = c.function
        xdep = [i for i, arg in enumerate(c.args) if ca.depends_on(arg, tpl.x)]
        jac, hess = _stage_derivatives(fn, xdep)
        args = [0.1 * rng.normal(size=fn.sparsity_in(i).shape) for i in range(fn.n_in())]
        w = rng.normal(size=hess.sparsity_in(hess.n_in() - 1).shape)
        th = median_ms(hess, [*args, w], a.repeat) * c.count
        tj = median_ms(jac, args, a.repeat) * c.count
        total = [total[0] + hess.n_instructions() * c.count, total[1] + th, total[2] + tj]
        print(f"{fn.name():<22} {c.count:>5} {fn.n_instructions():>8} {jac.n_instructions():>9} "
              f"{hess.n_instructions():>9} {th:>16.1f} {tj:>15.1f}", flush=True)
    print(f"per Hessian evaluation: {total[0] / 1e6:.1f} M instructions, {total[1]:.0f} ms interpreted; "
          f"per Jacobian {total[2]:.0f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
