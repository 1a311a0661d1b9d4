"""Reactionless capture as optimal control: transcriptions ``ocp`` and ``ocp-reduced``.

Importing this package registers both methods (:mod:`rlocp.registry`). Layers:
:mod:`~rlocp.ocp.stages` (SX Functions per interval and node) → :mod:`~rlocp.ocp.full` and
:mod:`~rlocp.ocp.reduced` (transcriptions) → :mod:`~rlocp.ocp.solve` (thin Ipopt wrapper).
docs/ocp.md describes the formulations.
"""

from rlocp.ocp.settings import BuildSettings, OcpReducedSettings, OcpSettings, SolverSettings
from rlocp.ocp.full import FullOcp
from rlocp.ocp.reduced import ReducedOcp

__all__ = ["OcpSettings", "OcpReducedSettings", "SolverSettings", "BuildSettings", "FullOcp", "ReducedOcp"]
