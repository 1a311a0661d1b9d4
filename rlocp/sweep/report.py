"""The self-contained envelope report of a sweep: ``DIR/report.html`` from ``DIR/table/``.

It reads only ``sweep.json`` and the table, draws the figures of :mod:`rlocp.sweep.figures`
(``DIR/sweep-<method>.png``, ``DIR/sweep-boundary.png``), embeds them as base64 PNG and lists
every row, so ``rlocp report DIR`` rebuilds it at any time, also from a partial table.
"""

from __future__ import annotations

import base64
import html
import os
from collections import Counter
from pathlib import Path

from rlocp.store.table import TABLE_DIR, read_rows, read_sweep_file
from rlocp.sweep.figures import OUTCOME_COLORS, boundary, grid_of, plot_boundary, plot_method

#: Columns of the report's row table: (column, header, format).
ROW_COLUMNS = (("outcome", "outcome", None), ("failure_time", "failure t (s)", "{:.2f}"),
               ("energy", "energy", "{:.4g}"), ("min_singularity_index", "min S", "{:.4g}"),
               ("max_base_angular_velocity", "max |ω_b| (rad/s)", "{:.2e}"),
               ("terminal_position_error", "pos. error (m)", "{:.2e}"),
               ("cell_time", "cell time (s)", "{:.2f}"), ("worker", "worker", None))


def _fmt(value, fmt: str | None) -> str:
    if value is None:
        return "–"
    if fmt and isinstance(value, (int, float)) and not isinstance(value, bool):
        return fmt.format(value)
    return html.escape(str(value))


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}">'


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def _values(record: dict, rows: list[dict], params: list[str]) -> dict[str, list]:
    """Each varied parameter's values: those of sweep.json and any other the table holds."""
    out = {}
    for p in params:
        vals = list(record.get("values", {}).get(p, []))
        vals += [r[f"param.{p}"] for r in rows if r.get(f"param.{p}") is not None and r[f"param.{p}"] not in vals]
        out[p] = vals
    return out


def write_sweep_report(folder: str | Path) -> Path:
    """Write ``folder/report.html`` (atomically) and its figures from the sweep's table.

    Returns
    -------
    Path
        The report.

    Raises
    ------
    InputError
        If ``folder`` is not a sweep folder.
    """
    folder = Path(folder)
    record = read_sweep_file(folder)
    rows = read_rows(folder / TABLE_DIR)
    params = list(record.get("params", []))
    methods = list(record.get("methods", []))
    methods += sorted({r["method"] for r in rows} - set(methods))
    values = _values(record, rows, params)
    parts = [f"<h1>Capture envelope: {html.escape(str(record.get('problem')))}</h1>",
             f"<p>Problem file <code>{html.escape(str(record.get('problem_file')))}</code> (SHA-256 "
             f"{html.escape(str(record.get('problem_sha256'))[:12])}…); varied: "
             + (", ".join(f"<b>{html.escape(p)}</b> ({len(values[p])} values)" for p in params) or "nothing")
             + f"; {len(rows)} cells in the table.</p>"]
    parts.append(_summary_table(rows, methods))
    grids = {}
    if params:
        grids = {m: grid_of(rows, params, values, m) for m in methods}
        b_path = plot_boundary(grids, params, folder / "sweep-boundary.png")
        parts.append("<h2>Success boundary</h2>" + _img(b_path))
        if len(params) > 1:
            parts.append(_boundary_table(grids, params))
        for m, g in grids.items():
            parts.append(f"<h2>{html.escape(m)}</h2>")
            parts.append(_img(plot_method(g, params, m, folder / f"sweep-{_safe(m)}.png")))
    parts.append(_rows_table(rows, params))
    runs = record.get("runs", [])
    if runs:
        parts.append("<h2>Runs</h2><ul>" + "".join(
            f"<li>{html.escape(str(r.get('started')))}: {r.get('written', '?')} cells written, "
            f"{r.get('skipped', 0)} skipped as done, on {r.get('workers', '?')} workers, "
            + (f"{r['wall_time']:.1f} s" if r.get("wall_time") is not None else "no end recorded (the process was killed)")
            + f"{' (interrupted)' if r.get('interrupted') else ''}</li>"
            for r in runs) + "</ul>")
    style = ("body{font-family:sans-serif;max-width:1500px;margin:auto}table{border-collapse:collapse;"
             "font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}")
    doc = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>sweep {html.escape(str(record.get('problem')))}"
           f"</title><style>{style}</style></head><body>{''.join(parts)}</body></html>\n")
    out = folder / "report.html"
    tmp = folder / f".report.html.tmp-{os.getpid()}"
    tmp.write_text(doc)
    os.replace(tmp, out)
    return out


def _summary_table(rows: list[dict], methods: list[str]) -> str:
    counts = {m: Counter(r.get("outcome") for r in rows if r.get("method") == m) for m in methods}
    outcomes = [o for o in OUTCOME_COLORS if any(o in c for c in counts.values())]
    outcomes += sorted({o for c in counts.values() for o in c} - set(outcomes) - {None})
    head = "".join(f"<th>{html.escape(str(o))}</th>" for o in outcomes)
    body = "".join(f"<tr><td>{html.escape(m)}</td>" + "".join(f"<td>{counts[m].get(o, 0)}</td>" for o in outcomes)
                   + "</tr>" for m in methods)
    return f"<h2>Outcomes</h2><table><tr><th>method</th>{head}</tr>{body}</table>"


def _boundary_table(grids: dict, params: list[str]) -> str:
    px, py = params[0], params[1]
    head = (f"<tr><th>method</th><th>{html.escape(py)}</th><th>largest {html.escape(px)} with success</th>"
            f"<th>success at every {html.escape(px)} up to</th><th>largest {html.escape(px)} reaching the "
            f"grapple points (collision or not)</th></tr>")
    body = []
    for m, g in grids.items():
        for (y, largest, upto), (_, reached, _) in zip(boundary(g), boundary(g, "captured")):
            body.append(f"<tr><td>{html.escape(m)}</td><td>{_fmt(y, '{:g}')}</td><td>{_fmt(largest, '{:g}')}</td>"
                        f"<td>{_fmt(upto, '{:g}')}</td><td>{_fmt(reached, '{:g}')}</td></tr>")
    return f"<table>{head}{''.join(body)}</table>"


def _rows_table(rows: list[dict], params: list[str]) -> str:
    head = "".join(f"<th>{html.escape(p)}</th>" for p in params) + "<th>method</th>" + "".join(
        f"<th>{html.escape(h)}</th>" for _, h, _ in ROW_COLUMNS) + "<th>message</th>"
    body = []
    for r in sorted(rows, key=lambda r: (r.get("method") or "",
                                         *[(r.get(f"param.{p}") is None, r.get(f"param.{p}")) for p in params])):
        color = OUTCOME_COLORS.get(r.get("outcome"), "#999999")
        cells = "".join(f"<td>{_fmt(r.get(f'param.{p}'), '{:g}')}</td>" for p in params)
        cells += f"<td>{html.escape(str(r.get('method')))}</td>"
        cells += "".join(f"<td>{_fmt(r.get(c), f)}</td>" for c, _, f in ROW_COLUMNS)
        cells += f"<td>{_fmt(r.get('message'), None)}</td>"
        body.append(f"<tr style='border-left:6px solid {color}'>{cells}</tr>")
    return f"<h2>Every cell</h2><table><tr>{head}</tr>{''.join(body)}</table>"
