"""`rlocp export` (issue 30, item 5): each plan as CSV, the robot as URDF and MJCF.

The CSV must read back to the plan at its own samples (to 1e-12); the MJCF, loaded by MuJoCo,
must have Pinocchio's mass matrix (CRBA) once both are in the same velocity coordinates, and its
end-effector sites at Pinocchio's frames; the URDF, loaded by Pinocchio, must give the same
mass matrix again. The planar paper model (its base frame turned +90° from the world) and the
dual UR5 are both checked.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from conftest import PROBLEMS, random_configurations
from rlocp import load_problem, store
from rlocp.cli import main
from rlocp.export import (EXPORT_FILE, MJCF_FILE, URDF_FILE, export_results, read_plan_csv, robot_mjcf, robot_tree,
                          robot_urdf, write_plan_csv)
from rlocp.export.state import from_export, to_export, velocity_map
from rlocp.simulation.feedforward import inverse_dynamics_feedforward

CASES = ["spinning.py", "ur5_pair.py"]


@pytest.fixture(scope="module", params=CASES)
def problem(request):
    return load_problem(PROBLEMS / request.param, check_start=False)


def _plan_arrays(robot, K: int = 41, dt: float = 0.1, seed: int = 0, tau: bool = True) -> dict:
    """A smooth motion on the manifold: q(t) = integrate(q0, t·w + sin terms), v its rate."""
    rng = np.random.default_rng(seed)
    q0 = random_configurations(robot, 1, seed)[0]
    w, a = rng.normal(scale=0.05, size=robot.nv), rng.normal(scale=0.05, size=robot.nv)
    t = np.arange(K) * dt
    q = np.array([pin.integrate(robot.model, q0, w * s + a * np.sin(s)) for s in t])
    v = np.array([(w + a * np.cos(s)) for s in t])  # not the exact tangent: the CSV need not care
    out = {"t": t, "q": q, "v": v, "task_velocities": np.zeros((K, 1)), "singularity_index": np.ones(K)}
    if tau:
        out["tau_ff"] = rng.normal(size=(K, robot.n_phi))
    return out


def _full_mass_matrix(mujoco, m, d) -> np.ndarray:
    """MuJoCo's joint-space inertia, column by column (``mj_mulM``, the same in MuJoCo 3 and 4)."""
    M, e, col = np.zeros((m.nv, m.nv)), np.zeros(m.nv), np.zeros(m.nv)
    for i in range(m.nv):
        e[:] = 0.0
        e[i] = 1.0
        mujoco.mj_mulM(m, d, col, e)
        M[:, i] = col
    return M


def _crba(robot, q) -> np.ndarray:
    M = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


