"""Paper-style figures of simulated captures, written as PNG files.

Every ``plot_*`` function takes a list of runs ``(label, problem, plan, sim)`` (one run or several
to compare) and an output path, draws from the *simulation* (the plan only for its planned S and
its failure time), writes the PNG and returns its path. :func:`write_figures` writes all of them
for one method. matplotlib is imported inside the functions, and only its object-oriented
``Figure`` is used (no pyplot state, no backend switching), so this works headless.

Figures of the paper that they reproduce: X–Y motion with arm snapshots (Figs 2, 8, 11, 12, 15,
19), end-effector velocities (Figs 4, 9, 13, 20), base angular velocity (Figs 3, 10, 14, 21),
singularity indices (Figs 6, 16, 17, 22), joint torques (Figs 7, 18) and momenta (Fig. 5).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

#: File names written by :func:`write_figures`, in order.
FIGURE_FILES = ("xy_motion.png", "ee_velocities.png", "base_angular_velocity.png", "singularity.png",
                "joint_torques.png", "momenta.png")

_DPI = 110


def _figure(nrows: int = 1, ncols: int = 1, width: float = 6.4, height: float = 4.0, **kw):
    from matplotlib.figure import Figure  # noqa: PLC0415
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)
    return path


def _colors(n: int) -> list:
    from matplotlib import colormaps  # noqa: PLC0415
    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _mark_failure(ax, plan) -> None:
    if getattr(plan, "failure_time", None) is not None:
        ax.axvline(plan.failure_time, color="0.4", ls=":", lw=1)


def _empty(sim) -> bool:
    return len(sim.t) == 0


def arm_points(problem, q: np.ndarray) -> list[np.ndarray]:
    """World positions of each arm's link frames at ``q``: a list of arrays, shape (n_points, 3), m."""
    from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
    nm = NumericModel(problem.robot)
    return [nm.frame_positions(q, arm.link_frames) for arm in problem.robot.arms]


def _base_square(problem, q: np.ndarray, size: float) -> np.ndarray:
    """Corners (closed) of a square base of side ``size`` in the base frame's x–y plane, (5, 2), m."""
    import pinocchio as pin  # noqa: PLC0415

    from rlocp.models.robot import BASE_FRAME  # noqa: PLC0415
    model = problem.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[model.getFrameId(BASE_FRAME)]
    h = size / 2
    corners = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0]], dtype=float)
    return (corners @ M.rotation.T + M.translation)[:, :2]


def plot_xy_motion(runs: Sequence[tuple], path, snapshots: int = 6, arms: Sequence[int] | None = None,
                   base_size: float = 1.0) -> Path:
    """Motion in the world X–Y plane, one panel per run (paper Figs 2, 8, 11, 12, 15, 19).

    Draws the end-effector paths (dotted), snapshots of the arms (darker with time, the last one
    solid), the base at the start and the end, the target disc and the grapple points at T (with
    their path over [0, T] for a spinning target) and the start points.

    Parameters
    ----------
    runs : sequence of (label, problem, plan, sim)
    path : str or Path
        PNG to write.
    snapshots : int
        Number of arm snapshots, evenly spaced in time.
    arms : sequence of int, optional
        Indices of the arms to draw snapshots of (Figs 11 and 15 show arm 1 only: ``(0,)``);
        default all.
    base_size : float
        Side of the square drawn for the base, m.
    """
    from matplotlib.patches import Circle  # noqa: PLC0415
    fig, axes = _figure(1, len(runs), width=5.2, height=5.2)
    for ax, (label, problem, plan, sim) in zip(axes[0], runs):
        robot, target = problem.robot, problem.target
        cols = _colors(robot.n_arms)
        T = float(problem.T)
        ax.add_patch(Circle(tuple(target.center[:2]), target.radius, fc="0.85", ec="0.3", lw=1, zorder=0,
                            label="target"))
        ts = np.linspace(0.0, T, 200)
        track = np.array([target.grapple_positions(t, T) for t in ts])
        goals = target.grapple_positions(T, T)
        for k in range(robot.n_arms):
            if np.ptp(track[:, k, 0]) + np.ptp(track[:, k, 1]) > 1e-9:
                ax.plot(track[:, k, 0], track[:, k, 1], color=cols[k], lw=0.6, ls="--", alpha=0.6)
            ax.plot(*goals[k, :2], marker="*", ms=12, color=cols[k], mec="k", ls="none", zorder=5,
                    label=f"grapple point {k + 1} at T")
        if not _empty(sim):
            show = range(robot.n_arms) if arms is None else arms
            idx = np.unique(np.linspace(0, len(sim.t) - 1, max(snapshots, 2)).round().astype(int))
            for j, i in enumerate(idx):
                pts = arm_points(problem, sim.q[i])
                shade = 0.25 + 0.75 * j / max(len(idx) - 1, 1)
                for k in show:
                    ax.plot(pts[k][:, 0], pts[k][:, 1], "-o", color=cols[k], alpha=shade, ms=2.5,
                            lw=2.0 if i == idx[-1] else 1.0)
            for i, ls in ((0, ":"), (-1, "-")):
                sq = _base_square(problem, sim.q[i], base_size)
                ax.plot(sq[:, 0], sq[:, 1], color="k", ls=ls, lw=1)
            for k in range(robot.n_arms):
                ax.plot(sim.ee_positions[:, k, 0], sim.ee_positions[:, k, 1], ":", color=cols[k], lw=1.5,
                        label=f"EE{k + 1} path")
                ax.plot(*sim.ee_positions[0, k, :2], "o", mfc="w", color=cols[k], ls="none")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
        ax.set_title(f"{label}: motion in the X–Y plane")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def plot_ee_velocities(runs: Sequence[tuple], path) -> Path:
    """End-effector task velocities against time, with the grapple points' velocities at T
    (paper Figs 4, 9, 13, 20): one row per arm, one column per component."""
    problem0 = runs[0][1]
    robot = problem0.robot
    names = robot.task_names
    d = robot.task_dim
    fig, axes = _figure(robot.n_arms, d, width=3.6, height=2.6, sharex=True)
    cols = _colors(len(runs))
    for c, (label, problem, plan, sim) in zip(cols, runs):
        T = float(problem.T)
        gv = problem.target.grapple_velocities(T, T)
        for k in range(robot.n_arms):
            for j in range(d):
                ax = axes[k, j]
                if not _empty(sim):
                    ax.plot(sim.t, sim.ee_velocities[:, k, j], color=c, lw=1.2, label=label)
                if j < gv.shape[1]:
                    ax.plot(T, gv[k, j], marker="*", ms=10, color=c, mec="k", ls="none")
                _mark_failure(ax, plan)
    for k in range(robot.n_arms):
        for j in range(d):
            unit = "m/s" if j < (2 if robot.planar else 3) else "rad/s"
            axes[k, j].set_title(f"{names[k * d + j]} ({unit})", fontsize=9)
            axes[k, j].grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("End-effector velocities (★: grapple point at T)")
    return _save(fig, path)


