"""Probabilistic conflict-based search (the paper's Algorithm 2).

After Sharon, Stern, Felner & Sturtevant, "Conflict-based search for optimal
multi-agent pathfinding", AIJ 2015, with the probabilistic conflicts of the
paper's Section 4: best-first over a constraint tree ordered by (makespan, sum
of arrival times); at a node the earliest conflicting pair is found and two
children are made, each adding to one robot the region induced by the other's
current trajectory and re-planning that robot only.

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
not guaranteed optimal here (the paper claims it is; see docs/reproduction.md).
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field
from typing import Mapping

from ..errors import Infeasible
from ..model import Box, Trajectory
from .domain import Conflict, Domain, enters


@dataclass
class _Node:
    constraints: dict[str, tuple[Box, ...]]
    solution: dict[str, Trajectory]
    conflicts: list[Conflict]
    depth: int = 0

    @property
    def cost(self) -> tuple[float, float]:
        arrivals = [tr.arrival_time for tr in self.solution.values()]
        return (max(arrivals), sum(arrivals))


@dataclass
class CbsResult:
    status: str
    trajectories: dict[str, Trajectory]
    reason: str = ""
    residual: list[Conflict] = field(default_factory=list)
    stats: dict[str, object] = field(default_factory=dict)


def _split(domain: Domain, node: _Node) -> tuple[Conflict | None, list[tuple[str, tuple[Box, ...]]], list[Conflict]]:
    """The first conflict some child can cut, the children's (robot, boxes), and
    the conflicts passed over because no child can cut them."""
    residual: list[Conflict] = []
    for c in node.conflicts:
        children: list[tuple[str, tuple[Box, ...]]] = []
        for rid, other in ((c.a, c.b), (c.b, c.a)):
            boxes = domain.constraint(rid, other, node.solution[other])
            if boxes and enters(node.solution[rid], boxes):
                children.append((rid, boxes))
        if children:
            return c, children, residual
        residual.append(c)
    return None, [], residual


def _key(constraints: Mapping[str, tuple[Box, ...]]) -> frozenset[tuple[str, Box]]:
    return frozenset((rid, b) for rid, boxes in constraints.items() for b in boxes)


def pcbs(
    domain: Domain,
    root_solution: dict[str, Trajectory],
    deadline: float | None = None,
    node_limit: int | None = None,
    bypass: bool = True,
) -> CbsResult:
    """Search from ``root_solution`` (every robot planned under no constraint)."""
    stats: dict[str, int] = {
        "nodes_expanded": 0,
        "nodes_generated": 1,
        "children_infeasible": 0,
        "children_duplicate": 0,
        "conflicts_found": 0,
        "max_depth": 0,
        "bypasses": 0,
    }
    root = _Node({rid: () for rid in domain.ids}, dict(root_solution), domain.conflicts(root_solution))
    stats["conflicts_found"] += len(root.conflicts)
    tie = itertools.count()
    open_list: list[tuple[float, float, int, int, _Node]] = []

    def push(node: _Node) -> None:
        mk, soa = node.cost
        heapq.heappush(open_list, (mk, soa, len(node.conflicts), next(tie), node))

    push(root)
    seen = {_key(root.constraints)}
    best_bound = root.cost[0]
    while open_list:
        if deadline is not None and time.perf_counter() > deadline:
            return CbsResult(
                "limit", {}, f"time limit reached after {stats['nodes_expanded']} nodes "
                f"(best open makespan {open_list[0][0]:.3f} s)", stats=dict(stats),
            )
        if node_limit is not None and stats["nodes_expanded"] >= node_limit:
            return CbsResult(
                "limit", {}, f"node limit of {node_limit} reached "
                f"(best open makespan {open_list[0][0]:.3f} s)", stats=dict(stats),
            )
        *_, node = heapq.heappop(open_list)
        best_bound = max(best_bound, node.cost[0])
        conflict, children, residual = _split(domain, node)
        if conflict is None:
            stats["residual_conflicts"] = len(residual)
            return CbsResult("solved", node.solution, "", residual, dict(stats))
        stats["nodes_expanded"] += 1
        made: list[_Node] = []
        bypassed = False
        for rid, boxes in children:
            constraints = dict(node.constraints)
            constraints[rid] = constraints[rid] + boxes
            key = _key(constraints)
            if key in seen:
                stats["children_duplicate"] += 1
                continue
            seen.add(key)
            try:
                traj = domain.plan_single(rid, constraints[rid])
            except Infeasible:
                stats["children_infeasible"] += 1
                continue
            solution = dict(node.solution)
            solution[rid] = traj
            child = _Node(constraints, solution, domain.conflicts(solution), node.depth + 1)
            stats["conflicts_found"] += len(child.conflicts)
            if (bypass and child.cost[0] <= node.cost[0] + 1e-9
                    and len(child.conflicts) < len(node.conflicts)):
                # same makespan, fewer conflicts: keep the parent's constraints
                # with the child's motion, and look at the parent again
                stats["bypasses"] += 1
                push(_Node(node.constraints, solution, child.conflicts, node.depth))
                bypassed = True
                break
            made.append(child)
        if bypassed:
            continue
        for child in made:
            stats["nodes_generated"] += 1
            stats["max_depth"] = max(stats["max_depth"], child.depth)
            push(child)
    return CbsResult(
        "infeasible", {},
        f"every branch of the constraint tree is infeasible ({stats['nodes_expanded']} nodes expanded); "
        "P-CBS branching is not complete, so this is strong evidence, not a proof",
        stats=dict(stats),
    )
