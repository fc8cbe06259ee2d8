"""The region one robot's plan forbids to another (the paper's eq. 12-15).

Given robot i's plan, robot j must not plan to be where the pointwise
conflict probability would exceed p_eps: the exact region in j's path-time
plane is {(t, q) : P_i(t) P_j(q; t) > p_eps}, where P_j(q; t) is the chance
that j, planned at q at time t, is in its zone, with j's own drift there
(docs/model.md, sections 2-4). It exists only while P_i(t) > p_eps (i's
active windows, Occupancy.windows, which already hold i's presence). Covers
(covers.py) turn it into boxes; how depends on j's noise clock:

- ``distance``: s_j = sigma_j sqrt(max(q, 0)) depends on q alone (j at rest
  before its start, moving, waiting or parked alike), so over a time range T
  the region is {q : P_j(q) > p_eps / P_i(t)} for t in T, nested in the
  level: a box T x (the q-superlevel set at p_eps / max_T P_i) covers it
  exactly, with a certified max (Occupancy.max_bound) and a certified
  superlevel set (superlevel.py).
- ``time``: while j moves (q < L) s_j = sigma_j sqrt(t - t0_j), and before
  it starts it stands at q = 0 with s_j = 0. At each t the region is an
  interval (c - h(t), c + h(t)) around the centre c of j's zone, where
  P_j(c +- h, t) = p_eps / P_i(t), empty where even the centre is below;
  boxes are as wide as a certified max of h over their time range. A j that
  stays is parked at q = L from its arrival on with a frozen std between
  that of its earliest arrival, s_min, and s_j(t): thin parking boxes (t in
  T) x (L - _PARK_HALF, L + _PARK_HALF) with T = {t : sup_{s in [s_min,
  s_j(t)]} P_i(t) P_j(L, s) > p_eps} keep it from parking where a conflict
  would be possible (boxes cannot tell an early arrival with a small drift
  from a later one, so parking is forbidden for all of T: conservative).

A j that is absent before its start cannot be anywhere then: its boxes start
at t0_j.

Half-widths (time clock) are searched in probability space: h(t) > H exactly
when P_i(t) P_j(c + H, t) > p_eps, so the branch and bound needs a root of h
only at new candidates (from Newton's method on the concave log P, which
stays above the root). Its bounds are the rectangle bounds of both factors
and, from the first split on and when i's occupancy allows it, the
second-order bound of pairs.py (j at distance H from its centre is a robot
standing at a fixed point).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInput
from ..model import Box, Cover, Interval, Trajectory
from ._arrays import Array, quiet, rep
from .bnb import _INITIAL_PIECES, _MAX_LEVELS, _T_EPS, _dense_partition, _level_set, _merge, _split
from .covers import _PARK_HALF, _WIDTH_ATOL, _WIDTH_RTOL, _check_common, _join_equal
from .gaussian import (
    Clock,
    _half_width,
    _half_width_upper,
    _log_curvature_lower,
    _prob,
    _prob_d,
    _prob_lower,
    _prob_upper,
    _quadratic_upper,
    _s_range,
    _s_peak,
    drift_std,
    prob_inside,
    region_half_width,
)
from .occupancy import Occupancy, OccupancyCache, occupancy_of
from .pairs import _peak_of, _Product, zone_probability
from .presence import PAPER, RobotModel
from .superlevel import superlevel_hull

__all__ = ["exact_forbidden", "induced_region_cover"]

log = logging.getLogger(__name__)

#: Pieces per split in the half-width search.
_WIDTH_PARTS = 16


class _Induced:
    """The region robot i's plan forbids to robot j (covers.InducedRegion)."""

    def __init__(self, ti: Occupancy, windows: list[Interval], zone_j: Interval, sigma_j: float, t0_j: float,
                 model_j: RobotModel, p_eps: float, source: str) -> None:
        self.ti, self.windows = ti, windows
        self.sigma_j, self.t0_j, self.model_j, self.p_eps, self.source = sigma_j, t0_j, model_j, p_eps, source
        self.zone_j = zone_j
        self.length = zone_j[1] - zone_j[0]
        self.centre = 0.5 * (zone_j[0] + zone_j[1])
        self.distance = model_j.noise == "distance"

    def box(self, t_lo: float, t_hi: float, h: float) -> Box:
        return Box(t_lo, t_hi, self.centre - h, self.centre + h, kind="robot", source=self.source)

    def boxes(self, parts: list[Interval]) -> list[Box]:
        if self.distance:
            out: list[Box] = []
            for (lo, hi), m in zip(parts, self.ti.max_bound(parts)):
                span = superlevel_hull(self.sigma_j, self.zone_j, self.p_eps / m) if m > 0.0 else None
                if span is not None:
                    out.append(Box(lo, hi, span[0], span[1], kind="robot", source=self.source))
            return _join_equal(out)
        hs = _max_half_width(self.ti, parts, self.p_eps, self.sigma_j, self.t0_j, self.length)
        return _join_equal([self.box(p[0], p[1], float(h)) for p, h in zip(parts, hs) if h > 0.0])

    def peak_box(self) -> list[Box]:
        t_d, t_u = self.windows[0][0], self.windows[-1][1]
        if self.distance:
            # j's drift does not depend on time: the paper's one rectangle,
            # as wide as the region at i's (certified) peak, is a true cover
            return self.boxes([(t_d, t_u)])
        t_max, p_max = _argmax_prob(self.ti)
        s_j = drift_std(self.sigma_j, np.array([t_max]), self.t0_j)
        h = float(region_half_width(s_j, self.p_eps / p_max, self.length)[0])
        return [self.box(t_d, t_u, h)] if h > 0.0 else []


