"""The assembled robot as URDF, written from its Pinocchio model.

The base link is the URDF's root, with no joint to the world: the free-floating base is the
loader's root joint, as URDF has it (Pinocchio: ``buildModelFromUrdf(path, JointModelFreeFlyer())``
or ``JointModelPlanar()`` for a planar robot; Drake makes an unattached root body floating). That
root joint then sits at the world origin, so the base link's world pose is the exported CSV's
base pose. Each arm joint is a ``revolute`` joint (``continuous`` without limits) or a
``prismatic`` one, with its origin, axis, limits and effort limit; each link carries its mass,
centre of mass and full inertia about it. The end-effector frames are massless links on fixed
joints, and the base has its box as visual geometry.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from rlocp.export.tree import RobotTree, fmt, inertia_about_com

#: Velocity limit written where the model has none (URDF requires one on a limited joint), rad/s.
_NO_VELOCITY_LIMIT = 1e3


def _origin(M: pin.SE3) -> str:
    rpy = pin.rpy.matrixToRpy(np.asarray(M.rotation, dtype=float))
    return f'<origin xyz="{fmt(M.translation)}" rpy="{fmt(rpy)}"/>'


def _link(name: str, inertia: pin.Inertia | None, visual: str = "") -> str:
    out = f"  <link name={quoteattr(name)}>\n"
    if inertia is not None:
        I = inertia_about_com(inertia)
        out += (f'    <inertial>\n      <origin xyz="{fmt(inertia.lever)}" rpy="0 0 0"/>\n'
                f'      <mass value="{float(inertia.mass):.17g}"/>\n'
                f'      <inertia ixx="{I[0, 0]:.17g}" ixy="{I[0, 1]:.17g}" ixz="{I[0, 2]:.17g}" '
                f'iyy="{I[1, 1]:.17g}" iyz="{I[1, 2]:.17g}" izz="{I[2, 2]:.17g}"/>\n    </inertial>\n')
    return out + visual + "  </link>\n"


def robot_urdf(tree: RobotTree) -> str:
    """URDF text of ``tree`` (:func:`rlocp.export.tree.robot_tree`).

    Returns
    -------
    str
        A complete ``<robot>`` document whose root link is the base.
    """
    base = tree.bodies[0]
    visual = ""
    if tree.base_half_extents is not None:
        visual = (f'    <visual>\n      <geometry><box size="{fmt(2 * np.asarray(tree.base_half_extents))}"/></geometry>\n'
                  "    </visual>\n")
    root = "planar (normal z)" if tree.planar else "free flyer"
    parts = [f"<?xml version=\"1.0\"?>\n<robot name={quoteattr(tree.name)}>\n"
             f"  <!-- written by rlocp export; the root joint ({root}) is the loader's; no gravity in orbit -->\n",
             _link(base.name, base.inertia, visual)]
    for b in tree.bodies[1:]:
        parts.append(_link(b.name, b.inertia))
        if b.kind == "slide":
            kind = "prismatic"
        else:
            kind = "revolute" if b.limits is not None else "continuous"
        limit = ""
        if b.limits is not None or b.effort is not None or kind == "prismatic":
            lo, hi = b.limits if b.limits is not None else (0.0, 0.0)
            bounds = f'lower="{lo:.17g}" upper="{hi:.17g}" ' if b.limits is not None else ""
            limit = (f'    <limit {bounds}effort="{(b.effort or 0.0):.17g}" '
                     f'velocity="{_NO_VELOCITY_LIMIT:g}"/>\n')
        dyn = f'    <dynamics damping="0" friction="0"/>\n'
        parts.append(f"  <joint name={quoteattr(b.joint)} type=\"{kind}\">\n"
                     f"    <parent link={quoteattr(tree.bodies[b.parent].name)}/>\n"
                     f"    <child link={quoteattr(b.name)}/>\n"
                     f"    {_origin(b.placement)}\n    <axis xyz=\"{fmt(b.axis)}\"/>\n{limit}{dyn}  </joint>\n")
    for name, body, placement in tree.sites:
        parts.append(_link(name, None))
        parts.append(f"  <joint name={quoteattr(name + '_fixed')} type=\"fixed\">\n"
                     f"    <parent link={quoteattr(tree.bodies[body].name)}/>\n    <child link={quoteattr(name)}/>\n"
                     f"    {_origin(placement)}\n  </joint>\n")
    parts.append("</robot>\n")
    return "".join(parts)
