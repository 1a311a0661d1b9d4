"""Benchmark of the forward simulator: one 120 s PD simulation of the paper's planar model.

Run from the repository root::

    PYTHONPATH=. python bench/bench_simulation.py [--repeat 5] [--plan task-level|joint]

It plans the III-B stationary capture (``problems/stationary.py``) with the ``task-level``
planner (``--plan joint``: a reactionless joint motion built here, which needs no planner),
simulates the plan with the default :class:`rlocp.simulation.SimulationSettings` and prints the
real-time ratio (simulated seconds per wall-clock second) of ``simulate()`` as a whole, that is
integration plus every output quantity. The issue's target is ≥ 500×. It prints the best and
the median of ``--repeat`` runs, since the machine's other load only ever slows a run down.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from rlocp.problem import load_problem
from rlocp.simulation import SimulationSettings, compute_metrics, simulate
from rlocp.simulation.joint_plans import null_space_joint_plan

ROOT = Path(__file__).resolve().parents[1]


def reactionless_joint_plan(problem, T: float, K: int = 1201, seed: int = 1):
    """A reactionless motion of about 0.3 rad from rest to rest (:func:`null_space_joint_plan`)."""
    return null_space_joint_plan(problem, T, K, seed=seed, method="reactionless-joint")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="number of timed simulations")
    parser.add_argument("--plan", choices=("task-level", "joint"), default="task-level")
    args = parser.parse_args()

    problem = load_problem(ROOT / "problems" / "stationary.py")
    if args.plan == "task-level":
        from rlocp.registry import get_method  # noqa: PLC0415
        plan = get_method("task-level")(None).run(problem)  # None: the problem's settings
    else:
        plan = reactionless_joint_plan(problem, problem.T)
    settings = SimulationSettings()
    simulate(problem, plan, settings)  # warm-up
    walls, sim = [], None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sim = simulate(problem, plan, settings)
        walls.append(time.perf_counter() - t0)
    T = float(sim.t[-1])
    m = compute_metrics(problem, plan, sim, wall_time=0.0)
    print(f"plan: {plan.method} ({plan.status}), {len(plan.t)} samples over {plan.t[-1]:g} s")
    print(f"simulator: {settings.integrator}, rtol {settings.rtol:g}, atol {settings.atol:g}, output dt "
          f"{settings.dt:g} s; {sim.stats['n_steps']} steps, {sim.stats['n_rejected']} rejected, "
          f"{sim.stats['n_rhs']} ABA calls, {len(sim.t)} output samples")
    print(f"wall time per simulation: best {min(walls):.3f} s, median {statistics.median(walls):.3f} s "
          f"(integration {sim.stats['integration_wall_time']:.3f} s of the last)")
    print(f"real-time ratio: best {T / min(walls):.0f}x, median {T / statistics.median(walls):.0f}x "
          f"(target >= 500x)")
    print(f"max |w_base| {m['max_base_angular_velocity']:.2e} rad/s, momentum change linear "
          f"{m['max_linear_momentum_change']:.1e} N s, angular {m['max_angular_momentum_change']:.1e} N m s")


if __name__ == "__main__":
    main()
