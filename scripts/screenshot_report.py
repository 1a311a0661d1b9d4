"""Render a results folder's report.html in headless Chromium and save a full-page screenshot.

Usage::

    python scripts/screenshot_report.py results/spinning [--out report.png] [--width 1400] [--height H]

The page height is measured first (Chromium loads a copy of the report with a one-line script that
records ``document.documentElement.scrollHeight`` in the DOM it dumps), so the screenshot holds the
whole page; ``--height`` overrides the measurement. It needs Debian's ``chromium`` package
(``apt-get install chromium``) or any ``chromium`` / ``chromium-browser`` / ``google-chrome`` on
PATH. It exits with 2 and one line if the report or the browser is missing, and with 1 if the
browser writes no image or the height cannot be measured.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
# --enable-unsafe-swiftshader: software WebGL for the 3-D view, which newer Chromium no longer falls back to
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--enable-unsafe-swiftshader")
#: Appended to a copy of the report: writes the page height into the DOM once everything is laid out.
MEASURE = ("<script>window.addEventListener('load', function () {"
           "document.body.setAttribute('data-page-height', document.documentElement.scrollHeight);});</script>")


def page_height(browser: str, html: Path, width: int) -> int | None:
    """Height of the laid-out report at ``width`` px, or None if Chromium does not report it."""
    text = html.read_text(encoding="utf-8")
    text = text.replace("</body>", MEASURE + "</body>") if "</body>" in text else text + MEASURE
    with tempfile.TemporaryDirectory(prefix="rlocp-screenshot-") as tmp:
        probe = Path(tmp) / "report.html"  # the report is self-contained, so it renders anywhere
        probe.write_text(text, encoding="utf-8")
        # a first window of the real width: the layout (and so the height) depends on it
        cmd = [browser, *FLAGS, f"--window-size={width},1000", "--virtual-time-budget=5000", "--dump-dom",
               probe.as_uri()]
        dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False).stdout
    match = re.search(r'data-page-height="(\d+)"', dom)
    return int(match.group(1)) if match else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="results folder with report.html")
    ap.add_argument("--out", help="PNG to write (default RESULTS/report.png)")
    ap.add_argument("--width", type=int, default=1400, help="window width, px")
    ap.add_argument("--height", type=int, default=None, help="window height, px (default: the page's)")
    args = ap.parse_args(argv)
    html = Path(args.results) / "report.html"
    if not html.is_file():
        print(f"screenshot: no report at {html}", file=sys.stderr)
        return 2
    browser = next((b for b in BROWSERS if shutil.which(b)), None)
    if browser is None:
        print("screenshot: no chromium on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    height = args.height or page_height(browser, html, args.width)
    if height is None:
        print(f"screenshot: {browser} did not report the page height (pass --height)", file=sys.stderr)
        return 1
    out = Path(args.out) if args.out else html.with_name("report.png")
    out.unlink(missing_ok=True)
    cmd = [browser, *FLAGS, f"--window-size={args.width},{height}", f"--screenshot={out.resolve()}",
           html.resolve().as_uri()]
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=180, check=False)
    if not out.is_file() or out.stat().st_size == 0:
        print(f"screenshot: {browser} wrote no image", file=sys.stderr)
        return 1
    print(f"wrote {out} ({args.width} x {height} px, the whole page)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
