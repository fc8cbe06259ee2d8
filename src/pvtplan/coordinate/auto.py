"""``auto``: a valid plan fast, then better ones until the time runs out.

1. **First plan**: priority-based search (:mod:`.pbs`), which is fast on
   large fleets; on a fleet of more than :data:`SMALL_FLEET` robots it gets
   :data:`PBS_SHARE` of the time, and prioritized planning (longest robot
   alone first) the rest when PBS has no plan by then. A large fleet whose
   domain says prioritized planning succeeds in any order (``any_order``:
   robots that wait at stations and leave at their goals) starts with
   prioritized planning instead, and PBS gets the time only if that fails:
   the search for an order is wasted time there, and LNS gets it instead.
   When PBS exhausts its orders without a plan, P-CBS
   (:mod:`.cbs`) gets the remaining time instead (not when PBS stopped at a
   pair that has no order even alone: P-CBS would meet it too); when both
   fail, so does ``auto``, with their reasons.
2. **Improvement**: large neighbourhood search (:mod:`.lns`) from that plan;
   for fleets of at most :data:`SMALL_FLEET` robots LNS gets at most half the
   remaining time and P-CBS the rest, since on a small fleet P-CBS can finish
   and end the run with its makespan-optimal plan (within its search: see
   :mod:`.cbs`). The better of the plans is kept.

The run ends early when the plan's cost reaches the lower bound of every robot
alone (optimal), when P-CBS finishes, or when LNS stalls; otherwise at the
deadline, with the best valid plan found. Every plan ``auto`` returns is valid
(the final check of :func:`pvtplan.coordinate.plan` re-checks it), and its
stats say whether it was proven optimal: ``optimality`` is ``lower bound``
(the cost of every robot alone: no plan is better), ``pcbs`` (P-CBS ended on
it), or ``not proven`` (``stopped`` says why the improvement ended).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any, Hashable, TypeVar

from .cbs import pcbs
from .contract import Conflict, Domain
from .lns import LnsStats, better, improve
from .pbs import pbs
from .prioritized import prioritized
from .search import ImprovingStats, SearchOptions, SearchResult

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")

#: Fleets up to this many robots get P-CBS as their second improver.
SMALL_FLEET = 24


@dataclass
class AutoStats(ImprovingStats):
    """What ``auto`` did: which method found the first plan and which improved
    it, the costs along the way, and each phase's own statistics."""

    improved_by: list[str] = field(default_factory=list)
    optimal: bool = False
    optimality: str = "not proven"
    nodes_expanded: int = 0
    phases: dict[str, dict[str, Any]] = field(default_factory=dict)


def _nodes(result: SearchResult[Any]) -> int:
    return int(getattr(result.stats, "nodes_expanded", 0) or 0)


def _alone_costs(domain: Domain[C, T]) -> dict[str, float]:
    """Each robot's cost planned alone (its arrival, for pvtplan)."""
    return {rid: domain.cost({rid: domain.plan_single(rid, ())})[1] for rid in domain.ids}


def _alone(domain: Domain[C, T], costs: dict[str, float] | None = None) -> tuple[float, float]:
    """(largest, sum of) every robot's cost alone: no plan is cheaper (the domain's monotonicity)."""
    alone = list((costs if costs is not None else _alone_costs(domain)).values())
    return max(alone), sum(alone)


def _at_bound(cost: tuple[float, float], stats: AutoStats) -> bool:
    assert stats.lower_bound_makespan is not None and stats.lower_bound_sum is not None
    return not better((stats.lower_bound_makespan, stats.lower_bound_sum), cost, 1e-9 * max(1.0, abs(cost[1])))


Best = tuple[dict[str, T], list[Conflict], tuple[float, float]]


def _exact(domain: Domain[C, T], options: SearchOptions, stats: AutoStats, best: dict[str, T],
           residual: list[Conflict], cost: tuple[float, float]) -> Best[T]:
    """P-CBS for half the remaining time: on a small fleet it often finishes,
    and its plan is then makespan-optimal within its search."""
    half = options if options.deadline is None else dataclasses.replace(
        options, deadline=time.perf_counter() + options.remaining() / 2)
    exact = pcbs(domain, half, incumbent=cost)
    stats.phases["pcbs"] = exact.stats.as_dict()
    stats.nodes_expanded += _nodes(exact)
    if exact.status != "solved":
        if exact.failed == "search" and getattr(exact.stats, "pruned_by_incumbent", None) is not None:
            # the whole tree is searched: nothing in it beats the plan we have
            stats.optimal, stats.optimality, stats.stopped = True, "pcbs", "pcbs finished"
        return best, residual, cost
    exact_cost = domain.cost(exact.trajectories)
    if better(exact_cost, cost):
        best, residual, cost = exact.trajectories, exact.residual, exact_cost
        stats.improved_by.append("pcbs")
    if exact_cost[0] <= cost[0] + 1e-9:
        # P-CBS's best-first search found no shorter makespan than this one
        stats.optimal, stats.optimality, stats.stopped = True, "pcbs", "pcbs finished"
    return best, residual, cost


def _improve(domain: Domain[C, T], options: SearchOptions, stats: AutoStats, best: dict[str, T],
             residual: list[Conflict], cost: tuple[float, float],
             priorities: dict[str, frozenset[str]] | None) -> Best[T]:
    """LNS from the best plan (made in the order ``priorities``, if known) until the deadline or a stall."""
    lns_stats = LnsStats(first_method=stats.improved_by[-1] if stats.improved_by else stats.first_method)
    improved = improve(domain, options, best, stats=lns_stats, residual=residual, priorities=priorities)
    stats.phases["lns"] = lns_stats.as_dict()
    stats.nodes_expanded += lns_stats.iterations
    stats.stopped = lns_stats.stopped
    new_cost = domain.cost(improved.trajectories)
    if better(new_cost, cost):
        best, residual, cost = improved.trajectories, improved.residual, new_cost
        stats.improved_by.append("lns")
    if lns_stats.optimal:
        stats.optimal, stats.optimality = True, "lower bound"
    return best, residual, cost


