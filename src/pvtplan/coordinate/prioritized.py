"""Prioritized planning (the paper's Algorithm 3; Erdmann & Lozano-Perez 1987).

Robots are planned one at a time in priority order; each avoids its known
obstacles and the regions induced by every robot planned before it. The
default priority is the paper's: start-goal Euclidean distance, longest first,
ties broken by id.

Incomplete by nature: a failure means "no motion for this robot given the
ones before it", not that the scenario has no solution; the reason says so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

from ..errors import Infeasible, InvalidInput
from ..model import Box, Scenario, Trajectory
from .domain import Domain


def default_order(scenario: Scenario) -> tuple[str, ...]:
    """Descending start-goal distance, ties by id (the paper's priority)."""
    return tuple(r.id for r in sorted(scenario.robots, key=lambda r: (-r.start_goal_distance, r.id)))


def check_order(order: Sequence[str], ids: Sequence[str]) -> tuple[str, ...]:
    """An explicit order must name every robot exactly once."""
    order = tuple(order)
    unknown = [o for o in order if o not in ids]
    if unknown:
        raise InvalidInput(f"order names unknown robot(s): {', '.join(map(repr, unknown))}")
    dup = sorted({o for o in order if order.count(o) > 1})
    if dup:
        raise InvalidInput(f"order names robot(s) more than once: {', '.join(map(repr, dup))}")
    missing = [i for i in ids if i not in order]
    if missing:
        raise InvalidInput(f"order leaves out robot(s): {', '.join(map(repr, missing))}")
    return order


def _regions(n: int) -> str:
    return "the 1 region" if n == 1 else f"the {n} regions"


@dataclass
class PrioritizedResult:
    status: str
    trajectories: dict[str, Trajectory]
    reason: str = ""
    stats: dict[str, object] = field(default_factory=dict)


def prioritized(domain: Domain, order: Sequence[str], deadline: float | None = None) -> PrioritizedResult:
    """Plan ``domain``'s robots in ``order``.

    ``deadline`` is a ``time.perf_counter()`` value after which planning stops
    with status ``limit``.
    """
    solution: dict[str, Trajectory] = {}
    for k, rid in enumerate(order):
        if deadline is not None and time.perf_counter() > deadline:
            return PrioritizedResult(
                "limit", {}, f"time limit reached after planning {k} of {len(order)} robots",
                {"robots_planned": k},
            )
        constraints: list[Box] = []
        for done in order[:k]:
            constraints.extend(domain.constraint(rid, done, solution[done]))
        try:
            solution[rid] = domain.plan_single(rid, constraints)
        except Infeasible as exc:
            return PrioritizedResult(
                "infeasible",
                {},
                f"robot {rid!r} (priority {k + 1} of {len(order)}) has no motion that avoids "
                f"{_regions(len(constraints))} of the robots before it: {exc.reason} "
                "(this order fails; another order or pcbs may still succeed)",
                {"robots_planned": k, "failed_robot": rid},
            )
    return PrioritizedResult("solved", solution, "", {"robots_planned": len(order)})
