"""Envelope figures of a sweep, drawn from the rows of its table (never from a solve).

:func:`grid_of` arranges one method's rows over the first two varied parameters; the ``plot_*``
functions draw heatmaps (two parameters), lines (one parameter) and the success boundary of
every method. matplotlib is imported inside the functions and only its object-oriented
``Figure`` is used, as in :mod:`rlocp.report.figures`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

#: Outcomes in legend order, with their colours (unknown outcomes get grey).
OUTCOME_COLORS = {
    "success": "#2ca02c", "collision": "#bcbd22", "singular": "#d62728", "solver-failed": "#9467bd",
    "missed": "#ff7f0e", "joint-limit": "#8c564b", "simulation-failed": "#e377c2", "unreachable": "#1f77b4",
    "invalid": "#17becf", "error": "#000000", "worker-lost": "#555555",
}

#: The numeric panels of a method's figure: (column, title, log colour scale).
NUMERIC_PANELS = (("energy", "energy ∫‖τ‖² dt (N²·m²·s)", True),
                  ("min_singularity_index", "min S (simulated)", False),
                  ("max_base_angular_velocity", "max |ω_base| (rad/s)", True))

_DPI = 110


@dataclass(frozen=True)
class Grid:
    """One method's rows over the first two varied parameters.

    Attributes
    ----------
    x, y : ndarray, shapes (nx,), (ny,)
        Values of the first and second varied parameter (``y`` is ``[nan]`` for one parameter).
    rows : ndarray of object, shape (ny, nx)
        The row of each grid point (a dict) or None where the table has none.
    fixed : dict
        The value the other varied parameters are held at (their first value).
    """

    x: np.ndarray
    y: np.ndarray
    rows: np.ndarray
    fixed: dict

    def values(self, column: str) -> np.ndarray:
        """A numeric column over the grid, shape (ny, nx), NaN where missing."""
        out = np.full(self.rows.shape, np.nan)
        for idx, r in np.ndenumerate(self.rows):
            if r is not None and isinstance(r.get(column), (int, float)) and r.get(column) is not None:
                out[idx] = float(r[column])
        return out

    def outcomes(self) -> np.ndarray:
        """The outcome of each grid point, shape (ny, nx), None where missing."""
        return np.vectorize(lambda r: None if r is None else r.get("outcome"), otypes=[object])(self.rows)


def grid_of(rows: Sequence[dict], params: Sequence[str], values: dict[str, list], method: str) -> Grid:
    """Arrange ``method``'s rows over ``params[0]`` (x) and ``params[1]`` (y), holding any further
    varied parameter at its first value in ``values``."""
    px = params[0]
    py = params[1] if len(params) > 1 else None
    fixed = {p: values[p][0] for p in params[2:]}
    x = np.array(sorted(values[px]), dtype=object)
    y = np.array(sorted(values[py]), dtype=object) if py else np.array([None], dtype=object)
    grid = np.full((len(y), len(x)), None, dtype=object)
    xi = {v: i for i, v in enumerate(x)}
    yi = {v: i for i, v in enumerate(y)}
    for r in rows:
        if r.get("method") != method or any(r.get(f"param.{p}") != v for p, v in fixed.items()):
            continue
        i, j = yi.get(r.get(f"param.{py}") if py else None), xi.get(r.get(f"param.{px}"))
        if i is not None and j is not None:
            grid[i, j] = r
    return Grid(x=x, y=y, rows=grid, fixed=fixed)


def _figure(nrows: int, ncols: int, width: float, height: float):
    from matplotlib.figure import Figure  # noqa: PLC0415
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _label(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _ticks(ax, g: Grid, px: str, py: str | None) -> None:
    step_x = max(1, -(-len(g.x) // 7))  # at most 7 labels
    ax.set_xticks(range(0, len(g.x), step_x), [_label(v) for v in g.x[::step_x]], rotation=45)
    ax.set_xlabel(px)
    if py:
        ax.set_yticks(range(len(g.y)), [_label(v) for v in g.y])
        ax.set_ylabel(py)


def _outcome_legend(ax, present: Sequence[str]) -> None:
    from matplotlib.patches import Patch  # noqa: PLC0415
    ax.legend(handles=[Patch(color=OUTCOME_COLORS.get(o, "#999999"), label=o) for o in present],
              fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def plot_method(g: Grid, params: Sequence[str], method: str, path) -> Path:
    """A method's envelope: success, outcome and the numeric panels as heatmaps over two
    parameters, or as lines over one. Returns the PNG's path."""
    from matplotlib.colors import ListedColormap, LogNorm  # noqa: PLC0415

    px, py = params[0], (params[1] if len(params) > 1 else None)
    outcomes = g.outcomes()
    present = [o for o in OUTCOME_COLORS if o in set(outcomes.ravel())]
    present += sorted({o for o in outcomes.ravel() if o is not None} - set(present))
    fig, axes = _figure(1, 2 + len(NUMERIC_PANELS), 3.6, 3.2 if py else 2.8)
    ax_s, ax_o = axes[0, 0], axes[0, 1]
    succ = np.vectorize(lambda r: np.nan if r is None else float(bool(r.get("success"))))(g.rows)
    code = np.full(outcomes.shape, np.nan)
    for idx, o in np.ndenumerate(outcomes):
        if o is not None:
            code[idx] = present.index(o)
    cmap_o = ListedColormap([OUTCOME_COLORS.get(o, "#999999") for o in present] or ["#ffffff"])
    if py:
        ax_s.imshow(succ, origin="lower", aspect="auto", cmap=ListedColormap(["#d62728", "#2ca02c"]), vmin=0, vmax=1)
        ax_o.imshow(code, origin="lower", aspect="auto", cmap=cmap_o, vmin=-0.5, vmax=max(len(present), 1) - 0.5,
                    interpolation="nearest")
    else:
        xs = np.arange(len(g.x))
        ax_s.step(xs, succ[0], where="mid", color="k")
        ax_s.set_ylim(-0.1, 1.1)
        ax_s.set_yticks([0, 1], ["failed", "success"])
        for o in present:
            m = outcomes[0] == o
            ax_o.scatter(xs[m], np.zeros(m.sum()), color=OUTCOME_COLORS.get(o, "#999999"), s=60, label=o)
        ax_o.set_yticks([])
    ax_s.set_title(f"{method}: success (no collision)", fontsize=9)
    missing = int(sum(r is None for r in g.rows.ravel()))
    ax_o.set_title(f"{method}: outcome" + (f" (blank: {missing} not run)" if missing else ""), fontsize=9)
    _outcome_legend(ax_o, present)
    for ax in (ax_s, ax_o):
        _ticks(ax, g, px, py)
    for ax, (col, title, log) in zip(axes[0, 2:], NUMERIC_PANELS):
        z = g.values(col)
        finite = z[np.isfinite(z)]
        ax.set_title(title, fontsize=9)
        if py:
            norm = LogNorm(vmin=finite.min(), vmax=finite.max()) if log and finite.size and finite.min() > 0 \
                and finite.max() > finite.min() else None
            im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis", norm=norm, interpolation="nearest")
            fig.colorbar(im, ax=ax, shrink=0.9)
        else:
            ax.plot(np.arange(len(g.x)), z[0], "o-")
            if log and finite.size and finite.min() > 0:
                ax.set_yscale("log")
        _ticks(ax, g, px, py)
    if g.fixed:
        fig.suptitle("at " + ", ".join(f"{k} = {_label(v)}" for k, v in g.fixed.items()), fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=_DPI)
    return path


