"""Gaussian drift model and box covers of the regions it forbids.

Implements the paper's Sections 3.2 and 4.1-4.3 (eq. 3-15) as DESIGN.md
section 3 states them.

Noise model. The executed position of a robot is its planned position plus
``sigma * W(t - t0)``, W a standard Brownian motion and t0 the robot's start
time (``trajectory.t_start``), so at time t it is Gaussian with standard
deviation ``s(t) = sigma * sqrt(max(t - t0, 0))``. The chance that it lies in
the path interval [a, b] while planned at q is

    P(q, t) = Phi((b - q) / s) - Phi((a - q) / s),

and when s = 0 it is exactly the indicator of the open interval a < q < b, so
sigma = 0 gives the deterministic answers exactly. One exception, for pair
checks only (pair_peak, pair_conflict): a noiseless robot's zone is taken
DET_TOL = 1e-6 m narrower on each side, so that trajectories touching a box
corner, as optimal ones do, are not turned into conflicts by round-off.

Reliability. Maxima over time and the set of times where a probability
exceeds a level are found by branch and bound on time intervals, never by
fixed-step sampling. Over a time interval a monotone trajectory's planned
position lies between its values at the ends and s between its values at the
ends, and over such a (position, s) rectangle the largest and smallest P have
closed forms (P falls with the distance to the zone centre; in s it falls, or
rises then falls with its peak at s*^2 = d L / ln((d + L/2) / (d - L/2))).
Intervals whose upper bound cannot beat the best value found are discarded,
the rest are split, so no peak can be stepped over. Infinite time ranges
(a robot that stops inside a zone stays there forever) are searched with
intervals that reach to +inf, whose bounds use s -> inf and are split
geometrically; P decays like 1 / s there, so the search ends.

Making it fast without losing that (per-call numpy overhead dominates, so
the aim is few vectorised passes):

- Windows first. P > level needs the planned position within k s(t) of the
  zone (k = Phi^-1(1 - level)) and s(t) < L / (level sqrt(2 pi)); with the
  trajectory's first-reach times (and a closed form in the run-out) this
  gives a time interval outside which P <= level (_Term.proximity). Every
  search starts on such an interval, cut into ~32 pieces.
- Products (pair peaks, conflicts, half-widths) are also bounded to second
  order: (log P)'' >= E[l''] for the log-density l of the truncated normal,
  bounded over an interval by interval arithmetic (_log_curvature_lower),
  so log(product) lies below its chord plus K/2 (t - t1)(t2 - t). Its excess
  shrinks like the width squared (the rectangle bound's like the width), so
  a peak is settled about one split after the first partition.
- Level sets place their cuts at Newton-located crossings, graded outward
  (x1.5), so one pass of bound classification decides nearly every piece.
- Half-widths are searched in probability space: h(t) > H exactly when
  P_i(t) P_j(c + H, t) > p_eps, so only new candidates need a root of h.
- Terms (trajectory, sigma, zone, t0) are memoised by trajectory identity,
  with their windows per level; sigma = 0 stays closed form.
All estimates (Newton roots, sample maxima) only place cuts or pick the
window's level: every discarded interval is discarded by a certified bound.

Box covers are conservative: every half-width used in a box is a certified
upper bound of the true supremum (the largest sampled half-width widened by
the tolerance, certified by the bound of every discarded interval), at most
1e-4 relative (+1e-6 m) above it, and every root of a window is bracketed to
~1e-13 relative and taken on its outer side. Half-widths come from Newton's
method on the concave log P started above the root, so they never fall
short either.

Tolerances and limits. pair_peak returns an attained value; the true
supremum is at most p + max(atol, rtol * p) (defaults 1e-12, 1e-5).
pair_conflict(level) returns None only when the supremum is certified
<= level (intervals narrower than 1e-12 relative, reached only when the
supremum touches the level, are judged by their samples). A window crossing
is accepted once an undecided interval no wider than 1e-5 (relative to the
elapsed time) has ends of different sign; a crossing that enters and leaves
again inside such an interval would be missed, which needs P_i to wiggle
across p_eps within that width. Speed (one core, numpy; benchmarks/
bench_risk.py, grid(6) trajectories, cold memo): pair_peak median ~0.36 ms
(sigma 0.1) / ~0.55 ms (0.5), pair_conflict ~0.05-0.07 ms (~0.5 ms when
it finds a conflict), induced_region_cover ~0.66 / 0.76 ms, active_windows
~0.33 ms; sigma = 0 answers are closed form (~20 us).

Trajectories must be non-decreasing in position (robots never reverse,
DESIGN.md section 1); the functions raise InvalidInput otherwise.
"""

from __future__ import annotations

import bisect
import functools
import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable, NamedTuple, ParamSpec, Sequence, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import erf, log_ndtr, ndtr, ndtri

from .errors import InvalidInput
from .model import COVERS, Box, Interval, Trajectory

__all__ = [
    "Peak",
    "active_windows",
    "drift_std",
    "exact_forbidden",
    "induced_region_cover",
    "obstacle_cover",
    "obstacle_forbidden",
    "clear_cache",
    "pair_conflict",
    "pair_peak",
    "prob_inside",
    "region_half_width",
    "zone_probability",
]

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
P = ParamSpec("P")
R = TypeVar("R")

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_SQRT_E = math.sqrt(math.e)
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
#: Tolerances of the searches for the largest half-width of a region: the
#: width used in a box is a certified upper bound, at most this far above the
#: true largest half-width (m, relative).
_WIDTH_ATOL = 1e-6
_WIDTH_RTOL = 1e-4
#: Pieces of the first partition of a search (fewer numpy levels after it).
_INITIAL_PIECES = 32
#: A pair's peak is first searched where both probabilities exceed this
#: (closed-form windows); only a peak below it needs the search over all t.
_PEAK_FLOOR = 1e-100
#: Pieces per split in the half-width search.
_WIDTH_PARTS = 16
#: Pieces per split in the peak search.
_PEAK_PARTS = 64
#: Stand-in for an infinite elapsed time in a run-in or run-out (s).
_FAR = 1e150
#: Samples of the window used by the ``paper`` cover of a known obstacle.
PAPER_SAMPLES = 32


# --------------------------------------------------------------------------
# The noise model
# --------------------------------------------------------------------------


def drift_std(sigma: float, t: ArrayLike, t0: float) -> Array:
    """Standard deviation of the drift at time(s) t, m: sigma * sqrt(max(t - t0, 0)).

    sigma: noise, m/sqrt(s), >= 0 (0 gives exactly 0 at every t, also t = inf).
    t: time(s), s; t0: the robot's start time, s.
    """
    if not sigma >= 0:
        raise InvalidInput(f"sigma must be >= 0, got {sigma}")
    tt = np.asarray(t, dtype=float)
    if sigma == 0.0:
        return np.zeros_like(tt)
    out: Array = sigma * np.sqrt(np.maximum(tt - t0, 0.0))
    return out


