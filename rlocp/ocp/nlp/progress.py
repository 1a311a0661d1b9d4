"""Progress lines from Ipopt's iterations, for long solves run from the command line.

Ipopt's own output is off by default (``print_level`` 0). Instead :func:`report_progress` names a
sink (``print``, a logger) for the solves run inside it; each of them then writes a line at most
every ``every`` seconds of wall time, and one when it ends:

``[ocp, N = 25] iteration 40: objective 0.0102, constraint violation 3.1e-06, 12 s``
``[ocp, N = 25] Solve_Succeeded after 61 iterations, 19 s``

Each solve of a grid continuation has its own label (:func:`solve_label`), so a count that
restarts at 0 says which grid it belongs to, and :func:`finish` closes each solve's lines with
Ipopt's own iteration count. The lines count Ipopt's calls back (the first one is iteration 0);
in its restoration phase Ipopt calls back more often than it counts iterations, and the closing
line then says so, so that the two numbers never silently disagree.
"""

from __future__ import annotations

import contextlib
import re
import time
from contextvars import ContextVar
from typing import Callable, Iterator

import casadi as ca
import numpy as np

_SINK: ContextVar[tuple[Callable[[str], None], float] | None] = ContextVar("rlocp_progress", default=None)


@contextlib.contextmanager
def report_progress(sink: Callable[[str], None], every: float = 5.0) -> Iterator[None]:
    """Within this context, every OCP solve reports its iterations to ``sink``.

    Parameters
    ----------
    sink : callable
        Takes one line (str).
    every : float
        Least wall time between two lines of one solve, s.
    """
    token = _SINK.set((sink, float(every)))
    try:
        yield
    finally:
        _SINK.reset(token)


def note(line: str) -> None:
    """Write ``line`` to the sink of :func:`report_progress`, if one is set."""
    cur = _SINK.get()
    if cur is not None:
        cur[0](line)


@contextlib.contextmanager
def ticking(prefix: str, every: float = 10.0, expected: float | None = None) -> Iterator[None]:
    """While the body runs (a C compile), write ``<prefix>: 20 s (about 60 s expected)`` to the
    sink of :func:`report_progress` every ``every`` seconds, one line per tick (so a log file reads
    as a terminal does); nothing without a sink. The lines come from a thread, which runs while
    the body waits on a subprocess."""
    import threading  # noqa: PLC0415
    cur = _SINK.get()
    if cur is None:
        yield
        return
    sink, stop, t0 = cur[0], threading.Event(), time.perf_counter()

    def tick():
        while not stop.wait(every):
            left = "" if expected is None else f" (about {expected:.0f} s expected)"
            sink(f"{prefix}: {time.perf_counter() - t0:.0f} s{left}")

    thread = threading.Thread(target=tick, name="rlocp-compile-ticks", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


class IterationReporter(ca.Callback):
    """Ipopt ``iteration_callback`` that writes throttled progress lines (module docstring).

    Parameters
    ----------
    label : str
        Prefix of the lines, e.g. the method name.
    nx, ng : int
        Sizes of the decision vector and the constraints.
    lbg, ubg : ndarray, shape (ng,)
        Constraint bounds, for the violation.
    objective_scale : float
        The reported objective is ``f / objective_scale`` (physical units).
    sink : callable
    every : float
        Least wall time between two lines, s.
    """

    def __init__(self, label, nx, ng, lbg, ubg, objective_scale, sink, every):
        ca.Callback.__init__(self)
        self.label, self.nx, self.ng = label, nx, ng
        self.lbg, self.ubg = np.asarray(lbg), np.asarray(ubg)
        self.scale, self.sink, self.every = objective_scale, sink, every
        self.iteration, self.t0, self.t_last = 0, time.perf_counter(), -np.inf
        names = [ca.nlpsol_out(i) for i in range(ca.nlpsol_n_out())]
        self._f, self._g = names.index("f"), names.index("g")
        # a CasADi name: letters, digits and single underscores
        self.construct("progress_" + re.sub(r"[^0-9A-Za-z]+", "_", label).strip("_"), {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        now = time.perf_counter()
        if self.sink is not None and now - self.t_last >= self.every:
            self.t_last = now
            self.sink(self.line(arg, now))
        self.iteration += 1
        return [0]

    def line(self, arg, now: float | None = None) -> str:
        """The progress line for the iterate in ``arg`` (the callback's inputs)."""
        now = time.perf_counter() if now is None else now
        f = float(arg[self._f]) / self.scale
        g = np.asarray(arg[self._g]).ravel()
        viol = float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0))
        return (f"[{self.label}] iteration {self.iteration}: objective {f:.4g}, "
                f"constraint violation {viol:.1e}, {now - self.t0:.0f} s")


_CURRENT = object()


def rebind(reporter: IterationReporter, label: str, objective_scale: float, sink=_CURRENT) -> None:
    """Prepare a solver's reporter for its next solve: its label, objective scale and the sink
    of :func:`report_progress` now (or ``sink``; None silences it), with the count reset."""
    if sink is _CURRENT:
        cur = _SINK.get()
        sink, every = (None, reporter.every) if cur is None else cur
        reporter.every = every
    reporter.label, reporter.scale, reporter.sink = label, objective_scale, sink
    reporter.iteration, reporter.t0, reporter.t_last = 0, time.perf_counter(), -np.inf


def solve_label(method: str, N: int | None = None) -> str:
    """The label of one solve's progress lines: ``"ocp, N = 25"`` (the method and its grid), or the
    method alone without a grid."""
    return method if N is None else f"{method}, N = {int(N)}"


def finish(reporter: IterationReporter | None, return_status: str, iterations: int) -> str | None:
    """Close a solve's progress lines: ``[label] <status> after <n> iterations, <t> s``.

    Call it after the solve and before :func:`rebind` silences the reporter. ``iterations`` is
    Ipopt's ``iter_count``; when the reporter saw another number of calls (Ipopt's restoration
    phase), the line gives both.

    Returns
    -------
    str or None
        The line written, or None when no sink is set.
    """
    if reporter is None or reporter.sink is None:
        return None
    calls = reporter.iteration
    line = (f"[{reporter.label}] {return_status} after {iterations} iterations, "
            f"{time.perf_counter() - reporter.t0:.0f} s")
    if calls != iterations + 1:
        line += (f" (the progress lines counted {calls} calls back, numbered 0 to {calls - 1}: Ipopt calls back "
                 f"more often than it counts iterations in its restoration phase)")
    reporter.sink(line)
    return line
