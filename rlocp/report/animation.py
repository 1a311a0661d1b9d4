"""Animation of a capture (GIF through matplotlib's Pillow writer).

Planar robots are drawn in the X–Y plane, spatial ones on 3-D axes. The axes hold the robot and
the target over the whole motion (:func:`animation_limits`), and the target is its shape's outline
posed by ``target.pose`` at each frame's time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rlocp.report.geometry import arm_points, base_outline, equal_limits, scene_bounds, target_outline


def arm_polylines(problem, q: np.ndarray) -> list[np.ndarray]:
    """World x–y points along each arm at configuration ``q``.

    Returns
    -------
    list of ndarray, shape (n_links + 1, 2)
        One polyline per arm, from the shoulder to the end-effector, m.
    """
    return [p[:, :2] for p in arm_points(problem, q)]


def frame_indices(sim, frames: int) -> np.ndarray:
    """Indices into ``sim.t`` of ``frames`` frames spread uniformly in time (fewer if K < frames)."""
    return np.unique(np.linspace(0, len(sim.t) - 1, frames).round().astype(int))


def animation_limits(problem, sim, frames: int = 60, base_size: float = 1.0) -> list[tuple[float, float]]:
    """Axis limits (equal lengths, m) that hold the arms, the base and the target in every frame.

    Parameters
    ----------
    problem : Problem
    sim : SimResult
        Uses ``sim.t`` (K,) and ``sim.q`` (K, nq).
    frames : int
        Number of frames of the animation.
    base_size : float
        Side of the drawn base, m.

    Returns
    -------
    list of (float, float)
        (low, high) for x and y (planar) or x, y and z (spatial), m.
    """
    idx = frame_indices(sim, frames)
    lo, hi = scene_bounds(problem, [sim.q[k] for k in idx], [sim.t[k] for k in idx], base_size)
    return equal_limits(lo, hi, (0, 1) if problem.robot.planar else (0, 1, 2))


def write_animation(path: str | Path, problem, sim, label: str = "", frames: int = 60, fps: int = 12,
                    blit: bool = True) -> Path:
    """Write an animated GIF of the simulated capture.

    Parameters
    ----------
    path : str or Path
        Output ``.gif`` file.
    problem : Problem
    sim : SimResult
        Uses ``sim.t`` (K,) and ``sim.q`` (K, nq).
    label : str
        Title prefix (the method name).
    frames : int
        Number of frames sampled uniformly in time.
    fps : int
        Frames per second of the GIF.
    blit : bool
        Draw the axes once and only the moving artists per frame (the same pixels as a full
        redraw of every frame, ``blit=False``, in a quarter to a half of the time).

    Returns
    -------
    Path
        The written file.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    path = Path(path)
    t, q = np.asarray(sim.t), np.asarray(sim.q)
    target, T = problem.target, float(problem.T)
    spatial = not problem.robot.planar
    dims = (0, 1, 2) if spatial else (0, 1)
    fig = Figure(figsize=(5, 5), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)  # an Agg canvas of its own: no pyplot state, no backend switching
    ax = fig.add_subplot(projection="3d") if spatial else fig.add_subplot()
    if len(t) == 0:  # a plan that failed before t = 0: one empty frame with the title
        idx, limits = np.array([], dtype=int), None
    else:
        idx = frame_indices(sim, frames)
        limits = animation_limits(problem, sim, frames)
    if limits is not None:
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        if spatial:
            ax.set_zlim(*limits[2])
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    if spatial:
        ax.set_zlabel("Z (m)")
        ax.set_box_aspect((1.0, 1.0, 1.0))
    else:
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3)

    def empty_line(*args, **kw):
        return ax.plot(*([[]] * len(dims)), *args, **kw)[0]

    def set_points(line, pts):
        pts = np.asarray(pts)
        line.set_data(pts[:, 0], pts[:, 1])
        if spatial:
            line.set_3d_properties(pts[:, 2])

    n_outline = len(target_outline(target, 0.0, T))
    outline = [empty_line("-", color="0.4", lw=1) for _ in range(n_outline)]
    base_line = empty_line("k-", lw=1.5)
    arm_lines = [empty_line("o-", lw=2, ms=3) for _ in problem.robot.arms]
    grapple = empty_line("r*", ms=10, ls="none")
    title = ax.set_title(f"{label}: no simulated motion" if len(t) == 0 else "")

    def update(k):
        qk = q[k]
        for line, poly in zip(outline, target_outline(target, t[k], T)):
            set_points(line, poly)
        set_points(base_line, base_outline(problem, qk))
        for line, poly in zip(arm_lines, arm_points(problem, qk)):
            set_points(line, poly)
        g = np.asarray(target.grapple_positions(t[k], T), dtype=float)
        set_points(grapple, np.pad(g, ((0, 0), (0, 3 - g.shape[1]))))
        title.set_text(f"{label}  t = {t[k]:.1f} s")
        return [*outline, base_line, *arm_lines, grapple, title]

    from PIL import Image  # noqa: PLC0415  (Pillow: a dependency of matplotlib)

    moving = [*outline, base_line, *arm_lines, grapple, title]

    def frame_image(background=None) -> Image.Image:
        if background is None:
            fig.canvas.draw()
        else:  # only the moving artists, over the static axes drawn once (blitting)
            fig.canvas.restore_region(background)
            for artist in moving:
                ax.draw_artist(artist)
        return Image.fromarray(np.asarray(fig.canvas.buffer_rgba())).convert("RGB")

    tmp = path.with_name(f".{path.name}.tmp.gif")
    if len(t):
        # The layout is solved once, on the first frame: the axes limits are fixed, so later frames
        # only move the lines. The axes, ticks and labels are drawn once, without the moving
        # artists, and each frame draws those over a copy: redrawing the ticks took half of the
        # 8.9 s of CPU an animation of 60 frames took on problems/spinning.py.
        update(idx[0])
        fig.canvas.draw()
        fig.set_layout_engine("none")
        background = None
        if blit:
            for artist in moving:
                artist.set_animated(True)
            fig.canvas.draw()
            background = fig.canvas.copy_from_bbox(fig.bbox)
        images = []
        for k in idx:
            update(k)
            images.append(frame_image(background))
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0)
    else:
        frame_image().save(tmp, format="GIF")
    tmp.replace(path)
    return path
