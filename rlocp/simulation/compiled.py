"""The fast plant: the free-floating ODE as one CasADi Function, integrated in C by CVODES (BDF).

The reference simulator (:mod:`rlocp.simulation.integrators`) calls numeric Pinocchio's ABA from a
Python step loop. Under the PD law (13) the joints of a spatial arm are stiff (Kd over a wrist
link's inertia is thousands of 1/s), so its explicit Dormand–Prince takes ~17,000 steps for the
60 s dual-UR5 capture and runs at 4–5× real time. Here the whole right-hand side — the base chart,
the PD law on a piecewise quintic reference, the feedforward and the bridge's ABA — is one SX
expression, and CVODES integrates it in C: variable-order BDF with Newton on the AD Jacobian
when the joints are stiff (URDF arms), Adams otherwise (the planar paper model; see
:func:`multistep_method`).
``SimulationSettings(integrator="cvodes")`` selects it; docs/simulation.md has the comparison.

A few integrators serve any time grid: each integrates over ``m = 2^k`` unit intervals of a
normalized time τ, and interval j carries its own start time and length in the controls, so
``t = a_j + τ h_j`` and ``dx/dτ = h_j f(t, x)``. A grid runs as calls of the largest ``2^k``
intervals that fit before the next restart point (a torque jump, a change of interval length, at
most :data:`CHUNK`). Each interval also carries the reference's quintic piece and the feedforward (``c0 + c1 t``), so
the controls are piecewise constant in τ, as CasADi's integrators expect.

The dynamics are those of :mod:`rlocp.simulation.simulator`: zero gravity, no base wrench, the
base integrated in a chart (planar ``(x, y, θ)``; free flyer ``(p, u)`` about an anchor that moves
to the current attitude after every chunk). With a free-floating base, zero gravity and the root
velocity in the base frame, ABA does not depend on the base pose, so it is evaluated at the
identity base.
"""

from __future__ import annotations

import hashlib
import time

import casadi as ca
import numpy as np
import pinocchio as pin

from rlocp.simulation.integrators import IntegrationRun, chart_for

#: Most intervals of normalized time per integrator call (a longer grid runs in several calls,
#: of 2^k intervals each). Every call restarts BDF at order 1, which costs steps and accuracy:
#: 48-interval calls took twice the steps of one call on the 600-interval dual-UR5 capture and
#: had 8× its base-rate error.
CHUNK = 1024

#: Largest rotation of the free-flyer chart within one chunk, rad (a chunk that turns the base
#: further is redone in shorter chunks, so the chart stays far from its singularity at 2π).
MAX_CHART_ANGLE = 1.0

#: CVODES runs at the settings' rtol and atol times this factor: its BDF's global error runs larger
#: than an explicit method's at the same local tolerance (docs/simulation.md measures both).
TOLERANCE_FACTOR = 0.1

_CACHE: dict = {}


def _fingerprint(model: pin.Model) -> str:
    return hashlib.sha256(model.saveToString().encode()).hexdigest()[:16]


def _exp_so3(u):
    """Rodrigues' exp([u]×) and the right-Jacobian inverse J_r(u)⁻¹ as SX, safe at u = 0."""
    th2 = ca.dot(u, u)
    small = th2 < 1e-8
    th2s = ca.if_else(small, 1.0, th2)
    th = ca.sqrt(th2s)
    U = ca.skew(u)
    a = ca.if_else(small, 1 - th2 / 6, ca.sin(th) / th)
    b = ca.if_else(small, 0.5 - th2 / 24, (1 - ca.cos(th)) / th2s)
    coef = ca.if_else(small, 1.0 / 12 + th2 / 720, 1 / th2s - (1 + ca.cos(th)) / (2 * th * ca.sin(th)))
    return ca.SX.eye(3) + a * U + b * (U @ U), ca.SX.eye(3) + 0.5 * U + coef * (U @ U)


