"""The Monte Carlo report: open- and closed-loop execution side by side on the same draws.

:func:`summarize` reads only the table (``DIR/table``, written by
:func:`rlocp.closedloop.montecarlo.run_montecarlo`) and ``DIR/montecarlo.json``; it never runs
anything, so the report can be regenerated. :func:`write_report` writes ``DIR/report.md``, its
figures ``DIR/montecarlo.png`` and ``DIR/summary.json``. docs/closed-loop.md explains how to read it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from rlocp.closedloop.montecarlo import MODES
from rlocp.store.table import read_rows

#: The issue's base-rate bound, rad/s: a run "keeps the base" when its max |ω_base| is at most this.
BASE_RATE_BOUND = 1e-4

#: Bin edges of the replan-time histogram, s.
REPLAN_BINS = (0.0, 0.025, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6, float("inf"))


def _pct(x: list, q: float):
    x = [v for v in x if v is not None and np.isfinite(v)]
    return float(np.percentile(x, q)) if x else None


def summarize(out) -> dict:
    """The figures of a Monte Carlo folder, per mode and paired by seed (see the module docstring)."""
    out = Path(out)
    rows = read_rows(out / "table")
    meta = json.loads((out / "montecarlo.json").read_text()) if (out / "montecarlo.json").exists() else {}
    by = {m: {int(r["param.seed"]): r for r in rows if r.get("method") == m} for m in MODES}
    seeds = sorted(set(by[MODES[0]]) & set(by[MODES[1]]))
    summary = {"problem": meta.get("problem"), "method": meta.get("method"), "settings": meta.get("settings"),
               "runs": len(seeds), "modes": {}}
    for mode in MODES:
        rs = [by[mode][s] for s in seeds]
        n = max(len(rs), 1)
        wb = [r.get("max_base_angular_velocity") for r in rs]
        pos = [r.get("terminal_position_error") for r in rs]
        walls = [w for r in rs for w in (r.get("replan_walls") or [])]
        summary["modes"][mode] = {
            "success_rate": sum(bool(r.get("success")) for r in rs) / n,
            "captured_rate": sum(bool(r.get("captured")) for r in rs) / n,
            "base_rate_ok_rate": sum(w is not None and w <= BASE_RATE_BOUND for w in wb) / n,
            "outcomes": {o: sum(r.get("outcome") == o for r in rs) for o in sorted({str(r.get("outcome")) for r in rs})},
            "max_base_angular_velocity": {"median": _pct(wb, 50), "p95": _pct(wb, 95), "max": _pct(wb, 100)},
            "terminal_position_error": {"median": _pct(pos, 50), "p95": _pct(pos, 95), "max": _pct(pos, 100)},
            "replans": sum(int(r.get("replans") or 0) for r in rs),
            "deadline_misses": sum(int(r.get("deadline_misses") or 0) for r in rs),
            "replans_failed": sum(int(r.get("replans_failed") or 0) for r in rs),
            "replan_time": {"median": _pct(walls, 50), "p95": _pct(walls, 95), "max": _pct(walls, 100),
                            "count": len(walls),
                            "histogram": [int(c) for c in np.histogram(walls, bins=np.array(REPLAN_BINS))[0]]},
        }
    cap = {m: {s for s in seeds if by[m][s].get("captured")} for m in MODES}
    summary["paired"] = {"captured_closed_not_open": len(cap["closed-loop"] - cap["open-loop"]),
                         "captured_open_not_closed": len(cap["open-loop"] - cap["closed-loop"])}
    return summary


def _fmt(x, spec=".2e"):
    return "—" if x is None else format(x, spec)


def write_report(out) -> Path:
    """Write ``report.md``, ``summary.json`` and ``montecarlo.png`` in ``out``; return the report's path."""
    out = Path(out)
    s = summarize(out)
    lines = [f"# Monte Carlo: {s['runs']} runs of {s['problem']} ({s['method']})", "",
             "Open- and closed-loop execution on the same draws (docs/closed-loop.md).", "",
             "| | open loop | closed loop |", "|---|---|---|"]
    mo, mc = s["modes"]["open-loop"], s["modes"]["closed-loop"]
    for label, f in (("success (captured, no collision)", lambda m: f"{m['success_rate']:.1%}"),
                     ("captured (within the tolerances)", lambda m: f"{m['captured_rate']:.1%}"),
                     (f"max abs ω_base ≤ {BASE_RATE_BOUND:g} rad/s", lambda m: f"{m['base_rate_ok_rate']:.1%}"),
                     ("max abs ω_base median / p95 / max, rad/s", lambda m: " / ".join(_fmt(m["max_base_angular_velocity"][k]) for k in ("median", "p95", "max"))),
                     ("miss distance median / p95 / max, m", lambda m: " / ".join(_fmt(m["terminal_position_error"][k]) for k in ("median", "p95", "max"))),
                     ("outcomes", lambda m: ", ".join(f"{k} {v}" for k, v in m["outcomes"].items())),
                     ("replans applied / deadline misses / failed", lambda m: f"{m['replans']} / {m['deadline_misses']} / {m['replans_failed']}"),
                     ("replan time median / p95 / max, s", lambda m: " / ".join(_fmt(m["replan_time"][k], ".3f") for k in ("median", "p95", "max")))):
        lines.append(f"| {label} | {f(mo)} | {f(mc)} |")
    p = s["paired"]
    lines += ["", f"Same draws: {p['captured_closed_not_open']} runs captured closed loop but not open loop, "
                  f"{p['captured_open_not_closed']} the other way round.", "",
              "Replan times (closed loop, every estimate that was not skipped):", "", "| bin, s | count |", "|---|---|"]
    edges = REPLAN_BINS
    for i, c in enumerate(mc["replan_time"]["histogram"]):
        lines.append(f"| {edges[i]:g}–{edges[i + 1]:g} | {c} |")
    report = out / "report.md"
    for path, text in ((report, "\n".join(lines) + "\n"), (out / "summary.json", json.dumps(s, indent=1))):
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    _figure(out, s)
    return report


def _figure(out: Path, s: dict) -> None:
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    rows = read_rows(out / "table")
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
    for mode in MODES:
        rs = [r for r in rows if r.get("method") == mode]
        for a, key in ((ax[0], "terminal_position_error"), (ax[1], "max_base_angular_velocity")):
            x = np.array([r.get(key) for r in rs if r.get(key) is not None and np.isfinite(r.get(key))])
            if x.size:
                a.hist(np.log10(np.maximum(x, 1e-16)), bins=20, alpha=0.6, label=mode)
    walls = [w for r in rows if r.get("method") == "closed-loop" for w in (r.get("replan_walls") or [])]
    if walls:
        ax[2].hist(walls, bins=30)
    ax[0].set_xlabel("log10 miss distance at T, m")
    ax[1].set_xlabel("log10 max |ω_base|, rad/s")
    ax[2].set_xlabel("replan time, s")
    ax[0].legend()
    fig.tight_layout()
    tmp = out / ".montecarlo.png.tmp.png"
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, out / "montecarlo.png")
