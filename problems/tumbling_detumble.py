"""The tumbling box of problems/tumbling.py captured, then detumbled by the arms (docs/detumble.md).

The capture is problems/tumbling.py's; the post-grasp phase needs the bus's mass (80 kg here,
with its principal moments 100 : 140 : 190 kg·m² from the target) and the detumble settings. Two
cases, each with and without reaction wheels: the 1.7 deg/s tumble of tumbling.py and a 2.3 deg/s
one (the same state at T, ω scaled by 4/3). The planar version of the same on the paper's model
(problems/spinning.py, a 1 m disc of 80 kg) closes the list. Run with
``python -m rlocp.postcapture.run problems/tumbling_detumble.py``.
"""

from dataclasses import replace

import numpy as np

from rlocp.postcapture import GraspSettings, Payload, WheelSettings
from rlocp.postcapture.detumble import DetumbleSettings
from rlocp.postcapture.run import DetumbleCase
from rlocp.problem import load_problem

_BASE = load_problem(__file__.replace("tumbling_detumble.py", "tumbling.py"))
_PLANAR = load_problem(__file__.replace("tumbling_detumble.py", "spinning.py"))
problem = replace(_BASE, name="tumbling_detumble")
_FAST = replace(problem, name="tumbling_detumble_fast",
                target=replace(problem.target, omega=tuple(4.0 / 3.0 * np.asarray(problem.target.omega))))

_PAYLOAD = Payload(mass=80.0)
_WHEELS = WheelSettings(capacity=10.0, max_torque=0.5)  # N·m·s per axis, ≥ 2|L| of either case
_PLAN = DetumbleSettings(horizon=40.0, N=4, substeps=2, tau_max=20.0, force_max=50.0, moment_max=50.0,
                         rate_weight=1.0)
# With wheels: 5 s (spatial) and 2 s (planar) control intervals (at 5 s the planar plan's terminal rest did
# not survive execution: the base kept 1e-4 rad/s), and the base attitude bounded at 0.45° at the nodes, so
# that its motion between the nodes stays within the target's 0.5°.
_WHEEL_PLAN = replace(_PLAN, N=8, substeps=1, base_excursion_deg=0.45, wheels=_WHEELS)

cases = (
    DetumbleCase("slow-no-wheels", problem, _PAYLOAD, GraspSettings(), _PLAN),
    # ends spinning about the combined body's major axis (28° from L at the grasp): a longer horizon, and
    # the joint rates bounded at the nodes (without the bound Ipopt's trial steps diverged: NaN, no convergence)
    DetumbleCase("slow-major-axis", problem, _PAYLOAD, GraspSettings(),
                 replace(_PLAN, horizon=60.0, N=6, substeps=2, final_spin="major-axis", rate_max=0.05,
                         max_iter=150)),
    # the same condition on slow-no-wheels's grid, from its plan's torques (run slow-no-wheels first)
    DetumbleCase("slow-major-axis-warm", problem, _PAYLOAD, GraspSettings(),
                 replace(_PLAN, final_spin="major-axis", rate_max=0.05, max_iter=150), guess=("slow-no-wheels", 1.0)),
    DetumbleCase("slow-wheels", problem, _PAYLOAD, GraspSettings(), _WHEEL_PLAN),
    DetumbleCase("fast-no-wheels", _FAST, _PAYLOAD, GraspSettings(), _PLAN),
    # the same from the 1.7 deg/s plan's torques times 4/3 (a continuation in the tumble rate): run slow-no-wheels first
    DetumbleCase("fast-no-wheels-warm", _FAST, _PAYLOAD, GraspSettings(), _PLAN, guess=("slow-no-wheels", 4.0 / 3.0)),
    DetumbleCase("fast-wheels", _FAST, _PAYLOAD, GraspSettings(), _WHEEL_PLAN),
    DetumbleCase("planar-no-wheels", _PLANAR, Payload(mass=80.0, inertia=(5.0, 5.0, 10.0)), GraspSettings(),
                 replace(_PLAN, horizon=20.0, N=4, substeps=1)),
    DetumbleCase("planar-wheels", _PLANAR, Payload(mass=80.0, inertia=(5.0, 5.0, 10.0)), GraspSettings(),
                 replace(_PLAN, horizon=20.0, N=10, substeps=1, base_excursion_deg=0.45,
                         wheels=WheelSettings(capacity=1.0, max_torque=0.1))),
)
