"""Every robot planned alone, ignoring the others.

For scenarios without interaction, and as the baseline of the others:
conflicts are counted by :func:`pvtplan.coordinate.plan`, not resolved.
"""

from __future__ import annotations

import time
from typing import Hashable, TypeVar

from .contract import Domain
from .search import SearchOptions, SearchResult, SearchStats, roots_or_failure

C = TypeVar("C", bound=Hashable)
T = TypeVar("T")


def independent(domain: Domain[C, T], options: SearchOptions, /) -> SearchResult[T]:
    """Plan every robot under no constraint; fails in phase ``root`` only.

    Reads no option: one plan per robot cannot be cut short usefully.
    """
    roots, failed, took = roots_or_failure(domain)
    if roots is None:
        assert failed is not None
        return failed
    return SearchResult("solved", roots, stats=SearchStats(time_root_s=took))
