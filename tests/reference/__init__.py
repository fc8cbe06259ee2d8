"""Independent reference solvers and checkers, used only by tests and benchmarks.

Nothing here is imported by the library, and nothing here shares code with
``pvtplan.single``: the point is to cross-check two unrelated methods.
"""

from .feasibility import violations
from .milp import MilpResult, free_space_min_arrival, milp_min_arrival

__all__ = ["MilpResult", "free_space_min_arrival", "milp_min_arrival", "violations"]
