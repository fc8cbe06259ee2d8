"""Following zones: the headway band's gap probability, and its cover (docs/model.md, section 4).

In a following zone (a shared stretch driven the same way; geometry.py gives
its :class:`~pvtplan.model.Band` ``(d, c)``) robots i and j can touch only
when |p_j - p_i - d| < c. Their executed gap X_j - X_i - d is Gaussian,
N(p_j - p_i - d, s_i^2 + s_j^2) while both exist (the robots are
independent), so the chance of being inside the band is

    G(t) = P(|X_j(t) - X_i(t) - d| < c),

and the pair's conflict probability in the zone is bounded by the smaller
of the two upper bounds of contact, min(P_i(t) P_j(t), G(t)) (contact needs
both robots in their zones, and it needs the gap in the band).

Conflicts (band_peak). The supremum over t of the min is searched by the
generic branch and bound (bnb._maximise) with the min of the two factors'
certified bounds over a time interval [t1, t2]: the product of the zone
rectangle bounds (as pairs.py) and the gap's, from the gap's range there.
Both planned positions are non-decreasing, so the gap's mean lies in
[p_j(t1) - p_i(t2), p_j(t2) - p_i(t1)] - d, and its std sqrt(s_i^2 + s_j^2)
between its values at the ends (both clocks are non-decreasing); over such
a (mean, std) rectangle P(|N| < c) has the closed-form bound of gaussian.py.
An upper bound of a min is the min of upper bounds, so nothing is lost.
Outside [first start, last arrival] both robots stand still (at p = 0 before
their starts, at p = L parked after their arrivals): the value is a
constant there, evaluated once.

Regions (band_cover). In j's path-time plane, given i's plan, the gap
factor exceeds p_eps on the band {(t, q) : |q - p_i(t) - d| < h(t, q)},
h the half-width of {m : P(|N(m, S^2)| < c) > p_eps} for S^2 = s_i(t)^2 +
s_j(t, q)^2 (s_j from j's noise clock at (t, q)). The region the pair
forbids is the intersection of that band with the zone product's region
{P_i P_j > p_eps}, so its cover is the pairwise intersection of a cover of
each: the zone product's boxes (induced.py, any cover) and a staircase over
the band. A step [t_k, t_k+1] holds the box [p_i(t_k) + d - H_k,
p_i(t_k+1) + d + H_k], H_k a certified upper bound of h over the step (p_i is
non-decreasing, so the band at every t of the step lies inside); steps cut
i's motion every ``step`` x c of travel (a waiting leader stays inside one
step), and consecutive boxes overlap in position, so no trajectory passes
between them. A coarser step means fewer boxes and more lost headway
(a follower passes below the box's lower right corner, up to one step
behind where the band alone would let it be).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtri

from ..errors import InvalidInput
from ..model import Band, Box, Interval
from ..tolerances import DET_TOL
from ._arrays import Array, quiet
from .bnb import _INITIAL_PIECES, _dense_partition, _maximise
from .covers import _join_equal
from .gaussian import _half_width_upper, _prob, _prob_d, _prob_upper, _s_peak
from .occupancy import Occupancy
from .presence import RobotModel

__all__ = ["BAND_STEP", "band_cover", "band_forbidden", "band_peak", "gap_probability"]

#: Default step of the staircase, as a fraction of the band's half-width c
#: (a box per c/2 of the leader's travel).
BAND_STEP = 0.5
#: Pieces per split of the band's peak search.
_PEAK_PARTS = 16


class _Gap:
    """min(P_i P_j, G) for the branch and bound: features are the time and the
    rows (q_i, s_i, q_j, s_j) of both occupancies at each time."""

    def __init__(self, ti: Occupancy, tj: Occupancy, band: Band, det_tol: float) -> None:
        self.ti, self.tj = ti, tj
        self.d, self.c = float(band.offset), float(band.half)
        # noiseless (S = 0), the band is taken det_tol narrower, as a zone is
        # (touching at the band's edge, as optimal plans do, is no conflict)
        self.c_det = self.c - det_tol if self.c > 2.0 * det_tol else self.c

    def feat(self, t: Array) -> Array:
        q_i, s_i = self.ti.eval(t)
        q_j, s_j = self.tj.eval(t)
        return np.vstack((t, q_i, s_i, q_j, s_j))

    def _half(self, s: Array) -> Array:
        out: Array = np.where(s > 0.0, self.c, self.c_det)
        return out

    def gap(self, x: Array) -> Array:
        """G from features (both robots existing)."""
        s = np.hypot(x[2], x[4])
        return _prob_d(np.abs(x[3] - x[1] - self.d), s, self._half(s))

    def value(self, x: Array) -> Array:
        ti, tj = self.ti, self.tj
        prod = _prob(x[1], x[2], ti.a, ti.b) * _prob(x[3], x[4], tj.a, tj.b)
        out: Array = np.minimum(prod, self.gap(x))
        return out

    def gap_range(self, x_lo: Array, x_hi: Array) -> tuple[Array, Array]:
        """The range of the gap's mean m = q_j - q_i - d over each interval.

        Both positions are non-decreasing, so m lies in [q_j(t1) - q_i(t2),
        q_j(t2) - q_i(t1)] - d. Within one piece of both motions (the searches
        cut at every segment end) m is a quadratic with second derivative
        A = a_j - a_i, read at the midpoint: through its end values it is
        m1 + (m2 - m1) u / w + (A / 2) u (u - w), whose range over [0, w] is
        exact; it is used where it reproduces m at the midpoint (so on an
        interval over a cut, which the searches never make, only the first
        range counts)."""
        m1 = x_lo[3] - x_lo[1] - self.d
        m2 = x_hi[3] - x_hi[1] - self.d
        lo = x_lo[3] - x_hi[1] - self.d
        hi = x_hi[3] - x_lo[1] - self.d
        t1, t2 = x_lo[0], x_hi[0]
        w = t2 - t1
        mid = 0.5 * (t1 + t2)
        qi, _, _, ai = self.ti.kinematics(mid)
        qj, _, _, aj = self.tj.kinematics(mid)
        acc = aj - ai
        chord = 0.5 * (m1 + m2)
        fit = chord - 0.125 * acc * w * w
        ok = np.isfinite(w) & (np.abs(fit - (qj - qi - self.d)) <= 1e-9 * (1.0 + np.abs(fit)))
        with np.errstate(all="ignore"):
            u = 0.5 * w - (m2 - m1) / (acc * w)
            inner = ok & (acc != 0.0) & (u > 0.0) & (u < w)
            vertex = m1 + (m2 - m1) * u / w + 0.5 * acc * u * (u - w)
        q_lo = np.minimum(m1, m2)
        q_hi = np.maximum(m1, m2)
        q_lo = np.where(inner, np.minimum(q_lo, vertex), q_lo)
        q_hi = np.where(inner, np.maximum(q_hi, vertex), q_hi)
        # the quadratic's range, widened by round-off, within the monotone one
        pad = 1e-12 * (1.0 + np.abs(q_lo) + np.abs(q_hi))
        lo = np.where(ok, np.maximum(lo, q_lo - pad), lo)
        hi = np.where(ok, np.minimum(hi, q_hi + pad), hi)
        return lo, hi

    def gap_upper(self, x_lo: Array, x_hi: Array) -> Array:
        m_lo, m_hi = self.gap_range(x_lo, x_hi)
        dist = np.maximum(np.maximum(m_lo, -m_hi), 0.0)
        s_lo = np.hypot(x_lo[2], x_lo[4])
        s_hi = np.hypot(x_hi[2], x_hi[4])
        half = self._half(s_hi)
        out: Array = _prob_d(dist, _s_peak(dist, s_lo, s_hi, half), half)
        return out

    def upper(self, x_lo: Array, x_hi: Array) -> Array:
        ti, tj = self.ti, self.tj
        prod = (_prob_upper(x_lo[1], x_hi[1], x_lo[2], x_hi[2], ti.a, ti.b)
                * _prob_upper(x_lo[3], x_hi[3], x_lo[4], x_hi[4], tj.a, tj.b))
        out: Array = np.fmin(prod, self.gap_upper(x_lo, x_hi))
        return out


def _product_window(terms: Sequence[Occupancy], level: float) -> Interval:
    """Times outside which P_i P_j <= level (each factor must exceed it)."""
    lo, hi = -math.inf, math.inf
    for term in terms:
        w = term.time_inside() if term.deterministic else term.cover_window(level)
        lo, hi = max(lo, w[0]), min(hi, w[1])
    return lo, hi


@quiet
def band_peak(ti: Occupancy, tj: Occupancy, band: Band, atol: float = 1e-12, rtol: float = 1e-5,
              level: float | None = None, det_tol: float = DET_TOL) -> tuple[float, float] | None:
    """sup_t min(P_i(t) P_j(t), G(t)) for a following zone, and a time where it
    is attained, as (t, p).

    ti, tj: the two robots' occupancies of their zone intervals (built with
        the pair-check tolerance); band: the zone's band oriented as
        |p_j - p_i - offset| < half (ConflictZone.band_for(j)).
    atol, rtol: the true supremum is at most p + max(atol, rtol * p).
    level: when given, None when the supremum is certified <= level (the
        search then keeps to where the zone product exceeds level).
    det_tol: with no drift at all, the band is taken this much narrower.

    Call under np.errstate(all="ignore") (the module's public functions do).
    """
    fn = _Gap(ti, tj, band, det_tol)
    e_lo, e_hi = max(ti.exists[0], tj.exists[0]), min(ti.exists[1], tj.exists[1])
    w_lo, w_hi = e_lo, e_hi
    if level is not None:
        p_lo, p_hi = _product_window((ti, tj), level)
        w_lo, w_hi = max(w_lo, p_lo), min(w_hi, p_hi)
    t_any = min(ti.t0, tj.t0)
    none = None if level is not None else (t_any, 0.0)
    if not w_lo < w_hi:
        return none
    m_lo, m_hi = min(ti.t0, tj.t0), max(ti.t1, tj.t1)
    best_t, best = t_any, -math.inf
    # Before both starts and after both arrivals nothing moves: one value each.
    for lo, hi, at in ((w_lo, min(w_hi, m_lo), m_lo - 1.0), (max(w_lo, m_hi), w_hi, m_hi + 1.0)):
        if lo < hi:
            t = min(max(at, lo), hi)
            v = float(fn.value(fn.feat(np.array([t])))[0])
            if v > best:
                best_t, best = t, v
    if level is not None and best > level:
        return (best_t, best)
    lo, hi = max(w_lo, m_lo), min(w_hi, m_hi)
    if lo < hi:
        # every segment end of both motions is a cut (gap_range needs pieces)
        points = [*ti.breakpoints(), *tj.breakpoints()]
        points += [g.t_end for term in (ti, tj) for g in term.tr.segments]
        a_lo, a_hi = _dense_partition(points, lo, hi, _INITIAL_PIECES, m_lo)
        floor = -math.inf if level is None else level
        res = _maximise(fn.feat, fn.value, fn.upper, a_lo, a_hi, np.zeros(a_lo.size, dtype=np.int64), 1,
                        atol=atol, rtol=rtol, t_ref=m_lo, floor=floor, parts=_PEAK_PARTS)
        if float(res.best[0]) > best:
            best_t, best = float(res.t[0]), float(res.best[0])
    if level is not None:
        return (best_t, best) if best > level else None
    return (best_t, max(best, 0.0))


@quiet
def gap_probability(ti: Occupancy, tj: Occupancy, band: Band, t: ArrayLike, det_tol: float = 0.0) -> Array:
    """G(t) = P(|X_j(t) - X_i(t) - offset| < half) at time(s) t (0 where either
    robot does not exist); band oriented as in band_peak."""
    tt = np.asarray(t, dtype=float)
    flat = tt.ravel()
    fn = _Gap(ti, tj, band, det_tol)
    g = fn.gap(fn.feat(flat))
    gone = np.zeros(flat.shape, dtype=bool)
    for term in (ti, tj):
        gone |= (flat < term.exists[0]) | (flat > term.exists[1])
    g[gone] = 0.0
    return g.reshape(tt.shape)


# --------------------------------------------------------------------------
# The band in the follower's plane


def _check_step(step: float) -> None:
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise InvalidInput(f"band step must be a number > 0 (a fraction of the band's half-width), got {step!r}")


class _Plane:
    """What j's plane needs: its noise clock, start and length."""

    def __init__(self, sigma: float, model: RobotModel, t0: float, length: float) -> None:
        if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma >= 0):
            raise InvalidInput(f"robot j: sigma must be a finite number >= 0, got {sigma!r}")
        if not (math.isfinite(t0) and math.isfinite(length) and length > 0):
            raise InvalidInput(f"robot j: t0 and path length must be finite (length > 0), got {t0!r}, {length!r}")
        self.sigma, self.model, self.t0, self.length = float(sigma), model, float(t0), float(length)

    def std_range(self, t_lo: float, t_hi: float, q_lo: float, q_hi: float) -> tuple[float, float]:
        """Bounds of j's drift std at any (t, q) of the rectangle at which j can be.

        distance clock: sigma sqrt(q), q within [0, L]. time clock: sigma
        sqrt(t - t0) while j drives or waits; once parked at q = L its clock
        is frozen at its (unknown) arrival, so where the rectangle reaches L
        the lower bound is 0."""
        if self.sigma == 0.0:
            return 0.0, 0.0
        if self.model.noise == "distance":
            lo = min(max(q_lo, 0.0), self.length)
            hi = min(max(q_hi, 0.0), self.length)
            return self.sigma * math.sqrt(lo), self.sigma * math.sqrt(hi)
        hi = self.sigma * math.sqrt(max(t_hi - self.t0, 0.0)) if math.isfinite(t_hi) else math.inf
        lo = 0.0 if q_hi >= self.length else self.sigma * math.sqrt(max(t_lo - self.t0, 0.0))
        return lo, hi

    def std_at(self, t: Array, q: Array) -> Array:
        """j's drift std at (t, q) for a robot that has not parked (plots)."""
        if self.sigma == 0.0:
            return np.zeros(np.broadcast(t, q).shape)
        if self.model.noise == "distance":
            out: Array = self.sigma * np.sqrt(np.clip(q, 0.0, self.length)) + 0.0 * t
            return out
        out = self.sigma * np.sqrt(np.maximum(t - self.t0, 0.0)) + 0.0 * q
        return out


