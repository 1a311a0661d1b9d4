"""The report answers "which plan, and why": the verdict's rule (on constructed metric sets and on
the shipped spinning problem), report.md's tables as a Markdown parser reads them, overlays that a
failed method does not squash, the page's weight, and the 3-D view loading in headless Chromium."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from rlocp import SolverStats, load_problem, runner, store
from rlocp.ocp import BuildSettings, OcpReducedSettings, OcpSettings
from rlocp.report import figures, judge
from rlocp.report.html import verdict_of
from rlocp.report.verdict import BOUND_RTOL

from conftest import PROBLEMS

BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)


# --- the rule on constructed metric sets ---------------------------------------------------------
def _entry(name, energy, captured=True, clearance=0.05, S=None, ocp=False, status="success", failure_time=None):
    """One method's stored evidence: a 10 s simulation whose S is ``S`` (array) or 5 throughout."""
    t = np.linspace(0.0, 10.0, 101)
    S = np.full_like(t, 5.0) if S is None else np.asarray(S, dtype=float)
    metrics = {"captured": captured, "collision_free": clearance >= 0, "min_target_clearance": clearance,
               "energy": energy, "status": status if captured else (status if status != "success" else "missed"),
               "failure_time": failure_time, "success": captured and clearance >= 0}
    solver = {"return_status": "Solve_Succeeded", "N": 10, "singularity_threshold": 1.0} if ocp else None
    sim = {"t": t, "singularity_index": S, "gjm_index": np.ones((t.size, 2)), "target_clearance": np.full_like(t, clearance)}
    plan = {"t": t, "singularity_index": S}
    return {"name": name, "metrics": metrics, "solver": solver, "sim": sim, "plan": plan}


def test_rule_ranks_by_class_then_energy():
    """A collision or a failed capture loses to any clean capture whatever its energy; among clean
    captures the lower energy wins, and the margin is the runner-up's extra energy."""
    v = judge([_entry("cheap-collision", 0.1, clearance=-0.01), _entry("missed", 0.01, captured=False),
               _entry("clean-b", 2.2, ocp=True), _entry("clean-a", 2.0)])
    assert v["ranking"] == ["clean-a", "clean-b", "cheap-collision", "missed"]
    assert v["recommended"] == "clean-a" and v["meets_every_criterion"]
    assert v["runner_up"] == "clean-b" and math.isclose(v["energy_margin_percent"], 10.0)
    assert "10 %" in v["reasons"]["clean-b"] and "enters the target by 0.01 m" in v["reasons"]["cheap-collision"]
    assert v["classes"] == {"clean-a": 0, "clean-b": 0, "cheap-collision": 2, "missed": 3}


def test_a_bound_broken_between_the_nodes_demotes_a_plan():
    """The OCP's bound on S (1.0 here) applies to every plan over the whole simulation: a plan that
    dips below it between the nodes (S = 1 at the 11 nodes, 0.5 in between) loses to a clean one
    of higher energy, and its reason says where."""
    t = np.linspace(0.0, 10.0, 101)
    dip = np.where(np.isclose(t % 1.0, 0.0) | np.isclose(t % 1.0, 1.0), 1.0, 0.5)
    v = judge([_entry("dips", 1.0, S=dip, ocp=True), _entry("clean", 3.0)])
    assert v["recommended"] == "clean" and v["classes"]["dips"] == 1
    assert "between the OCP's nodes" in v["reasons"]["dips"] and "below the bound 1" in v["reasons"]["dips"]
    # alone, it is recommended with the caveat, not as meeting every criterion
    alone = judge([_entry("dips", 1.0, S=dip, ocp=True), _entry("crash", 0.5, clearance=-0.1)])
    assert alone["recommended"] == "dips" and not alone["meets_every_criterion"]
    assert alone["headline"].startswith("Recommended with a caveat: dips")
    # within the relative slack the bound holds
    held = judge([_entry("edge", 1.0, S=np.full(101, 1.0 - 0.5 * BOUND_RTOL), ocp=True)])
    assert held["meets_every_criterion"]


