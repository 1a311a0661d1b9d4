"""How the figures tell runs apart and keep a failed run from squashing the others.

Colour means the method in every figure that compares methods (:func:`run_styles`); within one
run, line styles tell components or joints apart. A failed run whose curve would squash the successful ones is drawn
but clipped, and the axes say so with its peak (:func:`clip_limits`). matplotlib is imported
inside the functions.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

_LINESTYLES = ("-", "--", "-.", ":")
_MARKERS = ("o", "s", "^", "D", "v", "P")


def _colors(n: int) -> list:
    from matplotlib import colormaps  # noqa: PLC0415
    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def run_styles(n: int) -> list[dict]:
    """Line properties of ``n`` overlaid runs: a colour, a line style and (for n > 1) a marker each,
    the markers staggered along the line so that one run's never hide another's.

    Returns
    -------
    list of dict
        Keyword arguments for ``Axes.plot``.
    """
    styles = []
    for i, c in enumerate(_colors(n)):
        s = {"color": c, "ls": _LINESTYLES[i % len(_LINESTYLES)]}
        if n > 1:
            s.update(marker=_MARKERS[i % len(_MARKERS)], ms=4, markevery=(0.1 * i / n, 0.1))
        styles.append(s)
    return styles


#: A failed run whose curve reaches beyond this many times the other runs' extent is clipped.
CLIP_FACTOR = 1.0
#: Dash patterns of the joints of an arm in the torque figure (colour is the method's).
_JOINT_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)), (0, (8, 2)))


def _failed(plan, sim) -> bool:
    """A run drawn as failed: its plan or its simulation did not succeed."""
    return not (getattr(plan, "success", True) and getattr(sim, "success", True))


def clip_limits(good: Sequence[np.ndarray], bad: Sequence[np.ndarray],
                factor: float = CLIP_FACTOR) -> tuple[float, float] | None:
    """Y limits that show the good runs when a failed run would squash them, else None.

    Parameters
    ----------
    good, bad : sequence of ndarray
        Values drawn on one axes by the runs that succeeded and by those that failed.
    factor : float
        The failed runs are clipped when they reach beyond ``factor`` times the good runs'
        extent on either side.

    Returns
    -------
    (float, float) or None
        The limits (the good runs' range with a 10 % margin), or None to leave the axes alone.
    """
    g = np.concatenate([np.ravel(np.asarray(x, dtype=float)) for x in good]) if good else np.zeros(0)
    b = np.concatenate([np.ravel(np.asarray(x, dtype=float)) for x in bad]) if bad else np.zeros(0)
    g, b = g[np.isfinite(g)], b[np.isfinite(b)]
    if g.size == 0 or b.size == 0:
        return None
    lo, hi = float(g.min()), float(g.max())
    span = max(hi - lo, 1e-3 * max(abs(lo), abs(hi)), 1e-300)
    if b.min() >= lo - factor * span and b.max() <= hi + factor * span:
        return None
    return lo - 0.1 * span, hi + 0.1 * span


def _clip(ax, good, bad: Sequence[tuple[str, dict, np.ndarray]]) -> None:
    """Clip ``ax`` to the good runs (:func:`clip_limits`) and say so in each clipped run's colour."""
    lim = clip_limits(good, [v for _, _, v in bad])
    if lim is None:
        return
    ax.set_ylim(*lim)
    for i, (label, style, v) in enumerate(bad):
        peak = float(np.nanmax(np.abs(v)))
        ax.text(0.99, 0.02 + 0.07 * i, f"{label} (failed) clipped: peak |{peak:.2g}|", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=7, color=style["color"],
                bbox={"fc": "w", "ec": style["color"], "alpha": 0.8, "pad": 1.5})


