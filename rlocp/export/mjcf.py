"""The assembled robot as MJCF, MuJoCo's model format, written from its Pinocchio model.

The file has the base as a free body at the world origin, in free flight (``gravity="0 0 0"``),
and every arm body below it with its hinge (or slide), axis, range, armature and full inertia
(``fullinertia`` about the centre of mass, in the body axes). The root joint is a ``freejoint``
for a spatial robot; a planar robot's base has two world slides and a hinge about world z
(``base_x``, ``base_y``, ``base_yaw``), which is how MJCF writes a planar joint. The geoms
(a box for the base, a capsule per link) are drawn only: they neither collide nor add mass
(``inertiafromgeom="false"``). Each arm joint has a ``motor`` (``ctrl`` = the joint torque, N·m),
and each end-effector frame a ``site``.

The coordinates are MuJoCo's: ``qpos`` is the world pose of the base and then the joints,
``qvel`` the world-frame linear velocity of the base origin, the base's angular velocity (in its
own frame for the free joint, about world z for the planar one) and the joint rates.
:mod:`rlocp.export.state` converts them from Pinocchio's, and the CSV of
:mod:`rlocp.export.plan_csv` holds them.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from rlocp.export.tree import RobotTree, fmt, inertia_about_com

#: The planar root's MJCF joints: two slides along world x, y and a hinge about world z.
PLANAR_ROOT = (("base_x", "slide", (1, 0, 0)), ("base_y", "slide", (0, 1, 0)), ("base_yaw", "hinge", (0, 0, 1)))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asarray(R, dtype=float)).coeffs()
    return np.array([w, x, y, z])


def _inertial(inertia: pin.Inertia, indent: str) -> str:
    I = inertia_about_com(inertia)
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return (f'{indent}<inertial pos="{fmt(inertia.lever)}" mass="{float(inertia.mass):.17g}" '
            f'fullinertia="{fmt(full)}"/>\n')


def robot_mjcf(tree: RobotTree, timestep: float = 0.001) -> str:
    """MJCF text of ``tree`` (:func:`rlocp.export.tree.robot_tree`).

    Parameters
    ----------
    tree : RobotTree
    timestep : float
        MuJoCo's time step, s (its RK4 integrator).

    Returns
    -------
    str
        A complete ``<mujoco>`` document.
    """
    children: dict[int, list[int]] = {}
    for i, b in enumerate(tree.bodies):
        children.setdefault(b.parent, []).append(i)
    sites: dict[int, list] = {}
    for name, body, placement in tree.sites:
        sites.setdefault(body, []).append((name, placement))
    capsules: dict[int, list] = {}
    for body, a, b, r in tree.capsules:
        capsules.setdefault(body, []).append((a, b, r))

    def body_xml(i: int, indent: str) -> str:
        b = tree.bodies[i]
        inner = indent + "  "
        if i == 0:  # the base: at the world origin, its root joint gives its world pose
            out = f"{indent}<body name={quoteattr(b.name)}>\n"
            if tree.planar:
                out += "".join(f'{inner}<joint name="{n}" type="{t}" axis="{fmt(a)}"/>\n' for n, t, a in PLANAR_ROOT)
            else:
                out += f'{inner}<freejoint name="{b.joint}"/>\n'
            if tree.base_half_extents is not None:
                out += (f'{inner}<geom name="{b.name}_box" type="box" size="{fmt(tree.base_half_extents)}" '
                        'rgba="0.7 0.7 0.75 1"/>\n')
        else:
            p = b.placement
            out = (f'{indent}<body name={quoteattr(b.name)} pos="{fmt(p.translation)}" '
                   f'quat="{fmt(_quat_wxyz(p.rotation))}">\n')
            rng = f' range="{fmt(b.limits)}"' if b.limits is not None else ""
            arm = f' armature="{b.armature:.17g}"' if b.armature else ""
            out += f'{inner}<joint name={quoteattr(b.joint)} type="{b.kind}" axis="{fmt(b.axis)}"{rng}{arm}/>\n'
        out += _inertial(b.inertia, inner)
        for a, c, r in capsules.get(i, []):
            out += f'{inner}<geom type="capsule" fromto="{fmt(np.r_[a, c])}" size="{r:.17g}" rgba="0.3 0.5 0.8 1"/>\n'
        for name, placement in sites.get(i, []):
            out += (f'{inner}<site name={quoteattr(name)} pos="{fmt(placement.translation)}" '
                    f'quat="{fmt(_quat_wxyz(placement.rotation))}" size="0.02"/>\n')
        for c in children.get(i, []):
            out += body_xml(c, inner)
        return out + f"{indent}</body>\n"

    motors = "".join(f"    <motor name={quoteattr(b.joint)} joint={quoteattr(b.joint)} gear=\"1\"/>\n"
                     for b in tree.bodies[1:])
    return (f"<mujoco model={quoteattr(tree.name)}>\n"
            "  <!-- written by rlocp export from the Pinocchio model: free flight, no gravity, no contacts -->\n"
            '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>\n'
            f'  <option gravity="0 0 0" integrator="RK4" timestep="{timestep:.17g}">\n'
            '    <flag contact="disable"/>\n'
            "  </option>\n"
            "  <default><geom contype=\"0\" conaffinity=\"0\" mass=\"0\"/></default>\n"
            "  <worldbody>\n"
            + "".join(body_xml(i, "    ") for i in children.get(-1, []))
            + "  </worldbody>\n"
            "  <actuator>\n" + motors + "  </actuator>\n"
            "</mujoco>\n")
