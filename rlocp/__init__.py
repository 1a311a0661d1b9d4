"""rlocp: reactionless trajectory optimization for free-floating dual-arm space robots."""

__version__ = "0.1.0"

from rlocp.errors import RlocpError, InputError, BridgeVersionError  # noqa: E402

__all__ = ["__version__", "RlocpError", "InputError", "BridgeVersionError"]
