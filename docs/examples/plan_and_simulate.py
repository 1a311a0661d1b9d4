"""Example: run one planner from Python, check it in the forward simulator, score it."""

from rlocp import load_problem
from rlocp.registry import get_method
from rlocp.simulation import compute_metrics, simulate

problem = load_problem("problems/spinning.py")
cls = get_method("strategy-a")
settings = problem.settings_for("strategy-a")
plan = cls(settings).run(problem)
sim = simulate(problem, plan)
metrics = compute_metrics(problem, plan, sim, wall_time=0.0)
print(plan.status, plan.message)
print({k: metrics[k] for k in ("success", "terminal_position_error", "max_base_angular_velocity",
                               "min_target_clearance")})
