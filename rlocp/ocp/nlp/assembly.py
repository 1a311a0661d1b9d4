"""How a transcription assembles its NLP: scaled constraint blocks with their bounds, the finished
:class:`~rlocp.ocp.nlp.template.NlpTemplate` (objective and row scales as parameters, the stage
calls kept for the stage-wise derivatives), and the scales' values at the guess."""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from rlocp.ocp.nlp.stagewise import StageCalls
from rlocp.ocp.nlp.template import NlpTemplate, ParameterLayout


class Constraints:
    """Accumulates scaled constraint blocks with their bounds."""

    def __init__(self):
        self.g, self.lb, self.ub, self.count, self.blocks = [], [], [], {}, []

    def add(self, name: str, expr, lb: float, ub: float, scale=1.0):
        """Add ``lb ≤ expr ≤ ub`` as ``expr/scale``; ``scale`` is a number or an MX expression of
        the parameters (then the bounds must be 0 or infinite, which scaling leaves alone)."""
        n = expr.numel()
        if n == 0:
            return
        symbolic = isinstance(scale, (ca.MX, ca.SX))
        if symbolic and any(np.isfinite(b) and b != 0 for b in (lb, ub)):
            raise ValueError(f"constraint block {name!r}: a parametric scale needs bounds 0 or ±inf")
        self.g.append(expr / scale)
        self.lb.append(np.full(n, lb if symbolic or not np.isfinite(lb) else lb / scale))
        self.ub.append(np.full(n, ub if symbolic or not np.isfinite(ub) else ub / scale))
        self.count[name] = self.count.get(name, 0) + n
        self.blocks.append((name, n))

    def add_dynamics(self, base_rows, tau, torque_scale, torque_bounds) -> None:
        """The inverse-dynamics blocks of both transcriptions: RNEA's base rows ``= 0`` (divided
        by ``torque_scale``), and the joint torques within ``torque_bounds`` (lower, upper; None
        is unbounded) when either is set."""
        self.add("base_dynamics", ca.vec(base_rows), 0.0, 0.0, torque_scale)
        tlo, thi = torque_bounds
        if tlo is not None or thi is not None:
            self.add("torque", ca.vec(tau), -np.inf if tlo is None else tlo, np.inf if thi is None else thi)

    def add_terminal(self, terminal_outputs, velocity_scale) -> None:
        """The terminal blocks from outputs of :func:`rlocp.ocp.formulation.functions.terminal`: position and velocity
        errors ``= 0`` (the velocity rows divided by ``velocity_scale``), orientation ``≥ 0``."""
        perr, verr, ori = terminal_outputs
        self.add("terminal_position", perr, 0.0, 0.0)
        self.add("terminal_velocity", verr, 0.0, 0.0, velocity_scale)
        self.add("terminal_orientation", ori, 0.0, np.inf)

    def add_lift(self, lift_rows) -> None:
        """Add the lifted singularity equalities ``G(q)·Z − B = 0`` (the ``lift`` outputs of the
        node calls, one matrix per call; none when the bound is not lifted)."""
        if lift_rows:
            self.add("singularity_lift", ca.vertcat(*[ca.vec(r) for r in lift_rows]), 0.0, 0.0)

    def build(self):
        return ca.vertcat(*self.g), np.concatenate(self.lb), np.concatenate(self.ub)


def bounds(pair, n: int):
    """``(lower, upper)`` with None as ±inf, as two arrays of shape (n,)."""
    lo, hi = pair
    return np.full(n, -np.inf if lo is None else lo), np.full(n, np.inf if hi is None else hi)


def finish_template(x, p, views, layout, J, constraints: Constraints, normalize: bool, t_start: float,
                    calls: StageCalls | None = None, **info) -> NlpTemplate:
    """The :class:`NlpTemplate` of decision vector ``x``, parameters ``p`` and objective ``J``.

    The objective is multiplied by the ``objective_scale`` parameter (``1/J`` at the guess, see
    :func:`scale_values`); with ``normalize`` every constraint row by the ``row_scale``
    parameter (:func:`scale_values`). ``t_start`` (``time.perf_counter()``) dates the build.
    With ``calls`` (:class:`rlocp.ocp.nlp.stagewise.StageCalls`), ``J`` and the constraints are in
    terms of its placeholders: the template's ``f`` and ``g`` get the real outputs, and the
    placeholder forms are kept for the stage-wise derivatives (:func:`rlocp.ocp.nlp.solve.stagewise_functions`).
    """
    g, lbg, ubg = constraints.build()
    g_raw = g
    if normalize:  # one more parameter block, now that the number of rows is known
        rows = ca.MX.sym("row_scale", g.numel())
        p = ca.vertcat(p, rows)
        layout = ParameterLayout(layout.blocks + [("row_scale", (g.numel(), 1))])
        g = g * rows
    f = views["objective_scale"] * J
    if calls is not None:
        lin = (f, g)
        f, g, J, g_raw = calls.substitute([f, g, J, g_raw])
    tpl = NlpTemplate(x=x, p=p, f=f, g=g, lbg=lbg, ubg=ubg, layout=layout,
                      info={"constraints": constraints.count, "constraint_blocks": constraints.blocks, **info})
    if calls is not None:
        tpl.data["stagewise"] = (lin, calls)
    tpl.data["J_expr"] = J
    tpl.data["g_raw"] = g_raw
    tpl.t_build = time.perf_counter() - t_start
    return tpl


def scale_values(tpl: NlpTemplate, x0: np.ndarray, pvals: dict, normalize: bool, floor: float = 1e-8) -> dict:
    """Fill the ``objective_scale`` (and ``row_scale``) blocks of ``pvals`` at the guess ``x0``.

    ``objective_scale`` is ``1/J(x0)`` (1 if J ≤ 0). ``row_scale`` scales up every constraint row
    whose gradient at the guess has a norm below 1 to norm 1 (Ipopt's gradient-based scaling only
    scales rows down; rows with tiny gradients otherwise stall its restoration phase).

    Returns
    -------
    pvals : dict
        ``pvals`` with the scale blocks filled.
    info : dict
        ``{"objective_at_guess": J0, "rows_scaled_up": count}`` for the stats.
    """
    pvals = dict(pvals, objective_scale=1.0)
    if normalize:
        pvals["row_scale"] = np.ones(tpl.g.numel())
    p0 = tpl.layout.pack(pvals)
    J0 = float(tpl.objective_function(x0, p0))
    out = {"objective_at_guess": J0}
    pvals["objective_scale"] = 1.0 / J0 if J0 > 0 else 1.0
    if normalize:
        if "jac_g" not in tpl.data:
            tpl.data["jac_g"] = ca.Function("jac_g", [tpl.x, tpl.p], [ca.jacobian(tpl.data["g_raw"], tpl.x)])
        Jg = ca.sparsify(tpl.data["jac_g"](x0, p0))
        norms = np.sqrt(np.asarray(ca.sum2(Jg * Jg)).ravel())
        scale = 1.0 / np.clip(norms, floor, 1.0)
        scale[norms == 0] = 1.0
        pvals["row_scale"] = scale
        out["rows_scaled_up"] = int(np.sum(scale > 1.0))
    return pvals, out
