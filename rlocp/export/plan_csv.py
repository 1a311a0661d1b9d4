"""A plan as CSV: time, the robot's exported coordinates and rates, and the joint torques.

Columns: ``t`` (s); ``qpos.<name>``: the base pose in the world then each joint (rad, m; the
names of :func:`rlocp.export.state.base_names`, then the model's joint names); ``qvel.<name>``: the
base velocity in MuJoCo's convention then the joint rates (rad/s); ``tau.<joint>``: the joint
torques, N·m. These are MuJoCo's ``qpos``, ``qvel`` and ``ctrl`` of the exported MJCF row by row
(:mod:`rlocp.export.state`). The torques are the plan's own feedforward (an OCP's ``tau_ff``),
else the free-floating inverse dynamics of its motion
(:func:`rlocp.simulation.feedforward.inverse_dynamics_feedforward`). Numbers are written with 17
significant digits, so the plan's samples read back exactly.

At a chosen rate the samples are ``k / rate`` from 0 to the plan's last time: the configuration
is interpolated on its manifold between the two neighbouring plan samples (Pinocchio's
``interpolate``), the rates and torques linearly.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rlocp.errors import InputError
from rlocp.export.state import base_names, from_export, to_export


def check_rate(rate: float | None) -> None:
    """Raise :class:`InputError` unless ``rate`` is None or a positive, finite number of Hz."""
    if rate is None:
        return
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
        raise InputError(f"--rate must be a positive number of samples per second (Hz), got {rate!r}")


def plan_torques(robot, arrays: dict) -> tuple[np.ndarray, str]:
    """The plan's joint torques at its samples, shape (K, n), N·m, and where they come from."""
    if arrays.get("tau_ff") is not None:
        return np.asarray(arrays["tau_ff"], dtype=float), "the plan's feedforward (tau_ff)"
    from rlocp.simulation.feedforward import inverse_dynamics_feedforward  # noqa: PLC0415
    return (inverse_dynamics_feedforward(robot, arrays["t"], arrays["q"], arrays["v"]),
            "the free-floating inverse dynamics of the plan's motion")


def resample(robot, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
             rate: float | None) -> tuple[np.ndarray, ...]:
    """The plan at ``k / rate`` (module docstring), or as it is for ``rate=None``.

    Parameters
    ----------
    robot : Robot
    t : ndarray, shape (K,)
        Increasing sample times, s.
    q : ndarray, shape (K, nq)
    v : ndarray, shape (K, nv)
    tau : ndarray, shape (K, n)
    rate : float or None
        Samples per second, Hz.

    Returns
    -------
    t, q, v, tau : ndarray
        The same quantities at the new times.
    """
    check_rate(rate)
    if rate is None:
        return t, q, v, tau
    import pinocchio as pin  # noqa: PLC0415
    n = int(math.floor(float(t[-1]) * rate * (1 + 1e-12))) + 1
    tn = np.arange(n) / rate
    k = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, max(len(t) - 2, 0))
    if len(t) < 2:
        return tn, np.repeat(q, n, 0), np.repeat(v, n, 0), np.repeat(tau, n, 0)
    a = np.clip((tn - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0)
    qn = np.array([pin.interpolate(robot.model, q[i], q[i + 1], ai) for i, ai in zip(k, a)])
    lin = lambda x: x[k] + a[:, None] * (x[k + 1] - x[k])  # noqa: E731
    return tn, qn, lin(v), lin(tau)


def header(robot) -> list[str]:
    """The CSV's column names."""
    bq, bv = base_names(robot)
    joints = [jn for arm in robot.arms for jn in arm.joint_names]
    return (["t"] + [f"qpos.{n}" for n in bq + joints] + [f"qvel.{n}" for n in bv + joints]
            + [f"tau.{n}" for n in joints])


def write_plan_csv(path: str | Path, robot, arrays: dict, rate: float | None = None) -> dict:
    """Write one plan (``plan.npz``'s arrays) as CSV.

    Parameters
    ----------
    path : str or Path
    robot : Robot
    arrays : dict
        ``t``, ``q``, ``v`` and optionally ``tau_ff`` (:meth:`rlocp.results.PlanResult.arrays`).
    rate : float or None
        Samples per second, Hz; None writes the plan's own samples.

    Returns
    -------
    dict
        ``rows``, ``torques`` (where they come from) and ``t_end`` in s.
    """
    t = np.asarray(arrays["t"], dtype=float)
    q, v = np.asarray(arrays["q"], dtype=float), np.asarray(arrays["v"], dtype=float)
    tau, source = plan_torques(robot, arrays)
    t, q, v, tau = resample(robot, t, q, v, tau, rate)
    rows = []
    for k in range(len(t)):
        qpos, qvel = to_export(robot, q[k], v[k])
        rows.append(np.r_[t[k], qpos, qvel, tau[k]])
    np.savetxt(path, np.array(rows).reshape(len(rows), -1), fmt="%.17g", delimiter=",",
               header=",".join(header(robot)), comments="")
    return {"rows": len(rows), "torques": source, "t_end": float(t[-1]) if len(t) else None}


def read_plan_csv(path: str | Path, robot) -> dict[str, np.ndarray]:
    """Read a CSV of :func:`write_plan_csv` back into Pinocchio's coordinates.

    Returns
    -------
    dict
        ``t`` (K,), ``q`` (K, nq), ``v`` (K, nv), ``tau`` (K, n), ``qpos``, ``qvel`` (as written).

    Raises
    ------
    InputError
        If the columns are not those of ``robot``.
    """
    path = Path(path)
    with open(path) as f:
        names = f.readline().strip().split(",")
    if names != header(robot):
        raise InputError(f"{path}: the columns are not those of robot '{robot.name}'")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    nqe = len(base_names(robot)[0]) + robot.n_phi
    qpos, qvel, tau = data[:, 1:1 + nqe], data[:, 1 + nqe:1 + nqe + robot.nv], data[:, 1 + nqe + robot.nv:]
    qv = [from_export(robot, a, b) for a, b in zip(qpos, qvel)]
    return {"t": data[:, 0], "q": np.array([x[0] for x in qv]), "v": np.array([x[1] for x in qv]),
            "tau": tau, "qpos": qpos, "qvel": qvel}
