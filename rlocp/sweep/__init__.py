"""Capture envelopes: ``rlocp sweep`` runs a grid of problem variants × methods on Dask.

Modules: :mod:`~rlocp.sweep.spec` (``--vary`` specs and the grid), :mod:`~rlocp.sweep.variants`
(:func:`make_variant` and the per-worker problem cache), :mod:`~rlocp.sweep.engine` (cells on a
``distributed`` cluster),
:mod:`~rlocp.sweep.driver` (:func:`run_sweep`), :mod:`~rlocp.sweep.report` and
:mod:`~rlocp.sweep.figures` (the envelope report) and :mod:`~rlocp.sweep.cli` (the ``sweep``
subcommand). The sweep folder and its Parquet table are :mod:`rlocp.store.table`'s. docs/sweep.md is
the user guide.
"""

from rlocp.sweep.driver import run_sweep
from rlocp.sweep.variants import make_variant

__all__ = ["run_sweep", "make_variant"]