def plot_base_angular_velocity(runs: Sequence[tuple], path) -> Path:
    """|ω_base| against time on a log scale (paper Figs 3, 10, 14, 21)."""
    fig, axes = _figure(1, 1, width=7.0, height=3.6)
    ax = axes[0, 0]
    for c, (label, problem, plan, sim) in zip(_colors(len(runs)), runs):
        if _empty(sim):
            continue
        w = np.linalg.norm(sim.base_twist[:, list(problem.robot.base_angular)], axis=1)
        floor = max(float(np.nanmax(w)) * 1e-6, 1e-300)  # the exact zero at a start at rest would rule the axis
        ax.semilogy(sim.t, np.maximum(w, floor), color=c, lw=1.2, label=f"{label} (max {np.nanmax(w):.1e} rad/s)")
        _mark_failure(ax, plan)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$|\omega_{base}|$ (rad/s)")
    ax.set_title("Angular velocity of the base")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_singularity(runs: Sequence[tuple], path, s_bound: float | None = None,
                     gjm_bound: float | None = None) -> Path:
    """S (14) of H̃bh^d (log axis) and the GJM index of each arm against time (paper Figs 6, 16, 17, 22).

    The simulated indices are solid, the plan's S dashed; ``s_bound`` and ``gjm_bound`` are drawn
    as horizontal lines when given (the OCP's bounds when an OCP is among the runs).
    """
    robot = runs[0][1].robot
    fig, axes = _figure(1, 1 + robot.n_arms, width=4.2, height=3.4, sharex=True)
    cols = _colors(len(runs))
    for c, (label, problem, plan, sim) in zip(cols, runs):
        ax = axes[0, 0]
        if plan.singularity_index is not None and len(plan.t) == len(np.ravel(plan.singularity_index)):
            ax.plot(plan.t, np.abs(np.ravel(plan.singularity_index)), color=c, ls="--", lw=0.8, alpha=0.8)
        if not _empty(sim):
            ax.plot(sim.t, sim.singularity_index, color=c, lw=1.2, label=label)
            for k in range(robot.n_arms):
                axes[0, 1 + k].plot(sim.t, sim.gjm_index[:, k], color=c, lw=1.2, label=label)
        for ax in axes[0]:
            _mark_failure(ax, plan)
    if s_bound is not None:
        axes[0, 0].axhline(s_bound, color="r", lw=1, ls="-.", label=f"OCP bound {s_bound:g}")
    if gjm_bound is not None:
        for k in range(robot.n_arms):
            axes[0, 1 + k].axhline(gjm_bound, color="r", lw=1, ls="-.", label=f"OCP bound {gjm_bound:g}")
    axes[0, 0].set_title(r"$S(\tilde{H}_{bh}^{d})$ (solid: simulated, dashed: plan)", fontsize=9)
    for k in range(robot.n_arms):
        axes[0, 1 + k].set_title(rf"$S(J_{{g{k + 1}}})$, GJM of arm {k + 1}", fontsize=9)
    for ax in axes[0]:
        ax.set_xlabel("t (s)")
        ax.grid(True, lw=0.3)
    for ax in axes[0, 1:]:
        ax.set_ylim(bottom=0)
    # S spans decades (59 at the paper's start, 1e4 where a partition is nearly degenerate, 0 at
    # the singularity): a log axis shows the bound and the approach to zero alike
    axes[0, 0].set_yscale("log")
    axes[0, 0].set_ylim(bottom=1e-3)
    axes[0, 0].legend(fontsize=7)
    return _save(fig, path)


