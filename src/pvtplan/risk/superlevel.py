"""Where a robot whose drift depends on its position alone is likely inside an interval.

Under the distance clock (docs/model.md, section 3) a robot planned at q has
drift std s(q) = sigma sqrt(max(q, 0)) whatever the time: standing at its
start before it starts (q = 0, s = 0), moving, waiting, or parked at its
goal. The chance that it lies in a path interval (a, b) is then a function
of q alone, P(q) = P(q, s(q)), and the planned positions where it exceeds a
level r are one fixed set, {q : P(q) > r}. Covers of such a robot's regions
(induced.py, obstacles.py) are boxes over a time range whose position range
is the hull of that set at the range's level: exact, since the set does not
change with time.

The set is found by branch and bound over q (bnb._level_set: q and s(q) are
both non-decreasing in q, so the rectangle bounds of gaussian.py hold over q
intervals), started on a closed-form range: P > r needs q within k s(q) of
the interval (k = Phi^-1(1 - r)) and s(q) < (b - a) / (r sqrt(2 pi)). Its
ends are taken on their outer side (a cover).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtri

from ..model import Interval
from ._arrays import Array
from .bnb import _INITIAL_PIECES, _dense_partition, _level_set
from .gaussian import _prob, _prob_lower, _prob_upper

__all__ = ["superlevel_hull"]


def superlevel_hull(sigma: float, zone: Interval, r: float) -> Interval | None:
    """The hull (lo, hi) of {q : P(q, sigma sqrt(max(q, 0))) > r} for the path
    interval ``zone`` = (a, b), ends on their outer side; None when empty.

    sigma: noise on the distance clock, sqrt(m), >= 0 (0: the open zone when
    r < 1). r: the level (>= 1: empty; <= 0: every q). Call under
    np.errstate(all="ignore")."""
    a, b = float(zone[0]), float(zone[1])
    if not r < 1.0:
        return None
    if r <= 0.0:
        return (-math.inf, math.inf)
    if sigma == 0.0:
        return (a, b)
    lo, hi = math.inf, -math.inf
    if a < min(b, 0.0):
        # at q <= 0 the robot has no drift: P is the indicator of (a, b)
        lo, hi = a, min(b, 0.0)
    k = max(float(-ndtri(r)), 0.0)
    ks = k * sigma
    # q < b + k sigma sqrt(q) and sigma sqrt(q) < (b - a) / (r sqrt(2 pi))
    u_hi = 0.5 * (ks + math.sqrt(ks * ks + 4.0 * max(b, 0.0)))
    cap = (b - a) / (r * math.sqrt(2.0 * math.pi)) / sigma
    q_hi = min(u_hi * u_hi, cap * cap) * (1.0 + 1e-9) + 1e-12
    q_lo = 0.0
    if a > 0.0:
        # q > a - k sigma sqrt(q)
        u_lo = 0.5 * (-ks + math.sqrt(ks * ks + 4.0 * a))
        q_lo = max(u_lo * u_lo * (1.0 - 1e-9) - 1e-12, 0.0)
    if q_lo < q_hi:

        def feat(q: Array) -> Array:
            return np.vstack((q, sigma * np.sqrt(np.maximum(q, 0.0))))

        def value(x: Array) -> Array:
            return _prob(x[0], x[1], a, b)

        def upper(x_lo: Array, x_hi: Array) -> Array:
            return _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        def lower(x_lo: Array, x_hi: Array) -> Array:
            return _prob_lower(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        p_lo, p_hi = _dense_partition([a, b, 0.5 * (a + b)], q_lo, q_hi, _INITIAL_PIECES, 0.0)
        pts = np.append(p_lo, p_hi[-1])
        above = np.flatnonzero(value(feat(pts)) > r)
        if above.size:
            # only the hull is wanted: between the outermost samples above r
            # everything is in it, so only the two ends are searched
            q_l, q_r = float(pts[above[0]]), float(pts[above[-1]])
            lo, hi = min(lo, q_l), max(hi, q_r)
            keep = (p_hi <= q_l) | (p_lo >= q_r)
            p_lo, p_hi = p_lo[keep], p_hi[keep]
        for w_lo, w_hi in _level_set(feat, value, upper, lower, p_lo, p_hi, r, 0.0):
            lo, hi = min(lo, w_lo), max(hi, w_hi)
    return (lo, hi) if lo < hi else None
