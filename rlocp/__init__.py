"""rlocp: reactionless trajectory optimization for free-floating dual-arm space robots."""

__version__ = "0.1.0"

from rlocp.errors import BridgeVersionError, InputError, RlocpError  # noqa: E402
from rlocp.models import Arm, Robot, Target, dual_arm_from_urdf, paper_robot, paper_target, PAPER_START_PHI  # noqa: E402
from rlocp.problem import Problem, Tolerances, load_problem  # noqa: E402
from rlocp.results import PlanResult, SolverStats  # noqa: E402

__all__ = ["__version__", "RlocpError", "InputError", "BridgeVersionError", "Arm", "Robot", "Target",
           "dual_arm_from_urdf", "paper_robot", "paper_target", "PAPER_START_PHI", "Problem", "Tolerances", "load_problem",
           "PlanResult", "SolverStats"]
