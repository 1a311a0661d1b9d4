"""The summary of a problem's model at its start pose: ``rlocp info`` prints it, ``run.json`` keeps it.

It lives beside :mod:`rlocp.problem`, so that the runner and the CLI both import it from here
(the runner no longer imports the CLI).
"""

from __future__ import annotations

import numpy as np


def model_info(problem) -> dict:
    """Summary of a problem's model at its start pose (the ``rlocp info --json`` object).

    Parameters
    ----------
    problem : Problem
        A validated problem (its start pose may be singular: that is one of the ``warnings``).

    Returns
    -------
    dict
        ``nq``, ``nv``, ``n_arms``, ``n_joints``, ``dor``, ``singularity_index`` (S of H̃bh^d),
        ``gjm_index`` (per arm), ``ee_positions`` (per arm, m), ``ee_orientations`` (planar: world
        angle in rad; spatial: rotation matrix rows), ``base_mass``, ``total_mass`` (kg),
        ``independent``, ``dependent``, ``warnings`` (one line each, e.g. a singular start pose,
        :meth:`rlocp.problem.Problem.start_singularity`).
    """
    from rlocp.dynamics.numeric import NumericModel  # noqa: PLC0415
    from rlocp.dynamics.quantities import degree_of_redundancy  # noqa: PLC0415

    robot = problem.robot
    nm = NumericModel(robot, problem.independent)
    q0 = problem.q0
    terms = nm.terms(q0)
    P, R = nm.ee_poses(q0)
    dim = 2 if robot.planar else 3
    if robot.planar:
        orient = [float(np.arctan2(Rk[1, 0], Rk[0, 0])) for Rk in R]
    else:
        orient = [Rk.tolist() for Rk in R]
    names = robot.task_names
    return {
        "problem": problem.name, "robot": robot.name or robot.model.name or "unnamed robot",
        "planar": robot.planar,
        "nq": robot.nq, "nv": robot.nv, "n_arms": robot.n_arms, "n_joints": robot.n_phi,
        "dor": degree_of_redundancy(nm.layout, len(names)),
        "independent": [names[i] for i in nm.layout.independent],
        "dependent": [names[i] for i in nm.layout.dependent],
        "singularity_index": float(np.ravel(terms["S"])[0]),
        "gjm_index": np.ravel(terms["gjm_index"]).tolist(),
        "ee_positions": [P[k, :dim].tolist() for k in range(robot.n_arms)],
        "ee_orientations": orient,
        "base_mass": robot.base_mass(), "total_mass": robot.total_mass(),
        "T": float(problem.T),
        "warnings": [w for w in (problem.start_singularity(),) if w],
    }
