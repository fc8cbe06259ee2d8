"""Whole-run risk: certified upper bounds of the chance that a pair conflicts at
some time during the run (docs/model.md, section 7, is the specification).

The paper bounds each pair's conflict probability at each instant; the chance
that something goes wrong during the run is the probability of the union over
all instants, which is larger. This module bounds that union.

One zone, one order. Write X(t) = p(t) + sigma W(tau(t)) (docs/model.md 3)
and, for the zone, T_e = inf{t : X_e(t) > a_e} (robot e's first arrival past
its zone entry, while it exists) and L_x = sup{t : X_x(t) < b_x} (robot x's
last time before its zone exit, while it exists). A conflict at t needs both
inside, so T_e < t < L_x: whichever robot is called x (the one planned to
pass first) and e,

    P(conflict in the zone during the run) <= P(T_e < L_x).

The robots are independent. On a time partition s_0 < ... < s_K, with
F(s) = P(T_e < s) and G(s) = P(L_x > s), T_e in [s_k, s_k+1) forces
L_x > s_k, so

    P(T_e < L_x) <= F(s_0) + sum_k (F(s_k+1) - F(s_k)) G(s_k) + (1 - F(s_K)) G(s_K).

By Abel summation the right side is sum_k F(s_k) (G(s_k-1) - G(s_k)) +
G(s_K) with non-negative weights, so it only grows when F and G are
replaced by upper bounds F^ >= F (made non-decreasing) and G^ >= G (made
non-increasing): that is the certified bound (:func:`zone_bound` takes the
smaller of the two orders, so it needs no planned order; when the planned
occupancies overlap both are near 1).

First passages in the noise clock. tau is non-decreasing, so "X_e crosses a_e
by time s" is "W crosses the boundary beta(theta) = (a_e - p_e)/sigma_e by
clock theta = tau_e(s)", a boundary that falls as the robot advances.
:func:`_bl` is the Bachelier-Levy formula for a line: P(exists theta <= T :
W(theta) >= x + m (T - theta)) = Phi(-x/sqrt T) + exp(2 m (x + m T))
Phi(-(x + 2 m T)/sqrt T). Any line below the boundary on [theta_c, theta_k]
bounds the crossings there; the line through (theta_k, beta_k) whose slope is
a certified lower bound of every chord slope of beta back to theta_c (from
each cell's end values and its least speed) lies below it, and the crossings
before theta_c are bounded recursively (a union over [0, theta_c] and
[theta_c, theta_k], the best split kept). On the distance clock the boundary
is a line exactly, (a_e - theta)/sigma, so F is exact. With slope 0 the
formula is the reflection principle, 2 Phi(-x/sqrt T): F^ never exceeds
twice the chance of being past the entry at s itself.

G is the mirror problem from s on: V = -W must cross delta(theta) =
(p_x - b_x)/sigma_x in [tau_x(s), end], V(tau_x(s)) ~ N(0, tau_x(s)). A line
through (theta_s, delta_s) rising with the least forward chord slope m lies
below delta; over an infinite horizon its crossing has the closed form
Phi(-d/sqrt th) + exp(-2 m d + 2 m^2 th) Phi((d - 2 m th)/sqrt th)
(:func:`_gline`); over a finite one the reflection principle gives
2 Phi(-delta_s/sqrt theta_end). A leaving robot is gone after its arrival
(G = 0), a parked one stands still with its drift frozen: G is the constant
P(X(t1) < b_x) from then on, so a goal inside the zone makes the whole of
e's later arrival count.

Following zones (headway band (d, c)): the gap D = X_j - X_i - d is
p_j - p_i - d plus a Brownian motion on the clock kappa = sigma_i^2 tau_i +
sigma_j^2 tau_j (independent increments, variance kappa), so a follower kept
below the band (or a leader above it) enters it only by a first passage of
that motion across -c - mu (or mu - c), bounded the same way (with lines and
the reflection principle, splits, and a random start). Outside the window
where both can be in their zones, the crossing bound's factors cover the rest.

Cost: a few numpy passes over K x K matrices, K ~ 50 (the windows' points),
~1 ms per pair (benchmarks/bench_risk.py).

The follower's box. :func:`follower_box` turns "the follower enters late
enough that the bound is below its share" into one path-time box in the
follower's plane, certified on both sides: passing after it (still behind
a_j - w at t_hi), the worst follower waits at that edge, whose crossing by
time s is at most 2 Phi(-w / s_j(s)) (reflection); passing before it (past
b_j + w' at t_lo), the other robot has not arrived by t_lo except with
F^_i(t_lo), the follower falls back behind b_j before t_c only with
2 Phi(-w' / s_j(t_c)), and the other is still in its zone after t_c only with
G^_i(t_c).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import erfcx, log_ndtr, ndtr

from ..errors import InvalidInput
from ..model import Band, Box, ConflictZone, Interval, Scenario, Trajectory
from ..tolerances import DET_TOL
from ._arrays import Array, quiet
from .occupancy import Occupancy, OccupancyCache, occupancy_of
from .presence import PAPER, RobotModel

__all__ = ["BoxCertificate", "FleetRisk", "PairRisk", "ZoneRisk", "entry_bound", "exit_bound", "fleet_whole_run",
           "follower_box", "order_bound", "pair_whole_run", "zone_whole_run"]

#: Standard deviations that place a robot's entry or exit window (where F or G
#: changes): only where the partition is dense, never what is bounded.
_Z = 7.0
#: Partition points per window.
_DENSE = 12
#: Below this a reflection bound needs no search (it is already negligible).
_FLOOR = 1e-15
#: Rounds of the split recursion (each one a K x anchors pass).
_ROUNDS = 2
#: Split points of the recursion per passage (besides its ends).
_ANCHORS = 8
#: Partition points placed at quantiles of the pair's approximate conflict
#: measure (where the bound's sum gathers its mass).
_PLACED = 36


# --------------------------------------------------------------------------- Gaussian pieces


def _sf(x: Array) -> Array:
    out: Array = ndtr(-x)
    return out


def _tail(x: Array, z: Array, t: Array, direct_log: Array) -> Array:
    """exp(direct_log) Phi(-z) written stably: when z >= 0 as
    0.5 exp(-x^2 / (2 t)) erfcx(z / sqrt 2) (the same number: the exponent
    and the Gaussian's cancel exactly), else directly."""
    stable = 0.5 * np.exp(-0.5 * x * x / t) * erfcx(z / math.sqrt(2.0))
    direct = np.exp(direct_log + log_ndtr(-z))
    out: Array = np.where(z >= 0.0, stable, direct)
    return out


def _bl(x: ArrayLike, m: ArrayLike, t: ArrayLike) -> Array:
    """P(exists theta <= t : W(theta) >= x + m (t - theta)), W a standard
    Brownian motion from 0 (Bachelier-Levy); 1 where the line starts at or
    below 0; the indicator x <= 0 where t = 0."""
    x, m, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(m, float), np.asarray(t, float))
    sq = np.sqrt(t)
    z = (x + 2.0 * m * t) / sq
    val = _sf(x / sq) + _tail(x, z, t, 2.0 * m * (x + m * t))
    # (x <= 0, the planned position past the boundary at t, is fine: the
    # formula needs only the line to start above W(0) = 0)
    out = np.where(x + m * t <= 0.0, 1.0, np.fmin(val, 1.0))
    out = np.where(t <= 0.0, (x <= 0.0).astype(float), out)
    res: Array = np.where(np.isnan(out), 1.0, out)
    return res


