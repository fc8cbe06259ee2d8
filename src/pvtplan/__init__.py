"""pvtplan: time-optimal, risk-bounded motion planning for robot fleets on fixed paths."""

from __future__ import annotations

from .errors import Infeasible, InvalidInput, InvalidPlan, InvalidScenario, PvtplanError
from .model import (
    Box,
    ConflictZone,
    KnownObstacle,
    Limits,
    Plan,
    Robot,
    Safety,
    Scenario,
    Segment,
    Trajectory,
)

__version__ = "0.1.0"

__all__ = [
    "Box",
    "ConflictZone",
    "Infeasible",
    "InvalidInput",
    "InvalidPlan",
    "InvalidScenario",
    "KnownObstacle",
    "Limits",
    "Plan",
    "PvtplanError",
    "Robot",
    "Safety",
    "Scenario",
    "Segment",
    "Trajectory",
]
