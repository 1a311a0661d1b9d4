"""The two registered OCP methods: ``ocp`` and ``ocp-reduced``, each the method contract of
:class:`rlocp.ocp.base.OcpMethod` with its settings and its transcription.

``ocp`` (:class:`FullOcp`) transcribes the full free-floating dynamics
(:mod:`rlocp.ocp.transcription.full`); ``ocp-reduced`` (:class:`ReducedOcp`) the momentum-reduced
model (:mod:`rlocp.ocp.transcription.reduced`). docs/ocp.md describes both formulations.
"""

from __future__ import annotations

from rlocp.ocp.base import OcpMethod
from rlocp.ocp.settings import OcpReducedSettings, OcpSettings
from rlocp.ocp.transcription import full, reduced
from rlocp.registry import register


@register("ocp")
class FullOcp(OcpMethod):
    """Full-dynamics OCP (:mod:`rlocp.ocp.transcription.full`); see :class:`OcpMethod` for the
    contract and :class:`rlocp.ocp.settings.OcpSettings` for the settings."""

    settings_class = OcpSettings
    build = staticmethod(full.build)
    values = staticmethod(full.values)
    guess_times = staticmethod(full.guess_times)


@register("ocp-reduced")
class ReducedOcp(OcpMethod):
    """Momentum-reduced OCP (:mod:`rlocp.ocp.transcription.reduced`); see :class:`OcpMethod` for
    the contract and :class:`rlocp.ocp.settings.OcpReducedSettings` for the settings."""

    settings_class = OcpReducedSettings
    build = staticmethod(reduced.build)
    values = staticmethod(reduced.values)