# --- CSV ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("with_tau", [True, False])
def test_csv_reads_back_to_the_plan(problem, tmp_path, with_tau):
    robot = problem.robot
    arrays = _plan_arrays(robot, tau=with_tau)
    info = write_plan_csv(tmp_path / "p.csv", robot, arrays)
    back = read_plan_csv(tmp_path / "p.csv", robot)
    assert info["rows"] == len(arrays["t"])
    np.testing.assert_allclose(back["t"], arrays["t"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(back["q"], arrays["q"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(back["v"], arrays["v"], rtol=0, atol=1e-12)
    tau = arrays["tau_ff"] if with_tau else inverse_dynamics_feedforward(robot, arrays["t"], arrays["q"], arrays["v"])
    np.testing.assert_allclose(back["tau"], tau, rtol=0, atol=1e-12)
    assert "tau_ff" in info["torques"] if with_tau else "inverse dynamics" in info["torques"]


def test_csv_at_a_rate_holds_the_plan_samples_and_interpolates_between(problem, tmp_path):
    robot = problem.robot
    arrays = _plan_arrays(robot)
    write_plan_csv(tmp_path / "p.csv", robot, arrays, rate=20.0)
    back = read_plan_csv(tmp_path / "p.csv", robot)
    np.testing.assert_allclose(np.diff(back["t"]), 0.05, atol=1e-12)
    assert back["t"][0] == 0 and abs(back["t"][-1] - arrays["t"][-1]) < 1e-9
    np.testing.assert_allclose(back["q"][::2], arrays["q"], atol=1e-12)  # every second row is a plan sample
    np.testing.assert_allclose(back["tau"][1::2], 0.5 * (arrays["tau_ff"][:-1] + arrays["tau_ff"][1:]), atol=1e-12)
    mid = back["q"][1::2]  # the geodesic midpoint: as far from either neighbour
    for k in range(len(mid)):
        d0 = pin.difference(robot.model, arrays["q"][k], mid[k])
        d1 = pin.difference(robot.model, mid[k], arrays["q"][k + 1])
        np.testing.assert_allclose(d0, d1, atol=1e-9)


def test_exported_coordinates_invert(problem):
    robot = problem.robot
    rng = np.random.default_rng(3)
    for q in random_configurations(robot, 4, seed=5):
        v = rng.normal(size=robot.nv)
        q2, v2 = from_export(robot, *to_export(robot, q, v))
        np.testing.assert_allclose(q2, q, atol=1e-12)
        np.testing.assert_allclose(v2, v, atol=1e-12)


# --- MJCF --------------------------------------------------------------------------------------
def test_mjcf_has_pinocchios_mass_matrix_and_frames(problem):
    mujoco = pytest.importorskip("mujoco")
    robot = problem.robot
    m = mujoco.MjModel.from_xml_string(robot_mjcf(robot_tree(robot)))
    d = mujoco.MjData(m)
    assert m.nv == robot.nv and m.nu == robot.n_phi
    assert np.all(m.opt.gravity == 0)
    np.testing.assert_allclose(m.body_mass.sum(), sum(i.mass for i in robot.model.inertias), rtol=1e-14)
    rng = np.random.default_rng(7)
    for q in random_configurations(robot, 4, seed=11):
        v = rng.normal(size=robot.nv)
        qpos, qvel = to_export(robot, q, v)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        M_mj, M_pin = _full_mass_matrix(mujoco, m, d), _crba(robot, q)
        T = velocity_map(robot, q)  # qvel = T v, so v'M_pin v = qvel'M_mj qvel for all v
        scale = np.abs(M_pin).max()
        np.testing.assert_allclose(T.T @ M_mj @ T, M_pin, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(0.5 * qvel @ M_mj @ qvel, 0.5 * v @ M_pin @ v, rtol=1e-12)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        for k, arm in enumerate(robot.arms):
            oMf = data.oMf[robot.model.getFrameId(arm.ee_frame)]
            np.testing.assert_allclose(d.site_xpos[k], oMf.translation, atol=1e-12)
            np.testing.assert_allclose(d.site_xmat[k].reshape(3, 3), oMf.rotation, atol=1e-12)


# --- URDF --------------------------------------------------------------------------------------
def _urdf_q(model: pin.Model, robot, qpos: np.ndarray) -> np.ndarray:
    """A Pinocchio configuration of the URDF's model from exported coordinates (continuous joints
    take (cos, sin))."""
    q = (np.r_[qpos[:2], np.cos(qpos[2]), np.sin(qpos[2])] if robot.planar
         else np.r_[qpos[:3], qpos[4:7], qpos[3]])
    nb = 3 if robot.planar else 7
    for j in range(2, model.njoints):
        a = qpos[nb + j - 2]
        q = np.r_[q, np.cos(a), np.sin(a)] if model.joints[j].nq == 2 else np.r_[q, a]
    return q


def test_urdf_loads_with_the_same_mass_matrix_and_frames(problem):
    robot = problem.robot
    root = pin.JointModelPlanar() if robot.planar else pin.JointModelFreeFlyer()
    model = pin.buildModelFromXML(robot_urdf(robot_tree(robot)), root)
    assert model.nv == robot.nv
    assert [model.names[j] for j in range(2, model.njoints)] == [robot.model.names[j] for j in range(2, robot.model.njoints)]
    for q in random_configurations(robot, 3, seed=2):
        qu = _urdf_q(model, robot, to_export(robot, q, np.zeros(robot.nv))[0])
        M = pin.crba(model, model.createData(), qu)
        np.testing.assert_allclose(np.triu(M), np.triu(_crba(robot, q)), atol=1e-12 * np.abs(M).max())
        du, dp = model.createData(), robot.model.createData()
        pin.framesForwardKinematics(model, du, qu)
        pin.framesForwardKinematics(robot.model, dp, q)
        for arm in robot.arms:
            np.testing.assert_allclose(du.oMf[model.getFrameId(arm.ee_frame)].homogeneous,
                                       dp.oMf[robot.model.getFrameId(arm.ee_frame)].homogeneous, atol=1e-12)
    limited = [j for j in range(2, robot.model.njoints) if model.joints[j].nq == 1]
    for j in limited:
        iq, iq0 = model.joints[j].idx_q, robot.model.joints[j].idx_q
        assert model.upperPositionLimit[iq] == robot.model.upperPositionLimit[iq0]


# --- the command ---------------------------------------------------------------------------------
def _results_folder(tmp_path: Path, problem_file: Path) -> Path:
    """A results folder as `rlocp solve` writes it, with two made-up plans (one with torques)."""
    robot = load_problem(problem_file, check_start=False).robot
    folder = tmp_path / "res"
    for name, tau in (("strategy-a", False), ("ocp", True)):
        (folder / name).mkdir(parents=True)
        np.savez(folder / name / store.PLAN_FILE, **_plan_arrays(robot, K=11, tau=tau))
    store.write_json(folder / store.RUN_FILE, {
        "problem_file": str(problem_file), "problem_sha256": hashlib.sha256(problem_file.read_bytes()).hexdigest(),
        "problem": "x", "methods": ["strategy-a", "ocp"]})
    return folder


def test_export_command_writes_csv_urdf_and_mjcf(tmp_path, capsys):
    folder = _results_folder(tmp_path, PROBLEMS / "spinning.py")
    assert main(["export", str(folder), "--rate", "10"]) == 0
    out = folder / "export"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [EXPORT_FILE, URDF_FILE, MJCF_FILE, "strategy-a.csv", "ocp.csv"])
    manifest = json.loads((out / EXPORT_FILE).read_text())
    assert manifest["rate_hz"] == 10 and manifest["plans"]["ocp"]["rows"] == 11
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]
    capsys.readouterr()
    assert main(["export", str(folder)]) == 2  # exists: not replaced without --force
    assert "--force" in capsys.readouterr().err
    assert main(["export", str(folder), "--force"]) == 0


@pytest.mark.parametrize("case, needle", [
    ("missing", "does not exist"), ("not-results", "not an rlocp results folder"),
    ("rate-zero", "--rate must be a positive"), ("rate-negative", "--rate must be a positive"),
    ("rate-nan", "--rate must be a positive"), ("changed-problem", "changed since the run")])
def test_export_bad_input_is_one_line_exit_2(tmp_path, capsys, case, needle):
    problem_file = tmp_path / "spinning.py"
    shutil.copy(PROBLEMS / "spinning.py", problem_file)
    folder = _results_folder(tmp_path, problem_file)
    args = {"missing": [str(tmp_path / "nowhere")], "not-results": [str(tmp_path)],
            "rate-zero": [str(folder), "--rate", "0"], "rate-negative": [str(folder), "--rate", "-5"],
            "rate-nan": [str(folder), "--rate", "nan"], "changed-problem": [str(folder)]}[case]
    if case == "changed-problem":
        problem_file.write_text(problem_file.read_text() + "\n# edited\n")
    capsys.readouterr()
    assert main(["export", *args]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and needle in err[0], err
    assert not (folder / "export").exists()


def test_the_replay_example_of_the_docs_runs(tmp_path, capsys):
    """docs/export.md's MuJoCo replay, on an export of made-up plans."""
    pytest.importorskip("mujoco")
    folder = _results_folder(tmp_path, PROBLEMS / "ur5_pair.py")
    export_results(folder, log=lambda s: None)
    text = (Path(__file__).resolve().parents[1] / "docs" / "export.md").read_text()
    code = text.split("## Replay in MuJoCo", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    assert "results/spinning/export" in code
    exec(compile(code.replace("results/spinning/export", str(folder / "export")), "export.md", "exec"), {})
    assert "end-state error" in capsys.readouterr().out


def test_mujoco_moves_the_robot_as_pinocchios_forward_dynamics(problem):
    """From a random moving state under random constant torques, MuJoCo's RK4 on the MJCF and an
    RK4 of Pinocchio's ABA on the manifold (the same 1 ms steps) stay together: the velocity
    product terms agree too, not only the mass matrix."""
    mujoco = pytest.importorskip("mujoco")
    robot = problem.robot
    m = mujoco.MjModel.from_xml_string(robot_mjcf(robot_tree(robot)))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(13)
    q = random_configurations(robot, 1, seed=17)[0]
    v = rng.normal(scale=0.3, size=robot.nv)
    tau = rng.normal(scale=2.0, size=robot.n_phi)
    d.qpos[:], d.qvel[:] = to_export(robot, q, v)
    d.ctrl[:] = tau
    model, data, h = robot.model, robot.model.createData(), float(m.opt.timestep)
    u = np.r_[np.zeros(robot.nb), tau]

    def step(q, v):
        ks = []
        qi, vi = q, v
        for c in (0.5, 0.5, 1.0, None):
            a = pin.aba(model, data, qi, vi, u)
            ks.append((vi, a))
            if c is not None:
                qi, vi = pin.integrate(model, q, c * h * vi), v + c * h * a
        dq = sum(w * k[0] for w, k in zip((1, 2, 2, 1), ks)) * h / 6
        dv = sum(w * k[1] for w, k in zip((1, 2, 2, 1), ks)) * h / 6
        return pin.integrate(model, q, dq), v + dv

    for _ in range(200):
        mujoco.mj_step(m, d)
        q, v = step(q, v)
    qpos, qvel = to_export(robot, q, v)
    assert np.abs(qvel).max() > 0.1  # it moved
    np.testing.assert_allclose(d.qpos, qpos, atol=1e-9)
    np.testing.assert_allclose(d.qvel, qvel, atol=1e-9)