@quiet
def induced_region_cover(
    tr_i: Trajectory,
    sigma_i: float,
    zone_i: Interval,
    zone_j: Interval,
    sigma_j: float,
    t0_j: float,
    p_eps: float,
    cover: Cover = "safe",
    pieces: int = 8,
    source: str = "",
    *,
    model_i: RobotModel = PAPER,
    model_j: RobotModel = PAPER,
    length_j: float | None = None,
    arrive_j: float | None = None,
    cache: OccupancyCache | None = None,
) -> list[Box]:
    """Boxes in robot j's path-time plane covering where j must not plan to be,
    given robot i's plan (paper eq. 12-15).

    tr_i, sigma_i, zone_i: robot i's plan, noise and zone on its path.
    zone_j, sigma_j, t0_j: robot j's zone on its own path, noise and start time.
    p_eps: bound on the pointwise conflict probability, in (0, 1).
    cover: ``paper`` the text's rectangle: time window from the smallest to the
        largest root of P_i = p_eps (eq. 13), half-width from the single
        instant where P_i peaks, with s_j at that instant (eq. 14-15); not
        always a cover (it is one for a j on the distance clock, whose drift
        does not change with time). ``safe`` one box per connected piece of
        the active window {P_i > p_eps}, as wide as the region gets over the
        piece (certified). ``tight`` each piece cut into ``pieces`` equal
        parts, each with its own certified width (an unbounded piece is not
        cut).
    pieces: number of parts per piece for ``tight``.
    source: robot i's id, stored in the boxes (kind is "robot").
    model_i, model_j: each robot's presence and noise clock (default: the
        paper's robot).
    length_j: robot j's path length, m: needed when j stays at its goal on
        the time clock (its parking boxes; every cover adds them).
    arrive_j: the earliest time j can arrive, s (its obstacle-free arrival;
        default t0_j): it cannot be parked before, nor with less drift than
        it would have then.
    cache: reuse i's occupancy built before (a coordinator's); default none.

    Boxes never contain empty parts; the list is empty when P_i never exceeds
    p_eps. With sigma_j = 0 the region is the zone during the window; with
    sigma_i = 0 the window is exactly the time i is in its open zone. A box
    may reach t = +-inf (i stands in its zone before its start or after its
    arrival).
    """
    strategy = _check_common(sigma_j, p_eps, cover, pieces, who="robot j: ")
    if not isinstance(model_j, RobotModel):
        raise InvalidInput(f"robot j: model must be a RobotModel, got {type(model_j).__name__}")
    ti = occupancy_of(tr_i, sigma_i, zone_i, model=model_i, cache=cache, who="robot i: ")
    a_j, b_j = float(zone_j[0]), float(zone_j[1])
    if not (math.isfinite(a_j) and math.isfinite(b_j) and a_j < b_j):
        raise InvalidInput(f"robot j: zone must be a finite interval with a < b, got {zone_j!r}")
    if not math.isfinite(t0_j):
        raise InvalidInput(f"robot j: t0 must be finite, got {t0_j!r}")
    arrive = t0_j if arrive_j is None else float(arrive_j)
    if not (math.isfinite(arrive) and arrive >= t0_j):
        raise InvalidInput(f"robot j: arrive_j must be a finite time >= t0_j = {t0_j!r}, got {arrive_j!r}")
    parks = model_j.stays and model_j.noise == "time" and sigma_j > 0.0
    if parks and not (isinstance(length_j, (int, float)) and math.isfinite(length_j) and length_j > 0.0):
        raise InvalidInput(f"robot j: length_j must be its path length (> 0) for a robot that stays on the "
                           f"time clock, got {length_j!r}")
    windows = ti._windows_at(p_eps)
    if not model_j.present:
        # j does not exist before its start: nothing to forbid then
        windows = [(max(lo, t0_j), hi) for lo, hi in windows if hi > t0_j]
    if not windows:
        return []
    region = _Induced(ti, windows, (a_j, b_j), sigma_j, t0_j, model_j, p_eps, source)
    if sigma_j == 0.0:
        return [region.box(lo, hi, 0.5 * region.length) for lo, hi in windows]
    boxes = strategy.induced(region, pieces)
    if parks:
        assert length_j is not None
        boxes.extend(_parking_boxes(ti, windows, (a_j, b_j), sigma_j, t0_j, float(length_j), arrive, p_eps, source))
    return boxes


