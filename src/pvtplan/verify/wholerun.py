"""Whole-run risk, evaluated a second way (docs/model.md section 7).

:mod:`pvtplan.risk.wholerun` certifies the whole-run bound with a coarse,
fast construction (cell envelopes, a few splits, a partition placed where
the sum gathers its mass); this module evaluates the same bound again by
brute force, sharing no code with it, from the plan's data and
docs/model.md alone. For one zone, with robot x passing first and e second,

    P(conflict in the zone during the run) <= P(T_e < L_x)
        <= F(s_0) + sum_k (F(s_k+1) - F(s_k)) G(s_k) + (1 - F(s_K)) G(s_K),

F^ >= F(s) = P(T_e < s) (e past its zone entry before s), G^ >= G(s) =
P(L_x > s) (x short of its zone exit at some time after s), on a dense
uniform partition. In the noise clock tau the executed position is
p + sigma W(tau):

- F: e's boundary for W is beta = (a_e - p_e)/sigma, falling as e advances.
  Any line below it over [tau_c, tau_s] bounds the crossings there by the
  Bachelier-Levy formula; here the line through (tau_s, beta_s) with the
  least chord slope back to tau_c, found exactly segment by segment (the
  average speed over [u, s] is extreme at a segment end or where the speed
  equals it, a quadratic), and the crossings before tau_c bounded the same
  way, recursively over every tenth point. On the distance clock the
  boundary is that line exactly.
- G: the mirror problem forward from s, V = -W against (p_x - b_x)/sigma
  rising: the line rising with the least forward chord slope (infinite
  horizon, Gaussian start) or the reflection principle up to the end of the
  window; a robot that leaves is gone at its arrival, one that stays keeps
  P(X(t1) < b_x) for ever.

Following zones (a headway band (d, c)): the gap X_b - X_a - d is its plan
plus a Brownian motion on the clock sigma_a^2 tau_a + sigma_b^2 tau_b; its
entry into (-c, c) within the window where both can be in their zones is
bounded by the reflection principle at the least distance over each stretch
of a dense partition, with splits (the crossings on each stretch bounded
separately); the crossing factors cover the times outside the window.

The tests compare this value with risk's (they should agree within small
factors) and both with Monte Carlo (neither may fall below it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import log_ndtr, ndtr

from ..model import Interval
from .analytic import BandLike, FloatArray, Track

#: Standard deviations that bound each window.
_Z = 8.0
#: Partition points per window.
_POINTS = 160
#: Every this many points is a split point of the recursions.
_SPLIT_EVERY = 8


@dataclass(frozen=True)
class ZoneRun:
    """One zone's whole-run bound as verify evaluates it.

    value: the bound (of P(T_e < L_x) for the better order, or of the
        band's passage for a following zone);
    first: the robot that order takes to pass first (None: neither order
        gives less than 1, or the band's bound is used).
    kind: ``"crossing"`` or ``"band"``.
    """

    value: float
    first: str | None
    kind: str = "crossing"


# --------------------------------------------------------------------------- Gaussian formulas


def _upper_tail(z: FloatArray) -> FloatArray:
    return np.asarray(ndtr(-z), dtype=float)


def _line_cross(x: FloatArray, m: FloatArray, t: FloatArray) -> FloatArray:
    """P(W crosses x + m (t - theta) for some theta in [0, t]), W from 0:
    Phi(-x/sqrt t) + exp(2 m (x + m t)) Phi(-(x + 2 m t)/sqrt t); 1 when the
    line starts at or below 0."""
    with np.errstate(all="ignore"):
        sq = np.sqrt(t)
        val = _upper_tail(x / sq) + np.exp(2.0 * m * (x + m * t) + log_ndtr(-(x + 2.0 * m * t) / sq))
        val = np.where(x + m * t > 0.0, np.minimum(val, 1.0), 1.0)
        val = np.where(t > 0.0, val, (x <= 0.0).astype(float))
    return np.asarray(np.where(np.isfinite(val), val, 1.0), dtype=float)


def _line_after(d: FloatArray, m: FloatArray, th: FloatArray) -> FloatArray:
    """P(V crosses d + m (u - th) for some u >= th), V from 0, m > 0:
    Phi(-d/sqrt th) + E[exp(-2 m (d - V(th))); V(th) < d]."""
    with np.errstate(all="ignore"):
        sq = np.sqrt(th)
        val = _upper_tail(d / sq) + np.exp(-2.0 * m * d + 2.0 * m * m * th + log_ndtr((d - 2.0 * m * th) / sq))
        val = np.where(th > 0.0, val, np.exp(-2.0 * m * np.maximum(d, 0.0)))
        val = np.where(m > 0.0, np.minimum(val, 1.0), 1.0)
    return np.asarray(np.where(np.isfinite(val), val, 1.0), dtype=float)


def _reflection(x: FloatArray, t: FloatArray) -> FloatArray:
    """P(max of W over [0, t] >= x) = 2 Phi(-x/sqrt t) (1 for x <= 0)."""
    with np.errstate(all="ignore"):
        val = np.where(t > 0.0, 2.0 * _upper_tail(x / np.sqrt(np.where(t > 0.0, t, 1.0))), 0.0)
    return np.asarray(np.where(x > 0.0, np.minimum(val, 1.0), 1.0), dtype=float)


# --------------------------------------------------------------------------- the plan


def _first_reach(track: Track, x: float) -> float:
    """The first time the planned position reaches x (-inf: standing there
    before the start; inf: never)."""
    if x <= 0.0:
        return -math.inf
    for g in track.traj.segments:
        if g.p_end >= x:
            if abs(g.a) * g.dt <= 1e-12 * max(abs(g.v), 1e-300):
                return g.t + (x - g.p) / g.v if g.v > 0 else g.t
            tau = (-g.v + math.sqrt(max(g.v * g.v + 2.0 * g.a * (x - g.p), 0.0))) / g.a
            return g.t + min(max(tau, 0.0), g.dt)
    return math.inf


def _span(track: Track, level: float) -> Interval:
    """Times within [t_start, arrival] around the planned passage of ``level``
    where the drift can matter (_Z standard deviations)."""
    t0, t1 = track.traj.t_start, track.traj.arrival_time

    def sd(t: float) -> float:
        return float(track.drift_sd(np.array([t]))[0])

    hi = min(t1, _first_reach(track, level + _Z * sd(t1)))
    hi = min(hi, _first_reach(track, level + _Z * sd(hi)))
    lo = max(t0, _first_reach(track, level - _Z * sd(hi)))
    return (min(lo, hi), hi)


def _chord_min(track: Track, u_lo: FloatArray, u_hi: FloatArray, s: FloatArray) -> FloatArray:
    """For each k, the least average speed between s_k and any u in
    [u_lo_k, u_hi_k] (s_k at one end of it), exactly: on each segment the
    average (p(u) - p(s))/(u - s) is extreme at the segment's ends or where
    the speed equals it, a quadratic in u."""
    segs = track.traj.segments
    g_t = np.array([g.t for g in segs])[None, :]
    g_end = np.array([g.t_end for g in segs])[None, :]
    g_p = np.array([g.p for g in segs])[None, :]
    g_v = np.array([g.v for g in segs])[None, :]
    g_a = np.array([g.a for g in segs])[None, :]
    sk = s[:, None]
    ps = track.position(s)[:, None]
    lo = np.maximum(g_t, u_lo[:, None])
    hi = np.minimum(g_end, u_hi[:, None])
    live = lo < hi
    # p(s) - p(u) = v(u) (s - u), u = g.t + w: (a/2) w^2 - a S w + (D - v0 S) = 0
    big_s, big_d = sk - g_t, ps - g_p
    with np.errstate(all="ignore"):
        disc = big_s * big_s - 2.0 * (big_d - g_v * big_s) / g_a
        root = np.sqrt(np.where((g_a != 0.0) & (disc >= 0.0), disc, np.nan))
    cands = [lo, hi, g_t + big_s - root, g_t + big_s + root]
    best = np.full(s.size, np.inf)
    _p, v_s, _acc = track.traj.at(s)
    for u in cands:
        ok = live & np.isfinite(u) & (u >= lo) & (u <= hi)
        uu = np.where(ok, u, sk)
        w = np.clip(uu - g_t, 0.0, g_end - g_t)
        pu = g_p + w * (g_v + 0.5 * g_a * w)
        with np.errstate(all="ignore"):
            avg = (pu - ps) / (uu - sk)
        near = np.abs(uu - sk) <= 1e-12 * np.maximum(1.0, np.abs(sk))
        avg = np.where(near, v_s[:, None], avg)
        avg = np.where(ok & np.isfinite(avg), avg, np.inf)
        best = np.minimum(best, np.min(avg, axis=1))
    return np.asarray(best, dtype=float)


def entry_bound(track: Track, zone: Interval, times: ArrayLike, tol: float = 1e-6) -> FloatArray:
    """F^(s) >= P(T < s) at ``times`` (sorted), T the first time the executed
    robot is past the zone's entry a while it exists; non-decreasing."""
    s = np.asarray(times, dtype=float)
    a = float(zone[0])
    r, tr = track.robot, track.traj
    t0, t1 = tr.t_start, tr.arrival_time
    present = r.at_start == "present"
    if track.sigma == 0.0:
        t_in = _first_reach(track, a + tol) if a + tol >= 0.0 else -math.inf
        t_in = max(t_in, -math.inf if present else t0)
        return np.asarray((s > t_in).astype(float), dtype=float)
    if present and a + tol < 0.0:
        return np.ones(s.size)
    if a < 0.0:
        return np.asarray((s > t0).astype(float), dtype=float)
    sig = track.sigma
    out = np.zeros(s.size)
    run = (s > t0) & (s <= t1)
    th = track.clock(s)
    beta = (a - track.position(s)) / sig
    if r.noise == "distance":
        out[run] = _line_cross(beta[run], np.full(int(run.sum()), 1.0 / sig), th[run])
    else:
        lo, _hi = _span(track, a)
        out[run] = _time_entry(track, a, lo, s[run])
    if (s > t1).any():
        end = entry_bound(track, zone, np.array([t1]), tol)[0]
        out[s > t1] = end
    return np.asarray(np.minimum.accumulate(out[::-1])[::-1], dtype=float)


def _time_entry(track: Track, a: float, lo: float, s: FloatArray) -> FloatArray:
    """F^ on the time clock: a recursion over the sorted times, split at every
    _SPLIT_EVERY-th of them (and at lo, where the reflection bound starts)."""
    sig, t0 = track.sigma, track.traj.t_start
    start = max(lo, t0)
    beta = (a - track.position(s)) / sig
    th = s - t0
    refl = _reflection(beta, th)
    late = s > start
    out = refl.copy()
    if not late.any():
        return out
    beta0 = (a - float(track.position(np.array([start]))[0])) / sig
    f0 = float(_reflection(np.array([beta0]), np.array([start - t0]))[0])
    idx = np.flatnonzero(late)
    anchors = [(start, -1)] + [(float(s[k]), int(k)) for n, k in enumerate(idx) if n % _SPLIT_EVERY == 0]
    # candidates per anchor: the line through (tau_k, beta_k) at the least chord slope back to the anchor
    # (all anchors in one call: each (anchor, time) is its own element)
    cand = np.full((len(anchors), s.size), np.inf)
    rows, cols = np.nonzero(late[None, :] & (s[None, :] > np.array([tc for tc, _k in anchors])[:, None]))
    if rows.size:
        tcs = np.array([anchors[r][0] for r in rows])
        m = _chord_min(track, tcs, s[cols], s[cols]) / sig
        cand[rows, cols] = _line_cross(beta[cols], m, th[cols])
    return _recurse(out, idx, anchors, cand, f0)


def _recurse(out: FloatArray, order: ArrayLike, anchors: list[tuple[float, int]], cand: FloatArray,
             start: float) -> FloatArray:
    """The split recursion: in ``order``, each point's value is the least over
    the anchors of the anchor's value (``start`` for the first, index -1)
    plus the point's candidate from it, capped at 1; an anchor not reached
    yet counts as infinite."""
    vals = np.full(len(anchors), math.inf)
    vals[0] = start
    row_of = {kk: row for row, (_tc, kk) in enumerate(anchors) if kk >= 0}
    for k in np.asarray(order, dtype=int):
        fk = min(1.0, float(np.min(vals + cand[:, k])))
        out[k] = fk
        row = row_of.get(int(k))
        if row is not None:
            vals[row] = fk
    return out


def exit_bound(track: Track, zone: Interval, times: ArrayLike, tol: float = 1e-6) -> FloatArray:
    """G^(s) >= P(L > s) at ``times`` (sorted), L the last time the executed
    robot is short of the zone's exit b while it exists; non-increasing."""
    s = np.asarray(times, dtype=float)
    b = float(zone[1])
    r, tr = track.robot, track.traj
    t0, t1, length = tr.t_start, tr.arrival_time, tr.path_length
    stays = r.at_goal == "stay"
    if track.sigma == 0.0:
        t_out = _first_reach(track, b - tol)
        if t_out == math.inf:
            t_out = math.inf if stays else t1
        return np.asarray((s < t_out).astype(float), dtype=float)
    sig = track.sigma
    th_end = float(track.clock(np.array([t1]))[0])
    end_short = float(ndtr((b - length) / (sig * math.sqrt(th_end)))) if th_end > 0 else float(length < b)
    out = np.ones(s.size)
    out[s > t1] = end_short if stays else 0.0
    run = (s >= t0) & (s <= t1)
    th = track.clock(s[run])
    delta = (track.position(s[run]) - b) / sig
    if r.noise == "distance":
        out[run] = np.minimum(_line_after(delta, np.full(delta.size, 1.0 / sig), th),
                              _reflection(delta, np.full(delta.size, th_end)))
    else:
        out[run] = _time_exit(track, b, s[run], end_short)
    return np.asarray(np.minimum.accumulate(out), dtype=float)


def _time_exit(track: Track, b: float, s: FloatArray, end_short: float) -> FloatArray:
    """G^ on the time clock: a recursion backward from the arrival, split at
    every _SPLIT_EVERY-th time."""
    sig, t0, t1 = track.sigma, track.traj.t_start, track.traj.arrival_time
    lo, _hi = _span(track, b)
    out = np.ones(s.size)
    late = s >= lo
    if not late.any():
        return out
    delta = (track.position(s) - b) / sig
    th = s - t0
    idx = np.flatnonzero(late)
    anchors = [(t1, -1)] + [(float(s[k]), int(k)) for n, k in enumerate(idx[::-1]) if n % _SPLIT_EVERY == 0]
    cand = np.full((len(anchors), s.size), np.inf)
    rows, cols = np.nonzero(late[None, :] & (s[None, :] < np.array([tc for tc, _k in anchors])[:, None]))
    if rows.size:
        tcs = np.array([anchors[r][0] for r in rows])
        sb = s[cols]
        # the crossings in [s, t_c]: a line through the start rising at the
        # least forward chord slope (infinite horizon), or the reflection up to t_c
        m = _chord_min(track, sb, tcs, sb) / sig
        cand[rows, cols] = np.minimum(_line_after(delta[cols], m, th[cols]), _reflection(delta[cols], tcs - t0))
    # after the arrival nothing more (the crossing at t1 itself is in the window)
    return _recurse(out, idx[::-1], anchors, cand, 0.0)


# --------------------------------------------------------------------------- one zone


def _abel(f: FloatArray, g: FloatArray) -> float:
    val = float(f[0] + np.sum(np.diff(f) * g[:-1]) + (1.0 - f[-1]) * g[-1])
    return min(max(val, 0.0), 1.0)


def order_value(x: Track, zone_x: Interval, e: Track, zone_e: Interval, tol: float = 1e-6) -> float:
    """The bound of P(T_e < L_x) (x planned first) on a dense partition of
    both windows."""
    # both robots' starts and arrivals, and just after x's arrival: a robot
    # that leaves is gone then, so G drops from P(X(t1) < b) to 0 at once
    t1 = x.traj.arrival_time
    ends = [x.traj.t_start, t1, t1 + 1e-9 * max(1.0, abs(t1)), e.traj.t_start, e.traj.arrival_time]
    parts = [_dense(x, zone_x[1]), _dense(e, zone_e[0]), np.array(ends)]
    if x.sigma == 0.0:
        parts.append(np.array([_first_reach(x, zone_x[1] - tol)]))
    if e.sigma == 0.0:
        parts.append(np.array([_first_reach(e, zone_e[0] + tol)]))
    pts = np.unique(np.concatenate(parts))
    pts = pts[np.isfinite(pts)]
    if pts.size == 0:
        pts = np.array([x.traj.t_start])
    return _abel(entry_bound(e, zone_e, pts, tol), exit_bound(x, zone_x, pts, tol))


def _dense(track: Track, level: float) -> FloatArray:
    """_POINTS times over the span where the drift matters around ``level``
    (none without drift, or when the span is not finite)."""
    lo, hi = _span(track, level)
    if track.sigma == 0.0 or not (math.isfinite(lo) and math.isfinite(hi)):
        return np.zeros(0)
    return np.linspace(lo, hi, _POINTS)


def _planned_exit(track: Track, b: float) -> float:
    t = _first_reach(track, b)
    if t == math.inf and track.robot.at_goal != "stay":
        return track.traj.arrival_time
    return t


def zone_run(a: Track, zone_a: Interval, b: Track, zone_b: Interval, band: BandLike | None = None,
             tol: float = 1e-6) -> ZoneRun:
    """One zone's whole-run bound: the smaller of the two orders' (the planned
    one, and the other when the first leaves room), and for a following zone
    the band's when smaller."""
    a_first = _planned_exit(a, zone_a[1]) <= _planned_exit(b, zone_b[1])
    x, zx, e, ze = (a, zone_a, b, zone_b) if a_first else (b, zone_b, a, zone_a)
    value = order_value(x, zx, e, ze, tol)
    first: str | None = x.id
    if value > 0.25:
        other = order_value(e, ze, x, zx, tol)
        if other < value:
            value, first = other, e.id
    if value >= 1.0:
        first = None
    run = ZoneRun(value, first)
    if band is not None and value > 0.0:
        gap = band_value(a, zone_a, b, zone_b, band, tol)
        if gap < value:
            run = ZoneRun(gap, None, "band")
    return run


# --------------------------------------------------------------------------- following zones


def _existence(track: Track) -> Interval:
    r, tr = track.robot, track.traj
    return (-math.inf if r.at_start == "present" else tr.t_start, math.inf if r.at_goal == "stay" else tr.arrival_time)


def band_value(a: Track, zone_a: Interval, b: Track, zone_b: Interval, band: BandLike, tol: float = 1e-6) -> float:
    """Bound of the chance that the gap X_b - X_a - offset enters (-half, half)
    within the window where both can be in their zones, plus the chances of
    a conflict outside it; 1 when the planned gap enters the band there."""
    (ael, _), (bel, _) = _span(a, zone_a[0]), _span(b, zone_b[0])
    (_, axh), (_, bxh) = _span(a, zone_a[1]), _span(b, zone_b[1])
    ex_a, ex_b = _existence(a), _existence(b)
    lo, hi = max(ael, bel, ex_a[0], ex_b[0]), min(axh, bxh, ex_a[1], ex_b[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return 1.0
    at_lo, at_hi = np.array([lo]), np.array([hi])
    outside = (min(float(entry_bound(a, zone_a, at_lo, tol)[0]), float(entry_bound(b, zone_b, at_lo, tol)[0]))
               + min(float(exit_bound(a, zone_a, at_hi, tol)[0]), float(exit_bound(b, zone_b, at_hi, tol)[0])))
    if outside >= 1.0:
        return 1.0
    pts = np.unique(np.concatenate((np.linspace(lo, hi, 4 * _POINTS), a.breakpoints(), b.breakpoints())))
    pts = pts[(pts >= lo) & (pts <= hi)]
    # the planned gap's least distance to the band per stretch between points:
    # the ends, and the vertex of the parabola (both motions are one
    # parabola between breakpoints)
    def mu_fn(t: FloatArray) -> FloatArray:
        return np.asarray(b.position(t) - a.position(t) - float(band.offset), dtype=float)

    mid = 0.5 * (pts[:-1] + pts[1:])
    mu_e = mu_fn(pts)
    mu_m = mu_fn(mid)
    # vertex from three points of the parabola on each stretch
    with np.errstate(all="ignore"):
        h = pts[1:] - pts[:-1]
        curv = (mu_e[:-1] - 2.0 * mu_m + mu_e[1:]) / (0.25 * h * h)  # mu''
        slope0 = (mu_m - mu_e[:-1]) / (0.5 * h) - 0.25 * curv * h
        tv = np.where(curv != 0.0, -slope0 / curv, -1.0)
        vert = np.where((tv > 0) & (tv < h), mu_e[:-1] + slope0 * tv + 0.5 * curv * tv * tv, mu_e[:-1])
    c = float(band.half)
    hi_mu = np.fmax(np.fmax(mu_e[:-1], mu_e[1:]), vert)
    lo_mu = np.fmin(np.fmin(mu_e[:-1], mu_e[1:]), vert)
    if float(np.max(hi_mu)) <= -c:
        dist = -c - hi_mu  # b behind: the gap's noise must rise by this
    elif float(np.min(lo_mu)) >= c:
        dist = lo_mu - c
    else:
        return 1.0
    kappa = a.sigma ** 2 * a.clock(pts) + b.sigma ** 2 * b.clock(pts)
    # reflection on each run of _SPLIT_EVERY stretches, at its least distance,
    # by the clock at its end; a union over the runs
    total = 0.0
    for k in range(0, dist.size, _SPLIT_EVERY):
        d = float(np.min(dist[k: k + _SPLIT_EVERY]))
        kap = float(kappa[min(k + _SPLIT_EVERY, kappa.size - 1)])
        total += float(_reflection(np.array([d]), np.array([kap]))[0]) if kap > 0 else float(d <= 0.0)
    whole = float(_reflection(np.array([float(np.min(dist))]), np.array([float(kappa[-1])]))[0]) \
        if kappa[-1] > 0 else float(np.min(dist) <= 0.0)
    return min(1.0, outside + min(total, whole))


__all__ = ["ZoneRun", "band_value", "entry_bound", "exit_bound", "order_value", "zone_run"]
