"""The OCPs' clearance bounds: each arm link as a capsule kept out of the target's shape at the nodes.

Every link segment of capsule radius r keeps ``r + clearance_margin`` from the surface. The grasping
tip of each arm's last link (its last ``Arm.tip_length`` m, at most half the link, as in the
simulator's metric, :mod:`rlocp.simulation.collision`) touches the grapple point at T, so its
bound differs:

* at the final node it is not checked, and the body of the last link keeps r only;
* before T it keeps :func:`tip_margins` (half the margin, shrinking to zero over the last
  :data:`TIP_APPROACH_TIME` s) plus ``r·σ``, with σ = :func:`tip_radius_share` of the EE's distance
  to its grapple point: 1 from ``tip_length`` on, falling to 0 at the grapple point.

Both shrinking terms make the bound consistent under refinement. An EE that arrives with its
grapple point's velocity approaches the surface with zero relative velocity, so its distance falls
as (T − t)². A fixed requirement at the node one interval h before T asked the tip to cover it in
h, with an acceleration that grows as N² (docs/notes/ocp-measurements.md,
"The grasping tip's radius").
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Time before T over which the grasping tips' margin shrinks from half the clearance margin to
#: zero, s (:func:`tip_margins`): 0.01 m at T − 5 s asks for a relative approach acceleration of
#: at least 8e-4 m/s² (docs/notes/ocp-measurements.md, "Open after issue 9").
TIP_APPROACH_TIME = 5.0


def tip_margins(T: float, t, clearance_margin: float) -> np.ndarray:
    """The margin the grasping tips keep at the times ``t`` (s) before the capture time ``T`` (s),
    m, shape (len(t),): ``0.5·clearance_margin·min(1, ((T − t)/TIP_APPROACH_TIME)²)``.

    Without a margin the tip dipped 3e-5 m into the disc between the nodes on fast_spin. A fixed
    margin asked for it one interval h before T, so the approach stiffened as N grew: an N = 100
    grid started from the N = 50 optimum began 7 mm inside the margin at T − h and ended
    Infeasible_Problem_Detected (docs/notes/ocp-measurements.md, "Open after issue 9").
    """
    go = np.maximum(float(T) - np.asarray(t, dtype=float), 0.0)
    return 0.5 * float(clearance_margin) * np.minimum(1.0, (go / TIP_APPROACH_TIME) ** 2)


def tip_radius_share(gap_sq, tip_length: float):
    """σ, the share of its capsule radius that a grasping tip keeps when its EE is ``sqrt(gap_sq)``
    m from its grapple point (SX or float).

    1 at ``tip_length`` (ℓ) and beyond, ``1 − (1 − d²/ℓ²)²`` below (C¹ at d = ℓ, 0 at d = 0): the
    simulator's metric exempts the tip within ℓ of its grapple point (``collision.grasping_mask``),
    so the bound is never weaker than the metric. 1 for ℓ = 0 (no exempt tip).
    """
    if tip_length <= 0:
        return 1.0
    x2 = gap_sq / tip_length ** 2
    return ca.if_else(x2 < 1, 1 - (1 - x2) ** 2, 1)


def link_clearances(fns, q, final: bool | None, center, R, size, grapple, tip_margin, body_margin=None,
                    tip_offset=None):
    """The clearance rows of one node (module docstring), m², each ``≥ 0``
    (:meth:`rlocp.models.shapes.Shape.segment_margins`).

    Parameters
    ----------
    fns : rlocp.ocp.stages.OcpFunctions
        Its robot, target shape, symbolic placements and settings.
    q : casadi.SX, shape (nq,)
    final : bool or None
        The node at T (no grasping tips, the last links' bodies without the margin); None: say
        so through ``body_margin`` and ``tip_offset`` (one Function for every node).
    center : casadi.SX, shape (3,)
        The target's centre at the node's time, m.
    R : casadi.SX, shape (3, 3)
        Its rotation, body → world.
    size : casadi.SX
        The shape's size vector, m.
    grapple : sequence of casadi.SX, shape (3,) each
        Each arm's grapple point at the node's time, world, m.
    tip_margin : casadi.SX
        :func:`tip_margins` at the node's time, m.
    body_margin, tip_offset : casadi.SX, optional
        With ``final`` None: the last links' body margin, m, and what the tip rows add, m²
        (:meth:`rlocp.ocp.stages.OcpFunctions.node_values`).

    Returns
    -------
    casadi.SX, shape (rows, 1)
    """
    from rlocp.dynamics.quantities import CasadiOps  # noqa: PLC0415
    from rlocp.simulation.collision import tip_cut_fraction  # noqa: PLC0415
    d = fns.sizes.dim
    margin = fns.settings.clearance_margin

    def body(x):  # a world point (dim,) in the target's body frame (3,)
        x3 = ca.vertcat(x, ca.SX.zeros(3 - d)) if d < 3 else x
        return R.T @ (x3 - center)

    out = []
    for i, (a, lengths) in enumerate(zip(fns.robot.arms, fns.link_lengths)):
        world = [fns.sym[f"placement_{f}"](q)[0][:d] for f in a.link_frames]
        pts = [body(x) for x in world]
        for j in range(len(pts) - 1):
            A, B = pts[j], pts[j + 1]
            need = a.link_radius + margin
            if j == len(pts) - 2 and lengths[j] > 0:
                Bm = A + (1.0 - tip_cut_fraction(lengths[j], a.tip_length)) * (B - A)
                body_need = a.link_radius + (body_margin if final is None else 0.0 if final else margin)
                out += fns.shape.segment_margins(A, Bm, body_need, CasadiOps, size=size)
                if not final:
                    share = (tip_radius_share(ca.sumsqr(world[-1] - grapple[i][:d]), a.tip_length)
                             if a.link_radius > 0 else 1.0)
                    tip = fns.shape.segment_margins(Bm, B, a.link_radius * share + tip_margin, CasadiOps, size=size)
                    out += [row + tip_offset for row in tip] if final is None else tip
            else:
                out += fns.shape.segment_margins(A, B, need, CasadiOps, size=size)
    return ca.vertcat(*out)
