"""Figure writing in forked background processes, so that it overlaps the next method's planning.

A method's figures take seconds of matplotlib and need nothing but its finished
results, while the next method's planner or Ipopt uses one core. :class:`BackgroundJobs` runs
each job in a child forked from this process (no pickling: the child has the results already), at
most ``max_running`` at a time, and :meth:`BackgroundJobs.wait` turns a child's failure into one
line. The files a job writes are the same as when it runs in this process.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from typing import Callable

from rlocp.errors import InputError, RlocpError


def _child(job: Callable[[], object], conn) -> None:
    """Body of a forked job: run it, send None or a one-line error, and exit without cleanup."""
    try:
        job()
        conn.send(None)
        code = 0
    except OSError as exc:
        what = f" ({exc.filename})" if exc.filename else ""
        conn.send(f"could not write the results: {exc.strerror or exc}{what}")
        code = 1
    except BaseException as exc:  # noqa: BLE001  (reported to the parent in one line)
        conn.send(f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
        code = 1
    finally:
        conn.close()
    os._exit(code)


class BackgroundJobs:
    """Run callables in forked children, at most ``max_running`` at once (0: run them inline).

    Parameters
    ----------
    max_running : int
        Children alive at once; a :meth:`submit` beyond it waits for the oldest one. 0 runs every
        job in this process at once (so does a process that cannot fork children: no ``fork``
        start method, or a daemonic process such as a pool worker).

    Use as a context manager: leaving the block waits for every job, or, after an exception,
    kills the children that are still running.
    """

    def __init__(self, max_running: int = 1):
        can_fork = "fork" in mp.get_all_start_methods() and not mp.current_process().daemon
        self.max_running = max_running if can_fork else 0
        self._running: list[tuple[str, mp.process.BaseProcess, object]] = []
        self._errors: list[str] = []

    def submit(self, label: str, job: Callable[[], object]) -> None:
        """Start ``job()`` in a child (or run it now, inline); ``label`` names it in an error."""
        if self.max_running <= 0:
            job()
            return
        while len(self._running) >= self.max_running:
            self._join_oldest()
        ctx = mp.get_context("fork")
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_child, args=(job, send), daemon=True)
        proc.start()
        send.close()
        self._running.append((label, proc, recv))

    def _join_oldest(self) -> None:
        label, proc, recv = self._running.pop(0)
        try:
            message, said = recv.recv(), True
        except EOFError:  # the child died without a word (killed, os._exit, or a crash in C)
            message, said = None, False
        proc.join()
        recv.close()
        if not said or (message is None and proc.exitcode != 0):
            message = f"it stopped without finishing (exit code {proc.exitcode})"
        if message is not None:
            self._errors.append(f"{label}: {message}")

    def wait(self) -> None:
        """Wait for every job.

        Raises
        ------
        InputError
            If a job could not write its files (the first such error, one line).
        RlocpError
            If a job failed otherwise (one line naming the job).
        """
        while self._running:
            self._join_oldest()
        if self._errors:
            first = self._errors[0]
            if "could not write the results" in first:
                raise InputError(first)
            raise RlocpError(f"writing {first}")

    def kill(self) -> None:
        """Stop the children still running and forget them."""
        for _, proc, recv in self._running:
            proc.kill()
            proc.join()
            recv.close()
        self._running.clear()

    def __enter__(self) -> "BackgroundJobs":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.wait()
        else:
            self.kill()
