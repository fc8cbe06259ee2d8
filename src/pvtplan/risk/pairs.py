"""Robot-robot risk: pair peaks and conflicts (the paper's eq. 9-11).

Robots i and j are independent, so the pointwise conflict probability at a
crossing with zones [a_i, b_i] and [a_j, b_j] is P_i(t) P_j(t), each factor
an Occupancy (0 while its robot does not exist: docs/model.md, sections 2-4).
pair_peak finds its supremum over all t, including the times before the
starts and after the arrivals, where a present or parked robot stands still
(constant factors: one sample each, never a search to infinity);
pair_conflict only whether it exceeds a level, confined to where both
factors exceed that level (their closed-form windows), which is usually
empty.

A zone's conflict probability is one object (_Product for a crossing zone);
the searches (_peak_of) see only its support, breakpoints, windows, values
and bounds, so another kind of zone term plugs in beside it.

The product search is a branch and bound (bnb._maximise) on time intervals
with two bounds: the product of the factors' rectangle bounds (its excess
over the values shrinks like the interval's width), and, refining it on the
intervals the first keeps, a second-order bound in log space: (log P)'' >=
E[l''] for the log-density l of the truncated normal, bounded by interval
arithmetic, so log(product) lies below its chord plus K/2 (t - t1)(t2 - t)
(gaussian._log_curvature_lower, _quadratic_upper; derived for both noise
clocks). Its excess shrinks like the width squared, so a peak is settled
about one split after the first partition. It is used only when every
factor is noisy and allows it (Occupancy.second_order).

Tolerances. pair_peak returns an attained value; the true supremum is at
most p + max(atol, rtol * p) (defaults 1e-12, 1e-5). pair_conflict(level)
returns None only when the supremum is certified <= level (intervals
narrower than 1e-12 relative, reached only when the supremum touches the
level, are judged by their samples). With sigma = 0 both are exact: a
noiseless robot's zone is taken tolerances.DET_TOL narrower on each side, so
that trajectories touching a box corner, as optimal ones do, are not turned
into conflicts by round-off (a noisy robot standing at its start before t0
is noiseless too, and its constant value follows the same rule).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInput
from ..model import Interval, Trajectory, interior_point
from ..tolerances import DET_TOL
from ._arrays import Array, quiet, rep
from .bnb import _INITIAL_PIECES, _dense_partition, _maximise
from .gaussian import Clock, _log_curvature_lower, _prob_d, _quadratic_upper, _s_peak
from .occupancy import Occupancy, OccupancyCache, occupancy_of
from .presence import PAPER, RobotModel

__all__ = ["Peak", "active_windows", "exceed_window", "pair_conflict", "pair_peak", "zone_probability"]

#: A pair's peak is first searched where both probabilities exceed this
#: (closed-form windows); only a peak below it needs the search over all t.
_PEAK_FLOOR = 1e-100
#: Pieces per split in the peak search.
_PEAK_PARTS = 64


class Peak(NamedTuple):
    """The largest pointwise conflict probability of a pair and when it occurs.

    t: time, s, where P_i(t) * P_j(t) == p (an attained value, not an estimate).
    p: the value; the true supremum is at most p + max(atol, rtol * p).
    """

    t: float
    p: float


#: Quantities per term in the product search's features: position, s,
#: speed, acceleration, probability (row 0 is the time itself).
_ROWS = 5


class _Product:
    """A crossing zone's conflict probability: the product of the factors'
    probabilities (one factor: a single robot's P, for its peak).

    This is what the peak search (_peak_of) sees of a zone: where the
    product can be nonzero (support), where it changes form (breakpoints),
    closed-form windows at a level, exact values at times (value_at), and
    for the branch and bound features, values and bounds over intervals
    within the support. Another kind of zone term (a following band) is
    another class with these members.

    Deterministic factors (sigma = 0) are indicators of their open
    occupancy: they only narrow the support, and the features are the noisy
    factors'. Features: row 0 the time, then each quantity's rows for all
    noisy factors together (positions, stds, speeds, accelerations,
    probabilities), so one reshape lays them side by side and every bound is
    one numpy pass for all of them. value() multiplies the stored
    probabilities, exactly as zone_probability(...) * zone_probability(...)
    would. Within the support every factor exists, so its state there is
    the one Occupancy.kinematics gives."""

    def __init__(self, factors: Sequence[Occupancy]) -> None:
        self.factors = tuple(factors)
        self.terms = tuple(f for f in factors if not f.deterministic)
        self.nt = len(self.terms)
        self.t_any = self.factors[0].t0
        # the second-order bound needs every factor noisy and allowing it
        self.second_order = self.nt == len(self.factors) and all(t.second_order for t in self.terms)
        self._cen = np.array([0.5 * (t.a + t.b) for t in self.terms])
        self._hal = np.array([0.5 * (t.b - t.a) for t in self.terms])
        self._consts: dict[int, tuple[Array, Array]] = {}
        self._clocks: dict[int, tuple[Array, Array, Array | None]] = {}
        #: whether every factor is on the elapsed-time clock and the support lies
        #: where all of them run (the paper's robots: absent, leave): then tau = t - t0
        lo, hi = self.support() if self.terms else (math.inf, -math.inf)
        self.running = bool(self.terms) and all(t.model.noise == "time" and t.t0 <= lo and hi <= t.t1
                                                for t in self.terms)

    @property
    def noisy(self) -> bool:
        return self.nt > 0

    def support(self) -> Interval:
        """A closed interval outside which the product is 0: every factor
        exists there, and every deterministic one is in its zone (open ends)."""
        lo, hi = -math.inf, math.inf
        for f in self.factors:
            f_lo, f_hi = f.time_inside() if f.deterministic else f.exists
            lo, hi = max(lo, f_lo), min(hi, f_hi)
        return lo, hi

    def breakpoints(self) -> list[float]:
        out: list[float] = []
        for f in self.factors:
            out.extend(f.breakpoints())
        return out

    def t_ref(self) -> float:
        """Where the noise starts (the reference of relative widths)."""
        return min(t.t0 for t in self.terms)

    def window(self, level: float) -> Interval:
        """An interval outside which the product is <= level (each noisy
        factor's cover window: the product exceeds level only where each
        factor does)."""
        lo, hi = -math.inf, math.inf
        for t in self.terms:
            c_lo, c_hi = t.cover_window(level)
            lo, hi = max(lo, c_lo), min(hi, c_hi)
        return lo, hi

    def value_at(self, t: Array) -> Array:
        """The conflict probability at times t, from scratch (existence and
        the pair-check tolerance included)."""
        out = self.factors[0].prob(t)
        for f in self.factors[1:]:
            out = out * f.prob(t)
        return out

    def consts(self, n: int) -> tuple[Array, Array]:
        hit = self._consts.get(n)
        if hit is None:
            hit = self._consts[n] = (np.repeat(self._cen, n), np.repeat(self._hal, n))
        return hit

    def _clock(self, t1: Array, t2: Array, xl: Array, xh: Array) -> Clock:
        """Every factor's noise clock over the intervals at once (rows as in
        refine): the elapsed-time clock (Occupancy.clock_over) where a factor
        has it, tau = q with tau' = v and tau'' = A where it has the distance
        clock."""
        n = t1.size // self.nt
        t0s, t1s, dist = self._clock_consts(n)
        tau_lo = np.minimum(np.maximum(t1, t0s), t1s) - t0s
        tau_hi = np.minimum(np.maximum(t2, t0s), t1s) - t0s
        g = ((t1 >= t0s) & (t2 <= t1s)).astype(float)
        if dist is None:
            return tau_lo, tau_hi, g, g, None, None
        v_lo, v_hi = np.minimum(xl[2], xh[2]), np.maximum(xl[2], xh[2])
        a_lo, a_hi = np.minimum(xl[3], xh[3]), np.maximum(xl[3], xh[3])
        zero = np.zeros(g.shape)
        return (np.where(dist, xl[0], tau_lo), np.where(dist, xh[0], tau_hi), np.where(dist, v_lo, g),
                np.where(dist, v_hi, g), np.where(dist, a_lo, zero), np.where(dist, a_hi, zero))

    def _clock_consts(self, n: int) -> tuple[Array, Array, Array | None]:
        hit = self._clocks.get(n)
        if hit is None:
            dist = np.repeat(np.array([t.model.noise == "distance" for t in self.terms]), n)
            hit = self._clocks[n] = (np.repeat(np.array([t.t0 for t in self.terms]), n),
                                     np.repeat(np.array([t.t1 for t in self.terms]), n),
                                     dist if dist.any() else None)
        return hit

    def feat(self, t: Array) -> Array:
        kin = [term.kinematics(t) for term in self.terms]
        q = np.concatenate([kk[0] for kk in kin]) if self.nt > 1 else kin[0][0]
        s = np.concatenate([kk[1] for kk in kin]) if self.nt > 1 else kin[0][1]
        cs, hs = self.consts(t.size)
        p = _prob_d(np.abs(q - cs), s, hs)
        rows = [t, *(kk[r] for r in range(4) for kk in kin), *p.reshape(self.nt, -1)]
        return np.vstack(rows)

    def value(self, x: Array) -> Array:
        out: Array = x[1 + 4 * self.nt :].prod(axis=0)
        return out

    def upper(self, x_lo: Array, x_hi: Array) -> Array:
        """The product of the factors' rectangle bounds (its excess over the
        values shrinks like the width)."""
        nt, n = self.nt, x_lo.shape[1]
        cs, hs = self.consts(n)
        xl = x_lo[1 : 1 + 2 * nt].reshape(2, nt * n)
        xh = x_hi[1 : 1 + 2 * nt].reshape(2, nt * n)
        d = np.maximum(np.maximum(cs - xh[0], xl[0] - cs), 0.0)
        out: Array = _prob_d(d, _s_peak(d, xl[1], xh[1], hs), hs).reshape(nt, n).prod(axis=0)
        return out

    def refine(self, x_lo: Array, x_hi: Array) -> Array:
        """A second-order bound in log space (see _quadratic_upper), when
        every factor is noisy and allows it (else NaN): its excess over the
        values shrinks like the square of the width, so the search near a
        peak ends after a level or two."""
        nt, n = self.nt, x_lo.shape[1]
        if not self.second_order:
            return np.full(n, np.nan)
        cs, hs = self.consts(n)
        xl = x_lo[1:].reshape(_ROWS, nt * n)
        xh = x_hi[1:].reshape(_ROWS, nt * n)
        t1, t2 = x_lo[0], x_hi[0]
        clock: Clock
        if self.running:
            # the search keeps to where every clock runs as the elapsed time
            t0s = self._clock_consts(n)[0]
            clock = (rep(t1, nt) - t0s, rep(t2, nt) - t0s, 1.0, 1.0, None, None)
        elif nt == 1:
            clock = self.terms[0].clock_over(t1, t2, xl, xh)
        else:
            clock = self._clock(rep(t1, nt), rep(t2, nt), xl, xh)
        curv = _log_curvature_lower(cs - hs, cs + hs, xl, xh, clock).reshape(nt, n).sum(axis=0)
        g = np.log(np.concatenate((xl[4], xh[4]))).reshape(2, nt, n).sum(axis=1)
        return _quadratic_upper(t1, t2, g[0], g[1], curv)


def _peak_of(term: _Product, atol: float, rtol: float, level: float | None = None) -> Peak | None:
    """Supremum over all t of a zone's conflict probability (term).

    With a level: None when the supremum is certified <= level, else the
    peak as without one (its p > level).

    Outside the hull of every factor's [t0, t1] (the core) all factors are
    constant, so a range beyond the core is one sample; within the core
    the branch and bound searches a finite range."""
    none = None if level is not None else Peak(term.t_any, 0.0)
    lo, hi = term.support()
    if lo > hi:
        return none
    if not term.noisy:
        if lo < hi:
            return Peak(interior_point(lo, hi), 1.0)
        # one instant: the end of one robot's existence is the start of another's
        p_at = float(term.value_at(np.array([lo]))[0])
        return Peak(lo, p_at) if p_at > (level or 0.0) else none
    points = [x for x in term.breakpoints() if math.isfinite(x)]
    core_lo, core_hi = min(points), max(points)
    t_ref = term.t_ref()

    def best_over(r_lo: float, r_hi: float, floor: float | None) -> tuple[float, float]:
        ts: list[float] = []
        if r_lo < core_lo:
            ts.append(interior_point(r_lo, min(r_hi, core_lo)))
        if r_hi > core_hi:
            ts.append(interior_point(max(r_lo, core_hi), r_hi))
        c_lo, c_hi = max(r_lo, core_lo), min(r_hi, core_hi)
        if c_lo == c_hi:
            ts.append(c_lo)
        t_best, p_best = math.nan, -math.inf
        if ts:
            tt = np.array(ts)
            vs = term.value_at(tt)
            k = int(np.argmax(vs))
            t_best, p_best = float(tt[k]), float(vs[k])
        if c_lo < c_hi:
            p_lo, p_hi = _dense_partition(points, c_lo, c_hi, _INITIAL_PIECES, t_ref)
            res = _maximise(
                term.feat, term.value, term.upper, p_lo, p_hi, np.zeros(p_lo.size, dtype=np.int64), 1,
                atol=atol, rtol=rtol, t_ref=t_ref,
                floor=-math.inf if floor is None else floor,
                parts=_PEAK_PARTS, refine=term.refine if term.second_order else None,
            )
            if float(res.best[0]) > p_best:
                t_best, p_best = float(res.t[0]), float(res.best[0])
        return t_best, p_best

    def region(ell: float) -> Interval:
        w_lo, w_hi = term.window(ell)
        return max(lo, w_lo), min(hi, w_hi)

    # The product exceeds ell only where every factor does: search there
    # first. Without a level, ell is half the best of a few samples taken
    # where the product can exceed _PEAK_FLOOR (so the peak, >= that best,
    # lies in the window at ell and nothing outside it matters).
    if level is None:
        ell = _PEAK_FLOOR
        s_lo, s_hi = region(ell)
        c_lo, c_hi = max(s_lo, core_lo), min(s_hi, core_hi)
        if s_lo <= s_hi:
            ts = [interior_point(s_lo, min(s_hi, core_lo))] if s_lo < core_lo else []
            if s_hi > core_hi:
                ts.append(interior_point(max(s_lo, core_hi), s_hi))
            samples = np.concatenate((np.linspace(c_lo, c_hi, _INITIAL_PIECES + 1) if c_lo <= c_hi else np.zeros(0),
                                      np.array(ts)))
            p_s = float(np.max(term.value_at(samples))) if samples.size else 0.0
            if p_s > 2.0 * ell:
                ell = 0.5 * p_s
    else:
        ell = level
    w_lo, w_hi = region(ell)
    if w_lo <= w_hi:
        t_best, p_best = best_over(w_lo, w_hi, ell)
        if p_best > ell and math.isfinite(t_best):
            return Peak(t_best, p_best)
    if level is not None:
        return None
    t_best, p_best = best_over(lo, hi, None)
    if not math.isfinite(t_best) or p_best <= 0.0:
        return Peak(term.t_any if not math.isfinite(t_best) else t_best, max(p_best, 0.0))
    return _polish(term, t_best, p_best)


_POLISH_OFFSETS = np.concatenate((-(2.0 ** (-0.25 * np.arange(100.0))), 2.0 ** (-0.25 * np.arange(100.0))))


def _polish(term: _Product, t_best: float, p_best: float) -> Peak:
    """Refine the branch and bound's best sample by one vectorised look at
    offsets +-w 2^(-k/4) about it (any nearby peak offset d then has a sample
    within ~20% of d); the value returned is always attained at the time
    returned."""
    ts = t_best + (1e-3 * (1.0 + abs(t_best))) * _POLISH_OFFSETS
    vs = term.value_at(ts)
    k = int(np.argmax(vs))
    if vs[k] > p_best:
        return Peak(float(ts[k]), float(vs[k]))
    return Peak(t_best, p_best)


def _check_level(name: str, level: float) -> None:
    if not (isinstance(level, (int, float)) and 0.0 < level < 1.0):
        raise InvalidInput(f"{name} must be in (0, 1), got {level!r}")


@quiet
def pair_peak(
    tr_i: Trajectory,
    sigma_i: float,
    zone_i: Interval,
    tr_j: Trajectory,
    sigma_j: float,
    zone_j: Interval,
    atol: float = 1e-12,
    rtol: float = 1e-5,
    *,
    model_i: RobotModel = PAPER,
    model_j: RobotModel = PAPER,
    cache: OccupancyCache | None = None,
) -> Peak:
    """The largest pointwise conflict probability max_t P_i(t) * P_j(t) (paper eq. 11).

    tr_i, tr_j: the planned trajectories (their t_start is each robot's t0).
    sigma_i, sigma_j: noises, >= 0 (units of each robot's noise clock).
    zone_i, zone_j: the conflict zone on each path, m.
    atol, rtol: the true supremum is at most p + max(atol, rtol * p).
    model_i, model_j: each robot's presence and noise clock (default: the
        paper's robot, absent before its start and gone after its arrival).
    cache: reuse occupancies built before (a coordinator's); default none.

    Searches all t in (-inf, inf). With both sigmas 0 the answer is exactly
    1 when the robots occupy their open zones at a common time, else exactly 0.
    """
    return _peak_of(_pair(tr_i, sigma_i, zone_i, model_i, tr_j, sigma_j, zone_j, model_j, cache), atol,
                    rtol) or Peak(tr_i.t_start, 0.0)


def _pair(tr_i: Trajectory, sigma_i: float, zone_i: Interval, model_i: RobotModel, tr_j: Trajectory,
          sigma_j: float, zone_j: Interval, model_j: RobotModel, cache: OccupancyCache | None) -> _Product:
    ti = occupancy_of(tr_i, sigma_i, zone_i, model=model_i, cache=cache, who="robot i: ", det_tol=DET_TOL)
    tj = occupancy_of(tr_j, sigma_j, zone_j, model=model_j, cache=cache, who="robot j: ", det_tol=DET_TOL)
    return _Product((ti, tj))


@quiet
def exceed_window(tr: Trajectory, sigma: float, zone: Interval, level: float, *, model: RobotModel = PAPER,
                  cache: OccupancyCache | None = None) -> Interval:
    """A time interval outside which P(t) <= level for this robot and zone
    (closed form, conservative; empty when lo >= hi; ends may be infinite
    when the robot stands in the zone before its start or after its
    arrival). With the pair-check tolerance of pair_conflict, so a pair
    whose windows at level do not meet has no conflict at level: a cheap
    filter before pair_conflict."""
    _check_level("level", level)
    term = occupancy_of(tr, sigma, zone, model=model, cache=cache, det_tol=DET_TOL)
    if term.deterministic:
        return term.time_inside()
    return term.cover_window(level)


@quiet
def pair_conflict(
    tr_i: Trajectory,
    sigma_i: float,
    zone_i: Interval,
    tr_j: Trajectory,
    sigma_j: float,
    zone_j: Interval,
    level: float,
    atol: float = 1e-12,
    rtol: float = 1e-5,
    *,
    model_i: RobotModel = PAPER,
    model_j: RobotModel = PAPER,
    cache: OccupancyCache | None = None,
) -> Peak | None:
    """Whether max_t P_i(t) * P_j(t) exceeds ``level``, for conflict detection.

    Returns None when the supremum is certified <= level; otherwise the peak
    as pair_peak gives it (p > level, an attained value; the true supremum is
    at most p + max(atol, rtol * p)). level: in (0, 1). model_i, model_j,
    cache: as pair_peak.

    The product exceeds level only where both factors do, so the search is
    confined to the intersection of the two robots' closed-form windows at
    level (see Occupancy.proximity); when they do not meet the answer is None
    at once. Within it the branch and bound drops intervals whose bound is
    <= level. Bounds converge as intervals shrink, but a supremum exactly at
    level is only approached: intervals narrower than 1e-12 relative are
    then judged by their sampled values.
    """
    _check_level("level", level)
    return _peak_of(_pair(tr_i, sigma_i, zone_i, model_i, tr_j, sigma_j, zone_j, model_j, cache), atol, rtol,
                    float(level))


@quiet
def zone_probability(tr: Trajectory, sigma: float, zone: Interval, t: ArrayLike, *, model: RobotModel = PAPER,
                     cache: OccupancyCache | None = None) -> Array:
    """P_i(t): chance that the robot following ``tr`` with noise ``sigma`` lies in
    ``zone`` (path interval, m) at time(s) t (vectorised): 0 while it does not
    exist (``model``: before its start unless present, after its arrival
    unless it stays); its t0 is tr.t_start."""
    return occupancy_of(tr, sigma, zone, model=model, cache=cache).prob(t)


@quiet
def active_windows(tr_i: Trajectory, sigma_i: float, zone_i: Interval, p_eps: float, *,
                   model: RobotModel = PAPER, cache: OccupancyCache | None = None) -> list[Interval]:
    """The open time intervals where P_i(t) > p_eps, each end taken on its outer
    side (within ~1e-15 relative of the true crossing). Ends may be +-inf
    (a present robot standing in its zone before its start, a staying one
    parked in it after its arrival with P above p_eps). With sigma 0 it is
    exactly the occupancy of the open zone."""
    _check_level("p_eps", p_eps)
    return occupancy_of(tr_i, sigma_i, zone_i, model=model, cache=cache, who="robot i: ")._windows_at(p_eps)