def prob_inside(q: ArrayLike, s: ArrayLike, a: ArrayLike, b: ArrayLike) -> Array:
    """Chance that a Gaussian N(q, s^2) lies in [a, b] (vectorised, broadcast).

    Where s == 0 it is exactly the indicator of the open interval a < q < b.
    Uses upper tails when the interval lies beyond q, so tiny values keep their
    relative accuracy. A position q = +-inf gives 0.
    """
    qq, ss, aa, bb = np.broadcast_arrays(
        np.asarray(q, dtype=float),
        np.asarray(s, dtype=float),
        np.asarray(a, dtype=float),
        np.asarray(b, dtype=float),
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (aa - qq) / ss
        v = (bb - qq) / ss
        p = np.where(u > 0.0, ndtr(-u) - ndtr(-v), ndtr(v) - ndtr(u))
    det = ss <= 0.0
    if np.any(det):
        p = np.where(det, ((aa < qq) & (qq < bb)).astype(float), p)
    p = np.where(np.isinf(qq), 0.0, p)
    out: Array = np.maximum(p, 0.0)
    return out


def _prob(q: Array, s: Array, a: float, b: float) -> Array:
    """prob_inside for 1-D float arrays of one shape and scalar a < b (no checks)."""
    c = 0.5 * (a + b)
    return _prob_d(np.abs(q - c), s, 0.5 * (b - a))


def _prob_d(d: Array, s: Array, half: float | Array) -> Array:
    """P for planned positions at distance d >= 0 from the centre of a zone of
    half-length ``half``: Phi((half - d)/s) - Phi(-(half + d)/s), both terms
    lower tails when the zone lies beyond the position, so tiny values keep
    their relative accuracy. s = 0 gives the open indicator d < half (the
    0/0 at d = half is a NaN, which fmax turns into 0), as do s = inf or an
    infinite d (0)."""
    p: Array = np.fmax(ndtr((half - d) / s) - ndtr((-half - d) / s), 0.0)
    return p


def _quiet(func: Callable[P, R]) -> Callable[P, R]:
    """Run ``func`` with floating-point warnings off: the internals divide by
    zero and overflow on purpose (s = 0, t = inf) and handle the results."""

    @functools.wraps(func)
    def run(*args: P.args, **kwargs: P.kwargs) -> R:
        with np.errstate(all="ignore"):
            return func(*args, **kwargs)

    return run


@_quiet
def region_half_width(s: ArrayLike, r: ArrayLike, length: float) -> Array:
    """Half-width h of {q : P(q) > r} for an interval of the given length, m.

    The set is the open interval (c - h, c + h) around the interval's centre c
    (P is symmetric and falls with |q - c|); h = 0 means it is empty (even the
    centre has P <= r). With s == 0 it is length / 2 when r < 1, else 0.

    The value is approached from above by Newton's method on the concave
    log P, so it is never below the true half-width (up to rounding): boxes
    built from it are covers.
    """
    ss, rr = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(r, dtype=float))
    return _half_width(ss.ravel(), rr.ravel(), float(length), 1e-14).reshape(ss.shape)


def _half_width(ss: Array, rr: Array, length: float, step_tol: float = 1e-10) -> Array:
    """region_half_width for 1-D arrays; Newton stops once its relative step is
    below step_tol (its iterates stay above the root, so any stop is an upper
    estimate)."""
    half = 0.5 * length
    out = np.zeros(ss.shape)
    det = ss <= 0.0
    out[det & (rr < 1.0)] = half
    out[rr <= 0.0] = np.inf
    idx = np.flatnonzero(~det & (rr < 1.0) & (rr > 0.0))
    if idx.size:
        sv = ss[idx]
        rv = rr[idx]
        ell = length / sv
        centre = erf(ell / (2.0 * math.sqrt(2.0)))
        ok = centre > rv
        if not ok.all():
            idx, sv, rv, ell = idx[ok], sv[ok], rv[ok], ell[ok]
        if idx.size:
            y = _solve_extension(ell, rv, step_tol)
            out[idx] = np.maximum(half + sv * y, 0.0)
    return out


def _solve_extension(ell: Array, r: Array, step_tol: float) -> Array:
    """Root y >= -ell/2 of G(y) = Phi(-y) - Phi(-y - ell) = r, from above.

    G is log-concave, so Newton's method on log G - log r started above the
    root stays above it and converges monotonically. Two starting upper
    bounds: G(y) <= Phi(-y) gives y <= Phi^-1(1 - r); G(y) <= ell phi(y) (for
    y >= 0) gives y <= sqrt(2 ln(ell / (r sqrt(2 pi)))).
    """
    k = -ndtri(r)
    log_r = np.log(r)
    arg = np.log(ell) - log_r - _LOG_SQRT_2PI
    y = np.minimum(k, np.sqrt(2.0 * np.maximum(arg, 0.0)))
    for _ in range(60):
        la = log_ndtr(-y)
        lg = la + np.log(-np.expm1(log_ndtr(-y - ell) - la))
        slope = np.exp(-0.5 * (y + ell) ** 2 - _LOG_SQRT_2PI - lg) - np.exp(-0.5 * y * y - _LOG_SQRT_2PI - lg)
        step = (lg - log_r) / slope
        step[~np.isfinite(step)] = 0.0
        y = y - step
        if np.all(np.abs(step) <= step_tol * (1.0 + np.abs(y))):
            break
    out: Array = np.maximum(y, -0.5 * ell)
    return out


# --------------------------------------------------------------------------
# Bounds over (position, s) rectangles
# --------------------------------------------------------------------------


def _prob_upper(p_lo: Array, p_hi: Array, s_lo: Array, s_hi: Array, a: float, b: float) -> Array:
    """Largest P over planned positions in [p_lo, p_hi] and s in [s_lo, s_hi]."""
    c = 0.5 * (a + b)
    half = 0.5 * (b - a)
    d = np.maximum(np.maximum(c - p_hi, p_lo - c), 0.0)
    return _prob_d(d, _s_peak(d, s_lo, s_hi, half), half)


def _s_peak(d: Array, s_lo: Array, s_hi: Array, half: float | Array) -> Array:
    """The s in [s_lo, s_hi] where P at distance d from the centre is largest:
    P falls with s inside the zone (d < half) and rises then falls outside,
    peaking at s*^2 = d L / ln((d + L/2) / (d - L/2)) (NaN inside: fmax/fmin
    skip it). P is discontinuous at s = 0 on the zone's edge (the open
    indicator gives 0, the limit s -> 0+ gives 1/2): the supremum over
    (0, s_hi] is the limit, so a tiny positive s is used whenever the range
    has any."""
    s_star = np.sqrt(d * (2.0 * half) / np.log((d + half) / (d - half)))
    s_use = np.fmin(np.fmax(s_star, s_lo), s_hi)
    out: Array = np.maximum(s_use, np.minimum(s_hi, 1e-300))
    return out


def _prob_lower(p_lo: Array, p_hi: Array, s_lo: Array, s_hi: Array, a: float, b: float) -> Array:
    """Smallest P over the same rectangle (P is quasi-concave in s)."""
    c = 0.5 * (a + b)
    half = 0.5 * (b - a)
    far = np.maximum(np.abs(p_lo - c), np.abs(p_hi - c))
    return np.minimum(_prob_d(far, s_lo, half), _prob_d(far, s_hi, half))


