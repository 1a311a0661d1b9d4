"""Strategy C (IV-C) on problems/hybrid.py with the ways its joint stage can start: Table III
errors of the plan against max |ω_base| in the PD simulation.

    .venv/bin/python bench/hybrid_variants.py [--blend 5 10 20 40]

Prints one row per variant: the largest error of φ2..φ6 at 40 s (rad) and of the EE positions at
80 s (m) against Table III, and for each simulation (the PD law (13) alone, then PD plus the plan's
inverse-dynamics feedforward, both with the paper's gains) the simulated max |ω_base| (rad/s), when
it occurs, and whether the capture is within the tolerances. The figures are in
docs/paper-comparison.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.planners.hybrid import JointStage
from rlocp.problem import load_problem
from rlocp.registry import get_method
from rlocp.simulation import SimulationSettings, compute_metrics, simulate

ROOT = Path(__file__).resolve().parents[1]
#: Table III: φ2..φ6 at t = 40 s (rad) and the EE positions at t = 80 s (m).
TABLE_III_PHI_40 = np.array([-0.5331, -1.7383, -2.7462, 1.7248, 0.6594])
TABLE_III_EE_80 = np.array([[1.5761, 1.9794], [1.4942, -0.0035]])


def with_joint_stage(settings, **changes):
    """``settings`` with every JointStage changed by ``changes`` (start_at_rest, blend_window)."""
    stages = tuple(dataclasses.replace(st, **changes) if isinstance(st, JointStage) else st
                   for st in settings.stages)
    return dataclasses.replace(settings, stages=stages)


def table_iii_errors(problem, plan) -> tuple[float, float]:
    """Largest |φ2..φ6(40 s) − Table III| (rad) and |EE(80 s) − Table III| (m) of a plan."""
    nm = NumericModel(problem.robot)
    k40, k80 = (int(np.argmin(np.abs(plan.t - t))) for t in (40.0, 80.0))
    phi40 = plan.q[k40, problem.robot.nqb:]
    err_phi = float(np.abs(np.angle(np.exp(1j * (phi40[1:] - TABLE_III_PHI_40)))).max())
    P80, _ = nm.ee_poses(plan.q[k80])
    return err_phi, float(np.abs(P80[:, :2] - TABLE_III_EE_80).max())


#: The simulations compared: the PD law alone, and PD plus the plan's inverse-dynamics feedforward.
SIMULATIONS = {"PD": SimulationSettings(),
               "PD+ID": SimulationSettings(plan_feedforward="inverse-dynamics", feedforward="linear")}


def evaluate(problem, settings) -> dict:
    """Plan one variant, then simulate and score it under each of :data:`SIMULATIONS`."""
    t0 = time.perf_counter()
    plan = get_method("strategy-c")(settings).run(problem)
    err_phi, err_ee = table_iii_errors(problem, plan)
    out = {"phi40": err_phi, "ee80": err_ee}
    for name, sim_settings in SIMULATIONS.items():
        sim = simulate(problem, plan, sim_settings)
        m = compute_metrics(problem, plan, sim, wall_time=0.0)
        w = np.linalg.norm(sim.base_twist[:, list(problem.robot.base_angular)], axis=1)
        out[name] = (float(w.max()), float(sim.t[int(np.argmax(w))]), m["captured"])
    out["wall"] = time.perf_counter() - t0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blend", type=float, nargs="*", default=[5.0, 10.0, 20.0, 40.0],
                    help="blend windows to try, s")
    args = ap.parse_args(argv)
    problem = load_problem(ROOT / "problems" / "hybrid.py")
    base = problem.settings_for("strategy-c")
    variants = [("at rest (blend 0)", with_joint_stage(base, start_at_rest=True, blend_window=0.0)),
                ("continuous (start_at_rest=False)", with_joint_stage(base, start_at_rest=False, blend_window=0.0))]
    variants += [(f"blend window {w:g} s", with_joint_stage(base, start_at_rest=True, blend_window=w))
                 for w in args.blend]
    head = "".join(f" {'max|ω_b| ' + k:>15s} {'at t':>6s} {'capt.':>5s}" for k in SIMULATIONS)
    print(f"{'variant':34s} {'φ(40 s) err':>12s} {'EE(80 s) err':>13s}{head}")
    for name, s in variants:
        r = evaluate(problem, s)
        cols = "".join(f" {r[k][0]:15.1e} {r[k][1]:6.1f} {str(r[k][2]):>5s}" for k in SIMULATIONS)
        print(f"{name:34s} {r['phi40']:12.1e} {r['ee80']:13.1e}{cols}  ({r['wall']:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
