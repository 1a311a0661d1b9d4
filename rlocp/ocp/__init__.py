"""Reactionless capture as optimal control: the methods ``ocp`` and ``ocp-reduced``.

Importing this package registers both methods (:mod:`rlocp.registry`). Layers, top down:
:mod:`~rlocp.ocp.methods` and :mod:`~rlocp.ocp.base` (the method contract: guess, solve, retry
ladder, between-node re-solve) → :mod:`~rlocp.ocp.transcription` (the grid: ``full``, ``reduced``,
guesses) → :mod:`~rlocp.ocp.formulation` (the problem's constants, parameter layouts and named SX
Functions) → :mod:`~rlocp.ocp.nlp` (template, assembly, stage-wise derivatives, compiled cache,
Ipopt). docs/ocp.md describes the formulations; docs/architecture.md the folders.
"""

from rlocp.ocp.methods import FullOcp, ReducedOcp
from rlocp.ocp.settings import BuildSettings, OcpReducedSettings, OcpSettings, SolverSettings

__all__ = ["OcpSettings", "OcpReducedSettings", "SolverSettings", "BuildSettings", "FullOcp", "ReducedOcp"]