def _argmax_prob(ti: Occupancy) -> tuple[float, float]:
    """Where P_i peaks over all t, and the peak."""
    peak = _peak_of(_Product((ti,)), atol=1e-15, rtol=1e-7)
    assert peak is not None
    return peak.t, peak.p


def _parking_boxes(ti: Occupancy, windows: list[Interval], zone_j: Interval, sigma_j: float, t0_j: float,
                   length_j: float, arrive_j: float, p_eps: float, source: str) -> list[Box]:
    """Thin boxes around j's goal L over T = {t >= arrive_j : sup_{s in
    [s_min, s_j(t)]} P_i(t) P_j(L, s) > p_eps}, s_j(t) = sigma_j sqrt(t -
    t0_j), s_min = s_j(arrive_j): the times at which j, parked at L with the
    drift it arrived with (between that of its earliest arrival and s_j(t),
    since it arrived before t), could conflict with i.

    g(t) = sup_{s in [s_min, s_j(t)]} P_j(L, s) has a closed form (_s_peak)
    and is non-decreasing in t. Where P_i is a constant c (i at rest before
    its start or after its arrival, or i noiseless), T is {t : s_j(t) > s_a}
    when s_min < s_b, (s_a, s_b) the drifts that give P_j(L, s) > p_eps / c
    (_s_range). On [t0_i, t1_i] T is a level set of P_i(t) g(t), found by
    branch and bound (bounds: P_i's rectangle bounds times g at the
    interval's ends)."""
    a_j, b_j = zone_j
    half = 0.5 * (b_j - a_j)
    d = abs(length_j - 0.5 * (a_j + b_j))
    s_min = sigma_j * math.sqrt(arrive_j - t0_j)
    found_lo: list[float] = []
    found_hi: list[float] = []

    def constant(lo: float, hi: float, c: float) -> None:
        if not (lo < hi and c > p_eps):
            return
        drifts = _s_range(d, half, p_eps / c)
        if drifts is not None and s_min < drifts[1]:
            s_a = drifts[0] / sigma_j
            start = max(lo, t0_j + s_a * s_a)
            if start < hi:
                found_lo.append(start)
                found_hi.append(hi)

    dyn_lo: list[Array] = []
    dyn_hi: list[Array] = []
    for w_lo, w_hi in windows:
        lo = max(w_lo, arrive_j)
        if not lo < w_hi:
            continue
        if ti.deterministic:
            constant(lo, w_hi, 1.0)
            continue
        constant(lo, min(w_hi, ti.t0), ti.pre)
        constant(max(lo, ti.t1), w_hi, ti.post)
        d_lo, d_hi = max(lo, ti.t0), min(w_hi, ti.t1)
        if d_lo < d_hi:
            p_lo, p_hi = _dense_partition(ti.breakpoints(), d_lo, d_hi, _INITIAL_PIECES, t0_j)
            dyn_lo.append(p_lo)
            dyn_hi.append(p_hi)
    if dyn_lo:
        a, b = ti.a, ti.b
        dd = np.array([d])

        def g(s_j: Array) -> Array:
            dv = np.broadcast_to(dd, s_j.shape)
            return _prob_d(dv, _s_peak(dv, np.full(s_j.shape, s_min), np.maximum(s_j, s_min), half), half)

        def feat(t: Array) -> Array:
            q, s = ti.eval(t)
            return np.vstack((q, s, drift_std(sigma_j, t, t0_j)))

        def value(x: Array) -> Array:
            return _prob(x[0], x[1], a, b) * g(x[2])

        def upper(x_lo: Array, x_hi: Array) -> Array:
            return _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b) * g(x_hi[2])

        def lower(x_lo: Array, x_hi: Array) -> Array:
            return _prob_lower(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b) * g(x_lo[2])

        for w in _level_set(feat, value, upper, lower, np.concatenate(dyn_lo), np.concatenate(dyn_hi), p_eps,
                            t0_j):
            found_lo.append(w[0])
            found_hi.append(w[1])
    if not found_lo:
        return []
    spans = _merge(np.array(found_lo), np.array(found_hi))
    return [Box(lo, hi, length_j - _PARK_HALF, length_j + _PARK_HALF, kind="robot", source=source)
            for lo, hi in spans]


