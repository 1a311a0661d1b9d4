"""Closed-loop execution of a plan: true plant, target estimates, replans with honest timing.

:func:`execute` runs one seeded draw twice, open loop (the t = 0 plan) and closed loop (replans
at every estimate), on the same true plant and the same estimates, and scores both with
:func:`rlocp.simulation.compute_metrics` against the *true* target. docs/closed-loop.md
describes the model and how to read the figures.

Timing. The estimate issued at ``t_k`` is answered by :func:`rlocp.closedloop.replan.retarget`,
timed on the wall clock. A replan that takes longer than ``replan_budget`` is discarded (a
deadline miss) and the old reference stays; one that fails keeps the old reference and is
recorded with its status. A new reference is applied from the first output or reference sample
at or after ``t_k`` + its measured compute time; it equals the old one until
``t_k + replan_budget``, where its correction starts.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from rlocp.closedloop.controller import computed_torque
from rlocp.closedloop.errors import draw_errors, predicted_grapple, true_robot
from rlocp.closedloop.replan import Reference, retarget
from rlocp.closedloop.settings import ClosedLoopSettings
from rlocp.errors import InputError
from rlocp.simulation import SimResult, SimulationSettings, compute_metrics
from rlocp.simulation.compiled import compiled_plant, multistep_method, reference_controls
from rlocp.simulation.outputs import sample_outputs

#: Spacing of the computed-torque nodes (held linearly between them), s.
CT_STEP = 0.1


@dataclass
class Execution:
    """One execution (open or closed loop) of one draw.

    Attributes
    ----------
    success : bool
        The capture succeeded (``metrics["success"]``: within the tolerances, no collision).
    status, message : str
        The metrics' status and message.
    sim : SimResult
        The simulated trajectory of the true plant (its ``phi_ref`` is the reference in force).
    metrics : dict
        :func:`rlocp.simulation.compute_metrics` against the true target.
    replans : list of dict
        Per estimate: ``t`` (s), ``status`` (``"replanned"``, ``"skipped"``, ``"failed"``,
        ``"missed"``), ``wall`` (s), ``applied_at`` (s or None), predicted terminal errors
        ``before`` and ``after`` (m, m/s), ``message``.
    stats : dict
        Counts (``replans``, ``skipped``, ``failed``, ``missed``) and ``wall_time`` (s).
    """

    success: bool
    status: str
    message: str
    sim: SimResult
    metrics: dict
    replans: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)


def _plan_reference(robot, plan) -> tuple[Reference, np.ndarray | None, np.ndarray, np.ndarray]:
    t = np.asarray(plan.t, dtype=float)
    q, v = np.asarray(plan.q, dtype=float), np.asarray(plan.v, dtype=float)
    ok = np.isfinite(t) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(v), axis=1)
    if not plan.success or not ok.all() or len(t) < 2:
        raise InputError(f"closed-loop execution needs a successful plan with finite samples ({plan.method}: {plan.status})")
    keep = np.r_[t[1:] > t[:-1], True]
    ff = None if plan.tau_ff is None else np.asarray(plan.tau_ff, dtype=float)[keep]
    return (Reference(t[keep], q[keep, robot.nqb:], v[keep, robot.nb:]), ff, q[0], v[0])


class _Runner:
    """The segment loop of one execution: integrate, measure, replan."""

    def __init__(self, problem, plan, settings: ClosedLoopSettings, sim_settings: SimulationSettings, seed: int):
        self.problem, self.settings, self.sim_settings = problem, settings, sim_settings
        robot = problem.robot
        self.robot = robot
        self.draw = draw_errors(robot, settings, seed)
        self.truth = true_robot(robot, self.draw)
        self.ref0, self.ff_plan, self.q0, self.v0 = _plan_reference(robot, plan)
        self.T = float(self.ref0.t[-1])
        st = sim_settings
        method = multistep_method(self.truth, self.q0, st.kd, st.dt)
        self.plant = compiled_plant(self.truth, st.kp, st.kd, st.rtol, st.atol, method=method,
                                    torque_limit=settings.plant_errors.torque_limit)
        n_out = int(np.floor(self.T / st.dt + 1e-9))
        self.t_out = np.unique(np.r_[st.dt * np.arange(n_out + 1), self.T])
        per = settings.estimate_period
        last = self.T - settings.replan_budget - settings.min_horizon
        self.t_est = per * np.arange(1, int(np.floor(last / per + 1e-9)) + 1)

    # --- one simulated piece -----------------------------------------------------------------
    def _controls(self, ref: Reference, grid: np.ndarray):
        interp = ref.interpolant()
        if self.settings.controller == "computed-torque":
            nodes = np.unique(np.r_[np.arange(grid[0], grid[-1], CT_STEP), grid[-1]])
            ff_t, ff, zoh = nodes, computed_torque(self.robot, interp, nodes), False
        elif self.ff_plan is not None:
            ff_t, ff, zoh = self.ref0.t, self.ff_plan, True
        else:
            ff_t, ff, zoh = None, None, True
        U = reference_controls(self.plant, interp, grid, ff_t, ff, zoh)
        restart = np.isin(grid[:-1], ff_t[1:-1]) if (ff is not None and zoh) else None
        return interp, U, restart, (ff_t, ff, zoh)

    def _piece(self, a: float, b: float, ref: Reference, out: dict) -> bool:
        tol = 1e-9
        inner = np.r_[self.t_out, ref.t]
        grid = np.unique(np.r_[a, inner[(inner > a + tol) & (inner < b - tol)], b])
        interp, U, restart, (ff_t, ff, zoh) = self._controls(ref, grid)
        ok, msg, Y, anchors, steps = self.plant.run(self.y, self.anchor, grid, U, restart)
        out["steps"] += steps
        sel = [i for i in range(len(Y)) if np.any(np.abs(self.t_out - grid[i]) < tol) and grid[i] > out["t_last"] + tol]
        if sel:
            Q = np.vstack([self.plant.configurations(Y[i:i + 1], anchors[i]) for i in sel])
            V = Y[sel, self.plant.ns + self.plant.n:]
            t = grid[sel]
            phi_d, dphi_d = interp.eval_many(t)
            st = self.sim_settings
            tau = st.kp * (phi_d - Q[:, self.robot.nqb:]) + st.kd * (dphi_d - V[:, self.robot.nb:])
            if ff is not None:
                if zoh:
                    k = np.clip(np.searchsorted(ff_t, t + 1e-9, side="right") - 1, 0, len(ff_t) - 1)
                    tau += ff[k]
                else:
                    tau += np.stack([np.interp(t, ff_t, ff[:, j]) for j in range(ff.shape[1])], axis=1)
            lim = self.settings.plant_errors.torque_limit
            if lim is not None:
                tau = np.clip(tau, -lim, lim)
            for key, val in (("t", t), ("q", Q), ("v", V), ("tau", tau), ("phi_ref", phi_d), ("dphi_ref", dphi_d)):
                out[key].append(val)
            out["t_last"] = float(t[-1])
        if not ok:
            out["message"] = msg
            return False
        self.y, self.anchor = Y[-1].copy(), anchors[-1]
        return True

    def _measure(self) -> np.ndarray:
        q = self.plant.configurations(self.y[None], self.anchor)[0]
        sigma = self.settings.plant_errors.encoder_noise
        if sigma:
            q[self.robot.nqb:] += sigma * self.draw.noise.uniform(-1, 1, self.robot.n_phi)
        return q

    def _replan(self, ref: Reference, t_k: float, q_meas: np.ndarray, t_s: float):
        p = self.problem
        goal = predicted_grapple(p.target, self.settings.estimate_errors, self.draw, t_k, self.T, self.robot.planar)
        w0 = time.perf_counter()
        out = retarget(self.robot, ref, t_s, self.T, q_meas, goal[0], goal[1], p.tolerances,
                       self.settings.iterations, self.settings.threshold)
        return out, time.perf_counter() - w0

    # --- the whole execution -----------------------------------------------------------------
    def run(self, closed: bool) -> Execution:
        wall0 = time.perf_counter()
        st = self.settings
        ref = self.ref0
        rec = []
        # the t = 0 plan: the given plan re-targeted to the first estimate (open and closed loop alike)
        out0, w = self._replan(ref, 0.0, self.q0, 0.0)
        rec.append(dict(t=0.0, status=out0.status, wall=w, applied_at=0.0 if out0.reference is not None else None,
                        before=out0.residual_before, after=out0.residual_after, message=out0.message))
        if out0.reference is not None:
            ref = out0.reference
        self.y, self.anchor = self.plant.to_state(self.q0, self.v0)
        out = dict(t=[], q=[], v=[], tau=[], phi_ref=[], dphi_ref=[], steps=0, t_last=-1.0, message="")
        t, ok = 0.0, True
        for t_k in list(self.t_est) + [self.T]:
            if not (ok := self._piece(t, t_k, ref, out)):
                break
            t = t_k
            if t_k >= self.T or not closed or not st.replan:
                continue
            res, w = self._replan(ref, t_k, self._measure(), t_k + st.replan_budget)
            status = "missed" if w > st.replan_budget else res.status
            entry = dict(t=float(t_k), status=status, wall=w, applied_at=None, before=res.residual_before,
                         after=res.residual_after, message=res.message)
            if status == "replanned":
                # from the first output or reference sample at or after t_k + the measured time
                grid = np.r_[self.t_out, ref.t]
                t_apply = float(grid[grid >= t_k + w - 1e-12].min())
                if not (ok := self._piece(t, t_apply, ref, out)):
                    break
                t, ref = t_apply, res.reference
                entry["applied_at"] = float(t_apply)
            rec.append(entry)
        return self._result(out, ok, rec, closed, time.perf_counter() - wall0)

    def _result(self, out: dict, ok: bool, rec: list, closed: bool, wall: float) -> Execution:
        stack = {k: np.concatenate(out[k]) if k == "t" else np.vstack(out[k]) for k in ("t", "q", "v", "tau", "phi_ref", "dphi_ref")}
        truth_problem = dataclasses.replace(self.problem, robot=self.truth)
        outputs = sample_outputs(truth_problem, stack["t"], stack["q"], stack["v"])
        label = "closed-loop" if closed else "open-loop"
        sim = SimResult(success=ok, status="success" if ok else "simulation-failed",
                        message=out["message"] or f"{label} execution of {self.T:g} s", t=stack["t"], q=stack["q"],
                        v=stack["v"], tau=stack["tau"], phi_ref=stack["phi_ref"], dphi_ref=stack["dphi_ref"],
                        stats=dict(integrator="cvodes", n_steps=out["steps"], wall_time=wall), **outputs)
        plan_like = _PlanLabel(label)
        metrics = compute_metrics(truth_problem, plan_like, sim, wall)
        counts = {s: sum(1 for r in rec[1:] if r["status"] == s) for s in ("replanned", "skipped", "failed", "missed")}
        stats = dict(counts, estimates=len(rec) - 1, wall_time=wall,
                     replan_walls=[r["wall"] for r in rec[1:] if r["status"] != "skipped"])
        return Execution(success=bool(metrics["success"]), status=metrics["status"], message=metrics["message"],
                         sim=sim, metrics=metrics, replans=rec, stats=stats)


@dataclass
class _PlanLabel:
    """What :func:`compute_metrics` reads of a plan, for an execution (the plan itself succeeded)."""

    method: str
    success: bool = True
    status: str = "success"
    message: str = ""
    failure_time: float | None = None
    singularity_index: np.ndarray | None = None


def execute(problem, plan, settings: ClosedLoopSettings | None = None, seed: int = 0,
            simulation: SimulationSettings | None = None) -> dict[str, Execution]:
    """Execute ``plan`` open loop and closed loop on one seeded draw of the errors.

    Parameters
    ----------
    problem : Problem
        The truth: its robot is the planning model (the true plant is drawn from it), its target
        the true target.
    plan : PlanResult
        A successful plan of ``problem`` (any method), the reference at t = 0.
    settings : ClosedLoopSettings, optional
    seed : int
        Seed of every draw of this run.
    simulation : SimulationSettings, optional
        Gains, tolerances and output step (default: the problem's, else the defaults).

    Returns
    -------
    dict
        ``{"open-loop": Execution, "closed-loop": Execution}`` (the same draws).

    Raises
    ------
    InputError
        For bad settings (one line) or a plan that failed.
    """
    settings = ClosedLoopSettings() if settings is None else settings
    if not isinstance(settings, ClosedLoopSettings):
        raise InputError(f"closed-loop settings must be ClosedLoopSettings, got {type(settings).__name__}")
    settings.validate(problem)
    sim_settings = simulation or problem.simulation or SimulationSettings()
    sim_settings.validate()
    out = {}
    for closed in (False, True):
        runner = _Runner(problem, plan, settings, sim_settings, seed)  # the same draws for both
        out["closed-loop" if closed else "open-loop"] = runner.run(closed)
    return out
