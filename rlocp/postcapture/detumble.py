"""The detumble planner: an OCP over the post-grasp phase on the reduced closed chain.

Multiple shooting on ``x = [q, v, h_w]`` (RK4 substeps, the root's quaternion renormalized at the
nodes), zero-order-hold controls ``u = [τ, u_w]``, thrusters off. Constraints: the initial state
is the grasp state after the impact; at T every joint rate is zero, so the target's angular
velocity relative to the base is zero and the system turns as one rigid body (without wheels, at
``I_c⁻¹ L``: the momentum cannot go anywhere else); with wheels also the base's angular velocity
is zero, so the wheels hold L. Bounds: |τ_i| ≤ τ_max, |u_w,i| ≤ wheel torque, |h_w,i| ≤ capacity,
the grasp forces and moments per component, and the base attitude within its excursion of the
grasp attitude (wheels only: without them the base must turn). Objective: ∫ |τ|² + |u_w|² dt.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rlocp.errors import InputError
from rlocp.postcapture.reduced import ReducedChain
from rlocp.postcapture.settings import WheelSettings, _positive
from rlocp.results import STATUS_SOLVER_FAILED, STATUS_SUCCESS


#: Terminal conditions on the final common rotation (``DetumbleSettings.final_spin``).
FINAL_SPINS = ("any", "major-axis")


@dataclass(frozen=True)
class DetumbleSettings:
    """Settings of the detumble OCP.

    Attributes
    ----------
    horizon : float
        Duration of the detumble manoeuvre, s.
    N, substeps : int
        Shooting intervals and RK4 steps per interval.
    tau_max : float
        Joint torque bound, N·m.
    force_max, moment_max : float
        Bound of every grasp force (N) and moment (N·m) component, world axes.
    base_excursion_deg : float
        Bound of the base's rotation from its grasp attitude, deg (applied with wheels).
    wheels : WheelSettings or None
        Reaction wheels on the base; None: no wheels.
    max_iter : int
        Ipopt iterations.
    tol : float
        Ipopt tolerance.
    print_level : int
        Ipopt's print level (0: silent).
    hessian : {"gauss-newton", "limited-memory", "exact"}
        Ipopt's Hessian of the Lagrangian. ``"gauss-newton"``: the objective's alone (constant,
        the constraints' curvature left out; the motions after a grasp are small, so the
        dynamics are nearly affine). The exact one is an SX expression of ~1.8 M instructions
        per RK4 step for the planar model and far more for the spatial one; L-BFGS converged
        slowly in the planar tests.
    rate_weight : float
        Weight of ``∫ |φ̇|² dt`` (joint rates in units of 0.01 rad/s against torques in units of
        0.01 N·m) in the objective: a smoother detumble, and curvature on the states for the
        Gauss–Newton Hessian.
    acceptable_tol : float
        Ipopt's ``acceptable_tol`` (the scaled optimality error of an acceptable point); the
        constraints must still hold to ``acceptable_constr_viol_tol`` = 1e-9.
    baumgarte : float
        Baumgarte rate α of the loop closures in the transcription, 1/s; keep α·h/substeps below
        about 1 (RK4's stability on the −α double eigenvalue of the drift).
    jacobian : {"chain", "ad"}
        How each interval's Jacobian is built (:func:`interval_function`): ``"chain"``, the RK4
        chain rule on an SX Jacobian of the dynamics (5× faster on the dual UR5, 15× planar), or
        ``"ad"``, CasADi's AD through the interval. Both are exact; the NLP is the same.
    rate_max : float or None
        Bound of every joint rate at the nodes after the grasp, rad/s (None: none). Ipopt keeps
        its iterates inside bounds, so this also keeps its trial steps away from the large joint
        rates where the RK4 intervals diverge.
    final_spin : {"any", "major-axis"}
        ``"major-axis"`` (spatial, no wheels): the system ends spinning about the combined body's
        major axis. L is fixed, so the joints must choose a final configuration whose major axis
        lies along L: at T, ω_b ⟂ two unit vectors ⟂ L (ω_b ∥ L, so ω_b is a principal axis of
        the rigid chain, L = I_c ω_b) and |ω_b| ≤ |L| / I_thr, with I_thr halfway between the
        middle and the largest moment of I_c at the grasp (only the major axis, the one of least
        energy |L|²/2I for the given L, is slow enough). ``"any"``: no condition.
    """

    horizon: float = 40.0
    N: int = 10
    substeps: int = 2
    tau_max: float = 20.0
    force_max: float = 50.0
    moment_max: float = 50.0
    base_excursion_deg: float = 0.5
    wheels: WheelSettings | None = None
    max_iter: int = 300
    tol: float = 1e-9
    print_level: int = 0
    hessian: str = "gauss-newton"
    baumgarte: float = 0.1
    acceptable_tol: float = 1e-3
    rate_weight: float = 0.0
    final_spin: str = "any"
    jacobian: str = "chain"
    rate_max: float | None = None

    def validate(self) -> None:
        """Check every field; raise :class:`InputError` naming the bad one."""
        for name in ("horizon", "tau_max", "force_max", "moment_max", "base_excursion_deg", "tol"):
            _positive(getattr(self, name), f"detumble {name}")
        _positive(self.baumgarte, "detumble baumgarte (1/s)", allow_zero=True)
        _positive(self.acceptable_tol, "detumble acceptable_tol")
        _positive(self.rate_weight, "detumble rate_weight", allow_zero=True)
        for name in ("N", "substeps", "max_iter"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"detumble {name} must be a positive integer, got {value!r}")
        if self.hessian not in ("gauss-newton", "exact", "limited-memory"):
            raise InputError(f"detumble hessian must be 'gauss-newton', 'exact' or 'limited-memory', "
                             f"not {self.hessian!r}")
        if self.rate_max is not None:
            _positive(self.rate_max, "detumble rate_max (rad/s)")
        if self.jacobian not in ("chain", "ad"):
            raise InputError(f"detumble jacobian must be 'chain' or 'ad', not {self.jacobian!r}")
        if self.final_spin not in FINAL_SPINS:
            raise InputError(f"detumble final_spin must be one of {', '.join(FINAL_SPINS)}, not {self.final_spin!r}")
        if self.final_spin == "major-axis" and self.wheels is not None:
            raise InputError("detumble final_spin='major-axis' is for the case without wheels (with wheels "
                             "the base ends at rest and the wheels hold L)")
        if self.wheels is not None:
            if not isinstance(self.wheels, WheelSettings):
                raise InputError(f"detumble wheels must be WheelSettings or None, got {type(self.wheels).__name__}")
            self.wheels.validate()


@dataclass
class DetumbleResult:
    """A planned detumble; node arrays have N + 1 rows, control arrays N.

    Attributes
    ----------
    success, status, message : bool, str, str
    t : ndarray, shape (N + 1,)
        Node times since the grasp, s.
    q, v, h_w : ndarray, shape (N + 1, nq), (N + 1, nv), (N + 1, nw)
        Robot state (the target rides on the first grasping arm) and wheel momentum.
    tau, u_w : ndarray, shape (N, n), (N, nw)
        Zero-order-hold joint and wheel torques, N·m.
    wrench : ndarray, shape (N, n_grasps, len(rows))
        Wrench on the target from each gripper at the interval starts (N, N·m).
    stats : dict
    """

    success: bool
    status: str
    message: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    h_w: np.ndarray
    tau: np.ndarray
    u_w: np.ndarray
    wrench: np.ndarray
    stats: dict = field(default_factory=dict)


def _rk4(dyn, normalize, x, u, h, steps, nq):
    for _ in range(steps):
        k1 = dyn(x, u)
        k2 = dyn(x + 0.5 * h * k1, u)
        k3 = dyn(x + 0.5 * h * k2, u)
        k4 = dyn(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.vertcat(normalize(x[:nq]), x[nq:])


def interval_function(fun: dict, h: float, steps: int, nq: int, jacobian: str = "chain") -> ca.Function:
    """One shooting interval ``step(x, u) -> x⁺``: ``steps`` RK4 steps of ``h`` s, then the
    quaternion renormalized.

    ``jacobian="chain"`` gives it an explicit Jacobian (CasADi's ``custom_jacobian``): the RK4
    stages' chain rule on an SX Jacobian of the dynamics, ``D⁺ = D + h/6 (K₁ + 2K₂ + 2K₃ + K₄)``
    with ``Kᵢ = f_x(xᵢ, u) Dᵢ + f_u(xᵢ, u) [0 I]``. AD of the whole interval instead sweeps
    every stage once per input direction (``"ad"``, CasADi's own); on the spatial chain that is
    most of a solve's time (bench/bench_detumble_cost.py).
    """
    dyn, normalize = fun["dynamics"], fun["normalize"]
    nx, nu = dyn.size1_in(0), dyn.size1_in(1)
    xs, us = ca.MX.sym("x", nx), ca.MX.sym("u", nu)
    out = _rk4(dyn, normalize, xs, us, h, steps, nq)
    if jacobian == "ad":
        return ca.Function("step", [xs, us], [out], ["x", "u"], ["y"])
    xe, ue, qe = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("q", nq)
    fe = dyn(xe, ue)
    dyn_jac = ca.Function("detumble_dynamics_jac", [xe, ue], [fe, ca.jacobian(fe, xe), ca.jacobian(fe, ue)])
    norm_jac = ca.Function("detumble_normalize_jac", [qe], [ca.jacobian(normalize(qe), qe)])
    xj, uj, yj = ca.MX.sym("x", nx), ca.MX.sym("u", nu), ca.MX.sym("y", nx)
    E = ca.DM(ca.horzcat(ca.DM.zeros(nu, nx), ca.DM.eye(nu)))
    x, D = xj, ca.MX(ca.DM(ca.horzcat(ca.DM.eye(nx), ca.DM.zeros(nx, nu))))
    for _ in range(steps):
        k, K = [], []
        for c in (0.0, 0.5, 0.5, 1.0):
            xi, Di = (x, D) if not k else (x + c * h * k[-1], D + c * h * K[-1])
            fi, fx, fu = dyn_jac(xi, uj)
            k.append(fi), K.append(fx @ Di + fu @ E)
        x = x + h / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        D = D + h / 6 * (K[0] + 2 * K[1] + 2 * K[2] + K[3])
    Dy = ca.vertcat(norm_jac(x[:nq]) @ D[:nq, :], D[nq:, :])
    jac = ca.Function("jac_step", [xj, uj, yj], [Dy[:, :nx], Dy[:, nx:]], ["x", "u", "out_y"],
                      ["jac_y_x", "jac_y_u"])
    return ca.Function("step", [xs, us], [out], ["x", "u"], ["y"], {"custom_jacobian": jac, "jac_penalty": 0})


def _major_axis_rows(state, omega_T):
    """Rows (g, lbg, ubg) for a final spin about the major axis (``DetumbleSettings.final_spin``):
    ω_b(T) (world, rad/s) along L and slower than |L| / I_thr."""
    chain = state.chain
    if chain.planar:
        raise InputError("detumble final_spin='major-axis' needs a spatial model: a planar chain always "
                         "turns about z")
    L = chain.momentum(state.q, state.v)[3:6]
    e = L / np.linalg.norm(L)
    e1 = np.cross(e, np.eye(3)[int(np.argmin(np.abs(e)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e, e1)
    moments = np.linalg.eigvalsh(chain.combined_inertia(state.q))
    w_max = np.linalg.norm(L) / (0.5 * (moments[1] + moments[2]))
    g = ca.vertcat(ca.dot(ca.DM(e1), omega_T), ca.dot(ca.DM(e2), omega_T), ca.sumsqr(omega_T) / w_max ** 2)
    return g, np.array([0.0, 0.0, -np.inf]), np.array([0.0, 0.0, 1.0])


def plan_detumble(state, settings: DetumbleSettings | None = None, log=None,
                  guess_controls: np.ndarray | None = None) -> DetumbleResult:
    """Plan the detumble from a grasp state (:func:`~rlocp.postcapture.simulator.grasp_state`).

    Parameters
    ----------
    state : GraspState
        After the impact; wheels in the plan iff ``state.chain.nw > 0`` and ``settings.wheels``.
    settings : DetumbleSettings, optional
    log : callable, optional
        Sink of one-line progress messages.
    guess_controls : ndarray, shape (N, n + nw), optional
        Controls ``[τ, u_w]`` (N·m) of the initial guess, rolled out from the grasp state by the
        transcription itself (e.g. a converged plan of a similar case, scaled); default zero,
        the torque-free motion.

    Returns
    -------
    DetumbleResult
        Failed (status ``"solver-failed"``) unless Ipopt converges.
    """
    settings = DetumbleSettings() if settings is None else settings
    if not isinstance(settings, DetumbleSettings):
        raise InputError(f"detumble settings must be DetumbleSettings, got {type(settings).__name__}")
    settings.validate()
    if (settings.wheels is not None) != (state.chain.nw > 0):
        raise InputError("detumble: settings.wheels and the grasp state's wheels disagree "
                         "(build the grasp state with wheels=True exactly when settings.wheels is set)")
    wall0 = time.perf_counter()
    red = ReducedChain(state, settings.baumgarte)
    fun = red.functions()
    robot, nq, nv, nw, n = red.robot, red.nq, red.nv, red.nw, red.n
    nx, nu, N = nq + nv + nw, n + nw, settings.N
    h = settings.horizon / N
    step = interval_function(fun, h / settings.substeps, settings.substeps, nq, settings.jacobian)
    X, U = ca.MX.sym("X", nx, N + 1), ca.MX.sym("U", nu, N)
    x0 = np.concatenate([state.q[:nq], state.v[:nv], np.zeros(nw)])
    g, lbg, ubg = [X[:, 0] - x0], [np.zeros(nx)], [np.zeros(nx)]
    Xn = ca.horzcat(*[step(X[:, k], U[:, k]) for k in range(N)])  # calls, not a map: their Jacobians are step's own
    g.append(ca.vec(X[:, 1:] - Xn))
    lbg.append(np.zeros(nx * N)), ubg.append(np.zeros(nx * N))
    _, wrench = fun["outputs"].map(N)(X[:, :N], U)
    nwr = wrench.shape[0]
    per = len(red.rows)
    lim = np.array([settings.force_max if r < 3 else settings.moment_max for r in red.rows] * (nwr // per))
    g.append(ca.vec(wrench)), lbg.append(np.tile(-lim, N)), ubg.append(np.tile(lim, N))
    xT = X[:, N]
    # the carrier arm's joints at rest: with the loops closed, the target and the other arms are too
    # (all joint rates would be a rank-deficient set and break Ipopt's constraint qualification)
    carrier = [nq + int(i) for i in robot.arm_v_indices[red.arms[0]]]
    g.append(xT[carrier]), lbg.append(np.zeros(len(carrier))), ubg.append(np.zeros(len(carrier)))
    if settings.final_spin == "major-axis":
        g_spin, lb_spin, ub_spin = _major_axis_rows(state, fun["base_rate"](xT))
        g.append(g_spin), lbg.append(lb_spin), ubg.append(ub_spin)
    if nw:
        ang = list(robot.base_angular)
        g.append(xT[[nq + i for i in ang]]), lbg.append(np.zeros(len(ang))), ubg.append(np.zeros(len(ang)))
        # base attitude excursion from the grasp attitude, at every node
        s = np.sin(np.radians(settings.base_excursion_deg) / (1 if robot.planar else 2)) ** 2
        for k in range(1, N + 1):
            qb = X[: robot.nqb, k]
            if robot.planar:
                c0, s0 = x0[2], x0[3]
                dev = (c0 * qb[3] - s0 * qb[2]) ** 2
            else:
                q0 = x0[3:7]
                conj = ca.vertcat(-q0[:3], q0[3])
                av, aw, bv, bw = conj[:3], conj[3], qb[3:6], qb[6]
                dev = ca.sumsqr(aw * bv + bw * av + ca.cross(av, bv))
            g.append(dev), lbg.append([-np.inf]), ubg.append([s])
    lbx = -np.inf * np.ones((nx, N + 1))
    ubx = np.inf * np.ones((nx, N + 1))
    if settings.rate_max is not None:  # joint rates at the nodes 1..N (node 0 is the grasp state)
        rows_phi = [nq + red.nb + i for i in range(n)]
        lbx[rows_phi, 1:], ubx[rows_phi, 1:] = -settings.rate_max, settings.rate_max
    lbu = -settings.tau_max * np.ones((nu, N))
    ubu = settings.tau_max * np.ones((nu, N))
    if nw:
        lbx[nq + nv:, :], ubx[nq + nv:, :] = -settings.wheels.capacity, settings.wheels.capacity
        lbu[n:, :], ubu[n:, :] = -settings.wheels.max_torque, settings.wheels.max_torque
    tau_scale = 1e-2  # N·m: the objective's unit, so that it is O(1) for the tumbling targets
    J = h * ca.sumsqr(U) / (settings.horizon * tau_scale ** 2)
    joint_rows = [nq + red.nb + i for i in range(n)]
    if settings.rate_weight:
        J = J + settings.rate_weight * h * ca.sumsqr(X[joint_rows, 1:]) / (settings.horizon * tau_scale ** 2)
    z = ca.veccat(X, U)
    nlp = {"x": z, "f": J, "g": ca.vertcat(*g)}
    opts = {"ipopt.max_iter": settings.max_iter, "ipopt.tol": settings.tol, "ipopt.print_level": settings.print_level,
            "print_time": False, "ipopt.sb": "yes", "ipopt.acceptable_tol": settings.acceptable_tol,
            "ipopt.acceptable_constr_viol_tol": 1e-9, "ipopt.acceptable_iter": 5}
    if settings.hessian == "limited-memory":
        opts["ipopt.hessian_approximation"] = "limited-memory"
    elif settings.hessian == "gauss-newton":
        nz = z.shape[0]
        zs, lf, lg = ca.MX.sym("x", nz), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp["g"].shape[0])
        w = 2 * h / (settings.horizon * tau_scale ** 2)
        dx = np.zeros((N + 1, nx))
        dx[1:, joint_rows] = settings.rate_weight * w
        diag = np.concatenate([dx.ravel(), np.full(nu * N, w)])
        H = ca.MX(ca.Sparsity.diag(nz), 1) * 0 + lf * ca.DM(ca.Sparsity.diag(nz), diag)
        opts["hess_lag"] = ca.Function("nlp_hess_l", [zs, ca.MX.sym("p", 0), lf, lg], [H],
                                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    solver = ca.nlpsol("detumble", "ipopt", nlp, opts)
    # initial guess: the given controls (default none: the free motion) rolled out by the transcription
    Ug = np.zeros((N, nu)) if guess_controls is None else np.asarray(guess_controls, dtype=float)
    if Ug.shape != (N, nu) or not np.all(np.isfinite(Ug)):
        raise InputError(f"detumble guess_controls must be finite with shape ({N}, {nu}), got {Ug.shape}")
    Xg = [x0]
    for k in range(N):
        Xg.append(np.array(step(Xg[-1], Ug[k])).ravel())
    guess = np.concatenate([np.concatenate(Xg), Ug.ravel()])
    if log is not None:
        log(f"[detumble] NLP: {nx * (N + 1) + nu * N} variables, built in {time.perf_counter() - wall0:.1f} s")
    t_solve = time.perf_counter()
    sol = solver(x0=guess, lbx=np.concatenate([lbx.ravel(order="F"), lbu.ravel(order="F")]),
                 ubx=np.concatenate([ubx.ravel(order="F"), ubu.ravel(order="F")]),
                 lbg=np.concatenate([np.ravel(a) for a in lbg]), ubg=np.concatenate([np.ravel(a) for a in ubg]))
    st = solver.stats()
    z = np.array(sol["x"]).ravel()
    Xv = z[: nx * (N + 1)].reshape(N + 1, nx)
    Uv = z[nx * (N + 1):].reshape(N, nu)
    wr = np.array(fun["outputs"].map(N)(Xv[:N].T, Uv.T)[1]).T.reshape(N, -1, per)
    ok = bool(st.get("success", False))
    stats = dict(iterations=int(st.get("iter_count", -1)), return_status=str(st.get("return_status")),
                 objective=float(sol["f"]), solve_time=time.perf_counter() - t_solve,
                 wall_time=time.perf_counter() - wall0,
                 # where the solve's time goes: CasADi's evaluations of each NLP Function, the rest Ipopt's
                 eval_time={k[7:]: float(v) for k, v in st.items() if k.startswith("t_wall_nlp_")},
                 n_eval={k[7:]: int(v) for k, v in st.items() if k.startswith("n_call_nlp_")})
    msg = (f"detumble planned over {settings.horizon:g} s (Ipopt: {stats['return_status']}, "
           f"{stats['iterations']} iterations)" if ok else
           f"Ipopt did not converge: {stats['return_status']}")
    return DetumbleResult(success=ok, status=STATUS_SUCCESS if ok else STATUS_SOLVER_FAILED, message=msg,
                          t=np.linspace(0.0, settings.horizon, N + 1), q=Xv[:, :nq], v=Xv[:, nq:nq + nv],
                          h_w=Xv[:, nq + nv:], tau=Uv[:, :n], u_w=Uv[:, n:], wrench=wr, stats=stats)


class TrackDetumble:
    """Control law of the closed-chain simulator that executes a :class:`DetumbleResult`.

    ``τ = τ_plan(t) + Kp (φ_d(t) − φ) + Kd (φ̇_d(t) − φ̇)`` (zero-order-hold plan torques, φ_d a
    cubic Hermite through the nodes' angles and rates) and ``u_w = u_w,plan(t)``; after the plan's
    end the joints are held at their final angles with no feedforward, the wheels idle.
    """

    def __init__(self, plan: DetumbleResult, robot, kp: float = 49.0, kd: float = 16.0):
        from scipy.interpolate import CubicHermiteSpline  # noqa: PLC0415
        self.plan, self.nqb, self.nb, self.kp, self.kd = plan, robot.nqb, robot.nb, kp, kd
        self.spline = CubicHermiteSpline(plan.t, plan.q[:, robot.nqb:], plan.v[:, robot.nb:], axis=0)
        self.breaks = plan.t

    def __call__(self, t, q, v, h):
        p = self.plan
        if t >= p.t[-1] - 1e-9:
            phi, dphi = p.q[-1, self.nqb:], np.zeros(p.v.shape[1] - self.nb)
            ff, uw = np.zeros(p.tau.shape[1]), np.zeros(p.u_w.shape[1])
        else:
            k = min(int(np.searchsorted(p.t, t + 1e-9, side="right")) - 1, len(p.tau) - 1)
            phi, dphi = self.spline(t), self.spline(t, 1)
            ff, uw = p.tau[k], p.u_w[k]
        n = len(phi)
        tau = ff + self.kp * (phi - q[self.nqb:self.nqb + n]) + self.kd * (dphi - v[self.nb:self.nb + n])
        return tau, uw