def plot_joint_torques(runs: Sequence[tuple], path) -> Path:
    """Applied joint torques against time, one panel per arm (paper Figs 7, 18)."""
    robot = runs[0][1].robot
    fig, axes = _figure(1, robot.n_arms, width=5.0, height=3.4, sharex=True)
    styles = ("-", "--", ":", "-.")
    for r, (label, problem, plan, sim) in enumerate(runs):
        if _empty(sim):
            continue
        for k, sl in enumerate(robot.arm_phi_slices):
            cols = _colors(sl.stop - sl.start)
            for j, c in zip(range(sl.start, sl.stop), cols):
                axes[0, k].plot(sim.t, sim.tau[:, j], color=c, ls=styles[r % len(styles)], lw=1.1,
                                label=f"τ{j + 1}" + (f" {label}" if len(runs) > 1 else ""))
            _mark_failure(axes[0, k], plan)
    for k in range(robot.n_arms):
        axes[0, k].set_title(f"Joint torques of arm {k + 1}", fontsize=9)
        axes[0, k].set_xlabel("t (s)")
        axes[0, k].set_ylabel("τ (N·m)")
        axes[0, k].grid(True, lw=0.3)
        axes[0, k].legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_momenta(runs: Sequence[tuple], path) -> Path:
    """Change of the linear and angular momentum from t = 0 against time (paper Fig. 5)."""
    fig, axes = _figure(1, 2, width=5.0, height=3.4, sharex=True)
    comps = ("x", "y", "z")
    for c, (label, problem, plan, sim) in zip(_colors(len(runs)), runs):
        if _empty(sim):
            continue
        dh = sim.momentum - sim.momentum[0]
        planar = problem.robot.planar
        lin = (0, 1) if planar else (0, 1, 2)
        ang = (5,) if planar else (3, 4, 5)
        styles = ("-", "--", ":")
        for s, i in zip(styles, lin):
            axes[0, 0].plot(sim.t, dh[:, i], color=c, ls=s, lw=1.1, label=f"Δp{comps[i]} {label}")
        for s, i in zip(styles, ang):
            axes[0, 1].plot(sim.t, dh[:, i], color=c, ls=s, lw=1.1, label=f"ΔL{comps[i - 3]} {label}")
    axes[0, 0].set_title("Linear momentum change (N·s)", fontsize=9)
    axes[0, 1].set_title("Angular momentum change about the CoM (N·m·s)", fontsize=9)
    for ax in axes[0]:
        ax.set_xlabel("t (s)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    return _save(fig, path)


def write_figures(out_dir, problem, plan, sim, label: str | None = None) -> list[Path]:
    """Write every figure of one method's run into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Folder (created if needed).
    problem : Problem
    plan : PlanResult
    sim : SimResult
    label : str, optional
        Legend label; default ``plan.method``.

    The planners' singularity thresholds are on a normalized index, not on S; for an OCP plan
    the OCP's bounds on S and the GJM indices are drawn.

    Returns
    -------
    list of Path
        The PNG files, named as in :data:`FIGURE_FILES`.
    """
    out = Path(out_dir)
    runs = [(label or plan.method, problem, plan, sim)]
    return [plot_xy_motion(runs, out / FIGURE_FILES[0]), *_time_series_figures(out, runs)]


def _ocp_bounds(runs) -> dict:
    """The singularity bounds (S and the smallest GJM bound) that an OCP among ``runs`` imposed,
    from its solver statistics, for the S figure."""
    for label, problem, plan, sim in runs:
        stats = plan.stats or {}
        if "singularity_threshold" in stats:
            g = stats.get("gjm_thresholds")
            return {"s_bound": stats["singularity_threshold"],
                    "gjm_bound": min(g) if g else None}
    return {}


def _time_series_figures(out: Path, runs) -> list[Path]:
    plots = (plot_ee_velocities, plot_base_angular_velocity, plot_singularity, plot_joint_torques, plot_momenta)
    return [plot(runs, out / name, **(_ocp_bounds(runs) if plot is plot_singularity else {}))
            for plot, name in zip(plots, FIGURE_FILES[1:])]


def write_comparison_figures(out_dir, runs: Sequence[tuple]) -> list[Path]:
    """Overlay every method in the figures where that reads well (all but the X–Y motion).

    Parameters
    ----------
    out_dir : str or Path
        Folder (created if needed).
    runs : sequence of (label, problem, plan, sim)

    Returns
    -------
    list of Path
        The PNG files, named as in :data:`FIGURE_FILES` (without the X–Y motion).
    """
    out = Path(out_dir)
    runs = [r for r in runs if not _empty(r[3])]
    return _time_series_figures(out, runs) if runs else []
