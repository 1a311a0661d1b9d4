"""The sampled outputs of a simulation: poses, velocities, momentum, the paper's indices, clearance.

:func:`sample_outputs` computes them from the simulated states with numeric Pinocchio: base pose
and twist, end-effector poses and velocities, momentum, S (14) and the GJM indices (on the whole
trajectory at once, :func:`rlocp.dynamics.batch.batch_indices`) and the target clearance (the
grasping ends exempt while grasping: :func:`~rlocp.dynamics.clearance.arms_clearance`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rlocp.dynamics.batch import batch_indices
from rlocp.dynamics.clearance import arms_clearance, grasping_mask
from rlocp.dynamics.quantities import layout_of
from rlocp.models.robot import BASE_FRAME


def sample_outputs(problem, t: np.ndarray, Q: np.ndarray, V: np.ndarray) -> dict:
    """What a SimResult reports about the robot's motion, from the simulated states.

    The torques and the reference are the plant's (``_FreeFloatingPlant.applied_torques``).

    Parameters
    ----------
    problem : Problem
    t : ndarray, shape (K,)
        Sample times, s.
    Q : ndarray, shape (K, nq)
        Configurations.
    V : ndarray, shape (K, nv)
        Generalized velocities.

    Returns
    -------
    dict
        The array fields of :class:`SimResult` other than ``t``, ``q``, ``v``, ``tau``,
        ``phi_ref`` and ``dphi_ref`` (see there for shapes and units).
    """
    robot, target = problem.robot, problem.target
    model = robot.model  # kinematics, CRBA and momentum do not depend on gravity
    data = model.createData()
    K, nb, nv = len(t), robot.nb, robot.nv
    dim = 2 if robot.planar else 3
    rows = list(robot.task_rows)
    base_id = model.getFrameId(BASE_FRAME)
    ee_ids = [model.getFrameId(f) for f in robot.ee_frames]
    link_ids = [[model.getFrameId(f) for f in arm.link_frames] for arm in robot.arms]
    base_pose = np.zeros((K, 3 if robot.planar else 7))
    base_tw = np.zeros((K, nb))
    ee_p = np.zeros((K, robot.n_arms, dim))
    ee_v = np.zeros((K, robot.n_arms, robot.task_dim))
    momentum = np.zeros((K, 6))
    M = np.zeros((K, nv, nv))
    J = np.zeros((K, robot.n_arms, 6, nv))
    R = np.zeros((K, 3, 3))
    links = [np.zeros((K, len(ids), dim)) for ids in link_ids]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(K):
        q, v = Q[k], V[k]
        pin.computeJointJacobians(model, data, q)  # also the joint placements
        pin.updateFramePlacements(model, data)
        oMb = data.oMf[base_id]
        R[k] = oMb.rotation
        vb = pin.getFrameJacobian(model, data, base_id, lwa) @ v  # [linear; angular], world axes
        if robot.planar:
            base_pose[k, :2] = oMb.translation[:2]
            base_tw[k] = vb[[0, 1, 5]]
        else:
            base_pose[k] = pin.SE3ToXYZQUAT(oMb)
            base_tw[k] = vb
        for i, fid in enumerate(ee_ids):
            ee_p[k, i] = data.oMf[fid].translation[:dim]
            J[k, i] = pin.getFrameJacobian(model, data, fid, lwa)
            ee_v[k, i] = (J[k, i] @ v)[rows]
        for a, ids in enumerate(link_ids):
            for j, fid in enumerate(ids):
                links[a][k, j] = data.oMf[fid].translation[:dim]
        with np.errstate(over="ignore", invalid="ignore"):  # the last samples of a blown-up run
            momentum[k] = pin.computeCentroidalMap(model, data, q) @ v  # as NumericModel.momentum
        M[k] = pin.crba(model, data, q)
    M = np.triu(M) + np.swapaxes(np.triu(M, 1), -1, -2)
    if robot.planar and K:
        base_pose[:, 2] = np.unwrap(np.arctan2(Q[:, 3], Q[:, 2]))
    layout = layout_of(robot, problem.independent)
    idx = batch_indices(robot, layout, M, J, R) if K else {"S": np.zeros(0), "gjm_index": np.zeros((0, robot.n_arms))}
    tips = [arm.tip_length for arm in robot.arms]
    goals = np.array([target.grapple_positions(float(tk)) for tk in t]).reshape(K, robot.n_arms, dim)
    if K:
        centers, rotations = target.poses(t)
        per_arm = arms_clearance(links, [arm.link_radius for arm in robot.arms], target.shape, centers,
                                 rotations, tip_lengths=tips, grasping=grasping_mask(ee_p, goals, tips))
    else:
        per_arm = np.zeros((0, robot.n_arms))
    return dict(base_pose=base_pose, base_twist=base_tw, ee_positions=ee_p, ee_velocities=ee_v,
                momentum=momentum, singularity_index=idx["S"], gjm_index=idx["gjm_index"],
                target_clearance=per_arm.min(axis=1) if K else np.zeros(0),
                target_clearance_per_arm=per_arm)
