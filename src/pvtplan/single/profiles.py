"""Closed-form motion profiles of the single-robot planner.

Every profile is a few pieces of constant acceleration (full acceleration,
cruise at v_max, full braking, crawl at v_min), so durations and positions
are pieces of parabolas; the vectorised functions solve one problem per array
element. See :mod:`pvtplan.single` for the method these serve.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import Limits
from ..tolerances import POS_TOL, TIME_TOL

FArr = NDArray[np.float64]
BArr = NDArray[np.bool_]


@dataclass(frozen=True)
class Dyn:
    """Limits in the frame moving at v_min (speeds shifted by v_min, so the
    lowest speed is 0 and "crawling at v_min" becomes waiting)."""

    vmin: float
    vmax: float
    A: float  # a_max
    B: float  # -a_min
    V: float  # v_max - v_min

    @staticmethod
    @functools.lru_cache(maxsize=64)
    def of(lim: Limits) -> "Dyn":
        return Dyn(lim.v_min, lim.v_max, lim.a_max, -lim.a_min, lim.v_max - lim.v_min)


def goal_profile(
    dyn: Dyn, D: float, k_lo: float, k_hi: float, g_lo: float, g_hi: float
) -> tuple[float, tuple[float, float, float], float] | None:
    """Fastest motion over distance D >= 0 from a start speed in [k_lo, k_hi] to an
    end speed in [g_lo, g_hi]: (start speed, (accelerate, cruise, brake) durations,
    end speed), or None when no such motion exists.

    Durations avoid the cancellation of sqrt(w^2 + 2 a D) - w (a path of a
    micrometre at 7.5 m/s lost 8 digits that way): a difference of speeds
    is a difference of squares over a sum.
    """
    A, B, vmax = dyn.A, dyn.B, dyn.vmax
    if D <= 0.0 or (D <= POS_TOL and k_hi <= 0.0):
        w = min(k_hi, g_hi)
        if w < max(k_lo, g_lo) - POS_TOL:
            return None
        return w, (0.0, 0.0, 0.0), w
    w = min(k_hi, math.sqrt(g_hi * g_hi + 2.0 * B * D))
    if w < k_lo - POS_TOL:
        return None
    w = max(w, k_lo)
    v_top2 = w * w + 2.0 * A * D
    v_fwd = min(math.sqrt(v_top2), vmax)
    if v_fwd < g_lo - POS_TOL:
        return None
    if v_fwd <= g_hi:
        if v_top2 <= vmax * vmax:
            return w, (2.0 * D / (v_fwd + w), 0.0, 0.0), v_fwd
        d_acc = (vmax - w) * (vmax + w) / (2.0 * A)
        return w, ((vmax - w) / A, max(D - d_acc, 0.0) / vmax, 0.0), vmax
    g = g_hi
    u2 = (2.0 * A * B * D + B * w * w + A * g * g) / (A + B)
    if u2 > vmax * vmax:
        d = D - (vmax - w) * (vmax + w) / (2.0 * A) - (vmax - g) * (vmax + g) / (2.0 * B)
        return w, (max(vmax - w, 0.0) / A, max(d, 0.0) / vmax, max(vmax - g, 0.0) / B), g
    u = math.sqrt(u2)
    # u^2 - w^2 = A (2 B D + g^2 - w^2) / (A + B), u^2 - g^2 = B (2 A D + w^2 - g^2) / (A + B)
    up = (2.0 * B * D + (g - w) * (g + w)) / ((A + B) * (u + w))
    down = (2.0 * A * D + (w - g) * (w + g)) / ((A + B) * (u + g))
    return w, (max(up, 0.0), 0.0, max(down, 0.0)), g


def free_time(dyn: Dyn, D: float, vs: tuple[float, float], vg: tuple[float, float]) -> float | None:
    """Shortest duration over distance D without obstacles (None: goal speed unreachable)."""
    prof = goal_profile(dyn, D, vs[0], vs[1], vg[0], vg[1])
    return None if prof is None else sum(prof[1])


class Extreme(NamedTuple):
    """One extremal example of a VIP, per problem: start speed (n,), four
    phase durations (n x 4) and end speed (n,), in absolute speeds."""

    start: FArr
    durations: FArr
    end: FArr


class Extremes(NamedTuple):
    """The two extremal examples of a VIP, per problem.

    ok: the end point is reachable at all from the start interval.
    slowest: reaches the lowest end speed; the highest motion in the
        path-time plane (fast then slow: accelerate, cruise, brake, crawl).
    fastest: reaches the highest end speed; the lowest motion (slow then
        fast: brake, crawl, accelerate, cruise).
    """

    ok: BArr
    slowest: Extreme
    fastest: Extreme


def phase_accelerations(dyn: Dyn) -> tuple[FArr, FArr]:
    """Accelerations of the four phases of (slowest, fastest) in :func:`extremes`."""
    return np.array([dyn.A, 0.0, -dyn.B, 0.0]), np.array([-dyn.B, 0.0, dyn.A, 0.0])


def extremes(dyn: Dyn, k_lo: FArr, k_hi: FArr, dT: FArr, dP: FArr) -> Extremes:
    """VIP from (0, 0) with start speeds in [k_lo, k_hi] to the points (dT, dP)
    (all arrays of one length, one problem per element)."""
    A, B, V, vmin = dyn.A, dyn.B, dyn.V, dyn.vmin
    S = A + B
    n = dT.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        Dp = dP - vmin * dT  # distance in the moving frame
        ok = (Dp >= -POS_TOL) & (Dp <= V * dT + POS_TOL) & (dT > TIME_TOL)
        Dp = np.clip(Dp, 0.0, V * dT)
        # Start speeds: the highest from which braking does not overshoot, the
        # lowest from which full acceleration gets there.
        half_b = 0.5 * B * dT * dT
        w_hi = np.where(Dp <= half_b, np.sqrt(2.0 * B * Dp), (Dp + half_b) / dT)
        wb = V - A * dT
        lin = (wb >= 0) & (Dp <= wb * dT + 0.5 * A * dT * dT)
        w_lo = np.where(lin, (Dp - 0.5 * A * dT * dT) / dT, V - np.sqrt(np.maximum(2.0 * A * (V * dT - Dp), 0.0)))
        w_hi = np.minimum(w_hi, V)
        w_lo = np.maximum(w_lo, 0.0)
        kl, kh = k_lo - vmin, k_hi - vmin
        wL = np.minimum(w_hi, kh)
        wU = np.maximum(w_lo, kl)
        ok &= wU <= wL + POS_TOL
        wU = np.minimum(wU, wL)
        wL = np.maximum(wL, 0.0)
        wU = np.maximum(wU, 0.0)

        # Highest motion from wL: accelerate, cruise, brake, crawl (v = 0 here).
        w0 = wL
        u = np.sqrt((2.0 * A * B * Dp + B * w0 * w0) / S)
        cr = u > V
        a1 = np.where(cr, (V - w0) / A, (u - w0) / A)
        a3 = np.where(cr, V / B, u / B)
        a2 = np.where(cr, (Dp - (V * V - w0 * w0) / (2.0 * A) - V * V / (2.0 * B)) / V, 0.0)
        a2 = np.maximum(a2, 0.0)
        a1 = np.maximum(a1, 0.0)
        T0 = a1 + a2 + a3
        stop = (w0 * w0 <= 2.0 * B * Dp + POS_TOL) & (T0 <= dT + TIME_TOL)
        # otherwise it cannot come to rest in time: accelerate x, brake the rest
        q = (Dp - w0 * dT + half_b) / S
        x = np.clip(dT - np.sqrt(np.maximum(dT * dT - 2.0 * q, 0.0)), 0.0, dT)
        peak = w0 + A * x
        cb = peak > V
        b1 = np.where(cb, (V - w0) / A, x)
        da = (V * V - w0 * w0) / (2.0 * A)
        c2 = da + V * (dT - b1) - V * V / (2.0 * B)
        m = V - np.sqrt(np.maximum(V * V - 2.0 * B * (Dp - c2), 0.0))
        b3 = np.where(cb, (V - m) / B, dT - x)
        b3 = np.clip(b3, 0.0, dT)
        b1 = np.clip(b1, 0.0, dT)
        b2 = np.where(cb, np.maximum(dT - b1 - b3, 0.0), 0.0)
        vend_b = np.where(cb, m, peak - B * (dT - x))
        durL = np.empty((n, 4))
        durL[:, 0] = np.where(stop, a1, b1)
        durL[:, 1] = np.where(stop, a2, b2)
        durL[:, 2] = np.where(stop, a3, b3)
        durL[:, 3] = np.where(stop, np.maximum(dT - T0, 0.0), 0.0)
        vL = np.where(stop, 0.0, np.clip(vend_b, 0.0, V))

        # Lowest motion from wU: brake, crawl, accelerate, cruise.
        w0 = wU
        e1 = w0 / B
        rem = Dp - w0 * w0 / (2.0 * B)
        rem_c = np.maximum(rem, 0.0)
        short = rem_c <= V * V / (2.0 * A)
        e3 = np.where(short, np.sqrt(2.0 * rem_c / A), V / A)
        e4 = np.where(short, 0.0, (rem_c - V * V / (2.0 * A)) / V)
        Tu = e1 + e3 + e4
        wait = (rem >= -POS_TOL) & (Tu <= dT + TIME_TOL)
        q2 = (w0 * dT + 0.5 * A * dT * dT - Dp) / S
        y = np.clip(dT - np.sqrt(np.maximum(dT * dT - 2.0 * q2, 0.0)), 0.0, dT)
        vend = w0 - B * y + A * (dT - y)
        cu = vend > V
        k = 0.5 * (1.0 / A + 1.0 / B)
        const = w0 * w0 / (2.0 * B) + V * V / (2.0 * A) + V * dT - V * w0 / B - V * V / A
        mu = V - np.sqrt(np.maximum(V * V + (const - Dp) / k, 0.0))
        mu = np.clip(mu, 0.0, w0)
        f1 = np.clip(np.where(cu, (w0 - mu) / B, y), 0.0, dT)
        f3 = np.clip(np.where(cu, (V - mu) / A, dT - y), 0.0, dT)
        f4 = np.where(cu, np.maximum(dT - f1 - f3, 0.0), 0.0)
        durU = np.empty((n, 4))
        durU[:, 0] = np.where(wait, e1, f1)
        durU[:, 1] = np.where(wait, np.maximum(dT - Tu, 0.0), 0.0)
        durU[:, 2] = np.where(wait, e3, f3)
        durU[:, 3] = np.where(wait, e4, f4)
        vU = np.where(wait, np.minimum(A * e3, V), np.where(cu, V, np.clip(vend, 0.0, V)))
    ok &= np.isfinite(vL) & np.isfinite(vU)
    return Extremes(ok, Extreme(wL + vmin, durL, vL + vmin), Extreme(wU + vmin, durU, vU + vmin))


def positions(w: FArr, dur: FArr, acc: FArr, s: FArr) -> FArr:
    """Positions at relative times s (k,) of k profiles (start at 0 with speed w
    (k,), phase durations dur (k x m), accelerations acc (m,))."""
    p = np.zeros_like(s)
    v = w.copy()
    c = np.zeros_like(w)
    for k in range(acc.shape[0]):
        d = dur[:, k]
        ds = np.minimum(np.maximum(s - c, 0.0), d)
        p += (v + (0.5 * acc[k]) * ds) * ds
        c = c + d
        v = v + acc[k] * d
    return p


def sides(
    t_c: float, p_c: float, ends: FArr, p_ends: FArr, profiles: Sequence[tuple[FArr, FArr, FArr]], bx: FArr
) -> list[tuple[BArr, BArr]]:
    """For pieces from (t_c, p_c) to (ends, p_ends) (n,), each given as several
    profiles (start speeds, n x 4 phase durations, accelerations): per profile,
    which boxes (rows of bx: t_lo, t_hi, p_lo, p_hi) it collides with and which
    it passes after (below), both n x m."""
    tlo, thi, plo, phi = bx[:, 0], bx[:, 1], bx[:, 2], bx[:, 3]
    t1 = np.maximum(tlo, t_c)
    t2 = np.minimum(thi[None, :], ends[:, None])
    active = t2 > t1[None, :] + TIME_TOL
    # a piece stays within [p_c, p_end]: only boxes overlapping that need a look
    below = p_ends[:, None] <= plo[None, :] + POS_TOL
    need = active & ~below & (phi[None, :] > p_c + POS_TOL)
    rows, cols = np.nonzero(need)
    s1 = t1[cols] - t_c
    s2 = t2[rows, cols] - t_c
    s = np.concatenate([s1, s2])
    k = rows.size
    out = []
    for w, dur, acc in profiles:
        hit = np.zeros(need.shape, dtype=bool)
        after = active & below
        if k:
            r2 = np.concatenate([rows, rows])
            ps = p_c + positions(w[r2], dur[r2], acc, s)
            p1, p2 = ps[:k], ps[k:]
            hit[rows, cols] = (p1 < phi[cols] - POS_TOL) & (p2 > plo[cols] + POS_TOL)
            after[rows, cols] = p2 <= plo[cols] + POS_TOL
        out.append((hit, after))
    return out
