"""Closed-loop capture: a true plant that differs from the planning model, target estimates
re-issued during the approach, a replanner with honest timing, and a choice of tracking controller.

- :mod:`~rlocp.closedloop.settings`: :class:`ClosedLoopSettings`, :class:`PlantErrors`,
  :class:`EstimateErrors` (frozen, with ``validate()``);
- :mod:`~rlocp.closedloop.errors`: the seeded draws, the true robot, the estimates;
- :mod:`~rlocp.closedloop.controller`: PD (13) and computed torque;
- :mod:`~rlocp.closedloop.replan`: the reactionless terminal re-targeting;
- :mod:`~rlocp.closedloop.execute`: :func:`execute`, open and closed loop on one draw.

It uses the simulator, the models and the dynamics through their public functions; nothing in
rlocp imports it. docs/closed-loop.md describes it.
"""

from rlocp.closedloop.execute import Execution, execute
from rlocp.closedloop.settings import CONTROLLERS, ClosedLoopSettings, EstimateErrors, PlantErrors

__all__ = ["ClosedLoopSettings", "PlantErrors", "EstimateErrors", "CONTROLLERS", "execute", "Execution"]
