"""Self-contained comparison report (``report.html`` and ``report.md``) from stored results.

The report reads only what ``rlocp solve`` wrote: ``run.json``, each ``<method>/metrics.json``,
``solver.json``, the PNG figures and the 3-D view, all embedded in the page (images as base64
data URIs; the page needs no other file). It never solves anything, so ``rlocp report DIR`` regenerates it at any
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
from rlocp.report.tables import (COLUMNS, ROW_MARKS, SOLVER_COLUMNS, TIME_HEADERS, flat_rows, format_value,  # noqa: F401
                                 md_table, row_class, table_cells, time_cells)

#: Width of the report's content, px (a 1400 px window less the page margins).
CONTENT_WIDTH = 1320
#: Largest summed aspect (width / height) of the images in one row.
ROW_ASPECT = 2.6
#: Largest enlargement of an image beyond its own pixel size.
MAX_ZOOM = 1.3
#: Space between the images of a row, px.
GAP = 8

#: Largest size of an embedded PNG before it is reduced to a 256-colour palette, bytes.
PALETTE_ABOVE = 20_000

#: What the report says about the two singularity indices (the table's S is the raw one).
INDEX_NOTE = ("S is the raw index S(H̃bh^d) of eq. (14): the OCPs bound it (at their grid nodes) and the "
              "table's min S is it. The heuristics (task-level, strategies A–C) stop on the normalized "
              "index s = (S(H^d)/S(H))^(1/na) in [0, 1] below its threshold (0.01 by default), so a heuristic "
              "can be called singular at a raw S above the one an OCP plan runs at: the two are on "
              "different scales.")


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


def verdict_of(results: dict) -> dict:
    """The run's verdict: the one ``run.json`` recorded, else :func:`rlocp.report.verdict.judge` of
    the stored files (a folder written before the verdict existed; without a folder, of the
    metrics alone)."""
    if results["run"].get("verdict"):
        return results["run"]["verdict"]
    from rlocp import store  # noqa: PLC0415
    from rlocp.report.verdict import PLAN_KEYS, evidence, judge  # noqa: PLC0415
    folder = results.get("folder")
    entries = []
    for m in results["methods"]:
        sim = plan = None
        if folder is not None and (Path(folder) / m["name"] / store.SIM_FILE).is_file():
            sim = evidence(store.read_arrays(folder, m["name"], "sim"))
            plan = evidence(store.read_arrays(folder, m["name"], "plan"), PLAN_KEYS)
        entries.append({"name": m["name"], "metrics": m["metrics"], "solver": m["solver"], "sim": sim, "plan": plan})
    return judge(entries)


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


def png_bytes(path: Path) -> bytes:
    """A figure's bytes for the page: a PNG above :data:`PALETTE_ABOVE` bytes reduced to a
    256-colour palette (line plots on white lose nothing visible; the files keep full colour)."""
    raw = Path(path).read_bytes()
    if path.suffix.lower() != ".png" or len(raw) <= PALETTE_ABOVE:
        return raw
    import io  # noqa: PLC0415

    from PIL import Image  # noqa: PLC0415  (a dependency of matplotlib)
    with Image.open(io.BytesIO(raw)) as im:
        out = io.BytesIO()
        im.convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT).save(out, format="PNG", optimize=True)
    return out.getvalue() if out.tell() < len(raw) else raw


def _img(path: Path, width: int | None = None) -> str:
    data = base64.b64encode(png_bytes(path)).decode("ascii")
    mime = "image/gif" if path.suffix.lower() == ".gif" else "image/png"
    style = f' style="width: {width}px"' if width else ""
    return f'<img alt="{html.escape(path.stem)}"{style} src="data:{mime};base64,{data}">'


def _gallery(paths) -> str:
    """The images laid out by :func:`layout_rows`, each row a flex box."""
    return "".join('<div class="row">' + "".join(_img(p, w) for p, w in row) + "</div>"
                   for row in layout_rows(paths))


def _verdict_html(v: dict) -> str:
    e = html.escape
    rows = "".join(f'<tr class="c{v["classes"][n]}"><td>{i + 1}</td><th>{e(n)}</th><td>{v["classes"][n]}</td>'
                   f'<td class="why">{e(v["reasons"][n])}</td></tr>' for i, n in enumerate(v["ranking"]))
    runner = (f"<p>Runner-up: <b>{e(v['runner_up'])}</b>; margin: {e(v['margin'])}.</p>"
              if v.get("runner_up") else "")
    return (f'<section id="verdict"><h2>Verdict</h2><p class="headline">{e(v["headline"])}</p>{runner}'
            f'<table id="ranking"><tr><th>rank</th><th>method</th><th>class</th><th>why</th></tr>{rows}</table>'
            f'<p class="rule"><b>Rule.</b> {e(v["rule"])}</p></section>')


def _table(headers, rows, id_: str = "") -> str:
    e = html.escape
    head = "".join(f"<th>{e(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table{f" id={chr(34)}{id_}{chr(34)}" if id_ else ""} class="kv"><tr>{head}</tr>{body}</table>'


def _params(run: dict) -> tuple[list, list]:
    params = flat_rows(run.get("problem_parameters", {}), depth=2)
    env = flat_rows({k: run.get(k) for k in ("environment", "command", "started", "finished", "problem_file",
                                              "problem_sha256") if k in run}, depth=1)
    return params, env


def render_html(results: dict) -> str:
    """The report as one self-contained HTML string (no external resources)."""
    from rlocp import store  # noqa: PLC0415
    from rlocp.report.view3d import view_html  # noqa: PLC0415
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
    times = _table(("method", *TIME_HEADERS), [[m["name"], *time_cells(m["metrics"], m["solver"])] for m in methods],
                   "times")
    reasons = "".join(f"<li><b>{e(m['name'])}</b>: {e(m['metrics']['message'])}</li>" for m in methods)
    folder = results.get("folder")
    comparison = sorted((Path(folder) / store.COMPARISON_FOLDER).glob("*.png"), key=_figure_order) if folder else []
    overlay = f'<h3>All methods overlaid</h3><div class="figs">{_gallery(comparison)}</div>' if comparison else ""
    motions = [p for m in methods for p in m["figures"] if p.name == FIGURE_FILES[0]]
    motion = (f'<h3>Motion of each method</h3><div class="figs">{_gallery(motions)}</div>'
              '<p class="note">Each method\'s own time-series figures are PNG files in its folder '
              '(DIR/&lt;method&gt;/*.png); the overlays above hold the same curves.</p>') if motions else ""
    verdict = verdict_of(results)
    view = view_html(Path(folder) / store.COMPARISON_FOLDER / store.VIEW_FILE if folder else None,
                     verdict.get("recommended"))
    ocps = [m for m in methods if m["solver"] and m["solver"].nlp]
    solvers = _table(("method", *(h for h, _ in SOLVER_COLUMNS)),
                     [[m["name"], *(f(m["solver"]) for _, f in SOLVER_COLUMNS)] for m in ocps], "solvers") if ocps else ""
    solvers += "".join(
        f"<details><summary>{e(m['name'])}: all statistics</summary><pre>{e(json.dumps(m['solver'].to_dict(), indent=2, sort_keys=True))}</pre></details>"
        for m in methods if m["solver"])
    params, env = _params(run)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>rlocp report: {e(run.get('problem', ''))}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #222; max-width: {CONTENT_WIDTH + 40}px; }}
table {{ border-collapse: collapse; font-size: 0.9em; margin: 0.5em 0; }}
td, th {{ border: 1px solid #bbb; padding: 0.3em 0.5em; text-align: right; }}
td.why, table.kv td:first-child {{ text-align: left; }}
tr.fail {{ background: #fde8e8; }} tr.ok {{ background: #e8f6e8; }} tr.collision {{ background: #fff0c2; }}
tr.c3 {{ background: #fde8e8; }} tr.c0 {{ background: #e8f6e8; }} tr.c2 {{ background: #fff0c2; }}
tr.c1 {{ background: #eef3d6; }}
.headline {{ font-size: 1.2em; font-weight: bold; }}
.note, .rule {{ color: #444; font-size: 0.9em; }}
.figs .row {{ display: flex; gap: {GAP}px; margin: {GAP}px 0; align-items: flex-start; }}
.figs img {{ max-width: 100%; height: auto; min-width: 0; border: 1px solid #ddd; box-sizing: border-box; }}
#view3d-controls button {{ margin-right: 0.3em; }}
pre {{ background: #f6f6f6; padding: 0.5em; overflow-x: auto; }}
</style></head><body>
<h1>rlocp report: {e(run.get('problem', ''))}</h1>
{_verdict_html(verdict)}
<h2>Comparison</h2>
<table id="metrics"><tr><th>method</th>{head}</tr>{''.join(rows)}</table>
<p class="note">{e(INDEX_NOTE)}</p>
<h3>Time of each method</h3>{times}
<p class="note">Build and compile: the NLP's template and its C compile (once per robot, grid and settings;
cached, so a second run skips it), a grid continuation's coarser grids included; their Ipopt solves count as the guess.</p>
<h2>Outcome of each method</h2><ul>{reasons}</ul>
<h2>3-D view</h2>{view}
<h2>Figures</h2>{overlay}{motion}
<h2>Solver statistics</h2>{solvers or '<p>No solver statistics (no OCP in this run).</p>'}
<h2>Problem parameters</h2>{_table(("parameter", "value"), params, "parameters")}
<h2>Environment</h2>{_table(("item", "value"), env, "environment")}
</body></html>
"""


