"""Anytime repair by large neighbourhood search over a priority plan (MAPF-LNS).

After Li, Chen, Harabor, Stuckey & Koenig, "Anytime multi-agent path finding
via large neighborhood search", IJCAI 2021: start from a valid plan (here
PBS's, :mod:`.pbs`), then again and again take a few robots out (the
neighbourhood), re-plan them one after the other in a random order, each
against everything the robots then in the plan forbid, and keep the result
when it is better. Every plan kept is valid (each re-planned robot avoids the
regions of all the others, and its pairs are checked afresh), so when the
time runs out the best plan so far is returned.

Better means lexicographically smaller (makespan, sum of arrival times).
Neighbourhoods (chosen at random, by weights that grow with the success of
each kind, as in adaptive LNS):

- ``delayed``: a robot drawn with a chance proportional to its delay
  (arrival minus its arrival alone), with the robots whose regions cut its
  motion alone (its blockers), their blockers, and so on;
- ``chain``: a robot drawn likewise, the blocker that delays it most, the
  one that delays that one most, ... (the chain of waits on a lane);
- ``critical``: the chain from the robot that arrives last (the makespan);
- ``random``: robots drawn at random, the delayed ones more often.

The search stops at the deadline, at ``stall`` neighbourhoods in a row
without an improvement, or when the plan's cost reaches the lower bound of
every robot alone (then it is optimal).
"""

from __future__ import annotations

import dataclasses
import logging
import random
import time
from dataclasses import dataclass
from typing import Generic, Hashable, Mapping, Sequence, TypeVar

from ..errors import Infeasible
from ..tolerances import COST_TOL
from .contract import Conflict, Domain
from .pbs import PbsStats, above, pbs, repair
from .search import (ImprovingStats, SearchOptions, SearchResult, Ticker, conflict_order, fresh_conflicts,
                     merge_conflicts, neighbours, plan_roots)

log = logging.getLogger(__name__)

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")

#: The kinds of neighbourhood, in the order of their weights.
KINDS: tuple[str, ...] = ("delayed", "chain", "critical", "random")

#: Robots re-planned per neighbourhood, at most (MAPF-LNS's default).
DEFAULT_SIZE = 8

#: How a neighbourhood is re-planned: prioritized planning in a random order
#: (MAPF-LNS's default), or PBS among its robots (the orders searched).
REPAIRS: tuple[str, ...] = ("pp", "pbs")

#: PBS nodes a repair may expand, per robot of the neighbourhood.
REPAIR_NODES = 4

#: Weight given to the latest outcome of a kind (adaptive LNS's reaction factor).
_REACTION = 0.1


def better(a: tuple[float, float], b: tuple[float, float], tol: float = COST_TOL) -> bool:
    """Whether cost ``a`` is lexicographically smaller than ``b`` (by more than ``tol``)."""
    if a[0] < b[0] - tol:
        return True
    return a[0] <= b[0] + tol and a[1] < b[1] - tol


@dataclass
class LnsStats(ImprovingStats):
    """LNS statistics. ``first_*``: the plan the repair started from;
    ``stopped``: time limit | stall | lower bound | no neighbourhood;
    ``optimal``: True when the cost reached the lower bound of every robot alone."""

    iterations: int = 0
    improvements: int = 0
    replans: int = 0
    failed_repairs: int = 0
    optimal: bool | None = None


def stall_default(n: int) -> int:
    """Neighbourhoods in a row without an improvement after which LNS stops by itself."""
    return max(50, 2 * n)


def lns(domain: Domain[C, T], options: SearchOptions, /) -> SearchResult[T]:
    """PBS's plan of ``domain``, then LNS until the deadline or a stall.

    Reads ``options.deadline``, ``options.node_limit`` (for PBS),
    ``options.progress`` and ``options.seed``. Unsolved only when PBS finds
    no plan (its status, reason and phase are returned).
    """
    t0 = time.perf_counter()
    first = pbs(domain, options)
    if first.status != "solved":
        return first
    stats = LnsStats(first_method="pbs", time_first_s=time.perf_counter() - t0)
    return improve(domain, options, first.trajectories, stats=stats, residual=first.residual,
                   priorities=first.priorities)


def improve(domain: Domain[C, T], options: SearchOptions, initial: Mapping[str, T], *,
            stats: LnsStats | None = None, residual: Sequence[Conflict] = (), size: int = DEFAULT_SIZE,
            stall: int | None = None, free: Mapping[str, T] | None = None,
            priorities: Mapping[str, frozenset[str]] | None = None) -> SearchResult[T]:
    """LNS from the valid plan ``initial`` (every robot of ``domain``); always ``solved``.

    size: robots per neighbourhood, at most; stall: neighbourhoods in a row
    without an improvement before stopping (default :func:`stall_default`);
    free: every robot planned alone (default: planned here).
    priorities: the order the plan was made in (robot -> robots above it,
        transitively, as PBS returns it); PBS repairs keep it (None: none).
    """
    stats = stats if stats is not None else LnsStats(first_method="given")
    t0 = time.perf_counter()
    if free is None:
        try:
            free = plan_roots(domain)
        except Infeasible as exc:  # the initial plan moves every robot: this cannot happen for a valid domain
            raise AssertionError(f"a robot of a valid plan cannot be planned alone: {exc.reason}") from exc
    repair = _Repair(domain, options, dict(initial), free, stats, list(residual), size,
                     stall if stall is not None else stall_default(len(domain.ids)), priorities)
    result = repair.run()
    stats.time_search_s = time.perf_counter() - t0
    return result


