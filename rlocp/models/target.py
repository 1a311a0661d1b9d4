"""The target contract and the constant-spin target, a disc (planar) or sphere (spatial) spinning
about its fixed centre.

:class:`MovingTarget` is the protocol of every target: :class:`Target` here and the torque-free
rigid body :class:`rlocp.models.tumbling.TumblingTarget` implement it (docs/targets.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np

from rlocp.errors import InputError
from rlocp.models.shapes import Sphere


def _rotation(omega: np.ndarray, angle_time: float) -> np.ndarray:
    """Rotation matrix exp([ω]× t) for ω in rad/s, shape (3,), and t in s (Rodrigues)."""
    theta_vec = omega * angle_time
    theta = np.linalg.norm(theta_vec)
    if theta < 1e-15:
        return np.eye(3)
    k = theta_vec / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


@runtime_checkable
class MovingTarget(Protocol):
    """The contract of a target: its motion bound to its epoch.

    A target's data may be stated at the capture time T (``Target.points_at``,
    ``TumblingTarget.state_at``), so its motion depends on T. :meth:`at_epoch` binds it to T once
    (a :class:`rlocp.problem.Problem` binds its target to its T); after that every query takes
    the time t alone. A target whose data are stated at t = 0 needs no binding.

    Attributes and methods (times in s, world coordinates, m):

    * ``epoch``: the capture time T it is bound to, s, or None;
    * ``dim`` (2 planar, 3 spatial), ``shape`` (:class:`rlocp.models.shapes.Shape`, body frame);
    * ``validate(planar, n_arms)``, ``parameters()`` (the fields as JSON, without the epoch);
    * ``at_epoch(T)``: a copy bound to T;
    * ``pose(t)`` → centre (dim,), rotation body → world (3, 3); ``poses(ts)`` → (K, dim), (K, 3, 3);
    * ``angular_velocity(t)`` → (3,) rad/s, world axes;
    * ``grapple_positions(t)``, ``grapple_velocities(t)`` (m/s), ``grapple_normals(t)`` (unit,
      outward) → (n_arms, dim).
    """

    epoch: float | None

    @property
    def dim(self) -> int: ...

    @property
    def shape(self): ...

    def validate(self, planar: bool, n_arms: int) -> None: ...

    def parameters(self) -> dict: ...

    def at_epoch(self, T: float) -> "MovingTarget": ...

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]: ...

    def poses(self, ts) -> tuple[np.ndarray, np.ndarray]: ...

    def angular_velocity(self, t: float) -> np.ndarray: ...

    def grapple_positions(self, t: float) -> np.ndarray: ...

    def grapple_velocities(self, t: float) -> np.ndarray: ...

    def grapple_normals(self, t: float) -> np.ndarray: ...


def check_epoch(epoch) -> None:
    """Raise :class:`InputError` unless ``epoch`` is None or a finite time in s."""
    if epoch is not None and (isinstance(epoch, bool) or not isinstance(epoch, (int, float))
                              or not np.isfinite(epoch)):
        raise InputError(f"target.epoch must be None or a finite time in s, got {epoch!r}")


def unbound(target) -> InputError:
    """The one-line error of a target stated at T that was never bound to it."""
    return InputError(f"this {type(target).__name__} is stated at the capture time but not bound to one: "
                      "use target.at_epoch(T) (a Problem binds its target to its T)")


@dataclass(frozen=True)
class Target:
    """A rigid target spinning at constant rate about its fixed centre.

    Attributes
    ----------
    center : tuple of float
        Centre of mass in world coordinates, m; 2 entries (planar) or 3 (spatial).
    radius : float
        Radius of the disc or sphere, m (the paper: 0.5).
    spin : float or tuple of float
        Angular velocity, rad/s: a scalar about z (planar, counter-clockwise positive) or a
        vector (spatial).
    grapple_points : tuple of tuple of float
        One grapple point per arm, world coordinates in m, at the epoch ``points_at``.
    points_at : {"capture", "start"}
        Whether ``grapple_points`` are the positions at the capture time T (the paper's
        reading, the default) or at t = 0.
    epoch : float or None
        The capture time T the target is bound to, s (:meth:`at_epoch`; a Problem sets it).
    """

    center: tuple[float, ...]
    radius: float
    spin: float | tuple[float, ...]
    grapple_points: tuple[tuple[float, ...], ...]
    points_at: str = "capture"
    epoch: float | None = None

    def validate(self, planar: bool, n_arms: int) -> None:
        """Check shapes and values; raise :class:`InputError` naming the bad field."""
        dim = 2 if planar else 3
        c = np.asarray(self.center, dtype=float)
        if c.shape != (dim,):
            raise InputError(f"target.center must have {dim} entries, got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise InputError("target.center contains NaN or inf")
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise InputError(f"target.radius must be a positive number, got {self.radius}")
        w = np.asarray(self.spin, dtype=float)
        if w.shape != (() if planar else (3,)):
            raise InputError("target.spin must be a scalar (planar) or 3 entries (spatial), "
                             f"got shape {w.shape}")
        if not np.all(np.isfinite(w)):
            raise InputError("target.spin contains NaN or inf")
        g = np.asarray(self.grapple_points, dtype=float)
        if g.shape != (n_arms, dim):
            raise InputError(f"target.grapple_points must have shape ({n_arms}, {dim}), got {g.shape}")
        if not np.all(np.isfinite(g)):
            raise InputError("target.grapple_points contain NaN or inf")
        if self.points_at not in ("capture", "start"):
            raise InputError(f"target.points_at must be 'capture' or 'start', not {self.points_at!r}")
        check_epoch(self.epoch)

    def at_epoch(self, T: float) -> "Target":
        """A copy bound to the capture time ``T``, s (:class:`MovingTarget`)."""
        return replace(self, epoch=float(T))

    @property
    def dim(self) -> int:
        """2 (planar) or 3 (spatial)."""
        return len(self.center)

    def omega_vector(self) -> np.ndarray:
        """Angular velocity as a 3-vector, rad/s."""
        w = np.asarray(self.spin, dtype=float)
        return np.array([0.0, 0.0, float(w)]) if w.ndim == 0 else w

    @property
    def shape(self) -> Sphere:
        """The disc/sphere ``Sphere(radius)`` about the body origin (the centre)."""
        return Sphere(float(self.radius))

    def _epoch(self) -> float:
        """The epoch of the grapple points, s: T when ``points_at == "capture"``, else 0."""
        if self.points_at != "capture":
            return 0.0
        if self.epoch is None:
            raise unbound(self)
        return float(self.epoch)

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Centre and attitude at time t.

        The body frame is the world frame at the epoch of the grapple points (T when
        ``points_at == "capture"``, else 0), turned by ``exp([ω]× (t − epoch))``.

        Parameters
        ----------
        t : float
            Time in s.

        Returns
        -------
        center : ndarray, shape (dim,)
            Centre in world coordinates, m (fixed).
        R : ndarray, shape (3, 3)
            Rotation body → world (planar: about z).
        """
        return np.asarray(self.center, dtype=float).copy(), _rotation(self.omega_vector(), t - self._epoch())

    def poses(self, ts) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pose` at every time of ``ts``.

        Parameters
        ----------
        ts : array_like, shape (K,)
            Times in s.

        Returns
        -------
        centers : ndarray, shape (K, dim)
            m.
        R : ndarray, shape (K, 3, 3)
            Rotations body → world.
        """
        ts = np.atleast_1d(np.asarray(ts, dtype=float))
        c = np.asarray(self.center, dtype=float)
        epoch = self._epoch()
        R = np.array([_rotation(self.omega_vector(), t - epoch) for t in ts]).reshape(len(ts), 3, 3)
        return np.tile(c, (len(ts), 1)), R

    def angular_velocity(self, t: float) -> np.ndarray:
        """Angular velocity in world axes, rad/s, shape (3,) (constant)."""
        return self.omega_vector().copy()

    def parameters(self) -> dict:
        """The target's fields as JSON-ready values (``run.json``)."""
        spin = self.spin if np.ndim(self.spin) == 0 else [float(x) for x in self.spin]
        return {"center": [float(x) for x in self.center], "radius": float(self.radius), "spin": spin,
                "grapple_points": [[float(x) for x in p] for p in self.grapple_points], "points_at": self.points_at}

    def _embed(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.concatenate([x, np.zeros(3 - x.shape[-1])]) if x.shape[-1] < 3 else x

    def grapple_positions(self, t: float) -> np.ndarray:
        """Grapple point positions at time t.

        Parameters
        ----------
        t : float
            Time in s.

        Returns
        -------
        ndarray, shape (n_arms, dim)
            World positions in m.
        """
        R = _rotation(self.omega_vector(), t - self._epoch())
        c = self._embed(self.center)
        out = [(c + R @ (self._embed(p) - c))[: self.dim] for p in self.grapple_points]
        return np.array(out)

    def grapple_velocities(self, t: float) -> np.ndarray:
        """Grapple point velocities ω × (p − c) at time t, shape (n_arms, dim), m/s."""
        c = self._embed(self.center)
        w = self.omega_vector()
        return np.array([np.cross(w, self._embed(p) - c)[: self.dim] for p in self.grapple_positions(t)])

    def grapple_normals(self, t: float) -> np.ndarray:
        """Outward unit normals (p − c)/|p − c| at the grapple points, shape (n_arms, dim)."""
        d = self.grapple_positions(t) - np.asarray(self.center, dtype=float)
        return d / np.linalg.norm(d, axis=1, keepdims=True)
