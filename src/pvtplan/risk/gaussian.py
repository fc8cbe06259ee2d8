"""The Gaussian drift model and closed-form bounds of its probabilities.

The executed position of a robot is its planned position plus
``sigma * W(tau(t))``, W a standard Brownian motion and tau its noise clock
(docs/model.md, section 3: the elapsed time since its start, frozen once it
arrives, or the distance it has travelled), so at time t it is Gaussian with
standard deviation ``s(t) = sigma * sqrt(tau(t))``; drift_std is the
elapsed-time clock of a robot that has not arrived,
``sigma * sqrt(max(t - t0, 0))``. The chance that it lies in the path
interval [a, b] while planned at q is (the paper's eq. 3)

    P(q, s) = Phi((b - q) / s) - Phi((a - q) / s),

and when s = 0 it is exactly the indicator of the open interval a < q < b.
Probabilities are computed from lower tails of the side where the interval
lies, so tiny values keep their relative accuracy.

Everything here is a function of (q, s), not of time:

- half-widths: {q : P(q, s) > r} is an interval (c - h, c + h) around the
  zone's centre c; h comes from Newton's method on the concave log P
  started above the root, so it never falls short (region_half_width);
- rectangle bounds: over planned positions in [q_lo, q_hi] and s in
  [s_lo, s_hi] the largest and smallest P have closed forms (P falls with
  the distance d to the centre; in s it falls inside the zone, and rises
  then falls outside it with its peak at s*^2 = d L / ln((d + L/2) /
  (d - L/2))), and so has an upper bound of the half-width over an s range;
  and the drifts with which a robot at a fixed point is inside with
  probability above a level (_s_range, for robots parked with a drift
  known only to lie in a range);
- second order: a lower bound of (log P)'' along a trajectory over a time
  interval (_log_curvature_lower), for either noise clock, and the bound it
  gives on a product of probabilities (_quadratic_upper).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import erf, log_ndtr, ndtr, ndtri

from ..errors import InvalidInput
from ._arrays import Array, quiet

#: The noise clock over a batch of intervals, for _log_curvature_lower: tau at
#: both ends, then the ranges of tau' (arrays, or one number for all) and of
#: tau'' (None for a tau'' that is 0 throughout, as on the elapsed-time clock).
Clock = tuple[Array, Array, Array | float, Array | float, Array | None, Array | None]

__all__ = ["drift_std", "prob_inside", "region_half_width"]

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_SQRT_E = math.sqrt(math.e)


def drift_std(sigma: float, t: ArrayLike, t0: float) -> Array:
    """Standard deviation of the drift at time(s) t, m: sigma * sqrt(max(t - t0, 0)),
    the elapsed-time clock of a robot that has not yet arrived (its drift
    freezes once it does: Occupancy.std has the whole clock).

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



@quiet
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
# Second order: log-curvature along a trajectory, and the bound it gives
# --------------------------------------------------------------------------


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


