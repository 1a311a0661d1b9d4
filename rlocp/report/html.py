"""Self-contained comparison report (``report.html`` and ``report.md``) from stored results.

The report reads only what ``rlocp solve`` wrote: ``run.json``, each ``<method>/metrics.json``,
``solver.json``, the PNG figures and the GIF animations, all embedded as base64 data URIs (the
page needs no other file). It never solves anything, so ``rlocp report DIR`` regenerates it at any
time.

Figures are laid out in rows by their aspect (:func:`layout_rows`): images of one row share one
height, a row fills the content width, and no image is shown above :data:`MAX_ZOOM` times its own
pixel size. The figures are drawn for this (:mod:`rlocp.report.figures`), so their text is shown
at roughly the size it was drawn.
"""

from __future__ import annotations

import base64
import html
import json
import struct
from pathlib import Path

from rlocp.report.figures import FIGURE_FILES

#: Width of the report's content, px (a 1400 px window less the page margins).
CONTENT_WIDTH = 1320
#: Largest summed aspect (width / height) of the images in one row.
ROW_ASPECT = 2.6
#: Largest enlargement of an image beyond its own pixel size.
MAX_ZOOM = 1.3
#: Space between the images of a row, px.
GAP = 8

#: Table columns: (metrics key, header, format).
COLUMNS = (
    ("success", "success", None),
    ("status", "status", None),
    ("failure_time", "failure t (s)", "{:.2f}"),
    ("terminal_position_error", "pos. error (m)", "{:.2e}"),
    ("terminal_velocity_error", "vel. error (m/s)", "{:.2e}"),
    ("max_base_angular_velocity", "max |ω_b| (rad/s)", "{:.2e}"),
    ("base_attitude_drift", "attitude drift (rad)", "{:.2e}"),
    ("max_linear_momentum_change", "Δ lin. momentum", "{:.1e}"),
    ("max_angular_momentum_change", "Δ ang. momentum", "{:.1e}"),
    ("min_singularity_index", "min S", "{:.4g}"),
    ("max_joint_torque", "max |τ| (N·m)", "{:.3g}"),
    ("min_target_clearance", "min clearance (m)", "{:+.4f}"),
    ("max_joint_limit_violation", "beyond joint limits (rad)", "{:.2e}"),
    ("energy", "energy ∫‖τ‖² dt", "{:.4g}"),
    ("wall_time", "time (s)", "{:.2f}"),
)


def load_results(folder: str | Path) -> dict:
    """Read ``run.json`` and every method's ``metrics.json``/``solver.json`` from a results folder
    (:func:`rlocp.store.load_results`, which owns the layout), the figures in report order.

    Returns
    -------
    dict
        ``{"run": run.json, "methods": [{"name", "metrics", "solver", "figures": [paths]}, ...]}``
        in the order of ``run.json``'s ``methods``.
    """
    from rlocp.store import load_results as load  # noqa: PLC0415
    return load(folder, figure_key=_figure_order)


def _share(st: dict) -> str:
    t = st.get("t_solve") or 0.0
    return f"{100 * st.get('t_wall_nlp_hess_l', 0.0) / t:.0f} %" if t > 0 else "—"


#: Columns of the OCP solver table: header and a formatter of ``solver.json``.
SOLVER_COLUMNS = (
    ("Ipopt status", lambda st: str(st.get("return_status"))),
    ("N", lambda st: str(st.get("N", "—"))),
    ("iterations", lambda st: str(st.get("iterations"))),
    ("solve (s)", lambda st: f"{st.get('t_solve', 0.0):.2f}"),
    ("s / iteration", lambda st: f"{st.get('t_solve', 0.0) / max(st.get('iterations') or 1, 1):.3f}"),
    ("Hessian share", _share),
    ("guess (s)", lambda st: f"{st.get('t_guess', 0.0):.2f}"),
    ("max constraint violation", lambda st: f"{st.get('constraint_violation', float('nan')):.1e}"),
    ("objective", lambda st: f"{st.get('objective', float('nan')):.6g}"),
    ("started from", lambda st: str(st.get("warm_start")) + (f" ({st['warm_start_note']})" if st.get("warm_start_note") else "")),
)


def format_value(key: str, value, fmt: str | None) -> str:
    """Format one metrics value for the table (``FAILED`` / ``ok`` for success, ``—`` for None)."""
    if key == "success":
        return "ok" if value else "FAILED"
    if value is None:
        return "—"
    if fmt is None or isinstance(value, (str, bool)):
        return str(value)
    return fmt.format(value)


