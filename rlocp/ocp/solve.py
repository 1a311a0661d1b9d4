"""Thin Ipopt wrapper: an NLP container, one solve, and the statistics of the result."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

import casadi as ca
import numpy as np

from rlocp.ocp.progress import reporter_for

#: Ipopt return statuses that count as success.
SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass
class Nlp:
    """A transcribed NLP ``min f(x) s.t. lbg ≤ g(x) ≤ ubg, lbx ≤ x ≤ ubx`` and its guess.

    Attributes
    ----------
    x, f, g : casadi.SX or casadi.MX
        Decision vector (scaled, dimensionless), objective (scaled) and constraints (scaled).
    lbx, ubx, x0 : ndarray, shape (nx,)
    lbg, ubg : ndarray, shape (ng,)
    decode : callable
        ``decode(x) -> dict`` of the plan's arrays from a decision vector.
    objective_scale : float
        The objective in physical units is ``f / objective_scale``.
    t_setup : float
        Wall time spent building the NLP, s.
    info : dict
        Sizes and other facts for the stats.
    """

    x: Any
    f: Any
    g: Any
    lbx: np.ndarray
    ubx: np.ndarray
    x0: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    decode: Callable[[np.ndarray], dict]
    objective_scale: float = 1.0
    t_setup: float = 0.0
    info: dict = field(default_factory=dict)


@dataclass
class SolveOutcome:
    """What one Ipopt solve returned.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        The last iterate.
    success : bool
        Ipopt's return status is one of :data:`SUCCESS_STATUSES`.
    return_status : str
    stats : dict
        JSON-serializable: ``return_status``, ``iterations``, ``t_solve`` (wall, s),
        ``t_proc_*``/``t_wall_*`` timings of the function evaluations, ``constraint_violation``
        (max violation of the scaled bounds and constraints at ``x``), ``objective`` (physical).
    """

    x: np.ndarray
    success: bool
    return_status: str
    stats: dict


class Constraints:
    """Accumulates scaled constraint blocks with their bounds."""

    def __init__(self):
        self.g, self.lb, self.ub, self.count, self.blocks = [], [], [], {}, []

    def add(self, name: str, expr, lb: float, ub: float, scale: float = 1.0):
        n = expr.numel()
        if n == 0:
            return
        self.g.append(expr / scale)
        self.lb.append(np.full(n, lb / scale if np.isfinite(lb) else lb))
        self.ub.append(np.full(n, ub / scale if np.isfinite(ub) else ub))
        self.count[name] = self.count.get(name, 0) + n
        self.blocks.append((name, n))

    def add_terminal(self, terminal_outputs, velocity_scale: float) -> None:
        """The terminal blocks from ``OcpFunctions.terminal()`` outputs: position and velocity
        errors ``= 0`` (the velocity rows divided by ``velocity_scale``), orientation ``≥ 0``."""
        perr, verr, ori = terminal_outputs
        self.add("terminal_position", perr, 0.0, 0.0)
        self.add("terminal_velocity", verr, 0.0, 0.0, velocity_scale)
        self.add("terminal_orientation", ori, 0.0, np.inf)

    def build(self):
        return ca.vertcat(*self.g), np.concatenate(self.lb), np.concatenate(self.ub)


def assemble(x, J, constraints: Constraints, lbx, ubx, x0, decode, t_start: float, **info) -> Nlp:
    """The :class:`Nlp` of decision vector ``x``, objective ``J`` (scaled by its value at ``x0``)
    and ``constraints``; ``t_start`` (``time.perf_counter()``) dates the setup time, and ``info``
    joins the constraint counts and the objective at the guess in ``Nlp.info``."""
    g, lbg, ubg = constraints.build()
    scale, J0 = objective_scale(x, J, x0)
    return Nlp(x=x, f=scale * J, g=g, lbx=lbx, ubx=ubx, x0=x0, lbg=lbg, ubg=ubg, decode=decode,
               objective_scale=scale, t_setup=time.perf_counter() - t_start,
               info={"constraints": constraints.count, "constraint_blocks": constraints.blocks,
                     "objective_at_guess": J0, **info})


def objective_scale(x, J, x0) -> tuple[float, float]:
    """``(scale, J0)``: the objective's value ``J0`` at the guess ``x0`` and ``1/J0`` (1 if J0 ≤ 0),
    by which the NLP's objective is multiplied."""
    J0 = float(ca.Function("J", [x], [J])(x0))
    return (1.0 / J0 if J0 > 0 else 1.0), J0


