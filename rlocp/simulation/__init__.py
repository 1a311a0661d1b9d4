"""Forward simulation of plans and their scoring.

- :func:`simulate` integrates the full free-floating dynamics (numeric Pinocchio ABA, zero
  gravity, no base wrench) with the joints driven by the paper's PD law (13); it returns a
  :class:`SimResult`.
- :func:`compute_metrics` scores a plan and its simulation against the moving grapple points; every
  method is scored by this one function (docs/metrics.md lists the keys).
- the link–target distances are :mod:`rlocp.dynamics.clearance`'s (shared with the OCP);
  :mod:`~rlocp.simulation.reference` the PD law's joint reference; :mod:`~rlocp.simulation.outputs`
  the sampled outputs; :mod:`~rlocp.simulation.joint_plans` plans made from joint samples alone.
"""

from rlocp.simulation.metrics import METRIC_KEYS, compute_metrics
from rlocp.simulation.simulator import STATUS_SIM_FAILED, SimResult, SimulationSettings, simulate
from rlocp.simulation.joint_plans import null_space_joint_plan, plan_from_joint_trajectory
from rlocp.simulation.reference import JointReference

__all__ = ["SimulationSettings", "SimResult", "simulate", "compute_metrics", "METRIC_KEYS", "STATUS_SIM_FAILED",
           "JointReference", "plan_from_joint_trajectory", "null_space_joint_plan"]
