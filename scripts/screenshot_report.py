"""Render a results folder's report.html in headless Chromium and save a screenshot.

Usage::

    python scripts/screenshot_report.py results/spinning [--out report.png] [--height 6000]

It needs Debian's ``chromium`` package (``apt-get install chromium``) or any ``chromium`` /
``chromium-browser`` / ``google-chrome`` on PATH. It exits with 2 and one line if the report or the
browser is missing, and with 1 if the browser writes no image.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="results folder with report.html")
    ap.add_argument("--out", help="PNG to write (default RESULTS/report.png)")
    ap.add_argument("--width", type=int, default=1400)
    ap.add_argument("--height", type=int, default=6000)
    args = ap.parse_args(argv)
    html = Path(args.results) / "report.html"
    if not html.is_file():
        print(f"screenshot: no report at {html}", file=sys.stderr)
        return 2
    browser = next((b for b in BROWSERS if shutil.which(b)), None)
    if browser is None:
        print("screenshot: no chromium on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else html.with_name("report.png")
    out.unlink(missing_ok=True)
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--window-size={args.width},{args.height}", f"--screenshot={out.resolve()}", html.resolve().as_uri()]
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120, check=False)
    if not out.is_file() or out.stat().st_size == 0:
        print(f"screenshot: {browser} wrote no image", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
