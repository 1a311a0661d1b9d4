"""Capture, then detumble: run the cases of a problem file and print and write their figures.

``python -m rlocp.postcapture.run problems/tumbling_detumble.py [--cases a,b] [--out DIR]``

Per case: the capture is planned (``--capture-method``, default strategy A) and simulated by the
capture simulator; the post-grasp phase starts from the simulated state at T (the impact impulse
is reported); then (1) the joints are held by PD, the simplest detumble, and (2) the detumble OCP
is solved and executed by the closed-chain simulator. After each, the carrier arm is braked and
the rigid chain simulated for 20 s more (its common rotation against ``I_c⁻¹ L``). Each writes its figures to
``DIR/<case>/metrics.json`` and the plan's arrays to ``DIR/<case>/plan.npz`` (each written to a
temporary file and renamed, so never half-written).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from rlocp.errors import InputError, RlocpError
from rlocp.postcapture.detumble import DetumbleSettings, TrackDetumble, plan_detumble
from rlocp.postcapture.settings import GraspSettings, Payload, PostCaptureSettings
from rlocp.postcapture.simulator import brake_state, grasp_from_simulation, hold_joints, simulate_post_capture

#: Relative rate under which the target counts as detumbled, rad/s (the issue's target).
DETUMBLED = 1e-4


@dataclass(frozen=True)
class DetumbleCase:
    """One capture-then-detumble scenario of a problem file.

    Attributes
    ----------
    name : str
        Label (a folder name).
    problem : Problem
        The capture problem (spatial or planar).
    payload : Payload
        The target's mass (and inertia, if the target has none).
    grasp : GraspSettings
        The grasp constraints.
    detumble : DetumbleSettings
        The detumble OCP (its ``wheels`` also equip the simulation).
    guess : tuple of (str, float) or None
        ``(case, scale)``: the OCP's initial guess rolls out that case's planned controls (from
        ``DIR/<case>/plan.npz`` of the same ``--out``, same N) times ``scale``; None: no torque.
    """

    name: str
    problem: object
    payload: Payload
    grasp: GraspSettings
    detumble: DetumbleSettings
    guess: tuple | None = None

    def validate(self) -> None:
        """Check everything before anything runs (one-line InputError)."""
        self.problem.validate()
        self.payload.validate(self.problem.target)
        self.grasp.validate(self.problem.robot.planar)
        self.detumble.validate()
        if self.guess is not None and not (isinstance(self.guess, tuple) and len(self.guess) == 2
                                           and isinstance(self.guess[0], str)
                                           and isinstance(self.guess[1], (int, float))):
            raise InputError(f"case {self.name}: guess must be (case name, scale), got {self.guess!r}")
        if self.detumble.final_spin == "major-axis" and self.problem.robot.planar:
            raise InputError("detumble final_spin='major-axis' needs a spatial model: a planar chain always "
                             "turns about z")


def base_excursion_deg(robot, q: np.ndarray) -> np.ndarray:
    """Rotation of the base from its first sample, deg, shape (K,)."""
    if robot.planar:
        th = np.unwrap(np.arctan2(q[:, 3], q[:, 2]))
        return np.degrees(np.abs(th - th[0]))
    R0 = pin.Quaternion(q[0, 3:7]).normalized().matrix()
    return np.array([np.degrees(np.linalg.norm(pin.log3(R0.T @ pin.Quaternion(x[3:7]).normalized().matrix())))
                     for x in q])


def major_axis_angle_deg(chain, q: np.ndarray, omega: np.ndarray) -> float:
    """Angle between ``omega`` (world, rad/s) and the major axis of the chain's combined inertia
    frozen at ``q``, deg (0 to 90: an axis has no sign)."""
    _, axes = np.linalg.eigh(chain.combined_inertia(q))
    c = abs(float(axes[:, 2] @ omega)) / max(float(np.linalg.norm(omega)), 1e-300)
    return float(np.degrees(np.arccos(min(c, 1.0))))


def post_metrics(state, res) -> dict:
    """The figures of one post-grasp simulation (JSON-ready)."""
    chain, robot = state.chain, state.chain.robot
    rel = res.relative_rate
    above = np.flatnonzero(rel >= DETUMBLED)
    t_det = 0.0 if above.size == 0 else (float(res.t[above[-1] + 1]) if above[-1] + 1 < len(res.t) else None)
    h = res.momentum[-1].copy()
    if chain.nw:  # the robot and target's own momentum: the total minus the wheels'
        h[5 if robot.planar else slice(3, 6)] -= (res.h_w[-1, 0] if robot.planar else
                                                  pin.Quaternion(res.q[-1, 3:7]).normalized().matrix() @ res.h_w[-1])
    wc = chain.rigid_rate(res.q[-1], h)
    wb = res.omega_base[-1]
    rows = list(chain.rows)
    f_rows = [i for i, r in enumerate(rows) if r < 3]
    m_rows = [i for i, r in enumerate(rows) if r >= 3]
    return dict(success=res.success, message=res.message, duration=float(res.t[-1]),
                detumble_time=t_det, final_relative_rate=float(rel[-1]),
                peak_joint_torque=float(np.abs(res.tau).max()),
                peak_grasp_force=float(np.linalg.norm(res.wrench[:, :, f_rows], axis=2).max()),
                peak_grasp_moment=float(np.linalg.norm(res.wrench[:, :, m_rows], axis=2).max()) if m_rows else 0.0,
                base_excursion_deg=float(base_excursion_deg(robot, res.q[:, : robot.nq]).max()),
                peak_wheel_momentum=float(np.abs(res.h_w).max()) if chain.nw else 0.0,
                momentum_drift=res.momentum_drift(), grasp_drift=float(res.drift[:, :, 0].max()),
                final_base_rate=wb.tolist(), rigid_rate=wc.tolist(),
                rigid_rate_error=float(np.linalg.norm(wb - wc) / max(np.linalg.norm(wc), 1e-300)),
                major_axis_angle_deg=None if robot.planar else major_axis_angle_deg(chain, res.q[-1], wb),
                total_angular_momentum=res.momentum[0, 3:].tolist(), wall_time=res.stats.get("wall_time"))


def rigid_rate_errors(chain, res, h0) -> np.ndarray:
    """``|ω_b − I_c(q)⁻¹ L| / |I_c(q)⁻¹ L|`` at each sample of ``res`` (no wheels), with ``L`` the
    angular part of ``h0`` (N·m·s, world; the momentum at the grasp), shape (K,)."""
    out = np.zeros(len(res.t))
    for k in range(len(res.t)):
        wc = chain.rigid_rate(res.q[k], h0)
        out[k] = np.linalg.norm(res.omega_base[k] - wc) / max(float(np.linalg.norm(wc)), 1e-300)
    return out


def braked_metrics(state, res, duration: float = 20.0) -> dict:
    """Brake the carrier arm at the end of ``res`` and simulate the rigid chain for ``duration`` s:
    the brakes' impulse, and the common rotation against ``I_c⁻¹ L`` at every sample (L of the grasp)."""
    locked = brake_state(res, state.chain, state.chain.arms[0])
    rb = simulate_post_capture(locked, None, PostCaptureSettings(duration=duration, dt=duration / 10))
    nb, n = state.chain.robot.nb, state.chain.robot.n_phi
    out = dict(success=rb.success, message=rb.message, duration=duration,
               joint_rate_before=float(np.abs(res.v[-1, nb:nb + n]).max()),
               brake_impulse=float(np.abs(locked.brake_impulse).max()),
               peak_brake_torque=float(np.abs(rb.brake).max()),
               max_relative_rate=float(rb.relative_rate.max()),
               momentum_drift=float(np.abs(rb.momentum - res.momentum[0]).max()
                                    / max(float(np.linalg.norm(res.momentum[0])), 1e-300)),
               grasp_drift=float(rb.drift[:, :, 0].max()))
    if not state.chain.nw:
        out["rigid_rate_error_max"] = float(rigid_rate_errors(locked.chain, rb, res.momentum[0]).max())
    if not state.chain.planar:
        out["major_axis_angle_deg_max"] = max(major_axis_angle_deg(locked.chain, q, w)
                                              for q, w in zip(rb.q, rb.omega_base))
    return out