def _gline(d: ArrayLike, m: ArrayLike, th: ArrayLike) -> Array:
    """P(exists u >= th : V(u) >= d + m (u - th)), V a standard Brownian
    motion from 0, for m > 0 (1 otherwise); any d."""
    d, m, th = np.broadcast_arrays(np.asarray(d, float), np.asarray(m, float), np.asarray(th, float))
    sq = np.sqrt(th)
    z = (2.0 * m * th - d) / sq
    val = _sf(d / sq) + _tail(d, z, th, 2.0 * m * (m * th - d))
    at0 = np.exp(-2.0 * m * d)  # th = 0: V starts at 0 below the line
    val = np.where(th <= 0.0, at0, val)
    out = np.where(m <= 0.0, 1.0, np.fmin(val, 1.0))
    res: Array = np.where(np.isnan(out), 1.0, out)
    return res


def _reflect(x: ArrayLike, t: ArrayLike) -> Array:
    """2 Phi(-x / sqrt t), capped at 1 (1 for x <= 0; the indicator at t = 0)."""
    x, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(t, float))
    val = np.where(t > 0.0, 2.0 * _sf(x / np.sqrt(np.where(t > 0.0, t, 1.0))), 0.0)
    out: Array = np.where(x <= 0.0, 1.0, np.fmin(val, 1.0))
    return out


# --------------------------------------------------------------------------- passages on a partition


def _rev_cummin(x: Array, axis: int) -> Array:
    """Cumulative minimum from the far end of ``axis`` back."""
    flipped = np.flip(x, axis=axis)
    out: Array = np.flip(np.minimum.accumulate(flipped, axis=axis), axis=axis)
    return out


