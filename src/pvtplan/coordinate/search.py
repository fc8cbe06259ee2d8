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
from typing import Any, Generic, Literal, Protocol, TypeVar

from ..errors import Infeasible
from ..model import Status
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
    """

    deadline: float | None = None
    node_limit: int | None = None
    order: tuple[str, ...] | None = None

    def past_deadline(self) -> bool:
        return self.deadline is not None and time.perf_counter() > self.deadline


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
class SearchResult(Generic[T]):
    """The outcome of one coordinator run.

    status: solved | infeasible | limit.
    trajectories: robot id -> trajectory (empty unless solved).
    reason: why it is not solved ("" when solved).
    stats: the coordinator's statistics.
    failed: the phase that ended an unsolved run (None when solved).
    residual: conflicts the search left because no constraint could resolve them.
    """

    status: Status
    trajectories: dict[str, T] = field(default_factory=dict)
    reason: str = ""
    stats: SearchStats = field(default_factory=SearchStats)
    failed: Phase | None = None
    residual: list[Conflict] = field(default_factory=list)


class Coordinator(Protocol):
    """The one signature of every registered method."""

    def __call__(self, domain: Domain[Any, Any], options: SearchOptions, /) -> SearchResult[Any]: ...


def plan_roots(domain: Domain[Any, T]) -> dict[str, T]:
    """Every robot planned under no constraint; raises Infeasible naming the first that fails."""
    sol: dict[str, T] = {}
    for rid in domain.ids:
        try:
            sol[rid] = domain.plan_single(rid, ())
        except Infeasible as exc:
            raise Infeasible(f"robot {rid!r} cannot reach its goal even alone: {exc.reason}") from exc
    return sol