class CompiledPlant:
    """The free-floating robot under ``τ = Kp (φ_d − φ) + Kd (φ̇_d − φ̇) + τ_ff(t)`` as a CVODES integrator.

    Parameters
    ----------
    robot : Robot
        The plant (its Pinocchio model; gravity is set to zero on a copy).
    kp, kd : float
        PD gains, N·m/rad and N·m·s/rad.
    rtol, atol : float
        The simulator's tolerances (CVODES gets them times :data:`TOLERANCE_FACTOR`).
    max_steps : int
        CVODES's step budget per integrator call.
    method : {"bdf", "adams"}
        CVODES's multistep method (:func:`multistep_method` chooses).
    torque_limit : float, optional
        Saturation of every joint torque, N·m (the closed loop's true plant).

    Notes
    -----
    The controls of interval j (``nu = 2 + 1 + 1 + 12 n + 2 n`` rows) are ``a_j``, ``h_j`` (s),
    the reference piece's start ``t_k`` (s) and ``1/h_k`` (1/s), its coefficients ``CD`` (6, 2n)
    (:meth:`rlocp.simulation.reference.JointReference.pieces`) and the feedforward ``c0``, ``c1``
    (N·m, N·m/s). The parameter is the anchor rotation, column-major (9,) (unused when planar).
    """

    def __init__(self, robot, kp: float, kd: float, rtol: float, atol: float, max_steps: int = 100000,
                 method: str = "bdf", torque_limit: float | None = None):
        self.robot = robot
        self.n, self.nb, self.nqb, self.nv = robot.n_phi, robot.nb, robot.nqb, robot.nv
        self.planar = robot.planar
        self.ns = 3 if self.planar else 6
        self.ny = self.ns + self.n + self.nv
        self.nu = 4 + 14 * self.n
        model = pin.Model(robot.model)
        model.gravity = pin.Motion.Zero()
        from rlocp import bridge  # noqa: PLC0415  (the compiled bridge, loaded on first use)
        self.aba = bridge.build_functions(model, [])["aba"]
        self.torque_limit = torque_limit
        self._dae_expr = self._dae(float(kp), float(kd))
        self._opts = {"abstol": float(atol) * TOLERANCE_FACTOR, "reltol": float(rtol) * TOLERANCE_FACTOR,
                      "max_num_steps": int(max_steps), "linear_multistep_method": method}
        self.method = method
        self._F: dict[int, ca.Function] = {}
        self.n_calls = 0

    def _integrator(self, m: int) -> ca.Function:
        """The integrator over ``m`` unit intervals of τ (built on first use, about 0.1–0.3 s)."""
        if m not in self._F:
            self._F[m] = ca.integrator(f"plant{m}", "cvodes", self._dae_expr, 0.0, np.arange(1.0, m + 1.0), self._opts)
        return self._F[m]

    def _dae(self, kp: float, kd: float) -> dict:
        n, nb, ns = self.n, self.nb, self.ns
        tau_ = ca.SX.sym("tau")
        x = ca.SX.sym("x", self.ny)
        anchor = ca.SX.sym("anchor", 9)
        u = ca.SX.sym("u", self.nu)
        sb, phi, v = x[:ns], x[ns:ns + n], x[ns + n:]
        t = u[0] + tau_ * u[1]
        s = (t - u[2]) * u[3]
        CD = ca.reshape(u[4:4 + 12 * n], 6, 2 * n)
        ref = (ca.vertcat(1, s, s ** 2, s ** 3, s ** 4, s ** 5).T @ CD).T
        ff = u[4 + 12 * n:4 + 13 * n] + u[4 + 13 * n:4 + 14 * n] * t
        torque = kp * (ref[:n] - phi) + kd * (ref[n:] - v[nb:]) + ff
        if self.torque_limit is not None:
            lim = float(self.torque_limit)
            torque = ca.fmin(ca.fmax(torque, -lim), lim)
        if self.planar:
            c, sn = ca.cos(sb[2]), ca.sin(sb[2])
            rate_b = ca.vertcat(c * v[0] - sn * v[1], sn * v[0] + c * v[1], v[2])
            q_id = ca.vertcat(0, 0, 1, 0, phi)
        else:
            E, Jinv = _exp_so3(sb[3:6])
            rate_b = ca.vertcat(ca.reshape(anchor, 3, 3) @ E @ v[:3], Jinv @ v[3:6])
            q_id = ca.vertcat(0, 0, 0, 0, 0, 0, 1, phi)
        acc = self.aba(q_id, v, ca.vertcat(ca.SX.zeros(nb), torque))
        return {"t": tau_, "x": x, "p": anchor, "u": u, "ode": u[1] * ca.vertcat(rate_b, v[nb:], acc)}

    # --- the chart ------------------------------------------------------------------------------
    def to_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chart state ``y`` (ny,) and anchor (9,) of a configuration and velocity."""
        chart = chart_for(self.robot, q)
        anchor = np.eye(3) if self.planar else chart.R_anchor
        return np.concatenate([chart.from_q(q[: self.nqb]), q[self.nqb:], v]), anchor

    def configurations(self, Y: np.ndarray, anchor: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (K, nq) of chart states ``Y`` (K, ny) about ``anchor``."""
        K, ns = len(Y), self.ns
        Q = np.empty((K, self.nqb + self.n))
        Q[:, self.nqb:] = Y[:, ns:ns + self.n]
        if self.planar:
            Q[:, :2], Q[:, 2], Q[:, 3] = Y[:, :2], np.cos(Y[:, 2]), np.sin(Y[:, 2])
        else:
            Q[:, :3] = Y[:, :3]
            for k in range(K):
                Q[k, 3:7] = pin.Quaternion(anchor @ pin.exp3(Y[k, 3:6])).normalized().coeffs()
        return Q

    def _reanchor(self, y: np.ndarray, anchor: np.ndarray) -> np.ndarray:
        if self.planar or not np.any(y[3:6]):
            return anchor
        R = pin.Quaternion(anchor @ pin.exp3(y[3:6])).normalized().matrix()
        y[3:6] = 0.0
        return R

    # --- the driver -----------------------------------------------------------------------------
    def run(self, y0: np.ndarray, anchor: np.ndarray, grid: np.ndarray, controls: np.ndarray,
            restart: np.ndarray | None = None):
        """Integrate over the intervals of ``grid``.

        Parameters
        ----------
        y0 : ndarray, shape (ny,)
            Chart state at ``grid[0]``.
        anchor : ndarray, shape (3, 3)
            Anchor rotation of ``y0``'s chart (identity when planar).
        grid : ndarray, shape (G,)
            Increasing times, s.
        controls : ndarray, shape (nu, G − 1)
            The controls of each interval (see the class notes; ``a_j`` and ``h_j`` are filled here).
        restart : ndarray of bool, shape (G − 1,), optional
            Intervals that must start a new integrator call (after a jump of the right-hand side,
            such as a zero-order-hold torque). A call also restarts where the interval length
            changes, since ``dx/dτ = h_j f`` jumps there: CVODES's multistep history does not
            survive a jump inside one call.

        Returns
        -------
        tuple
            ``(ok, message, Y, anchors, n_steps)``: chart states (G', ny) at the first G' grid
            points reached, the anchor (3, 3) of each, and CVODES's steps. ``ok`` False with a
            one-line message if CVODES failed; ``Y`` then ends at the last chunk that succeeded.
        """
        G = len(grid)
        y = np.array(y0, dtype=float)
        Y, anchors, steps = [y.copy()], [anchor], 0
        U = np.array(controls, dtype=float)
        h = np.diff(grid)
        cut = np.r_[True, np.abs(np.diff(h)) > 1e-9 * np.maximum(h[1:], h[:-1])] if G > 1 else np.zeros(0, bool)
        if restart is not None:
            cut |= np.asarray(restart, dtype=bool)
        starts = np.r_[np.flatnonzero(cut), G - 1]
        c0, m_max = 0, CHUNK
        while c0 < G - 1:
            m = min(m_max, int(starts[np.searchsorted(starts, c0, side="right")]) - c0)
            m = 1 << (m.bit_length() - 1)  # calls of 1, 2, 4, ... intervals: a few integrators serve any grid
            F = self._integrator(m)
            Uc = U[:, c0:c0 + m].copy()
            Uc[1] = h[c0:c0 + m]
            Uc[0] = grid[c0:c0 + m] - np.arange(m) * Uc[1]  # t = a_j + τ h_j on τ ∈ [j, j + 1]
            try:
                res = F(x0=y, p=anchor.T.ravel(), u=Uc)
            except RuntimeError as exc:
                return False, f"CVODES failed after t = {grid[c0]:.6g} s: {str(exc).splitlines()[-1][:160]}", \
                    np.array(Y), anchors, steps
            self.n_calls += 1
            steps += int(F.stats().get("nsteps", 0))
            X = np.array(res["xf"]).reshape(self.ny, m).T
            if not np.all(np.isfinite(X)):
                return False, f"the state became non-finite after t = {grid[c0]:.6g} s", np.array(Y), anchors, steps
            if not self.planar and m > 1 and np.max(np.linalg.norm(X[:, 3:6], axis=1)) > MAX_CHART_ANGLE:
                m_max = max(1, m // 4)  # the base turned far in one chunk: redo it in shorter chunks
                continue
            Y.extend(X)
            anchors.extend([anchor] * m)
            y = X[-1].copy()
            anchor = self._reanchor(y, anchor)
            c0 += m
        return True, "", np.array(Y), anchors, steps


def multistep_method(robot, q: np.ndarray, kd: float, dt: float) -> str:
    """``"bdf"`` if the PD law (13) makes the joints stiff on the scale of the output step, else ``"adams"``.

    The fastest joint mode under the damping is about ``λ = kd · λ_max((M⁻¹)_mm)`` (1/s) at the
    configuration ``q`` (nq,). With ``λ·dt > 10`` (``dt`` in s) the steps of a non-stiff method
    are bounded by stability, not accuracy: the dual UR5's light wrists give λ ≈ 10⁴ 1/s, the
    planar paper model's heavy links λ ≈ 10 1/s.
    """
    model = pin.Model(robot.model)
    data = model.createData()
    M = pin.crba(model, data, np.asarray(q, dtype=float))
    M = np.triu(M) + np.triu(M, 1).T
    nb = robot.nb
    lam = float(kd) * float(np.linalg.eigvalsh(np.linalg.inv(M)[nb:, nb:]).max())
    return "bdf" if lam * float(dt) > 10.0 else "adams"


def compiled_plant(robot, kp: float, kd: float, rtol: float, atol: float, max_steps: int = 100000,
                   method: str = "bdf", torque_limit: float | None = None) -> CompiledPlant:
    """A :class:`CompiledPlant`, built once per process for each model, gains, tolerances, method and limit."""
    key = (_fingerprint(robot.model), robot.planar, float(kp), float(kd), float(rtol), float(atol), int(max_steps),
           method, torque_limit)
    if key not in _CACHE:
        if len(_CACHE) > 16:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = CompiledPlant(robot, kp, kd, rtol, atol, max_steps, method, torque_limit)
    return _CACHE[key]


def reference_controls(plant: CompiledPlant, ref, grid: np.ndarray, ff_t: np.ndarray | None,
                       ff: np.ndarray | None, zoh: bool) -> np.ndarray:
    """Controls (nu, G − 1) of the intervals of ``grid``: the reference piece and feedforward of each.

    Parameters
    ----------
    ref : JointReference
        φ_d(t); each interval of ``grid`` must lie inside one of its pieces.
    ff_t, ff : ndarray, shapes (K,), (K, n), or None
        Feedforward samples (s, N·m): held from each sample (``zoh``) or linear between them.
    """
    n = plant.n
    lo, hi = grid[:-1], grid[1:]
    t_k, inv_h, CD = ref.pieces(0.5 * (lo + hi))
    U = np.zeros((plant.nu, len(lo)))
    U[2], U[3] = t_k, inv_h
    U[4:4 + 12 * n] = CD.transpose(0, 2, 1).reshape(len(lo), -1).T  # column-major (6, 2n) per interval
    if ff is not None:
        mid = 0.5 * (lo + hi)
        k = np.clip(np.searchsorted(ff_t, mid, side="right") - 1, 0, len(ff_t) - 1)
        if zoh:
            U[4 + 12 * n:4 + 13 * n] = ff[k].T
        else:
            f0 = np.stack([np.interp(lo, ff_t, ff[:, i]) for i in range(n)])
            f1 = np.stack([np.interp(hi, ff_t, ff[:, i]) for i in range(n)])
            slope = (f1 - f0) / np.maximum(hi - lo, 1e-300)
            U[4 + 12 * n:4 + 13 * n] = f0 - slope * lo
            U[4 + 13 * n:] = slope
    return U


def integrate_compiled(robot, settings, ref, ff: np.ndarray | None, ff_t: np.ndarray | None,
                       q0: np.ndarray, v0: np.ndarray, t_out: np.ndarray) -> IntegrationRun:
    """The ``integrator="cvodes"`` path of :func:`~rlocp.simulation.simulate`.

    Integrates from ``t_out[0]`` with the state ``(q0, v0)`` and records ``t_out`` (K,), s. The grid
    is the output times and the reference's samples, so no interval straddles a piece or a
    feedforward jump. Returns the :class:`IntegrationRun` (``n_steps``: CVODES's steps).
    """
    wall0 = time.perf_counter()
    method = multistep_method(robot, q0, settings.kd, settings.dt)
    plant = compiled_plant(robot, settings.kp, settings.kd, settings.rtol, settings.atol, method=method)
    tol = 1e-12 * max(1.0, abs(float(t_out[-1])))
    inner = ref.t[(ref.t > t_out[0] + tol) & (ref.t < t_out[-1] - tol)]
    grid = np.union1d(t_out, inner)
    grid = grid[np.r_[True, np.diff(grid) > tol]]
    zoh = settings.feedforward == "zoh"
    U = reference_controls(plant, ref, grid, ff_t, ff, zoh)
    restart = np.isin(grid[:-1], ff_t[1:-1]) if (ff is not None and zoh) else None
    y0, anchor = plant.to_state(np.asarray(q0, dtype=float), np.asarray(v0, dtype=float))
    ok, msg, Y, anchors, steps = plant.run(y0, anchor, grid, U, restart)
    G = len(Y)
    keep = np.isin(grid[:G], t_out)
    run = IntegrationRun(success=ok, message=msg)
    Qs = [plant.configurations(Y[i:i + 1], anchors[i])[0] for i in np.flatnonzero(keep)] if not plant.planar \
        else list(plant.configurations(Y[keep], np.eye(3)))
    run.t = [float(x) for x in grid[:G][keep]]
    run.q = Qs
    run.v = [y[plant.ns + plant.n:].copy() for y in Y[keep]]
    run.n_steps = steps
    run.method = method
    run.wall_time = time.perf_counter() - wall0
    return run