def boundary(g: Grid, column: str = "success") -> list[tuple[Any, Any, Any]]:
    """Per y value: (y, the largest x where ``column`` is true or None, the largest x up to which
    it is true at every x that ran, or None). Grid points without a row (not run) are left out.
    ``column`` is ``"success"`` (captured without collision) or ``"captured"`` (docs/metrics.md)."""
    out = []
    for i, yv in enumerate(g.y):
        ran = [(x, bool(r.get(column))) for x, r in zip(g.x, g.rows[i]) if r is not None]
        largest = max((x for x, s in ran if s), default=None)
        upto = None
        for x, s in ran:
            if not s:
                break
            upto = x
        out.append((yv, largest, upto))
    return out


def plot_boundary(grids: dict[str, Grid], params: Sequence[str], path) -> Path:
    """The success boundary of every method in one figure.

    Two parameters: for each method and each value of ``params[1]``, the largest value of
    ``params[0]`` at which it succeeds (solid), and at which it reaches the grapple points,
    collision or not (``captured``, dashed, when the table has that column). One parameter: each
    method's outcome along it.
    """
    px, py = params[0], (params[1] if len(params) > 1 else None)
    fig, axes = _figure(1, 1, 6.4, 4.0)
    ax = axes[0, 0]
    from matplotlib import colormaps  # noqa: PLC0415
    colors = colormaps["tab10"]
    for k, (method, g) in enumerate(grids.items()):
        if py:
            has_captured = any(r is not None and "captured" in r for r in g.rows.ravel())
            for column, style in (("success", "o-"), ("captured", "s--")):
                if column == "captured" and not has_captured:
                    continue
                b = boundary(g, column)
                ys = [float(y) if isinstance(y, (int, float)) else j for j, (y, _, _) in enumerate(b)]
                xs = [np.nan if largest is None else float(largest) for _, largest, _ in b]
                label = method if column == "success" else f"{method}: reached (collision or not)"
                ax.plot(xs, ys, style, color=colors(k % 10), label=label, alpha=0.85,
                        markersize=8 - 1.5 * k, lw=2 if column == "success" else 1.2)
        else:
            outcomes = g.outcomes()[0]
            for j, (x, o) in enumerate(zip(g.x, outcomes)):
                if o is not None:
                    ax.scatter([float(x) if isinstance(x, (int, float)) else j], [k], s=70,
                               color=OUTCOME_COLORS.get(o, "#999999"), edgecolor="k")
    if py:
        xs_all = [float(v) for g in grids.values() for v in g.x if isinstance(v, (int, float))]
        if xs_all:
            pad = 0.05 * (max(xs_all) - min(xs_all) or 1.0)
            ax.set_xlim(min(xs_all) - pad, max(xs_all) + pad)
        ax.set_xlabel(f"largest {px} captured (solid: success; dashed: reached the grapple points)")
        ax.set_ylabel(py)
        ax.legend(fontsize=8)
        ax.set_title(f"success boundary (no marker: no capture at that {py})", fontsize=9)
    else:
        ax.set_yticks(range(len(grids)), list(grids))
        ax.set_xlabel(px)
        present = sorted({o for g in grids.values() for o in g.outcomes().ravel() if o is not None},
                         key=lambda o: list(OUTCOME_COLORS).index(o) if o in OUTCOME_COLORS else 99)
        _outcome_legend(ax, present)
        ax.set_title("outcome of every method", fontsize=9)
    ax.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=_DPI)
    return path