def _log_curvature_lower(a: Array, b: Array, xl: Array, xh: Array, clock: Clock) -> Array:
    """A lower bound of d^2/dt^2 log P(t) over [t1, t2] (one segment of the
    trajectory, one piece of the noise clock; -inf or NaN where none is
    available).

    xl, xh: rows q, s, v, A (position, std, speed, acceleration) at t1 and t2.
    clock: (tau_lo, tau_hi, g_lo, g_hi, k_lo, k_hi): the noise clock tau at
    t1 and t2 (s^2 = sigma^2 tau, tau non-decreasing) and ranges of tau' and
    tau'' over the interval.

    Derivation. log P = log int_a^b exp(l_x(t)) dx with the log-density
    l_x = -(x - q)^2 / (2 s^2) - log s (constants dropped), so
    (log P)'' = E[l_x''] + Var(l_x') >= E[l_x''], the expectation under the
    normal truncated to the zone. With D = x - q (D' = -v, D'' = -A),
    s^2 = sigma^2 tau and z = D / s, differentiating
    l = -D^2 / (2 sigma^2 tau) - log(tau) / 2 twice gives

        l'' = -v^2/s^2 + z (A/s - 2 v tau'/(s tau))
              - z^2 ((tau'/tau)^2 - tau''/(2 tau)) + (tau'/tau)^2 / 2 - tau''/(2 tau).

    The elapsed-time clock (tau = t - t0: tau' = 1, tau'' = 0) gives the
    familiar -v^2/s^2 + z (A/s - 2 v/(tau s)) - z^2/tau^2 + 1/(2 tau^2); the
    distance clock (tau = q: tau' = v, tau'' = A) gives
    -v^2/s^2 + z (A/s - 2 v^2/(s q)) - z^2 (v^2/q^2 - A/(2 q)) + v^2/(2 q^2) - A/(2 q);
    a robot at rest with its clock stopped (parked, or waiting under the
    distance clock) gives 0. Everything is smooth within one segment and one
    piece of the clock, where the searches keep their intervals.

    Over the interval z ranges within [u, w] = [(a - q)/s, (b - q)/s]; E[z]
    rises with both ends (so its range is the truncated means at the lowest
    and highest corners); E[z^2] <= 1 when u < 0 < w, <= u^2 + 2 when u >= 0
    (z truncated to [u, inf) has E z^2 = 1 + u phi/Q < u^2 + 2, Birnbaum's
    bound on the Mills ratio), symmetrically for w <= 0, and always <=
    max(u^2, w^2); E[z^2] >= E[z]^2. Every other factor is bounded by
    interval arithmetic (v, tau' >= 0 and s, tau > 0 fix most signs).
    """
    tau_lo, tau_hi, g_lo, g_hi, k_lo, k_hi = clock
    q_lo, q_hi = xl[0], xh[0]
    s_lo, s_hi = xl[1], xh[1]
    v_lo = np.maximum(np.minimum(xl[2], xh[2]), 0.0)
    v_hi = np.maximum(np.maximum(xl[2], xh[2]), 0.0)
    acc_lo = np.minimum(xl[3], xh[3])
    acc_hi = np.maximum(xl[3], xh[3])
    u_min = np.minimum((a - q_hi) / s_lo, (a - q_hi) / s_hi)
    u_max = np.maximum((a - q_lo) / s_lo, (a - q_lo) / s_hi)
    w_min = np.minimum((b - q_hi) / s_lo, (b - q_hi) / s_hi)
    w_max = np.maximum((b - q_lo) / s_lo, (b - q_lo) / s_hi)
    m = u_min.size
    tm = _trunc_mean(np.concatenate((u_min, u_max)), np.concatenate((w_min, w_max)))
    ez_lo = np.fmax(tm[:m], u_min)
    ez_hi = np.fmin(tm[m:], w_max)
    ez2_hi = np.minimum(
        np.maximum(u_min * u_min, w_max * w_max),
        np.maximum(
            np.maximum(np.where(u_max > 0.0, u_max * u_max + 2.0, 1.0), np.where(w_min < 0.0, w_min * w_min + 2.0, 1.0)),
            1.0,
        ),
    )
    inv_lo, inv_hi = 1.0 / s_hi, 1.0 / s_lo
    # A/s: a factor of any sign times a positive one
    as_lo = np.minimum(acc_lo * inv_lo, acc_lo * inv_hi)
    as_hi = np.maximum(acc_hi * inv_lo, acc_hi * inv_hi)
    out: Array
    if (k_lo is None or k_hi is None) and isinstance(g_lo, float) and g_lo == g_hi == 1.0:
        # the running elapsed-time clock (tau' = 1, tau'' = 0), in as few passes as it takes
        c1_lo = as_lo - 2.0 * v_hi * inv_hi / tau_lo
        c1_hi = as_hi - 2.0 * v_lo * inv_lo / tau_hi
        t2_lo = np.minimum(np.minimum(ez_lo * c1_lo, ez_lo * c1_hi), np.minimum(ez_hi * c1_lo, ez_hi * c1_hi))
        out = -(v_hi * inv_hi) ** 2 + t2_lo - ez2_hi / (tau_lo * tau_lo) + 0.5 / (tau_hi * tau_hi)
        out[~((tau_lo > 0.0) & (s_lo > 0.0))] = -np.inf
        return out
    itau_lo, itau_hi = 1.0 / tau_hi, 1.0 / tau_lo
    # r = tau'/tau >= 0, and v r / s >= 0
    r_lo, r_hi = np.maximum(g_lo, 0.0) * itau_lo, np.maximum(g_hi, 0.0) * itau_hi  # (g may be a number)
    vr_lo, vr_hi = v_lo * inv_lo * r_lo, v_hi * inv_hi * r_hi
    c1_lo = as_lo - 2.0 * vr_hi
    c1_hi = as_hi - 2.0 * vr_lo
    t2_lo = np.minimum(np.minimum(ez_lo * c1_lo, ez_lo * c1_hi), np.minimum(ez_hi * c1_lo, ez_hi * c1_hi))
    r2_lo, r2_hi = r_lo * r_lo, r_hi * r_hi
    if k_lo is None or k_hi is None:
        # tau'' = 0: C2 = (tau'/tau)^2 >= 0, so -E[z^2] C2 >= -E[z^2]_hi C2_hi
        out = -(v_hi * inv_hi) ** 2 + t2_lo - ez2_hi * r2_hi + 0.5 * r2_lo
    else:
        # tau''/(2 tau): a factor of any sign times a positive one
        h_lo = 0.5 * np.minimum(k_lo * itau_lo, k_lo * itau_hi)
        h_hi = 0.5 * np.maximum(k_hi * itau_lo, k_hi * itau_hi)
        ez2_lo = np.where(ez_lo > 0.0, ez_lo * ez_lo, np.where(ez_hi < 0.0, ez_hi * ez_hi, 0.0))
        c2_hi = r2_hi - h_lo
        # -E[z^2] C2 >= -max over E[z^2] in [ez2_lo, ez2_hi] of E[z^2] C2_hi
        t3_lo = -np.where(c2_hi >= 0.0, ez2_hi, ez2_lo) * c2_hi
        out = -(v_hi * inv_hi) ** 2 + t2_lo + t3_lo + 0.5 * r2_lo - h_hi
    out[~((tau_lo > 0.0) & (s_lo > 0.0))] = -np.inf
    return out