def test_no_plan_is_recommended_without_a_clean_capture():
    v = judge([_entry("crash", 0.5, clearance=-0.1),
               _entry("singular", 0.2, captured=False, status="singular", failure_time=4.2)])
    assert v["recommended"] is None and v["ranking"][0] == "crash"
    assert "No plan is recommended" in v["headline"]
    assert "singular at t = 4.20 s" in v["reasons"]["singular"]


# --- the shipped spinning problem ----------------------------------------------------------------
@pytest.fixture(scope="module")
def spinning(tmp_path_factory):
    """problems/spinning.py with its default methods (task-level, strategy A, ocp-reduced, ocp), the
    OCPs at N = 10 without the C compile, solved and written as `rlocp solve` does."""
    base = load_problem(PROBLEMS / "spinning.py")
    interpreted = BuildSettings(compiled=False)
    problem = replace(base, methods=base.methods + (OcpReducedSettings(N=10, substeps=2, build=interpreted),
                                                    OcpSettings(N=10, substeps=2, build=interpreted)))
    out = tmp_path_factory.mktemp("spinning") / "out"
    runner.solve(PROBLEMS / "spinning.py", problem, runner.default_methods(problem), out, log=lambda s: None)
    return out


def test_verdict_on_spinning_follows_the_stated_rule(spinning):
    """run.json's verdict is the rule applied to the stored files (classes re-derived here from
    metrics.json and sim.npz), and the report shows it first."""
    run = store.read_run(spinning)
    v = run["verdict"]
    assert v == json.loads(json.dumps(verdict_of({"run": {**run, "verdict": None},
                                                  "methods": store.load_results(spinning)["methods"],
                                                  "folder": spinning})))
    bound = max(json.loads((spinning / m / "solver.json").read_text()).get("singularity_threshold") or 0
                for m in ("ocp-reduced", "ocp"))
    classes = {}
    for name in run["methods"]:
        m = json.loads((spinning / name / "metrics.json").read_text())
        S = store.read_arrays(spinning, name, "sim")["singularity_index"]
        classes[name] = (3 if not m["captured"] else 2 if m["min_target_clearance"] < 0
                         else 1 if S.size and S.min() < bound * (1 - BOUND_RTOL) else 0)
    assert v["classes"] == classes
    energy = {n: json.loads((spinning / n / "metrics.json").read_text())["energy"] for n in run["methods"]}
    best = min(classes.values())
    expected = min((n for n in classes if classes[n] == best), key=energy.get) if best <= 1 else None
    assert v["recommended"] == expected
    assert classes["task-level"] == 3 and classes["strategy-a"] == 2  # singular; collision (IV-A)
    assert set(v["reasons"]) == set(run["methods"])
    html = (spinning / "report.html").read_text(encoding="utf-8")
    md = (spinning / "report.md").read_text(encoding="utf-8")
    import html as h
    assert html.index("Verdict") < html.index("Comparison") and h.escape(v["headline"]) in html
    assert v["headline"] in md and v["rule"] in md


def _md_tables(text: str) -> list[list[list[str]]]:
    """Every table of a Markdown text as rows of cell texts, as markdown-it (GFM tables) parses it."""
    from markdown_it import MarkdownIt
    tokens = MarkdownIt("commonmark").enable("table").parse(text)
    tables, rows, row = [], None, None
    for tok in tokens:
        if tok.type == "table_open":
            rows = []
        elif tok.type == "tr_open":
            row = []
        elif tok.type == "inline" and row is not None:
            row.append(tok.content)
        elif tok.type == "tr_close":
            rows.append(row)
            row = None
        elif tok.type == "table_close":
            tables.append(rows)
    return tables