def _step_half(c: float, k: float, p_eps: float, si: tuple[float, float], plane: _Plane, t_lo: float, t_hi: float,
               centre_lo: float, centre_hi: float) -> float:
    """A certified upper bound of h(t, q) over a step.

    h(S) <= c + k S (P(|N(m, S^2)| < c) <= Phi((c - |m|) / S)), increasing in
    S; so with S0 an upper bound of S anywhere, the band lies within c + k S0
    of the centres, which bounds the q, hence j's std, of every point of the
    region; _half_width_upper then bounds h over that std range (h is not
    monotone in S), and the restriction is iterated (each bound holds given
    the previous one, so the smallest holds)."""
    s_i_lo, s_i_hi = si
    if plane.sigma == 0.0:
        s_j_cap = 0.0
    elif plane.model.noise == "distance":
        s_j_cap = plane.sigma * math.sqrt(plane.length)
    else:
        s_j_cap = plane.std_range(t_lo, t_hi, -math.inf, -math.inf)[1]
    h = c + k * math.hypot(s_i_hi, s_j_cap)
    for _ in range(3):
        sj_lo, sj_hi = plane.std_range(t_lo, t_hi, centre_lo - h, centre_hi + h)
        s_lo, s_hi = math.hypot(s_i_lo, sj_lo), math.hypot(s_i_hi, sj_hi)
        bound = float(_half_width_upper(np.array([s_lo]), np.array([s_hi]), np.array([p_eps]), 2.0 * c)[0])
        new = min(h, c + k * s_hi, bound)
        if not new < h:
            break
        h = new
    return h