def bounds(pair, n: int):
    """``(lower, upper)`` with None as ±inf, as two arrays of shape (n,)."""
    lo, hi = pair
    return np.full(n, -np.inf if lo is None else lo), np.full(n, np.inf if hi is None else hi)


def normalize_rows(nlp: Nlp, floor: float = 1e-8) -> None:
    """Scale up every constraint row whose gradient at the guess has a norm below 1 to norm 1.

    Ipopt's gradient-based scaling only scales rows down; rows with tiny gradients (a base
    attitude change over one interval, say) otherwise stall its restoration phase.
    """
    J = ca.Function("jac_g", [nlp.x], [ca.jacobian(nlp.g, nlp.x)])(nlp.x0)
    J = ca.sparsify(J)
    norms = np.sqrt(np.asarray(ca.sum2(J * J)).ravel())
    scale = 1.0 / np.clip(norms, floor, 1.0)
    scale[norms == 0] = 1.0
    nlp.g = nlp.g * ca.DM(scale)
    nlp.lbg = nlp.lbg * scale
    nlp.ubg = nlp.ubg * scale
    nlp.info["rows_scaled_up"] = int(np.sum(scale > 1.0))


def violation(nlp: Nlp, x: np.ndarray, g: np.ndarray) -> float:
    """Max violation of the bounds and constraints at ``x`` (scaled units)."""
    vx = np.maximum(np.maximum(nlp.lbx - x, x - nlp.ubx), 0.0)
    vg = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
    return float(max(vx.max(initial=0.0), vg.max(initial=0.0)))


def solve_nlp(nlp: Nlp, ipopt_options: dict, expand: bool = True, label: str = "ocp") -> SolveOutcome:
    """Solve ``nlp`` with Ipopt (MUMPS) and collect the statistics.

    Parameters
    ----------
    nlp : Nlp
    ipopt_options : dict
        Passed to Ipopt as ``ipopt.<name>``.
    expand : bool
        Expand MX to SX before code evaluation (no effect on an SX NLP).
    label : str
        Name in the progress lines (:mod:`rlocp.ocp.progress`), written if a sink is set.
    """
    opts = {"print_time": False, "ipopt.sb": "yes", "error_on_fail": False}
    reporter = reporter_for(label, nlp)
    if reporter is not None:
        opts["iteration_callback"] = reporter
    if isinstance(nlp.x, ca.MX):
        opts["expand"] = expand
    opts.update({f"ipopt.{k}": v for k, v in ipopt_options.items()})
    t0 = time.perf_counter()
    solver = ca.nlpsol("ocp", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g}, opts)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    t_solve = time.perf_counter() - t0
    st = solver.stats()
    x = np.asarray(sol["x"]).ravel()
    g = np.asarray(sol["g"]).ravel()
    status = str(st.get("return_status", "unknown"))
    stats = {"return_status": status, "iterations": int(st.get("iter_count", -1)),
             "t_solve": t_solve, "t_solver_build": t_build,
             "constraint_violation": violation(nlp, x, g),
             "objective": float(sol["f"]) / nlp.objective_scale,
             "nx": int(nlp.x.numel()), "ng": int(nlp.g.numel())}
    for k, v in st.items():
        if k.startswith(("t_wall_", "t_proc_", "n_call_")) and isinstance(v, (int, float)):
            stats[k] = float(v) if k.startswith("t_") else int(v)
    it = stats["iterations"]
    stats["t_per_iteration"] = t_solve / it if it > 0 else None
    ok = status in SUCCESS_STATUSES and bool(st.get("success", False))
    return SolveOutcome(x=x, success=ok, return_status=status, stats=stats)
