"""The OCPs on spatial URDF robots (issue 9): the shipped dual UR5 (at its N = 25) and dual xArm7 (at
N = 10) problems solved by both transcriptions and checked in the independent forward simulation; momentum
along a spatial ``ocp`` plan; the clearance with a capsule radius; scale-free bounds and bad
start poses. bench/ and docs/notes/ocp-measurements.md have the full-N runs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from rlocp.dynamics.clearance import capsule_clearance, tip_cut_fraction
from rlocp import InputError, load_problem
from rlocp.models import Sphere
from rlocp.ocp import BuildSettings, FullOcp, OcpReducedSettings, OcpSettings, ReducedOcp
from rlocp.ocp.formulation.formulation import Formulation
from rlocp.ocp.nlp.template import clear_templates
from rlocp.ocp.formulation import functions

from conftest import PROBLEMS
from ocp_checks import accept_at_nodes, simulated

#: Grids for CI: both problems' defaults, N = 25 × 4. With the grasping tip's radius relaxed near
#: its grapple point (rlocp.dynamics.clearance) the xArm7 pair's ``ocp-reduced`` took 55 iterations and
#: 42 s there, against 138 iterations at N = 10 (a worse local optimum;
#: docs/notes/ocp-measurements.md, "The grasping tip's radius").
N_CI = {"ur5_pair": 25, "xarm7_pair": 25}


def _accept(problem, plan, N):
    """The issue's acceptance figures in the forward simulation, the bounds at the nodes, and the
    joint limits."""
    m = accept_at_nodes(problem, plan, N)
    assert m["joint_limits_ok"], m
    assert m["max_joint_limit_violation"] == 0.0, m  # the plan keeps joint_limit_margin
    return m


@pytest.fixture(scope="module", params=["ur5_pair", "xarm7_pair"])
def spatial(request):
    """(problem, reduced plan, full plan, N) at N = N_CI, the full one warm-started from the reduced.
    The templates of one robot are dropped before the next is built: the UR5's and the xArm7's
    together held 17 GB in one test worker."""
    clear_templates()
    p = load_problem(PROBLEMS / f"{request.param}.py")
    N = N_CI[request.param]
    red = ReducedOcp(replace(p.settings_for("ocp-reduced"), N=N)).run(p)
    full = FullOcp(replace(p.settings_for("ocp"), N=N)).run(p, initial_plan=red)
    yield p, red, full, N
    clear_templates()


def test_spatial_reduced_ocp_captures(spatial):
    p, red, _, N = spatial
    _accept(p, red, N)


def test_spatial_full_ocp_captures(spatial):
    p, _, full, N = spatial
    _accept(p, full, N)


def test_spatial_iterations_stay_close_to_planar(spatial):
    """Iteration counts near the planar problems': ``ocp-reduced`` from the interpolation at
    N = 25 × 4 took 56–98 iterations on the paper's problems (docs/notes/ocp-measurements.md,
    "The grasping tip's radius"), so at most 100 here;
    ``ocp`` from the reduced plan took 14–23 there. The bound on ``ocp`` was 40 until 18 December
    2026 and is 60 since: on the xArm7 pair its count swings with the round-off of the plan it
    starts from (27 from the plan of the code before that day, 43 from today's plan with that
    same old code, 42–49 with today's code; docs/notes/ocp-measurements.md,
    "Derivatives that scale, continued")."""
    _, red, full, _ = spatial
    assert full.stats.iterations <= 60, full.message
    assert red.stats.iterations <= 100, red.message


def test_the_barrier_starts_by_the_kind_of_guess(spatial):
    """μ₀: Ipopt's default from the interpolation, ``WARM_START_IPOPT_OPTIONS`` (1e-4) from another
    method's plan (the planar refinement case is in test_method_contract.py)."""
    _, red, full, _ = spatial
    assert red.stats.warm_start == "interpolation" and red.stats.mu_init is None
    assert full.stats.warm_start == "ocp-reduced" and full.stats.mu_init == 1e-4


def test_joints_riding_their_rate_bounds_are_named(spatial):
    """Every joint at a rate bound for over RATE_BOUND_SHARE of the plan is named in the message
    with its share, and no other (on the xArm7 pair the wrist rolls ride them:
    docs/notes/ocp-measurements.md, "The grasping tip's radius")."""
    from rlocp.ocp.base import RATE_BOUND_SHARE
    _, red, full, _ = spatial
    for plan in (red, full):
        for name, share in plan.stats.rate_bound_share.items():
            assert (f"{name} {100 * share:.0f} %" in plan.message) == (share > RATE_BOUND_SHARE), plan.message


