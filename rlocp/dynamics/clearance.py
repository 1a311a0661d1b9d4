"""Clearance of the arms' link capsules from the target: one definition for the simulator's metric,
the OCP's constraint rows and the problem's start check.

Every link of an arm is the straight segment between two consecutive frames of
``Arm.link_frames``, swept by a ball of radius ``Arm.link_radius`` (a capsule; radius 0 is a plain
segment, the planar model's links). The target is its shape (``target.shape``: a disc (planar), a
sphere, a box or a cylinder, :mod:`rlocp.models.shapes`) at its pose (centre c, rotation R body →
world); a world point x is ``Rᵀ(x − c)`` in the shape's body frame (:func:`to_body`).

The tip rule
------------
The grasping end of each arm, the last ``Arm.tip_length`` m of its last link [A, B] (never more
than half of it, :func:`tip_cut_fraction`), touches the grapple point at capture. The last link
is split at ``C = A + (1 − f)(B − A)`` (:func:`cut_point`) into its body [A, C] and its tip [C, B]
(:func:`arm_segments`); every other link counts in full.

* The simulator's metric (:func:`arms_clearance`, numpy, exact): the signed distance of each
  capsule to the surface, positive outside, minus the depth of its deepest point inside
  (:meth:`Shape.segment_distance`). Where an arm is grasping (its EE within ``tip_length`` of its
  grapple point, :func:`grasping_mask`) the tip is left out; elsewhere the whole last link counts.
* The OCP's rows (:func:`arm_margins`, numpy or CasADi through ``NumpyOps``/``CasadiOps``): the C¹
  margins of :meth:`Shape.segment_margins`, ``≥ 0``. Links keep ``r + clearance_margin``; the last
  link's body the same before T and r at T; the tip, before T, :func:`tip_margins` plus ``r·σ``
  (:func:`tip_radius_share` of the EE's distance to its grapple point), and is not checked at T.
  Both shrinking terms make the bound consistent under refinement: an EE that arrives with its
  grapple point's velocity approaches the surface with zero relative velocity, so its distance
  falls as (T − t)² (docs/ocp.md, "The problem").
* The start check (:func:`capsule_clearance`, :func:`box_clearance`): every link in full and the
  base's box at t = 0.

The numpy functions are vectorized over leading axes and work in 2-D (the disc) and 3-D.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rlocp.dynamics.quantities import CasadiOps
from rlocp.models.shapes import Shape, Sphere, _closest_on_segment

#: Time before T over which the grasping tips' margin shrinks from half the clearance margin to
#: zero, s (:func:`tip_margins`): 0.01 m at T − 5 s asks for a relative approach acceleration of
#: at least 8e-4 m/s² (docs/notes/ocp-measurements.md, "Open after issue 9").
TIP_APPROACH_TIME = 5.0


# --- the tip rule --------------------------------------------------------------------------------
def tip_cut_fraction(length, tip_length: float):
    """Fraction of the last link, at its tip, that is the grasping end.

    Parameters
    ----------
    length : float or ndarray, shape (...)
        Length of the last link in m, ≥ 0.
    tip_length : float
        Grasping length at the tip in m, ≥ 0 (``Arm.tip_length``).

    Returns
    -------
    float or ndarray, shape (...)
        ``min(tip_length, 0.5·length) / length``, dimensionless in [0, 0.5]; 0 for a link of
        length 0. A float for a scalar ``length``.
    """
    L = np.asarray(length, dtype=float)
    cut = np.minimum(float(tip_length), 0.5 * L)
    f = np.divide(cut, L, out=np.zeros(L.shape), where=L > 0)
    return float(f) if f.ndim == 0 else f


def cut_point(a, b, f):
    """``a + (1 − f)(b − a)``: where the last link [a, b] is split into body and tip.

    Parameters
    ----------
    a, b : ndarray, shape (..., dim), or casadi SX, shape (dim,)
        End points in m.
    f : float or ndarray, shape (...)
        :func:`tip_cut_fraction` of the link.
    """
    if isinstance(f, np.ndarray) and f.ndim:
        f = f[..., None]
    return a + (1.0 - f) * (b - a)


def arm_segments(points, tip_length: float, lengths=None) -> list:
    """The checked segments of one arm: ``[(a, b, part), ...]``.

    Parameters
    ----------
    points : sequence of ndarray (..., dim) or of casadi SX (dim,)
        The arm's frame positions (``Arm.link_frames`` order), m.
    tip_length : float
        ``Arm.tip_length``, m.
    lengths : sequence of float, optional
        Link lengths, m (the OCP's, at the start pose); default measured from ``points``.

    Returns
    -------
    list of tuple
        ``part`` is ``"link"`` for every link but the last; the last link is ``"body"`` [A, C] then
        ``"tip"`` [C, B] (:func:`cut_point`), or one ``"link"`` when its given length is 0.
    """
    n = len(points)
    if n < 2:
        raise ValueError(f"an arm needs at least 2 link frames, got {n}")
    out = [(points[j], points[j + 1], "link") for j in range(n - 2)]
    A, B = points[-2], points[-1]
    if lengths is None:
        L = np.linalg.norm(np.asarray(B, dtype=float) - np.asarray(A, dtype=float), axis=-1)
    else:
        L = lengths[-1]
        if not L > 0:
            return out + [(A, B, "link")]
    C = cut_point(A, B, tip_cut_fraction(L, tip_length))
    return out + [(A, C, "body"), (C, B, "tip")]


def grasping_mask(ee_positions: np.ndarray, grapple_positions: np.ndarray, tip_lengths) -> np.ndarray:
    """Where each arm is grasping: its end-effector within ``tip_length`` of its grapple point.

    There the simulator's metric leaves the tip out. Before that, a tip that cuts the target (an
    end-effector crossing the object on its way, as in the paper's strategy A) is a collision.

    Parameters
    ----------
    ee_positions : ndarray, shape (..., n_arms, dim)
        End-effector positions in m.
    grapple_positions : ndarray, shape (..., n_arms, dim)
        The arms' grapple points at the same times in m.
    tip_lengths : sequence of float, shape (n_arms,)
        Grasping length of each arm in m (``Arm.tip_length``).

    Returns
    -------
    ndarray of bool, shape (..., n_arms)
        ``‖p_E,k − g_k‖ ≤ tip_length_k``.
    """
    d = np.linalg.norm(np.asarray(ee_positions, dtype=float) - np.asarray(grapple_positions, dtype=float), axis=-1)
    return d <= np.asarray(tip_lengths, dtype=float)


def tip_margins(T: float, t, clearance_margin: float) -> np.ndarray:
    """The margin the OCP's grasping tips keep at the times ``t`` (s) before the capture time ``T``
    (s), m, shape (len(t),): ``0.5·clearance_margin·min(1, ((T − t)/TIP_APPROACH_TIME)²)``.

    Without a margin the tip dipped 3e-5 m into the disc between the nodes on fast_spin. A fixed
    margin asked for it one interval h before T, so the approach stiffened as N grew
    (docs/notes/ocp-measurements.md, "Open after issue 9").
    """
    go = np.maximum(float(T) - np.asarray(t, dtype=float), 0.0)
    return 0.5 * float(clearance_margin) * np.minimum(1.0, (go / TIP_APPROACH_TIME) ** 2)


def tip_radius_share(gap_sq, tip_length: float, ops=CasadiOps):
    """σ, the share of its capsule radius that a grasping tip keeps when its EE is ``sqrt(gap_sq)``
    m from its grapple point.

    1 at ``tip_length`` (ℓ) and beyond, ``1 − (1 − d²/ℓ²)²`` below (C¹ at d = ℓ, 0 at d = 0): the
    metric exempts the tip within ℓ of its grapple point (:func:`grasping_mask`), so the OCP's
    bound is never weaker than the metric. 1 for ℓ = 0 (no exempt tip).
    """
    if tip_length <= 0:
        return 1.0
    x2 = gap_sq / tip_length ** 2
    return ops.if_else(x2 < 1, 1 - (1 - x2) ** 2, 1)


# --- world to body -------------------------------------------------------------------------------
def to_body(x, center, R):
    """Body-frame coordinates ``Rᵀ(x − c)`` of world points, padded to 3-D (a planar point lies in
    the x–y plane).

    Parameters
    ----------
    x : ndarray, shape (..., dim), or casadi SX, shape (dim,)
        World points, m.
    center : ndarray, shape (..., 3), or SX (3,)
        Body origin in the world, m.
    R : ndarray, shape (..., 3, 3), or SX (3, 3)
        Rotation body → world.

    Returns
    -------
    ndarray, shape (..., 3), or SX (3,)
    """
    if isinstance(x, np.ndarray):
        if x.shape[-1] < 3:  # a planar point
            x = np.concatenate([x, np.zeros(x.shape[:-1] + (3 - x.shape[-1],))], axis=-1)
        d = x - np.asarray(center, dtype=float)
        return np.einsum("...ji,...j->...i", np.asarray(R, dtype=float), d)
    d = x.numel()
    x3 = ca.vertcat(x, ca.SX.zeros(3 - d)) if d < 3 else x
    return R.T @ (x3 - center)


# --- the simulator's metric and the start check (numpy, exact) ----------------------------------
def capsule_clearance(a: np.ndarray, b: np.ndarray, shape: Shape, center: np.ndarray, R: np.ndarray,
                      link_radius: float = 0.0) -> np.ndarray:
    """Signed clearance between capsules [a, b] and a target shape at a pose, m.

    Parameters
    ----------
    a, b : ndarray, shape (..., dim)
        Segment end points in world coordinates, m.
    shape : Shape
        The target's shape in its body frame.
    center : ndarray, shape (..., dim)
        Target centre (body origin) in m; broadcast against ``a``.
    R : ndarray, shape (..., 3, 3)
        Target rotation body → world; broadcast against ``a`` (unused for a sphere).
    link_radius : float
        Capsule radius in m.

    Returns
    -------
    ndarray, shape (...)
        ``shape.segment_distance`` in the body frame minus ``link_radius``; for a sphere (disc) the
        distance of its centre to the segment minus both radii, in world coordinates (exact: the
        point of the segment nearest to the centre is its deepest one). Negative: inside.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if isinstance(shape, Sphere):
        c = np.asarray(center, dtype=float)
        return (np.linalg.norm(c - _closest_on_segment(c, a, b), axis=-1) - float(shape.radius)
                - float(link_radius))
    return shape.segment_distance(to_body(a, center, R), to_body(b, center, R)) - float(link_radius)


def arms_clearance(arm_points, link_radii, shape: Shape, centers: np.ndarray, rotations: np.ndarray,
                   tip_lengths=None, grasping=None) -> np.ndarray:
    """Minimum clearance of each arm from a moving target shape, sample by sample (the metric).

    Parameters
    ----------
    arm_points : sequence of ndarray, shape (K, n_points_k, dim)
        Frame positions along each arm (``Arm.link_frames``) at K samples, m.
    link_radii : sequence of float
        Capsule radius of each arm's links, m.
    shape : Shape
        The target's shape (body frame).
    centers : ndarray, shape (K, dim)
        Target centre at each sample, m.
    rotations : ndarray, shape (K, 3, 3)
        Target rotation body → world at each sample.
    tip_lengths : sequence of float, optional
        Grasping length of each arm, m. None: every link counts to its end.
    grasping : array_like of bool, shape (K, n_arms), optional
        Where the tips are left out (True) or counted (False). None: left out everywhere.
        Ignored without ``tip_lengths``.

    Returns
    -------
    ndarray, shape (K, n_arms)
        The minimum over each arm's capsules of :func:`capsule_clearance`, m.
    """
    tips = [0.0] * len(link_radii) if tip_lengths is None else [float(x) for x in tip_lengths]
    if not (len(arm_points) == len(link_radii) == len(tips)):
        raise ValueError(f"{len(arm_points)} arms, {len(link_radii)} link radii and {len(tips)} tip lengths")
    c = np.asarray(centers, dtype=float)[:, None, :]
    Rs = np.asarray(rotations, dtype=float)[:, None, :, :]
    per_arm = []
    for k, (P, r, tip) in enumerate(zip(arm_points, link_radii, tips)):
        P = np.asarray(P, dtype=float)
        if P.shape[-2] < 2:
            raise ValueError(f"a polyline needs at least 2 points, got {P.shape[-2]}")
        each = capsule_clearance(P[..., :-1, :], P[..., 1:, :], shape, c, Rs, r)  # every link in full
        full = each.min(axis=-1)
        if tip > 0:
            A, C, _ = arm_segments([P[..., -2, :], P[..., -1, :]], tip)[0]
            body = capsule_clearance(A, C, shape, c[:, 0], Rs[:, 0], r)
            cut = np.minimum(each[..., :-1].min(axis=-1, initial=np.inf), body)
            full = cut if grasping is None else np.where(np.asarray(grasping, dtype=bool)[..., k], cut, full)
        per_arm.append(full)
    return np.stack(per_arm, axis=-1)


def box_clearance(half_extents: np.ndarray, box_center: np.ndarray, box_R: np.ndarray, shape: Shape,
                  center: np.ndarray, R: np.ndarray) -> float:
    """Signed clearance between a box (the robot's base) and a target shape, m.

    The value is ``min over the box of shape.surface_distance``: the distance between the two
    when they are apart, minus the depth of the box's deepest point inside the shape when they
    overlap. For a sphere it is exact (the box point nearest to the centre); otherwise the
    convex minimum is found by L-BFGS-B over the box (the distance to a convex shape is C¹
    outside it), to about 1e-8 m when apart, and refined by Nelder–Mead when they overlap (the
    depth to about 1e-4 m; the sign is what the start check needs).

    Parameters
    ----------
    half_extents : ndarray, shape (3,)
        Box half side lengths in its own frame, m.
    box_center : ndarray, shape (3,)
        Box centre in the world, m.
    box_R : ndarray, shape (3, 3)
        Box rotation box → world.
    shape : Shape
        Target shape (body frame).
    center : ndarray, shape (3,)
        Target centre in the world, m.
    R : ndarray, shape (3, 3)
        Target rotation body → world.

    Returns
    -------
    float
        Clearance in m; ≤ 0 means the two intersect.
    """
    h = np.asarray(half_extents, dtype=float)
    c = np.asarray(center, dtype=float)
    local = np.asarray(box_R, dtype=float).T @ (c - np.asarray(box_center, dtype=float))
    if isinstance(shape, Sphere):
        closest = np.clip(local, -h, h)  # box–point closest point, exact for the box's own axes
        inside = bool(np.all(np.abs(local) <= h))
        depth = float(np.min(h - np.abs(local))) if inside else 0.0
        return (-depth if inside else float(np.linalg.norm(local - closest))) - float(shape.radius)
    from scipy.optimize import minimize  # noqa: PLC0415

    def f(u):
        return float(shape.surface_distance(to_body(box_center + box_R @ u, c, R)))

    corners = np.array(np.meshgrid(*[(-x, x) for x in h], indexing="ij")).reshape(3, -1).T
    best = min(f(u) for u in corners)
    u_best = None
    for u0 in (np.zeros(3), np.clip(local, -h, h)):
        res = minimize(f, u0, method="L-BFGS-B", bounds=list(zip(-h, h)), options={"ftol": 1e-15, "gtol": 1e-12})
        u = np.clip(res.x, -h, h)
        if u_best is None or f(u) < f(u_best):
            u_best = u
    best = min(best, f(u_best))
    if best < 0:  # overlap: the signed distance has kinks inside, refine the depth without gradients
        res = minimize(f, u_best, method="Nelder-Mead", bounds=list(zip(-h, h)),
                       options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})
        best = min(best, f(np.clip(res.x, -h, h)))
    return best


