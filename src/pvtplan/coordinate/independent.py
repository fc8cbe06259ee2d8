"""Every robot planned alone, ignoring the others.

For scenarios without interaction, and as the baseline of the others:
conflicts are counted by :func:`pvtplan.coordinate.plan`, not resolved.
"""

from __future__ import annotations

import time
from typing import Hashable, TypeVar

from ..errors import Infeasible
from .contract import Domain
from .search import SearchOptions, SearchResult, SearchStats, plan_roots

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")


def independent(domain: Domain[C, T], options: SearchOptions, /) -> SearchResult[T]:
    """Plan every robot under no constraint; fails in phase ``root`` only.

    Reads no option: one plan per robot cannot be cut short usefully.
    """
    stats = SearchStats()
    t0 = time.perf_counter()
    try:
        roots = plan_roots(domain)
    except Infeasible as exc:
        stats.time_root_s = time.perf_counter() - t0
        return SearchResult("infeasible", reason=exc.reason, stats=stats, failed="root")
    stats.time_root_s = time.perf_counter() - t0
    return SearchResult("solved", roots, stats=stats)
