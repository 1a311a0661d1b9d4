"""Symbolic model: the bridge's Pinocchio Functions and the paper's quantities as casadi.Function."""

from __future__ import annotations

from functools import cached_property
from typing import Sequence

import casadi as ca

from rlocp import bridge
from rlocp.dynamics.quantities import CasadiOps, CentroidalInputs, base_twist, floating_base_terms, layout_of
from rlocp.models.robot import BASE_FRAME, Robot

#: Quantity Functions of :meth:`SymbolicModel.quantity_functions`, all of q only.
QUANTITIES = ("Hb", "Hbm", "Hb_v", "Hb_c", "Hb_w", "T", "H_bm_tilde", "Jb", "Jm", "Jg",
              "H_bh_tilde", "gjm_index")


class SymbolicModel:
    """The symbolic layer: named ``casadi.Function`` objects, all from Pinocchio's algorithms.

    Parameters
    ----------
    robot : Robot
    independent : sequence of str, optional
        Independent task velocities of the coordinate partition (10); adds ``H_bh_d``,
        ``H_bh_i`` and ``S``.

    Attributes
    ----------
    pinocchio : dict of str to casadi.Function
        The bridge's Functions (see :func:`rlocp.bridge.build_functions`).
    """

    def __init__(self, robot: Robot, independent: Sequence[str] | None = None):
        self.robot = robot
        self.layout = layout_of(robot, independent)
        self.pinocchio = bridge.build_functions(robot.model, robot.all_frames)

    def __getitem__(self, name: str) -> ca.Function:
        """A bridge Function (``"aba"``, ``"jacobian_ee1"``, ...) or a quantity Function by name."""
        if name in self.pinocchio:
            return self.pinocchio[name]
        return self.quantity_functions[name]

    def _terms(self, q):
        M = self.pinocchio["crba"](q)
        J = [self.pinocchio[f"jacobian_{f}"](q) for f in self.robot.ee_frames]
        p_base, R = self.pinocchio[f"placement_{BASE_FRAME}"](q)
        centroidal = CentroidalInputs(Ag=self.pinocchio["centroidal_map"](q), com=self.pinocchio["com"](q),
                                      base_position=p_base, mass=self.mass)
        return floating_base_terms(M, J, R, self.layout, CasadiOps, centroidal)

    @cached_property
    def mass(self) -> float:
        """Total mass of the robot, kg (:meth:`rlocp.models.robot.Robot.total_mass`)."""
        return self.robot.total_mass()

    @cached_property
    def quantity_functions(self) -> dict[str, ca.Function]:
        """Each quantity of (3a)–(14) as ``casadi.Function(name, [q], [value])``, plus
        ``base_twist(q, dphi) -> xb_dot`` (nb,), ``base_velocity(q, dphi) -> v`` (nv,) and
        ``momentum(q, v) -> h`` (6,)."""
        q = ca.SX.sym("q", self.robot.nq)
        dphi = ca.SX.sym("dphi", self.robot.n_phi)
        v = ca.SX.sym("v", self.robot.nv)
        t = self._terms(q)
        out = {name: ca.Function(name, [q], [val], ["q"], [name]) for name, val in t.items()}
        xb = base_twist(t["Hb"], t["Hbm"], dphi, CasadiOps)
        out["base_twist"] = ca.Function("base_twist", [q, dphi], [xb], ["q", "dphi"], ["xb_dot"])
        out["base_velocity"] = ca.Function("base_velocity", [q, dphi], [ca.vertcat(t["T"] @ xb, dphi)],
                                           ["q", "dphi"], ["v"])
        h = self.pinocchio["centroidal_map"](q) @ v
        out["momentum"] = ca.Function("momentum", [q, v], [h], ["q", "v"], ["h"])
        return out


_MODELS: dict = {}


def symbolic_model(robot: Robot, independent: Sequence[str] | None = None) -> SymbolicModel:
    """The :class:`SymbolicModel` of ``robot`` and ``independent``, built once per process (the
    bridge call and the quantity Functions are reused by every OCP of that robot)."""
    key = (id(robot), None if independent is None else tuple(independent))
    hit = _MODELS.get(key)
    if hit is not None and hit.robot is robot:
        return hit
    model = SymbolicModel(robot, independent)
    _MODELS[key] = model
    return model