def _anchors(n: int) -> Array:
    """Split points of the recursion: every few points (the splits only
    need to come close to where the boundary changes pace)."""
    step = max(1, (n - 1) // _ANCHORS)
    out: Array = np.unique(np.append(np.arange(0, n, step), n - 1))
    return out


def _passage_up(theta: Array, beta: Array, rate: Array, cell_min: Array | None, ub0: float,
                reflect: bool = True) -> Array:
    """Upper bounds, for every k, of P(exists theta in [0, theta_k] : W(theta) >=
    beta(theta)), W a standard Brownian motion from 0 at clock 0.

    theta: strictly increasing clock values (theta_0 >= 0); beta: the boundary
    there. Per cell m (theta_m to theta_m+1): rate[m], a lower bound of the
    boundary's rate of descent -d beta / d theta on the cell (-inf when
    unknown); cell_min[m], a lower bound of the boundary on the cell (None:
    beta_m+1, for a boundary that never rises). ub0: a bound of the crossings
    up to theta_0. reflect: also try the reflection principle (needless when
    every rate is >= 0: the line is then at least as good).

    For k and a split c < k (c among _anchors) the crossings in
    [theta_c, theta_k] are bounded by Bachelier-Levy for the line through
    (theta_k, beta_k) whose slope is at most every chord slope of the
    boundary back to [theta_c, theta_k) (per cell: the lower envelope line
    through its end point, the exact chord to the next point, or the
    constant cell_min, whichever certifies more), and by the reflection
    principle at the least boundary there; the crossings before theta_c by
    the bound at c (a union bound). _ROUNDS passes of that recursion."""
    n = theta.size
    if n < 2:
        return np.full(n, min(float(ub0), 1.0))
    idx = np.arange(n)
    cells = idx[:-1]
    dth = theta[None, :] - theta[:-1, None]  # [m, k] = theta_k - theta_m
    before = cells[:, None] < idx[None, :]  # m < k
    inner = cells[:, None] + 1 < idx[None, :]  # m + 1 < k
    low = beta[1:] + rate * np.diff(theta)
    bk = beta[None, :]
    with np.errstate(all="ignore"):
        dth_next = theta[None, :] - theta[1:, None]  # theta_k - theta_m+1
        chord = np.fmin(np.nan_to_num((low[:, None] - bk) / dth, nan=-np.inf),
                        np.where(inner, (beta[1:, None] - bk) / dth_next, np.inf))
        if cell_min is not None:
            cm = cell_min[:, None]
            e_const = np.where(cm >= bk, (cm - bk) / dth, np.where(inner, (cm - bk) / dth_next, -np.inf))
            chord = np.fmax(chord, e_const)
    chord = np.where(before, chord, np.inf)
    anc = _anchors(n)[:-1]
    slope = _rev_cummin(chord, 0)[anc]  # [c, k]: min over c <= m < k
    ok = before[anc]
    th_k = np.broadcast_to(theta[None, :], slope.shape)
    b_k = np.broadcast_to(bk, slope.shape)
    with np.errstate(all="ignore"):
        cand = _bl(b_k, np.where(ok, slope, 0.0), th_k)
        if reflect:
            cmin = beta[1:] if cell_min is None else cell_min
            env = np.fmin(_rev_cummin(np.where(before, cmin[:, None], np.inf), 0)[anc], b_k)
            cand = np.fmin(cand, _reflect(env, th_k))
    cand = np.where(ok, cand, np.inf)
    bound = np.concatenate(([float(ub0)], ub0 + cand[0, 1:]))
    for _ in range(_ROUNDS):
        bound = np.fmin(bound, np.min(bound[anc][:, None] + cand, axis=0))
        bound[0] = ub0
    out: Array = np.fmin(bound, 1.0)
    return out


def _passage_down(theta: Array, delta: Array, rate: Array, cell_min: Array | None, terminal: float) -> Array:
    """Upper bounds, for every k, of P(exists theta in [theta_k, theta_end] :
    V(theta) >= delta(theta)), V a standard Brownian motion from 0 at clock 0
    (so V(theta_k) ~ N(0, theta_k)), theta_end = theta[-1].

    theta strictly increasing, delta the boundary there; per cell m:
    rate[m], a lower bound of d delta / d theta (-inf when unknown), and
    cell_min[m], a lower bound of delta on the cell (None: delta_m, for a
    boundary that never falls). terminal: the bound at the last point (the
    crossing at theta_end itself).

    For k and a split c > k (c among _anchors) the crossings in
    [theta_k, theta_c] are bounded by the line through (theta_k, delta_k)
    rising with the least forward chord slope (infinite horizon, random
    start: _gline), and by the reflection principle over [0, theta_c] at
    the least boundary; those after theta_c by the bound at c."""
    n = theta.size
    if n < 2:
        return np.full(n, min(float(terminal), 1.0))
    idx = np.arange(n)
    cells = idx[:-1]
    # [k, m]: from point k into cell m (theta_m to theta_m+1), m >= k
    dth_far = theta[1:][None, :] - theta[:, None]  # theta_m+1 - theta_k
    ahead = cells[None, :] >= idx[:, None]
    inner = cells[None, :] > idx[:, None]
    up = delta[:-1] + rate * np.diff(theta)
    dk = delta[:, None]
    cmin = delta[:-1] if cell_min is None else cell_min
    with np.errstate(all="ignore"):
        dth_near = theta[:-1][None, :] - theta[:, None]  # theta_m - theta_k
        chord = np.fmin(np.nan_to_num((up[None, :] - dk) / dth_far, nan=-np.inf),
                        np.where(inner, (delta[:-1][None, :] - dk) / dth_near, np.inf))
        if cell_min is not None:
            cm = cell_min[None, :]
            e_const = np.where(cm >= dk, (cm - dk) / dth_far, np.where(inner, (cm - dk) / dth_near, -np.inf))
            chord = np.fmax(chord, e_const)
    chord = np.where(ahead, chord, np.inf)
    splits = _anchors(n)[1:]  # split points c >= 1, the last one the end
    col = splits - 1  # column of cell c - 1
    slope = np.minimum.accumulate(chord, axis=1)[:, col]  # [k, c]: min over k <= m < c
    env = np.fmin(np.minimum.accumulate(np.where(ahead, cmin[None, :], np.inf), axis=1)[:, col], dk)
    ok = ahead[:, col]
    th_c = np.broadcast_to(theta[splits][None, :], slope.shape)
    th_k = np.broadcast_to(theta[:, None], slope.shape)
    d_k = np.broadcast_to(dk, slope.shape)
    with np.errstate(all="ignore"):
        cand = np.fmin(_gline(d_k, np.where(ok, slope, 0.0), th_k), _reflect(env, th_c))
    cand = np.where(ok, cand, np.inf)  # [k, c]: crossings in [theta_k, theta_c]
    bound = np.append(np.fmin(cand[:-1, -1], 1.0), float(terminal))
    for _ in range(_ROUNDS):
        rest = bound[splits[:-1]]
        best = np.min(cand[:, :-1] + rest[None, :], axis=1) if rest.size else np.full(n, np.inf)
        bound = np.fmin(bound, best)
        bound[-1] = terminal
    out: Array = np.fmin(bound, 1.0)
    return out


# --------------------------------------------------------------------------- one robot, one zone


class _Side:
    """One robot's first entry into and last exit from its zone interval, as
    upper bounds of F(s) = P(T < s) and G(s) = P(L > s) at times s
    (T = inf{t : X(t) > a}, L = sup{t : X(t) < b}, over the times it exists).

    Reads the robot through its :class:`Occupancy` (plan, noise, presence,
    zone): position, speed and drift at times, first reach of positions."""

    def __init__(self, occ: Occupancy) -> None:
        self.occ = occ
        self.t0, self.t1 = occ.t0, occ.t1
        self.a, self.b = occ.a, occ.b
        self.sigma = occ.sigma
        self.length = occ.length
        self.distance = occ.model.noise == "distance"
        self.present = occ.model.present
        self.stays = occ.model.stays
        self.breaks = np.unique(np.array([g.t for g in occ.tr.segments] + [self.t1], dtype=float))
        with np.errstate(all="ignore"):
            self.s_end = float(occ.std(np.array([self.t1]))[0])

    # -- planned motion -----------------------------------------------------
    def _std_at(self, t: float) -> float:
        with np.errstate(all="ignore"):
            return float(self.occ.std(np.array([t]))[0])

    def _reach(self, x: float, strict: bool = False) -> float:
        return self.occ.first_reach(x, strict)

    def planned_entry(self) -> float:
        """When the planned position first passes a (clamped to the existence)."""
        return max(self._reach(self.a, True), self.occ.exists[0])

    def planned_exit(self) -> float:
        """When the planned position first reaches b (inf: never, for a robot that stays short of it)."""
        t = self._reach(self.b, False)
        if t == math.inf and not self.stays:
            return self.t1
        return t

    # -- where F and G change -------------------------------------------------
    def _window(self, level: float) -> Interval:
        """Times around the planned passage of ``level`` where the drift can
        matter (_Z standard deviations), within [t0, t1]."""
        t0, t1 = self.t0, self.t1
        hi = min(t1, self._reach(level + _Z * self.s_end))
        hi = min(hi, self._reach(level + _Z * self._std_at(hi)))
        lo = max(t0, self._reach(level - _Z * self._std_at(hi), True))
        lo = min(lo, hi)
        return (lo, hi)

    def window_of_entry(self) -> Interval:
        if self.sigma == 0.0:
            t = self.planned_entry()
            return (t, t)
        return self._window(self.a)

    def window_of_exit(self) -> Interval:
        if self.sigma == 0.0:
            t = self.planned_exit()
            return (t, t)
        return self._window(self.b)

    def entry_points(self) -> Array:
        if self.sigma == 0.0:
            return np.array([self.planned_entry()])
        lo, hi = self._window(self.a)
        return np.concatenate((np.linspace(lo, hi, _DENSE), [self.t0]))

    def exit_points(self) -> Array:
        if self.sigma == 0.0:
            return np.array([self.planned_exit()])
        lo, hi = self._window(self.b)
        # the arrival, and just after it: a robot that leaves is gone then, so
        # G drops from P(X(t1) < b) to 0 at once
        t1 = self.t1
        return np.concatenate((np.linspace(lo, hi, _DENSE), [t1, t1 + 1e-9 * max(1.0, abs(t1))]))

    # -- the bounds -----------------------------------------------------------
    def _state(self, t: Array) -> tuple[Array, Array, Array, Array]:
        """Planned position, clock, speed along the clock (dp/dtheta), at times t within [t0, t1]."""
        q, _s, v, _acc = self.occ.kinematics(t)
        if self.distance:
            return q, np.maximum(q, 0.0), v, np.ones_like(q)
        return q, np.clip(t, self.t0, self.t1) - self.t0, v, v

    def _dp_points(self, times: Array, lo: float, hi: float) -> Array:
        """The query times within [lo, hi] and the breakpoints between them (cells
        then hold one parabola each, so a cell's least speed is at an end)."""
        inside = times[(times >= lo) & (times <= hi)]
        if inside.size == 0:
            return inside
        br = self.breaks[(self.breaks > inside[0]) & (self.breaks < inside[-1])]
        return np.unique(np.concatenate((inside, br)))

    def entry(self, times: Array) -> Array:
        """Upper bounds of F(s) = P(T < s) at sorted times, non-decreasing."""
        times = np.asarray(times, dtype=float)
        out = np.zeros(times.size)
        t0, t1 = self.t0, self.t1
        if self.sigma == 0.0:
            out = (times > self.planned_entry()).astype(float)
            return out
        if self.present and 0.0 > self.a + DET_TOL:
            return np.ones(times.size)  # standing past its zone entry before it starts
        if 0.0 > self.a:
            return (times > t0).astype(float)
        run = (times > t0) & (times <= t1)
        later = times > t1
        with np.errstate(all="ignore"):
            if self.distance:
                q, th, _v, _w = self._state(times[run])
                out[run] = _bl((self.a - q) / self.sigma, 1.0 / self.sigma, th)
            else:
                out[run] = self._entry_time_clock(times[run])
            if later.any():
                end = self._entry_time_clock(np.array([t1])) if not self.distance else _bl(
                    (self.a - self.length) / self.sigma, 1.0 / self.sigma, self.length)
                out[later] = float(np.asarray(end).ravel()[-1])
        out = np.fmin(out, 1.0)
        return _rev_cummin(out, 0)

    def _entry_time_clock(self, ts: Array) -> Array:
        """F^ at times in (t0, t1] for the time clock: reflection where it is
        negligible, the split recursion of _passage_up within the entry
        window, 1 after it."""
        out = np.ones(ts.size)
        if ts.size == 0:
            return out
        q, th, _v, _w = self._state(ts)
        beta = (self.a - q) / self.sigma
        refl = _reflect(beta * 1.0, th)
        _lo, hi = self._window(self.a)
        small = refl <= _FLOOR
        out[small] = refl[small]
        todo = ~small & (ts <= hi)
        if not todo.any():
            return out
        first = ts[todo][0]
        prior = ts[small & (ts < first)]
        start = float(prior[-1]) if prior.size else self.t0
        pts = self._dp_points(np.concatenate((ts[todo], [start])), start, float(ts[todo][-1]))
        q, th, v, _w = self._state(pts)
        beta = (self.a - q) / self.sigma
        ub0 = float(_reflect(beta[:1], th[:1])[0])
        rate = np.minimum(v[:-1], v[1:]) / self.sigma
        ub = _passage_up(th, beta, rate, None, ub0, reflect=False)
        out[todo] = ub[np.searchsorted(pts, ts[todo])]
        return out

    def terminal(self) -> float:
        """P(X(t1) < b): the robot ends short of its zone exit."""
        if self.sigma == 0.0:
            return 1.0 if self.length < self.b else 0.0
        with np.errstate(all="ignore"):
            return float(ndtr((self.b - self.length) / self.s_end)) if self.s_end > 0 else float(self.length < self.b)

    def exit(self, times: Array) -> Array:
        """Upper bounds of G(s) = P(L > s) at sorted times, non-increasing."""
        times = np.asarray(times, dtype=float)
        t0, t1 = self.t0, self.t1
        if self.sigma == 0.0:
            return (times < self.planned_exit()).astype(float)
        out = np.ones(times.size)
        term = self.terminal()
        later = times > t1
        out[later] = term if self.stays else 0.0
        run = (times >= t0) & (times <= t1)
        if run.any():
            with np.errstate(all="ignore"):
                out[run] = self._exit_run(times[run], term)
        out = np.fmin(out, 1.0)
        return np.minimum.accumulate(out)

    def _exit_run(self, ts: Array, term: float) -> Array:
        out = np.ones(ts.size)
        q, th, _v, _w = self._state(ts)
        delta = (q - self.b) / self.sigma
        if self.distance:
            theta_end = self.length
            return np.fmin(_gline(delta, 1.0 / self.sigma, th), _reflect(delta, np.full(ts.size, theta_end)))
        lo, _hi = self._window(self.b)
        todo = ts >= lo
        if not todo.any():
            return out
        first = float(ts[todo][0])
        pts = self._dp_points(np.concatenate((ts[todo], [self.t1])), first, self.t1)
        q, th, v, _w = self._state(pts)
        delta_p = (q - self.b) / self.sigma
        rate = np.minimum(v[:-1], v[1:]) / self.sigma
        ub = _passage_down(th, delta_p, rate, None, term)
        out[todo] = ub[np.searchsorted(pts, ts[todo])]
        return out


# --------------------------------------------------------------------------- one zone


def _abel(f: Array, g: Array) -> float:
    """F(s_0) + sum_k (F(s_k+1) - F(s_k)) G(s_k) + (1 - F(s_K)) G(s_K): the
    bound of P(T_e < L_x) on a partition (f non-decreasing, g non-increasing)."""
    val = float(f[0] + np.sum(np.diff(f) * g[:-1]) + (1.0 - f[-1]) * g[-1])
    return min(max(val, 0.0), 1.0)


def _placed(x: _Side, e: _Side, n: int = _PLACED, grid: int = 200) -> Array:
    """Partition points at quantiles of the measure (dF~ G~ + F~ |dG~|) on a
    fine grid, F~ and G~ the one-instant chances P(X_e(s) > a_e) and
    P(X_x(s) < b_x): the cells where the sum's terms (and its slack, which
    is at most (F_k+1 - F_k)(G_k - G_k+1) per cell) gather. Placement only."""
    (xl, xh), (el, eh) = x.window_of_exit(), e.window_of_entry()
    lo, hi = min(xl, el), max(xh, eh)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        return np.zeros(0)
    s = np.linspace(lo, hi, grid)
    qe, se = e.occ.eval(s)
    qx, sx = x.occ.eval(s)
    f = np.where(se > 0, ndtr((qe - e.a) / se), (qe > e.a).astype(float))
    g = np.where(sx > 0, ndtr((x.b - qx) / sx), (qx < x.b).astype(float))
    w = np.maximum(np.diff(f), 0.0) * g[:-1] + f[1:] * np.maximum(-np.diff(g), 0.0)
    c = np.concatenate(([0.0], np.cumsum(w)))
    if not c[-1] > 0.0:
        return np.zeros(0)
    out: Array = np.interp((np.arange(n) + 0.5) / n * c[-1], c, s)
    return out


def _order(first: _Side, second: _Side) -> float:
    """Bound of P(T_second < L_first): ``first`` planned to pass first."""
    pts = np.unique(np.concatenate((first.exit_points(), second.entry_points(), _placed(first, second))))
    pts = pts[np.isfinite(pts)]
    if pts.size == 0:
        pts = np.array([first.t0])
    return _abel(second.entry(pts), first.exit(pts))


@dataclass(frozen=True)
class ZoneRisk:
    """A certified upper bound of the chance that two robots conflict in one
    zone at some time during the run.

    bound: the bound, in [0, 1].
    first: the robot the bound takes to pass first (``"a"`` or ``"b"``, the
        zone's), or None when neither order gives a bound below 1 (their
        planned occupancies overlap).
    t: when the second robot is planned to enter (s; for ordering conflicts).
    kind: ``"crossing"`` (the order argument) or ``"band"`` (the gap's first
        passage into a following zone's headway band).
    """

    bound: float
    first: str | None
    t: float
    kind: str = "crossing"


def _sides(tr_a: Trajectory, sigma_a: float, zone_a: Interval, model_a: RobotModel, tr_b: Trajectory,
           sigma_b: float, zone_b: Interval, model_b: RobotModel, cache: OccupancyCache | None) -> tuple[_Side, _Side]:
    oa = occupancy_of(tr_a, sigma_a, zone_a, model=model_a, cache=cache, det_tol=DET_TOL, who="robot a: ")
    ob = occupancy_of(tr_b, sigma_b, zone_b, model=model_b, cache=cache, det_tol=DET_TOL, who="robot b: ")
    return _Side(oa), _Side(ob)


#: A pair whose one-split bound is below this needs no partition.
_NEGLIGIBLE = 1e-12


def _far_apart(x: _Side, e: _Side) -> float | None:
    """For robots whose passages are far apart in time: the bound on the
    one-point partition {s*}, s* between x's planned exit and e's planned
    entry, F^_e(s*) + G^_x(s*) with the reflection principle for both (x's
    up to its arrival), when it is below _NEGLIGIBLE; None otherwise."""
    if x.sigma == 0.0 or e.sigma == 0.0:
        return None
    t_x, t_e = x.planned_exit(), e.planned_entry()
    if not (math.isfinite(t_x) and math.isfinite(t_e) and t_x < t_e):
        return None
    s = np.array([0.5 * (t_x + t_e)])
    qe, th_e, _v, _w = e._state(np.clip(s, e.t0, e.t1))
    qx, th_x, _v, _w = x._state(np.clip(s, x.t0, x.t1))
    _q, th_end, _v, _w = x._state(np.array([x.t1]))
    f = _reflect((e.a - qe) / e.sigma, th_e) if s[0] > e.t0 else np.zeros(1)
    g = _reflect((qx - x.b) / x.sigma, th_end)
    if x.stays:
        g = np.fmax(g, x.terminal())
    val = float(f[0] + g[0])
    return val if val < _NEGLIGIBLE else None


def _zone(sa: _Side, sb: _Side) -> ZoneRisk:
    """The smaller of the two orders' bounds; the planned order first, the
    other only when the first leaves room to gain."""
    a_first = sa.planned_exit() <= sb.planned_exit()
    x, e = (sa, sb) if a_first else (sb, sa)
    quick = _far_apart(x, e)
    if quick is not None:
        return ZoneRisk(quick, "a" if a_first else "b", e.planned_entry())
    bound = _order(x, e)
    first: str | None = "a" if a_first else "b"
    t = e.planned_entry()
    if bound > 0.25:
        other = _order(e, x)
        if other < bound:
            bound, first, t = other, ("b" if a_first else "a"), x.planned_entry()
    if bound >= 1.0:
        first = None
    return ZoneRisk(bound, first, t)


@quiet
def order_bound(tr_first: Trajectory, sigma_first: float, zone_first: Interval, tr_second: Trajectory,
                sigma_second: float, zone_second: Interval, *, model_first: RobotModel = PAPER,
                model_second: RobotModel = PAPER, cache: OccupancyCache | None = None) -> float:
    """Certified upper bound of P(T_second < L_first) for one zone: the chance
    that the second robot reaches its zone entry before the first has left
    its zone for the last time, which every conflict in the zone needs."""
    sf, ss = _sides(tr_first, sigma_first, zone_first, model_first, tr_second, sigma_second, zone_second,
                    model_second, cache)
    return _order(sf, ss)


@quiet
def zone_whole_run(tr_a: Trajectory, sigma_a: float, zone_a: Interval, tr_b: Trajectory, sigma_b: float,
                   zone_b: Interval, band: Band | None = None, *, model_a: RobotModel = PAPER,
                   model_b: RobotModel = PAPER, cache: OccupancyCache | None = None) -> ZoneRisk:
    """Certified upper bound of the chance that robots a and b conflict in one
    zone at some time during the run (docs/model.md, section 7): the smaller
    of the two orders' bounds (:func:`order_bound`) and, for a following
    zone (``band``, oriented as |p_b - p_a - offset| < half), of the gap's
    first passage into the band.

    tr_a, tr_b, sigma_a, sigma_b, zone_a, zone_b, model_a, model_b, cache: as
    :func:`pvtplan.risk.pair_peak`.
    """
    sa, sb = _sides(tr_a, sigma_a, zone_a, model_a, tr_b, sigma_b, zone_b, model_b, cache)
    risk = _zone(sa, sb)
    if band is not None and risk.bound > 0.0:
        gap = _band(sa, sb, band)
        if gap < risk.bound:
            risk = ZoneRisk(gap, None, risk.t, "band")
    return risk


@dataclass(frozen=True)
class PairRisk:
    """The whole-run bound of one pair: Boole's inequality over its zones.

    a, b: the robots (the zones' a and b); bound: min(1, sum of the zones'
    bounds); zones: each zone's :class:`ZoneRisk`, in the zones' order.
    """

    a: str
    b: str
    bound: float
    zones: tuple[ZoneRisk, ...]


@dataclass(frozen=True)
class FleetRisk:
    """The whole-run bound of a fleet: P(some pair conflicts at some time
    during the run) <= min(1, sum over pairs) (Boole).

    bound: the fleet's bound; pairs: every pair with a zone; worst: the pair
    with the largest bound (None without pairs).
    """

    bound: float
    pairs: tuple[PairRisk, ...]

    @property
    def worst(self) -> PairRisk | None:
        return max(self.pairs, key=lambda p: p.bound) if self.pairs else None


def pair_whole_run(tr_a: Trajectory, sigma_a: float, tr_b: Trajectory, sigma_b: float,
                   zones: Sequence[ConflictZone], *, model_a: RobotModel = PAPER, model_b: RobotModel = PAPER,
                   cache: OccupancyCache | None = None) -> PairRisk:
    """The pair's whole-run bound over ``zones`` (all between the same two
    robots, oriented as their ``a`` and ``b``): each zone by
    :func:`zone_whole_run`, summed (a conflict anywhere needs one in some zone)."""
    if not zones:
        raise InvalidInput("a pair's whole-run bound needs at least one zone")
    a, b = zones[0].a, zones[0].b
    rows: list[ZoneRisk] = []
    for z in zones:
        if {z.a, z.b} != {a, b}:
            raise InvalidInput(f"zones of one pair must name the same two robots, got {z.a!r}, {z.b!r}")
        if z.a == a:
            rows.append(zone_whole_run(tr_a, sigma_a, z.zone_a, tr_b, sigma_b, z.zone_b, z.band, model_a=model_a,
                                       model_b=model_b, cache=cache))
        else:
            rows.append(zone_whole_run(tr_b, sigma_b, z.zone_a, tr_a, sigma_a, z.zone_b, z.band, model_a=model_b,
                                       model_b=model_a, cache=cache))
    return PairRisk(a, b, min(1.0, sum(r.bound for r in rows)), tuple(rows))


def fleet_whole_run(scenario: Scenario, trajectories: Mapping[str, Trajectory],
                    zones: Mapping[tuple[str, str], Sequence[ConflictZone]],
                    cache: OccupancyCache | None = None) -> FleetRisk:
    """Every pair's whole-run bound and the fleet's (their sum, capped at 1),
    for the robots of ``scenario`` following ``trajectories`` (each robot's
    sigma and model from the scenario)."""
    robots = {r.id: r for r in scenario.robots}
    rows: list[PairRisk] = []
    for zl in zones.values():
        if not zl:
            continue
        a, b = zl[0].a, zl[0].b
        if a not in trajectories or b not in trajectories:
            raise InvalidInput(f"no trajectory for robot {a!r} or {b!r}")
        ra, rb = robots[a], robots[b]
        rows.append(pair_whole_run(trajectories[a], ra.sigma, trajectories[b], rb.sigma, zl,
                                   model_a=RobotModel.of(ra), model_b=RobotModel.of(rb), cache=cache))
    return FleetRisk(min(1.0, sum(p.bound for p in rows)), tuple(rows))


def entry_bound(tr: Trajectory, sigma: float, zone: Interval, times: Sequence[float], *,
                model: RobotModel = PAPER, cache: OccupancyCache | None = None) -> Array:
    """Upper bounds of F(s) = P(T < s) at ``times`` (sorted), T the robot's first
    time past the zone's entry (docs/model.md 7); non-decreasing."""
    occ = occupancy_of(tr, sigma, zone, model=model, cache=cache, det_tol=DET_TOL)
    with np.errstate(all="ignore"):
        return _Side(occ).entry(_sorted(times))


def exit_bound(tr: Trajectory, sigma: float, zone: Interval, times: Sequence[float], *,
               model: RobotModel = PAPER, cache: OccupancyCache | None = None) -> Array:
    """Upper bounds of G(s) = P(L > s) at ``times`` (sorted), L the robot's last
    time before the zone's exit (docs/model.md 7); non-increasing."""
    occ = occupancy_of(tr, sigma, zone, model=model, cache=cache, det_tol=DET_TOL)
    with np.errstate(all="ignore"):
        return _Side(occ).exit(_sorted(times))


def _sorted(times: Sequence[float]) -> Array:
    arr = np.asarray(times, dtype=float).ravel()
    if arr.size and not (np.all(np.diff(arr) >= 0) and np.all(np.isfinite(arr))):
        raise InvalidInput("times must be finite and sorted")
    return arr


def _band(sa: _Side, sb: _Side, band: Band) -> float:
    """Bound of the chance that a following zone's pair conflicts, from the
    gap's first passage into the band (|p_b - p_a - offset| < half) within
    the window where both can be in their zones, plus the crossing bound's
    factors for the times outside it (1 when the planned gap enters the
    band there: the band gives no order)."""
    (ael, _aeh), (bel, _beh) = sa.window_of_entry(), sb.window_of_entry()
    (_axl, axh), (_bxl, bxh) = sa.window_of_exit(), sb.window_of_exit()
    lo = max(ael, bel, sa.occ.exists[0], sb.occ.exists[0])
    hi = min(axh, bxh, sa.occ.exists[1], sb.occ.exists[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return 1.0
    at_lo, at_hi = np.array([lo]), np.array([hi])
    outside = (min(float(sa.entry(at_lo)[0]), float(sb.entry(at_lo)[0]))
               + min(float(sa.exit(at_hi)[0]), float(sb.exit(at_hi)[0])))
    if outside >= 1.0:
        return 1.0
    return min(1.0, outside + _gap_passage(sa, sb, float(band.offset), float(band.half), lo, hi))


def _gap_passage(sa: _Side, sb: _Side, d: float, c: float, lo: float, hi: float) -> float:
    """Bound of P(exists t in [lo, hi] : |X_b - X_a - d| < c) when the planned
    gap mu = p_b - p_a - d stays on one side of the band there (1 otherwise).

    X_b - X_a - d = mu + B(kappa), B a standard Brownian motion on the clock
    kappa = sigma_a^2 tau_a + sigma_b^2 tau_b (the two drifts are
    independent, so the gap's noise has independent Gaussian increments of
    that variance). Entering the band from below needs B >= -c - mu; from
    above, -B >= mu - c."""
    pts = np.concatenate((np.linspace(lo, hi, 4 * _DENSE), sa.breaks, sb.breaks, [sa.t0, sb.t0]))
    pts = np.unique(pts[(pts >= lo) & (pts <= hi)])
    if pts.size < 2:
        pts = np.array([lo, hi]) if hi > lo else np.array([lo])
    qa, _sa, va, aa = sa.occ.kinematics(pts)
    qb, _sb, vb, ab = sb.occ.kinematics(pts)
    mu = qb - qa - d
    dmu = vb - va
    # the planned gap's extremes per cell: ends, and the vertex of its parabola
    acc = (ab - aa)[:-1]
    width = np.diff(pts)
    with np.errstate(all="ignore"):
        tv = np.where(acc != 0.0, -dmu[:-1] / acc, np.inf)
    inside = (tv > 0.0) & (tv < width)
    vertex = np.where(inside, mu[:-1] + dmu[:-1] * tv + 0.5 * acc * tv * tv, mu[:-1])
    cell_hi = np.fmax(np.fmax(mu[:-1], mu[1:]), vertex)
    cell_lo = np.fmin(np.fmin(mu[:-1], mu[1:]), vertex)
    if float(np.max(cell_hi)) <= -c:
        sign = 1.0  # b stays behind the band: B must rise to -c - mu
        beta, cmin = -c - mu, -c - cell_hi
    elif float(np.min(cell_lo)) >= c:
        sign = -1.0  # b stays ahead of it: -B must rise to mu - c
        beta, cmin = mu - c, cell_lo - c
    else:
        return 1.0
    kappa = np.zeros(pts.size)
    for side, q in ((sa, qa), (sb, qb)):
        var = side.sigma ** 2
        if var > 0.0:
            kappa += var * (np.maximum(q, 0.0) if side.distance else np.clip(pts, side.t0, side.t1) - side.t0)
    # the clock's rate, and the boundary's rate of descent d(sign mu)/d kappa,
    # per cell: both linear within a cell (every breakpoint, start and
    # arrival is a cut; rates read just inside each end), so the ratio is
    # monotone and its least value is at an end, unless the clock stops there
    dk_lo = _rate_inside(sa, sb, pts[:-1], pts[1:], 0)
    dk_hi = _rate_inside(sa, sb, pts[:-1], pts[1:], 1)
    num_lo, num_hi = sign * dmu[:-1], sign * dmu[1:]
    with np.errstate(all="ignore"):
        rate = np.where((dk_lo > 0.0) & (dk_hi > 0.0), np.fmin(num_lo / dk_lo, num_hi / dk_hi), -np.inf)
    # cells where the clock stands still collapse onto their end: the
    # boundary there is at least its least value on the cell
    th = [float(kappa[0])]
    be = [float(beta[0])]
    rt: list[float] = []
    cm: list[float] = []
    for m in range(pts.size - 1):
        if kappa[m + 1] > th[-1] * (1.0 + 1e-12) + 1e-300:
            th.append(float(kappa[m + 1]))
            be.append(float(beta[m + 1]))
            rt.append(float(rate[m]))
            cm.append(float(cmin[m]))
        else:
            be[-1] = min(be[-1], float(cmin[m]), float(beta[m + 1]))
    theta = np.array(th)
    if theta[-1] <= 0.0:
        return 0.0 if min(be) > 0.0 else 1.0
    bnd = _passage_up(theta, np.array(be), np.array(rt), np.array(cm), 0.0, reflect=True)
    return float(bnd[-1])


def _rate_inside(sa: _Side, sb: _Side, lo: Array, hi: Array, end: int) -> Array:
    """d kappa / dt at the start (end 0) or the end (end 1) of each cell [lo, hi],
    as the cell's own piece has it (a clock that starts or stops at the end
    counts as on the side of the cell)."""
    t_in = lo + (hi - lo) * (1e-9 if end == 0 else 1.0 - 1e-9)
    t_at = lo if end == 0 else hi
    out = np.zeros(lo.size)
    for side in (sa, sb):
        var = side.sigma ** 2
        if var == 0.0:
            continue
        run = (t_in > side.t0) & (t_in < side.t1)
        if side.distance:
            _q, _s, v, _a = side.occ.kinematics(t_at)  # the speed is continuous
            out += var * np.where(run, np.maximum(v, 0.0), 0.0)
        else:
            out += var * run.astype(float)
    return out


# --------------------------------------------------------------------------- the follower's box


#: The follower's staircase: the first step's drop (in j's drift when i
#: leaves), the growth of the drops, and the most steps (boxes).
_STAIR_DROP = 0.5
_STAIR_GROWTH = 1.15
_STAIR_STEPS = 10
#: Points of i's exit and entry windows in the follower's certificates.
_BOX_POINTS = 120
#: How far back the staircase reaches (in j's drift): beyond it one box holds.
_STAIR_REACH = 5.0


@dataclass(frozen=True)
class BoxCertificate:
    """Boxes in robot j's plane that keep a zone's whole-run bound at or below
    ``share`` whichever way j passes them, given robot i's plan.

    boxes: a staircase (t_lo_1, t_hi_1) x (p_lo_1, p_hi), ..., contiguous in
        time, p_lo rising, one p_hi: j passes after them all (p_j(t_hi_m) <=
        p_lo_m for every m: it approaches the zone no faster than the
        staircase allows, and is behind a_j - w at the last t_hi) or before
        them all (p_j(t_lo_1) >= p_hi, or gone by then); no motion can pass
        some after and others before.
    after, before: the certified bound when j passes after / before (<= share,
        or 1 when that side is impossible: the boxes then reach t = +inf, or
        start no later than j's start).
    share: the budget they were built for.
    leaves: j leaves at its goal (past the boxes may mean gone).
    """

    boxes: tuple[Box, ...]
    after: float
    before: float
    share: float
    leaves: bool = False

    def bound_for(self, tr: Trajectory, tol: float = 1e-7) -> float | None:
        """The certified bound for j moving along ``tr``: the side it takes, or
        None when it enters a box (``tol``, m: the planner's touching)."""
        if not self.boxes:
            return None
        after_ok = all(b.t_hi < math.inf and float(tr.position(b.t_hi)) <= b.p_lo + tol for b in self.boxes)
        first = self.boxes[0]
        p_before = min(first.p_hi, tr.path_length) if self.leaves else first.p_hi
        before_ok = first.t_lo > -math.inf and float(tr.position(first.t_lo)) >= p_before - tol
        if after_ok and before_ok:
            return min(self.after, self.before)
        if after_ok:
            return self.after
        if before_ok:
            return self.before
        return None


def _staircase(w: float, t_hi: float, a_j: float, s_ref: float, v_max: float, t_lo: float) -> list[tuple[float, float]]:
    """The after side's frontier as steps (t_end, D), t_end increasing, D the
    least distance behind a_j that j keeps until t_end: D = w at t_hi, each
    step back adds a drop (_STAIR_DROP s_ref, growing by _STAIR_GROWTH) and
    lasts drop / v_max (the frontier moves at about top speed), up to
    _STAIR_REACH s_ref behind the zone, never behind j's start, and no step
    ends before t_lo (the boxes start there: their first one takes the rest)."""
    steps = [(t_hi, w)]
    t, dist, drop = t_hi, w, _STAIR_DROP * s_ref
    if s_ref > 0.0 and math.isfinite(t_hi):
        for _ in range(_STAIR_STEPS - 1):
            nxt = dist + drop
            t -= drop / v_max
            if t <= t_lo or nxt > a_j or dist >= w + _STAIR_REACH * s_ref:
                break
            steps.append((t, nxt))
            dist, drop = nxt, drop * _STAIR_GROWTH
    return steps[::-1]


def _stair_shape(w: float, a_j: float, s_ref: float, v_max: float) -> tuple[Array, Array]:
    """The staircase ending at time 0 (see _staircase), unclipped: step end
    offsets (<= 0, increasing) and distances (decreasing to w)."""
    steps = _staircase(w, 0.0, a_j, s_ref, v_max, -math.inf)
    return np.array([t for t, _d in steps]), np.array([d for _t, d in steps])


def _stair_certificates(offsets: Array, dists: Array, t_his: Array, t_lo: float, sigma_j: float, distance: bool,
                        t0_j: float, a_j: float, pts: Array, g: Array) -> Array:
    """The after side's certificate for the staircase (offsets, dists) moved to
    end at each of ``t_his``, clipped at t_lo (no step ends before it: the
    first box takes the rest), on the partition ``pts`` with G^_i = g there:
    the Abel sum with F^_j from _stair_entry's bound, for all at once."""
    n_c, m = t_his.size, offsets.size
    ends = t_his[:, None] + offsets[None, :]  # [c, step]
    kept = (ends > t_lo) | (np.arange(m)[None, :] == m - 1)
    k0 = np.argmax(kept, axis=1)  # the first step kept
    rows = np.arange(n_c)
    cap_end = ends[rows, k0]
    cap_dist = dists[k0]
    s = pts[None, :]
    late = s > t_his[:, None]
    if sigma_j == 0.0:
        f = late.astype(float)
    elif distance:
        # j's clock is its position, at most a_j - D of the step s falls in
        idx = np.minimum(np.sum(s[:, :, None] > ends[:, None, :], axis=2), m - 1)
        idx = np.maximum(idx, k0[:, None])
        q = np.maximum(a_j - dists[idx], 0.0)
        f = np.where(late, 1.0, _bl((a_j - q) / sigma_j, 1.0 / sigma_j, np.where(s > t0_j, q, 0.0)))
    else:
        tau = np.maximum(s - t0_j, 0.0)
        cap_tau = np.where(s <= cap_end[:, None], tau, np.maximum(cap_end - t0_j, 0.0)[:, None])
        cap = _reflect(cap_dist[:, None] / sigma_j, cap_tau)
        f = np.where(s <= cap_end[:, None], cap, 1.0)
        # the line under the inner corners of the steps kept (per first step kept)
        slope_of = np.zeros(m)
        for k in range(m):
            e_t, e_d = offsets[k:], dists[k:]
            if e_t.size >= 3:
                slope_of[k] = float(np.min((e_d[1:-1] - e_d[-1]) / (e_t[-2] - e_t[:-2])))
        slope = slope_of[k0][:, None]
        t_c = (t_his + (offsets[-2] if m >= 2 else 0.0))[:, None]
        line = dists[-1] + slope * (t_c - s)
        ramp = (s > cap_end[:, None]) & ~late & (k0 < m - 1)[:, None]
        f = np.where(ramp, np.fmin(1.0, cap + _bl(line / sigma_j, slope / sigma_j, tau)), f)
        f = np.where(late, 1.0, f)
    f = np.maximum.accumulate(f, axis=1)
    val = f[:, 0] + np.sum(np.diff(f, axis=1) * g[None, :-1], axis=1) + (1.0 - f[:, -1]) * g[-1]
    out: Array = np.clip(val, 0.0, 1.0)
    return out


@quiet
def follower_box(tr_i: Trajectory, sigma_i: float, zone_i: Interval, zone_j: Interval, sigma_j: float,
                 t0_j: float, length_j: float, v_max_j: float, share: float, *, model_i: RobotModel = PAPER,
                 model_j: RobotModel = PAPER, cache: OccupancyCache | None = None,
                 source: str = "") -> BoxCertificate:
    """The boxes in robot j's plane (docs/model.md 7) that keep the zone's
    whole-run bound at or below ``share`` given robot i's plan: j either
    keeps behind a staircase that ends at a_j - w at t_hi (it approaches no
    faster than the staircase allows; i has then left, but for G^_i(t_hi)),
    or is past b_j + w' by t_lo (i has not arrived, but for F^_i(t_lo)).

    tr_i, sigma_i, zone_i, model_i: robot i, its plan and its zone interval;
    zone_j, sigma_j, model_j, t0_j, length_j: robot j's zone interval, noise,
    model, start time and path length; v_max_j: j's top speed, m/s (the
    staircase's pace, and to trade a wider margin against a later time);
    share: in (0, 1).

    The margins w, w' are chosen from a few multiples of j's drift when i
    leaves, each side's time as early (late) as its certificate allows, the
    ones that let j pass soonest kept.
    """
    if not (isinstance(share, (int, float)) and 0.0 < share < 1.0):
        raise InvalidInput(f"share must be in (0, 1), got {share!r}")
    if not (v_max_j > 0.0 and math.isfinite(v_max_j)):
        raise InvalidInput(f"v_max_j must be finite and > 0, got {v_max_j!r}")
    occ = occupancy_of(tr_i, sigma_i, zone_i, model=model_i, cache=cache, det_tol=DET_TOL, who="robot i: ")
    x = _Side(occ)
    a_j, b_j = float(zone_j[0]), float(zone_j[1])
    distance = model_j.noise == "distance"
    leaves = model_j.at_goal == "leave"
    t_exit = x.planned_exit()
    # j's drift when i is planned to leave: the scale of the margins and steps
    if distance:
        s_ref = sigma_j * math.sqrt(max(min(a_j, length_j), 0.0))
    else:
        s_ref = sigma_j * math.sqrt(max(t_exit - t0_j, 0.0)) if math.isfinite(t_exit) else 0.0
    mult = (0.0,) if s_ref == 0.0 else (0.25, 0.5, 1.0)
    # i's exit and entry bounds on its windows (a parked robot's exit bound is
    # a constant after its arrival, a leaving one's 0)
    xl, xh = x.window_of_exit()
    el, eh = x.window_of_entry()
    dense = 1 if sigma_i == 0.0 else _BOX_POINTS
    ok_x = math.isfinite(xl) and math.isfinite(xh)
    # the exit partition reaches past i's exit window by the time j needs to
    # cover its own drift at top speed (the latest t_hi worth trying)
    s_exit = np.linspace(xl, xh + 4.0 * s_ref / v_max_j, max(dense, 2)) if ok_x else np.zeros(0)
    s_entry = np.linspace(el, eh, max(dense, 2)) if math.isfinite(el) and math.isfinite(eh) else np.zeros(0)
    s_exit = np.unique(np.concatenate((s_exit, [x.t1, x.t1 + 1.0])))
    s_exit = s_exit[np.isfinite(s_exit)]
    s_entry = np.unique(s_entry[np.isfinite(s_entry)])
    g_exit = x.exit(s_exit)
    f_entry = x.entry(s_entry) if s_entry.size else np.zeros(0)
    # -- before: past b_j + w' by t_lo -------------------------------------------
    best_before = (-math.inf, -math.inf, 0.0, 1.0)  # (value, t_lo, w', certificate)
    # margins past b_j: multiples of j's drift when i leaves, and on the
    # distance clock of its drift at b_j and at its goal (the fall-back bound
    # below runs the clock to the goal; a zone j starts in has no drift at a_j)
    scales = [s_ref]
    if distance:
        scales += [sigma_j * math.sqrt(max(min(b_j, length_j), 0.0)), sigma_j * math.sqrt(max(length_j, 0.0))]
    margins = sorted({k * sc for sc in scales if sc > 0.0 for k in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)}) or [0.0]
    if s_entry.size:
        for wb in margins:
            if sigma_j == 0.0 or (leaves and b_j + wb >= length_j):
                back = 0.0  # past the zone without drift, or gone
            else:
                # j falls back behind b_j before t_c, or i is still in its zone after t_c
                cap = np.full(s_exit.size, length_j) if distance else np.maximum(s_exit - t0_j, 0.0)
                back = float(np.min(_reflect(np.full(s_exit.size, wb / sigma_j), cap) + g_exit))
            room = share - back
            ok = np.flatnonzero(f_entry <= room)
            if ok.size and room > 0.0:
                t_lo = float(s_entry[ok[-1]])
                value = t_lo - wb / v_max_j
                if value > best_before[0]:
                    best_before = (value, t_lo, wb, float(f_entry[ok[-1]] + back))
    t_lo_b = best_before[1] if math.isfinite(best_before[1]) else -math.inf
    # -- after: behind the staircase, a_j - w at t_hi ---------------------------------
    cands, g_cands = s_exit, g_exit  # the partition of every certificate below (and the t_hi tried)
    best_after: tuple[float, float, list[tuple[float, float]], float] = (math.inf, math.inf, [], 1.0)
    for k in mult:
        w = min(k * s_ref, max(a_j, 0.0))
        offsets, dists = _stair_shape(w, a_j, s_ref, v_max_j)
        # every fourth candidate first, then the bracket: the certificate falls
        # as the whole staircase moves later
        coarse = cands[::4]
        cert = _stair_certificates(offsets, dists, coarse, t_lo_b, sigma_j, distance, t0_j, a_j, cands, g_cands)
        ok = np.flatnonzero(cert <= share)
        if ok.size == 0:
            continue
        hi_c = int(ok[0]) * 4
        lo_c = max(hi_c - 4, 0)
        fine = cands[lo_c: hi_c + 1]
        cert_f = _stair_certificates(offsets, dists, fine, t_lo_b, sigma_j, distance, t0_j, a_j, cands, g_cands)
        pick = int(np.flatnonzero(cert_f <= share)[0])
        t_pick = float(fine[pick])
        cost = t_pick + w / v_max_j
        if cost < best_after[0]:
            best_after = (cost, t_pick, _staircase(w, t_pick, a_j, s_ref, v_max_j, t_lo_b), float(cert_f[pick]))
        if w >= a_j:
            break
    _c, t_hi, steps, cert_after = best_after
    _v, t_lo, wb, cert_before = best_before
    if not steps:  # no after side: i may be in its zone for ever
        steps = [(math.inf, max(a_j, 0.0) if s_ref == 0.0 else max(a_j - _STAIR_REACH * s_ref, 0.0))]
    if not math.isfinite(t_lo):
        t_lo = min(t0_j, steps[0][0])  # no before side: passing it would mean starting past it
    p_hi = b_j + wb
    boxes: list[Box] = []
    start = t_lo
    for t_end, dist in steps:
        lo_t, hi_t = min(start, t_end), max(start, t_end)
        boxes.append(Box(lo_t, hi_t, max(a_j - dist, 0.0) if a_j >= 0.0 else a_j - dist, p_hi, kind="whole-run",
                         source=source))
        start = t_end
    return BoxCertificate(tuple(boxes), cert_after if math.isfinite(t_hi) else 1.0,
                          cert_before if math.isfinite(best_before[1]) else 1.0, float(share), leaves)
