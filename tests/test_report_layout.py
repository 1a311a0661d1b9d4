"""The report reads well: self-contained (figures as data URIs, the 3-D view's script inline),
figures in rows by aspect and shown near their drawn size, a readable |ω_base| envelope, overlaid
runs that stay apart, 3-D views of spatial robots, and a screenshot of the whole page."""

from __future__ import annotations

import base64
import json
import re
import shutil
import struct
from types import SimpleNamespace

import numpy as np
import pytest

from rlocp.dynamics.numeric import NumericModel
from rlocp import load_problem
from rlocp.report import figures, write_report
from rlocp.report.geometry import arm_points, base_outline, target_outline
from rlocp.report.html import CONTENT_WIDTH, GAP, MAX_ZOOM
from rlocp.report.view3d import write_view
from rlocp.simulation import compute_metrics, null_space_joint_plan, simulate

from conftest import PROBLEMS


@pytest.fixture(scope="module")
def stationary_run():
    problem = load_problem(PROBLEMS / "stationary.py")
    plan = null_space_joint_plan(problem, 6.0, 31, scale=0.6)
    return problem, plan, simulate(problem, plan, problem.simulation)


@pytest.fixture(scope="module")
def report(stationary_run, tmp_path_factory):
    """A results folder of two runs with every figure, the 3-D view and the report."""
    problem, plan, sim = stationary_run
    folder = tmp_path_factory.mktemp("results")
    names = ("first", "second")
    for name in names:
        sub = folder / name
        m = compute_metrics(problem, plan, sim, wall_time=0.0)
        sub.mkdir()
        (sub / "metrics.json").write_text(json.dumps(m, default=float))
        figures.write_figures(sub, problem, plan, sim, label=name)
    figures.write_comparison_figures(folder / "comparison", [(n, problem, plan, sim) for n in names])
    write_view(folder / "comparison" / "view3d.json", problem, [(n, sim) for n in names], frames=20)
    (folder / "run.json").write_text(json.dumps({"problem": problem.name, "methods": list(names)}))
    html, _ = write_report(folder)
    return folder, html.read_text(encoding="utf-8")


def _images(text: str) -> list[tuple[str, int | None, bytes]]:
    """(mime, display width in px or None, data) of every <img> of the page."""
    out = []
    for tag in re.findall(r"<img\b[^>]*>", text):
        src = re.search(r'src="([^"]*)"', tag).group(1)
        width = re.search(r"width:\s*(\d+)px", tag)
        m = re.match(r"data:(image/\w+);base64,(.*)", src)
        assert m, f"an image is not embedded: {src[:80]}"
        out.append((m.group(1), int(width.group(1)) if width else None, base64.b64decode(m.group(2))))
    return out


def _pixel_size(data: bytes) -> tuple[int, int]:
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return struct.unpack(">II", data[16:24])
    return struct.unpack("<HH", data[6:10])


def test_report_is_self_contained(report):
    _, text = report
    assert not re.search(r'<a\s[^>]*href="(?!#|https?:)', text), "the report links a local file"
    assert not re.search(r'src="(?!data:)', text)
    mimes = [mime for mime, _, _ in _images(text)]
    assert set(mimes) == {"image/png"}, "no GIF animation: the 3-D view shows the motion"
    assert not re.search(r"<script\b[^>]*\bsrc=", text), "a script is loaded from elsewhere"
    assert "new MeshCat.Viewer" in text and 'id="view3d-data"' in text


def test_figures_are_shown_near_their_drawn_size(report):
    """Every image has a display width within [0.75, MAX_ZOOM] of its pixel width, so the fonts
    are shown at about the size they were drawn (at 48 % width they were shown at 0.5 and less)."""
    _, text = report
    for mime, width, data in _images(text):
        assert width is not None, "an image without a laid-out width"
        w, _ = _pixel_size(data)
        assert 0.75 <= width / w <= MAX_ZOOM + 1e-9, (mime, width, w)


def test_square_figures_share_a_row_and_rows_fill_the_width(report):
    _, text = report
    rows = re.findall(r'<div class="row">(.*?)</div>', text)
    assert rows
    paired = 0
    for row in rows:
        imgs = _images(row)
        widths = [w for _, w, _ in imgs]
        assert sum(widths) + GAP * (len(widths) - 1) <= CONTENT_WIDTH
        heights = {round(w * _pixel_size(d)[1] / _pixel_size(d)[0]) for _, w, d in imgs}
        assert max(heights) - min(heights) <= 2, "the images of a row share one height"
        zoom = [w / _pixel_size(d)[0] for _, w, d in imgs]
        full = sum(widths) + GAP * (len(widths) - 1) >= 0.8 * CONTENT_WIDTH
        assert full or max(zoom) >= MAX_ZOOM - 0.01, "a row leaves a blank beside it though it could grow"
        paired += len(imgs) == 2 and all(abs(_pixel_size(d)[0] - _pixel_size(d)[1]) < 5 for _, _, d in imgs)
    assert paired == 1, "the two methods' X-Y motions (both square) share a row"


def test_rate_envelope_is_the_window_maximum():
    """A rate that crosses zero in every window (as ocp's does at every piece) is drawn as its
    per-window maximum, not as a band down to the floor."""
    t = np.linspace(0.0, 60.0, 6001)
    w = 1e-5 * np.abs(np.sin(2 * np.pi * t / 0.7)) * (1 + t / 60)
    edges, peak = figures.rate_envelope(t, w, width=0.4)
    assert edges[0] == 0.0 and edges[-1] >= 60.0 and len(peak) == len(edges) - 1
    for k in range(len(peak)):
        inside = (t >= edges[k]) & ((t < edges[k + 1]) | (k == len(peak) - 1))
        assert peak[k] == pytest.approx(w[inside].max(), rel=0, abs=0)
    assert w.min() == 0.0 and peak.min() > 0.5e-5


