"""pvtplan: time-optimal, risk-bounded motion planning for robot fleets on fixed paths."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .errors import Infeasible, InvalidInput, InvalidPlan, InvalidScenario, PvtplanError

if TYPE_CHECKING:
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

#: The model's names, imported on first use: pvtplan.model needs numpy
#: (~0.2 s), which ``pvtplan --version`` and ``--help`` must not pay for.
_MODEL_NAMES = frozenset({"Box", "ConflictZone", "KnownObstacle", "Limits", "Plan", "Robot", "Safety", "Scenario",
                          "Segment", "Trajectory"})


def __getattr__(name: str) -> Any:
    if name in _MODEL_NAMES:
        from . import model

        value = getattr(model, name)
        globals()[name] = value  # later look-ups bypass this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _MODEL_NAMES)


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