def _half_width_upper(s_lo: Array, s_hi: Array, r: Array, length: float) -> Array:
    """An upper bound of region_half_width(s, r', length) over s in [s_lo, s_hi], r' >= r.

    With x(l) = (h - L/2) / s the extension in units of s, x grows with
    l = L / s, so on [s_lo, s_hi] the extension z = s x is at most z(s_lo)
    when that is <= 0 and at most z(s_lo) s_hi / s_lo otherwise (x(inf) =
    Phi^-1(1 - r) when s_lo = 0). A second bound from P <= L phi / s,
    z <= s sqrt(2 ln(A / s)) with A = L / (r sqrt(2 pi)), stays finite as
    s_hi -> inf. Empty at s_lo means empty on the whole range (the centre's P
    falls with s).
    """
    half = 0.5 * length
    h_lo = _half_width(s_lo, r, length)
    z_lo = h_lo - half
    k = -ndtri(np.minimum(r, 1.0))
    z_a = np.where(
        s_lo > 0.0,
        np.where(z_lo <= 0.0, z_lo, z_lo * (s_hi / s_lo)),
        np.maximum(0.0, np.where(s_hi > 0.0, s_hi * k, 0.0)),
    )
    big_a = length / (r * math.sqrt(2.0 * math.pi))
    sp = np.minimum(np.maximum(big_a / _SQRT_E, s_lo), s_hi)
    z_b = np.where((sp > 0.0) & (sp < big_a), sp * np.sqrt(2.0 * np.log(big_a / sp)), 0.0)
    z_b[np.isnan(z_b)] = np.inf
    z_a[np.isnan(z_a)] = np.inf
    out: Array = np.where(h_lo <= 0.0, 0.0, half + np.minimum(z_a, z_b))
    return out


# --------------------------------------------------------------------------
# A robot's term: trajectory, noise and zone
# --------------------------------------------------------------------------


class _Term:
    """One robot's probability of being in its zone, as a function of time.

    Built once per (trajectory, sigma, zone, t0) and memoised (see _make_term):
    the segment arrays, the occupancy, the breakpoints and the active windows
    per level are kept with it.
    """

    __slots__ = (
        "tr", "sigma", "t0", "a", "b", "_bounds", "_ref", "_p", "_v", "_acc", "_cap_lo", "_cap_hi",
        "_occ", "_bps", "_windows", "_reach", "_table", "_prox", "_ends", "_sorted",
    )

    def __init__(self, tr: Trajectory, sigma: float, t0: float, a: float, b: float) -> None:
        self.tr = tr
        self.sigma = sigma
        self.t0 = t0
        self.a = a
        self.b = b
        segs = tr.segments
        # One lookup table for the segments and both extensions: index 0 is the
        # run-in before the start, the last the run-out after the arrival. The
        # elapsed time in a piece is clipped to the piece, so zero speeds never
        # meet infinite times (no 0 * inf); an infinite time runs out to
        # +-1e150 m, as good as infinite for every probability.
        vs, ve = tr.v_start, tr.v_arrival
        self._bounds = np.array([g.t for g in segs] + [tr.arrival_time])
        self._ref = np.array([tr.t_start] + [g.t for g in segs] + [tr.arrival_time])
        self._p = np.array([0.0] + [g.p for g in segs] + [tr.path_length])
        self._v = np.array([vs if vs > 0.0 else 0.0] + [g.v for g in segs] + [ve if ve > 0.0 else 0.0])
        self._acc = np.array([0.0] + [g.a for g in segs] + [0.0])
        self._cap_lo = np.array([-_FAR if vs > 0.0 else 0.0] + [0.0] * len(segs) + [0.0])
        self._cap_hi = np.array([0.0] + [g.dt for g in segs] + [_FAR if ve > 0.0 else 0.0])
        self._table = np.vstack((self._ref, self._cap_lo, self._cap_hi, self._p, self._v, 0.5 * self._acc))
        self._ends = [g.p_end for g in segs]
        self._sorted = all(self._ends[i] <= self._ends[i + 1] for i in range(len(segs) - 1))
        self._occ = (self._first_reach(a, strict=True), self._first_reach(b, strict=False))
        bps = [g.t for g in segs] + [tr.arrival_time, t0]
        bps.extend(x for x in self._occ if math.isfinite(x))
        self._bps = bps
        self._windows: dict[float, list[Interval]] = {}
        self._reach: dict[tuple[float, bool], float] = {}
        self._prox: dict[float, Interval] = {}

    @property
    def deterministic(self) -> bool:
        return self.sigma == 0.0

    def position(self, t: Array) -> Array:
        """Planned position at times t (1-D), as Trajectory.at, also at t = +-inf."""
        co = self._table.take(self._bounds.searchsorted(t, "right"), axis=1)
        dt = np.minimum(np.maximum(t - co[0], co[1]), co[2])
        p: Array = co[3] + dt * (co[4] + co[5] * dt)
        return p

    def eval(self, t: Array) -> tuple[Array, Array]:
        """Planned position and drift std at times t (1-D)."""
        return self.position(t), self.std(t)

    def kinematics(self, t: Array) -> tuple[Array, Array, Array, Array]:
        """Planned position, drift std, speed and acceleration at times t (1-D)."""
        co = self._table.take(self._bounds.searchsorted(t, "right"), axis=1)
        dt = np.minimum(np.maximum(t - co[0], co[1]), co[2])
        q = co[3] + dt * (co[4] + co[5] * dt)
        v = co[4] + 2.0 * co[5] * dt
        return q, self.std(t), v, 2.0 * co[5]

    def prob_and_slope(self, t: Array) -> tuple[Array, Array]:
        """P(t) and dP/dt at finite times t > t0 (1-D; noisy terms only)."""
        co = self._table.take(self._bounds.searchsorted(t, "right"), axis=1)
        dt = np.minimum(np.maximum(t - co[0], co[1]), co[2])
        q = co[3] + dt * (co[4] + co[5] * dt)
        dq = co[4] + 2.0 * co[5] * dt
        s = self.std(t)
        ds = (0.5 * self.sigma * self.sigma) / s
        u = (self.a - q) / s
        w = (self.b - q) / s
        p = _prob(q, s, self.a, self.b)
        phi_u = np.exp(-0.5 * u * u)
        phi_w = np.exp(-0.5 * w * w)
        slope: Array = (dq * (phi_u - phi_w) + ds * (u * phi_u - w * phi_w)) / (s * math.sqrt(2.0 * math.pi))
        return p, slope

    def std(self, t: Array) -> Array:
        if self.sigma == 0.0:
            return np.zeros(t.shape)
        out: Array = self.sigma * np.sqrt(np.maximum(t - self.t0, 0.0))
        return out

    def prob(self, t: ArrayLike) -> Array:
        tt = np.asarray(t, dtype=float)
        flat = tt.ravel()
        return _prob(self.position(flat), self.std(flat), self.a, self.b).reshape(tt.shape)

    def occupancy(self) -> Interval:
        """The open time interval (possibly empty or unbounded) of a < p(t) < b."""
        return self._occ

    def breakpoints(self) -> list[float]:
        return self._bps

    def _first_reach(self, x: float, strict: bool) -> float:
        """_first_reach(self.tr, x, strict), finding the segment by bisection
        when the segment ends are sorted (they are unless a speed is a hair
        below 0)."""
        if not self._sorted:
            return _first_reach(self.tr, x, strict)
        tr = self.tr
        vs = tr.v_start
        if vs > 0.0:
            if x < 0.0:
                return tr.t_start + x / vs
        elif (0.0 > x) if strict else (0.0 >= x):
            return -math.inf
        ends = self._ends
        k = bisect.bisect_right(ends, x) if strict else bisect.bisect_left(ends, x)
        if k < len(ends):
            seg = tr.segments[k]
            if seg.dt > 0.0:
                if (seg.p > x) if strict else (seg.p >= x):
                    return seg.t
                dx = x - seg.p
                disc = math.sqrt(max(seg.v * seg.v + 2.0 * seg.a * dx, 0.0))
                den = seg.v + disc
                tau = 2.0 * dx / den if den > 0.0 else 0.0
                return seg.t + min(max(tau, 0.0), seg.dt)
            return seg.t
        ve = tr.v_arrival
        if ve > 0.0:
            return tr.arrival_time + max(x - tr.path_length, 0.0) / ve
        return math.inf

    def cover_window(self, level: float) -> Interval:
        """An interval outside which P(t) <= level at every t (noisy terms):
        the hull of the occupancy before t0 (s = 0 there) and proximity()."""
        o_lo, o_hi = self._occ
        p_lo, p_hi = self.proximity(level)
        pre = o_lo < min(o_hi, self.t0)
        if p_lo < p_hi:
            return (min(o_lo, p_lo), p_hi) if pre else (p_lo, p_hi)
        return (o_lo, min(o_hi, self.t0)) if pre else (math.inf, -math.inf)

    def reach(self, x: float, strict: bool) -> float:
        key = (x, strict)
        hit = self._reach.get(key)
        if hit is None:
            hit = self._reach[key] = self._first_reach(x, strict)
        return hit

    def proximity(self, level: float) -> Interval:
        """A time interval [lo, hi] within [t0, inf) outside which P(t) <= level
        for every t >= t0 (closed form, conservative; empty when lo >= hi).

        P > level needs the planned position within k s(t) of the zone, k =
        Phi^-1(1 - level) (P <= Phi((q - a)/s) and <= Phi((b - q)/s)), and
        s(t) < L / (level sqrt(2 pi)) (P <= L / (s sqrt(2 pi))). With S an
        upper bound of s over the candidate times, q(t) < b + k S bounds the
        last time (iterated, each step only shrinks it) and q(t) > a - k S the
        first; q is non-decreasing, so both are first-reach times. In the
        run-out (constant speed) q - k s - b is a quadratic in sqrt(t - t0),
        so the last time there has a closed form. Memoised per level.
        """
        hit = self._prox.get(level)
        if hit is None:
            hit = self._prox[level] = self._proximity(level)
        return hit

    def _proximity(self, level: float) -> Interval:
        sigma, t0, tr = self.sigma, self.t0, self.tr
        k = max(float(-ndtri(level)), 0.0)
        length = self.b - self.a
        t_hi = t0 + (length / (level * sigma * math.sqrt(2.0 * math.pi))) ** 2
        ve, ta = tr.v_arrival, tr.arrival_time
        if ve > 0.0 and ta > t0:
            # In the run-out q = L + ve (t - ta): with u = sqrt(t - t0),
            # q - k s - b = ve u^2 - k sigma u + (L - b - ve (ta - t0)) is
            # > 0 beyond its larger root (and everywhere when it has none).
            c = tr.path_length - self.b - ve * (ta - t0)
            disc = (k * sigma) ** 2 - 4.0 * ve * c
            t_out = ta
            if disc >= 0.0:
                u = (k * sigma + math.sqrt(disc)) / (2.0 * ve)
                t_out = max(ta, t0 + u * u)
            t_hi = min(t_hi, t_out * (1.0 + 1e-12) + 1e-12)
        for _ in range(2):
            s_hi = sigma * math.sqrt(max(t_hi - t0, 0.0))
            t_new = self._first_reach(self.b + k * s_hi, strict=False)
            if not t_new < t_hi:
                break
            t_hi = t_new
        s_hi = sigma * math.sqrt(max(t_hi - t0, 0.0))
        t_lo = max(t0, self._first_reach(self.a - k * s_hi, strict=True))
        return (t_lo, t_hi)