# --- the OCP's rows (numpy or CasADi) -------------------------------------------------------------
def arm_margins(arms, arm_points, lengths, shape: Shape, center, R, size, clearance_margin: float, grapple,
                tip_margin, final: bool | None, body_margin=None, tip_offset=None, ops=CasadiOps) -> list:
    """The clearance rows of one node, m², each ``≥ 0`` (module docstring, the tip rule).

    Parameters
    ----------
    arms : sequence of Arm
        The robot's arms (``link_radius``, ``tip_length``).
    arm_points : sequence of sequence of SX (dim,) or ndarray (dim,)
        Each arm's frame positions in the world, m.
    lengths : sequence of sequence of float
        Each arm's link lengths, m (the OCP's, at the start pose).
    shape : Shape
    center : SX or ndarray, shape (3,)
        The target's centre at the node's time, m.
    R : SX or ndarray, shape (3, 3)
        Its rotation, body → world.
    size : SX or ndarray
        The shape's size vector, m (:meth:`Shape.size_vector`).
    clearance_margin : float
        m, beyond each capsule's radius.
    grapple : sequence of SX or ndarray, shape (3,) each
        Each arm's grapple point at the node's time, world, m.
    tip_margin : SX or float
        :func:`tip_margins` at the node's time, m.
    final : bool or None
        The node at T (no tips, the last links' bodies without the margin); None: say so through
        ``body_margin`` and ``tip_offset`` (one Function for every node).
    body_margin, tip_offset : SX or float, optional
        With ``final`` None: the last links' body margin, m, and what the tip rows add, m².
    ops : NumpyOps or CasadiOps

    Returns
    -------
    list
        The rows (:meth:`Shape.segment_margins`): per arm, its links, then its last link's body and
        tip (no tip rows when ``final`` is True).
    """
    out = []
    for i, (a, world, L) in enumerate(zip(arms, arm_points, lengths)):
        pts = [to_body(x, center, R) for x in world]
        for A, B, part in arm_segments(pts, a.tip_length, L):
            if part == "link":
                out += shape.segment_margins(A, B, a.link_radius + clearance_margin, ops, size=size)
            elif part == "body":
                body_need = a.link_radius + (body_margin if final is None else 0.0 if final else clearance_margin)
                out += shape.segment_margins(A, B, body_need, ops, size=size)
            elif not final:
                share = (tip_radius_share(_sumsqr(world[-1] - grapple[i][:_dim(world[-1])]), a.tip_length, ops)
                         if a.link_radius > 0 else 1.0)
                tip = shape.segment_margins(A, B, a.link_radius * share + tip_margin, ops, size=size)
                out += [row + tip_offset for row in tip] if final is None else tip
    return out


def _sumsqr(x):
    """``xᵀx`` of an SX or a 1-D ndarray."""
    if isinstance(x, np.ndarray):
        return float(x @ x)
    return ca.sumsqr(x)


def _dim(x) -> int:
    """Length of a point: an SX's numel or an ndarray's last axis."""
    return x.shape[-1] if isinstance(x, np.ndarray) else x.numel()