#: On a fleet larger than SMALL_FLEET, the share of the time PBS gets for the
#: first plan before prioritized planning takes over (see _prioritized_first).
PBS_SHARE = 0.3


def _prioritized_first(domain: Domain[C, T], options: SearchOptions, stats: AutoStats,
                       failed: SearchResult[T] | None, alone: dict[str, float]) -> SearchResult[T]:
    """Prioritized planning, longest robot alone first: before PBS (``failed``
    None) on a fleet whose domain says any order succeeds, or when PBS found
    no first plan in its share of the time (``failed``, its result). On a
    large fleet of robots that wait at stations and leave at their goals it
    always succeeds (the last robot can wait until all before it are gone),
    where PBS's lazy orders can run into dead end after dead end. Returns its
    plan with its priorities; when it fails, PBS's failure, or PBS's result
    for the rest of the time if PBS has not run out of time yet."""
    order = tuple(sorted(domain.ids, key=lambda rid: (-alone[rid], rid)))
    got = prioritized(domain, dataclasses.replace(options, order=order))
    stats.phases["prior"] = got.stats.as_dict()
    if got.status != "solved":
        if got.failed == "time" or options.past_deadline() or (failed is not None and failed.failed != "time"):
            return got if got.failed == "time" or failed is None else failed
        # this order fails: PBS gets the rest of the time after all
        again = pbs(domain, options)
        stats.phases["pbs"] = again.stats.as_dict()
        stats.nodes_expanded += _nodes(again)
        return again
    stats.first_method = "prior"
    above = {rid: frozenset(order[:k]) for k, rid in enumerate(order)}
    return dataclasses.replace(got, priorities=above)


def auto(domain: Domain[C, T], options: SearchOptions, /) -> SearchResult[T]:
    """PBS (or P-CBS) for a first plan, then LNS (and P-CBS on small fleets)
    until ``options.deadline``. Reads ``deadline``, ``node_limit`` (each tree
    search's), ``progress`` and ``seed``."""
    t0 = time.perf_counter()
    stats = AutoStats()
    big = len(domain.ids) > SMALL_FLEET
    alone: dict[str, float] | None = None  # each robot's cost alone, once computed
    if big and getattr(domain, "any_order", False):
        alone = _alone_costs(domain)
        first = _prioritized_first(domain, options, stats, None, alone)
    else:
        share = options if not big or options.deadline is None else dataclasses.replace(
            options, deadline=time.perf_counter() + PBS_SHARE * options.remaining())
        first = pbs(domain, share)
        stats.phases["pbs"] = first.stats.as_dict()
        stats.nodes_expanded += _nodes(first)
        if big and first.status != "solved" and first.failed in ("time", "nodes", "search") \
                and getattr(first.stats, "hopeless_pair", None) is None and not options.past_deadline():
            alone = _alone_costs(domain)
            first = _prioritized_first(domain, options, stats, first, alone)
    if first.status != "solved" and first.failed == "search" and getattr(first.stats, "hopeless_pair", None) is None:
        # PBS's orders all fail; P-CBS branches otherwise and may still succeed
        # (not for a pair that has no order even alone: P-CBS's constraints are PBS's)
        second = pcbs(domain, options)
        stats.phases["pcbs"] = second.stats.as_dict()
        stats.nodes_expanded += _nodes(second)
        if second.status != "solved":
            reason = f"PBS: {first.reason}; then P-CBS: {second.reason}"
            return SearchResult(second.status, reason=reason, stats=stats, failed=second.failed)
        stats.first_method, stats.optimality, stats.optimal, stats.stopped = "pcbs", "pcbs", True, "pcbs finished"
        stats.time_root_s = first.stats.time_root_s
        stats.time_first_s = stats.time_search_s = time.perf_counter() - t0
        cost = domain.cost(second.trajectories)
        stats.first_makespan, stats.first_sum = cost
        return SearchResult("solved", second.trajectories, stats=stats, residual=second.residual)
    if first.status != "solved":
        return dataclasses.replace(first, stats=stats)
    stats.first_method = stats.first_method or "pbs"
    stats.time_root_s = first.stats.time_root_s
    stats.time_first_s = time.perf_counter() - t0
    best, residual = dict(first.trajectories), list(first.residual)
    cost = domain.cost(best)
    stats.first_makespan, stats.first_sum = cost

    stats.lower_bound_makespan, stats.lower_bound_sum = _alone(domain, alone)
    if _at_bound(cost, stats):
        stats.optimal, stats.optimality, stats.stopped = True, "lower bound", "lower bound"
    else:
        if len(domain.ids) <= SMALL_FLEET:
            best, residual, cost = _exact(domain, options, stats, best, residual, cost)
        if not stats.optimal:
            order = first.priorities if not stats.improved_by else None  # P-CBS's plan has no order
            best, residual, cost = _improve(domain, options, stats, best, residual, cost, order)
    stats.time_search_s = time.perf_counter() - t0 - stats.time_root_s
    return SearchResult("solved", best, stats=stats, residual=residual)


__all__ = ["SMALL_FLEET", "AutoStats", "auto"]