#: Memo of built terms, keyed by the trajectory's identity and the term's
#: numbers; each entry holds its trajectory, so an id is never reused while
#: its entry lives (trajectories are immutable). Least recently used first.
_TERMS: OrderedDict[tuple[int, float, float, float, float], _Term] = OrderedDict()
_TERMS_MAX = 1024


def clear_cache() -> None:
    """Forget the memoised per-trajectory terms (benchmarks, tests)."""
    _TERMS.clear()


#: Spatial tolerance, m, of a noiseless robot's zone occupancy (see _make_term).
DET_TOL = 1e-6


def _make_term(tr: Trajectory, sigma: float, zone: Interval, t0: float | None = None, who: str = "",
               det_tol: float = 0.0) -> _Term:
    if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"{who}sigma must be a finite number >= 0, got {sigma!r}")
    a, b = float(zone[0]), float(zone[1])
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise InvalidInput(f"{who}zone must be a finite interval with a < b, got {zone!r}")
    if sigma == 0.0 and b - a > 2.0 * det_tol > 0.0:
        # for pair checks a noiseless robot counts as inside only when det_tol
        # past the edge: planners pass box corners exactly, and round-off of
        # 1e-15 m must not turn a touch into a conflict (verify and simulate
        # use the same rule); covers keep the exact zone
        a, b = a + det_tol, b - det_tol
    t_0 = tr.t_start if t0 is None else float(t0)
    key = (id(tr), float(sigma), a, b, t_0)
    hit = _TERMS.get(key)
    if hit is not None and hit.tr is tr:
        _TERMS.move_to_end(key)
        return hit
    _check_monotone(tr, who)
    term = _Term(tr, float(sigma), t_0, a, b)
    _TERMS[key] = term
    if len(_TERMS) > _TERMS_MAX:
        _TERMS.popitem(last=False)
    return term


def _check_monotone(tr: Trajectory, who: str) -> None:
    for k, seg in enumerate(tr.segments):
        if min(seg.v, seg.v_end) < -1e-9 or seg.dt < 0:
            raise InvalidInput(
                f"{who}trajectory segment {k} must be non-decreasing with dt >= 0, "
                f"got v={seg.v}, v_end={seg.v_end}, dt={seg.dt}"
            )