def test_momentum_stays_zero_along_a_spatial_ocp_plan(spatial):
    """The total momentum of the full plan's own states stays at its start value (zero), to the
    transcription's O(h²) accuracy: below 5 % of the largest momentum one arm alone carries
    (reactionless motion cancels the arms' angular momenta against each other)."""
    p, _, full, _ = spatial
    model = p.robot.model
    data = model.createData()
    nb = p.robot.nb
    cols = [nb + p.robot.arm_v_indices[k] - nb for k in range(p.robot.n_arms)]
    h, arms = [], []
    for q, v in zip(full.q, full.v):
        Ag = pin.computeCentroidalMap(model, data, q)
        h.append(Ag @ v)
        arms.append(np.max([np.abs(Ag[:, c] @ v[c]) for c in cols], axis=0))
    h, arms = np.abs(np.array(h)), np.array(arms)
    for rows in ((0, 1, 2), (3, 4, 5)):
        scale = arms[:, rows].max()
        assert scale > 0
        assert h[:, rows].max() <= 5e-2 * scale, (h[:, rows].max(), scale)


def test_clearance_counts_the_capsule_radius():
    """The OCP's smooth clearance equals the simulator's capsule–sphere clearance (radius 0.05 m)
    at random poses, link by link (no margin; the grasping tip as its own segment)."""
    p = load_problem(PROBLEMS / "ur5_pair.py")
    assert all(a.link_radius > 0 for a in p.robot.arms)
    fns = Formulation(p, OcpSettings(clearance_margin=0.0))
    rng = np.random.default_rng(3)
    c, R = np.asarray(p.target.center), p.target.radius
    for _ in range(5):
        q = p.robot.configuration(np.asarray(p.phi0) + rng.normal(scale=0.3, size=p.robot.n_phi))
        _, _, clear = functions.path_at(fns, final=True)(q, np.zeros(p.robot.nv))
        clear = np.asarray(clear).ravel()
        want = []
        for arm in p.robot.arms:
            P = [np.asarray(fns.sym[f"placement_{f}"](q)[0]).ravel() for f in arm.link_frames]
            for j in range(len(P) - 1):
                a, b = P[j], P[j + 1]
                if j == len(P) - 2:
                    b = a + (1 - tip_cut_fraction(np.linalg.norm(b - a), arm.tip_length)) * (b - a)
                want.append(capsule_clearance(a, b, Sphere(R), c, None, arm.link_radius))
        r = p.robot.arms[0].link_radius
        got = np.sqrt(clear + (R + r) ** 2) - R - r
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_bounds_are_scale_free():
    """Default bounds are 1 % of the start pose's indices, on the planar and the spatial model."""
    for name in ("spinning", "ur5_pair"):
        p = load_problem(PROBLEMS / f"{name}.py")
        fns = Formulation(p, OcpReducedSettings())
        assert fns.singularity_threshold == pytest.approx(0.01 * fns.start.S)
        np.testing.assert_allclose(fns.gjm_thresholds, 0.01 * fns.start.gjm)


def test_start_pose_violating_a_bound_is_one_line():
    p = load_problem(PROBLEMS / "ur5_pair.py")
    fns = Formulation(p, OcpReducedSettings())
    with pytest.raises(InputError, match="below singularity_threshold") as exc:
        ReducedOcp(OcpReducedSettings(N=5, singularity_threshold=10 * fns.start.S)).run(p)
    assert "\n" not in str(exc.value)
    with pytest.raises(InputError, match="below gjm_threshold"):
        ReducedOcp(OcpReducedSettings(N=5, gjm_threshold=1.0)).run(p)
    lo, hi = p.robot.phi_limits
    phi = np.asarray(p.phi0).copy()
    phi[1] = hi[1] + 0.1
    with pytest.raises(InputError, match="outside its limits"):
        ReducedOcp(OcpReducedSettings(N=5)).run(replace(p, phi0=tuple(phi)))


def test_default_approach_axis_follows_the_tool():
    """UR5's tool0 (and its TCP offset) approaches along its z axis; the paper's EE along x."""
    p = load_problem(PROBLEMS / "ur5_pair.py")
    for ax in Formulation(p, OcpReducedSettings()).approach_axes:
        np.testing.assert_allclose(ax, [0.0, 0.0, 1.0], atol=1e-9)
    p = load_problem(PROBLEMS / "spinning.py")
    for ax in Formulation(p, OcpReducedSettings()).approach_axes:
        np.testing.assert_allclose(ax, [1.0, 0.0, 0.0], atol=1e-9)


