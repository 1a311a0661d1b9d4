"""A third linear-algebra backend of :func:`~rlocp.dynamics.quantities.floating_base_terms`: stacks.

Beside :class:`~rlocp.dynamics.quantities.NumpyOps` (one configuration) and
:class:`~rlocp.dynamics.quantities.CasadiOps` (symbolic), :class:`BatchOps` evaluates the one
definition on K configurations at once, each matrix a stack of shape (K, r, c).
:func:`batch_indices` uses it for the paper's indices along a simulated trajectory, about 50
times faster than K calls of ``NumericModel.terms``.
"""

from __future__ import annotations

import numpy as np

from rlocp.dynamics.quantities import NumpyOps, floating_base_terms


class _Batch:
    """A stack of K equal-shaped matrices, data shape (K, r, c), that behaves like one r×c matrix
    under ``@``, ``+``, ``-``, ``.T`` and ``.shape``, so that the one definition
    :func:`~rlocp.dynamics.quantities.floating_base_terms` evaluates a whole trajectory at once."""

    __slots__ = ("a",)

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)

    @property
    def shape(self):
        return self.a.shape[-2:]

    @property
    def T(self):
        return _Batch(np.swapaxes(self.a, -1, -2))

    def __matmul__(self, other):
        return _Batch(self.a @ _raw(other))

    def __rmatmul__(self, other):
        return _Batch(_raw(other) @ self.a)

    def __add__(self, other):
        return _Batch(self.a + _raw(other))

    def __sub__(self, other):
        return _Batch(self.a - _raw(other))

    def __neg__(self):
        return _Batch(-self.a)


def _raw(x):
    return x.a if isinstance(x, _Batch) else np.asarray(x, dtype=float)


class BatchOps:
    """The linear algebra of :class:`~rlocp.dynamics.quantities.NumpyOps` on :class:`_Batch` stacks.

    A determinant is returned as a stack of 1×1 matrices, so ``vcat`` of them is a column.
    """

    @staticmethod
    def solve(A, B):
        return _Batch(np.linalg.solve(_raw(A), _raw(B)))

    @staticmethod
    def det(A):
        return _Batch(np.linalg.det(_raw(A))[..., None, None])

    @staticmethod
    def sqrt(A):
        return _Batch(np.sqrt(_raw(A)))

    @staticmethod
    def fabs(A):
        return _Batch(np.abs(_raw(A)))

    @staticmethod
    def sub(A, rows, cols):
        return _Batch(_raw(A)[..., list(rows), :][..., list(cols)])

    @staticmethod
    def blkdiag(*blocks):
        raw = [_raw(b) for b in blocks]
        lead = np.broadcast_shapes(*(b.shape[:-2] for b in raw))
        n, m = sum(b.shape[-2] for b in raw), sum(b.shape[-1] for b in raw)
        out, i, j = np.zeros(lead + (n, m)), 0, 0
        for b in raw:
            out[..., i:i + b.shape[-2], j:j + b.shape[-1]] = b
            i, j = i + b.shape[-2], j + b.shape[-1]
        return _Batch(out)

    @staticmethod
    def vcat(blocks):
        raw = [_raw(b) for b in blocks]
        lead = np.broadcast_shapes(*(b.shape[:-2] for b in raw))
        return _Batch(np.concatenate([np.broadcast_to(b, lead + b.shape[-2:]) for b in raw], axis=-2))

    @staticmethod
    def hcat(blocks):
        raw = [_raw(b) for b in blocks]
        lead = np.broadcast_shapes(*(b.shape[:-2] for b in raw))
        return _Batch(np.concatenate([np.broadcast_to(b, lead + b.shape[-2:]) for b in raw], axis=-1))

    @staticmethod
    def eye(n):
        return _Batch(np.eye(n)[None])

    @staticmethod
    def zeros(r, c):
        return _Batch(np.zeros((1, r, c)))


def batch_indices(robot, layout, M: np.ndarray, ee_jacobians: np.ndarray, R_base: np.ndarray) -> dict:
    """S (14) and the GJM indices at K configurations, from their Pinocchio primitives.

    Evaluates :func:`~rlocp.dynamics.quantities.floating_base_terms` (the one definition) on
    stacks, which is about 50 times faster than K calls of ``NumericModel.terms``.

    Parameters
    ----------
    M : ndarray, shape (K, nv, nv)
        Joint-space inertia matrices.
    ee_jacobians : ndarray, shape (K, n_arms, 6, nv)
        LOCAL_WORLD_ALIGNED end-effector Jacobians.
    R_base : ndarray, shape (K, 3, 3)
        Base rotations.

    Returns
    -------
    dict
        ``S`` (K,) (NaN without a partition) and ``gjm_index`` (K, n_arms). Where Jg is singular
        both are NaN (H̃bh is then undefined).
    """
    K = len(M)
    try:
        terms = floating_base_terms(_Batch(M), [_Batch(ee_jacobians[:, i]) for i in range(robot.n_arms)],
                                    _Batch(R_base), layout, BatchOps)
    except np.linalg.LinAlgError:  # one singular Jg in the stack: evaluate one by one
        out = [batch_indices(robot, layout, M[k:k + 1], ee_jacobians[k:k + 1], R_base[k:k + 1])
               if _invertible_jg(robot, layout, M[k], ee_jacobians[k], R_base[k])
               else {"S": np.full(1, np.nan), "gjm_index": np.full((1, robot.n_arms), np.nan)}
               for k in range(K)]
        return {"S": np.concatenate([o["S"] for o in out]),
                "gjm_index": np.concatenate([o["gjm_index"] for o in out])}
    S = terms["S"].a.reshape(K) if "S" in terms else np.full(K, np.nan)
    return {"S": S, "gjm_index": terms["gjm_index"].a.reshape(K, robot.n_arms)}


def _invertible_jg(robot, layout, M, J, R) -> bool:
    try:
        floating_base_terms(M, list(J), R, layout, NumpyOps)
    except np.linalg.LinAlgError:
        return False
    return True
