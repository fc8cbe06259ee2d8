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

Per node the search keeps only what changed there (the one robot re-planned,
its new constraints, its trajectory, the conflicts), linked to its parent:
constraints are persistent lists shared with the ancestors, a robot's full
set is collected when a child needs it, and duplicate nodes are found by an
order-free hash of the constraint set (checked exactly on a hit). A child's
conflicts are its parent's with the re-planned robot's pairs checked afresh
(:func:`~.search.merge_conflicts`), not a re-check of every pair.

A robot meets the same constraints in many nodes (the subtrees of siblings
branch on the same conflicts again; a node re-expanded after a bypass makes
the children it made before), and ``plan_single`` is a function of the
robot and its set of constraints, so the search asks the domain once per
robot and set and keeps the answer (``stats.low_level_reused`` counts the
children served so; on the paper's 20-robot grid at sigma 0.3 five children
in six). A set is matched by the identity of its members, so the domain is
only ever reused for the very objects it was planned against (a domain may
key its own caches by identity, as the whole-run domain does); the chain
that holds them is kept with the answer, so no identity is reused.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass
from typing import Generic, Hashable, TypeVar

from ..errors import Infeasible
from ..tolerances import COST_TOL
from .contract import Conflict, Domain
from .search import (SearchOptions, SearchResult, Ticker, TreeStats, conflict_order, conflicts_of, merge_conflicts,
                     roots_or_failure)

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")

#: Hashes of constraint sets are sums of their members' hashes modulo this.
_MOD = 1 << 64


@dataclass
class CbsStats(TreeStats):
    """P-CBS statistics (residual_conflicts only once solved; pruned_by_incumbent
    only when an incumbent was given; low_level_reused: children whose robot
    had been planned under the same constraint set in another node)."""

    children_duplicate: int = 0
    low_level_reused: int = 0
    conflicts_found: int = 0
    bypasses: int = 0
    pruned_by_incumbent: int | None = None


#: A robot's constraints: chunks added along a branch, newest first, shared with the ancestors.
_Chain = tuple[tuple[C, ...], "_Chain[C] | None"]


class _Node(Generic[C, T]):
    """A constraint-tree node: what changed from ``parent`` (``rid``'s
    constraint chain and trajectory; nothing at the root) and the node's
    conflicts and cost. The solution and the constraint sets are the
    ancestors' with these changes on top."""

    __slots__ = ("parent", "rid", "chain", "traj", "conflicts", "cost", "depth", "key", "size")

    def __init__(self, parent: _Node[C, T] | None, rid: str | None, chain: _Chain[C] | None, traj: T | None,
                 conflicts: tuple[Conflict, ...], cost: tuple[float, float], depth: int, key: int,
                 size: int) -> None:
        self.parent, self.rid, self.chain, self.traj = parent, rid, chain, traj
        self.conflicts, self.cost, self.depth = conflicts, cost, depth
        self.key, self.size = key, size  # hash and number of all constraints

    def chain_of(self, rid: str) -> _Chain[C] | None:
        node: _Node[C, T] | None = self
        while node is not None:
            if node.rid == rid:
                return node.chain
            node = node.parent
        return None

    def solution(self, roots: dict[str, T]) -> dict[str, T]:
        out: dict[str, T] = {}
        node: _Node[C, T] | None = self
        while node is not None:
            if node.rid is not None and node.rid not in out:
                assert node.traj is not None
                out[node.rid] = node.traj
            node = node.parent
        return {rid: out.get(rid, traj) for rid, traj in roots.items()}

    def constraint_sets(self) -> dict[str, frozenset[C]]:
        out: dict[str, frozenset[C]] = {}
        node: _Node[C, T] | None = self
        while node is not None:
            if node.rid is not None and node.rid not in out:
                out[node.rid] = frozenset(unchain(node.chain))
            node = node.parent
        return {rid: cs for rid, cs in out.items() if cs}


def unchain(chain: _Chain[C] | None) -> tuple[C, ...]:
    """A robot's constraints, oldest first."""
    chunks: list[tuple[C, ...]] = []
    while chain is not None:
        chunks.append(chain[0])
        chain = chain[1]
    return tuple(c for chunk in reversed(chunks) for c in chunk)


