"""A torque-free tumbling rigid body: Euler's equations, attitude on SO(3), closed forms.

:class:`TumblingTarget` implements the target contract :class:`rlocp.models.target.MovingTarget`
(grapple kinematics, ``pose``, ``angular_velocity``, ``shape``, bound to its epoch) for a body with
an inertia tensor, so its angular velocity precesses and nutates unless it spins about a principal
axis.

The motion (docs/targets.md, with the derivations and references) is, in the principal frame,

* a spin about a principal axis: ``R(τ) = exp([ω_w]× τ)·R₀``, the constant-spin target;
* the symmetric top (two equal moments): ``R(τ) = exp([L_w/I⊥]× τ)·R₀·exp([e_s]× κτ)`` with
  ``κ = L_s (1/I_s − 1/I⊥)``, exact;
* the asymmetric body: ω from Jacobi's elliptic functions (``scipy.special.ellipj``; Landau &
  Lifshitz, Mechanics §37); the attitude from the Euler angles θ, ψ of the body axes about the
  fixed angular momentum (algebraic in ω) and φ, whose rate is a closed-form periodic function
  integrated by composite Gauss–Legendre quadrature to ~1e-14 rad;
* otherwise (the separatrix ``L² = 2E·I₂``, or on request) Euler's equations and ``Ṙ = R[ω]×``
  integrated by DOP853 with rtol = atol = 1e-12 and dense output, projected on SO(3).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from scipy.special import ellipj, ellipk, ellipkinc

from rlocp.errors import InputError
from rlocp.models.shapes import Shape
from rlocp.models.target import _rotation, check_epoch, unbound

#: Tolerance on a unit quaternion's norm and on a rotation matrix's orthonormality.
UNIT_TOL = 1e-6
#: Relative tolerance under which two principal moments count as equal (symmetric top).
SYMMETRIC_TOL = 1e-9
#: Relative tolerance of the separatrix |L² − 2E·I₂| (integrated there) and of a principal spin.
DEGENERATE_TOL = 1e-9
#: DOP853 tolerances of the integrated motion.
RTOL, ATOL = 1e-12, 1e-12
PROPAGATIONS = ("closed-form", "integrate")
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(20)


def _hat(w) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rot_axis(axis: int, angle) -> np.ndarray:
    """Rotations about a coordinate axis, shape (K, 3, 3), for angles of shape (K,)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[..., axis, axis] = 1.0
    R[..., i, i], R[..., i, j], R[..., j, i], R[..., j, j] = c, -s, s, c
    return R


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion in (x, y, z, w) order (Pinocchio, scipy), shape (3, 3)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _project_so3(R: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


class _Motion:
    """Body-frame angular velocity and attitude of a torque-free body, vectorized over time.

    Parameters
    ----------
    inertia : ndarray, shape (3, 3)
        Body-frame inertia, kg·m² (SPD).
    R0 : ndarray, shape (3, 3)
        Attitude body → world at τ = 0.
    w0 : ndarray, shape (3,)
        Body-frame angular velocity at τ = 0, rad/s.
    integrate : bool
        Always integrate numerically.
    """

    def __init__(self, inertia: np.ndarray, R0: np.ndarray, w0: np.ndarray, integrate: bool):
        self.I, self.R0, self.w0 = inertia, R0, w0
        J, V = np.linalg.eigh(inertia)  # ascending principal moments
        if np.linalg.det(V) < 0:
            V[:, 2] = -V[:, 2]
        self.J, self.V = J, V
        wp = V.T @ w0
        Lp = J * wp
        self.L_world = R0 @ (inertia @ w0)
        nL, nw = np.linalg.norm(Lp), np.linalg.norm(wp)
        if integrate:
            self.kind = "integrated"
        elif nw == 0.0 or np.linalg.norm(np.cross(Lp, wp)) <= DEGENERATE_TOL * nL * nw:
            self.kind = "principal spin"
        elif J[2] - J[0] <= SYMMETRIC_TOL * J[2] or J[1] - J[0] <= SYMMETRIC_TOL * J[2] \
                or J[2] - J[1] <= SYMMETRIC_TOL * J[2]:
            self.kind = "symmetric"
            self._setup_symmetric(wp, Lp)
        elif abs(nL ** 2 - float(J @ wp ** 2) * J[1]) <= DEGENERATE_TOL * nL ** 2:
            self.kind = "integrated"  # the separatrix: hyperbolic functions; integrate instead
        else:
            self.kind = "elliptic"
            self._setup_elliptic(wp)
        self._sol = None

    # --- symmetric top ----------------------------------------------------------------
    def _setup_symmetric(self, wp, Lp):
        J = self.J
        if J[2] - J[0] <= SYMMETRIC_TOL * J[2]:
            self.axis, self.I_perp = 2, float(J.mean())  # a spherical body: κ = 0
        elif J[1] - J[0] <= SYMMETRIC_TOL * J[2]:
            self.axis, self.I_perp = 2, 0.5 * float(J[0] + J[1])
        else:
            self.axis, self.I_perp = 0, 0.5 * float(J[1] + J[2])
        s = self.axis
        self.kappa = float(Lp[s] * (1.0 / J[s] - 1.0 / self.I_perp))
        self.Lp0 = Lp

    # --- asymmetric body: Jacobi elliptic functions -------------------------------------
    def _setup_elliptic(self, wp):
        J1, J2, J3 = self.J
        E2 = float(self.J @ wp ** 2)  # 2E
        L2 = float(self.J ** 2 @ wp ** 2)
        A1 = np.sqrt(max(E2 * J3 - L2, 0.0) / (J1 * (J3 - J1)))
        A3 = np.sqrt(max(L2 - E2 * J1, 0.0) / (J3 * (J3 - J1)))
        if L2 > E2 * J2:  # the polhode circles axis 3: ω = (a cn, b sn, c dn)
            self.case = 1
            A2 = np.sqrt(max(E2 * J3 - L2, 0.0) / (J2 * (J3 - J2)))
            c = np.copysign(A3, wp[2])
            a, b = A1, np.copysign(A2, c)
            lam = (J3 - J2) * A2 * A3 / (J1 * A1)
            m = (J2 - J1) * A1 * A2 / (lam * J3 * A3)
            u0 = ellipkinc(np.arctan2(wp[1] / b, wp[0] / a), m)
        else:  # the polhode circles axis 1: ω = (a dn, b sn, c cn)
            self.case = 2
            A2 = np.sqrt(max(L2 - E2 * J1, 0.0) / (J2 * (J2 - J1)))
            a = np.copysign(A1, wp[0])
            c, b = A3, np.copysign(A2, a)
            lam = (J2 - J1) * A1 * A2 / (J3 * A3)
            m = (J3 - J2) * A2 * A3 / (lam * J1 * A1)
            u0 = ellipkinc(np.arctan2(wp[1] / b, wp[2] / c), m)
        self.amp, self.lam, self.m, self.u0 = np.array([a, b, c]), lam, min(m, 1.0), u0
        self.L = np.sqrt(L2)
        # φ̇ has the period of ω₁², ω₂²: 2K/λ; composite Gauss–Legendre panels over one period
        K, Kp = ellipk(self.m), ellipk(1.0 - self.m)
        self.period = 2.0 * K / lam
        n_panels = int(max(64, np.ceil(16.0 * K / Kp)))
        self.h = self.period / n_panels
        starts = np.arange(n_panels) * self.h
        panel = self._phi_quadrature(starts, starts + self.h)
        self.phi_cum = np.concatenate([[0.0], np.cumsum(panel)])
        th0, ps0 = self._theta_psi(self.omega_principal(np.zeros(1)))
        self.B0T = np.swapaxes(_rot_axis(0, th0) @ _rot_axis(2, ps0), -1, -2)[0]

    def omega_principal(self, tau: np.ndarray) -> np.ndarray:
        """ω in the principal frame at times τ, shape (K, 3), rad/s (elliptic case)."""
        sn, cn, dn, _ = ellipj(self.lam * tau + self.u0, self.m)
        f = (cn, sn, dn) if self.case == 1 else (dn, sn, cn)
        return np.stack([self.amp[i] * f[i] for i in range(3)], axis=-1)

    def _phi_rate(self, tau):
        w = self.omega_principal(tau)
        J = self.J
        return self.L * (J[0] * w[..., 0] ** 2 + J[1] * w[..., 1] ** 2) / (
            (J[0] * w[..., 0]) ** 2 + (J[1] * w[..., 1]) ** 2)

    def _phi_quadrature(self, lo, hi):
        half = 0.5 * (hi - lo)
        x = (0.5 * (hi + lo))[:, None] + half[:, None] * _GL_NODES[None, :]
        return half * (self._phi_rate(x) @ _GL_WEIGHTS)

    def _phi(self, tau):
        """φ(τ) − φ(0), rad."""
        n = np.floor(tau / self.period)
        r = tau - n * self.period
        j = np.clip(np.floor(r / self.h).astype(int), 0, len(self.phi_cum) - 2)
        return n * self.phi_cum[-1] + self.phi_cum[j] + self._phi_quadrature(j * self.h, r)

    def _theta_psi(self, wp):
        Lp = self.J * wp
        return np.arccos(np.clip(Lp[..., 2] / self.L, -1.0, 1.0)), np.arctan2(Lp[..., 0], Lp[..., 1])

    # --- numerical integration ---------------------------------------------------------
    def _integrated(self, tau: np.ndarray):
        lo, hi = min(0.0, float(tau.min())), max(0.0, float(tau.max()))
        if self._sol is None or lo < self._sol[0] or hi > self._sol[1]:
            from scipy.integrate import solve_ivp  # noqa: PLC0415
            old = self._sol or (0.0, 0.0)
            lo, hi = min(lo, 2 * old[0]), max(hi, 2 * old[1])
            I, Iinv = self.I, np.linalg.inv(self.I)

            def rhs(_t, y):
                w, R = y[:3], y[3:].reshape(3, 3)
                return np.concatenate([Iinv @ np.cross(I @ w, w), (R @ _hat(w)).ravel()])

            y0 = np.concatenate([self.w0, self.R0.ravel()])
            atol = np.concatenate([np.full(3, ATOL * max(np.abs(self.w0).max(), 1e-300)), np.full(9, ATOL)])
            sols = [solve_ivp(rhs, (0.0, end), y0, method="DOP853", rtol=RTOL, atol=atol, dense_output=True)
                    if end != 0.0 else None for end in (lo, hi)]
            self._sol = (lo, hi, sols)
        y = np.zeros((tau.size, 12))
        for sol, sel in zip(self._sol[2], (tau < 0.0, tau >= 0.0)):
            if np.any(sel):
                y[sel] = sol.sol(tau[sel]).T if sol is not None else np.concatenate([self.w0, self.R0.ravel()])
        return y[:, :3], _project_so3(y[:, 3:].reshape(-1, 3, 3))

    # --- the interface -----------------------------------------------------------------
    def state(self, tau) -> tuple[np.ndarray, np.ndarray]:
        """Body angular velocity (K, 3), rad/s, and attitude body → world (K, 3, 3) at times τ (K,)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        V = self.V
        if self.kind == "principal spin":
            ww = self.R0 @ self.w0
            return np.tile(self.w0, (tau.size, 1)), np.array([_rotation(ww, t) @ self.R0 for t in tau])
        if self.kind == "integrated":
            return self._integrated(tau)
        if self.kind == "symmetric":
            s = self.axis
            B = _rot_axis(s, self.kappa * tau)  # exp([e_s]× κτ)
            Lp = np.einsum("kji,j->ki", B, self.Lp0)  # Bᵀ L_p0
            wp = Lp / self.I_perp
            wp[:, s] += self.kappa
            Lw = self.L_world / self.I_perp
            R = np.array([_rotation(Lw, t) for t in tau]) @ (self.R0 @ V) @ B @ V.T
            return wp @ V.T, R
        wp = self.omega_principal(tau)
        th, ps = self._theta_psi(wp)
        R_lp = _rot_axis(2, self._phi(tau)) @ _rot_axis(0, th) @ _rot_axis(2, ps)
        R = (self.R0 @ V) @ self.B0T @ R_lp @ V.T
        return wp @ V.T, R


@dataclass(frozen=True)
class TumblingTarget:
    """A rigid target tumbling torque-free about its centre of mass (spatial problems only).

    The body frame has its origin at the centre of mass; the shape, the inertia, the grapple
    points and their normals are given in it. ``R`` is the rotation body → world.

    Attributes
    ----------
    inertia : tuple
        Inertia about the CoM in the body frame, kg·m²: a symmetric positive-definite 3×3 matrix,
        or its 3 principal moments (the body axes are then the principal axes).
    attitude : tuple
        Attitude body → world at the epoch (``state_at``): a unit quaternion in (x, y, z, w)
        order (Pinocchio and scipy's), or a 3×3 rotation matrix.
    omega : tuple of float
        Angular velocity at the epoch, rad/s, 3 entries, in the frame ``omega_frame``.
    omega_frame : {"body", "world"}
        The frame of ``omega`` (stated explicitly; no default).
    center : tuple of float
        Centre of mass in world coordinates at the epoch, m.
    grapple_points : tuple of tuple of float
        One grapple point per arm in the body frame, m; on the shape's surface.
    normals : tuple of tuple of float
        Outward normals at the grapple points in the body frame (normalized here).
    shape : Shape
        The body's shape for clearance (``Sphere``, ``Box``, ``Cylinder``), body frame.
    velocity : tuple of float
        Constant velocity of the centre of mass in the world, m/s (default at rest).
    state_at : {"start", "capture"}
        The epoch of ``attitude``, ``omega`` and ``center``: t = 0 (default) or the capture
        time T (an estimate propagated to the capture).
    propagation : {"closed-form", "integrate"}
        The closed forms (default) or DOP853 integration of Euler's equations.
    surface_tolerance : float
        Largest distance of a grapple point from the shape's surface, m.
    epoch : float or None
        The capture time T the target is bound to, s (:meth:`at_epoch`; a Problem sets it).
    """

    inertia: tuple
    attitude: tuple
    omega: tuple[float, float, float]
    omega_frame: str
    center: tuple[float, float, float]
    grapple_points: tuple[tuple[float, ...], ...]
    normals: tuple[tuple[float, ...], ...]
    shape: Shape
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    state_at: str = "start"
    propagation: str = "closed-form"
    surface_tolerance: float = 1e-3
    epoch: float | None = None

    # --- checks ------------------------------------------------------------------------
    def validate(self, planar: bool, n_arms: int) -> None:
        """Check every field; raise :class:`InputError` with a one-line message naming it."""
        if planar:
            raise InputError("a TumblingTarget is spatial (3-D); planar problems use Target")
        self.inertia_matrix()
        self.initial_rotation()
        for name in ("omega", "center", "velocity"):
            v = self._vector(name, (3,))
            if not np.all(np.isfinite(v)):
                raise InputError(f"target.{name} contains NaN or inf")
        if self.omega_frame not in ("body", "world"):
            raise InputError(f"target.omega_frame must be 'body' or 'world', not {self.omega_frame!r}")
        if self.state_at not in ("start", "capture"):
            raise InputError(f"target.state_at must be 'start' or 'capture', not {self.state_at!r}")
        check_epoch(self.epoch)
        if self.propagation not in PROPAGATIONS:
            raise InputError(f"target.propagation must be one of {', '.join(PROPAGATIONS)}, not {self.propagation!r}")
        if not isinstance(self.shape, Shape):
            raise InputError(f"target.shape must be an rlocp Sphere, Box or Cylinder, got {type(self.shape).__name__}")
        self.shape.validate()
        tol = self.surface_tolerance
        if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
            raise InputError(f"target.surface_tolerance must be a positive number of m, got {tol!r}")
        g = self._vector("grapple_points", (n_arms, 3))
        n = self._vector("normals", (n_arms, 3))
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(n))):
            raise InputError("target.grapple_points or target.normals contain NaN or inf")
        off = self.shape.surface_distance(g)
        eps = 1e-4 * self.shape.bounding_radius
        for k in range(n_arms):
            if abs(off[k]) > tol:
                raise InputError(f"target.grapple_points[{k}] = {g[k].tolist()} is {off[k]:+.4g} m off the "
                                 f"shape's surface (tolerance {tol:g} m)")
            nk = np.linalg.norm(n[k])
            if nk == 0:
                raise InputError(f"target.normals[{k}] is zero")
            u = n[k] / nk
            if not self.shape.surface_distance(g[k] + eps * u) > self.shape.surface_distance(g[k] - eps * u):
                raise InputError(f"target.normals[{k}] = {n[k].tolist()} does not point out of the shape")

    def _vector(self, name: str, shape: tuple) -> np.ndarray:
        try:
            v = np.asarray(getattr(self, name), dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"target.{name} must be numbers, got {getattr(self, name)!r}") from None
        if v.shape != shape:
            raise InputError(f"target.{name} must have shape {shape}, got {v.shape}")
        return v

    def inertia_matrix(self) -> np.ndarray:
        """Body-frame inertia, shape (3, 3), kg·m²; :class:`InputError` unless SPD and physical."""
        try:
            I = np.asarray(self.inertia, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"target.inertia must be numbers (kg·m²), got {self.inertia!r}") from None
        if I.shape == (3,):
            I = np.diag(I)
        if I.shape != (3, 3):
            raise InputError(f"target.inertia must be 3 principal moments or a 3×3 matrix, got shape {I.shape}")
        if not np.all(np.isfinite(I)):
            raise InputError("target.inertia contains NaN or inf")
        scale = np.abs(I).max()
        if scale == 0 or np.abs(I - I.T).max() > 1e-9 * scale:
            raise InputError("target.inertia must be a symmetric positive-definite matrix (kg·m²)")
        J = np.linalg.eigvalsh(I)
        if J[0] <= 0:
            raise InputError("target.inertia is not positive definite "
                             f"(principal moments {np.round(J, 6).tolist()} kg·m²)")
        if J[0] + J[1] < J[2] * (1 - 1e-9):
            raise InputError(f"target.inertia's principal moments {np.round(J, 6).tolist()} kg·m² violate the "
                             "triangle inequality of a rigid body")
        return 0.5 * (I + I.T)

    def initial_rotation(self) -> np.ndarray:
        """Attitude at the epoch, body → world, shape (3, 3); :class:`InputError` if not a rotation."""
        try:
            a = np.asarray(self.attitude, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"target.attitude must be numbers, got {self.attitude!r}") from None
        if not np.all(np.isfinite(a)):
            raise InputError("target.attitude contains NaN or inf")
        if a.shape == (4,):
            norm = np.linalg.norm(a)
            if abs(norm - 1.0) > UNIT_TOL:
                raise InputError(f"target.attitude quaternion (x, y, z, w) must have unit norm, got norm {norm:.9g}")
            return quaternion_to_matrix(a)
        if a.shape == (3, 3):
            if np.abs(a.T @ a - np.eye(3)).max() > UNIT_TOL or np.linalg.det(a) < 0:
                raise InputError("target.attitude matrix is not a rotation (orthonormal, det +1)")
            return _project_so3(a)
        raise InputError(f"target.attitude must be a quaternion (x, y, z, w) or a 3×3 rotation, got shape {a.shape}")

    # --- motion ------------------------------------------------------------------------
    @cached_property
    def motion(self) -> _Motion:
        """The propagated motion (built once per target; DOP853 solutions cached in it)."""
        R0 = self.initial_rotation()
        w = np.asarray(self.omega, dtype=float)
        w_body = R0.T @ w if self.omega_frame == "world" else w
        return _Motion(self.inertia_matrix(), R0, w_body, self.propagation == "integrate")

    def parameters(self) -> dict:
        """The target's fields as JSON-ready values (``run.json``), with the closed form used."""
        def lst(x):
            return np.asarray(x, dtype=float).tolist()
        return {"class": "TumblingTarget", "inertia": lst(self.inertia_matrix()), "attitude": lst(self.attitude),
                "omega": lst(self.omega), "omega_frame": self.omega_frame, "center": lst(self.center),
                "velocity": lst(self.velocity), "grapple_points": lst(self.grapple_points),
                "normals": lst(self.normals), "shape": {"type": type(self.shape).__name__,
                                                        "size": lst(self.shape.size_vector())},
                "state_at": self.state_at, "propagation": self.propagation, "motion": self.motion.kind}

    @property
    def dim(self) -> int:
        """3 (spatial only)."""
        return 3

    @property
    def radius(self) -> float:
        """Bounding radius of the shape, m (a conservative sphere for code that needs one)."""
        return self.shape.bounding_radius

    def at_epoch(self, T: float) -> "TumblingTarget":
        """A copy bound to the capture time ``T``, s (:class:`~rlocp.models.target.MovingTarget`)."""
        return replace(self, epoch=float(T))

    def _tau(self, t):
        """Time since the epoch of the state, s: t − T when ``state_at == "capture"``, else t."""
        if self.state_at != "capture":
            return np.asarray(t, dtype=float) - 0.0
        if self.epoch is None:
            raise unbound(self)
        return np.asarray(t, dtype=float) - float(self.epoch)

    def states(self, ts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centres (K, 3) m, attitudes body → world (K, 3, 3) and world angular velocities (K, 3)
        rad/s at the times ``ts`` (K,) s."""
        tau = np.atleast_1d(self._tau(ts))
        wb, R = self.motion.state(tau)
        c = np.asarray(self.center, dtype=float) + tau[:, None] * np.asarray(self.velocity, dtype=float)
        return c, R, np.einsum("kij,kj->ki", R, wb)

    def poses(self, ts) -> tuple[np.ndarray, np.ndarray]:
        """Centres, shape (K, 3), m, and rotations body → world, shape (K, 3, 3), at times ``ts`` (K,) s."""
        c, R, _ = self.states(ts)
        return c, R

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Centre (3,), m, and rotation body → world (3, 3) at time t, s."""
        c, R = self.poses([t])
        return c[0], R[0]

    def angular_velocity(self, t: float) -> np.ndarray:
        """Angular velocity in world axes at time t, shape (3,), rad/s."""
        return self.states([t])[2][0]

    def omega_body(self, ts) -> np.ndarray:
        """Angular velocity in body axes at times ``ts`` (K,), shape (K, 3), rad/s."""
        return self.motion.state(np.atleast_1d(self._tau(ts)))[0]

    def grapple_positions(self, t: float) -> np.ndarray:
        """World positions of the grapple points at time t, shape (n_arms, 3), m."""
        c, R = self.pose(t)
        return c + np.asarray(self.grapple_points, dtype=float) @ R.T

    def grapple_velocities(self, t: float) -> np.ndarray:
        """World velocities ``v_c + ω × (p − c)`` of the grapple points at time t, shape (n_arms, 3), m/s."""
        c, R, w = (x[0] for x in self.states([t]))
        r = np.asarray(self.grapple_points, dtype=float) @ R.T
        return np.asarray(self.velocity, dtype=float) + np.cross(w, r)

    def grapple_normals(self, t: float) -> np.ndarray:
        """Outward unit normals at the grapple points in world axes at time t, shape (n_arms, 3)."""
        n = np.asarray(self.normals, dtype=float)
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        return n @ self.pose(t)[1].T
