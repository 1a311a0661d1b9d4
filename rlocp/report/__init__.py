"""Reports of stored results: paper-style figures (:mod:`rlocp.report.figures`), the animation
(:mod:`rlocp.report.animation`), what both draw (:mod:`rlocp.report.geometry`: links, base, the
target's outline, the scene's bounds) and the HTML/Markdown report (:mod:`rlocp.report.html`).

Nothing here solves or simulates; everything reads results. matplotlib is imported inside the
functions that draw.
"""