def _first_reach(tr: Trajectory, x: float, strict: bool) -> float:
    """inf{t : p(t) >= x} (strict: p(t) > x) for a non-decreasing trajectory,
    including its extensions before the start and after the arrival."""

    def reached(value: float) -> bool:
        return value > x if strict else value >= x

    vs = tr.v_start
    t_start = tr.t_start
    if vs > 0.0:
        if x < 0.0:
            return t_start + x / vs
    elif reached(0.0):
        return -math.inf
    for seg in tr.segments:
        if reached(seg.p_end) and seg.dt > 0.0:
            if reached(seg.p):
                return seg.t
            dx = x - seg.p
            disc = math.sqrt(max(seg.v * seg.v + 2.0 * seg.a * dx, 0.0))
            den = seg.v + disc
            tau = 2.0 * dx / den if den > 0.0 else 0.0
            return seg.t + min(max(tau, 0.0), seg.dt)
        if reached(seg.p_end):
            return seg.t
    ve = tr.v_arrival
    if ve > 0.0:
        return tr.arrival_time + max(x - tr.path_length, 0.0) / ve
    return math.inf


@_quiet
def zone_probability(tr: Trajectory, sigma: float, zone: Interval, t: ArrayLike) -> Array:
    """P_i(t): chance that the robot following ``tr`` with noise ``sigma`` lies in
    ``zone`` (path interval, m) at time(s) t (vectorised); its t0 is tr.t_start."""
    return _make_term(tr, sigma, zone).prob(t)


# --------------------------------------------------------------------------
# Branch and bound on time intervals
# --------------------------------------------------------------------------

Features = Callable[[Array], Array]
Values = Callable[[Array], Array]
Bounds = Callable[[Array, Array], Array]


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


_A = TypeVar("_A", bound=np.ndarray)


def _rep(x: _A, k: int) -> _A:
    """x repeated k times end to end (np.tile for 1-D, without its overhead)."""
    out: _A = np.concatenate((x,) * k) if k > 1 else x  # type: ignore[assignment]
    return out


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
        _update_best(best, best_t, new_t, value(x_new), _rep(group, parts - 1))
        group = _rep(group, parts)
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


def _term_level_set(ti: _Term, w_lo: float, w_hi: float, level: float) -> list[Interval]:
    """{t in [w_lo, w_hi] : P(t) > level} for a noisy term (w_hi finite), as
    merged intervals with each end on its outer side (a cover of the set).

    Same decisions as _level_set, reached in about one pass: the window is
    cut into _INITIAL_PIECES pieces; in each piece whose ends straddle the
    level the crossing is located by Newton steps (vectorised), and ends are
    added at r +- d 1.5^k (d ~ 4e-14 relative) out to the piece's ends.
    Every piece is then classified by its bounds over the (position, s)
    rectangle (wholly above, wholly below); a piece narrower than the root
    width whose end values straddle the level holds the crossing (taken on
    its outer side; the piece at the Newton root is already ~1e-13 wide); any
    other undecided piece goes on to _level_set. The Newton root only places
    the cuts: a poor one costs time, never correctness."""
    a, b, t0 = ti.a, ti.b, ti.t0
    lo, hi = _dense_partition(ti.breakpoints(), w_lo, w_hi, _INITIAL_PIECES, t0)
    pts = np.append(lo, hi[-1])
    vals = ti.prob(pts)
    above = vals > level
    k = np.flatnonzero(above[:-1] != above[1:])
    if k.size:
        k_lo, k_hi = pts[k], pts[k + 1]
        f_lo, f_hi = vals[k] - level, vals[k + 1] - level
        r = k_hi - f_hi * (k_hi - k_lo) / (f_hi - f_lo)
        r = np.where((r > k_lo) & (r < k_hi), r, 0.5 * (k_lo + k_hi))
        for _ in range(6):
            p, dp = ti.prob_and_slope(r)
            step = (p - level) / dp
            r = np.minimum(np.maximum(r - step, k_lo), k_hi)
            if np.all(np.abs(step) <= 1e-13 * (1.0 + np.abs(r))):
                break
        r[~np.isfinite(r)] = 0.5 * (k_lo + k_hi)[~np.isfinite(r)]
        d0 = 4e-14 * (1.0 + np.abs(r))
        n_g = int(np.ceil(math.log(max(float(np.max((k_hi - k_lo) / d0)), 2.0)) / math.log(1.5))) + 1
        off = d0[:, None] * 1.5 ** np.arange(n_g, dtype=float)[None, :]
        new = np.hstack((r[:, None] - off, r[:, None] + off))
        new = new[(new > k_lo[:, None]) & (new < k_hi[:, None])]
        pts = np.sort(np.concatenate((pts, new)))  # a repeated point only makes an empty piece
    q, s = ti.eval(pts)
    v = _prob(q, s, a, b)
    p_lo, p_hi = pts[:-1], pts[1:]
    ub = _prob_upper(q[:-1], q[1:], s[:-1], s[1:], a, b)
    lb = _prob_lower(q[:-1], q[1:], s[:-1], s[1:], a, b)
    inside = lb > level
    und = (ub > level) & ~inside
    v_up = v > level
    width = p_hi - p_lo
    narrow = und & (v_up[:-1] != v_up[1:]) & (width <= _ROOT_WIDTH * (1.0 + np.abs(p_lo - t0)))
    rest = und & ~narrow
    found_lo = [p_lo[inside]]
    found_hi = [p_hi[inside]]

    def feat(t: Array) -> Array:
        return np.vstack(ti.eval(t))

    def value(x: Array) -> Array:
        return _prob(x[0], x[1], a, b)

    if narrow.any():
        rl, rh = p_lo[narrow], p_hi[narrow]
        entering = v_up[1:][narrow]
        if np.all(width[narrow] <= 1e-13 * (1.0 + np.abs(rl))):
            b_lo, b_hi = rl, rh
        else:
            b_lo, b_hi = _bracket_roots(feat, value, level, rl, rh)
        found_lo.append(np.where(entering, b_lo, rl))
        found_hi.append(np.where(entering, rh, b_hi))
    if rest.any():

        def upper(x_lo: Array, x_hi: Array) -> Array:
            return _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        def lower(x_lo: Array, x_hi: Array) -> Array:
            return _prob_lower(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        for w in _level_set(feat, value, upper, lower, p_lo[rest], p_hi[rest], level, t0):
            found_lo.append(np.array([w[0]]))
            found_hi.append(np.array([w[1]]))
    return _merge(np.concatenate(found_lo), np.concatenate(found_hi))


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


# --------------------------------------------------------------------------
# Known obstacles (paper eq. 4-8, Sec. 4.3 "dynamic obstacle simplification")
# --------------------------------------------------------------------------


def _check_common(sigma: float, p_eps: float, cover: str, pieces: int, who: str = "") -> None:
    if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"{who}sigma must be a finite number >= 0, got {sigma!r}")
    if not (isinstance(p_eps, (int, float)) and 0.0 < p_eps < 1.0):
        raise InvalidInput(f"p_eps must be in (0, 1), got {p_eps!r}")
    if cover not in COVERS:
        raise InvalidInput(f"cover must be one of {COVERS}, got {cover!r}")
    if not (isinstance(pieces, int) and pieces >= 1):
        raise InvalidInput(f"pieces must be an integer >= 1, got {pieces!r}")


