"""User-facing errors.

Every problem that a user can cause (a bad problem file, a missing URDF, an unknown frame, a
bridge/runtime version mismatch) raises :class:`RlocpError` with a one-line message. The CLI turns
it into that line on stderr and exit code 2.
"""


class RlocpError(Exception):
    """A problem in the user's input or environment, reported as one line."""


class InputError(RlocpError, ValueError):
    """Bad input: a problem file, a model file, a field value."""


class BridgeVersionError(RlocpError, ImportError):
    """The compiled bridge was built against other pin/casadi versions than the ones installed."""


class WarmStartUnavailable(RlocpError):
    """A plan given as an initial guess cannot be used: it failed, or it does not cover [0, T].

    Raised by :func:`rlocp.ocp.transcription.guess.plan_guess`; the OCP then starts from its documented
    interpolation and its result's message says why."""
