"""The reactionless capture OCPs (issue 4): stage Functions against numeric Pinocchio, bad input,
failed solves, and the acceptance checks in an independent forward simulation.

The solves use N = 50 (fast variants); tests/test_ocp_heuristics.py has the refinement study and
the comparisons with the heuristics, bench/bench_ocp.py the timings.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from rlocp import InputError, load_problem
from rlocp.ocp import FullOcp, OcpReducedSettings, OcpSettings, ReducedOcp, SolverSettings
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.formulation import functions
from rlocp.registry import get_method
from rlocp.results import STATUS_SOLVER_FAILED

from conftest import PROBLEMS
from ocp_checks import FULL_FAST, check as _check


@pytest.fixture(scope="module")
def spinning():
    return load_problem(PROBLEMS / "spinning.py")


@pytest.fixture(scope="module")
def stationary():
    return load_problem(PROBLEMS / "stationary.py")


# --- stage Functions against numeric Pinocchio ---------------------------------------------------

def test_reduced_samples_are_free_floating_inverse_dynamics(spinning):
    """The reduced model's samples (its plans' decoding): τ applied with zero base wrench gives
    back φ̈ (numeric ABA), reactionless rates with its base velocity give zero momentum, and the base keeps the system
    CoM where it was at t = 0."""
    from rlocp.ocp.transcription.kinematic import KinematicReduced
    fns = Formulation(spinning, OcpReducedSettings())
    rng = np.random.default_rng(1)
    phi = np.asarray(spinning.phi0) + rng.normal(scale=0.3, size=6)
    dphi, ddphi = rng.normal(scale=0.02, size=6), rng.normal(scale=1e-3, size=6)
    H = np.atleast_2d(np.asarray(fns.reaction_map(functions.q_of_phi0(fns)(phi))))
    dphi = dphi - H.T @ np.linalg.solve(H @ H.T, H @ dphi)  # reactionless (3b), as the OCP's rates are
    q, v, tau, _ = (np.asarray(a).ravel() for a in KinematicReduced(fns).samples(phi, dphi, ddphi, fns.base_values()))
    model, data = spinning.robot.model, spinning.robot.model.createData()
    a = pin.aba(model, data, q, v, np.concatenate([np.zeros(3), tau]))
    np.testing.assert_allclose(a[3:], ddphi, atol=1e-10)
    np.testing.assert_allclose(pin.computeCentroidalMap(model, data, q) @ v, 0.0, atol=1e-10)
    np.testing.assert_allclose(pin.centerOfMass(model, data, q), pin.centerOfMass(model, data, spinning.q0), atol=1e-12)


@pytest.mark.parametrize("name", ["spinning", "ur5_pair"])
def test_reaction_map_is_the_schur_form_of_3b(name):
    """(3b) from the centroidal map's angular rows equals the paper's Schur complement H̃bm
    (numeric Pinocchio) at random configurations, planar and spatial."""
    from rlocp.dynamics.numeric import NumericModel
    p = load_problem(PROBLEMS / f"{name}.py")
    fns, nm = Formulation(p, OcpReducedSettings()), NumericModel(p.robot)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = pin.integrate(p.robot.model, p.q0, rng.normal(scale=0.3, size=p.robot.nv))
        H = nm.terms(q)["H_bm_tilde"]
        np.testing.assert_allclose(np.asarray(fns.reaction_map(q)), H, atol=1e-12 * max(1.0, np.abs(H).max()))


@pytest.mark.parametrize("name", ["spinning", "ur5_pair"])
def test_full_interval_is_numeric_rnea_at_the_midpoint(name):
    """One piece of the inverse-dynamics interval: its base rows and torques are numeric
    ``pinocchio.rnea`` at the midpoint state, and with the base rows at zero the torques give the
    acceleration back through numeric ``pinocchio.aba`` (an unactuated base); its end state is
    ``pinocchio.integrate`` of the constant-acceleration motion to second order in the step (the
    chart's retraction is first-order equal to it)."""
    from rlocp.ocp.transcription.full import full_interval
    p = load_problem(PROBLEMS / f"{name}.py")
    model, data = p.robot.model, p.robot.model.createData()
    nb, nv = p.robot.nb, p.robot.nv
    rng = np.random.default_rng(2)
    q = pin.integrate(model, p.q0, rng.normal(scale=0.1, size=nv))
    v = rng.normal(scale=0.05, size=nv)
    ddphi, h = rng.normal(scale=0.01, size=nv - nb), 0.5
    fns = Formulation(p, OcpSettings())
    F = full_interval(fns)
    retract = lambda qq, d: np.asarray(fns.chart.retract(qq, d)).ravel()  # noqa: E731
    ab = np.zeros(nb)
    for _ in range(20):  # base acceleration with zero base rows, by fixed-point on the midpoint
        a = np.concatenate([ab, ddphi])
        qm = retract(q, 0.5 * h * v + 0.125 * h ** 2 * a)
        M = pin.crba(model, data, qm)
        M = np.triu(M) + np.triu(M, 1).T
        hb = pin.rnea(model, data, qm, v + 0.5 * h * a, np.concatenate([np.zeros(nb), ddphi]))
        ab = -np.linalg.solve(M[:nb, :nb], hb[:nb])
    a = np.concatenate([ab, ddphi])
    qn, vn, base, tau, _, _ = (np.asarray(x).ravel() for x in F(q, v, a, h, np.zeros(nv)))
    qm = retract(q, 0.5 * h * v + 0.125 * h ** 2 * a)
    ref = pin.rnea(model, data, qm, v + 0.5 * h * a, a)
    np.testing.assert_allclose(np.concatenate([base, tau]), ref, atol=1e-9)
    assert np.abs(base).max() < 1e-9
    np.testing.assert_allclose(pin.aba(model, data, qm, v + 0.5 * h * a, np.concatenate([np.zeros(nb), tau])), a,
                               atol=1e-8)
    step = h * v + 0.5 * h ** 2 * a
    gap = np.abs(pin.difference(model, pin.integrate(model, q, step), qn)).max()
    assert gap <= np.dot(step, step), (gap, np.dot(step, step))
    np.testing.assert_allclose(vn, v + h * a, atol=1e-12)


def test_clearance_function_matches_simulator_geometry(spinning):
    """The smooth clearance constraint is |closest point − centre|² − (r + margin)², the
    simulator's segment–disc distance squared."""
    from rlocp.dynamics.clearance import capsule_clearance
    from rlocp.models import Sphere  # noqa: PLC0415

    def point_segment_distance(p, a, b):
        return capsule_clearance(a, b, Sphere(0.0), p, None)
    st = OcpSettings(clearance_margin=0.0)
    fns = Formulation(spinning, st)
    q = spinning.q0
    _, _, clear = functions.path_at(fns)(q, np.zeros(9))
    nm_P = [np.asarray(fns.sym[f"placement_{f}"](q)[0]).ravel()[:2] for a in spinning.robot.arms for f in a.link_frames]
    c, r = np.asarray(spinning.target.center), spinning.target.radius
    d = []
    for i in (0, 4):
        d += [point_segment_distance(c, nm_P[i + j], nm_P[i + j + 1]) for j in range(2)]
        a, b = nm_P[i + 2], nm_P[i + 3]
        tip = spinning.robot.arms[0].tip_length
        bm = a + (1 - tip / np.linalg.norm(b - a)) * (b - a)
        d += [point_segment_distance(c, a, bm), point_segment_distance(c, bm, b)]
    np.testing.assert_allclose(np.asarray(clear).ravel(), np.square(d) - r ** 2, atol=1e-12)


# --- contract and bad input -------------------------------------------------------------------

def test_registered_methods():
    assert get_method("ocp") is FullOcp
    assert get_method("ocp-reduced") is ReducedOcp
    assert OcpSettings.method == "ocp" and OcpReducedSettings.method == "ocp-reduced"


@pytest.mark.parametrize("kwargs, needle", [
    (dict(N=1), "N must be at least 2"),
    (dict(N=0), "N must be at least 2"),
    (dict(torque_bounds=(1.0, -1.0)), "lower bound 1.0 > upper bound -1.0"),
    (dict(joint_velocity_bounds=(0.5, 0.1)), "lower bound"),
    (dict(singularity_threshold=float("nan")), "singularity_threshold"),
    (dict(torque_bounds=(float("nan"), 1.0)), "torque_bounds lower bound"),
    (dict(objective=(("energy", float("nan")),)), "objective weight"),
    (dict(objective="snap"), "unknown objective term"),
    (dict(solver=SolverSettings(ipopt_options={"tol": float("nan")})), "NaN"),
])
def test_bad_settings_one_line(spinning, kwargs, needle):
    with pytest.raises(InputError) as exc:
        ReducedOcp(OcpReducedSettings(**kwargs)).run(spinning)
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg


@pytest.mark.parametrize("T", [0.0, -5.0, float("nan")])
def test_bad_capture_time_is_the_problems_error(spinning, T):
    with pytest.raises(InputError) as exc:
        replace(spinning, T=T).validate()
    assert "problem.T" in str(exc.value) and "\n" not in str(exc.value)


def test_settings_in_problem_are_validated(spinning):
    with pytest.raises(InputError, match="N must be at least 2"):
        replace(spinning, methods=(OcpSettings(N=1),)).validate()


def test_settings_are_frozen_without_mutable_defaults():
    s = OcpSettings(solver=SolverSettings(ipopt_options={"max_iter": 3}), objective={"energy": 1.0, "jerk": 2.0})
    assert s.solver.ipopt_options == (("max_iter", 3),)
    assert s.objective_weights() == {"energy": 1.0, "jerk": 2.0}
    assert s.solver.ipopt()["max_iter"] == 3
    with pytest.raises(Exception):
        s.N = 3  # frozen
    assert hash(OcpSettings()) == hash(OcpSettings())


def test_failed_solve_is_a_failed_result(spinning):
    """An iteration limit (or infeasibility) is a failed result with Ipopt's reason, not an exception."""
    st = OcpReducedSettings(N=5, solver=SolverSettings(ipopt_options={"max_iter": 2}, retry=False))  # one solve
    plan = ReducedOcp(st).run(spinning)
    assert not plan.success
    assert plan.status == STATUS_SOLVER_FAILED
    assert "Maximum_Iterations_Exceeded" in plan.message
    assert plan.stats.iterations == 2


def test_progress_lines_from_the_iterations(spinning):
    """Inside report_progress, a solve writes one line per iteration (throttle 0 s) naming the
    method and its grid, the iteration, the objective and the constraint violation, then a
    closing line with Ipopt's status and iteration count; outside, none (the solver and its
    reporter are reused by the second run)."""
    import re
    from rlocp.ocp.nlp.progress import report_progress
    st = OcpReducedSettings(N=5, solver=SolverSettings(ipopt_options={"max_iter": 3}, retry=False))
    lines = []
    with report_progress(lines.append, every=0.0):
        ReducedOcp(st).run(spinning)
    assert len(lines) == 5, lines  # iterations 0..3 and the closing line
    pat = re.compile(r"^\[ocp-reduced, N = 5\] iteration (\d+): objective \S+, constraint violation \S+, \d+ s$")
    assert [int(pat.match(x).group(1)) for x in lines[:4]] == [0, 1, 2, 3]
    assert re.match(r"^\[ocp-reduced, N = 5\] Maximum_Iterations_Exceeded after 3 iterations, \d+ s$", lines[4]), lines[4]
    ReducedOcp(st).run(spinning)
    assert len(lines) == 5


def test_infeasible_torque_bound_is_reported(stationary):
    """No motion reaches the grapple points with |τ| ≤ 1e-9 N·m in 120 s: Ipopt says so."""
    st = OcpReducedSettings(N=5, torque_bounds=(-1e-9, 1e-9), solver=SolverSettings(ipopt_options={"max_iter": 300}))
    plan = ReducedOcp(st).run(stationary)
    assert not plan.success and plan.status == STATUS_SOLVER_FAILED
    assert "Ipopt:" in plan.message


# --- acceptance: solves checked in the forward simulation ----------------------------------------

@pytest.fixture(scope="module")
def reduced_spinning(spinning):
    st = OcpReducedSettings(N=50)
    return st, ReducedOcp(st).run(spinning)


def test_reduced_spinning_acceptance(spinning, reduced_spinning):
    st, plan = reduced_spinning
    assert plan.success, plan.message
    assert plan.tau_ff.shape == (len(plan.t), 6)
    assert plan.task_velocities.shape == (len(plan.t), 6)
    m = _check(spinning, plan, st)
    # the simulated energy (PD + feedforward) is the plan's dense ∫‖τ_ff‖² dt; the OCP's own
    # quadrature (trapezoid over h = 2.4 s) is within its discretization error of it
    dense = np.trapezoid(np.sum(plan.tau_ff ** 2, axis=1), plan.t)
    assert abs(m["energy"] - dense) < 0.01 * dense, (m["energy"], dense)
    assert abs(dense - plan.stats.objective) < 0.2 * dense, (dense, plan.stats.objective)


def test_reduced_stationary_acceptance(stationary):
    st = OcpReducedSettings(N=50)
    plan = ReducedOcp(st).run(stationary)
    _check(stationary, plan, st)


def test_full_spinning_acceptance(spinning, reduced_spinning):
    """``ocp`` warm-started from the reduced optimum: same physics, full dynamics."""
    st = FULL_FAST
    plan = FullOcp(st).run(replace(spinning, methods=(reduced_spinning[0],)))
    m = _check(spinning, plan, st)
    assert plan.stats.warm_start == "ocp-reduced"
    # both transcriptions approach one optimum; at N = 50 their controls differ (piecewise-constant
    # torques against piecewise-constant ẇ) and the costs 0.0085 and 0.0098 differ by 14 %
    red = reduced_spinning[1].stats.objective
    assert abs(plan.stats.objective - red) < 0.2 * red, (plan.stats.objective, red)
    assert m["base_attitude_drift"] <= 1e-4


def test_full_stationary_acceptance(stationary):
    st = FULL_FAST
    plan = FullOcp(st).run(replace(stationary, methods=(OcpReducedSettings(N=50),)))
    _check(stationary, plan, st)