class _Repair(Generic[C, T]):
    def __init__(self, domain: Domain[C, T], options: SearchOptions, solution: dict[str, T], free: Mapping[str, T],
                 stats: LnsStats, residual: list[Conflict], size: int, stall: int,
                 priorities: Mapping[str, frozenset[str]] | None) -> None:
        self.domain, self.options, self.stats = domain, options, stats
        self.higher = {rid: frozenset(priorities.get(rid, frozenset()) if priorities else frozenset())
                       for rid in domain.ids}
        self.solution = solution
        self.free = free
        self.residual = residual
        most = max(1, min(size, len(domain.ids)))
        # small neighbourhoods move one robot past its blockers; larger ones reorder more
        self.arms = [(kind, k, how) for kind in KINDS for k in sorted({min(most, k) for k in (2, 4, most)})
                     for how in REPAIRS]
        self.stall = stall
        self.near = neighbours(domain)
        self.key = conflict_order(domain)
        self.rng = random.Random(options.seed)
        self.weights = [1.0] * len(self.arms)
        self.alone = {rid: domain.cost({rid: free[rid]})[1] for rid in domain.ids}
        self.bound = (max(self.alone.values()), sum(self.alone.values()))
        self.tick = Ticker(options, "lns")

    # -- the loop --------------------------------------------------------------
    def run(self) -> SearchResult[T]:
        domain, stats = self.domain, self.stats
        cost = domain.cost(self.solution)
        stats.first_makespan, stats.first_sum = cost
        stats.lower_bound_makespan, stats.lower_bound_sum = self.bound
        since = 0
        while True:
            if not better(self.bound, cost, 1e-9 * max(1.0, abs(cost[1]))):
                stats.stopped, stats.optimal = "lower bound", True
                break
            if self.options.past_deadline():
                stats.stopped = "time limit"
                break
            if since >= self.stall:
                stats.stopped = "stall"
                break
            self.tick("improving", stats.iterations, self.bound[0], cost, 0, solution=lambda: dict(self.solution))
            arm = self.rng.choices(range(len(self.arms)), weights=self.weights)[0]
            kind, size, how = self.arms[arm]
            group = self._neighbourhood(kind, size)
            if not group:
                stats.stopped = "no neighbourhood"
                break
            stats.iterations += 1
            new = self._try(group, cost) if how == "pp" else self._try_pbs(group, cost)
            reward = 0.0
            if new is not None:
                reward = 1.0
                stats.improvements += 1
                log.debug("lns: %s neighbourhood of %d improves %s -> %s", kind, len(group), cost, new)
                cost = new
                since = 0
            else:
                since += 1
            self.weights[arm] = (1 - _REACTION) * self.weights[arm] + _REACTION * max(reward, 0.05)
        if stats.optimal is None:
            stats.optimal = False
        self.tick("improving", stats.iterations, self.bound[0], cost, 0, solution=lambda: dict(self.solution),
                  force=True)
        return SearchResult("solved", self.solution, stats=stats, residual=self.residual)

    # -- neighbourhoods ------------------------------------------------------
    def _delay(self, rid: str) -> float:
        return self.domain.cost({rid: self.solution[rid]})[1] - self.alone[rid]

    def blockers(self, rid: str) -> list[str]:
        """The robots whose regions cut ``rid``'s motion alone: those it waits for."""
        domain, mine = self.domain, self.free[rid]
        out = []
        for o in sorted(self.near[rid]):
            cons = domain.constraint(rid, o, self.solution[o])
            if cons and domain.cuts(rid, cons, mine):
                out.append(o)
        return out

    def _grow(self, seed: str, size: int) -> list[str]:
        """``seed``, its blockers, theirs, ... (breadth first, shuffled), up to ``size``."""
        group, queue = [seed], [seed]
        while queue and len(group) < size:
            rid = queue.pop(0)
            found = [o for o in self.blockers(rid) if o not in group]
            self.rng.shuffle(found)
            for o in found[: size - len(group)]:
                group.append(o)
                queue.append(o)
        if len(group) < size:
            # fill with robots it can meet: they may have to move for the blockers
            pool = sorted({o for g in group for o in self.near[g]} - set(group))
            self.rng.shuffle(pool)
            group.extend(pool[: size - len(group)])
        return group

    def _chain(self, seed: str, size: int) -> list[str]:
        """``seed``, the blocker that delays it most (planned against that one
        alone), the blocker that delays that one most, ...: the chain of
        waits behind a late robot (on a lane, each follower waits for the one
        ahead); then filled as :meth:`_grow` does."""
        group, current = [seed], seed
        domain = self.domain
        while len(group) < size:
            worst, worst_arrival = None, -1.0
            for o in self.blockers(current):
                if o in group:
                    continue
                try:
                    arrival = domain.cost({current: domain.plan_single(
                        current, domain.constraint(current, o, self.solution[o]))})[1]
                except Infeasible:
                    arrival = float("inf")
                if arrival > worst_arrival:
                    worst, worst_arrival = o, arrival
            if worst is None:
                break
            group.append(worst)
            current = worst
        if len(group) < size:
            for rid in self._grow(group[-1], size - len(group) + 1)[1:]:
                if rid not in group:
                    group.append(rid)
        return group

    def _neighbourhood(self, kind: str, size: int) -> list[str]:
        delays = {rid: self._delay(rid) for rid in self.domain.ids}
        late = [rid for rid, d in delays.items() if d > COST_TOL]
        if not late:
            return []
        if kind == "critical":
            worst = max(self.domain.ids, key=lambda r: (self.domain.cost({r: self.solution[r]})[1], r))
            return self._chain(worst, size)
        if kind == "chain":
            return self._chain(self.rng.choices(late, weights=[delays[r] for r in late])[0], size)
        if kind == "delayed":
            seed = self.rng.choices(late, weights=[delays[r] for r in late])[0]
            return self._grow(seed, size)
        pool = list(self.domain.ids)
        weights = [1.0 + delays[r] for r in pool]
        group: list[str] = []
        while len(group) < min(size, len(pool)):
            pick = self.rng.choices(pool, weights=weights)[0]
            k = pool.index(pick)
            pool.pop(k)
            weights.pop(k)
            group.append(pick)
        return group

    # -- repair ----------------------------------------------------------------
    def _try_pbs(self, group: list[str], cost: tuple[float, float]) -> tuple[float, float] | None:
        """Re-plan ``group`` by PBS among its robots (the others fixed above
        them); keep the result and return its cost when better and no worse in
        conflicts, else None."""
        domain, stats = self.domain, self.stats
        before = len(fresh_conflicts(domain, group, self.solution))
        limited = dataclasses.replace(self.options, node_limit=REPAIR_NODES * len(group))
        got = repair(domain, limited, self.solution, group, self.higher)
        stats.replans += got.stats.replans if isinstance(got.stats, PbsStats) else 0
        if got.status != "solved":
            stats.failed_repairs += 1
            return None
        new = domain.cost(got.trajectories)
        if not better(new, cost):
            return None
        after = fresh_conflicts(domain, group, got.trajectories)
        if len(after) > before:
            return None
        self.solution = got.trajectories
        if got.priorities is not None:
            self.higher = dict(got.priorities)
        self.residual = list(merge_conflicts(self.residual, group, after, self.key))
        return new

    def _try(self, group: list[str], cost: tuple[float, float]) -> tuple[float, float] | None:
        """Re-plan ``group`` in a random order; keep it and return the new cost
        when better and no worse in conflicts, else restore and return None."""
        domain, stats = self.domain, self.stats
        saved = {rid: self.solution[rid] for rid in group}
        before = len(fresh_conflicts(domain, group, self.solution))
        order = list(group)
        self.rng.shuffle(order)
        if self.rng.random() < 0.5:
            order.remove(group[0])
            order.insert(0, group[0])  # the neighbourhood's seed first: it gets its best motion
        # the group's old motions stay in the mapping (its order, hence the cost's
        # round-off, is kept) but are not looked at until re-planned
        pending = set(group)
        ok = True
        for rid in order:
            if self.options.past_deadline():
                ok = False
                break
            pending.discard(rid)
            others = set(self.solution) - pending - {rid}
            try:
                self.solution[rid] = domain.plan_single(rid, above(domain, rid, others, self.solution, self.near))
            except Infeasible:
                ok = False
                stats.failed_repairs += 1
                break
            stats.replans += 1
        new = domain.cost(self.solution) if ok else None
        if ok and new is not None and better(new, cost):
            after = fresh_conflicts(domain, group, self.solution)
            if len(after) <= before:
                self.residual = list(merge_conflicts(self.residual, group, after, self.key))
                # each re-planned robot now lies below every robot outside the group and the ones re-planned before it
                members = set(group)
                self.higher = {rid: h - members for rid, h in self.higher.items()}
                outside = frozenset(rid for rid in self.domain.ids if rid not in members)
                for k, rid in enumerate(order):
                    self.higher[rid] = outside | frozenset(order[:k])
                return new
        for rid, traj in saved.items():
            self.solution[rid] = traj
        return None


__all__ = ["DEFAULT_SIZE", "KINDS", "LnsStats", "better", "improve", "lns", "stall_default"]
