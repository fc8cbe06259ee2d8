"""What every coordinator receives and returns.

A coordinator is a callable ``(domain, options) -> SearchResult``
(:class:`Coordinator`); :mod:`.registry` names them. It never raises for an
unsolvable problem: the result's ``status`` says what happened and ``failed``
in which phase.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Generic, Iterable, Literal, Mapping, Protocol, Sequence, TypeVar

from ..errors import Infeasible
from ..model import ConflictZone, Status
from .contract import Conflict, Domain

T = TypeVar("T")

#: Where an unsolved search stopped: planning a robot alone (``root``),
#: exhausting the search (``search``), or at the time or node limit.
Phase = Literal["root", "search", "time", "nodes"]


@dataclass(frozen=True)
class SearchOptions:
    """What ``plan()`` passes every coordinator; each reads what it uses.

    deadline: a ``time.perf_counter()`` value after which the search stops
        with status ``limit`` (None: no limit).
    node_limit: most search nodes a tree search expands (None: no limit).
    order: priority order for prioritized planning (None: the domain's ids).
    progress: called now and then with a :class:`Progress` (at most every
        :data:`PROGRESS_EVERY_S`; None: nobody is watching).
    seed: seed of the methods that draw at random (LNS's neighbourhoods).
    """

    deadline: float | None = None
    node_limit: int | None = None
    order: tuple[str, ...] | None = None
    progress: Callable[[Progress], None] | None = None
    seed: int = 0

    def past_deadline(self) -> bool:
        return self.deadline is not None and time.perf_counter() > self.deadline

    def remaining(self) -> float:
        """Seconds left before the deadline (inf without one; may be negative)."""
        return float("inf") if self.deadline is None else self.deadline - time.perf_counter()


#: Seconds between two progress reports of one search, at least.
PROGRESS_EVERY_S = 0.25


@dataclass(frozen=True)
class Progress:
    """Where a running search stands, for a progress display.

    method: the coordinator reporting (``pcbs``, ``pbs``, ``lns``, ...).
    phase: what it is doing (``search``, ``first plan``, ``improving``, ...).
    elapsed_s: seconds since the coordinator started.
    nodes: search nodes expanded (LNS: neighbourhoods tried) so far.
    bound: a lower bound of the makespan known to the search, s (None: none).
    best: (makespan, sum of arrival times) of the best valid plan found so
        far, s (None: none yet).
    conflicts: conflicts left in the node being worked on (None: not known).
    solution: the trajectories of that best valid plan (robot id -> trajectory),
        when the coordinator offers them (LNS does), for a caller that keeps
        the best so far should the run be stopped; None otherwise.
    """

    method: str
    phase: str
    elapsed_s: float
    nodes: int = 0
    bound: float | None = None
    best: tuple[float, float] | None = None
    conflicts: int | None = None
    solution: Mapping[str, Any] | None = None


class Ticker:
    """Reports a search's :class:`Progress` to ``options.progress``, at most
    every :data:`PROGRESS_EVERY_S` seconds (a call in between costs a clock read)."""

    def __init__(self, options: SearchOptions, method: str) -> None:
        self.callback = options.progress
        self.method = method
        self.began = time.perf_counter()
        self._next = self.began + PROGRESS_EVERY_S

    def __call__(self, phase: str, nodes: int = 0, bound: float | None = None,
                 best: tuple[float, float] | None = None, conflicts: int | None = None, *,
                 solution: Callable[[], Mapping[str, Any]] | None = None, force: bool = False) -> None:
        """Report (rate-limited unless ``force``); ``solution`` is called only
        when a report is made: the best valid plan's trajectories, a copy."""
        if self.callback is None:
            return
        now = time.perf_counter()
        if not force and now < self._next:
            return
        self._next = now + PROGRESS_EVERY_S
        self.callback(Progress(self.method, phase, now - self.began, nodes, bound, best, conflicts,
                               solution() if solution is not None else None))


@dataclass
class SearchStats:
    """Statistics every coordinator reports; coordinators subclass it with their own.

    time_root_s: s spent planning every robot alone (0 when there is no such phase).
    time_search_s: s spent in the rest of the coordinator.
    """

    time_root_s: float = 0.0
    time_search_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The fields for a plan's stats; fields left at None are omitted."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass
class TreeStats(SearchStats):
    """What every tree search counts (P-CBS, PBS); residual_conflicts only once solved."""

    nodes_expanded: int = 0
    nodes_generated: int = 1
    children_infeasible: int = 0
    max_depth: int = 0
    residual_conflicts: int | None = None


@dataclass
class ImprovingStats(SearchStats):
    """What a search that improves a first plan records (auto, LNS): where the
    first plan came from and its cost, the lower bound of every robot alone,
    and why the improvement stopped."""

    first_method: str = ""
    time_first_s: float = 0.0
    first_makespan: float | None = None
    first_sum: float | None = None
    lower_bound_makespan: float | None = None
    lower_bound_sum: float | None = None
    stopped: str = ""


@dataclass
class SearchResult(Generic[T]):
    """The outcome of one coordinator run.

    status: solved | infeasible | limit.
    trajectories: robot id -> trajectory (empty unless solved).
    reason: why it is not solved ("" when solved).
    stats: the coordinator's statistics.
    failed: the phase that ended an unsolved run (None when solved).
    residual: conflicts the search left because no constraint could resolve them.
    priorities: for a priority-based search, each robot's set of robots above
        it (transitively) in the plan returned, for a repair that keeps them
        (None: the method has no such order).
    """

    status: Status
    trajectories: dict[str, T] = field(default_factory=dict)
    reason: str = ""
    stats: SearchStats = field(default_factory=SearchStats)
    failed: Phase | None = None
    residual: list[Conflict] = field(default_factory=list)
    priorities: dict[str, frozenset[str]] | None = None


class Coordinator(Protocol):
    """The one signature of every registered method."""

    def __call__(self, domain: Domain[Any, Any], options: SearchOptions, /) -> SearchResult[Any]: ...


def describe(c: Conflict) -> str:
    """Where a conflict is, in words: a :class:`pvtplan.ConflictZone`'s
    intervals and place, else the domain's ``where`` as text."""
    z = c.where
    if isinstance(z, ConflictZone):
        za, zb = z.zone_of(c.a), z.zone_of(c.b)
        return (f"their zone [{za[0]:.6g}, {za[1]:.6g}] m on the path of {c.a!r} and [{zb[0]:.6g}, {zb[1]:.6g}] m "
                f"on that of {c.b!r} (near ({z.where[0] + 0.0:.6g}, {z.where[1] + 0.0:.6g}))")
    return "their conflict" if z is None else f"{z}"


def conflicts_of(domain: Domain[Any, T], rid: str, solution: Mapping[str, T]) -> list[Conflict]:
    """The conflicts between ``rid`` and every other robot of ``solution``,
    earliest first (the domain's ``conflicts_of`` when it has one, else its
    ``conflicts`` filtered: same answer, more work)."""
    own = getattr(domain, "conflicts_of", None)
    if own is not None:
        found: list[Conflict] = own(rid, solution)
        return found
    return [c for c in domain.conflicts(solution) if rid in (c.a, c.b)]


def neighbours(domain: Domain[Any, Any]) -> dict[str, frozenset[str]]:
    """For each robot, the robots it can ever conflict with (from ``domain.pairs``)."""
    out: dict[str, set[str]] = {rid: set() for rid in domain.ids}
    for a, b in domain.pairs:
        out[a].add(b)
        out[b].add(a)
    return {rid: frozenset(others) for rid, others in out.items()}


def conflict_order(domain: Domain[Any, Any]) -> Callable[[Conflict], tuple[float, int, int]]:
    """The sort key of :meth:`Domain.conflicts`: time, then the robots' places in ``ids``."""
    place = {rid: k for k, rid in enumerate(domain.ids)}

    def key(c: Conflict) -> tuple[float, int, int]:
        return (c.t, place[c.a], place[c.b])

    return key


def merge_conflicts(old: Iterable[Conflict], changed: Sequence[str] | frozenset[str] | set[str],
                    new: Iterable[Conflict], key: Callable[[Conflict], tuple[float, int, int]]) -> tuple[Conflict, ...]:
    """``old`` without the conflicts of the robots in ``changed``, plus ``new``
    (theirs, found afresh), in the domain's order: what ``conflicts`` would
    answer for the solution after ``changed`` were re-planned, as long as
    ``new`` holds every conflict of a changed robot, each once."""
    gone = set(changed)
    kept = [c for c in old if c.a not in gone and c.b not in gone]
    kept.extend(new)
    kept.sort(key=key)  # stable: one pair's zones keep the domain's order
    return tuple(kept)


def fresh_conflicts(domain: Domain[Any, T], changed: Iterable[str], solution: Mapping[str, T]) -> list[Conflict]:
    """Every conflict of the robots in ``changed`` with the others of
    ``solution``, each pair once (also pairs of two changed robots)."""
    done: set[str] = set()
    out: list[Conflict] = []
    for rid in changed:
        if rid in done or rid not in solution:
            continue
        for c in conflicts_of(domain, rid, solution):
            other = c.b if c.a == rid else c.a
            if other not in done:
                out.append(c)
        done.add(rid)
    return out


def roots_or_failure(domain: Domain[Any, T]) -> tuple[dict[str, T] | None, SearchResult[T] | None, float]:
    """(roots, None, seconds) with every robot planned alone, or (None, the
    search's ``infeasible`` result in phase root, seconds) when one cannot be."""
    t0 = time.perf_counter()
    try:
        roots = plan_roots(domain)
    except Infeasible as exc:
        took = time.perf_counter() - t0
        return None, SearchResult("infeasible", reason=exc.reason, stats=SearchStats(took), failed="root"), took
    return roots, None, time.perf_counter() - t0


def plan_roots(domain: Domain[Any, T]) -> dict[str, T]:
    """Every robot planned under no constraint; raises Infeasible naming the first that fails."""
    sol: dict[str, T] = {}
    for rid in domain.ids:
        try:
            sol[rid] = domain.plan_single(rid, ())
        except Infeasible as exc:
            raise Infeasible(f"robot {rid!r} cannot reach its goal even alone: {exc.reason}") from exc
    return sol
