"""Paper-style figures of simulated captures, written as PNG files.

Every ``plot_*`` function takes a list of runs ``(label, problem, plan, sim)`` (one run or several
to compare) and an output path, draws from the *simulation* (the plan only for its planned S and
its failure time), writes the PNG and returns its path. :func:`write_figures` writes all of them
for one method. matplotlib is imported inside the functions, and only its object-oriented
``Figure`` is used (no pyplot state, no backend switching), so this works headless.

Figures of the paper that they reproduce: X–Y motion with arm snapshots (Figs 2, 8, 11, 12, 15,
19; a 3-D view for a spatial robot), end-effector velocities (Figs 4, 9, 13, 20), base angular
velocity (Figs 3, 10, 14, 21), singularity indices (Figs 6, 16, 17, 22), joint torques (Figs 7,
18) and momenta (Fig. 5).

Sizes: every panel is :data:`PANEL` inches at :data:`DPI`, so a figure of ``c`` panels across is
``c × 4 × 110`` px wide. The report (:mod:`rlocp.report.html`) lays figures out in rows by their
aspect at a content width of about 1300 px, which shows their text at 0.8–1.3 × its drawn size
(the 8–10 pt fonts here as 12–20 px).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from rlocp.report.geometry import arm_points, base_outline, equal_limits, scene_bounds, target_outline
from rlocp.report.styles import (_JOINT_STYLES, _LINESTYLES, _clip, _colors, _failed, clip_limits,  # noqa: F401
                                 run_styles)

#: File names written by :func:`write_figures`, in order.
FIGURE_FILES = ("xy_motion.png", "ee_velocities.png", "base_angular_velocity.png", "singularity.png",
                "joint_torques.png", "momenta.png")
#: Written beside the comparison figures when the target's angular velocity varies over [0, T].
TARGET_FIGURE = "target_angular_velocity.png"
#: Resolution of the PNG files, dots per inch.
DPI = 110
#: Width and height of one panel, inches.
PANEL = (4.0, 3.0)
#: Number of windows of the |ω_base| envelope over [0, T].
ENVELOPE_WINDOWS = 150



def _figure(nrows: int = 1, ncols: int = 1, width: float = PANEL[0], height: float = PANEL[1], **kw):
    from matplotlib.figure import Figure  # noqa: PLC0415
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _mark_failure(ax, plan) -> None:
    if getattr(plan, "failure_time", None) is not None:
        ax.axvline(plan.failure_time, color="0.4", ls=":", lw=1)


def _empty(sim) -> bool:
    return len(sim.t) == 0


def _snapshot_indices(sim, snapshots: int) -> np.ndarray:
    return np.unique(np.linspace(0, len(sim.t) - 1, max(snapshots, 2)).round().astype(int))


def plot_xy_motion(runs: Sequence[tuple], path, snapshots: int = 6, arms: Sequence[int] | None = None,
                   base_size: float = 1.0) -> Path:
    """Motion in the world X–Y plane (planar robots) or in a 3-D view (spatial robots), one panel
    per run (paper Figs 2, 8, 11, 12, 15, 19).

    Draws the end-effector paths (dotted), snapshots of the arms (darker with time, the last one
    thicker), the base at the start and the end, the target's outline at T, light (its shape posed
    by ``target.pose``; at t = 0 too, fainter, when its centre moves or the robot is planar), the
    grapple points at T with their path over [0, T], and the start points. The axes hold the robot
    and the target over the whole motion, at one scale on every axis; a 3-D view is a larger panel
    with four ticks an axis and the legend below it.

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
    spatial = not runs[0][1].robot.planar
    fig, axes = _figure(1, len(runs), width=7.0 if spatial else 5.0, height=6.0 if spatial else 5.0,
                        subplot_kw={"projection": "3d"} if spatial else {})
    dims = (0, 1, 2) if spatial else (0, 1)
    for ax, (label, problem, plan, sim) in zip(axes[0], runs):
        robot, target = problem.robot, problem.target
        cols = _colors(robot.n_arms)
        T = float(problem.T)

        def line(pts, *args, **kw):
            pts = np.asarray(pts)
            return ax.plot(*(pts[:, d] for d in dims), *args, **kw)

        ts = np.linspace(0.0, T, 200)
        moves = np.linalg.norm(np.subtract(target.pose(0.0)[0], target.pose(T)[0])) > 1e-6
        for t, alpha in ((0.0, 0.2), (T, 0.6))[0 if moves or not spatial else 1:]:
            for j, poly in enumerate(target_outline(target, t)):  # light: the arms end on it
                line(poly, color="0.45", lw=0.8 if alpha > 0.5 else 0.6, alpha=alpha, zorder=0,
                     label="target at T" if (t == T and j == 0) else None)
        if not spatial:
            from matplotlib.patches import Circle  # noqa: PLC0415
            center, _ = target.pose(T)
            ax.add_patch(Circle(tuple(center[:2]), target.shape.bounding_radius, fc="0.9", ec="none", zorder=-1))
        track = np.array([target.grapple_positions(t) for t in ts])
        goals = target.grapple_positions(T)
        for k in range(robot.n_arms):
            if np.ptp(track[:, k], axis=0).sum() > 1e-9:
                line(track[:, k], color=cols[k], lw=0.6, ls="--", alpha=0.6)
            line(goals[k][None], marker="*", ms=12, color=cols[k], mec="k", ls="none", zorder=5,
                 label=f"grapple point {k + 1} at T")
        qs = []
        if not _empty(sim):
            show = range(robot.n_arms) if arms is None else arms
            idx = _snapshot_indices(sim, snapshots)
            qs = [sim.q[i] for i in idx]
            for j, i in enumerate(idx):
                pts = arm_points(problem, sim.q[i])
                shade = (0.15 if spatial else 0.25) + (0.85 if spatial else 0.75) * j / max(len(idx) - 1, 1)
                for k in show:
                    line(pts[k], "-o", color=cols[k], alpha=shade, ms=2.0 if spatial else 2.5,
                         lw=2.0 if i == idx[-1] else (0.8 if spatial else 1.0))
            for i, ls in ((0, ":"), (-1, "-")):
                line(base_outline(problem, sim.q[i], base_size), color="k", ls=ls, lw=1)
            for k in range(robot.n_arms):
                line(sim.ee_positions[:, k], ":", color=cols[k], lw=1.5, label=f"EE{k + 1} path")
                line(sim.ee_positions[:1, k], "o", mfc="w", color=cols[k], ls="none")
        lo, hi = scene_bounds(problem, qs, (0.0, T), base_size)
        if not _empty(sim):
            ee = sim.ee_positions.reshape(-1, sim.ee_positions.shape[-1])
            lo[: ee.shape[1]] = np.minimum(lo[: ee.shape[1]], ee.min(axis=0))
            hi[: ee.shape[1]] = np.maximum(hi[: ee.shape[1]], ee.max(axis=0))
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
        if spatial:  # each axis its own range, at one scale (the box's sides in proportion)
            from matplotlib.ticker import MaxNLocator  # noqa: PLC0415
            ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]), zlabel="Z (m)")
            ax.set_box_aspect(tuple(hi - lo), zoom=1.0)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.set_major_locator(MaxNLocator(nbins=4))
            ax.tick_params(labelsize=8, pad=1)
            ax.set_title(f"{label}: motion (3-D view)")
            if ax is axes[0, 0]:  # one legend below the panels: the same entries in each
                fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8,
                           frameon=False)
            continue
        limits = equal_limits(lo, hi, dims)
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_aspect("equal")
        ax.set_title(f"{label}: motion in the X–Y plane")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def plot_ee_velocities(runs: Sequence[tuple], path) -> Path:
    """End-effector task velocities against time, with the grapple points' velocities at T
    (paper Figs 4, 9, 13, 20): three panels across, the rows per arm (a spatial arm's linear
    components on one row, its angular ones on the next)."""
    robot = runs[0][1].robot
    names = robot.task_names
    d = robot.task_dim
    ncols = min(d, 3)
    rows_per_arm = -(-d // ncols)
    fig, axes = _figure(robot.n_arms * rows_per_arm, ncols, height=2.6, sharex=True)
    n_lin = 2 if robot.planar else 3

    def panel(k, j):
        return axes[k * rows_per_arm + j // ncols, j % ncols]

    drawn = {}
    for style, (label, problem, plan, sim) in zip(run_styles(len(runs)), runs):
        T = float(problem.T)
        gv = problem.target.grapple_velocities(T)
        for k in range(robot.n_arms):
            for j in range(d):
                ax = panel(k, j)
                if not _empty(sim):
                    ax.plot(sim.t, sim.ee_velocities[:, k, j], lw=1.2, label=label, **style)
                    drawn.setdefault((k, j), []).append((label, style, _failed(plan, sim), sim.ee_velocities[:, k, j]))
                if j < gv.shape[1]:
                    ax.plot(T, gv[k, j], marker="*", ms=10, color=style["color"], mec="k", ls="none")
                _mark_failure(ax, plan)
    for (k, j), series in drawn.items():
        _clip(panel(k, j), [v for _, _, f, v in series if not f], [(lb, st, v) for lb, st, f, v in series if f])
    for k in range(robot.n_arms):
        for j in range(d):
            unit = "m/s" if j < n_lin else "rad/s"
            panel(k, j).set_title(f"{names[k * d + j]} ({unit})", fontsize=10)
            panel(k, j).grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("End-effector velocities (★: grapple point at T)")
    return _save(fig, path)


def rate_envelope(t: np.ndarray, w: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Upper envelope of a sampled rate: its largest value over each window of ``width`` seconds.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times, s (increasing).
    w : ndarray, shape (K,)
        Non-negative values at ``t`` (|ω_base|, rad/s).
    width : float
        Window width, s; the windows start at ``t[0]`` and the last one holds ``t[-1]``.

    Returns
    -------
    edges : ndarray, shape (n + 1,)
        Window edges, s.
    peak : ndarray, shape (n,)
        max of ``w`` over the samples in each window (NaN for a window without samples).
    """
    t, w = np.asarray(t, dtype=float), np.asarray(w, dtype=float)
    n = max(1, int(np.ceil((t[-1] - t[0]) / width - 1e-9)))
    edges = t[0] + width * np.arange(n + 1)
    which = np.clip(np.floor((t - t[0]) / width + 1e-9).astype(int), 0, n - 1)
    peak = np.full(n, np.nan)
    np.fmax.at(peak, which, w)
    return edges, peak


def plot_base_angular_velocity(runs: Sequence[tuple], path) -> Path:
    """|ω_base| against time on a log scale (paper Figs 3, 10, 14, 21), as its envelope: the
    largest simulated value in each window of T / :data:`ENVELOPE_WINDOWS` (the rate of a
    reactionless plan crosses zero many times, which a line through the samples would draw as a
    solid band down to the axis floor)."""
    fig, axes = _figure(1, 1, width=8.0, height=3.4)
    ax = axes[0, 0]
    width = float(runs[0][1].T) / ENVELOPE_WINDOWS
    for style, (label, problem, plan, sim) in zip(run_styles(len(runs)), runs):
        if _empty(sim):
            continue
        w = np.linalg.norm(sim.base_twist[:, list(problem.robot.base_angular)], axis=1)
        edges, peak = rate_envelope(sim.t, w, width)
        floor = max(float(np.nanmax(w)) * 1e-6, 1e-300)  # the exact zero at a start at rest would rule the axis
        y = np.maximum(np.append(peak, peak[-1]), floor)
        ax.step(edges, y, where="post", lw=1.3, label=f"{label} (max {np.nanmax(w):.1e} rad/s)", **style)
        _mark_failure(ax, plan)
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$|\omega_{base}|$ (rad/s)")
    ax.set_title(f"Angular velocity of the base (largest value in each {width:.2g} s window)", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_singularity(runs: Sequence[tuple], path, s_bound: float | None = None,
                     gjm_bound: float | None = None) -> Path:
    """The raw S (14) of H̃bh^d (log axis) and the GJM index of each arm against time (paper Figs 6,
    16, 17, 22).

    The simulated indices are drawn with each run's style, the plan's S thin and dotted in the
    run's colour; ``s_bound`` and ``gjm_bound`` are drawn as horizontal lines when given (the OCP's
    bounds when an OCP is among the runs), and where a run's simulated index is below its bound the
    band under the bound is shaded in the run's colour: the OCP imposes the bound at its grid
    nodes only, so its plan may dip below it between them. The heuristics' singularity threshold is
    on the normalized index, not on this raw S, and is not drawn.
    """
    from rlocp.report.verdict import BOUND_RTOL  # noqa: PLC0415
    robot = runs[0][1].robot
    fig, axes = _figure(1, 1 + robot.n_arms, sharex=True)
    for style, (label, problem, plan, sim) in zip(run_styles(len(runs)), runs):
        ax = axes[0, 0]
        if plan.singularity_index is not None and len(plan.t) == len(np.ravel(plan.singularity_index)):
            ax.plot(plan.t, np.abs(np.ravel(plan.singularity_index)), color=style["color"], ls=":", lw=0.8,
                    alpha=0.8)
        if not _empty(sim):
            ax.plot(sim.t, sim.singularity_index, lw=1.2, label=label, **style)
            for k in range(robot.n_arms):
                axes[0, 1 + k].plot(sim.t, sim.gjm_index[:, k], lw=1.2, label=label, **style)
            for a, values, bound in ((axes[0, 0], sim.singularity_index, s_bound),
                                     *((axes[0, 1 + k], sim.gjm_index[:, k], gjm_bound) for k in range(robot.n_arms))):
                below = np.asarray(values, dtype=float) < (bound or 0.0) * (1 - BOUND_RTOL)
                if bound is not None and below.any():
                    a.fill_between(sim.t, 1e-3 if a is axes[0, 0] else 0.0, bound, where=below, color=style["color"],
                                   alpha=0.25, lw=0, label=f"{label} below the bound")
        for ax in axes[0]:
            _mark_failure(ax, plan)
    if s_bound is not None:
        axes[0, 0].axhline(s_bound, color="r", lw=1, ls="-.", label=f"OCP bound {s_bound:.3g} (held at the nodes)")
    if gjm_bound is not None:
        for k in range(robot.n_arms):
            axes[0, 1 + k].axhline(gjm_bound, color="r", lw=1, ls="-.", label=f"OCP bound {gjm_bound:.3g} (at the nodes)")
    axes[0, 0].set_title(r"raw $S(\tilde{H}_{bh}^{d})$ (dotted: plan)", fontsize=10)
    if s_bound is not None:
        axes[0, 0].text(0.01, 0.01, "shaded: simulated S below the bound, which the OCP\nimposes at its nodes only; "
                        "the heuristics stop on the\nnormalized index (0 to 1), not on this raw S",
                        transform=axes[0, 0].transAxes, fontsize=6.5, va="bottom", color="0.25")
    for k in range(robot.n_arms):
        axes[0, 1 + k].set_title(rf"$S(J_{{g{k + 1}}})$, GJM of arm {k + 1}", fontsize=10)
    for ax in axes[0]:
        ax.set_xlabel("t (s)")
        ax.grid(True, lw=0.3)
    for ax in axes[0, 1:]:
        ax.set_ylim(bottom=0)
    # S spans decades (59 at the paper's start, 1e4 where a partition is nearly degenerate, 0 at
    # the singularity): a log axis shows the bound and the approach to zero alike
    axes[0, 0].set_yscale("log")
    axes[0, 0].set_ylim(bottom=1e-3)
    axes[0, 0].legend(fontsize=6.5, loc="upper right", framealpha=0.8)
    return _save(fig, path)


def plot_joint_torques(runs: Sequence[tuple], path) -> Path:
    """Applied joint torques against time, one panel per arm (paper Figs 7, 18): the colour is the
    run's (as in every figure), the dash pattern the joint's. A failed run that would squash the
    others is clipped and labelled with its peak (:func:`clip_limits`)."""
    robot = runs[0][1].robot
    fig, axes = _figure(1, robot.n_arms, width=5.0, sharex=True)
    drawn = {k: [] for k in range(robot.n_arms)}
    for style, (label, problem, plan, sim) in zip(run_styles(len(runs)), runs):
        if _empty(sim):
            continue
        for k, sl in enumerate(robot.arm_phi_slices):
            for i, j in enumerate(range(sl.start, sl.stop)):
                axes[0, k].plot(sim.t, sim.tau[:, j], lw=1.1, color=style["color"],
                                ls=_JOINT_STYLES[i % len(_JOINT_STYLES)],
                                label=f"τ{j + 1}" + (f" {label}" if len(runs) > 1 else ""))
            drawn[k].append((label, style, _failed(plan, sim), sim.tau[:, sl]))
            _mark_failure(axes[0, k], plan)
    for k in range(robot.n_arms):
        _clip(axes[0, k], [v for _, _, f, v in drawn[k] if not f], [(lb, st, v) for lb, st, f, v in drawn[k] if f])
        axes[0, k].set_title(f"Joint torques of arm {k + 1} (colour: method, dashes: joint)", fontsize=9)
        axes[0, k].set_xlabel("t (s)")
        axes[0, k].set_ylabel("τ (N·m)")
        axes[0, k].grid(True, lw=0.3)
        axes[0, k].legend(fontsize=6, ncol=len(runs) if len(runs) > 1 else 2)
    return _save(fig, path)


def plot_momenta(runs: Sequence[tuple], path) -> Path:
    """Change of the linear and angular momentum from t = 0 against time (paper Fig. 5): a
    line style per component, and per run a colour (and markers when several runs are overlaid)."""
    fig, axes = _figure(1, 2, width=5.0, sharex=True)
    comps = ("x", "y", "z")
    drawn = ([], [])
    for style, (label, problem, plan, sim) in zip(run_styles(len(runs)), runs):
        if _empty(sim):
            continue
        dh = sim.momentum - sim.momentum[0]
        for side, cols in zip(drawn, ((0, 1, 2), (3, 4, 5))):
            side.append((label, style, _failed(plan, sim), dh[:, list(cols)]))
        planar = problem.robot.planar
        lin = (0, 1) if planar else (0, 1, 2)
        ang = (5,) if planar else (3, 4, 5)
        for s, i in zip(_LINESTYLES, lin):
            axes[0, 0].plot(sim.t, dh[:, i], lw=1.1, label=f"Δp{comps[i]} {label}", **{**style, "ls": s})
        for s, i in zip(_LINESTYLES, ang):
            axes[0, 1].plot(sim.t, dh[:, i], lw=1.1, label=f"ΔL{comps[i - 3]} {label}", **{**style, "ls": s})
    for ax, side in zip(axes[0], drawn):
        _clip(ax, [v for _, _, f, v in side if not f], [(lb, st, v) for lb, st, f, v in side if f])
    axes[0, 0].set_title("Linear momentum change (N·s)", fontsize=10)
    axes[0, 1].set_title("Angular momentum change about the CoM (N·m·s)", fontsize=10)
    for ax in axes[0]:
        ax.set_xlabel("t (s)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    return _save(fig, path)


def target_rates(problem, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """The target's angular velocity ``target.angular_velocity(t)`` at ``n`` times over [0, T].

    Returns
    -------
    t : ndarray, shape (n,)
        s.
    omega : ndarray, shape (n, 3)
        World components, rad/s.
    """
    T = float(problem.T)
    t = np.linspace(0.0, T, n)
    return t, np.array([np.asarray(problem.target.angular_velocity(tk), dtype=float) for tk in t])


def plot_target_angular_velocity(problem, path) -> Path:
    """The components and the magnitude of the target's angular velocity over [0, T] (a tumbling
    target's ω turns; a constant spin's would be three flat lines)."""
    t, w = target_rates(problem)
    fig, axes = _figure(1, 1, width=6.0)
    ax = axes[0, 0]
    for i, (name, ls) in enumerate(zip("xyz", _LINESTYLES)):
        ax.plot(t, w[:, i], ls=ls, lw=1.3, label=rf"$\omega_{name}$")
    ax.plot(t, np.linalg.norm(w, axis=1), color="k", lw=0.8, label=r"$|\omega|$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rad/s (world axes)")
    ax.set_title("Angular velocity of the target", fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, ncol=4)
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
        stats = plan.stats
        # only an OCP's (an NLP solve): a planner's threshold is on the normalized index, not on S
        if stats.nlp:
            g = stats.gjm_thresholds
            return {"s_bound": stats.singularity_threshold,
                    "gjm_bound": min(g) if g else None}
    return {}


def _time_series_figures(out: Path, runs) -> list[Path]:
    plots = (plot_ee_velocities, plot_base_angular_velocity, plot_singularity, plot_joint_torques, plot_momenta)
    return [plot(runs, out / name, **(_ocp_bounds(runs) if plot is plot_singularity else {}))
            for plot, name in zip(plots, FIGURE_FILES[1:])]


def write_comparison_figures(out_dir, runs: Sequence[tuple]) -> list[Path]:
    """Overlay every method in the figures where that reads well (all but the X–Y motion), and
    draw the target's angular velocity when it varies over [0, T] (a tumbling target).

    Parameters
    ----------
    out_dir : str or Path
        Folder (created if needed).
    runs : sequence of (label, problem, plan, sim)

    Returns
    -------
    list of Path
        The PNG files, named as in :data:`FIGURE_FILES` (without the X–Y motion), then
        :data:`TARGET_FIGURE` when written.
    """
    out = Path(out_dir)
    paths = []
    if runs:
        _, w = target_rates(runs[0][1], n=60)
        if float(np.ptp(w, axis=0).max()) > 1e-12:
            paths.append(plot_target_angular_velocity(runs[0][1], out / TARGET_FIGURE))
    runs = [r for r in runs if not _empty(r[3])]
    return (_time_series_figures(out, runs) if runs else []) + paths