@dataclass
class _Capture:
    """The capture simulation's last sample (what the post-grasp phase needs), as a SimResult has it."""

    success: bool
    message: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray


def capture(p, capture_method: str, cache: Path | None, log=print) -> tuple[str, _Capture]:
    """Plan and simulate the capture (or read its last sample from ``cache``, an npz it wrote)."""
    if cache is not None and cache.is_file():
        z = np.load(cache)
        log(f"[{p.name}] capture read from {cache}")
        return str(z["status"]), _Capture(True, str(z["message"]), z["t"], z["q"], z["v"])
    from rlocp.registry import get_method  # noqa: PLC0415
    from rlocp.simulation import simulate  # noqa: PLC0415
    t0 = time.perf_counter()
    plan = get_method(capture_method)(p.settings_for(capture_method)).run(p)
    sim = simulate(p, plan)
    log(f"[{p.name}] capture by {capture_method}: {plan.status}; {sim.message} ({time.perf_counter() - t0:.0f} s)")
    last = _Capture(sim.success, sim.message, sim.t[-1:], sim.q[-1:], sim.v[-1:])
    if cache is not None and sim.success:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_name(f".{cache.stem}.tmp-{os.getpid()}.npz")
        np.savez(tmp, status=plan.status, message=sim.message, t=last.t, q=last.q, v=last.v)
        os.replace(tmp, cache)
    return plan.status, last


