"""Where the base turns between the OCP's nodes: transcription, interpolation or tracking.

For each problem file and OCP method this solves at the defaults (``ocp`` from this run's
``ocp-reduced`` plan, as ``rlocp solve`` does), simulates the plan, and prints the largest base
rate |ω_b| of three motions, each with the base from zero momentum (the rate of a perfectly
reactionless motion is 0):

- ``plan``: the OCP's own joint motion (its piecewise-quadratic φ sampled ``--dense`` times per
  piece), so this is what the transcription leaves between its (3b) points;
- ``ref``: the simulator's reference φ_d(t) (its quintic interpolation of the plan's samples);
- ``sim``: the simulated plant under the PD law (13), what ``max_base_angular_velocity`` reports.

and the smallest S of the plan's samples, the simulation, and the bound the OCP was given.

Usage: ``python bench/bench_between_nodes.py problems/spinning.py problems/ur5_pair.py
--methods ocp-reduced,ocp``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.problem import load_problem
from rlocp.runner import run_method
from rlocp.simulation import SimulationSettings
from rlocp.simulation.reference import JointReference


def zero_momentum_rates(num: NumericModel, robot, q: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """|ω_b| (K,) rad/s of the base at zero momentum for joint motions ``q`` (K, nq), ``dphi`` (K, n)."""
    ang = list(robot.base_angular)
    return np.array([np.linalg.norm(num.base_twist(qk, dk)[ang]) for qk, dk in zip(q, dphi)])


def measure(path: str, methods: list[str], every: int = 1) -> list[dict]:
    """Solve ``path`` with ``methods`` and return one row of figures per method."""
    problem = load_problem(path)
    robot = problem.robot
    num = NumericModel(robot, problem.independent)
    phi_idx = list(robot.phi_indices)
    rows, earlier = [], {}
    for name in methods:
        t0 = time.perf_counter()
        run = run_method(problem, name, log=lambda s: None, earlier=earlier)
        wall = time.perf_counter() - t0
        earlier[name] = run.plan
        plan, sim, m = run.plan, run.sim, run.metrics
        qp = plan.q[::every]
        w_plan = zero_momentum_rates(num, robot, qp, plan.v[::every][:, phi_idx])
        ref = JointReference(plan.t, plan.q[:, robot.nqb:], plan.v[:, phi_idx],
                             (problem.simulation or SimulationSettings()).interpolation)
        ts = sim.t
        phi_d, dphi_d = ref.eval_many(ts)
        q_d = np.array([np.concatenate([qk[:robot.nqb], pk]) for qk, pk in zip(sim.q, phi_d)])
        w_ref = zero_momentum_rates(num, robot, q_d, dphi_d)
        rows.append({"problem": problem.name, "method": name, "status": plan.stats.return_status,
                     "iter": plan.stats.iterations, "t_solve": plan.stats.t_solve, "wall": wall,
                     "w_plan": float(w_plan.max()), "w_ref": float(w_ref.max()),
                     "w_sim": m["max_base_angular_velocity"], "S_bound": plan.stats.singularity_threshold,
                     "S_plan": float(np.min(plan.singularity_index)), "S_sim": m["min_singularity_index"],
                     "energy": m["energy"], "success": m["success"]})
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", nargs="+")
    ap.add_argument("--methods", default="ocp-reduced,ocp")
    ap.add_argument("--every", type=int, default=1, help="use every k-th plan sample for the plan's rate")
    args = ap.parse_args(argv)
    head = (f"{'problem':<14} {'method':<12} {'status':<26} {'iter':>4} {'solve s':>7} {'wall s':>7} "
            f"{'|w| plan':>9} {'|w| ref':>9} {'|w| sim':>9} {'S bound':>8} {'S plan':>8} {'S sim':>8} ok")
    print(head)
    for path in args.problems:
        for r in measure(path, args.methods.split(","), args.every):
            print(f"{r['problem']:<14} {r['method']:<12} {str(r['status']):<26} {r['iter']:>4} {r['t_solve']:>7.2f} "
                  f"{r['wall']:>7.2f} {r['w_plan']:>9.2e} {r['w_ref']:>9.2e} {r['w_sim']:>9.2e} "
                  f"{r['S_bound'] or float('nan'):>8.3g} {r['S_plan']:>8.3g} {r['S_sim']:>8.3g} {r['success']}",
                  flush=True)


if __name__ == "__main__":
    main()
