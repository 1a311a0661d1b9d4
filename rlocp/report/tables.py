"""The report's tables as rows of strings: the metrics, the time of each method, the OCP solver
statistics and the problem's parameters; and their Markdown form (``|`` escaped in every cell).

:mod:`rlocp.report.html` lays them out as HTML; nothing here reads files.
"""

from __future__ import annotations

import json
from typing import Mapping, Sequence

from rlocp.results import SolverStats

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
    ("min_singularity_index", "min S (raw)", "{:.4g}"),
    ("max_joint_torque", "max |τ| (N·m)", "{:.3g}"),
    ("min_target_clearance", "min clearance (m)", "{:+.4f}"),
    ("max_joint_limit_violation", "beyond joint limits (rad)", "{:.2e}"),
    ("energy", "energy ∫‖τ‖² dt", "{:.4g}"),
    ("wall_time", "time (s)", "{:.2f}"),
)

#: Mark of each row class in report.md, which has no colours (the HTML colours the rows).
ROW_MARKS = {"ok": "✅", "collision": "⚠️", "fail": "❌"}


def format_value(key: str, value, fmt: str | None) -> str:
    """Format one metrics value for the table (``FAILED`` / ``ok`` for success, ``—`` for None)."""
    if key == "success":
        return "ok" if value else "FAILED"
    if value is None:
        return "—"
    if fmt is None or isinstance(value, (str, bool)):
        return str(value)
    return fmt.format(value)


def row_class(metrics: dict) -> str:
    """Row class of a method: ``ok`` (captured, collision-free), ``collision`` (captured but a link
    entered the target, status ``collision``) or ``fail``."""
    if metrics.get("success"):
        return "ok"
    return "collision" if metrics.get("status") == "collision" else "fail"


def table_cells(metrics: dict) -> list[str]:
    """The metrics table's cells of one method, in :data:`COLUMNS` order; the success column says
    ``ok``, ``COLLISION`` (captured, but a link entered the target) or ``FAILED``, as the summary
    line does."""
    outcome = {"ok": "ok", "collision": "COLLISION", "fail": "FAILED"}[row_class(metrics)]
    return [outcome if k == "success" else format_value(k, metrics.get(k), f) for k, _, f in COLUMNS]


#: Headers of the time table (:func:`time_cells`).
TIME_HEADERS = ("build and compile (s)", "solve (s)", "guess and other (s)", "plan total (s)", "simulate (s)")


def time_cells(metrics: Mapping, solver: SolverStats | None) -> list[str]:
    """A method's time split into build (the NLP's template and its C compile: one-off, cached),
    Ipopt's solve, the rest of its planning (the guess, a warm start or grid continuation run
    for it, the heuristics' planning) and the simulation, s.

    The build is ``t_solver_build`` + ``t_template`` of an OCP's statistics (its final grid) and
    of each coarser solve of its grid continuation (the ``continuation`` records); those solves'
    Ipopt time counts as "other". A heuristic has no build and no Ipopt solve: its whole planning
    time is "other".
    """
    wall = metrics.get("wall_time")
    st = solver if solver is not None and solver.nlp else None
    build = solve = None
    if st is not None:
        build = sum((r.get("t_solver_build") or 0.0) + (r.get("t_template") or 0.0) for r in st.continuation or [])
        build += (st.t_solver_build or 0.0) + (st.t_template or 0.0)
        solve = st.t_solve
    other = wall - (build or 0.0) - (solve or 0.0) if wall is not None else None
    fmt = lambda x: "—" if x is None else f"{x:.2f}"  # noqa: E731
    return [fmt(build), fmt(solve), fmt(other), fmt(wall), fmt(metrics.get("sim_wall_time"))]


def _share(st: SolverStats) -> str:
    t = st.t_solve or 0.0
    return f"{100 * (st.evaluations or {}).get('t_wall_nlp_hess_l', 0.0) / t:.0f} %" if t > 0 else "—"


def _or(value, default):
    return default if value is None else value


def _restarts(st) -> str:
    """The multi-start's spread after the objective (``stats.restarts``), or ""."""
    r = st.restarts
    if not r:
        return ""
    return f" (multi-start: {r['feasible']} of {r['starts']} feasible, {r['distinct']} distinct optima)"


#: Columns of the OCP solver table: header and a formatter of a :class:`SolverStats`.
SOLVER_COLUMNS = (
    ("Ipopt status", lambda st: str(st.return_status)),
    ("N", lambda st: str(_or(st.N, "—"))),
    ("iterations", lambda st: str(st.iterations)),
    ("solve (s)", lambda st: f"{_or(st.t_solve, 0.0):.2f}"),
    ("s / iteration", lambda st: f"{_or(st.t_solve, 0.0) / max(st.iterations or 1, 1):.3f}"),
    ("Hessian share", _share),
    ("guess (s)", lambda st: f"{_or(st.t_guess, 0.0):.2f}"),
    ("max constraint violation", lambda st: f"{_or(st.constraint_violation, float('nan')):.1e}"),
    ("objective", lambda st: f"{_or(st.objective, float('nan')):.6g}" + _restarts(st)),
    ("started from", lambda st: str(st.warm_start) + (f" ({st.warm_start_note})" if st.warm_start_note else "")),
)


def _scalar(value) -> str:
    """One table cell: numbers to 6 significant digits, lists of them in parentheses (nested as
    needed), strings as they are, anything else as compact JSON."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float, list, tuple)) and not isinstance(v, bool)
                                                for v in value):
        return "(" + ", ".join(_scalar(v) for v in value) + ")"
    if isinstance(value, (dict, list, tuple)):
        return json.dumps(value, separators=(", ", ": "), default=str)
    return str(value)


def flat_rows(obj, prefix: str = "", depth: int = 2) -> list[tuple[str, str]]:
    """A nested mapping as (dotted key, value) rows: nested mappings opened up to ``depth``
    levels, lists of numbers on one line (``(0.1, 0.2)``), anything deeper as compact JSON."""
    rows = []
    if isinstance(obj, Mapping) and depth >= 0:
        for k, v in obj.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if isinstance(v, Mapping) and v and depth > 0:
                rows += flat_rows(v, key, depth - 1)
            else:
                rows.append((key, _scalar(v)))
    else:
        rows.append((prefix, _scalar(obj)))
    return rows


def md_cell(text: str) -> str:
    """A Markdown table cell: ``|`` escaped, line breaks as spaces."""
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def md_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """The lines of a Markdown (GFM) table, every cell escaped by :func:`md_cell`."""
    out = ["| " + " | ".join(md_cell(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(md_cell(c) for c in row) + " |" for row in rows]
    return out
