"""Animation of a capture (GIF through matplotlib's Pillow writer)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def arm_polylines(problem, q: np.ndarray) -> list[np.ndarray]:
    """World x–y points along each arm at configuration ``q``.

    Returns
    -------
    list of ndarray, shape (n_links + 1, 2)
        One polyline per arm, from the shoulder to the end-effector, m.
    """
    from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
    nm = NumericModel(problem.robot)
    return [nm.frame_positions(q, arm.link_frames)[:, :2] for arm in problem.robot.arms]


def base_outline(problem, q: np.ndarray, size: float = 1.0) -> np.ndarray:
    """Corners of the square base (closed polygon), shape (5, 2), m."""
    from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
    from rlocp.models.robot import BASE_FRAME  # noqa: PLC0415
    nm = NumericModel(problem.robot)
    nm.frame_positions(q, [BASE_FRAME])
    M = nm.data.oMf[problem.robot.model.getFrameId(BASE_FRAME)]
    h = size / 2
    corners = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0]])
    return (corners @ M.rotation.T + M.translation)[:, :2]


def write_animation(path: str | Path, problem, sim, label: str = "", frames: int = 60, fps: int = 12) -> Path:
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

    Returns
    -------
    Path
        The written file.
    """
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: PLC0415

    path = Path(path)
    t, q = np.asarray(sim.t), np.asarray(sim.q)
    idx = np.unique(np.linspace(0, len(t) - 1, frames).round().astype(int))
    target = problem.target
    T = problem.T
    fig, ax = plt.subplots(figsize=(5, 5))
    disc = plt.Circle(target.center[:2], target.radius, color="0.8", zorder=0)
    ax.add_patch(disc)
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 3.0)
    ax.set_ylim(-1.5, 2.5)
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    base_line, = ax.plot([], [], "k-", lw=1.5)
    arm_lines = [ax.plot([], [], "o-", lw=2, ms=3)[0] for _ in problem.robot.arms]
    grapple, = ax.plot([], [], "r*", ms=10)
    title = ax.set_title("")

    def update(k):
        qk = q[k]
        base_line.set_data(*base_outline(problem, qk).T)
        for line, poly in zip(arm_lines, arm_polylines(problem, qk)):
            line.set_data(poly[:, 0], poly[:, 1])
        g = target.grapple_positions(t[k], T)
        grapple.set_data(g[:, 0], g[:, 1])
        disc.set_center(target.center[:2])
        title.set_text(f"{label}  t = {t[k]:.1f} s")
        return [base_line, *arm_lines, grapple, title]

    anim = FuncAnimation(fig, update, frames=list(idx), blit=False)
    tmp = path.with_name(f".{path.name}.tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=fps))
    plt.close(fig)
    tmp.replace(path)
    return path