def table_cells(metrics: dict) -> list[str]:
    """The metrics table's cells of one method, in :data:`COLUMNS` order; the success column says
    ``ok``, ``COLLISION`` (captured, but a link entered the target) or ``FAILED``, as the summary
    line does."""
    outcome = {"ok": "ok", "collision": "COLLISION", "fail": "FAILED"}[row_class(metrics)]
    return [outcome if k == "success" else format_value(k, metrics.get(k), f) for k, _, f in COLUMNS]


#: Mark of each row class in report.md, which has no colours (the HTML colours the rows).
ROW_MARKS = {"ok": "✅", "collision": "⚠️", "fail": "❌"}


def row_class(metrics: dict) -> str:
    """Row class of a method: ``ok`` (captured, collision-free), ``collision`` (captured but a link
    entered the target, status ``collision``) or ``fail``."""
    if metrics.get("success"):
        return "ok"
    return "collision" if metrics.get("status") == "collision" else "fail"


def _figure_order(path: Path) -> tuple:
    """Sort key: the figures in the order of :data:`FIGURE_FILES`, then any other by name."""
    return (FIGURE_FILES.index(path.name) if path.name in FIGURE_FILES else len(FIGURE_FILES), path.name)


def image_size(path: str | Path) -> tuple[int, int]:
    """Pixel size (width, height) of a PNG or GIF file, read from its header."""
    head = Path(path).read_bytes()[:32]
    if head[:8] == b"\x89PNG\r\n\x1a\n":
        return struct.unpack(">II", head[16:24])
    if head[:4] == b"GIF8":
        return struct.unpack("<HH", head[6:10])
    raise ValueError(f"{path} is neither a PNG nor a GIF file")


def layout_rows(paths, width: int = CONTENT_WIDTH, row_aspect: float = ROW_ASPECT,
                max_zoom: float = MAX_ZOOM, gap: int = GAP) -> list[list[tuple[Path, int]]]:
    """Arrange images in rows by their aspect, in order.

    Consecutive images join a row while the row's summed aspect stays within ``row_aspect``
    (a wide multi-panel figure gets a row of its own, two square ones share one). The images of a
    row get one height, chosen so the row fills ``width`` unless that would enlarge one beyond
    ``max_zoom`` times its own size.

    Parameters
    ----------
    paths : sequence of Path
        PNG or GIF files.
    width : int
        Content width, px.
    row_aspect : float
        Largest summed aspect (width / height) of a row.
    max_zoom : float
        Largest display size over pixel size.
    gap : int
        Space between images, px.

    Returns
    -------
    list of list of (Path, int)
        Rows of (image, display width in px).
    """
    rows, row = [], []
    for p in paths:
        w, h = image_size(p)
        if row and sum(a for _, a, _ in row) + w / h > row_aspect:
            rows.append(row)
            row = []
        row.append((Path(p), w / h, h))
    if row:
        rows.append(row)
    out = []
    for row in rows:
        height = (width - gap * (len(row) - 1)) / sum(a for _, a, _ in row)
        height = min(height, max_zoom * min(h for _, _, h in row))
        out.append([(p, int(a * height)) for p, a, _ in row])
    return out


def _img(path: Path, width: int | None = None) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    mime = "image/gif" if path.suffix.lower() == ".gif" else "image/png"
    style = f' style="width: {width}px"' if width else ""
    return f'<img alt="{html.escape(path.stem)}"{style} src="data:{mime};base64,{data}">'


def _gallery(paths) -> str:
    """The images laid out by :func:`layout_rows`, each row a flex box."""
    return "".join('<div class="row">' + "".join(_img(p, w) for p, w in row) + "</div>"
                   for row in layout_rows(paths))


