"""The closed chain in reduced coordinates, as casadi Functions, for the detumble planner.

The target is welded to the first grasping arm's last link (its inertia is appended to that
body, so the robot tree carries it); each further grasp closes a loop, a bilateral constraint with
multiplier λ_k. With the bridge's Functions only (``aba``, frame Jacobians and placements):

    a₀ = aba(q, v, f),    B = M⁻¹ Jᵀ = [aba(q, 0, Jᵀ e_i)]_i,    (J B) λ = γ − J a₀,    a = a₀ + B λ,

``γ = −J̇v − 2α J v − α² e`` (J̇v by forward AD of ``J(q) v`` along q̇), f the joint torques and the
wheels' reaction on the base. This formulation differs from the simulator's (full coordinates, the
target on its own root joint, every grasp a constraint), so the simulator checks the planner.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from rlocp import bridge
from rlocp.dynamics.chart import RootChart
from rlocp.errors import InputError
from rlocp.models.robot import BASE_FRAME

PAYLOAD_FRAME = "rlocp_payload"


def _skew_vee(A):
    return 0.5 * ca.vertcat(A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1])


class ReducedChain:
    """Reduced closed chain of a :class:`~rlocp.postcapture.simulator.GraspState` (welds only).

    Parameters
    ----------
    state : GraspState
        The full-coordinate grasp (its chain gives the payload and the grasp placements).
    baumgarte : float, optional
        Baumgarte rate α of the closures, 1/s; default the grasp settings'.
    """

    def __init__(self, state, baumgarte: float | None = None):
        chain = state.chain
        if chain.grasp.kind != "weld":
            raise InputError("the detumble planner needs weld grasps (grasp.kind='weld'): a point grasp "
                             "leaves the target free to turn about the gripper")
        robot = chain.robot
        self.robot, self.planar, self.rows = robot, robot.planar, list(chain.rows)
        self.nw, self.arms = chain.nw, chain.arms
        m_full, d_full = chain.model, chain.model.createData()
        pin.framesForwardKinematics(m_full, d_full, state.q)
        model = pin.Model(robot.model)
        model.gravity = pin.Motion.Zero()
        carrier = model.getFrameId(robot.ee_frames[self.arms[0]])
        j1 = model.frames[carrier].parentJoint
        oMj1 = d_full.oMi[j1]
        inertia = m_full.inertias[chain.target_joint]
        payload = oMj1.actInv(d_full.oMi[chain.target_joint])
        model.appendBodyToJoint(j1, inertia, payload)
        model.addFrame(pin.Frame(PAYLOAD_FRAME, j1, payload, pin.FrameType.OP_FRAME))
        self.mass, self.inertia_body = float(inertia.mass), np.array(inertia.inertia)
        self.closures = []
        for k in self.arms[1:]:
            ee = robot.ee_frames[k]
            name = f"rlocp_closure{k + 1}"
            model.addFrame(pin.Frame(name, j1, oMj1.actInv(d_full.oMf[m_full.getFrameId(ee)]),
                                     pin.FrameType.OP_FRAME))
            self.closures.append((ee, name))
        self.model = model
        frames = [BASE_FRAME, PAYLOAD_FRAME, robot.ee_frames[self.arms[0]]] + [n for c in self.closures for n in c]
        self.f = bridge.build_functions(model, list(dict.fromkeys(frames)))
        self.chart = RootChart(robot)
        self.nq, self.nv, self.nb, self.n = robot.nq, robot.nv, robot.nb, robot.n_phi
        self.alpha = float(chain.grasp.baumgarte if baumgarte is None else baumgarte)

    def functions(self) -> dict[str, ca.Function]:
        """``dynamics(x, u) -> xdot``, ``outputs(x, u) -> (w_rel (3,), wrench (n_grasps·rows,))``
        and ``base_rate(x) -> ω_b`` (3,), the base's angular velocity in world axes, rad/s.

        ``x = [q (nq), v (nv), h_w (nw)]``, ``u = [τ (n), u_w (nw)]``; the wrenches are those the
        target receives from each gripper (world axes, moments about the gripper origin).
        """
        f, nq, nv, nb, nw = self.f, self.nq, self.nv, self.nb, self.nw
        x = ca.SX.sym("x", nq + nv + nw)
        u = ca.SX.sym("u", self.n + nw)
        q, v, h = x[:nq], x[nq:nq + nv], x[nq + nv:]
        tau, uw = u[: self.n], u[self.n:]
        qdot = self.chart.rate(q, v)
        base = ca.SX.zeros(nb)
        if nw:
            if self.planar:
                base[2] = -uw[0]
            else:
                base[3:6] = -(uw + ca.cross(v[3:6], h))
        gen = ca.vertcat(base, tau)
        rows = self.rows
        J_rows, e_rows = [], []
        for ee, cl in self.closures:
            Jd = f[f"jacobian_{ee}"](q) - f[f"jacobian_{cl}"](q)
            pe, Re = f[f"placement_{ee}"](q)
            pc, Rc = f[f"placement_{cl}"](q)
            err = ca.vertcat(pe - pc, Rc @ _skew_vee(Rc.T @ Re))
            J_rows.append(Jd[rows, :])
            e_rows.append(err[rows])
        a0 = f["aba"](q, v, gen)
        if J_rows:
            J = ca.vertcat(*J_rows)
            Jv = J @ v
            drift = ca.jtimes(Jv, q, qdot)
            gamma = -drift - 2 * self.alpha * Jv - self.alpha ** 2 * ca.vertcat(*e_rows)
            zero = ca.SX.zeros(nv)
            B = ca.horzcat(*[f["aba"](q, zero, J[i, :].T) for i in range(J.shape[0])])
            lam = ca.solve(J @ B, gamma - J @ a0)
            a = a0 + B @ lam
        else:
            lam = ca.SX.zeros(0)
            a = a0
        xdot = ca.vertcat(qdot, a, uw)
        # target twist and classical acceleration (LOCAL_WORLD_ALIGNED) from the payload frame
        Jp = f[f"jacobian_{PAYLOAD_FRAME}"](q)
        tw = Jp @ v
        acc = Jp @ a + ca.jtimes(tw, q, qdot)
        c, R = f[f"placement_{PAYLOAD_FRAME}"](q)
        Jb = f[f"jacobian_{BASE_FRAME}"](q)
        w_rel = tw[3:6] - (Jb @ v)[3:6]
        Iw = R @ self.inertia_body @ R.T
        F = self.mass * acc[:3]
        N = Iw @ acc[3:6] + ca.cross(tw[3:6], Iw @ tw[3:6])  # about the CoM
        p1, _ = f[f"placement_{self.robot.ee_frames[self.arms[0]]}"](q)
        f1, n1, wrenches = F, N - ca.cross(p1 - c, F), []
        for i, (ee, _cl) in enumerate(self.closures):
            pk, _ = f[f"placement_{ee}"](q)
            full = ca.SX.zeros(6)
            full[rows] = -lam[i * len(rows):(i + 1) * len(rows)]  # on the target
            f1 = f1 - full[:3]
            n1 = n1 - full[3:] - ca.cross(pk - p1, full[:3])
            wrenches.append(full[rows])
        wrench = ca.vertcat(ca.vertcat(f1, n1)[rows], *wrenches)
        return {"dynamics": ca.Function("detumble_dynamics", [x, u], [xdot], ["x", "u"], ["xdot"]),
                "outputs": ca.Function("detumble_outputs", [x, u], [w_rel, wrench], ["x", "u"], ["w_rel", "wrench"]),
                "base_rate": ca.Function("detumble_base_rate", [x], [(Jb @ v)[3:6]], ["x"], ["omega_b"]),
                "normalize": self.chart.normalize}
