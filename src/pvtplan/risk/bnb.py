"""Branch and bound on time intervals: certified maxima and level sets.

Maxima over time and the set of times where a function exceeds a level are
found by branch and bound on time intervals, never by fixed-step sampling.
The caller supplies the function through three callables on arrays of
times: ``feat(t)`` the features at each time (one column per time),
``value(x)`` the function from features, and ``upper(x_lo, x_hi)`` (and for
level sets ``lower``) a bound of the function over an interval from the
features at its ends. Intervals whose upper bound cannot beat the best value
found (or the level) are discarded, the rest are split, so no peak and no
crossing can be stepped over as long as the bounds hold. This module knows
nothing of what the function is.

Infinite time ranges are searched with intervals that reach to +inf, split
geometrically about a reference time t_ref (for the risk model: the robot's
start, where elapsed time is 0), so long ranges take log-many levels.
Estimates (false-position roots, sample maxima) only place cuts: every
discarded interval is discarded by a bound.

Tolerances. A maximum is settled when every live interval's bound is within
max(atol, rtol * best) of the best sample; intervals narrower than _T_EPS
relative are no longer split (judged by their samples). A level-set crossing
is accepted once an undecided interval no wider than _ROOT_WIDTH (relative
to the elapsed time about t_ref) has ends of different sign, and is then
bracketed to ~1e-13 relative and taken on its outer side; a crossing that
enters and leaves again inside such an interval would be missed.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import Interval
from ._arrays import Array, rep

log = logging.getLogger(__name__)

Features = Callable[[Array], Array]
Values = Callable[[Array], Array]
Bounds = Callable[[Array, Array], Array]

#: Relative width under which a time interval is no longer split.
_T_EPS = 1e-12
#: Iteration cap of the branch and bound (each level halves the live intervals;
#: the search normally ends after 20-50 levels).
_MAX_LEVELS = 400
#: Pieces an undecided interval is cut into per level (fewer, larger numpy
#: calls: per-call overhead dominates at these sizes).
_MAX_PARTS = 4
_LEVEL_PARTS = 8
#: Relative width (about t_ref) at which an undecided interval with a sign
#: change is handed to the root finder.
_ROOT_WIDTH = 1e-5
#: Pieces of the first partition of a search (fewer numpy levels after it).
_INITIAL_PIECES = 32


def _split(
    lo: Array, hi: Array, x_lo: Array, x_hi: Array, feat: Features, t_ref: float, parts: int
) -> tuple[Array, Array, Array, Array, Array, Array]:
    """Cut each interval into ``parts`` pieces: evenly; geometrically about
    t_ref when it spans more than a factor 4 in elapsed time (so long ranges
    take log-many levels); an interval reaching +inf at t_ref + base * 16^k.

    Returns the pieces' ends and features, and the new points with theirs.
    """
    n = lo.size
    k = np.arange(1, parts, dtype=float)[:, None]
    a = lo - t_ref
    b = hi - t_ref
    finite = np.isfinite(hi)
    pts = lo + (hi - lo) * (k / parts)
    geo = finite & (a > 0.0) & (b > 4.0 * a)
    if geo.any():
        pts[:, geo] = t_ref + a[geo] * (b[geo] / a[geo]) ** (k / parts)
    if not finite.all():
        inf = ~finite
        pts[:, inf] = t_ref + np.maximum(a[inf], 1.0) * 16.0**k
    new_t = pts.ravel()
    x_new = feat(new_t)
    m = x_lo.shape[0]
    edges_t = np.vstack((lo[None, :], pts, hi[None, :]))
    edges_x = np.concatenate((x_lo[:, None, :], x_new.reshape(m, parts - 1, n), x_hi[:, None, :]), axis=1)
    c_lo = edges_t[:-1].ravel()
    c_hi = edges_t[1:].ravel()
    cx_lo = edges_x[:, :-1, :].reshape(m, -1)
    cx_hi = edges_x[:, 1:, :].reshape(m, -1)
    return c_lo, c_hi, cx_lo, cx_hi, new_t, x_new



def _update_best(best: Array, best_t: Array, t: Array, v: Array, g: NDArray[np.int64]) -> None:
    if t.size == 0:
        return
    if best.size == 1:
        k = int(np.argmax(v))
        if v[k] > best[0]:
            best[0] = v[k]
            best_t[0] = t[k]
        return
    order = np.lexsort((v, g))
    gs = g[order]
    last = order[np.r_[gs[1:] != gs[:-1], True]]
    gg = g[last]
    better = v[last] > best[gg]
    best[gg[better]] = v[last][better]
    best_t[gg[better]] = t[last][better]


@dataclass
class _MaxResult:
    best: Array  # largest sampled value per group
    t: Array  # where it was sampled
    bound: Array  # certified upper bound of the supremum per group (>= best)


def _maximise(
    feat: Features,
    value: Values,
    upper: Bounds,
    lo: Array,
    hi: Array,
    group: NDArray[np.int64],
    n_groups: int,
    atol: float,
    rtol: float,
    t_ref: float,
    floor: float = -math.inf,
    parts: int = 0,
    refine: Bounds | None = None,
) -> _MaxResult:
    """Maximise value(feat(t)) over the union of intervals of each group.

    upper(feat(lo), feat(hi)) must bound the value over [lo, hi] from above.
    Ends when every live interval's bound is within max(atol, rtol * best) of
    its group's best; ``bound`` is then a certified upper bound of the
    supremum (the largest bound of a discarded interval, or the best).
    floor: intervals whose bound is <= floor are dropped too, and while a
    group's best is <= floor only those (a search for values above floor:
    a best <= floor at the end certifies sup <= floor).
    parts: pieces per split (0: _MAX_PARTS).
    refine: a second (costlier) upper bound, applied only to the intervals
    the first one keeps, from the first split on; the smaller is used.
    """
    parts = parts or _MAX_PARTS
    best = np.full(n_groups, -np.inf)
    best_t = np.full(n_groups, np.nan)
    bound = np.full(n_groups, -np.inf)
    keep0 = hi > lo
    lo, hi, group = lo[keep0], hi[keep0], group[keep0]
    if lo.size > 1 and n_groups == 1 and np.all(lo[1:] == hi[:-1]) and math.isfinite(float(hi[-1])):
        # a contiguous partition: features and values once per point
        pts = np.append(lo, hi[-1])
        x_pts = feat(pts)
        x_lo, x_hi = x_pts[:, :-1], x_pts[:, 1:]
        _update_best(best, best_t, pts, value(x_pts), np.zeros(pts.size, dtype=np.int64))
    else:
        x_lo = feat(lo)
        x_hi = feat(hi)
        fin_hi = np.isfinite(hi)
        _update_best(best, best_t, lo, value(x_lo), group)
        _update_best(best, best_t, hi[fin_hi], value(x_hi[:, fin_hi]), group[fin_hi])
    ub = upper(x_lo, x_hi)
    for lvl in range(_MAX_LEVELS):
        ref = best[group]
        thr = ref + np.maximum(atol, rtol * np.abs(ref))
        if floor > -math.inf:
            thr = np.where(ref > floor, thr, floor)
        tiny = np.isfinite(hi) & (hi - lo <= _T_EPS * (1.0 + np.abs(lo)))
        keep = (ub > thr) & ~tiny
        if refine is not None and lvl > 0 and keep.any():
            # (not on the first partition: its pieces are too wide for it to
            # decide the intervals near a peak, where it matters)
            idx = np.flatnonzero(keep)
            ub[idx] = np.fmin(ub[idx], refine(x_lo[:, idx], x_hi[:, idx]))
            keep = (ub > thr) & ~tiny
        if not np.all(keep):
            np.maximum.at(bound, group[~keep], ub[~keep])
        if not np.any(keep):
            break
        lo, hi, group, x_lo, x_hi = lo[keep], hi[keep], group[keep], x_lo[:, keep], x_hi[:, keep]
        lo, hi, x_lo, x_hi, new_t, x_new = _split(lo, hi, x_lo, x_hi, feat, t_ref, parts)
        _update_best(best, best_t, new_t, value(x_new), rep(group, parts - 1))
        group = rep(group, parts)
        ub = upper(x_lo, x_hi)
    else:
        log.warning("branch and bound stopped at %d levels with %d live intervals", _MAX_LEVELS, lo.size)
        np.maximum.at(bound, group, ub)
    return _MaxResult(best, best_t, np.maximum(bound, best))


def _partition(points: Sequence[float], lo: float, hi: float) -> tuple[Array, Array]:
    """Consecutive intervals between the finite points inside [lo, hi] (hi may be inf)."""
    pts = sorted({lo, *(p for p in points if lo < p < hi and math.isfinite(p))})
    if math.isfinite(hi):
        pts.append(hi)
        return np.array(pts[:-1]), np.array(pts[1:])
    return np.array(pts), np.array(pts[1:] + [math.inf])


def _dense_partition(points: Sequence[float], lo: float, hi: float, n: int, t_ref: float) -> tuple[Array, Array]:
    """About n consecutive intervals covering [lo, hi] (hi may be inf), with
    the finite points inside as ends: cut evenly, or geometrically about
    t_ref when the range spans more than a factor 4 in elapsed time (4 pieces
    per factor e, at most n); an infinite end gets one piece to itself."""
    inner = [p for p in points if lo < p < hi and math.isfinite(p)]
    top = hi if math.isfinite(hi) else max([lo, *inner])
    e_lo, e_hi = lo - t_ref, top - t_ref
    if e_lo > 0.0 and e_hi > 4.0 * e_lo:
        m = int(min(n, max(2.0, 4.0 * math.log(e_hi / e_lo))))
        grid = t_ref + np.geomspace(e_lo, e_hi, m + 1)
        grid[0], grid[-1] = lo, top
    else:
        grid = np.linspace(lo, top, n + 1) if top > lo else np.array([lo])
    pts = np.unique(np.concatenate((grid, np.array(inner))))
    if not math.isfinite(hi):
        pts = np.append(pts, hi)
    return pts[:-1], pts[1:]



def _level_set(
    feat: Features,
    value: Values,
    upper: Bounds,
    lower: Bounds,
    lo: Array,
    hi: Array,
    level: float,
    t_ref: float,
) -> list[Interval]:
    """The open set {t : value > level} within the given intervals, as merged
    intervals, each end taken on its outer side (a cover of the true set).

    Intervals are classified by their bounds (all above, all below) and the
    undecided ones halved; once narrow, a sign change between the ends is
    resolved by a vectorised bracketing root finder, and a narrow interval
    with no sign change is kept whole (conservative).
    """
    found_lo: list[Array] = []
    found_hi: list[Array] = []
    keep0 = hi > lo
    lo, hi = lo[keep0], hi[keep0]
    x_lo, x_hi = feat(lo), feat(hi)
    roots_lo: list[Array] = []
    roots_hi: list[Array] = []
    roots_x: list[tuple[Array, Array]] = []
    for _ in range(_MAX_LEVELS):
        if lo.size == 0:
            break
        ub = upper(x_lo, x_hi)
        lb = lower(x_lo, x_hi)
        inside = lb > level
        undecided = (ub > level) & ~inside
        found_lo.append(lo[inside])
        found_hi.append(hi[inside])
        finite = np.isfinite(hi)
        width = np.where(finite, hi - lo, np.inf)
        scale = 1.0 + np.abs(lo)
        narrow = undecided & (width <= _ROOT_WIDTH * (1.0 + np.abs(lo - t_ref)))
        if np.any(narrow):
            v_lo = value(x_lo[:, narrow])
            v_hi = value(x_hi[:, narrow])
            change = (v_lo > level) != (v_hi > level)
            tiny = width[narrow] <= _T_EPS * scale[narrow]
            nl, nh = lo[narrow], hi[narrow]
            done = change | tiny
            whole = tiny & ~change
            found_lo.append(nl[whole])
            found_hi.append(nh[whole])
            roots_lo.append(nl[change])
            roots_hi.append(nh[change])
            roots_x.append((x_lo[:, narrow][:, change], x_hi[:, narrow][:, change]))
            split = undecided.copy()
            split[np.flatnonzero(narrow)[done]] = False
        else:
            split = undecided
        lo, hi, x_lo, x_hi = lo[split], hi[split], x_lo[:, split], x_hi[:, split]
        lo, hi, x_lo, x_hi, _, _ = _split(lo, hi, x_lo, x_hi, feat, t_ref, _LEVEL_PARTS)
    else:
        log.warning("level-set search stopped at %d levels; keeping %d undecided intervals", _MAX_LEVELS, lo.size)
        found_lo.append(lo)
        found_hi.append(hi)
    if roots_lo:
        rl, rh = np.concatenate(roots_lo), np.concatenate(roots_hi)
        xl = np.concatenate([x[0] for x in roots_x], axis=1)
        xh = np.concatenate([x[1] for x in roots_x], axis=1)
        entering = value(xh) > level
        b_lo, b_hi = _bracket_roots(feat, value, level, rl, rh)
        found_lo.append(np.where(entering, b_lo, rl))
        found_hi.append(np.where(entering, rh, b_hi))
    return _merge(np.concatenate(found_lo), np.concatenate(found_hi))


def _bracket_roots(feat: Features, value: Values, level: float, lo: Array, hi: Array) -> tuple[Array, Array]:
    """Shrink brackets [lo, hi] around a crossing of ``level`` to ~1e-13
    relative width, vectorised. Each step probes both sides of the false
    position estimate, at +-1% of the width, and keeps the smallest piece with
    a sign change (about 50x narrower per step when the estimate is good); a
    step that fails to halve the bracket is followed by one about the
    midpoint. Returns the final brackets; each end keeps its side."""
    lo, hi = lo.copy(), hi.copy()
    f_lo = value(feat(lo)) - level
    f_hi = value(feat(hi)) - level
    use_mid = np.zeros(lo.size, dtype=bool)
    for _ in range(60):
        width = hi - lo
        live = width > 1e-13 * (1.0 + np.abs(lo))
        if not live.any():
            break
        t_fp = hi - f_hi * width / (f_hi - f_lo)
        bad = ~np.isfinite(t_fp) | (t_fp <= lo) | (t_fp >= hi) | use_mid
        centre = np.where(bad, 0.5 * (lo + hi), t_fp)
        eps = 0.01 * width
        p1 = np.maximum(centre - eps, lo + 0.25 * eps)
        p2 = np.minimum(centre + eps, hi - 0.25 * eps)
        f12 = value(feat(np.concatenate((p1, p2)))) - level
        f1, f2 = f12[: lo.size], f12[lo.size :]
        s_lo, s1, s2 = f_lo > 0.0, f1 > 0.0, f2 > 0.0
        first = s_lo != s1  # crossing in [lo, p1]
        middle = ~first & (s1 != s2)  # in [p1, p2]
        last = ~first & ~middle  # in [p2, hi]
        new_lo = np.where(first, lo, np.where(middle, p1, p2))
        new_hi = np.where(first, p1, np.where(middle, p2, hi))
        f_new_lo = np.where(first, f_lo, np.where(middle, f1, f2))
        f_new_hi = np.where(first, f1, np.where(middle, f2, f_hi))
        use_mid = (new_hi - new_lo) > 0.5 * width
        lo = np.where(live, new_lo, lo)
        hi = np.where(live, new_hi, hi)
        f_lo = np.where(live, f_new_lo, f_lo)
        f_hi = np.where(live, f_new_hi, f_hi)
    return lo, hi


def _merge(lo: Array, hi: Array) -> list[Interval]:
    """Union of intervals, touching ones joined (vectorised)."""
    if lo.size == 0:
        return []
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    reach = np.maximum.accumulate(hi)
    start = np.empty(lo.size, dtype=bool)
    start[0] = True
    start[1:] = lo[1:] > reach[:-1]
    first = np.flatnonzero(start)
    last = np.append(first[1:] - 1, lo.size - 1)
    return [(float(a), float(b)) for a, b in zip(lo[first], reach[last])]

