"""The region one robot's plan forbids to another (the paper's eq. 12-15).

Given robot i's plan, robot j must not plan to be where the pointwise
conflict probability would exceed p_eps: the exact region in j's path-time
plane is {(t, q) : P_i(t) P_j(q, t) > p_eps}. At each t it is an interval
(c - h(t), c + h(t)) around the centre c of j's zone, where P_j(c +- h, t) =
p_eps / P_i(t), empty where even the centre is below; it exists only while
P_i(t) > p_eps (i's active windows, Occupancy.windows). Covers (covers.py)
turn it into boxes.

Half-widths are searched in probability space: h(t) > H exactly when
P_i(t) P_j(c + H, t) > p_eps, so the branch and bound needs a root of h only
at new candidates (from Newton's method on the concave log P, which stays
above the root). Its bounds are the rectangle bounds of both factors and,
from the first split on and when i's occupancy allows it, the second-order
bound of pairs.py (j at distance H from its centre is a robot standing at a
fixed point).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInput
from ..model import Box, Cover, Interval, Trajectory
from ._arrays import Array, quiet, rep
from .bnb import _INITIAL_PIECES, _MAX_LEVELS, _T_EPS, _dense_partition, _split
from .covers import _WIDTH_ATOL, _WIDTH_RTOL, _check_common, _join_equal
from .gaussian import (
    _half_width,
    _half_width_upper,
    _log_curvature_lower,
    _prob,
    _prob_d,
    _prob_upper,
    _quadratic_upper,
    _s_peak,
    drift_std,
    prob_inside,
    region_half_width,
)
from .occupancy import Occupancy, OccupancyCache, occupancy_of
from .pairs import _peak_of, zone_probability

__all__ = ["exact_forbidden", "induced_region_cover"]

log = logging.getLogger(__name__)

#: Pieces per split in the half-width search.
_WIDTH_PARTS = 16


class _Induced:
    """The region robot i's plan forbids to robot j (covers.InducedRegion)."""

    def __init__(self, ti: Occupancy, windows: list[Interval], zone_j: Interval, sigma_j: float, t0_j: float,
                 p_eps: float, source: str) -> None:
        self.ti, self.windows = ti, windows
        self.sigma_j, self.t0_j, self.p_eps, self.source = sigma_j, t0_j, p_eps, source
        self.length = zone_j[1] - zone_j[0]
        self.centre = 0.5 * (zone_j[0] + zone_j[1])

    def box(self, t_lo: float, t_hi: float, h: float) -> Box:
        return Box(t_lo, t_hi, self.centre - h, self.centre + h, kind="robot", source=self.source)

    def boxes(self, parts: list[Interval]) -> list[Box]:
        hs = _max_half_width(self.ti, parts, self.p_eps, self.sigma_j, self.t0_j, self.length)
        return _join_equal([self.box(p[0], p[1], float(h)) for p, h in zip(parts, hs) if h > 0.0])

    def peak_box(self) -> list[Box]:
        t_d, t_u = self.windows[0][0], self.windows[-1][1]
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
    cache: OccupancyCache | None = None,
) -> list[Box]:
    """Boxes in robot j's path-time plane covering where j must not plan to be,
    given robot i's plan (paper eq. 12-15).

    tr_i, sigma_i, zone_i: robot i's plan, noise (m/sqrt(s)) and zone on its path.
    zone_j, sigma_j, t0_j: robot j's zone on its own path, noise and start time.
    p_eps: bound on the pointwise conflict probability, in (0, 1).
    cover: ``paper`` the text's rectangle: time window from the smallest to the
        largest root of P_i = p_eps (eq. 13), half-width from the single
        instant where P_i peaks, with s_j at that instant (eq. 14-15); not
        always a cover. ``safe`` one box per connected piece of the active
        window {P_i > p_eps}, half-width a certified maximum of h(t) over the
        piece. ``tight`` each piece cut into ``pieces`` equal parts, each with
        its own certified maximum (an unbounded piece is not cut).
    pieces: number of parts per piece for ``tight``.
    source: robot i's id, stored in the boxes (kind is "robot").
    cache: reuse i's occupancy built before (a coordinator's); default none.

    Boxes never contain empty parts; the list is empty when P_i never exceeds
    p_eps. With sigma_j = 0 the region is the zone during the window; with
    sigma_i = 0 the window is exactly the time i is in its open zone. A box
    may reach t = +-inf (i waits in its zone forever with sigma_i = 0).
    """
    strategy = _check_common(sigma_j, p_eps, cover, pieces, who="robot j: ")
    ti = occupancy_of(tr_i, sigma_i, zone_i, cache=cache, who="robot i: ")
    a_j, b_j = float(zone_j[0]), float(zone_j[1])
    if not (math.isfinite(a_j) and math.isfinite(b_j) and a_j < b_j):
        raise InvalidInput(f"robot j: zone must be a finite interval with a < b, got {zone_j!r}")
    if not math.isfinite(t0_j):
        raise InvalidInput(f"robot j: t0 must be finite, got {t0_j!r}")
    windows = ti._windows_at(p_eps)
    if not windows:
        return []
    region = _Induced(ti, windows, (a_j, b_j), sigma_j, t0_j, p_eps, source)
    if sigma_j == 0.0:
        return [region.box(lo, hi, 0.5 * region.length) for lo, hi in windows]
    return strategy.induced(region, pieces)


def _argmax_prob(ti: Occupancy) -> tuple[float, float]:
    """Where P_i peaks over all t, and the peak."""
    peak = _peak_of((ti,), atol=1e-15, rtol=1e-7)
    assert peak is not None
    return peak.t, peak.p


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
    t0_i = ti.t0
    # the second-order bound needs i noisy and on the elapsed-time clock (j is: it stands still)
    second_order_i = not ti.deterministic and ti.second_order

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
        t0s = np.concatenate((np.full(m, t0_i), np.full(m, t0_j)))
        curv = _log_curvature_lower(cs - hs, cs + hs, t0s, rep(lo, 2), rep(hi, 2), xl, xh).reshape(2, m).sum(axis=0)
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
) -> NDArray[np.bool_]:
    """Brute-force mask [len(t_grid), len(q_grid)] of the exact region
    {(t, q) : P_i(t) * P_j(q, t) > p_eps} in robot j's plane (tests, plots)."""
    tt = np.asarray(t_grid, dtype=float)
    qq = np.asarray(q_grid, dtype=float)
    p_i = zone_probability(tr_i, sigma_i, zone_i, tt)[:, None]
    s_j = drift_std(sigma_j, tt, t0_j)[:, None]
    p_j = prob_inside(qq[None, :], s_j, zone_j[0], zone_j[1])
    out: NDArray[np.bool_] = p_i * p_j > p_eps
    return out
