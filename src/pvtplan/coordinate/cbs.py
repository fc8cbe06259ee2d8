"""Probabilistic conflict-based search (the paper's Algorithm 2).

After Sharon, Stern, Felner & Sturtevant, "Conflict-based search for optimal
multi-agent pathfinding", AIJ 2015, with the probabilistic conflicts of the
paper's Section 4: best-first over a constraint tree ordered by the domain's
cost (makespan, sum of arrival times); at a node the earliest conflicting pair
is found and two children are made, each adding to one robot what the other's
current trajectory forbids and re-planning that robot only. The search sees
only a :class:`~.contract.Domain`: it would run unchanged on a grid world.

Three refinements, all recorded in the stats:

- among nodes of equal cost the one with fewer conflicts is expanded first
  (a tie-break only: the order on cost is untouched);
- bypass (Boyarski et al., "ICBS: improved conflict-based search algorithm
  for multi-agent pathfinding", IJCAI 2015): when a child keeps the parent's
  makespan and has fewer conflicts, its trajectory replaces the parent's and
  the parent is expanded again instead of branching. The new trajectory meets
  the parent's constraints (it meets a superset), so no solution of the
  parent's subtree is lost and makespan-optimality is kept; the sum of arrival
  times is then only a tie-break, not optimised exactly (``bypass=False``
  restores the plain best-first on (makespan, sum));
- a child whose new constraint does not cut its robot's current trajectory
  would re-plan to the same motion; it is not generated. A conflict that no
  child can cut (possible only with the ``paper`` cover, which is not a true
  cover) cannot be resolved by this search and is reported as residual.

The constraints of a child are built from the other robot's trajectory at
that node; when that trajectory later changes they can go stale, so P-CBS is
not guaranteed optimal here (the paper claims it is; see docs/reproduction.md),
nor complete: a child whose robot cannot avoid the other's whole trajectory
is dropped even when a smaller constraint would have left a solution.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass
from typing import Generic, Hashable, Mapping, TypeVar

from ..errors import Infeasible
from ..tolerances import COST_TOL
from .contract import Conflict, Domain
from .search import SearchOptions, SearchResult, SearchStats, plan_roots

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")


@dataclass
class CbsStats(SearchStats):
    """P-CBS statistics (residual_conflicts only once solved)."""

    nodes_expanded: int = 0
    nodes_generated: int = 1
    children_infeasible: int = 0
    children_duplicate: int = 0
    conflicts_found: int = 0
    max_depth: int = 0
    bypasses: int = 0
    residual_conflicts: int | None = None


@dataclass
class _Node(Generic[C, T]):
    constraints: dict[str, tuple[C, ...]]
    solution: dict[str, T]
    conflicts: list[Conflict]
    cost: tuple[float, float]
    depth: int = 0


def _split(domain: Domain[C, T], node: _Node[C, T]) -> tuple[Conflict | None, list[tuple[str, tuple[C, ...]]],
                                                         list[Conflict]]:
    """The first conflict some child can cut, the children's (robot, constraints),
    and the conflicts passed over because no child can cut them."""
    residual: list[Conflict] = []
    for c in node.conflicts:
        children: list[tuple[str, tuple[C, ...]]] = []
        for rid, other in ((c.a, c.b), (c.b, c.a)):
            new = domain.constraint(rid, other, node.solution[other])
            if new and domain.cuts(rid, new, node.solution[rid]):
                children.append((rid, new))
        if children:
            return c, children, residual
        residual.append(c)
    return None, [], residual


def _key(constraints: Mapping[str, tuple[C, ...]]) -> frozenset[tuple[str, C]]:
    return frozenset((rid, x) for rid, cs in constraints.items() for x in cs)


def pcbs(domain: Domain[C, T], options: SearchOptions, /, *, bypass: bool = True) -> SearchResult[T]:
    """Search the constraint tree of ``domain`` from every robot planned alone.

    Reads ``options.deadline`` and ``options.node_limit``. Fails in phase
    ``root`` when a robot cannot reach its goal even alone, ``time`` or
    ``nodes`` at a limit, ``search`` when every branch is infeasible.
    """
    t0 = time.perf_counter()
    try:
        roots = plan_roots(domain)
    except Infeasible as exc:
        # no tree was built: no tree statistics either
        return SearchResult("infeasible", reason=exc.reason, stats=SearchStats(time.perf_counter() - t0),
                            failed="root")
    t1 = time.perf_counter()
    stats = CbsStats(time_root_s=t1 - t0)
    result = _search(domain, roots, options, bypass, stats)
    stats.time_search_s = time.perf_counter() - t1
    return result


def _search(domain: Domain[C, T], roots: dict[str, T], options: SearchOptions, bypass: bool,
            stats: CbsStats) -> SearchResult[T]:
    def node(constraints: dict[str, tuple[C, ...]], solution: dict[str, T], depth: int) -> _Node[C, T]:
        found = domain.conflicts(solution)
        stats.conflicts_found += len(found)
        return _Node(constraints, solution, found, domain.cost(solution), depth)

    root = node({rid: () for rid in domain.ids}, dict(roots), 0)
    tie = itertools.count()
    open_list: list[tuple[float, float, int, int, _Node[C, T]]] = []

    def push(n: _Node[C, T]) -> None:
        heapq.heappush(open_list, (n.cost[0], n.cost[1], len(n.conflicts), next(tie), n))

    push(root)
    seen = {_key(root.constraints)}
    node_limit = options.node_limit
    while open_list:
        if options.past_deadline():
            return SearchResult(
                "limit", reason=f"time limit reached after {stats.nodes_expanded} nodes "
                f"(best open makespan {open_list[0][0]:.3f} s)", stats=stats, failed="time",
            )
        if node_limit is not None and stats.nodes_expanded >= node_limit:
            return SearchResult(
                "limit", reason=f"node limit of {node_limit} reached "
                f"(best open makespan {open_list[0][0]:.3f} s)", stats=stats, failed="nodes",
            )
        *_, parent = heapq.heappop(open_list)
        conflict, children, residual = _split(domain, parent)
        if conflict is None:
            stats.residual_conflicts = len(residual)
            return SearchResult("solved", parent.solution, stats=stats, residual=residual)
        stats.nodes_expanded += 1
        made: list[_Node[C, T]] = []
        bypassed = False
        for rid, new in children:
            constraints = dict(parent.constraints)
            constraints[rid] = constraints[rid] + new
            key = _key(constraints)
            if key in seen:
                stats.children_duplicate += 1
                continue
            seen.add(key)
            try:
                traj = domain.plan_single(rid, constraints[rid])
            except Infeasible:
                stats.children_infeasible += 1
                continue
            solution = dict(parent.solution)
            solution[rid] = traj
            child = node(constraints, solution, parent.depth + 1)
            if (bypass and child.cost[0] <= parent.cost[0] + COST_TOL
                    and len(child.conflicts) < len(parent.conflicts)):
                # same makespan, fewer conflicts: keep the parent's constraints
                # with the child's motion, and look at the parent again
                stats.bypasses += 1
                push(_Node(parent.constraints, solution, child.conflicts, child.cost, parent.depth))
                bypassed = True
                break
            made.append(child)
        if bypassed:
            continue
        for child in made:
            stats.nodes_generated += 1
            stats.max_depth = max(stats.max_depth, child.depth)
            push(child)
    return SearchResult(
        "infeasible",
        reason=f"every branch of the constraint tree is infeasible ({stats.nodes_expanded} nodes expanded); "
        "P-CBS branching is not complete, so this is strong evidence, not a proof",
        stats=stats, failed="search",
    )
