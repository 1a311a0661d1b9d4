"""Example: the paper's floating-base quantities at the start pose, numerically and symbolically."""

import numpy as np

from rlocp import load_problem
from rlocp.dynamics.numeric import NumericModel
from rlocp.dynamics.symbolic import SymbolicModel

problem = load_problem("problems/spinning.py")
robot, q0 = problem.robot, problem.q0

numeric = NumericModel(robot, problem.independent)
terms = numeric.terms(q0)
print("H̃bm (3b):", np.round(terms["H_bm_tilde"], 4))
print("S (14) at the start pose:", float(terms["S"]))

symbolic = SymbolicModel(robot, problem.independent)
S = symbolic["S"]                      # a casadi.Function of q, from Pinocchio's own CRBA and Jacobians
print("symbolic S:", float(S(q0)))
assert abs(float(S(q0)) - float(terms["S"])) < 1e-10

# A joint rate in the reaction null space leaves the base attitude alone.
_, _, Vt = np.linalg.svd(terms["H_bm_tilde"])
dphi = Vt[-1]
print("base twist for a null-space joint rate:", np.round(numeric.base_twist(q0, dphi), 12))