def _steps(ti: Occupancy, t_lo: float, t_hi: float, delta: float) -> list[Interval]:
    """Cut [t_lo, t_hi] (ends may be infinite) where i has travelled another
    delta since the last cut, and at its start and arrival (where it starts
    and stops moving); a wait lies within one step."""
    cuts = [t_lo]
    lo, hi = max(t_lo, ti.t0), min(t_hi, ti.t1)
    if lo < hi:
        if lo > t_lo:
            cuts.append(lo)
        q0, q1 = (float(x) for x in ti.position(np.array([lo, hi])))
        n = int(math.floor((q1 - q0) / delta))
        for k in range(1, n + 1):
            t = ti.first_reach(q0 + k * delta, strict=False)
            if cuts[-1] < t < hi:
                cuts.append(t)
        if hi < t_hi:
            cuts.append(hi)
    cuts.append(t_hi)
    return [(a, b) for a, b in zip(cuts, cuts[1:]) if a < b]


@quiet
def band_cover(ti: Occupancy, band: Band, boxes: Sequence[Box], sigma_j: float, model_j: RobotModel, t0_j: float,
               length_j: float, p_eps: float, step: float = BAND_STEP) -> list[Box]:
    """Boxes in robot j's plane covering where a following zone forbids j to be,
    given robot i's plan: the zone product's cover ``boxes`` (induced.py)
    intersected with a staircase over the band.

    ti: i's occupancy of its zone interval (its plan, noise and model);
    band: oriented for j, |p_j - p_i - offset| < half (ConflictZone.band_for(j));
    boxes: a cover of {P_i P_j > p_eps} in j's plane (kind and source kept);
    sigma_j, model_j, t0_j, length_j: j's noise, model, start and path length;
    p_eps: in (0, 1); step: the staircase's step, a fraction of the half-width
    (a box per step x half of i's travel).

    Every box is the intersection of a product box with a step's box, so a
    point outside them all has P_i P_j <= p_eps or G <= p_eps. Boxes may
    reach t = +-inf where the product boxes do.
    """
    _check_step(step)
    if not (isinstance(p_eps, (int, float)) and 0.0 < p_eps < 1.0):
        raise InvalidInput(f"p_eps must be in (0, 1), got {p_eps!r}")
    plane = _Plane(sigma_j, model_j, t0_j, length_j)
    c, d = float(band.half), float(band.offset)
    k = max(float(-ndtri(p_eps)), 0.0)
    delta = step * c
    out: list[Box] = []
    for box in boxes:
        if box.empty:
            continue
        for t_a, t_b in _steps(ti, box.t_lo, box.t_hi, delta):
            q_i, s_i = ti.eval(np.array([t_a, t_b]))
            centre_lo, centre_hi = float(q_i[0]) + d, float(q_i[1]) + d
            h = _step_half(c, k, p_eps, (float(s_i[0]), float(s_i[1])), plane, t_a, t_b, centre_lo, centre_hi)
            p_lo, p_hi = max(box.p_lo, centre_lo - h), min(box.p_hi, centre_hi + h)
            if p_lo < p_hi and h > 0.0:
                out.append(Box(t_a, t_b, p_lo, p_hi, kind=box.kind, source=box.source))
    return _join_equal(out)


@quiet
def band_forbidden(ti: Occupancy, band: Band, sigma_j: float, model_j: RobotModel, t0_j: float, length_j: float,
                   p_eps: float, t_grid: ArrayLike, q_grid: ArrayLike) -> NDArray[np.bool_]:
    """Brute-force mask [len(t_grid), len(q_grid)] of {(t, q) : G(t, q) > p_eps}
    in j's plane (j not parked; 0 where i does not exist), for tests and plots;
    the region a following zone forbids is this AND the zone product's."""
    plane = _Plane(sigma_j, model_j, t0_j, length_j)
    tt = np.asarray(t_grid, dtype=float)
    qq = np.asarray(q_grid, dtype=float)
    q_i, s_i = ti.eval(tt)
    s_j = plane.std_at(tt[:, None], qq[None, :])
    s = np.hypot(s_i[:, None], s_j)
    dist = np.abs(qq[None, :] - q_i[:, None] - float(band.offset))
    g = _prob_d(dist.ravel(), s.ravel(), float(band.half)).reshape(dist.shape)
    gone = (tt < ti.exists[0]) | (tt > ti.exists[1])
    g[gone, :] = 0.0
    out: NDArray[np.bool_] = g > p_eps
    return out