def render_html(results: dict) -> str:
    """The report as one self-contained HTML string (no external resources)."""
    run, methods = results["run"], results["methods"]
    e = html.escape
    rows = []
    for m in methods:
        met = m["metrics"]
        cls = row_class(met)
        cells = "".join(f"<td>{e(c)}</td>" for c in table_cells(met))
        flag = " ⚠ collision" if (met.get("min_target_clearance") or 0) < 0 else ""
        if met.get("joint_limits_ok") is False:
            flag += " ⚠ joint limit"
        rows.append(f'<tr class="{cls}"><th>{e(m["name"])}{flag}</th>{cells}</tr>')
    head = "".join(f"<th>{e(h)}</th>" for _, h, _ in COLUMNS)
    reasons = "".join(f"<li><b>{e(m['name'])}</b>: {e(m['metrics']['message'])}</li>" for m in methods)
    figs = []
    for m in methods:
        # the animation beside the motion figure, both about square
        shown = m["figures"][:1] + ([m["animation"]] if m["animation"] else []) + m["figures"][1:]
        figs.append(f'<section><h3>{e(m["name"])}</h3><div class="figs">{_gallery(shown)}</div></section>')
    comparison = (sorted((results["folder"] / "comparison").glob("*.png"), key=_figure_order)
                  if results.get("folder") else [])
    overlay = (f'<h3>All methods overlaid</h3><div class="figs">{_gallery(comparison)}</div>'
               if comparison else "")
    ocps = [m for m in methods if m["solver"] and "return_status" in m["solver"]]
    solver_table = ""
    if ocps:
        shead = "".join(f"<th>{e(h)}</th>" for h, _ in SOLVER_COLUMNS)
        srows = "".join("<tr><th>" + e(m["name"]) + "</th>" + "".join(f"<td>{e(f(m['solver']))}</td>" for _, f in SOLVER_COLUMNS)
                        + "</tr>" for m in ocps)
        solver_table = f'<table id="solvers"><tr><th>method</th>{shead}</tr>{srows}</table>'
    solvers = solver_table + "".join(
        f"<details><summary>{e(m['name'])}: all statistics</summary><pre>{e(json.dumps(m['solver'], indent=2))}</pre></details>"
        for m in methods if m["solver"])
    params = e(json.dumps(run.get("problem_parameters", {}), indent=2))
    env = e(json.dumps({k: run.get(k) for k in ("environment", "command", "started", "finished",
                                                 "problem_file", "problem_sha256")}, indent=2))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>rlocp report: {e(run.get('problem', ''))}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #222; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
td, th {{ border: 1px solid #bbb; padding: 0.3em 0.5em; text-align: right; }}
tr.fail {{ background: #fde8e8; }} tr.ok {{ background: #e8f6e8; }} tr.collision {{ background: #fff0c2; }}
.figs .row {{ display: flex; gap: {GAP}px; margin: {GAP}px 0; align-items: flex-start; }}
.figs img {{ max-width: 100%; height: auto; min-width: 0; border: 1px solid #ddd; box-sizing: border-box; }}
pre {{ background: #f6f6f6; padding: 0.5em; overflow-x: auto; }}
</style></head><body>
<h1>rlocp report: {e(run.get('problem', ''))}</h1>
<h2>Comparison</h2>
<table id="metrics"><tr><th>method</th>{head}</tr>{''.join(rows)}</table>
<h2>Outcome of each method</h2><ul>{reasons}</ul>
<h2>Figures</h2>{overlay}{''.join(figs)}
<h2>Solver statistics</h2>{solvers or '<p>No solver statistics (no OCP in this run).</p>'}
<h2>Problem parameters</h2><pre>{params}</pre>
<h2>Environment</h2><pre>{env}</pre>
</body></html>
"""


def render_markdown(results: dict) -> str:
    """A Markdown summary: the comparison table and each method's outcome."""
    run, methods = results["run"], results["methods"]
    lines = [f"# rlocp report: {run.get('problem', '')}", "",
             "| method | " + " | ".join(h for _, h, _ in COLUMNS) + " |",
             "|---" * (len(COLUMNS) + 1) + "|"]
    for m in methods:
        met = m["metrics"]
        flag = " ⚠ collision" if (met.get("min_target_clearance") or 0) < 0 else ""
        lines.append(f"| {ROW_MARKS[row_class(met)]} {m['name']}{flag} | " + " | ".join(table_cells(met)) + " |")
    lines += ["", "## Outcome of each method", ""]
    lines += [f"- **{m['name']}**: {m['metrics']['message']}" for m in methods]
    return "\n".join(lines) + "\n"


def write_report(folder: str | Path) -> tuple[Path, Path]:
    """Write ``report.html`` and ``report.md`` into a results folder (atomically, by rename)."""
    folder = Path(folder)
    results = load_results(folder)
    out = []
    for name, text in (("report.html", render_html(results)), ("report.md", render_markdown(results))):
        tmp = folder / f".{name}.tmp"
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(folder / name)
        out.append(folder / name)
    return out[0], out[1]