def _split(domain: Domain[C, T], conflicts: tuple[Conflict, ...], solution: dict[str, T]
           ) -> tuple[Conflict | None, list[tuple[str, tuple[C, ...]]], list[Conflict]]:
    """The first conflict some child can cut, the children's (robot, constraints),
    and the conflicts passed over because no child can cut them."""
    residual: list[Conflict] = []
    for c in conflicts:
        children: list[tuple[str, tuple[C, ...]]] = []
        for rid, other in ((c.a, c.b), (c.b, c.a)):
            new = domain.constraint(rid, other, solution[other])
            if new and domain.cuts(rid, new, solution[rid]):
                children.append((rid, new))
        if children:
            return c, children, residual
        residual.append(c)
    return None, [], residual


def pcbs(domain: Domain[C, T], options: SearchOptions, /, *, bypass: bool = True,
         incumbent: tuple[float, float] | None = None) -> SearchResult[T]:
    """Search the constraint tree of ``domain`` from every robot planned alone.

    Reads ``options.deadline``, ``options.node_limit`` and
    ``options.progress``. Fails in phase ``root`` when a robot cannot reach
    its goal even alone, ``time`` or ``nodes`` at a limit, ``search`` when
    every branch is infeasible.

    incumbent: the cost of a plan already known (:mod:`.auto`'s); nodes no
    better are dropped, and when none is left the search ends in phase
    ``search`` with ``stats.pruned_by_incumbent`` set: within its tree,
    nothing beats the incumbent.
    """
    roots, failed, took = roots_or_failure(domain)
    if roots is None:  # no tree was built: no tree statistics either
        assert failed is not None
        return failed
    t1 = time.perf_counter()
    stats = CbsStats(time_root_s=took)
    result = _Search(domain, roots, options, bypass, stats, incumbent).run()
    stats.time_search_s = time.perf_counter() - t1
    return result


