"""Priority-based search (PBS).

After Ma, Harabor, Stuckey, Li & Koenig, "Searching with consistent
prioritization for multi-agent path finding", AAAI 2019. Where P-CBS branches
on constraints ("robot a must avoid this region of b"), PBS branches on
priorities: at a node, for the earliest conflict between two robots that are
not yet ordered, one child says "a before b", the other "b before a". A
robot is planned against everything the robots above it (transitively)
forbid; when a robot is re-planned, the robots below it that now conflict
with a robot above them are re-planned too, in topological order. Priorities
are added lazily, only for pairs that actually conflict, which is why PBS is
the standard for hundreds of agents.

The search is depth first, the cheaper child (domain cost, then fewer
conflicts) first, and ends at the first node without a conflict between
unordered robots. It is neither complete nor optimal: a node whose child
cannot re-plan a robot is a dead end even when another priority order
further up would have worked; ``infeasible`` after the search means "no
order PBS tried works". Like P-CBS, a conflict that no ordering can cut
(possible only with the ``paper`` cover, not a true cover) is left as
residual.

Per node the search keeps the transitive priorities (robot -> every robot
above it, frozensets shared with the parent where unchanged), the solution
and its conflicts; a child re-checks only the pairs of the robots it
re-planned (:func:`~.search.merge_conflicts`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Generic, Hashable, Mapping, Sequence, TypeVar

from ..errors import Infeasible
from .contract import Conflict, Domain
from .search import (SearchOptions, SearchResult, Ticker, TreeStats, conflict_order, conflicts_of, describe,
                     fresh_conflicts, merge_conflicts, neighbours, roots_or_failure)

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")


@dataclass
class PbsStats(TreeStats):
    """PBS statistics (priority_pairs and residual_conflicts only once solved;
    hopeless_pair when the search ended on a pair that has no order even alone)."""

    dead_ends: int = 0
    replans: int = 0
    priority_pairs: int | None = None
    hopeless_pair: list[str] | None = None
    restarts: int = 0


@dataclass
class _Node(Generic[T]):
    higher: dict[str, frozenset[str]]  # robot -> every robot above it
    solution: dict[str, T]
    conflicts: tuple[Conflict, ...]
    cost: tuple[float, float]
    depth: int


#: Dead ends after which the search starts again from the root (then 1.5
#: times as many each time), and the most restarts before plain depth first.
RESTART_AFTER = 8

#: Fleets up to this size make both children of a node in full (better plans on
#: the paper's grid); larger ones finish the second only on backtracking (about
#: half the re-planning on a 50-robot warehouse).
EAGER_UP_TO = 24
MAX_RESTARTS = 12


@dataclass
class _Start(Generic[T]):
    """A child begun: ``hi`` above ``lo``, ``lo`` re-planned (the robots below it not yet)."""

    hi: str
    lo: str
    higher: dict[str, frozenset[str]]
    below: list[str]
    traj: T


@dataclass
class _Later(Generic[T]):
    """A child of ``node`` begun (its re-planned robot) and finished only on backtracking."""

    node: _Node[T]
    start: _Start[T]


class _OutOfTime(Exception):
    """The deadline passed while a child was being built."""


def above(domain: Domain[C, T], rid: str, higher: frozenset[str] | set[str], solution: Mapping[str, T],
          near: Mapping[str, frozenset[str]]) -> list[C]:
    """What the robots of ``higher`` (those of them ``rid`` can meet) forbid to ``rid``."""
    out: list[C] = []
    for h in sorted(higher & near[rid]):  # sorted: the same constraints in the same order, run to run
        out.extend(domain.constraint(rid, h, solution[h]))
    return out


def pbs(domain: Domain[C, T], options: SearchOptions, /) -> SearchResult[T]:
    """Priority-based search over ``domain`` from every robot planned alone.

    Reads ``options.deadline``, ``options.node_limit`` and
    ``options.progress``. Fails in phase ``root`` when a robot cannot reach
    its goal even alone, ``time`` or ``nodes`` at a limit, ``search`` when
    every priority order PBS tried leaves some robot without a motion.
    """
    roots, failed, took = roots_or_failure(domain)
    if roots is None:
        assert failed is not None
        return failed
    t1 = time.perf_counter()
    stats = PbsStats(time_root_s=took)
    search = _Search(domain, options, stats)
    root = _Node({rid: frozenset() for rid in domain.ids}, dict(roots), tuple(domain.conflicts(roots)),
                 domain.cost(roots), 0)
    result = search.run(root)
    stats.time_search_s = time.perf_counter() - t1
    return result


def repair(domain: Domain[C, T], options: SearchOptions, solution: Mapping[str, T], group: Sequence[str],
           priorities: Mapping[str, frozenset[str]] | None = None) -> SearchResult[T]:
    """PBS from the valid plan ``solution`` with the robots of ``group``
    taken out of its order (LNS's repair step).

    ``priorities`` is the plan's order (robot -> robots above it; None: no
    order). The group's robots keep the robots above them that are not in
    the group, and stop being above anyone: each is re-planned against those
    above it, and then PBS resolves what conflicts remain (between group
    robots, and with the robots that were below them, which may be re-planned
    in turn). Re-planning a group robot against every other robot instead
    would make it avoid the regions of robots that yield to it, which the
    covers (conservative) can close off entirely. ``solved`` with the whole
    plan and its new order, or why not.
    """
    stats = PbsStats()
    search = _Search(domain, dataclasses.replace(options, progress=None), stats)  # the caller reports
    members = set(group)
    old = priorities if priorities is not None else {}
    higher = {rid: frozenset(old.get(rid, frozenset()) - members) for rid in domain.ids}
    plan = dict(solution)
    for rid in sorted(members, key=lambda r: (len(higher[r]), search.place[r])):  # the domain's order on ties
        try:
            plan[rid] = domain.plan_single(rid, above(domain, rid, higher[rid], plan, search.near))
        except Infeasible as exc:
            return SearchResult("infeasible", reason=exc.reason, stats=stats, failed="root")
        stats.replans += 1
    # the others' pairs were valid and stay so: only the group's are checked
    conflicts = merge_conflicts((), (), fresh_conflicts(domain, group, plan), search.key)
    return search.run(_Node(higher, plan, conflicts, domain.cost(plan), 0))


class _Search(Generic[C, T]):
    def __init__(self, domain: Domain[C, T], options: SearchOptions, stats: PbsStats) -> None:
        self.domain, self.options, self.stats = domain, options, stats
        self.near = neighbours(domain)
        self.key = conflict_order(domain)
        self.place = {rid: k for k, rid in enumerate(domain.ids)}
        self.tick = Ticker(options, "pbs")
        # pair -> why each order fails with the two alone (None: one order works)
        self.tested: dict[tuple[str, str], list[str] | None] = {}
        self.activity: dict[tuple[str, str], float] = {}
        self.increment = 1.0
        # Ma et al. make both children; beyond a small fleet the robots below
        # are re-planned only for the child expanded first
        self.eager = len(domain.ids) <= EAGER_UP_TO

    def run(self, root: _Node[T]) -> SearchResult[T]:
        stats, options = self.stats, self.options
        bound = root.cost[0]  # every robot alone: no plan is shorter
        stack: list[_Node[T] | _Later[T]] = [root]
        since, patience = 0, RESTART_AFTER
        while stack:
            if options.past_deadline():
                return self._limit("time", f"time limit reached after {stats.nodes_expanded} PBS nodes")
            if options.node_limit is not None and stats.nodes_expanded >= options.node_limit:
                return self._limit("nodes", f"node limit of {options.node_limit} reached")
            item = stack.pop()
            if isinstance(item, _Later):
                try:
                    later = self._finish(item.node, item.start)
                except _OutOfTime:
                    return self._limit("time", f"time limit reached after {stats.nodes_expanded} PBS nodes")
                if later is None:
                    stats.children_infeasible += 1
                    continue
                self._count(later)
                item = later
            node = item
            self.tick("search", stats.nodes_expanded, bound, None, len(node.conflicts))
            picked, residual = self._pick(node)
            if picked is None:
                stats.residual_conflicts = len(residual)
                stats.priority_pairs = sum(len(h) for h in node.higher.values())
                return SearchResult("solved", node.solution, stats=stats, residual=list(residual),
                                    priorities=node.higher)
            conflict, ways = picked
            stats.nodes_expanded += 1
            try:
                child, rest = self._children(node, ways)
            except _OutOfTime:
                return self._limit("time", f"time limit reached after {stats.nodes_expanded} PBS nodes")
            if child is None:
                stats.dead_ends += 1
                self._bump(conflict)
                why = self._hopeless(conflict)
                if why is not None:
                    a, b = conflict.a, conflict.b
                    stats.hopeless_pair = [a, b]
                    return SearchResult(
                        "infeasible",
                        reason=f"robots {a!r} and {b!r} cannot be served together by any priority between them: "
                        f"planned alone, the two of them, each order leaves the second without a motion past the "
                        f"first at {describe(conflict)} ({'; '.join(why)}); PBS, prior and pcbs all plan robots "
                        "around the other's whole motion, so this is strong evidence, not a proof",
                        stats=stats, failed="search",
                    )
                since += 1
                if since >= patience and stats.restarts < MAX_RESTARTS:
                    # start again from the root, branching first on the pairs that failed
                    stats.restarts += 1
                    since, patience, stack = 0, int(patience * 1.5) + 1, [root]
                continue
            # depth first, the cheaper child on top of the stack
            for made in reversed(rest):
                if isinstance(made, _Node):
                    self._count(made)
                stack.append(made)
            self._count(child)
            stack.append(child)
        return SearchResult(
            "infeasible",
            reason=f"no priority order PBS tried lets every robot reach its goal ({stats.nodes_expanded} nodes "
            "expanded); PBS is not complete, so another method (pcbs) may still succeed",
            stats=stats, failed="search",
        )

    def _bump(self, c: Conflict) -> None:
        """A dead end on ``c``'s pair: branch on it earlier from now on (the
        increment grows, so recent failures weigh more, as in SAT solvers' VSIDS)."""
        pair = (c.a, c.b) if c.a < c.b else (c.b, c.a)
        self.activity[pair] = self.activity.get(pair, 0.0) + self.increment
        self.increment *= 1.05

    def _hopeless(self, c: Conflict) -> list[str] | None:
        """Why the pair of ``c``, alone, has no order: for each order, the
        single-robot planner's reason why the second robot cannot avoid the
        first planned alone; None when one order works (tested once per pair)."""
        pair = (c.a, c.b)
        if pair not in self.tested:
            domain = self.domain
            reasons: list[str] | None = []
            for hi, lo in (pair, pair[::-1]):
                try:
                    domain.plan_single(lo, domain.constraint(lo, hi, domain.plan_single(hi, ())))
                except Infeasible as exc:
                    assert reasons is not None
                    reasons.append(f"{lo!r} after {hi!r}: {exc.reason}")
                    continue
                reasons = None
                break
            self.tested[pair] = reasons
        return self.tested[pair]

    def _limit(self, phase: str, reason: str) -> SearchResult[T]:
        return SearchResult("limit", reason=reason, stats=self.stats, failed="time" if phase == "time" else "nodes")

    def _pick(self, node: _Node[T]) -> tuple[tuple[Conflict, list[tuple[str, str]]] | None, list[Conflict]]:
        """The conflict to branch on: between unordered robots, cuttable by some
        ordering, of the pair with the most dead ends behind it, the earliest
        of those; with the orderings (higher, lower) that can cut it. And, when
        there is none, the conflicts passed over (ordered pairs, or uncuttable)."""
        domain = self.domain
        residual: list[Conflict] = []
        best: tuple[Conflict, list[tuple[str, str]]] | None = None
        best_activity = -1.0
        for c in node.conflicts:
            if c.a in node.higher[c.b] or c.b in node.higher[c.a]:
                residual.append(c)  # ordered, and the lower one avoids the higher: the cover missed it
                continue
            activity = self.activity.get((c.a, c.b) if c.a < c.b else (c.b, c.a), 0.0)
            if best is not None and activity <= best_activity:
                continue
            ways = []
            for hi, lo in ((c.a, c.b), (c.b, c.a)):
                new = domain.constraint(lo, hi, node.solution[hi])
                if new and domain.cuts(lo, new, node.solution[lo]):
                    ways.append((hi, lo))
            if ways:
                best, best_activity = (c, ways), activity
            else:
                residual.append(c)
        return best, residual

    def _count(self, child: _Node[T]) -> None:
        self.stats.nodes_generated += 1
        self.stats.max_depth = max(self.stats.max_depth, child.depth)

    def _children(self, node: _Node[T], ways: list[tuple[str, str]]
                  ) -> tuple[_Node[T] | None, list[_Node[T] | _Later[T]]]:
        """The children of ``node`` for ``ways``, the cheaper first (Ma et al.:
        both are made, so that the cheaper is expanded first; ordering on the
        re-planned robot alone, before the robots below it, gave plans 10-20%
        longer on the grid)."""
        if not self.eager:
            return self._lazy_children(node, ways)
        made: list[_Node[T]] = []
        for hi, lo in ways:
            start = self._start(node, hi, lo)
            child = None if start is None else self._finish(node, start)
            if child is None:
                self.stats.children_infeasible += 1
            else:
                made.append(child)
        if not made:
            return None, []
        made.sort(key=lambda n: (n.cost, len(n.conflicts)))
        rest: list[_Node[T] | _Later[T]] = list(made[1:])
        return made[0], rest

    def _lazy_children(self, node: _Node[T], ways: list[tuple[str, str]]
                       ) -> tuple[_Node[T] | None, list[_Node[T] | _Later[T]]]:
        """On a large fleet: both re-planned robots first, then the robots
        below only for the child whose re-planned robot costs less; the other
        child is finished only if the search comes back to it."""
        starts: list[tuple[tuple[float, float], _Start[T]]] = []
        for hi, lo in ways:
            start = self._start(node, hi, lo)
            if start is None:
                self.stats.children_infeasible += 1
                continue
            changed = dict(node.solution)
            changed[lo] = start.traj
            starts.append((self.domain.cost(changed), start))
        starts.sort(key=lambda cs: cs[0])
        while starts:
            child = self._finish(node, starts.pop(0)[1])
            if child is not None:
                return child, [_Later(node, start) for _, start in starts]
            self.stats.children_infeasible += 1
        return None, []

    def _start(self, node: _Node[T], hi: str, lo: str) -> _Start[T] | None:
        """``hi`` above ``lo`` in ``node``, ``lo`` re-planned; None when it cannot be."""
        domain = self.domain
        higher = dict(node.higher)
        gained = higher[hi] | {hi}
        below = [x for x in domain.ids if x == lo or lo in higher[x]]
        for x in below:
            higher[x] = higher[x] | gained
        if self.options.past_deadline():
            raise _OutOfTime
        try:
            traj = domain.plan_single(lo, above(domain, lo, higher[lo], node.solution, self.near))
        except Infeasible:
            return None
        self.stats.replans += 1
        return _Start(hi, lo, higher, below, traj)

    def _finish(self, node: _Node[T], start: _Start[T]) -> _Node[T] | None:
        """The child begun by ``start``: every robot below its re-planned one
        that then conflicts with one above it re-planned too, in topological
        order; None when one cannot be."""
        domain, higher, lo = self.domain, start.higher, start.lo
        solution = dict(node.solution)
        solution[lo] = start.traj
        conflicts = merge_conflicts(node.conflicts, (lo,), conflicts_of(domain, lo, solution), self.key)
        for x in sorted(start.below, key=lambda r: (len(higher[r]), self.place[r])):  # topological: above first
            if x == lo or not any((c.a == x and c.b in higher[x]) or (c.b == x and c.a in higher[x])
                                  for c in conflicts):
                continue
            if self.options.past_deadline():
                raise _OutOfTime
            try:
                traj = domain.plan_single(x, above(domain, x, higher[x], solution, self.near))
            except Infeasible:
                return None
            self.stats.replans += 1
            solution[x] = traj
            conflicts = merge_conflicts(conflicts, (x,), conflicts_of(domain, x, solution), self.key)
        return _Node(higher, solution, conflicts, domain.cost(solution), node.depth + 1)


__all__ = ["PbsStats", "above", "pbs", "repair"]
