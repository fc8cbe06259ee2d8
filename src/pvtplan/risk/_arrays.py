"""Small numpy plumbing shared by the risk modules."""

from __future__ import annotations

import functools
from typing import Callable, ParamSpec, TypeVar

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
P = ParamSpec("P")
R = TypeVar("R")
_A = TypeVar("_A", bound=np.ndarray)


def quiet(func: Callable[P, R]) -> Callable[P, R]:
    """Run ``func`` with floating-point warnings off: the internals divide by
    zero and overflow on purpose (s = 0, t = inf) and handle the results."""

    @functools.wraps(func)
    def run(*args: P.args, **kwargs: P.kwargs) -> R:
        with np.errstate(all="ignore"):
            return func(*args, **kwargs)

    return run


def rep(x: _A, k: int) -> _A:
    """x repeated k times end to end (np.tile for 1-D, without its overhead)."""
    out: _A = np.concatenate((x,) * k) if k > 1 else x  # type: ignore[assignment]
    return out