def run_case(case: DetumbleCase, capture_method: str = "strategy-a", duration: float = 60.0, log=print,
             cache: Path | None = None, plan_path: Path | None = None) -> dict:
    """Capture, grasp, hold-PD detumble and OCP detumble of one case; returns its figures (and
    writes the plan's arrays to ``plan_path``, an npz, if given)."""
    case.validate()
    p = case.problem
    status, sim = capture(p, capture_method, cache, log)
    wheels = case.detumble.wheels is not None
    state = grasp_from_simulation(p, sim, case.payload, case.grasp, wheels=wheels)
    out = dict(case=case.name, capture=dict(method=capture_method, status=status, sim=sim.message),
               impulse_force=float(np.abs(state.impulse[:, :3]).max()),
               impulse_moment=float(np.abs(state.impulse[:, 3:]).max()) if state.impulse.shape[1] > 3 else 0.0,
               relative_rate_at_grasp=float(np.linalg.norm(np.subtract(*state.chain.angular_velocities(
                   state.q, state.v)[::-1]))))
    sim_settings = PostCaptureSettings(duration=duration, dt=1.0)
    robot = p.robot
    hold = simulate_post_capture(state, hold_joints(state.chain, state.q[robot.nqb:robot.nq]), sim_settings)
    out["hold"] = post_metrics(state, hold)
    out["hold"]["braked"] = braked_metrics(state, hold)
    log(f"[{case.name}] hold-PD: {json.dumps({k: out['hold'][k] for k in ('detumble_time', 'peak_grasp_force')})}")
    controls = None
    if case.guess is not None:
        path = (plan_path.parent.parent if plan_path is not None else Path(".")) / case.guess[0] / "plan.npz"
        if not path.is_file():
            raise InputError(f"case {case.name}: its guess needs {path} (run case {case.guess[0]} first)")
        z = np.load(path)
        controls = float(case.guess[1]) * np.hstack([z["tau"], z["u_w"]])
        log(f"[{case.name}] guess: the controls of {path} times {case.guess[1]}")
    det = plan_detumble(state, case.detumble, log=log, guess_controls=controls)
    out["plan"] = dict(success=det.success, message=det.message, stats=det.stats,
                       peak_joint_torque=float(np.abs(det.tau).max()), peak_wheel_torque=float(
                           np.abs(det.u_w).max()) if wheels else 0.0)
    log(f"[{case.name}] detumble OCP: {det.message} ({det.stats['wall_time']:.0f} s)")
    if plan_path is not None:  # the plan's arrays, to re-simulate it without solving again
        plan_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = plan_path.with_name(f".{plan_path.stem}.tmp-{os.getpid()}.npz")
        np.savez(tmp, t=det.t, q=det.q, v=det.v, h_w=det.h_w, tau=det.tau, u_w=det.u_w, wrench=det.wrench,
                 success=det.success)
        os.replace(tmp, plan_path)
    ctl = TrackDetumble(det, robot)
    res = simulate_post_capture(state, ctl, sim_settings, breaks=det.t)
    out["ocp"] = post_metrics(state, res)
    out["ocp"]["braked"] = braked_metrics(state, res)
    return out


def _write_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=1, default=float))
    os.replace(tmp, path)


def main(argv=None) -> int:
    """The command line; returns the exit code (2 with one line for bad input)."""
    ap = argparse.ArgumentParser(prog="python -m rlocp.postcapture.run", description=__doc__.splitlines()[0])
    ap.add_argument("problem_file")
    ap.add_argument("--cases", default=None, help="comma-separated case names (default: all)")
    ap.add_argument("--out", default="results/detumble")
    ap.add_argument("--capture-method", default="strategy-a")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time after the grasp, s")
    args = ap.parse_args(argv)
    try:
        import runpy  # noqa: PLC0415
        cases = runpy.run_path(args.problem_file).get("cases")
        if not cases:
            raise RlocpError(f"{args.problem_file} defines no `cases` of DetumbleCase")
        if args.cases:
            want = args.cases.split(",")
            unknown = [w for w in want if w not in {c.name for c in cases}]
            if unknown:
                raise RlocpError(f"unknown case {unknown[0]!r}; the file has {', '.join(c.name for c in cases)}")
            cases = [c for c in cases if c.name in want]
        for case in cases:
            case.validate()
        for case in cases:
            cache = Path(args.out) / "captures" / f"{case.problem.name}-{args.capture_method}.npz"
            out = run_case(case, args.capture_method, args.duration, cache=cache,
                           plan_path=Path(args.out) / case.name / "plan.npz")
            _write_json(Path(args.out) / case.name / "metrics.json", out)
            print(json.dumps(out, default=float))
    except RlocpError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