def _equal_pieces(lo: float, hi: float, pieces: int) -> list[Interval]:
    if pieces == 1 or not math.isfinite(hi) or not math.isfinite(lo):
        return [(lo, hi)]
    edges = np.linspace(lo, hi, pieces + 1)
    return [(float(edges[k]), float(edges[k + 1])) for k in range(pieces)]


@_quiet
def obstacle_cover(
    box: Box, sigma: float, t0: float, p_eps: float, cover: str = "safe", pieces: int = 8
) -> list[Box]:
    """Boxes covering the planned positions where a known obstacle is hit with
    probability > p_eps (paper eq. 4-8 and Sec. 4.3).

    box: the obstacle (t_lo, t_hi) x (p_lo, p_hi) in the robot's path-time plane.
    sigma: the robot's noise, m/sqrt(s), >= 0; t0: its start time, s.
    p_eps: probability bound in (0, 1).
    cover: ``paper`` one box widened by the largest extension z over
        PAPER_SAMPLES evenly spaced instants of the window (the paper's
        construction; may miss the true largest z); ``safe`` one box widened by
        a certified upper bound of the largest z; ``tight`` the window cut into
        ``pieces`` equal parts, each widened by its own certified largest z.
    pieces: number of parts for ``tight`` (an unbounded window is not cut).

    At time t the forbidden planned positions are (c - w(t), c + w(t)) around
    the box centre c; the extension z(t) = w(t) - (p_hi - p_lo) / 2 grows then
    shrinks as s(t) grows. z is clipped at 0: a cover is never smaller than
    the obstacle. sigma = 0 returns the box unchanged. Returned boxes keep the
    obstacle's kind and source.
    """
    _check_common(sigma, p_eps, cover, pieces)
    length = box.p_hi - box.p_lo
    if sigma == 0.0 or box.empty or box.t_hi <= t0:
        return [box]
    half = 0.5 * length
    t_a = max(box.t_lo, t0)
    if cover == "paper":
        if math.isfinite(box.t_hi):
            ts = np.linspace(t_a, box.t_hi, PAPER_SAMPLES)
            z = float(np.max(region_half_width(drift_std(sigma, ts, t0), p_eps, length))) - half
            return [_widen(box, box.t_lo, box.t_hi, max(z, 0.0))]
        cover = "safe"
    parts = [(t_a, box.t_hi)] if cover == "safe" else _equal_pieces(t_a, box.t_hi, pieces)
    if cover == "tight" and t_a > box.t_lo:
        parts = [(box.t_lo, t_a)] + parts
    lo = np.array([p[0] for p in parts])
    hi = np.array([p[1] for p in parts])
    group = np.arange(len(parts), dtype=np.int64)

    def feat(t: Array) -> Array:
        return drift_std(sigma, t, t0)[None, :]

    def value(x: Array) -> Array:
        return _half_width(x[0], np.full(x.shape[1], p_eps), length)

    def upper(x_lo: Array, x_hi: Array) -> Array:
        return _half_width_upper(x_lo[0], x_hi[0], np.full(x_lo.shape[1], p_eps), length)

    res = _maximise(feat, value, upper, lo, hi, group, len(parts), atol=_WIDTH_ATOL, rtol=_WIDTH_RTOL, t_ref=t0)
    zs = np.maximum(res.bound - half, 0.0)
    boxes = [_widen(box, p[0], p[1], float(z)) for p, z in zip(parts, zs)]
    if cover == "safe":
        return [_widen(box, box.t_lo, box.t_hi, float(zs[0]))]
    return _join_equal(boxes)


def _widen(box: Box, t_lo: float, t_hi: float, z: float) -> Box:
    return Box(t_lo, t_hi, box.p_lo - z, box.p_hi + z, kind=box.kind, source=box.source)


def _join_equal(boxes: list[Box]) -> list[Box]:
    """Join neighbouring boxes (in time) with the same position range."""
    out: list[Box] = []
    for bx in boxes:
        if out and out[-1].t_hi == bx.t_lo and (out[-1].p_lo, out[-1].p_hi) == (bx.p_lo, bx.p_hi):
            prev = out.pop()
            bx = Box(prev.t_lo, bx.t_hi, bx.p_lo, bx.p_hi, kind=bx.kind, source=bx.source)
        out.append(bx)
    return out


@_quiet
def obstacle_forbidden(
    box: Box, sigma: float, t0: float, p_eps: float, t_grid: ArrayLike, q_grid: ArrayLike
) -> NDArray[np.bool_]:
    """Brute-force mask [len(t_grid), len(q_grid)] of the exact region
    {(t, q) : t_lo < t < t_hi, P(q, t) > p_eps} of a known obstacle (tests, plots)."""
    tt = np.asarray(t_grid, dtype=float)
    qq = np.asarray(q_grid, dtype=float)
    s = drift_std(sigma, tt, t0)[:, None]
    p = prob_inside(qq[None, :], s, box.p_lo, box.p_hi)
    within = ((tt > box.t_lo) & (tt < box.t_hi))[:, None]
    out: NDArray[np.bool_] = (p > p_eps) & within
    return out


