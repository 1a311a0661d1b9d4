"""The interactive 3-D view of a run's plans: a MeshCat scene (three.js) with each plan's motion.

:func:`write_view` runs at solve time (it needs the problem): it writes one JSON file holding the
scene's MeshCat commands (msgpack, base64) and, per plan, the poses of the moving parts at
:data:`FRAMES` times as int16 (position over the scene's half size and quaternion of each node). The report
(:func:`view_html`) embeds that file with MeshCat's own viewer bundle, ``main.min.js`` of the
``meshcat`` package, and a small player (plan selector, play/pause, time slider), so the page
plays the motions offline and loads nothing.

The robot is drawn from the URDF's meshes where the robot records its URDF
(:attr:`rlocp.models.robot.Robot.urdf`) and the meshes are small enough (:data:`MESH_BUDGET`;
otherwise the collision meshes), else as cylinders along its link frames; the base as its box; the
target as its shape posed by ``target.pose``; the grapple points as small spheres; each plan's
end-effector paths as lines shown with the plan.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Sequence

import numpy as np

#: Poses stored per plan (uniform in time).
FRAMES = 150
#: Largest summed size of a URDF's visual meshes drawn; above it the collision meshes are, bytes.
MESH_BUDGET = 600_000
#: Seconds the player takes for the whole motion at its default speed.
PLAY_SECONDS = 15.0
#: Height of the view in the report, px.
HEIGHT = 520

_COLORS = (0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b)


def _pack(cmd) -> str:
    import umsgpack  # noqa: PLC0415  (a dependency of meshcat)
    return base64.b64encode(umsgpack.packb(cmd.lower())).decode("ascii")


def _quat_y_to(d: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) turning the y axis onto the unit vector ``d``."""
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, d))
    if c < -1 + 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    axis = np.cross(y, d)
    q = np.array([*axis, 1.0 + c])
    return q / np.linalg.norm(q)


