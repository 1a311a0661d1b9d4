"""Result objects shared by every method: they carry success, status and message, never hide failure."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Status strings used across rlocp.
STATUS_SUCCESS = "success"
STATUS_SINGULAR = "singular"       # a planner met a singularity (S below its threshold)
STATUS_SOLVER_FAILED = "solver-failed"  # the OCP's solver did not converge / infeasible
STATUS_MISSED = "missed"           # ran to T but missed the grapple tolerances
STATUS_COLLISION = "collision"     # captured within the tolerances, but a link penetrated the target

#: Statuses of a simulated plan that captured the target (``metrics["captured"]``): only
#: ``success`` is also collision-free.
CAPTURED_STATUSES = (STATUS_SUCCESS, STATUS_COLLISION)


@dataclass
class PlanResult:
    """A planned trajectory from any method (heuristic planner or OCP).

    Attributes
    ----------
    method : str
        Registry name of the method (``"task-level"``, ``"ocp"``...).
    success : bool
        True if the method ran to T without failure.
    status : str
        One of the ``STATUS_*`` strings.
    message : str
        Human-readable reason, one line.
    t : ndarray, shape (K,)
        Sample times in s, increasing, from 0 to T (or to the failure time).
    q : ndarray, shape (K, nq)
        Configurations (base on its manifold, then φ).
    v : ndarray, shape (K, nv)
        Generalized velocities (Pinocchio's root velocity in the base frame, then φ̇).
    task_velocities : ndarray, shape (K, m)
        EE task velocities (planar: vx, vy, ω per arm) in world axes.
    singularity_index : ndarray, shape (K,)
        S (14) of the problem's partition along the plan.
    failure_time : float or None
        Time of failure in s (for instance where S fell below its threshold), else None.
    tau_ff : ndarray, shape (K, n), optional
        Feedforward joint torques in N·m (the OCP's), else None.
    stats : dict
        Method-specific statistics (solver iterations, times...), JSON-serializable.
    """

    method: str
    success: bool
    status: str
    message: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    task_velocities: np.ndarray
    singularity_index: np.ndarray
    failure_time: float | None = None
    tau_ff: np.ndarray | None = None
    stats: dict = field(default_factory=dict)

    def arrays(self) -> dict[str, np.ndarray]:
        """The array fields, for ``np.savez`` (``plan.npz``)."""
        out = {k: getattr(self, k) for k in ("t", "q", "v", "task_velocities", "singularity_index")}
        if self.tau_ff is not None:
            out["tau_ff"] = self.tau_ff
        return out
