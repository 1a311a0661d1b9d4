"""The singularity bounds between the nodes: find where a plan dips below them, raise the nodes'.

The S and GJM bounds are imposed at the nodes only (:meth:`rlocp.ocp.formulation.functions.path`).
Where a bound is active the plan rides it at two nodes and sags between them: on
problems/spinning.py S fell to 0.46 between nodes 2.4 s apart against its bound of 0.59. Each
node carries its own thresholds as parameters (:meth:`~rlocp.ocp.formulation.formulation.Formulation.node_values`),
so the template stays; :func:`raised_thresholds` lifts the thresholds of the two nodes around every
interval whose plan dips below the bound by that dip (times ``overshoot``), and the OCP solves
again from its solution (``OcpSettings.between_node_rounds``).
"""

from __future__ import annotations

import numpy as np

#: The share by which a node's threshold is raised beyond the dip it must lift.
OVERSHOOT = 1.25


def interval_minima(t: np.ndarray, values: np.ndarray, T: float, N: int) -> np.ndarray:
    """Smallest value of each of the N intervals of [0, T].

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times, s.
    values : ndarray, shape (K,) or (K, m)
        Samples.
    T : float
        End time, s.
    N : int
        Intervals.

    Returns
    -------
    ndarray, shape (N,) or (N, m)
        Per interval, the minimum over the samples in it (its end nodes included).
    """
    t = np.asarray(t, dtype=float)
    vals = np.asarray(values, dtype=float)
    edges = np.linspace(0.0, T, N + 1)
    tol = 1e-9 * max(1.0, T)
    out = []
    for i in range(N):
        sel = (t >= edges[i] - tol) & (t <= edges[i + 1] + tol)
        out.append(vals[sel].min(axis=0) if sel.any() else np.full(vals.shape[1:], np.inf))
    return np.array(out)


def raised_thresholds(form, node_block: np.ndarray, t: np.ndarray, S: np.ndarray, gjm: np.ndarray,
                      overshoot: float = OVERSHOOT) -> tuple[np.ndarray | None, float]:
    """The node parameters with raised singularity thresholds, or None if the plan keeps the bounds.

    Parameters
    ----------
    form : rlocp.ocp.formulation.formulation.Formulation
    node_block : ndarray, shape (node_layout.size, N)
        The ``node`` parameters of nodes 1..N (:meth:`~rlocp.ocp.formulation.formulation.Formulation.node_values`).
    t : ndarray, shape (K,)
        The plan's sample times, s.
    S : ndarray, shape (K,)
        S at the samples (S's units).
    gjm : ndarray, shape (K, n_arms)
        Each arm's GJM index at the samples.
    overshoot : float
        A node's threshold rises by ``overshoot`` × the dip of the interval it bounds.

    Returns
    -------
    node_block : ndarray or None
        A raised copy, None if no interval dips below its bound (relative 1e-6).
    worst : float
        The largest dip below a bound, relative to that bound (0 if none).
    """
    st, T, N, na = form.settings, float(form.problem.T), form.settings.N, form.sizes.n_arms
    thr = form.node_layout.rows("thresholds").start  # S's threshold, then each arm's GJM threshold
    checks = []  # (row of the threshold in a node column, samples, the bound given)
    if st.singularity_bound:
        checks.append((thr, np.asarray(S, dtype=float), form.singularity_threshold))
    if st.gjm_bound:
        G = np.atleast_2d(np.asarray(gjm, dtype=float))
        for i in range(na):
            checks.append((thr + 1 + i, G[:, i], float(form.gjm_thresholds[i])))
    out, worst = np.array(node_block, dtype=float, copy=True), 0.0
    for row, vals, bound in checks:
        dips = bound - interval_minima(t, vals, T, N)
        lift = np.zeros(N)  # per node 1..N: the larger dip of its two intervals
        for i in np.flatnonzero(dips > 1e-6 * bound):
            worst = max(worst, float(dips[i] / bound))
            for node in (i, i + 1):  # the interval's end nodes (node 0, the start, is not bounded)
                if node >= 1:
                    lift[node - 1] = max(lift[node - 1], dips[i])
        out[row] += overshoot * lift
    return (out if worst > 0 else None), worst
