"""How rigid a PD-held closed chain becomes: the common rotation against I_c⁻¹ L under two hold gains.

Run from the repository root (the grasp state comes from a capture simulation cached by
``python -m rlocp.postcapture.run ... --out DIR``, in ``DIR/captures``)::

    PYTHONPATH=. python bench/bench_detumble_hold.py --captures DIR/captures [--case slow-no-wheels]

From the case's grasp state (after the impact) the joints are held at their grasp angles by PD
(:func:`rlocp.postcapture.simulator.hold_joints`) with each ``--gains`` pair, and the closed
chain is simulated for ``--duration`` s. Every ``--every`` s it prints the base's rotation against
``I_c(q)⁻¹ L`` (relative, L of the grasp) and the largest joint rate. A chain whose joints are
springs never turns exactly as one rigid body while it tumbles off its principal axes: the
centrifugal loads change in the body, so the joints keep a forced motion that the stiffer hold
makes smaller (docs/detumble.md, "Measured").
"""

from __future__ import annotations

import argparse
import os
import runpy
import time
from pathlib import Path

import numpy as np

from rlocp.postcapture.run import _Capture, rigid_rate_errors
from rlocp.postcapture.settings import PostCaptureSettings
from rlocp.postcapture.simulator import grasp_from_simulation, hold_joints, simulate_post_capture

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="slow-no-wheels")
    ap.add_argument("--captures", required=True, help="folder of the cached capture npz files")
    ap.add_argument("--problem-file", default=str(ROOT / "problems" / "tumbling_detumble.py"))
    ap.add_argument("--gains", default="49,16;490,160", help="kp,kd pairs (N·m/rad, N·m·s/rad), ';'-separated")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--every", type=float, default=20.0)
    args = ap.parse_args()
    case = {c.name: c for c in runpy.run_path(args.problem_file)["cases"]}[args.case]
    z = np.load(Path(args.captures) / f"{case.problem.name}-strategy-a.npz")
    state = grasp_from_simulation(case.problem, _Capture(True, "", z["t"], z["q"], z["v"]), case.payload, case.grasp)
    r = case.problem.robot
    print(f"case {args.case}, load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for pair in args.gains.split(";"):
        kp, kd = (float(x) for x in pair.split(","))
        t0 = time.perf_counter()
        res = simulate_post_capture(state, hold_joints(state.chain, state.q[r.nqb:r.nq], kp, kd),
                                    PostCaptureSettings(duration=args.duration, dt=args.every))
        err = rigid_rate_errors(state.chain, res, res.momentum[0])
        rate = np.abs(res.v[:, r.nb:r.nv]).max(axis=1)
        print(f"kp = {kp:g}, kd = {kd:g} ({time.perf_counter() - t0:.0f} s; {res.message})")
        print("  t (s)              " + " ".join(f"{t:8.0f}" for t in res.t))
        print("  vs I_c⁻¹ L (rel.)  " + " ".join(f"{e:8.1e}" for e in err))
        print("  max joint rate     " + " ".join(f"{x:8.1e}" for x in rate))
    print(f"load at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