class _Search(Generic[C, T]):
    def __init__(self, domain: Domain[C, T], roots: dict[str, T], options: SearchOptions, bypass: bool,
                 stats: CbsStats, incumbent: tuple[float, float] | None) -> None:
        self.domain, self.roots, self.options, self.bypass, self.stats = domain, roots, options, bypass, stats
        self.incumbent = incumbent
        self.order = conflict_order(domain)
        self.tick = Ticker(options, "pcbs")
        self.tie = itertools.count()
        self.open: list[tuple[float, float, int, int, _Node[C, T]]] = []
        # hash and size of a constraint set -> the first node that had it
        self.seen: dict[tuple[int, int], _Node[C, T]] = {}
        # (robot, hash and size of the identities of its constraints) -> (that
        # set's chain, the robot's trajectory under it or None when infeasible)
        self.planned: dict[tuple[str, int, int], list[tuple[_Chain[C], T | None]]] = {}
        if incumbent is not None:
            stats.pruned_by_incumbent = 0

    def _plan(self, rid: str, constraints: tuple[C, ...], chain: _Chain[C]) -> T | None:
        """``rid`` re-planned under ``constraints`` (distinct; ``chain`` holds
        them), None when infeasible: the domain is asked once per robot and
        set of constraint objects, and the same answer serves every node that
        gives that robot those very objects again (see the module docstring)."""
        own = (rid, sum(id(c) for c in constraints) % _MOD, len(constraints))
        entries = self.planned.setdefault(own, [])
        if entries:
            mine = frozenset(map(id, constraints))
            for other, traj in entries:
                if frozenset(map(id, unchain(other))) == mine:
                    self.stats.low_level_reused += 1
                    return traj
        try:
            got: T | None = self.domain.plan_single(rid, constraints)
        except Infeasible:
            got = None
        entries.append((chain, got))
        return got

    def _dominated(self, cost: tuple[float, float]) -> bool:
        """Whether a node of this cost cannot beat the incumbent (nor can its
        descendants: costs never fall along a branch)."""
        inc = self.incumbent
        if inc is None:
            return False
        return not (cost[0] < inc[0] - COST_TOL or (cost[0] <= inc[0] + COST_TOL and cost[1] < inc[1] - COST_TOL))

    def push(self, n: _Node[C, T]) -> None:
        if self._dominated(n.cost):
            assert self.stats.pruned_by_incumbent is not None
            self.stats.pruned_by_incumbent += 1
            return
        heapq.heappush(self.open, (n.cost[0], n.cost[1], len(n.conflicts), next(self.tie), n))

    def run(self) -> SearchResult[T]:
        domain, stats, options = self.domain, self.stats, self.options
        found = tuple(domain.conflicts(self.roots))
        stats.conflicts_found += len(found)
        root: _Node[C, T] = _Node(None, None, None, None, found, domain.cost(self.roots), 0, 0, 0)
        self.push(root)
        self.seen[(0, 0)] = root
        node_limit = options.node_limit
        while self.open:
            best = self.open[0][0]
            if options.past_deadline():
                return SearchResult(
                    "limit", reason=f"time limit reached after {stats.nodes_expanded} nodes "
                    f"(best open makespan {best:.3f} s)", stats=stats, failed="time",
                )
            if node_limit is not None and stats.nodes_expanded >= node_limit:
                return SearchResult(
                    "limit", reason=f"node limit of {node_limit} reached "
                    f"(best open makespan {best:.3f} s)", stats=stats, failed="nodes",
                )
            *_, parent = heapq.heappop(self.open)
            self.tick("search", stats.nodes_expanded, best, self.incumbent, len(parent.conflicts))
            solution = parent.solution(self.roots)
            conflict, children, residual = _split(domain, parent.conflicts, solution)
            if conflict is None:
                stats.residual_conflicts = len(residual)
                return SearchResult("solved", solution, stats=stats, residual=residual)
            stats.nodes_expanded += 1
            self._expand(parent, solution, children)
        if self.incumbent is not None:
            return SearchResult(
                "infeasible", reason="no node of the constraint tree beats the incumbent plan "
                f"(makespan {self.incumbent[0]:.3f} s, sum {self.incumbent[1]:.3f} s; {stats.nodes_expanded} nodes "
                "expanded)", stats=stats, failed="search",
            )
        return SearchResult(
            "infeasible",
            reason=f"every branch of the constraint tree is infeasible ({stats.nodes_expanded} nodes expanded); "
            "P-CBS branching is not complete, so this is strong evidence, not a proof",
            stats=stats, failed="search",
        )

    def _duplicate(self, parent: _Node[C, T], rid: str, added: tuple[C, ...], key: int, size: int) -> bool:
        """Whether ``parent`` with ``added`` for ``rid`` has the constraints of a node seen before."""
        other = self.seen.get((key, size))
        if other is None:
            return False
        mine = parent.constraint_sets()
        mine[rid] = mine.get(rid, frozenset()) | frozenset(added)
        return mine == other.constraint_sets()

    def _expand(self, parent: _Node[C, T], solution: dict[str, T],
                children: list[tuple[str, tuple[C, ...]]]) -> None:
        domain, stats = self.domain, self.stats
        made: list[_Node[C, T]] = []
        for rid, new in children:
            chain = parent.chain_of(rid)
            have = unchain(chain)
            known = set(have)
            added = tuple(dict.fromkeys(c for c in new if c not in known))  # a set: each constraint once
            key = (parent.key + sum(hash((rid, c)) for c in added)) % _MOD
            size = parent.size + len(added)
            if self._duplicate(parent, rid, added, key, size):
                stats.children_duplicate += 1
                continue
            grown: _Chain[C] = (added, chain)
            traj = self._plan(rid, have + added, grown)
            if traj is None:
                stats.children_infeasible += 1
                self.seen.setdefault((key, size), _Node(parent, rid, grown, None, (), parent.cost,
                                                        parent.depth + 1, key, size))
                continue
            child_solution = dict(solution)
            child_solution[rid] = traj
            mine = conflicts_of(domain, rid, child_solution)
            stats.conflicts_found += len(mine)
            conflicts = merge_conflicts(parent.conflicts, (rid,), mine, self.order)
            cost = domain.cost(child_solution)
            child = _Node(parent, rid, grown, traj, conflicts, cost, parent.depth + 1, key, size)
            self.seen.setdefault((key, size), child)
            if (self.bypass and cost[0] <= parent.cost[0] + COST_TOL
                    and len(conflicts) < len(parent.conflicts)):
                # same makespan, fewer conflicts: keep the parent's constraints
                # with the child's motion, and look at the parent again
                stats.bypasses += 1
                self.push(_Node(parent, rid, chain, traj, conflicts, cost, parent.depth, parent.key, parent.size))
                return
            made.append(child)
        for child in made:
            stats.nodes_generated += 1
            stats.max_depth = max(stats.max_depth, child.depth)
            self.push(child)