def render_markdown(results: dict) -> str:
    """A Markdown summary: the verdict, the comparison and time tables and each method's outcome."""
    run, methods = results["run"], results["methods"]
    v = verdict_of(results)
    lines = [f"# rlocp report: {run.get('problem', '')}", "", "## Verdict", "", f"**{v['headline']}**", ""]
    if v.get("runner_up"):
        lines += [f"Runner-up: **{v['runner_up']}**; margin: {v['margin']}.", ""]
    lines += md_table(("rank", "method", "class", "why"),
                      [(str(i + 1), n, str(v["classes"][n]), v["reasons"][n]) for i, n in enumerate(v["ranking"])])
    lines += ["", f"Rule: {v['rule']}", "", "## Comparison", ""]
    cells = []
    for m in methods:
        met = m["metrics"]
        flag = " ⚠ collision" if (met.get("min_target_clearance") or 0) < 0 else ""
        cells.append([f"{ROW_MARKS[row_class(met)]} {m['name']}{flag}", *table_cells(met)])
    lines += md_table(("method", *(h for _, h, _ in COLUMNS)), cells)
    lines += ["", INDEX_NOTE, "", "## Time of each method", ""]
    lines += md_table(("method", *TIME_HEADERS), [[m["name"], *time_cells(m["metrics"], m["solver"])] for m in methods])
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
