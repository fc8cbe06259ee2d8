"""Prioritized planning (the paper's Algorithm 3; Erdmann & Lozano-Perez 1987).

Robots are planned one at a time in priority order; each avoids what every
robot planned before it forbids (its known obstacles are the domain's
business). The default priority of :func:`pvtplan.coordinate.plan` is the
paper's: start-goal Euclidean distance, longest first, ties broken by id
(:func:`default_order`); without one the domain's id order is used.

Incomplete by nature: a failure means "no motion for this robot given the
ones before it", not that the problem has no solution; the reason says so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Hashable, Mapping, Sequence, TypeVar

from ..errors import Infeasible, InvalidInput
from ..model import Scenario
from .contract import Domain
from .search import SearchOptions, SearchResult, SearchStats

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")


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


@dataclass
class PrioritizedStats(SearchStats):
    """Prioritized planning statistics (failed_robot and the robots blocking it only when one fails)."""

    robots_planned: int = 0
    failed_robot: str | None = None
    blocking: list[str] | None = None


def _constraints(n: int) -> str:
    return "the 1 constraint" if n == 1 else f"the {n} constraints"


def blocking(domain: Domain[C, T], rid: str, before: Sequence[str], solution: Mapping[str, T],
             options: SearchOptions) -> tuple[list[str], bool]:
    """Which of the robots ``before`` (planned, in ``solution``) leave ``rid``
    without a motion: a deletion filter (each robot whose regions are dropped
    in turn, and kept out when ``rid`` still has no motion), so every robot
    named is needed for the failure. Returns the robots, in ``before``'s order,
    and whether the filter finished before the deadline (False: a superset)."""
    keep = [h for h in before if domain.constraint(rid, h, solution[h])]
    for h in list(keep):
        if options.past_deadline():
            return keep, False
        trial = [x for x in keep if x != h]
        try:
            domain.plan_single(rid, [c for x in trial for c in domain.constraint(rid, x, solution[x])])
        except Infeasible:
            keep = trial  # still stuck without h: h is not needed
    return keep, True


def _names(ids: Sequence[str]) -> str:
    quoted = [repr(i) for i in ids]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


def prioritized(domain: Domain[C, T], options: SearchOptions, /) -> SearchResult[T]:
    """Plan ``domain``'s robots in ``options.order`` (default: ``domain.ids``).

    Reads ``options.order`` and ``options.deadline``; fails in phase ``time``
    at the deadline, ``search`` when a robot has no motion given the ones
    before it (``root`` when that robot has no motion even alone).
    """
    order = check_order(options.order, domain.ids) if options.order is not None else tuple(domain.ids)
    stats = PrioritizedStats()
    t0 = time.perf_counter()
    result = _plan_in_order(domain, order, options, stats)
    stats.time_search_s = time.perf_counter() - t0
    return result


def _plan_in_order(domain: Domain[C, T], order: tuple[str, ...], options: SearchOptions,
                   stats: PrioritizedStats) -> SearchResult[T]:
    solution: dict[str, T] = {}
    for k, rid in enumerate(order):
        if options.past_deadline():
            return SearchResult("limit", reason=f"time limit reached after planning {k} of {len(order)} robots",
                                stats=stats, failed="time")
        constraints: list[C] = []
        for done in order[:k]:
            constraints.extend(domain.constraint(rid, done, solution[done]))
        try:
            solution[rid] = domain.plan_single(rid, constraints)
        except Infeasible as exc:
            stats.failed_robot = rid
            if not constraints:
                return SearchResult(
                    "infeasible", reason=f"robot {rid!r} cannot reach its goal even alone: {exc.reason}",
                    stats=stats, failed="root",
                )
            blockers, minimal = blocking(domain, rid, order[:k], solution, options)
            stats.blocking = blockers
            if blockers:
                by = "robot" if len(blockers) == 1 else "robots"
                which = (f"the regions of {by} {_names(blockers)}" + (
                    " (without any one of them it has one)" if minimal and len(blockers) > 1 else
                    "" if minimal else " (the time limit cut the search for fewer)"))
            else:
                which = f"{_constraints(len(constraints))} of the robots before it"
            return SearchResult(
                "infeasible",
                reason=f"robot {rid!r} (priority {k + 1} of {len(order)}) has no motion that avoids "
                f"{which}: {exc.reason} (this order fails; another order, pbs or pcbs may still succeed)",
                stats=stats, failed="search",
            )
        stats.robots_planned = k + 1
    return SearchResult("solved", solution, stats=stats)