def elapsed_clock(t1: Array, t2: Array, t0: float | Array, t_end: float | Array) -> Clock:
    """The elapsed-time clock tau = clip(t, t0, t_end) - t0 over intervals
    [t1, t2] that do not straddle t0 or t_end: tau at the ends, tau' = 1
    inside [t0, t_end] and 0 outside, tau'' = 0."""
    tau_lo = np.minimum(np.maximum(t1, t0), t_end) - t0
    tau_hi = np.minimum(np.maximum(t2, t0), t_end) - t0
    g = ((t1 >= t0) & (t2 <= t_end)).astype(float)
    return tau_lo, tau_hi, g, g, None, None


def distance_clock(xl: Array, xh: Array) -> Clock:
    """The distance clock tau = q over intervals within one segment, from the
    rows q, s, v, A at their ends: tau' = v, tau'' = A."""
    return (xl[0], xh[0], np.minimum(xl[2], xh[2]), np.maximum(xl[2], xh[2]),
            np.minimum(xl[3], xh[3]), np.maximum(xl[3], xh[3]))


def _s_range(d: float, half: float, r: float) -> tuple[float, float] | None:
    """(s_a, s_b): a robot standing at distance d from the centre of a zone of
    half-length ``half``, with drift std s, is inside it with probability
    above r only for s in (s_a, s_b) (s_a taken on its low side, s_b on its
    high side; s_a = 0 counts the limit s -> 0+); None when P(d, s) <= r
    for every s > 0.

    P is decreasing in s inside the zone (from 1 as s -> 0+, 1/2 on its
    edge), and outside rises from 0 to its peak at s* then falls (see
    _s_peak); it is at most L / (s sqrt(2 pi)), so <= r from s = L / (r
    sqrt(2 pi)) on. {s : P > r} is therefore an interval, its ends found by
    bisection on the rising and the falling branch."""
    if r >= 1.0:
        return None
    if not r >= 0.0:
        return (0.0, math.inf)
    length = 2.0 * half
    s_cap = length / (r * math.sqrt(2.0 * math.pi)) if r > 0.0 else math.inf
    if d < half or (d == half and r < 0.5):
        return (0.0, _bisect_std(d, half, r, 0.0, s_cap, rising=False))
    if d == half:
        return None
    s_star = float(_s_peak(np.array([d]), np.array([0.0]), np.array([math.inf]), half)[0])
    p_star = float(_prob_d(np.array([d]), np.array([s_star]), half)[0])
    if not p_star * (1.0 + 1e-12) > r:
        return None
    return (_bisect_std(d, half, r, 0.0, s_star, rising=True),
            _bisect_std(d, half, r, s_star, max(s_cap, s_star), rising=False))


def _bisect_std(d: float, half: float, r: float, lo: float, hi: float, rising: bool) -> float:
    """The crossing of P(d, s) = r on a monotone branch [lo, hi] of s, taken
    on the side where P <= r (lo when rising, hi when falling)."""
    if not math.isfinite(hi):
        return hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        above = float(_prob_d(np.array([d]), np.array([mid]), half)[0]) > r
        if above == rising:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-14 * hi:
            break
    return lo if rising else hi
