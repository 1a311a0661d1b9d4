"""The heuristic planners' contract and base class.

Contract (every planner in :mod:`rlocp.planners`)
-------------------------------------------------
A planner is a :class:`rlocp.method.Method` (the contract of every method): registered under its
name in :mod:`rlocp.registry`, built as ``Planner(settings)`` and called as
``Planner(settings).run(problem, initial_plan=None) -> PlanResult``. ``settings`` is the
planner's frozen settings dataclass (``Planner.settings_class``); ``None`` means "the problem's
settings for this method if it configures them, else the defaults"
(:meth:`rlocp.method.Method.resolve_settings`). ``initial_plan`` is ignored: a heuristic plan
starts at rest from the start pose and follows its law.

A subclass implements :meth:`Planner.segments`. A plan is a chain of *segments*
(:mod:`rlocp.planners.segment`: one for ``task-level`` and ``strategy-a``, one per leg for
``strategy-b``, one per stage for ``strategy-c``), each a resolved-rate law for φ̇ with the base
from zero momentum. :mod:`rlocp.planners.lie_integrator` integrates the chain on the
configuration manifold and stops, with ``status="singular"`` and the failure time, where a
segment turns singular. No exception is raised for a singular plan: only bad input raises
:class:`rlocp.errors.InputError`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from rlocp.dynamics.numeric import NumericModel
from rlocp.method import Method, validate_once
from rlocp.planners.lie_integrator import integrate_plan
from rlocp.planners.segment import SegmentSpec
from rlocp.results import PlanResult

#: Default integrator step, s (the paper's plans reach their targets to ~1e-12 m with it).
DEFAULT_STEP = 0.1
#: Default sampling interval of the returned plan, s.
DEFAULT_SAMPLE_DT = 0.1


def grapple_errors(problem) -> Callable[[NumericModel, np.ndarray, np.ndarray], dict]:
    """Terminal statistics of a plan against the moving grapple points at T.

    Returns a callable giving ``planned_position_error`` (m) and ``planned_velocity_error`` (m/s),
    max over arms, and the per-arm values; from the integrated configuration and the planned ẋ_h.
    """
    def stats(nm: NumericModel, q: np.ndarray, xh: np.ndarray) -> dict:
        dim, k = problem.target.dim, problem.robot.task_dim
        P, _ = nm.ee_poses(q)
        goal_p = problem.target.grapple_positions(problem.T)
        goal_v = problem.target.grapple_velocities(problem.T)
        ep = np.linalg.norm(P[:, :dim] - goal_p, axis=1)
        vel = np.array([xh[a * k: a * k + dim] for a in range(problem.robot.n_arms)])
        ev = np.linalg.norm(vel - goal_v, axis=1)
        return {"planned_position_error": float(ep.max()), "planned_velocity_error": float(ev.max()),
                "planned_position_errors": ep.tolist(), "planned_velocity_errors": ev.tolist()}
    return stats



class Planner(Method):
    """Base of the heuristic planners; see the module contract.

    Parameters
    ----------
    settings : settings dataclass or None
        An instance of ``settings_class``. None: the problem's own settings for this method, else
        the dataclass defaults, which the planner completes from the problem while it plans
        (partition, grapple points at T, T).
    """

    kind = "heuristic"

    def run(self, problem, initial_plan: PlanResult | None = None) -> PlanResult:
        """Plan on ``problem``; validates the settings first (bad input raises InputError).

        Parameters
        ----------
        problem : Problem
        initial_plan : PlanResult, optional
            Ignored (module contract).

        Returns
        -------
        PlanResult
            Sampled plan; ``status="singular"`` with ``failure_time`` when it turned singular.
        """
        s = self.resolve_settings(problem)
        validate_once(s, problem)
        return integrate_plan(problem, self.name, self.segments(problem, s), s.step, s.sample_dt,
                              s.singularity_threshold, targets=grapple_errors(problem),
                              end_tolerance=0.1 * problem.tolerances.position)

    def segments(self, problem, settings) -> list[SegmentSpec]:
        """The plan's segments for validated ``settings``."""
        raise NotImplementedError