def _max_half_width(
    ti: Occupancy, parts: list[Interval], p_eps: float, sigma_j: float, t0_j: float, length: float
) -> Array:
    """Certified upper bounds of max h(t) over each part of the active window
    (0 where the region is empty throughout).

    Searched in probability space, so no root of h is needed inside the
    loop: h(t) > H exactly when P_i(t) P_j(c + H, s_j(t)) > p_eps (the region
    at t is the interval (c - h, c + h) and P_j falls with the distance to
    c). With H the best sampled h (widened by the tolerance), an interval
    whose bound of P_i(t) P_j(c + H, t) over its (position, s_i, s_j) box is
    <= p_eps has h <= H throughout and is dropped (P_j at distance H peaks
    over an s range in closed form); the rest are split. A new point that
    beats the level raises H (h there from Newton's method, an upper
    estimate); dropping stays valid as H only grows. The answer is H: at
    most max(_WIDTH_ATOL, _WIDTH_RTOL h) above the largest sampled h.
    """
    half = 0.5 * length
    n = len(parts)
    floor = np.zeros(n)
    los: list[Array] = []
    his: list[Array] = []
    grp: list[Array] = []
    bps = [t0_j, *ti.breakpoints()]
    for g, (p_lo, p_hi) in enumerate(parts):
        if p_lo < t0_j:
            # Before j starts s_j = 0: inside the window h is exactly half.
            floor[g] = half
            p_lo = t0_j
        if p_lo < p_hi:
            a_lo, a_hi = _dense_partition(bps, p_lo, p_hi, _INITIAL_PIECES, t0_j)
            los.append(a_lo)
            his.append(a_hi)
            grp.append(np.full(a_lo.size, g, dtype=np.int64))
    if not los:
        return floor
    lo = np.concatenate(los)
    hi = np.concatenate(his)
    group: NDArray[np.int64] = np.concatenate(grp)
    a, b = ti.a, ti.b
    c_i, half_i = 0.5 * (a + b), 0.5 * (b - a)
    # the second-order bound needs i noisy and allowing it (j stands still, its std growing)
    second_order_i = not ti.deterministic and ti.second_order
    running_i = ti.model.noise == "time" and all(ti.t0 <= p_lo and p_hi <= ti.t1 for p_lo, p_hi in parts)

    def feat(t: Array) -> Array:
        # rows: q_i, s_i, v_i, A_i, s_j
        return np.vstack((*ti.kinematics(t), drift_std(sigma_j, t, t0_j)))

    def widths(x: Array) -> Array:
        p_i = _prob(x[0], x[1], a, b)
        r = np.where(p_i > 0.0, p_eps / p_i, np.inf)
        return _half_width(x[4], r, length)

    def quad(lo: Array, hi: Array, x_lo: Array, x_hi: Array, d: Array) -> Array:
        # P_j at c + d is robot j standing at a fixed point: a second term
        m = lo.size
        zero = np.zeros(m)
        at = half + d
        xl = np.vstack((np.concatenate((x_lo[0], at)), np.concatenate((x_lo[1], x_lo[4])),
                        np.concatenate((x_lo[2], zero)), np.concatenate((x_lo[3], zero))))
        xh = np.vstack((np.concatenate((x_hi[0], at)), np.concatenate((x_hi[1], x_hi[4])),
                        np.concatenate((x_hi[2], zero)), np.concatenate((x_hi[3], zero))))
        cs = np.concatenate((np.full(m, c_i), np.full(m, half)))
        hs = np.concatenate((np.full(m, half_i), np.full(m, half)))
        # i on its own clock; j's std grows with the time since its start
        clock: Clock
        if running_i:
            # every part lies where i's elapsed-time clock runs: tau = t - t0 for both
            t0s = np.concatenate((np.full(m, ti.t0), np.full(m, t0_j)))
            clock = (rep(lo, 2) - t0s, rep(hi, 2) - t0s, 1.0, 1.0, None, None)
        else:
            tau_lo, tau_hi, g_lo, g_hi, k_lo, k_hi = ti.clock_over(lo, hi, xl[:, :m], xh[:, :m])
            one = np.ones(m)
            clock = (np.concatenate((tau_lo, lo - t0_j)), np.concatenate((tau_hi, hi - t0_j)),
                     np.concatenate((np.broadcast_to(g_lo, m), one)), np.concatenate((np.broadcast_to(g_hi, m), one)),
                     None if k_lo is None else np.concatenate((k_lo, zero)),
                     None if k_hi is None else np.concatenate((k_hi, zero)))
        curv = _log_curvature_lower(cs - hs, cs + hs, xl, xh, clock).reshape(2, m).sum(axis=0)
        ends = np.log(_prob_d(np.abs(np.concatenate((xl[0], xh[0])) - rep(cs, 2)), np.concatenate((xl[1], xh[1])), rep(hs, 2)))
        g = ends.reshape(2, 2, m).sum(axis=1)
        return _quadratic_upper(lo, hi, g[0], g[1], curv)

    best = np.zeros(n)

    def absorb(t: Array, x: Array, g: NDArray[np.int64]) -> None:
        fin = np.isfinite(t)
        if not fin.all():
            x, g = x[:, fin], g[fin]
        if g.size:
            np.maximum.at(best, g, widths(x))

    def level_h() -> Array:
        out: Array = np.where(best > 0.0, best + np.maximum(_WIDTH_ATOL, _WIDTH_RTOL * best), 0.0)
        return out

    m0 = lo.size
    x_both = feat(np.concatenate((lo, hi)))
    x_lo, x_hi = x_both[:, :m0], x_both[:, m0:]
    absorb(np.concatenate((lo, hi)), x_both, rep(group, 2))
    h_lvl = level_h()
    extra = np.zeros(n)
    for lvl in range(_MAX_LEVELS):
        ub_i = _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)
        d = h_lvl[group]
        ub = ub_i * _prob_d(d, _s_peak(d, x_lo[4], x_hi[4], half), half)
        live = ub > p_eps
        if second_order_i and lvl > 0 and live.any():
            idx = np.flatnonzero(live)
            ub[idx] = np.fmin(ub[idx], quad(lo[idx], hi[idx], x_lo[:, idx], x_hi[:, idx], d[idx]))
            live = ub > p_eps
        tiny = np.isfinite(hi) & (hi - lo <= _T_EPS * (1.0 + np.abs(lo)))
        stuck = live & tiny
        if stuck.any():
            # cannot be split further: take the rectangle bound of h there
            r = np.where(ub_i[stuck] > 0.0, p_eps / ub_i[stuck], np.inf)
            np.maximum.at(extra, group[stuck], _half_width_upper(x_lo[4, stuck], x_hi[4, stuck], r, length))
            live &= ~tiny
        if not live.any():
            break
        lo, hi, group, x_lo, x_hi = lo[live], hi[live], group[live], x_lo[:, live], x_hi[:, live]
        lo, hi, x_lo, x_hi, new_t, x_new = _split(lo, hi, x_lo, x_hi, feat, t0_j, _WIDTH_PARTS)
        g_new = rep(group, _WIDTH_PARTS - 1)
        group = rep(group, _WIDTH_PARTS)
        # only points beyond the current level can raise it
        d = h_lvl[g_new]
        beyond = _prob(x_new[0], x_new[1], a, b) * _prob_d(d, x_new[4], half) > p_eps
        if beyond.any():
            absorb(new_t[beyond], x_new[:, beyond], g_new[beyond])
            h_lvl = level_h()
    else:
        log.warning("half-width search stopped at %d levels with %d live intervals", _MAX_LEVELS, lo.size)
        r = p_eps / np.maximum(_prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b), 1e-300)
        np.maximum.at(extra, group, _half_width_upper(x_lo[4], x_hi[4], r, length))
    return np.maximum(np.maximum(h_lvl, extra), floor)




