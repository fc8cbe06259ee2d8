"""First passages of one robot's drift across its zone's entry and exit,
bounded (docs/model.md, section 7): the factors F^ and G^ of
:mod:`pvtplan.risk.wholerun`.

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
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import erfcx, log_ndtr, ndtr

from ..model import Interval
from ..tolerances import DET_TOL
from ._arrays import Array
from .occupancy import Occupancy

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
