"""Benchmark of the closed loop's replanner: the time of one replan, warm, on one core.

Run from the repository root::

    PYTHONPATH=. python bench/bench_replan.py [--problems ur5_pair,spinning,xarm7_pair] [--repeat 20]

For each problem it builds a reactionless joint motion over the problem's T (samples every 0.1 s,
no planner), then times :func:`rlocp.closedloop.replan.retarget` at ``--repeat`` estimate times
spread over [0, T − 3 s], each with the grapple predictions moved by 5 mm and 0.5 mm/s in random
directions (seeded), as an estimate error would. It prints the median, 95th percentile and
maximum of the wall times and the predicted terminal errors before and after. The issue's
targets: dual UR5 median ≤ 200 ms and p95 ≤ 400 ms, planar ≤ 50 ms median.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from rlocp.closedloop.replan import Reference, retarget
from rlocp.problem import load_problem
from rlocp.simulation.joint_plans import null_space_joint_plan

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default="ur5_pair,spinning,xarm7_pair")
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    for name in args.problems.split(","):
        problem = load_problem(ROOT / "problems" / f"{name}.py")
        robot, T = problem.robot, float(problem.T)
        plan = null_space_joint_plan(problem, T, int(round(T / 0.1)) + 1, scale=0.3, seed=1, method="bench")
        ref = Reference(plan.t, plan.q[:, robot.nqb:], plan.v[:, robot.nb:])
        dim = 2 if robot.planar else 3
        from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
        nm = NumericModel(robot)
        goal_p = nm.ee_poses(plan.q[-1])[0][:, :dim]
        goal_v = np.zeros_like(goal_p)
        rng = np.random.default_rng(0)
        walls, before, after, its = [], [], [], []
        retarget(robot, ref, 1.0, T, plan.q[10], goal_p + 0.005, goal_v, problem.tolerances)  # warm-up
        for t_k in np.linspace(0.0, T - 3.0, args.repeat):
            k = int(np.searchsorted(plan.t, t_k))
            d = rng.normal(size=goal_p.shape)
            dp = 0.005 * d / np.linalg.norm(d, axis=1, keepdims=True)
            dv = 0.0005 * d / np.linalg.norm(d, axis=1, keepdims=True)
            w0 = time.perf_counter()
            out = retarget(robot, ref, t_k + 0.5, T, plan.q[k], goal_p + dp, goal_v + dv, problem.tolerances)
            walls.append(time.perf_counter() - w0)
            before.append(out.residual_before[0])
            after.append(out.residual_after[0])
            its.append(out.iterations)
        w = np.array(walls) * 1e3
        print(f"{name} ({robot.name}, n = {robot.n_phi}, T = {T:g} s): replan median {np.median(w):.1f} ms, "
              f"p95 {np.percentile(w, 95):.1f} ms, max {w.max():.1f} ms over {len(w)}; Gauss–Newton iterations "
              f"{min(its)}–{max(its)}; predicted miss {np.median(before):.1e} m → max {max(after):.1e} m")


if __name__ == "__main__":
    main()
