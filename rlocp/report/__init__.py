"""Reports of stored results: the verdict (:mod:`rlocp.report.verdict`), paper-style figures
(:mod:`rlocp.report.figures`), what they draw (:mod:`rlocp.report.geometry`: links, base, the
target's outline, the scene's bounds), the 3-D view (:mod:`rlocp.report.view3d`) and the
HTML/Markdown report (:mod:`rlocp.report.html`).

Nothing here solves or simulates; everything reads results. matplotlib is imported inside the
functions that draw.
"""

from rlocp.report.html import COLUMNS, load_results, render_html, render_markdown, write_report
from rlocp.report.verdict import judge, judge_runs, verdict_lines

__all__ = ["COLUMNS", "load_results", "render_html", "render_markdown", "write_report", "judge", "judge_runs",
           "verdict_lines"]
