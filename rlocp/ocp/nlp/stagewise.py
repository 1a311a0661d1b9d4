"""Stage-wise derivatives of a transcribed NLP: one SX Jacobian and Hessian per stage Function.

A transcription calls every non-linear stage Function through :class:`StageCalls`, which maps it
over the grid and hands back placeholders for its outputs. The objective and constraints are
then *linear* in the placeholders, and each call's inputs are *affine* in the decisions ``x``
(slices of the decision matrices times scales that depend on the parameters only). With
``z_k = D_k x + b`` the inputs of instance k and ``y_k = F(z_k, …)`` its outputs, the chain rule
is exact without second-order terms of the inputs:

* ``∂g/∂x = ∂g/∂x|_y + Σ_c (∂g/∂y_c) · blkdiag_k(∂F/∂z (z_k)) · D_c``;
* ``∇²_xx L = ∇²_xx L|_y + Σ_c D_cᵀ · blkdiag_k(∇²_zz (w_kᵀ F)(z_k)) · D_c``, with
  ``w = ∂L/∂y`` the multipliers that reach each output (they depend on λ and ``p`` only).

So the derivative code is one stage Jacobian and one stage Hessian per stage Function, mapped
over its instances, instead of CasADi's expansion of the whole NLP into one SX graph and its
Hessian (N copies of every stage's Hessian). On the dual xArm7 at N = 25 × 4 that expansion
took 127 s and 20 GB of memory for ``ocp`` (docs/notes/ocp-measurements.md,
"Stage-wise derivatives").
:func:`stagewise_derivatives` checks both premises (affine inputs, linear placeholders) and raises
:class:`ValueError` where a transcription breaks them.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass
class StageCall:
    """One mapped call of a stage Function in a transcription.

    Attributes
    ----------
    function : casadi.Function
        The SX stage Function (column outputs).
    count : int
        Number of instances (columns).
    args : list of casadi.MX
        Its inputs, each (rows, count) or (rows, 1) (broadcast).
    outputs : casadi.MX, shape (R, count)
        The real outputs, stacked (R = the sum of the output rows).
    placeholder : casadi.MX, shape (R, count)
        The symbol that stands for ``outputs`` in the transcription.
    """

    function: ca.Function
    count: int
    args: list
    outputs: ca.MX
    placeholder: ca.MX


class StageCalls:
    """Records the stage calls of one transcription (module docstring).

    Call it as ``calls(F, K, *args)`` instead of ``F.map(K)(*args)``: it returns one placeholder
    per output of ``F``, shaped like the mapped output, (rows, K).
    """

    def __init__(self):
        self.calls: list[StageCall] = []

    def __call__(self, fn: ca.Function, count: int, *args) -> list:
        """Map ``fn`` over ``count`` instances of ``args`` and return placeholders of its outputs."""
        for j in range(fn.n_out()):
            if fn.size2_out(j) != 1:
                raise ValueError(f"stage Function {fn.name()}: output {fn.name_out(j)} is not a column")
        args = [ca.MX(a) if not isinstance(a, ca.MX) else a for a in args]
        real = (fn.map(count) if count > 1 else fn)(*args)
        real = [real] if isinstance(real, ca.MX) else list(real)
        rows = [fn.size1_out(j) for j in range(fn.n_out())]
        y = ca.MX.sym(f"y{len(self.calls)}_{fn.name()}", sum(rows), count)
        self.calls.append(StageCall(fn, count, args, ca.vertcat(*real), y))
        out, k = [], 0
        for r in rows:
            out.append(y[k:k + r, :])
            k += r
        return out

    @property
    def placeholders(self) -> list:
        return [c.placeholder for c in self.calls]

    def substitute(self, exprs: list) -> list:
        """``exprs`` with every placeholder replaced by its real outputs (MX)."""
        if not self.calls:
            return list(exprs)
        return ca.substitute(list(exprs), self.placeholders, [c.outputs for c in self.calls])


def _blockdiag(m: ca.MX, width: int, count: int) -> ca.MX:
    """The ``count`` blocks of ``m`` (rows, width·count), side by side, as a block diagonal."""
    if count == 1:
        return m
    return ca.diagcat(*ca.horzsplit(m, width))


def _mapped(fn: ca.Function, count: int, threads: int) -> ca.Function:
    """``fn`` mapped over ``count`` instances, on ``threads`` threads when more than one."""
    return fn.map(count, "thread", min(int(threads), count)) if threads > 1 else fn.map(count)


def _stage_derivatives(fn: ca.Function, xdep: list[int]):
    """SX Functions ``jac(ins…) -> ∂F/∂z`` and ``hess(ins…, w) -> ∇²_zz(wᵀF)`` of one stage,
    ``z`` the inputs ``xdep`` stacked.

    Without CSE: the stage Function is already eliminated, and CasADi's derivative graphs share
    their subexpressions; on the UR5 pair's node CSE took 9.7 s of the 10 s build for 2 % fewer
    instructions (662 k against 675 k) and no faster evaluation (4.03 against 4.08 ms).
    """
    ins = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    out = ca.vertcat(*fn.call(ins))
    z = ca.vertcat(*[ins[i] for i in xdep])
    w = ca.SX.sym("w", out.numel())
    jac = ca.Function(f"{fn.name()}_jac", ins, [ca.jacobian(out, z)])
    hess = ca.Function(f"{fn.name()}_hess", ins + [w], [ca.hessian(ca.dot(w, out), z)[0]])
    return jac, hess


def stagewise_derivatives(x: ca.MX, p: ca.MX, f_lin: ca.MX, g_lin: ca.MX, calls: StageCalls,
                          threads: int = 1) -> dict:
    """The constraint Jacobian and the Hessian of the Lagrangian, stage by stage.

    Parameters
    ----------
    x, p : casadi.MX
        Decision vector (nx,) and parameters (np,).
    f_lin, g_lin : casadi.MX
        Objective (scalar) and constraints (ng,) in terms of ``x``, ``p`` and the placeholders of
        ``calls``; linear in the placeholders.
    calls : StageCalls
    threads : int
        Threads of each mapped stage Jacobian and Hessian (``map(K, "thread", threads)``); 1 maps
        them serially (the form the compiled path generates C for).

    Returns
    -------
    dict
        ``jac_g``: ``nlp_jac_g(x, p) -> (g, jac_g_x)`` (ng,), (ng, nx); ``hess_lag``:
        ``nlp_hess_l(x, p, lam_f, lam_g) -> triu_hess_gamma_x_x`` (nx, nx), upper triangle; the
        signatures of nlpsol's ``jac_g`` and ``hess_lag`` options.

    Raises
    ------
    ValueError
        A call's inputs are not affine in ``x``, depend on another call's outputs, or the
        objective or constraints are not linear in the placeholders.
    """
    ys = calls.placeholders
    yall = ca.vertcat(*[ca.vec(y) for y in ys]) if ys else ca.MX(0, 1)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g_lin.numel())
    L = lam_f * f_lin + ca.dot(lam_g, g_lin)
    jac = ca.jacobian(g_lin, x)
    hess = ca.hessian(L, x)[0]
    for name, e in (("the constraint Jacobian", jac), ("the Hessian", hess)):
        if ca.depends_on(e, yall):
            raise ValueError(f"stagewise derivatives: {name} outside the stage calls depends on their outputs")
    for c in calls.calls:
        fn, K = c.function, c.count
        if ca.depends_on(ca.vertcat(*[ca.vec(a) for a in c.args]), yall):
            raise ValueError(f"stagewise derivatives: the inputs of {fn.name()} depend on another call's outputs")
        xdep = [i for i, a in enumerate(c.args) if ca.depends_on(a, x)]
        if not xdep:
            raise ValueError(f"stagewise derivatives: {fn.name()} does not depend on the decisions")
        Z = ca.vertcat(*[c.args[i] if c.args[i].size2() == K else ca.repmat(c.args[i], 1, K) for i in xdep])
        D = ca.jacobian(ca.vec(Z), x)
        if ca.depends_on(D, x):
            raise ValueError(f"stagewise derivatives: the inputs of {fn.name()} are not affine in the decisions")
        nz, R = Z.size1(), c.placeholder.size1()
        W = ca.reshape(ca.jacobian(L, c.placeholder).T, R, K)
        if ca.depends_on(W, ca.vertcat(x, yall)):
            raise ValueError(f"stagewise derivatives: the NLP is not linear in the outputs of {fn.name()}")
        GY = ca.jacobian(g_lin, c.placeholder)
        jac_fn, hess_fn = _stage_derivatives(fn, xdep)
        jmap, hmap = (_mapped(jac_fn, K, threads), _mapped(hess_fn, K, threads)) if K > 1 else (jac_fn, hess_fn)
        if GY.nnz() > 0:
            jac = jac + ca.mtimes([GY, _blockdiag(jmap(*c.args), nz, K), D])
        hess = hess + ca.mtimes([D.T, _blockdiag(hmap(*c.args, W), nz, K), D])
    g_real, = calls.substitute([g_lin])
    jac_g = ca.Function("nlp_jac_g", [x, p], [g_real, jac], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [ca.triu(hess)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    return {"jac_g": jac_g, "hess_lag": hess_lag}
