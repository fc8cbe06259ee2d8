"""Robot-robot risk: pair peaks and conflicts (the paper's eq. 9-11).

Robots i and j are independent, so the pointwise conflict probability at a
crossing with zones [a_i, b_i] and [a_j, b_j] is P_i(t) P_j(t), each factor
an Occupancy. pair_peak finds its supremum over all t, including the
extensions before the starts and after the arrivals; pair_conflict only
whether it exceeds a level, confined to where both factors exceed that
level (their closed-form windows), which is usually empty.

The product search is a branch and bound (bnb._maximise) on time intervals
with two bounds: the product of the factors' rectangle bounds (its excess
over the values shrinks like the interval's width), and, refining it on the
intervals the first keeps, a second-order bound in log space: (log P)'' >=
E[l''] for the log-density l of the truncated normal, bounded by interval
arithmetic, so log(product) lies below its chord plus K/2 (t - t1)(t2 - t)
(gaussian._log_curvature_lower, _quadratic_upper). Its excess shrinks like
the width squared, so a peak is settled about one split after the first
partition. It assumes s = sigma sqrt(t - t0) and is used only when every
factor is noisy and allows it (Occupancy.second_order).

Tolerances. pair_peak returns an attained value; the true supremum is at
most p + max(atol, rtol * p) (defaults 1e-12, 1e-5). pair_conflict(level)
returns None only when the supremum is certified <= level (intervals
narrower than 1e-12 relative, reached only when the supremum touches the
level, are judged by their samples). With sigma = 0 both are exact: a
noiseless robot's zone is taken tolerances.DET_TOL narrower on each side, so
that trajectories touching a box corner, as optimal ones do, are not turned
into conflicts by round-off.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidInput
from ..model import Interval, Trajectory
from ..tolerances import DET_TOL
from ._arrays import Array, quiet, rep
from .bnb import _INITIAL_PIECES, _dense_partition, _maximise, _MaxResult, _partition
from .gaussian import _log_curvature_lower, _prob_d, _quadratic_upper, _s_peak
from .occupancy import Occupancy, OccupancyCache, occupancy_of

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
    """The product of the terms' probabilities, for the branch and bound.

    Features: row 0 the time, then each quantity's rows for all terms
    together (positions, stds, speeds, accelerations, probabilities), so one
    reshape lays the terms side by side and every bound is one numpy pass
    for all terms. value() multiplies the stored probabilities, exactly as
    zone_probability(...) * zone_probability(...) would."""

    def __init__(self, terms: Sequence[Occupancy]) -> None:
        self.terms = tuple(terms)
        self.nt = len(terms)
        # the second-order bound needs every factor noisy and on the elapsed-time clock
        self.second_order = all(not term.deterministic and term.second_order for term in terms)
        self._cen = np.array([0.5 * (t.a + t.b) for t in terms])
        self._hal = np.array([0.5 * (t.b - t.a) for t in terms])
        self._t0 = np.array([t.t0 for t in terms])
        self._consts: dict[int, tuple[Array, Array, Array]] = {}

    def consts(self, n: int) -> tuple[Array, Array, Array]:
        hit = self._consts.get(n)
        if hit is None:
            hit = self._consts[n] = (np.repeat(self._cen, n), np.repeat(self._hal, n), np.repeat(self._t0, n))
        return hit

    def feat(self, t: Array) -> Array:
        kin = [term.kinematics(t) for term in self.terms]
        q = np.concatenate([kk[0] for kk in kin]) if self.nt > 1 else kin[0][0]
        s = np.concatenate([kk[1] for kk in kin]) if self.nt > 1 else kin[0][1]
        cs, hs, _ = self.consts(t.size)
        p = _prob_d(np.abs(q - cs), s, hs)
        rows = [t, *(kk[r] for r in range(4) for kk in kin), *p.reshape(self.nt, -1)]
        return np.vstack(rows)

    def value(self, x: Array) -> Array:
        out: Array = x[1 + 4 * self.nt :].prod(axis=0)
        return out

    def upper(self, x_lo: Array, x_hi: Array) -> Array:
        """The product of the terms' rectangle bounds (its excess over the
        values shrinks like the width)."""
        nt, n = self.nt, x_lo.shape[1]
        cs, hs, _ = self.consts(n)
        xl = x_lo[1 : 1 + 2 * nt].reshape(2, nt * n)
        xh = x_hi[1 : 1 + 2 * nt].reshape(2, nt * n)
        d = np.maximum(np.maximum(cs - xh[0], xl[0] - cs), 0.0)
        out: Array = _prob_d(d, _s_peak(d, xl[1], xh[1], hs), hs).reshape(nt, n).prod(axis=0)
        return out

    def refine(self, x_lo: Array, x_hi: Array) -> Array:
        """A second-order bound in log space (see _quadratic_upper), when
        every term is noisy and allows it (else NaN): its excess over the
        values shrinks like the square of the width, so the search near a
        peak ends after a level or two."""
        nt, n = self.nt, x_lo.shape[1]
        if not self.second_order:
            return np.full(n, np.nan)
        cs, hs, t0s = self.consts(n)
        xl = x_lo[1:].reshape(_ROWS, nt * n)
        xh = x_hi[1:].reshape(_ROWS, nt * n)
        t1 = rep(x_lo[0], nt)
        t2 = rep(x_hi[0], nt)
        curv = _log_curvature_lower(cs - hs, cs + hs, t0s, t1, t2, xl, xh).reshape(nt, n).sum(axis=0)
        g = np.log(np.concatenate((xl[4], xh[4]))).reshape(2, nt, n).sum(axis=1)
        return _quadratic_upper(x_lo[0], x_hi[0], g[0], g[1], curv)



def _finite_point(lo: float, hi: float) -> float:
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    if math.isfinite(lo):
        return lo + 1.0
    if math.isfinite(hi):
        return hi - 1.0
    return 0.0


def _peak_of(terms: Sequence[Occupancy], atol: float, rtol: float, level: float | None = None) -> Peak | None:
    """Supremum over all t of the product of the terms' probabilities.

    With a level: None when the supremum is certified <= level, else the
    peak as without one (its p > level)."""
    det_lo, det_hi = -math.inf, math.inf
    for term in terms:
        if term.deterministic:
            o_lo, o_hi = term.time_inside()
            det_lo, det_hi = max(det_lo, o_lo), min(det_hi, o_hi)
    stoch = [term for term in terms if not term.deterministic]
    t_any = terms[0].tr.t_start
    if det_lo >= det_hi:
        return None if level is not None else Peak(t_any, 0.0)
    # Before every noisy robot has started, all are deterministic: the
    # product is 1 exactly on the common occupancy, and 1 is the maximum.
    t_det = min((term.t0 for term in stoch), default=math.inf)
    lo_all, hi_all = det_lo, min(det_hi, t_det)
    for term in stoch:
        o_lo, o_hi = term.time_inside()
        lo_all, hi_all = max(lo_all, o_lo), min(hi_all, o_hi)
    if lo_all < hi_all:
        return Peak(_finite_point(lo_all, hi_all), 1.0)
    if not stoch:
        return None if level is not None else Peak(t_any, 0.0)
    d_lo = max(det_lo, t_det)
    if d_lo >= det_hi:
        return None if level is not None else Peak(t_any, 0.0)
    points: list[float] = []
    for term in terms:
        points.extend(term.breakpoints())
    prod = _Product(terms)
    # The product exceeds ell only where every factor does: search there
    # first. Without a level, ell is half the best of a few samples taken
    # where the product can exceed _PEAK_FLOOR (so the peak, >= that best,
    # lies in the window at ell and nothing outside it matters).

    def window(lvl: float) -> Interval:
        w_lo, w_hi = d_lo, det_hi
        for term in stoch:
            c_lo, c_hi = term.cover_window(lvl)
            w_lo, w_hi = max(w_lo, c_lo), min(w_hi, c_hi)
        return w_lo, w_hi

    def search(lo: Array, hi: Array, floor: float | None) -> _MaxResult:
        return _maximise(
            prod.feat, prod.value, prod.upper, lo, hi, np.zeros(lo.size, dtype=np.int64), 1,
            atol=atol, rtol=rtol, t_ref=t_det,
            floor=-math.inf if floor is None else floor,
            parts=_PEAK_PARTS, refine=prod.refine if prod.second_order else None,
        )

    if level is None:
        ell = _PEAK_FLOOR
        s_lo, s_hi = window(ell)
        if s_lo < s_hi and math.isfinite(s_hi):
            ts = np.linspace(s_lo, s_hi, _INITIAL_PIECES + 1)
            p_s = float(np.max(prod.value(prod.feat(ts))))
            if p_s > 2.0 * ell:
                ell = 0.5 * p_s
    else:
        ell = level
    w_lo, w_hi = window(ell)
    if w_lo < w_hi:
        lo, hi = _dense_partition(points, w_lo, w_hi, _INITIAL_PIECES, t_det)
        res = search(lo, hi, ell)
        t_best, p_best = float(res.t[0]), float(res.best[0])
        if p_best > ell and math.isfinite(t_best):
            return Peak(t_best, p_best)
    if level is not None:
        return None
    lo, hi = _partition(points, d_lo, det_hi)
    res = search(lo, hi, None)
    t_best = float(res.t[0])
    p_best = float(res.best[0])
    if not math.isfinite(t_best) or p_best <= 0.0:
        return Peak(t_any if not math.isfinite(t_best) else t_best, max(p_best, 0.0))
    return _polish(terms, t_best, p_best, lo)


_POLISH_OFFSETS = np.concatenate((-(2.0 ** (-0.25 * np.arange(100.0))), 2.0 ** (-0.25 * np.arange(100.0))))


def _polish(terms: Sequence[Occupancy], t_best: float, p_best: float, lo: Array) -> Peak:
    """Refine the branch and bound's best sample by one vectorised look at
    offsets +-w 2^(-k/4) about it (any nearby peak offset d then has a sample
    within ~20% of d); the value returned is always attained at the time
    returned."""
    ts = t_best + (1e-3 * (1.0 + abs(t_best))) * _POLISH_OFFSETS
    prod = _Product(terms)
    vs = prod.value(prod.feat(ts))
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
    cache: OccupancyCache | None = None,
) -> Peak:
    """The largest pointwise conflict probability max_t P_i(t) * P_j(t) (paper eq. 11).

    tr_i, tr_j: the planned trajectories (their t_start is each robot's t0).
    sigma_i, sigma_j: noises, m/sqrt(s), >= 0.
    zone_i, zone_j: the conflict zone on each path, m.
    atol, rtol: the true supremum is at most p + max(atol, rtol * p).
    cache: reuse occupancies built before (a coordinator's); default none.

    Searches all t in (-inf, inf), including the extensions before the starts
    and after the arrivals. With both sigmas 0 the answer is exactly 1 when
    the robots occupy their open zones at a common time, else exactly 0.
    """
    ti = occupancy_of(tr_i, sigma_i, zone_i, cache=cache, who="robot i: ", det_tol=DET_TOL)
    tj = occupancy_of(tr_j, sigma_j, zone_j, cache=cache, who="robot j: ", det_tol=DET_TOL)
    peak = _peak_of((ti, tj), atol, rtol)
    assert peak is not None
    return peak


@quiet
def exceed_window(tr: Trajectory, sigma: float, zone: Interval, level: float, *,
                  cache: OccupancyCache | None = None) -> Interval:
    """A time interval outside which P(t) <= level for this robot and zone
    (closed form, conservative; empty when lo >= hi). With the pair-check
    tolerance of pair_conflict, so a pair whose windows at level do not meet
    has no conflict at level: a cheap filter before pair_conflict."""
    _check_level("level", level)
    term = occupancy_of(tr, sigma, zone, cache=cache, det_tol=DET_TOL)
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
    cache: OccupancyCache | None = None,
) -> Peak | None:
    """Whether max_t P_i(t) * P_j(t) exceeds ``level``, for conflict detection.

    Returns None when the supremum is certified <= level; otherwise the peak
    as pair_peak gives it (p > level, an attained value; the true supremum is
    at most p + max(atol, rtol * p)). level: in (0, 1). cache: as pair_peak.

    The product exceeds level only where both factors do, so the search is
    confined to the intersection of the two robots' closed-form windows at
    level (see Occupancy.proximity); when they do not meet the answer is None
    at once. Within it the branch and bound drops intervals whose bound is
    <= level. Bounds converge as intervals shrink, but a supremum exactly at
    level is only approached: intervals narrower than 1e-12 relative are
    then judged by their sampled values.
    """
    _check_level("level", level)
    ti = occupancy_of(tr_i, sigma_i, zone_i, cache=cache, who="robot i: ", det_tol=DET_TOL)
    tj = occupancy_of(tr_j, sigma_j, zone_j, cache=cache, who="robot j: ", det_tol=DET_TOL)
    return _peak_of((ti, tj), atol, rtol, float(level))


@quiet
def zone_probability(tr: Trajectory, sigma: float, zone: Interval, t: ArrayLike, *,
                     cache: OccupancyCache | None = None) -> Array:
    """P_i(t): chance that the robot following ``tr`` with noise ``sigma`` lies in
    ``zone`` (path interval, m) at time(s) t (vectorised); its t0 is tr.t_start."""
    return occupancy_of(tr, sigma, zone, cache=cache).prob(t)


@quiet
def active_windows(tr_i: Trajectory, sigma_i: float, zone_i: Interval, p_eps: float, *,
                   cache: OccupancyCache | None = None) -> list[Interval]:
    """The open time intervals where P_i(t) > p_eps, each end taken on its outer
    side (within ~1e-15 relative of the true crossing). Ends may be +-inf
    (a robot waiting in its zone forever with sigma 0, or entering from
    t = -inf). With sigma 0 it is exactly the occupancy of the open zone."""
    _check_level("p_eps", p_eps)
    return occupancy_of(tr_i, sigma_i, zone_i, cache=cache, who="robot i: ")._windows_at(p_eps)
