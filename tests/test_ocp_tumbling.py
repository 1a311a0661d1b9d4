"""Issue 11 in the OCP: a tumbling box's pose at every node, and a capture on a small grid."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rlocp.dynamics.clearance import tip_cut_fraction
from rlocp.dynamics.quantities import NumpyOps
from rlocp.ocp import OcpReducedSettings, ReducedOcp, SolverSettings
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.formulation import functions
from rlocp import load_problem
from rlocp.simulation import compute_metrics, simulate

from conftest import PROBLEMS


@pytest.fixture(scope="module")
def tumbling():
    return load_problem(PROBLEMS / "tumbling.py")


def test_node_clearance_uses_the_pose_at_the_node_time(tumbling):
    """The OCP's clearance at time t equals the shape's margins of every link segment taken into
    the body frame at ``target.pose(t)``; at two times the box has turned, so they differ."""
    p = tumbling
    st = OcpReducedSettings(clearance_margin=0.01)
    fns = Formulation(p, st)
    q = p.q0
    out = []
    for t in (0.0, 0.5 * p.T):
        _, _, clear = functions.path_at(fns, False, t)(q, np.zeros(p.robot.nv))
        c, R = p.target.pose(t)
        want = []
        for arm, lengths in zip(p.robot.arms, fns.start.link_lengths):
            P = [R.T @ (np.asarray(fns.sym[f"placement_{f}"](q)[0]).ravel() - c) for f in arm.link_frames]
            need = arm.link_radius + st.clearance_margin
            for j in range(len(P) - 1):
                a, b = P[j], P[j + 1]
                if j == len(P) - 2 and lengths[j] > 0:
                    bm = a + (1.0 - tip_cut_fraction(lengths[j], arm.tip_length)) * (b - a)
                    want += p.target.shape.segment_margins(a, bm, need, NumpyOps)
                    want += p.target.shape.segment_margins(bm, b, arm.link_radius + 0.5 * st.clearance_margin,
                                                           NumpyOps)
                else:
                    want += p.target.shape.segment_margins(a, b, need, NumpyOps)
        got = np.asarray(clear).ravel()
        np.testing.assert_allclose(got, np.asarray(want, dtype=float), atol=1e-12)
        out.append(got)
    assert np.abs(out[0] - out[1]).max() > 1e-3


def test_ocp_reduced_captures_the_tumbling_box_on_a_small_grid(tumbling):
    """ocp-reduced (N = 8, two pieces) captures the nutating box in the forward simulation with
    the simulator's own box clearance (docs/targets.md has the full-grid run)."""
    st = replace(OcpReducedSettings(), N=8, substeps=2, solver=SolverSettings(coarse_N=None))
    plan = ReducedOcp(st).run(tumbling)
    assert plan.success, plan.message
    sim = simulate(tumbling, plan)
    m = compute_metrics(tumbling, plan, sim, 0.0)
    assert m["captured"], m
    assert m["min_target_clearance"] > -1e-3, m["min_target_clearance"]
    assert m["max_base_angular_velocity"] < 1e-4