def test_overlaid_runs_get_distinct_line_styles_and_markers(stationary_run, monkeypatch):
    styles = figures.run_styles(3)
    assert len({s["ls"] for s in styles}) == 3 and len({s["marker"] for s in styles}) == 3
    assert "marker" not in figures.run_styles(1)[0]  # a single run stays a plain line
    problem, plan, sim = stationary_run
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig) or path)
    figures.plot_singularity([("a", problem, plan, sim), ("b", problem, plan, sim)], "unused.png")
    lines = {ln.get_label(): ln for ln in drawn[0].axes[0].get_lines() if ln.get_label() in ("a", "b")}
    assert lines["a"].get_linestyle() != lines["b"].get_linestyle()
    assert lines["a"].get_marker() != lines["b"].get_marker()


@pytest.fixture(scope="module")
def spatial_run():
    """The tumbling box and the dual UR5: a short made-up motion of the joints (no simulation)."""
    problem = load_problem(PROBLEMS / "tumbling.py")
    nm = NumericModel(problem.robot)
    t = np.linspace(0.0, float(problem.T), 5)
    q = np.tile(problem.q0, (len(t), 1))
    q[:, problem.robot.nqb:] += np.outer(np.linspace(0.0, 0.3, len(t)), np.ones(problem.robot.n_phi))
    ee = np.array([nm.ee_poses(qk)[0] for qk in q])
    sim = SimpleNamespace(t=t, q=q, ee_positions=ee)
    plan = SimpleNamespace(failure_time=None)
    return problem, plan, sim


def test_spatial_robots_get_a_3d_view(spatial_run, monkeypatch, tmp_path):
    problem, plan, sim = spatial_run
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig) or path)
    figures.plot_xy_motion([("ocp", problem, plan, sim)], "unused.png")
    fig, ax = drawn[0], drawn[0].axes[0]
    assert ax.name == "3d"
    # legible: a larger panel, one scale on every axis, at most 5 ticks an axis, the target light
    assert tuple(fig.get_size_inches()) >= (7.0, 6.0)
    ranges = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    np.testing.assert_allclose(ax.get_box_aspect() / ax.get_box_aspect().max(), ranges / ranges.max(), rtol=1e-9)
    for axis, (lo, hi) in zip((ax.xaxis, ax.yaxis, ax.zaxis), (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())):
        ticks = [t for t in axis.get_ticklocs() if lo <= t <= hi]
        assert 2 <= len(ticks) <= 5, ticks
    target = [ln for ln in ax.get_lines() if ln.get_zorder() == 0]
    assert target and max(ln.get_alpha() for ln in target) <= 0.6
    # the target is its box: 12 edges, posed by target.pose at T
    assert len(target_outline(problem.target, problem.T)) == 12


def test_tumbling_target_gets_its_angular_velocity_figure(spatial_run, stationary_run, tmp_path):
    problem, plan, sim = spatial_run
    empty = SimpleNamespace(t=np.zeros(0))
    paths = figures.write_comparison_figures(tmp_path / "tumbling", [("x", problem, plan, empty)])
    assert [p.name for p in paths] == [figures.TARGET_FIGURE]
    t, w = figures.target_rates(problem)
    assert np.ptp(w, axis=0).max() > 1e-6  # it nutates
    p, plan, _ = stationary_run
    assert figures.write_comparison_figures(tmp_path / "fixed", [("x", p, plan, empty)]) == []


@pytest.mark.skipif(not any(shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome")),
                    reason="no chromium on PATH")
def test_screenshot_holds_the_whole_page(report, tmp_path):
    """The script measures the page (taller than its first 1000 px window) and shoots all of it."""
    import importlib.util

    from conftest import ROOT
    spec = importlib.util.spec_from_file_location("screenshot_report", ROOT / "scripts" / "screenshot_report.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    folder, _ = report
    browser = next(b for b in mod.BROWSERS if shutil.which(b))
    height = mod.page_height(browser, folder / "report.html", 1400)
    assert height is not None and height > 3000
    out = tmp_path / "shot.png"
    assert mod.main([str(folder), "--out", str(out)]) == 0
    assert _pixel_size(out.read_bytes()) == (1400, height)


def test_only_an_ocp_bound_is_drawn_on_S(stationary_run, monkeypatch):
    """A planner's singularity threshold is on the normalized index: it is not drawn as a bound on S."""
    import dataclasses
    problem, plan, sim = stationary_run
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig) or path)
    for stats in ({"singularity_threshold": 0.01},
                  {"singularity_threshold": 0.5, "gjm_thresholds": [0.05, 0.05], "return_status": "Solve_Succeeded"}):
        runs = [("x", problem, dataclasses.replace(plan, stats=stats), sim)]
        figures.plot_singularity(runs, "unused.png", **figures._ocp_bounds(runs))
    labels = [[ln.get_label() for ln in fig.axes[0].get_lines()] for fig in drawn]
    assert not any(lb.startswith("OCP bound") for lb in labels[0])
    assert "OCP bound 0.5 (held at the nodes)" in labels[1]
