"""CLI skeleton and bad input of the foundation: --version, info, problem files, URDF errors."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

import rlocp
from rlocp import InputError, dual_arm_from_urdf

from conftest import PROBLEMS, assert_one_line_error, run_cli, ur5_urdf


def test_version():
    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"rlocp {rlocp.__version__}"


def test_console_script_is_installed():
    proc = subprocess.run([str(__import__("pathlib").Path(sys.executable).with_name("rlocp")), "--version"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and "rlocp" in proc.stdout


def test_info_json_of_the_paper_problem():
    proc = run_cli("info", str(PROBLEMS / "stationary.py"), "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    for key in ("nq", "nv", "n_arms", "dor", "singularity_index", "ee_positions", "ee_orientations",
                "base_mass", "total_mass"):
        assert key in info
    assert (info["nq"], info["nv"], info["n_arms"], info["dor"]) == (10, 9, 2, 5)
    assert info["singularity_index"] > 0
    assert info["base_mass"] == 500.0 and info["total_mass"] == 560.0
    assert info["ee_positions"][0] == pytest.approx([0.3, 1.1], abs=1e-5)
    assert info["ee_positions"][1] == pytest.approx([0.7, -0.9], abs=1e-5)
    assert info["ee_orientations"] == pytest.approx([-1.0472, 1.0472], abs=1e-5)


def test_info_text():
    proc = run_cli("info", str(PROBLEMS / "spinning.py"))
    assert proc.returncode == 0, proc.stderr
    assert "DOR = 5" in proc.stdout and "EE1" in proc.stdout and "total 560.000 kg" in proc.stdout


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_problem_file_missing(tmp_path):
    assert_one_line_error(run_cli("info", str(tmp_path / "nope.py")), "problem file not found")


def test_problem_file_without_problem(tmp_path):
    p = _write(tmp_path, "empty.py", "x = 1\n")
    assert_one_line_error(run_cli("info", str(p)), "does not define a module-level `problem`")


def test_problem_file_with_syntax_error(tmp_path):
    p = _write(tmp_path, "bad.py", "problem = (\n")
    assert_one_line_error(run_cli("info", str(p)), "syntax error")


def test_problem_with_a_frame_not_in_the_model(tmp_path):
    p = _write(tmp_path, "frame.py", f"""
        from rlocp import Problem, Target, dual_arm_from_urdf
        robot = dual_arm_from_urdf({str(ur5_urdf())!r}, ee_frame="no_such_tool")
    """)
    assert_one_line_error(run_cli("info", str(p)), "frame 'no_such_tool' is not in")


def test_missing_urdf(tmp_path):
    with pytest.raises(InputError, match="URDF file not found"):
        dual_arm_from_urdf(tmp_path / "missing.urdf", ee_frame="tool0")
    p = _write(tmp_path, "urdf.py", f"""
        from rlocp import dual_arm_from_urdf
        robot = dual_arm_from_urdf({str(tmp_path / 'missing.urdf')!r}, ee_frame="tool0")
    """)
    assert_one_line_error(run_cli("info", str(p)), "URDF file not found")


def test_unparsable_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(InputError, match="cannot parse URDF"):
        dual_arm_from_urdf(bad, ee_frame="tool0")
    p = _write(tmp_path, "urdf.py", f"""
        from rlocp import dual_arm_from_urdf
        robot = dual_arm_from_urdf({str(bad)!r}, ee_frame="tool0")
    """)
    assert_one_line_error(run_cli("info", str(p)), "cannot parse URDF")


def test_bridge_version_mismatch_through_the_cli(tmp_path):
    """Pretend the runtime casadi differs from the bridge's: the CLI says so in one line, exit 2."""
    code = ("import sys, casadi; casadi.__version__ = '0.0.1'\n"
            "from rlocp.cli import main\n"
            f"sys.exit(main(['info', {str(PROBLEMS / 'stationary.py')!r}]))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert_one_line_error(proc, "does not match this environment", "casadi 0.0.1")


def test_unknown_command_is_one_line():
    assert_one_line_error(run_cli("frobnicate"), "invalid choice")