def test_report_md_tables_parse_with_a_markdown_parser(spinning):
    md = (spinning / "report.md").read_text(encoding="utf-8")
    tables = _md_tables(md)
    assert len(tables) == 3  # the ranking, the comparison, the time
    for rows in tables:
        assert len(rows) > 1 and all(len(r) == len(rows[0]) for r in rows), [len(r) for r in rows]
    header = tables[1][0]
    assert "max |ω_b| (rad/s)" in header and "max |τ| (N·m)" in header
    assert len(tables[1]) == 1 + 4 and len(header) == 1 + 15


def test_spinning_report_weighs_at_most_3_mb(spinning):
    size = (spinning / "report.html").stat().st_size
    assert size <= 3_000_000, f"report.html is {size / 1e6:.2f} MB"
    html = (spinning / "report.html").read_text(encoding="utf-8")
    assert 'src="data:image/gif' not in html
    for section in ("Problem parameters", "Environment"):  # tables, not raw JSON
        body = html.split(f"<h2>{section}</h2>")[1].split("<h2>")[0]
        assert body.startswith("<table") and "<pre>" not in body


# --- overlays with a failed method ---------------------------------------------------------------
def test_a_failed_method_is_clipped_not_squashing_the_others(spinning, monkeypatch):
    """A failed run's torque spike 1000 times the others' is drawn but clipped: the axes hold the
    successful runs' range (with a margin), and a label in its colour gives its peak."""
    problem = load_problem(PROBLEMS / "spinning.py")
    sims = {n: SimpleNamespace(**store.read_arrays(spinning, n, "sim"), success=True) for n in ("ocp", "ocp-reduced")}
    bad = SimpleNamespace(**{**vars(sims["ocp"]), "tau": sims["ocp"].tau * 1000.0})
    ok_plan = SimpleNamespace(success=True, failure_time=None, singularity_index=None, t=np.zeros(0), stats=SolverStats())
    bad_plan = SimpleNamespace(**{**vars(ok_plan), "success": False})
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig) or path)
    runs = [("good", problem, ok_plan, sims["ocp-reduced"]), ("bad", problem, bad_plan, bad)]
    figures.plot_joint_torques(runs, "unused.png")
    good_peak = float(np.abs(sims["ocp-reduced"].tau).max())
    for k, ax in enumerate(drawn[0].axes):
        lo, hi = ax.get_ylim()
        assert hi - lo < 3 * good_peak, "the axes are scaled to the failed run"
        texts = [t.get_text() for t in ax.texts]
        assert any(t.startswith("bad (failed) clipped: peak") for t in texts), texts
        colours = {ln.get_color() for ln in ax.get_lines() if ln.get_label().endswith(" bad")}
        assert len(colours) == 1, "one colour per method, whatever the joint"
    # without the failure flag nothing is clipped: the axes hold the spike
    drawn.clear()
    figures.plot_joint_torques([runs[0], ("bad", problem, ok_plan, bad)], "unused.png")
    assert drawn[0].axes[0].get_ylim()[1] - drawn[0].axes[0].get_ylim()[0] > 100 * good_peak
    assert not drawn[0].axes[0].texts


# --- the 3-D view in a browser -------------------------------------------------------------------
@pytest.mark.skipif(BROWSER is None, reason="no chromium on PATH")
def test_the_3d_view_loads_in_headless_chromium(spinning, tmp_path):
    """The page builds the MeshCat scene from its embedded data (the player marks the body once the
    scene is built) with nothing fetched: it loads from a copy alone in an empty folder, offline."""
    page = tmp_path / "report.html"
    shutil.copy(spinning / "report.html", page)
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--window-size=1200,900",
           "--host-resolver-rules=MAP * ~NOTFOUND", "--virtual-time-budget=3000", "--dump-dom", page.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False).stdout
    ready = re.search(r'data-view3d="ready (\d+) nodes (\d+) plans"', dom)
    assert ready, "the 3-D view did not load"
    view = json.loads((spinning / "comparison" / "view3d.json").read_text())
    assert int(ready.group(1)) == len(view["nodes"]) and int(ready.group(2)) == 4


