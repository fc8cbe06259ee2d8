"""Free-space earliest arrival under speed limits, by numerical phase-plane integration.

The classical numerical time-optimal path parameterisation (TOPP): on a fine
grid of positions (holding every limit's ends), x = v^2 is capped by the
squared limit at each grid point, then a backward pass (x_i <= x_{i+1} +
2 |a_min| h: the robot can still brake) and a forward pass (x_{i+1} <= x_i +
2 a_max h: it can accelerate no harder) give the largest feasible x that is
linear between grid points. Both passes are min-plus recurrences, solved in
closed form with a running minimum. The time is the integral of dp / sqrt(x),
exact for x linear in p: 2 h / (sqrt(x_i) + sqrt(x_{i+1})).

The grid curve lies below the true optimum only where a ramp meets another
ramp between grid points, so the time is an upper bound that converges as
O(h^2). This module shares no code with ``pvtplan.single``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from pvtplan.model import Limits


def topp_free_arrival(
    length: float,
    limits: Limits,
    speed_limits: Sequence[Sequence[float]] = (),
    v_start: float | Sequence[float] = 0.0,
    v_goal: Sequence[float] | None = None,
    t_start: float = 0.0,
    n: int = 20_000,
) -> float | None:
    """Earliest arrival (s) over ``length`` m without boxes, or None when the
    start or goal speed cannot be met; v_min must be 0."""
    if limits.v_min != 0.0:
        raise ValueError("topp_free_arrival assumes v_min = 0")
    s_lo, s_hi = (float(v_start), float(v_start)) if isinstance(v_start, (int, float)) else map(float, v_start)
    g_lo, g_hi = (0.0, limits.v_max) if v_goal is None else map(float, v_goal)
    ends = [float(x) for z in speed_limits for x in z[:2] if 0.0 < float(x) < length]
    p = np.unique(np.concatenate([np.linspace(0.0, length, n + 1), ends]))
    cap = np.full(p.size, limits.v_max**2)
    for z_lo, z_hi, z_v in speed_limits:
        inside = (p >= float(z_lo)) & (p <= float(z_hi))
        cap[inside] = np.minimum(cap[inside], float(z_v) ** 2)
    cap[-1] = min(cap[-1], g_hi * g_hi)
    a, b = limits.a_max, -limits.a_min
    # backward: x_i = min_j>=i cap_j + 2b (p_j - p_i)
    back = np.minimum.accumulate((cap + 2.0 * b * p)[::-1])[::-1] - 2.0 * b * p
    x0 = min(back[0], s_hi * s_hi)
    if x0 < s_lo * s_lo - 1e-12:
        return None
    # forward from x0: x_i = min(back_i, min_j<=i back_j + 2a (p_i - p_j), x0 + 2a p_i)
    start = back.copy()
    start[0] = x0
    x = np.minimum.accumulate(start - 2.0 * a * p) + 2.0 * a * p
    x = np.minimum(x, back)
    if x[-1] < g_lo * g_lo - 1e-12:
        return None
    v = np.sqrt(np.maximum(x, 0.0))
    h = np.diff(p)
    with np.errstate(divide="ignore"):
        dt = 2.0 * h / (v[:-1] + v[1:])
    if not np.all(np.isfinite(dt)):
        return None
    return t_start + float(np.sum(dt))


def slow_zone_time(length: float, lim: Limits, z_lo: float, z_hi: float, z_v: float) -> float:
    """By hand: from rest, one slow zone [z_lo, z_hi] at z_v (< v_max), any goal
    speed, the zone far enough from both ends that v_max is reached before it
    and after it, and that the robot can brake into it from v_max."""
    a, b, vm = lim.a_max, -lim.a_min, lim.v_max
    d_up = vm * vm / (2 * a)  # 0 -> v_max
    d_down = (vm * vm - z_v * z_v) / (2 * b)  # v_max -> z_v
    d_up2 = (vm * vm - z_v * z_v) / (2 * a)  # z_v -> v_max
    assert d_up + d_down <= z_lo and z_hi + d_up2 <= length
    cruise = (z_lo - d_down - d_up) + (length - z_hi - d_up2)
    return vm / a + (vm - z_v) / b + (z_hi - z_lo) / z_v + (vm - z_v) / a + cruise / vm
