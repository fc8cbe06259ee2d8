"""Seeded random single-robot instances for cross-checks and benchmarks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pvtplan.model import Box, Limits

from .milp import free_space_min_arrival


@dataclass(frozen=True)
class Instance:
    """One single-robot problem; ``kwargs()`` feeds both plan_motion and the MILP."""

    length: float
    limits: Limits
    boxes: tuple[Box, ...] = ()
    v_start: float | tuple[float, float] = 0.0
    v_goal: tuple[float, float] | None = None
    t_start: float = 0.0
    seed: int = -1
    meta: dict[str, Any] = field(default_factory=dict, compare=False)

    def kwargs(self) -> dict[str, Any]:
        return {"v_start": self.v_start, "v_goal": self.v_goal, "t_start": self.t_start}

    def __str__(self) -> str:
        lim = self.limits
        boxes = [(b.t_lo, b.t_hi, b.p_lo, b.p_hi) for b in self.boxes]
        return (
            f"seed={self.seed} length={self.length!r} "
            f"limits=Limits(v_min={lim.v_min!r}, v_max={lim.v_max!r}, a_min={lim.a_min!r}, "
            f"a_max={lim.a_max!r}) boxes={boxes!r} v_start={self.v_start!r} "
            f"v_goal={self.v_goal!r} t_start={self.t_start!r}"
        )


def random_instance(
    seed: int,
    n_boxes: tuple[int, int] = (1, 5),
    length: tuple[float, float] = (10.0, 30.0),
    allow_v_min: bool = True,
    allow_t_start: bool = True,
) -> Instance:
    """Short paths with boxes scattered around the free motion, so they bind.

    Values are rounded to 2 decimals so a failing instance can be copied from
    its ``str`` exactly.
    """
    rng = np.random.default_rng(seed)

    def u(lo: float, hi: float) -> float:
        return round(float(rng.uniform(lo, hi)), 2)

    L = u(*length)
    v_max = u(1.5, 3.0)
    v_min = u(0.05, 0.4) * v_max if allow_v_min and rng.random() < 0.15 else 0.0
    v_min = round(v_min, 2)
    lim = Limits(v_min=v_min, v_max=v_max, a_min=-u(0.8, 3.0), a_max=u(0.8, 2.0))
    r = rng.random()
    v_start: float | tuple[float, float]
    if r < 0.6:
        v_start = v_min
    elif r < 0.85:
        v_start = u(v_min, v_max)
    else:
        a, b = sorted((u(v_min, v_max), u(v_min, v_max)))
        v_start = (a, b)
    r = rng.random()
    v_goal: tuple[float, float] | None
    if r < 0.5:
        v_goal = None
    elif r < 0.7:
        v_goal = (v_min, v_min)
    else:
        a, b = sorted((u(v_min, v_max), u(v_min, v_max)))
        v_goal = (a, b)
    t0 = u(0.0, 3.0) if allow_t_start and rng.random() < 0.2 else 0.0
    t_free = free_space_min_arrival(L, lim, v_start, v_goal, t0)
    span = (t_free - t0) if t_free is not None else L / v_max
    boxes = []
    for _ in range(int(rng.integers(n_boxes[0], n_boxes[1] + 1))):
        t_lo = t0 + u(-0.5, 1.5 * span)
        p_lo = u(-0.5, L)
        boxes.append(Box(t_lo, round(t_lo + u(0.3, 5.0), 2), p_lo, round(p_lo + u(0.3, 5.0), 2)))
    return Instance(L, lim, tuple(boxes), v_start, v_goal, t0, seed)