@pytest.fixture(scope="module")
def spatial_view(tmp_path_factory):
    """A results folder of the dual UR5 (problems/tumbling.py) holding only a made-up motion's
    3-D view and its metrics: what the view needs, without a solve."""
    from rlocp.dynamics.numeric import NumericModel
    from rlocp.report import write_report  # noqa: PLC0415
    from rlocp.report.view3d import write_view
    problem = load_problem(PROBLEMS / "tumbling.py")
    nm = NumericModel(problem.robot)
    t = np.linspace(0.0, float(problem.T), 6)
    q = np.tile(problem.q0, (len(t), 1))
    q[:, problem.robot.nqb:] += np.outer(np.linspace(0.0, 0.3, len(t)), np.ones(problem.robot.n_phi))
    sim = SimpleNamespace(t=t, q=q, ee_positions=np.array([nm.ee_poses(qk)[0] for qk in q]))
    folder = tmp_path_factory.mktemp("spatial")
    (folder / "moved").mkdir()
    (folder / "moved" / "metrics.json").write_text(json.dumps(
        {"success": True, "captured": True, "collision_free": True, "status": "success", "message": "made up",
         "min_target_clearance": 0.1, "energy": 1.0}))
    (folder / "run.json").write_text(json.dumps({"problem": problem.name, "methods": ["moved"]}))
    write_view(folder / "comparison" / "view3d.json", problem, [("moved", sim)])
    write_report(folder)
    return problem, sim, folder


def test_the_spatial_view_draws_the_urdf_meshes_at_their_frames(spatial_view):
    """The UR5's meshes (its collision STL files: the visual COLLADA ones are 6.5 MB) are posed at
    their links' frames in every stored frame, and the target at target.pose."""
    import pinocchio as pin
    from rlocp.report.view3d import urdf_meshes
    problem, sim, folder = spatial_view
    meshes = urdf_meshes(problem.robot)
    assert len(meshes) == 2 * 7 and all(p.suffix == ".stl" and p.is_file() for *_, p in meshes)
    view = json.loads((folder / "comparison" / "view3d.json").read_text())
    assert view["meshes"] == "urdf" and len(view["nodes"]) == 1 + 2 + 1 + 14 + 2
    import base64
    raw = np.frombuffer(base64.b64decode(view["plans"][0]["data"]), dtype="<i2").reshape(len(sim.t), -1, 7) / 32767
    poses = np.concatenate([np.asarray(view["center"]) + view["half"] * raw[:, :, :3], raw[:, :, 3:]], axis=2)
    atol = 1e-4 * view["half"]
    assert len(view["clones"]) == 7, "the second arm's meshes are copies of the first's"
    model, data = problem.robot.model, problem.robot.model.createData()
    for i in (0, len(sim.t) - 1):
        pin.framesForwardKinematics(model, data, sim.q[i])
        for j, (_, frame, _, _) in enumerate(meshes):
            np.testing.assert_allclose(poses[i, 4 + j, :3], data.oMf[model.getFrameId(frame)].translation, atol=atol)
        c, _ = problem.target.pose(sim.t[i])
        np.testing.assert_allclose(poses[i, 0, :3], c, atol=atol)


@pytest.mark.skipif(BROWSER is None, reason="no chromium on PATH")
def test_the_spatial_view_loads_its_meshes_in_headless_chromium(spatial_view):
    _, _, folder = spatial_view
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--window-size=1200,900", "--host-resolver-rules=MAP * ~NOTFOUND", "--virtual-time-budget=3000",
           "--dump-dom", (folder / "report.html").as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False).stdout
    assert re.search(r'data-view3d="ready 20 nodes 1 plans"', dom), "the 3-D view did not load"