def _quat(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin  # noqa: PLC0415
    return np.asarray(pin.Quaternion(np.asarray(R, dtype=float)).coeffs(), dtype=float)  # x, y, z, w


def _matrix(R=np.eye(3), p=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = np.asarray(R, dtype=float) @ np.diag(scale)
    M[:3, 3] = p
    return M


def _shape_object(shape):
    """MeshCat geometry of a target shape and its fixed transform in the body frame."""
    import meshcat.geometry as g  # noqa: PLC0415

    from rlocp.models.shapes import Box, Cylinder, Sphere  # noqa: PLC0415
    if isinstance(shape, Sphere):
        return g.Sphere(shape.radius), np.eye(4)
    if isinstance(shape, Box):
        return g.Box([2 * h for h in shape.half_extents]), np.eye(4)
    if isinstance(shape, Cylinder):  # rlocp's axis is body z, MeshCat's y
        return g.Cylinder(2 * shape.half_length, shape.radius), _matrix([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    raise TypeError(f"no 3-D shape for a target of type {type(shape).__name__}")


def stl_with_normals(raw: bytes) -> bytes:
    """A binary STL file with each facet's normal recomputed from its vertices (some files ship
    zero normals, which the viewer shades black); other files (ASCII STL) unchanged."""
    import struct  # noqa: PLC0415
    if len(raw) < 84:
        return raw
    n = struct.unpack("<I", raw[80:84])[0]
    if len(raw) != 84 + 50 * n:
        return raw
    facets = np.frombuffer(raw[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])).copy()
    v = facets["v"].astype(float)
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    facets["n"] = np.where(length > 0, nrm / np.where(length > 0, length, 1.0), 0.0)
    return raw[:84] + facets.tobytes()


def urdf_meshes(robot) -> list[tuple[int, str, np.ndarray, Path]]:
    """The URDF's meshes on each arm: (arm index, frame name in the robot, frame-to-mesh 4×4 in m
    with the mesh scale, STL/DAE file), from :attr:`Robot.urdf`; empty without a URDF or meshes.

    The visual meshes are used when their files sum to at most :data:`MESH_BUDGET` bytes, else the
    collision meshes (example-robot-data's UR5 visual meshes are 6.5 MB of COLLADA, its collision
    meshes 0.27 MB of STL).
    """
    import pinocchio as pin  # noqa: PLC0415
    urdf = getattr(robot, "urdf", None)
    if not urdf or not Path(urdf).is_file():
        return []
    from rlocp.models.urdf import load_urdf_model  # noqa: PLC0415
    model = load_urdf_model(urdf)
    dirs = [str(p) for p in Path(urdf).resolve().parents]
    chosen = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            geoms = pin.buildGeomFromUrdf(model, str(urdf), kind, package_dirs=dirs)
        except (RuntimeError, ValueError):
            continue
        items = [(o, Path(o.meshPath)) for o in geoms.geometryObjects
                 if o.meshPath and Path(o.meshPath).suffix.lower() in (".stl", ".dae") and Path(o.meshPath).is_file()]
        if items and sum(p.stat().st_size for _, p in items) <= MESH_BUDGET:
            chosen = items
            break
    out = []
    for k, arm in enumerate(robot.arms):
        prefix = arm.name + "_"
        for o, path in chosen:
            frame = model.frames[o.parentFrame]
            name = prefix + frame.name
            if not robot.model.existFrame(name):
                continue
            fMg = frame.placement.inverse() * o.placement
            out.append((k, name, _matrix(fMg.rotation, fMg.translation, np.asarray(o.meshScale, dtype=float)), path))
    return out


def _scene(problem, meshes) -> tuple[list[str], list[str], list[list]]:
    """The static MeshCat commands, the names of the animated nodes (in data order) and the
    clones: ``[node, node it copies, colour]`` for a mesh file drawn before (the second arm's
    meshes are sent once and copied in the page)."""
    import meshcat.geometry as g  # noqa: PLC0415
    from meshcat.commands import SetObject, SetTransform  # noqa: PLC0415
    from meshcat.path import Path as MPath  # noqa: PLC0415

    def path(name):
        return MPath(("rlocp",) + tuple(name.split("/")))

    robot, target = problem.robot, problem.target
    cmds, nodes, clones, sent = [], [], [], {}
    grey = g.MeshLambertMaterial(color=0xb0b0b0, opacity=0.55, transparent=True)
    obj, fix = _shape_object(target.shape)
    cmds += [_pack(SetObject(obj, grey, path("target/shape"))), _pack(SetTransform(fix, path("target/shape")))]
    nodes.append("target")
    for k in range(robot.n_arms):
        cmds.append(_pack(SetObject(g.Sphere(0.03), g.MeshLambertMaterial(color=0xffd700), path(f"grapple{k + 1}"))))
        nodes.append(f"grapple{k + 1}")
    h = robot.base_half_extents or (0.5, 0.5, 0.02)
    cmds.append(_pack(SetObject(g.Box([2 * x for x in h]), g.MeshLambertMaterial(color=0x999999), path("base/shape"))))
    nodes.append("base")
    if meshes:
        for i, (k, _, fix, file) in enumerate(meshes):
            node = f"arm{k + 1}/mesh{i}"
            cmds.append(_pack(SetTransform(fix, path(node + "/shape"))))
            nodes.append(node)
            if file in sent:
                clones.append([node + "/shape", sent[file] + "/shape", _COLORS[k % len(_COLORS)]])
                continue
            sent[file] = node
            if file.suffix.lower() == ".stl":  # as StlMeshGeometry.from_file does, with the normals fixed
                import umsgpack  # noqa: PLC0415
                _, code = g.threejs_type(np.uint8)
                geom = g.MeshGeometry(umsgpack.Ext(code, stl_with_normals(file.read_bytes())), "stl")
            else:
                geom = g.DaeMeshGeometry.from_file(str(file))
            cmds.append(_pack(SetObject(geom, g.MeshLambertMaterial(color=_COLORS[k % len(_COLORS)]), path(node + "/shape"))))
    else:
        from rlocp.report.geometry import arm_points  # noqa: PLC0415
        first = arm_points(problem, problem.q0)
        for k, arm in enumerate(robot.arms):
            r = max(arm.link_radius, 0.02)
            for j in range(len(first[k]) - 1):
                length = max(float(np.linalg.norm(first[k][j + 1] - first[k][j])), 1e-6)
                cmds.append(_pack(SetObject(g.Cylinder(length, r), g.MeshLambertMaterial(color=_COLORS[k % len(_COLORS)]),
                                            path(f"arm{k + 1}/link{j}/shape"))))
                nodes.append(f"arm{k + 1}/link{j}")
    for k in range(robot.n_arms):
        cmds.append(_pack(SetObject(g.Sphere(0.04), g.MeshLambertMaterial(color=0x222222), path(f"ee{k + 1}"))))
        nodes.append(f"ee{k + 1}")
    return cmds, nodes, clones


def _poses(problem, q: np.ndarray, t: float, meshes) -> list[np.ndarray]:
    """Position and quaternion (7,) of every animated node at configuration ``q`` and time ``t``."""
    import pinocchio as pin  # noqa: PLC0415

    from rlocp.models.robot import BASE_FRAME  # noqa: PLC0415
    robot, target = problem.robot, problem.target
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)

    def pose(p, R):
        p3 = np.zeros(3)
        p3[: len(p)] = p
        return np.concatenate([p3, _quat(R)])

    c, R = target.pose(t)
    out = [pose(c, R)]
    for gk in np.asarray(target.grapple_positions(t), dtype=float):
        out.append(pose(gk, np.eye(3)))
    M = data.oMf[model.getFrameId(BASE_FRAME)]
    out.append(pose(M.translation, M.rotation))
    if meshes:
        for _, name, _, _ in meshes:
            M = data.oMf[model.getFrameId(name)]
            out.append(pose(M.translation, M.rotation))
    else:
        for arm in robot.arms:
            pts = [data.oMf[model.getFrameId(f)].translation for f in arm.link_frames]
            for j in range(len(pts) - 1):
                d = pts[j + 1] - pts[j]
                n = float(np.linalg.norm(d))
                out.append(np.concatenate([0.5 * (pts[j] + pts[j + 1]),
                                           _quat_y_to(d / n) if n > 1e-12 else [0, 0, 0, 1]]))
    for arm in robot.arms:
        M = data.oMf[model.getFrameId(arm.ee_frame)]
        out.append(pose(M.translation, np.eye(3)))
    return out


def write_view(path: str | Path, problem, runs: Sequence[tuple], frames: int = FRAMES) -> Path:
    """Write the 3-D view's data of every plan (the JSON file the report embeds).

    Parameters
    ----------
    path : str or Path
        File to write (``comparison/view3d.json``), atomically.
    problem : Problem
    runs : sequence of (name, sim)
        Each plan's :class:`~rlocp.simulation.SimResult` (``t`` (K,), ``q`` (K, nq), ``ee_positions``
        (K, n_arms, d)); a run without samples is listed without a motion.
    frames : int
        Poses stored per plan.

    Returns
    -------
    Path
        The file.
    """
    path = Path(path)
    meshes = urdf_meshes(problem.robot)
    cmds, nodes, clones = _scene(problem, meshes)
    plans, poses = [], []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for name, sim in runs:
        t = np.asarray(sim.t, dtype=float)
        if t.size == 0:
            plans.append({"name": name, "t": [], "data": "", "paths": []})
            continue
        idx = np.unique(np.linspace(0, t.size - 1, min(frames, t.size)).round().astype(int))
        poses.append(np.array([_poses(problem, sim.q[i], t[i], meshes) for i in idx]))
        lo, hi = np.minimum(lo, poses[-1][:, :, :3].min(axis=(0, 1))), np.maximum(hi, poses[-1][:, :, :3].max(axis=(0, 1)))
        ee = np.asarray(sim.ee_positions, dtype=float)[idx]
        ee3 = np.zeros(ee.shape[:2] + (3,))
        ee3[..., : min(3, ee.shape[2])] = ee[..., :3]
        plans.append({"name": name, "t": [round(float(x), 4) for x in t[idx]],
                      "paths": [[round(float(x), 4) for x in ee3[:, k].ravel()] for k in range(ee3.shape[1])]})
    if not np.isfinite(lo).all():
        lo, hi = np.full(3, -1.0), np.full(3, 1.0)
    center, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-6) * 1.001
    stored = iter(poses)
    for p in plans:  # int16: positions over the scene's half size (2e-5 of it), quaternions to 3e-5
        if p["t"]:
            x = next(stored)
            q = np.concatenate([(x[:, :, :3] - center) / half, x[:, :, 3:]], axis=2)
            p["data"] = base64.b64encode(np.round(q * 32767).astype("<i2").tobytes()).decode("ascii")
    view = {"commands": cmds, "nodes": nodes, "clones": clones, "plans": plans, "planar": bool(problem.robot.planar),
            "center": center.tolist(), "half": half, "size": float(max(np.max(hi - lo), 1.0)),
            "meshes": "urdf" if meshes else "cylinders", "T": float(problem.T)}
    tmp = path.with_name(f".{path.name}.tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(json.dumps(view, separators=(",", ":")), encoding="utf-8")
    tmp.replace(path)
    return path


def viewer_bundle() -> str | None:
    """MeshCat's viewer (three.js and its loaders, one minified script), or None without meshcat."""
    try:
        import meshcat  # noqa: PLC0415
    except ImportError:
        return None
    bundle = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return bundle.read_text(encoding="utf-8") if bundle.is_file() else None


def view_html(view_file: str | Path | None, first: str | None = None) -> str:
    """The 3-D view's HTML section: MeshCat's bundle, the view's data and the player, showing plan
    ``first`` (the recommended one) at load; a one-line note instead when there is no view file
    (a folder written before it) or no meshcat."""
    if view_file is None or not Path(view_file).is_file():
        return "<p>No 3-D view in this results folder (run <code>rlocp solve</code> again to get one).</p>"
    bundle = viewer_bundle()
    if bundle is None:
        return "<p>No 3-D view: the <code>meshcat</code> package is not installed.</p>"
    data = Path(view_file).read_text(encoding="utf-8").replace("</", "<\\/")
    player = (Path(__file__).with_name("view3d.js")).read_text(encoding="utf-8")
    bundle = bundle.replace("</script", "<\\/script")
    return (f'<div id="view3d-controls"></div><div style="position: relative"><div id="view3d" '
            f'style="height: {HEIGHT}px; overflow: hidden; border: 1px solid #ddd"></div></div>'
            '<p class="note">Drag to turn, scroll to zoom, right-drag to pan; the buttons choose the plan '
            '(its end-effector paths are drawn), the player runs it in about '
            f'{PLAY_SECONDS:g} s at 1×. The robot is drawn '
            + ("with its URDF meshes" if '"meshes":"urdf"' in data else "as cylinders along its link frames")
            + ", the target as its shape posed at each time, the grapple points in gold.</p>"
            f"<script>{bundle}</script>"
            f'<script id="view3d-data" type="application/json">{data}</script>'
            f"<script>var RLOCP_PLAY_SECONDS = {PLAY_SECONDS}, RLOCP_FIRST = {json.dumps(first)};\n{player}</script>")