@quiet
def exact_forbidden(
    tr_i: Trajectory,
    sigma_i: float,
    zone_i: Interval,
    zone_j: Interval,
    sigma_j: float,
    t0_j: float,
    p_eps: float,
    t_grid: ArrayLike,
    q_grid: ArrayLike,
    *,
    model_i: RobotModel = PAPER,
    model_j: RobotModel = PAPER,
) -> NDArray[np.bool_]:
    """Brute-force mask [len(t_grid), len(q_grid)] of the exact region
    {(t, q) : P_i(t) * P_j(q; t) > p_eps} in robot j's plane (tests, plots).

    P_j(q; t) uses j's drift at (t, q): sigma_j sqrt(max(q, 0)) on the
    distance clock, sigma_j sqrt(max(t - t0_j, 0)) on the time clock (j not
    yet arrived; a staying j parked at its goal with a smaller drift is the
    line q = L, which a grid does not show). Times before t0_j are left out
    for a j absent then."""
    tt = np.asarray(t_grid, dtype=float)
    qq = np.asarray(q_grid, dtype=float)
    p_i = zone_probability(tr_i, sigma_i, zone_i, tt, model=model_i)[:, None]
    if model_j.noise == "distance":
        s_j = (sigma_j * np.sqrt(np.maximum(qq, 0.0)))[None, :]
    else:
        s_j = drift_std(sigma_j, tt, t0_j)[:, None]
    p_j = prob_inside(qq[None, :], s_j, zone_j[0], zone_j[1])
    out: NDArray[np.bool_] = p_i * p_j > p_eps
    if not model_j.present:
        out &= (tt >= t0_j)[:, None]
    return out
