"""Checks shared by the OCP test modules: the acceptance tolerances of issue 4 and the forward
simulation's acceptance checks of a plan."""

from __future__ import annotations

from rlocp.ocp import OcpSettings

#: Acceptance tolerances of issue 4.
POS_TOL, VEL_TOL, OMEGA_TOL = 1e-3, 1e-3, 1e-5

#: The fast variant of ``ocp``: N = 50 with four torque pieces per interval, so (3b) holds every
#: 0.6 s as with the defaults (N = 100, two pieces).
FULL_FAST = OcpSettings(N=50, substeps=4)


def simulated(problem, plan):
    """Metrics of ``plan`` in the independent forward simulation (the problem's settings)."""
    from rlocp.simulation import compute_metrics, simulate
    return compute_metrics(problem, plan, simulate(problem, plan, problem.simulation), wall_time=0.0)


def accept_at_nodes(problem, plan, N: int) -> dict:
    """Simulate ``plan`` independently and check the acceptance figures (Ipopt's success, the
    terminal errors, max |ω_b|, the clearance) and the singularity bounds at the ``N`` nodes, which
    is where they are imposed; return the metrics."""
    m = simulated(problem, plan)
    assert plan.stats.return_status == "Solve_Succeeded", plan.message
    assert m["terminal_position_error"] <= POS_TOL, m
    assert m["terminal_velocity_error"] <= VEL_TOL, m
    assert m["max_base_angular_velocity"] <= OMEGA_TOL, m
    assert m["min_target_clearance"] >= 0.0, m
    node = slice(None, None, max(1, (len(plan.t) - 1) // N))
    thr = plan.stats.singularity_threshold
    assert plan.singularity_index[node][1:].min() >= thr * (1 - 1e-6)
    return m


def check(problem, plan, settings):
    """:func:`accept_at_nodes` on a planar problem, where S between the nodes also stays within
    the discretization error of the bound (docs/notes/ocp-measurements.md, "Measured"); return the metrics."""
    m = accept_at_nodes(problem, plan, settings.N)
    assert m["min_singularity_index"] >= 0.75 * plan.stats.singularity_threshold, m
    return m