# --------------------------------------------------------------------------
# Robot-robot risk (paper eq. 9-15)
# --------------------------------------------------------------------------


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

    def __init__(self, terms: Sequence[_Term]) -> None:
        self.terms = tuple(terms)
        self.nt = len(terms)
        self.noisy = all(not term.deterministic for term in terms)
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
        every term is noisy (else NaN): its excess over the values shrinks
        like the square of the width, so the search near a peak ends after a
        level or two."""
        nt, n = self.nt, x_lo.shape[1]
        if not self.noisy:
            return np.full(n, np.nan)
        cs, hs, t0s = self.consts(n)
        xl = x_lo[1:].reshape(_ROWS, nt * n)
        xh = x_hi[1:].reshape(_ROWS, nt * n)
        t1 = _rep(x_lo[0], nt)
        t2 = _rep(x_hi[0], nt)
        curv = _log_curvature_lower(cs - hs, cs + hs, t0s, t1, t2, xl, xh).reshape(nt, n).sum(axis=0)
        g = np.log(np.concatenate((xl[4], xh[4]))).reshape(2, nt, n).sum(axis=1)
        return _quadratic_upper(x_lo[0], x_hi[0], g[0], g[1], curv)


def _quadratic_upper(t1: Array, t2: Array, g1: Array, g2: Array, curv: Array) -> Array:
    """exp of the largest value over [t1, t2] of the chord of g (g1, g2 its
    values at the ends) plus K/2 (t - t1)(t2 - t), where g'' >= curv = -K
    there: an upper bound of exp(g) (g minus that parabola is convex, so
    below its chord). g is a sum of log P; NaN where the bound does not
    apply (a zero value at an end, an unbounded interval, no curvature
    bound)."""
    w = t2 - t1
    kk = np.maximum(-curv, 0.0)
    m = (g2 - g1) / w
    tc = np.minimum(np.maximum(0.5 * w + m / kk, 0.0), w)
    top = np.where(kk > 0.0, g1 + m * tc + 0.5 * kk * tc * (w - tc), np.maximum(g1, g2))
    out: Array = np.exp(top) * (1.0 + 1e-9)
    out[~(np.isfinite(top) & np.isfinite(w))] = np.nan
    return out


def _trunc_mean(u: Array, w: Array) -> Array:
    """Mean of a standard normal truncated to [u, w] (NaN where it underflows)."""
    den = np.where(u > 0.0, ndtr(-u) - ndtr(-w), ndtr(w) - ndtr(u))
    num = (np.exp(-0.5 * u * u) - np.exp(-0.5 * w * w)) * (1.0 / math.sqrt(2.0 * math.pi))
    out: Array = num / den
    return out


def _log_curvature_lower(a: Array, b: Array, t0: Array, t1: Array, t2: Array, xl: Array, xh: Array) -> Array:
    """A lower bound of d^2/dt^2 log P(t) over [t1, t2] (one segment of the
    trajectory; -inf or NaN where none is available).

    log P = log int_a^b exp(l_x(t)) dx with l_x = -(x - q)^2 / (2 s^2) - log s,
    so (log P)'' = E[l_x''] + Var(l_x') >= E[l_x''], the expectation under
    the normal truncated to the zone; with z = (x - q) / s, s = sigma sqrt(tau),
    tau = t - t0, v = q', A = q'':

        E[l''] = -v^2/s^2 + E[z] (A/s - 2 v/(tau s)) - E[z^2]/tau^2 + 1/(2 tau^2).

    Over the interval z ranges within [u, w] = [(a - q)/s, (b - q)/s]; E[z]
    rises with both ends (so its range is the truncated means at the lowest
    and highest corners); E[z^2] <= 1 when u < 0 < w, <= u^2 + 2 when u >= 0
    (z truncated to [u, inf) has E z^2 = 1 + u phi/Q < u^2 + 2, Birnbaum's
    bound on the Mills ratio), symmetrically for w <= 0, and always <=
    max(u^2, w^2); each term is bounded by interval arithmetic.
    """
    q_lo, q_hi = xl[0], xh[0]
    s_lo, s_hi = xl[1], xh[1]
    v_lo = np.maximum(np.minimum(xl[2], xh[2]), 0.0)
    v_hi = np.maximum(np.maximum(xl[2], xh[2]), 0.0)
    acc_lo = np.minimum(xl[3], xh[3])
    acc_hi = np.maximum(xl[3], xh[3])
    tau_lo = t1 - t0
    tau_hi = t2 - t0
    u_min = np.minimum((a - q_hi) / s_lo, (a - q_hi) / s_hi)
    u_max = np.maximum((a - q_lo) / s_lo, (a - q_lo) / s_hi)
    w_min = np.minimum((b - q_hi) / s_lo, (b - q_hi) / s_hi)
    w_max = np.maximum((b - q_lo) / s_lo, (b - q_lo) / s_hi)
    m = u_min.size
    tm = _trunc_mean(np.concatenate((u_min, u_max)), np.concatenate((w_min, w_max)))
    ez_lo = np.fmax(tm[:m], u_min)
    ez_hi = np.fmin(tm[m:], w_max)
    ez2 = np.minimum(
        np.maximum(u_min * u_min, w_max * w_max),
        np.maximum(
            np.maximum(np.where(u_max > 0.0, u_max * u_max + 2.0, 1.0), np.where(w_min < 0.0, w_min * w_min + 2.0, 1.0)),
            1.0,
        ),
    )
    inv_lo, inv_hi = 1.0 / s_hi, 1.0 / s_lo
    # A/s over A in [acc_lo, acc_hi], 1/s in [inv_lo, inv_hi] (> 0): linear in A
    as_lo = np.minimum(acc_lo * inv_lo, acc_lo * inv_hi)
    as_hi = np.maximum(acc_hi * inv_lo, acc_hi * inv_hi)
    c_lo = as_lo - 2.0 * v_hi * inv_hi / tau_lo
    c_hi = as_hi - 2.0 * v_lo * inv_lo / tau_hi
    t2_lo = np.minimum(np.minimum(ez_lo * c_lo, ez_lo * c_hi), np.minimum(ez_hi * c_lo, ez_hi * c_hi))
    out: Array = -(v_hi * inv_hi) ** 2 + t2_lo - ez2 / (tau_lo * tau_lo) + 0.5 / (tau_hi * tau_hi)
    out[~((tau_lo > 0.0) & (s_lo > 0.0))] = -np.inf
    return out


def _finite_point(lo: float, hi: float) -> float:
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    if math.isfinite(lo):
        return lo + 1.0
    if math.isfinite(hi):
        return hi - 1.0
    return 0.0


def _peak_of(terms: Sequence[_Term], atol: float, rtol: float, level: float | None = None) -> Peak | None:
    """Supremum over all t of the product of the terms' probabilities.

    With a level: None when the supremum is certified <= level, else the
    peak as without one (its p > level)."""
    det_lo, det_hi = -math.inf, math.inf
    for term in terms:
        if term.deterministic:
            o_lo, o_hi = term.occupancy()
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
        o_lo, o_hi = term.occupancy()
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
            parts=_PEAK_PARTS, refine=prod.refine if prod.noisy else None,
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


def _polish(terms: Sequence[_Term], t_best: float, p_best: float, lo: Array) -> Peak:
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


@_quiet
def pair_peak(
    tr_i: Trajectory,
    sigma_i: float,
    zone_i: Interval,
    tr_j: Trajectory,
    sigma_j: float,
    zone_j: Interval,
    atol: float = 1e-12,
    rtol: float = 1e-5,
) -> Peak:
    """The largest pointwise conflict probability max_t P_i(t) * P_j(t) (paper eq. 11).

    tr_i, tr_j: the planned trajectories (their t_start is each robot's t0).
    sigma_i, sigma_j: noises, m/sqrt(s), >= 0.
    zone_i, zone_j: the conflict zone on each path, m.
    atol, rtol: the true supremum is at most p + max(atol, rtol * p).

    Searches all t in (-inf, inf), including the extensions before the starts
    and after the arrivals. With both sigmas 0 the answer is exactly 1 when
    the robots occupy their open zones at a common time, else exactly 0.
    """
    ti = _make_term(tr_i, sigma_i, zone_i, who="robot i: ", det_tol=DET_TOL)
    tj = _make_term(tr_j, sigma_j, zone_j, who="robot j: ", det_tol=DET_TOL)
    peak = _peak_of((ti, tj), atol, rtol)
    assert peak is not None
    return peak


@_quiet
@_quiet
def exceed_window(tr: Trajectory, sigma: float, zone: Interval, level: float) -> Interval:
    """A time interval outside which P(t) <= level for this robot and zone
    (closed form, conservative; empty when lo >= hi). With the pair-check
    tolerance of pair_conflict, so a pair whose windows at level do not meet
    has no conflict at level: a cheap filter before pair_conflict."""
    if not (isinstance(level, (int, float)) and 0.0 < level < 1.0):
        raise InvalidInput(f"level must be in (0, 1), got {level!r}")
    term = _make_term(tr, sigma, zone, det_tol=DET_TOL)
    if term.deterministic:
        return term.occupancy()
    return term.cover_window(level)


@_quiet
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
) -> Peak | None:
    """Whether max_t P_i(t) * P_j(t) exceeds ``level``, for conflict detection.

    Returns None when the supremum is certified <= level; otherwise the peak
    as pair_peak gives it (p > level, an attained value; the true supremum is
    at most p + max(atol, rtol * p)). level: in (0, 1).

    The product exceeds level only where both factors do, so the search is
    confined to the intersection of the two robots' closed-form windows at
    level (see _Term.proximity); when they do not meet the answer is None at
    once. Within it the branch and bound drops intervals whose bound is
    <= level. Bounds converge as intervals shrink, but a supremum exactly at
    level is only approached: intervals narrower than 1e-12 relative are
    then judged by their sampled values.
    """
    if not (isinstance(level, (int, float)) and 0.0 < level < 1.0):
        raise InvalidInput(f"level must be in (0, 1), got {level!r}")
    ti = _make_term(tr_i, sigma_i, zone_i, who="robot i: ", det_tol=DET_TOL)
    tj = _make_term(tr_j, sigma_j, zone_j, who="robot j: ", det_tol=DET_TOL)
    return _peak_of((ti, tj), atol, rtol, float(level))


@_quiet
def active_windows(tr_i: Trajectory, sigma_i: float, zone_i: Interval, p_eps: float) -> list[Interval]:
    """The open time intervals where P_i(t) > p_eps, each end taken on its outer
    side (within ~1e-15 relative of the true crossing). Ends may be +-inf
    (a robot waiting in its zone forever with sigma 0, or entering from
    t = -inf). With sigma 0 it is exactly the occupancy of the open zone."""
    if not (isinstance(p_eps, (int, float)) and 0.0 < p_eps < 1.0):
        raise InvalidInput(f"p_eps must be in (0, 1), got {p_eps!r}")
    return _windows(_make_term(tr_i, sigma_i, zone_i, who="robot i: "), p_eps)


def _windows(ti: _Term, p_eps: float) -> list[Interval]:
    hit = ti._windows.get(p_eps)
    if hit is None:
        hit = ti._windows[p_eps] = _compute_windows(ti, p_eps)
    return list(hit)


def _compute_windows(ti: _Term, p_eps: float) -> list[Interval]:
    o_lo, o_hi = ti.occupancy()
    if ti.deterministic:
        return [(o_lo, o_hi)] if o_lo < o_hi else []
    pre: list[Interval] = []
    if o_lo < min(o_hi, ti.t0):
        pre = [(o_lo, min(o_hi, ti.t0))]
    w_lo, w_hi = ti.proximity(p_eps)
    post = _term_level_set(ti, w_lo, w_hi, p_eps) if w_lo < w_hi else []
    if not pre:
        return post
    allw = pre + post
    return _merge(np.array([w[0] for w in allw]), np.array([w[1] for w in allw]))


@_quiet
def induced_region_cover(
    tr_i: Trajectory,
    sigma_i: float,
    zone_i: Interval,
    zone_j: Interval,
    sigma_j: float,
    t0_j: float,
    p_eps: float,
    cover: str = "safe",
    pieces: int = 8,
    source: str = "",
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

    The exact region is {(t, q) : P_i(t) P_j(q, t) > p_eps}: at each t an
    interval (c - h(t), c + h(t)) around the zone centre c, where
    P_j(c +- h, t) = p_eps / P_i(t), empty where even the centre is below.
    Boxes never contain empty parts; the list is empty when P_i never exceeds
    p_eps. With sigma_j = 0 the region is the zone during the window; with
    sigma_i = 0 the window is exactly the time i is in its open zone. A box
    may reach t = +-inf (i waits in its zone forever with sigma_i = 0).
    """
    _check_common(sigma_j, p_eps, cover, pieces, who="robot j: ")
    ti = _make_term(tr_i, sigma_i, zone_i, who="robot i: ")
    a_j, b_j = float(zone_j[0]), float(zone_j[1])
    if not (math.isfinite(a_j) and math.isfinite(b_j) and a_j < b_j):
        raise InvalidInput(f"robot j: zone must be a finite interval with a < b, got {zone_j!r}")
    if not math.isfinite(t0_j):
        raise InvalidInput(f"robot j: t0 must be finite, got {t0_j!r}")
    windows = _windows(ti, p_eps)
    if not windows:
        return []
    length = b_j - a_j
    c = 0.5 * (a_j + b_j)
    half = 0.5 * length

    def make(t_lo: float, t_hi: float, h: float) -> Box:
        return Box(t_lo, t_hi, c - h, c + h, kind="robot", source=source)

    if sigma_j == 0.0:
        return [make(lo, hi, half) for lo, hi in windows]

    if cover == "paper":
        t_d, t_u = windows[0][0], windows[-1][1]
        t_max, p_max = _argmax_prob(ti)
        s_j = drift_std(sigma_j, np.array([t_max]), t0_j)
        h = float(region_half_width(s_j, p_eps / p_max, length)[0])
        return [make(t_d, t_u, h)] if h > 0.0 else []

    if cover == "safe":
        parts = windows
    else:
        parts = [p for w in windows for p in _equal_pieces(w[0], w[1], pieces)]
    hs = _max_half_width(ti, parts, p_eps, sigma_j, t0_j, length)
    boxes = [make(p[0], p[1], float(h)) for p, h in zip(parts, hs) if h > 0.0]
    return _join_equal(boxes)


def _argmax_prob(ti: _Term) -> tuple[float, float]:
    """Where P_i peaks over all t, and the peak."""
    peak = _peak_of((ti,), atol=1e-15, rtol=1e-7)
    assert peak is not None
    return peak.t, peak.p


def _max_half_width(
    ti: _Term, parts: list[Interval], p_eps: float, sigma_j: float, t0_j: float, length: float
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
    noisy_i = not ti.deterministic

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
        curv = _log_curvature_lower(cs - hs, cs + hs, t0s, _rep(lo, 2), _rep(hi, 2), xl, xh).reshape(2, m).sum(axis=0)
        ends = np.log(_prob_d(np.abs(np.concatenate((xl[0], xh[0])) - _rep(cs, 2)), np.concatenate((xl[1], xh[1])), _rep(hs, 2)))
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
    absorb(np.concatenate((lo, hi)), x_both, _rep(group, 2))
    h_lvl = level_h()
    extra = np.zeros(n)
    for lvl in range(_MAX_LEVELS):
        ub_i = _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)
        d = h_lvl[group]
        ub = ub_i * _prob_d(d, _s_peak(d, x_lo[4], x_hi[4], half), half)
        live = ub > p_eps
        if noisy_i and lvl > 0 and live.any():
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
        g_new = _rep(group, _WIDTH_PARTS - 1)
        group = _rep(group, _WIDTH_PARTS)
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


@_quiet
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
