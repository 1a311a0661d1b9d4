"""Benchmark of the forward simulator: the Python reference (dopri5) and the compiled plant (cvodes) side by side.

Run from the repository root::

    PYTHONPATH=. python bench/bench_simulation.py [--repeat 5] [--plan task-level|joint]
    PYTHONPATH=. python bench/bench_simulation.py --problem ur5_pair --repeat 3

It plans the III-B stationary capture (``problems/stationary.py``) with the ``task-level``
planner (``--plan joint``: a reactionless joint motion built here, which needs no planner; the
only plan for ``--problem ur5_pair``, the 60 s dual-UR5 capture), simulates the plan with the
default :class:`rlocp.simulation.SimulationSettings` and each ``--integrators`` entry, and
prints the real-time ratio (simulated seconds per wall-clock second) of ``simulate()`` as a
whole, that is integration plus every output quantity (targets: ≥ 500× planar, ≥ 100× dual UR5),
and each integrator's differences from the first one's trajectory. It prints the best and the
median of ``--repeat`` runs, since the machine's other load only ever slows a run down; the
compiled plant's one-off build (bridge ABA and integrators, per process) is the warm-up's.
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
    parser.add_argument("--problem", choices=("stationary", "ur5_pair"), default="stationary")
    parser.add_argument("--integrators", default="dopri5,cvodes", help="comma-separated, the first is the reference")
    args = parser.parse_args()

    problem = load_problem(ROOT / "problems" / f"{args.problem}.py")
    if args.plan == "task-level" and args.problem == "stationary":
        from rlocp.registry import get_method  # noqa: PLC0415
        plan = get_method("task-level")(None).run(problem)  # None: the problem's settings
    else:
        plan = reactionless_joint_plan(problem, problem.T, K=int(round(problem.T / 0.1)) + 1)
    print(f"plan: {plan.method} ({plan.status}), {len(plan.t)} samples over {plan.t[-1]:g} s")
    first = None
    for name in args.integrators.split(","):
        settings = SimulationSettings(integrator=name)
        t0 = time.perf_counter()
        simulate(problem, plan, settings)  # warm-up (the compiled plant's build)
        warm = time.perf_counter() - t0
        walls, sim = [], None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            sim = simulate(problem, plan, settings)
            walls.append(time.perf_counter() - t0)
        T = float(sim.t[-1])
        m = compute_metrics(problem, plan, sim, wall_time=0.0)
        print(f"[{sim.stats['integrator']}] rtol {settings.rtol:g}, atol {settings.atol:g}, output dt {settings.dt:g} s; "
              f"{sim.stats['n_steps']} steps, {sim.stats['n_rejected']} rejected, {sim.stats['n_rhs']} Python "
              f"right-hand sides, {len(sim.t)} output samples; first call {warm:.2f} s")
        print(f"  wall time per simulation: best {min(walls):.3f} s, median {statistics.median(walls):.3f} s "
              f"(integration {sim.stats['integration_wall_time']:.3f} s of the last)")
        print(f"  real-time ratio: best {T / min(walls):.0f}x, median {T / statistics.median(walls):.0f}x")
        print(f"  max |w_base| {m['max_base_angular_velocity']:.3e} rad/s, momentum change linear "
              f"{m['max_linear_momentum_change']:.1e} N s, angular {m['max_angular_momentum_change']:.1e} N m s")
        if first is None:
            first = sim
        else:
            ang = slice(2, 3) if problem.robot.planar else slice(3, 6)
            print(f"  vs {first.stats['integrator']}: max |dq| {abs(sim.q - first.q).max():.1e}, |dv| "
                  f"{abs(sim.v - first.v).max():.1e}, |d w_base| "
                  f"{abs(sim.base_twist[:, ang] - first.base_twist[:, ang]).max():.1e} rad/s")


if __name__ == "__main__":
    main()