def test_xarm7_pair_validates_and_builds():
    """The redundant 7-joint pair loads, starts inside its limits and bounds, its OCP Functions
    build, and its simulation's damping suits its light wrist (problems/xarm7_pair.py)."""
    p = load_problem(PROBLEMS / "xarm7_pair.py")
    assert p.robot.n_phi == 14
    fns = Formulation(p, p.settings_for("ocp-reduced"))
    assert fns.start.S > fns.singularity_threshold > 0
    assert np.all(fns.start.gjm > fns.gjm_thresholds)
    assert p.simulation.kd < 1.0


def test_xarm7_pair_simulation_is_not_stiff():
    """With the problem's damping (kd = 0.2) the simulator tracks a 1 s reactionless motion of the
    xArm7 pair in a few hundred steps; with the paper's kd = 16 it took 34,936 steps per simulated
    second (the wrist roll's 1.4e-4 kg·m²), and the 60 s default plan ran out of max_steps."""
    from rlocp.simulation import null_space_joint_plan, simulate  # noqa: PLC0415
    p = load_problem(PROBLEMS / "xarm7_pair.py")
    plan = null_space_joint_plan(p, 1.0, 11, scale=0.05)
    sim = simulate(p, plan, p.simulation)
    assert sim.success, sim.message
    assert sim.stats["n_steps"] <= 2000, sim.stats
    assert np.abs(sim.phi_ref - sim.q[:, p.robot.nqb:]).max() < 1e-3


def test_joint_limit_margin_is_validated():
    with pytest.raises(InputError, match="joint_limit_margin must be non-negative") as exc:
        OcpReducedSettings(joint_limit_margin=-0.1).validate()
    assert "\n" not in str(exc.value)
    with pytest.raises(InputError, match="joint_limit_margin must be a finite number"):
        OcpSettings(joint_limit_margin=float("nan")).validate()


def _with_upper_limit(problem, j: int, value: float):
    """``problem`` with a copy of its robot whose joint ``j`` (of φ) has the upper limit ``value``, rad."""
    model = pin.Model(problem.robot.model)
    jn = [name for arm in problem.robot.arms for name in arm.joint_names][j]
    model.upperPositionLimit[model.joints[model.getJointId(jn)].idx_q] = value
    return replace(problem, robot=replace(problem.robot, model=model, _cache={}))


def test_an_active_joint_limit_holds_in_the_plan():
    """A joint limit that the free plan would cross holds: with no margin the plan rides it at the
    piece boundaries (within the solver's tolerance) and the simulator reports how far the PD
    tracking goes past it; with the default margin the plan stays that far inside, and the
    simulation within the limit. The paper's spinning problem (its joints have no limits),
    interpreted at N = 10, without the midpoint (3b) rows and the between-node re-solves
    (tests/test_ocp_robust_between.py checks those). With the midpoint rows, the default for planar
    robots, the limited problem converges to another optimum (objective 0.0147 against 0.0081 on
    21 December, 457da59) whose joint stays 0.77 rad inside the limit, so the limit is not active
    there: an open finding of issue 26 (docs/ocp.md, "Between the nodes")."""
    p = load_problem(PROBLEMS / "spinning.py")
    st = OcpReducedSettings(N=10, build=BuildSettings(compiled=False), between_node_rounds=0,
                            midpoint_reactionless=False)
    free = ReducedOcp(replace(st, joint_limit_margin=0.0)).run(p)
    assert free.stats.return_status == "Solve_Succeeded", free.message
    phi = free.q[:, p.robot.nqb:]
    over = phi.max(axis=0) - np.maximum(phi[0], phi[-1])  # how far each joint goes above both its ends
    j = int(np.argmax(over))
    assert over[j] > 0.05, over
    limit = float(max(phi[0, j], phi[-1, j]) + 0.95 * over[j])
    q = _with_upper_limit(p, j, limit)
    assert q.robot.phi_limits[1][j] == limit
    bound = (len(free.t) - 1) // (st.N * st.substeps)  # samples per piece: the bounds hold every `bound`
    for margin in (0.0, st.joint_limit_margin):
        plan = ReducedOcp(replace(st, joint_limit_margin=margin)).run(q)
        assert plan.stats.return_status == "Solve_Succeeded", plan.message
        top = plan.q[::bound, q.robot.nqb + j].max()
        assert top <= limit - margin + 1e-7, (margin, top, limit)
        assert top >= limit - margin - 1e-4, (margin, top, limit)  # active
        m = simulated(q, plan)
        assert isinstance(m["max_joint_limit_violation"], float) and m["max_joint_limit_violation"] >= 0.0
        if margin > 0:
            assert m["max_joint_limit_violation"] == 0.0 and m["joint_limits_ok"], m
