"""Exact time-optimal motion of one robot along its path, among path-time boxes.

The method is Velocity Interval Propagation (J. Johnson and K. Hauser,
"Optimal acceleration-bounded trajectory planning in dynamic environments
along a specified path", ICRA 2012), which the paper (reference/paper.txt,
Algorithm 1) uses as its single-robot planner; see DESIGN.md section 2.

Box corners (upper-left ``(t_lo, p_hi)``, lower-right ``(t_hi, p_lo)``) are
visited in time order. Each corner keeps, per homotopy class ("channel": the
before/after side of every box already decided there), the interval of
speeds with which a collision-free motion from the start reaches it; one
class's speeds form an interval because its motions form a convex set. From
each (corner, class, interval) the primitive VIP gives the speeds reachable
at every later corner, with its two extremal examples (fast-then-slow for the
lowest speed, slow-then-fast for the highest); an example that is
collision-free contributes its end speed to the class it runs through, both
together the whole interval when they share one. Within a class only the
hull is kept. This is exact: the extreme speed of a class is always attained
by the example from the last corner that the extremal motion touches. The
goal is tried from the start and every (corner, class, interval) with the
fastest admissible profile, and the motion is rebuilt from back-pointers
(interior speeds of a class as convex combinations of its two extremes).

Everything is closed form (the profiles are pieces of parabolas) and the
propagation from one corner to all later ones is vectorised with numpy.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from .errors import Infeasible, InvalidInput
from .model import Box, Limits, Segment, Trajectory

__all__ = ["plan_motion", "min_time_free"]

log = logging.getLogger(__name__)

FArr = NDArray[np.float64]
BArr = NDArray[np.bool_]

_EPS = 1e-9  # positions (m) and speeds (m/s): touching is allowed up to this
_EPS_T = 1e-12  # times (s): shorter pieces are dropped


# --------------------------------------------------------------------------
# input checks


def _speed_range(name: str, value: object) -> tuple[float, float]:
    if isinstance(value, (int, float)):
        lo = hi = float(value)
        if not math.isfinite(lo):
            raise InvalidInput(f"{name} must be finite, got {value!r}")
        return lo, hi
    else:
        try:
            items = [float(x) for x in value]  # type: ignore[attr-defined]
        except TypeError:
            raise InvalidInput(f"{name} must be a number or a (lo, hi) pair, got {value!r}") from None
        if len(items) != 2:
            raise InvalidInput(f"{name} must be a number or a (lo, hi) pair, got {value!r}")
        lo, hi = items
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InvalidInput(f"{name} must be finite, got {value!r}")
    if lo > hi:
        raise InvalidInput(f"{name} must have lo <= hi, got ({lo}, {hi})")
    return lo, hi


def _check(
    length: float, limits: Limits, v_start: object, v_goal: object, t_start: float, horizon: float | None
) -> tuple[float, tuple[float, float], tuple[float, float], float, float | None]:
    if not isinstance(limits, Limits):
        raise InvalidInput(f"limits must be a Limits, got {type(limits).__name__}")
    length = float(length)
    if not (length > 0 and length < math.inf):
        raise InvalidInput(f"length must be finite and > 0, got {length}")
    t_start = float(t_start)
    if not math.isfinite(t_start):
        raise InvalidInput(f"t_start must be finite, got {t_start}")
    if horizon is not None:
        horizon = float(horizon)
        if math.isnan(horizon):
            raise InvalidInput("horizon must not be NaN")
    v_min, v_max = limits.v_min, limits.v_max
    tol = _EPS * max(1.0, v_max)
    lo, hi = _speed_range("v_start", v_start)
    if lo < v_min - tol or hi > v_max + tol:
        raise InvalidInput(f"v_start must lie in [v_min, v_max] = [{v_min}, {v_max}], got {v_start!r}")
    vs = (max(lo, v_min), min(hi, v_max))
    if v_goal is None:
        return length, vs, (v_min, v_max), t_start, horizon
    glo, ghi = _speed_range("v_goal", v_goal)
    if ghi < v_min - tol or glo > v_max + tol:
        raise InvalidInput(f"v_goal {v_goal!r} does not meet [v_min, v_max] = [{v_min}, {v_max}]")
    glo, ghi = max(glo, v_min), min(ghi, v_max)
    return length, vs, (min(glo, ghi), max(glo, ghi)), t_start, horizon


# --------------------------------------------------------------------------
# closed-form profiles


@dataclass(frozen=True)
class _Dyn:
    """Limits in the frame moving at v_min (speeds shifted by v_min, so the
    lowest speed is 0 and "crawling at v_min" becomes waiting)."""

    vmin: float
    vmax: float
    A: float  # a_max
    B: float  # -a_min
    V: float  # v_max - v_min

    @staticmethod
    @functools.lru_cache(maxsize=64)
    def of(lim: Limits) -> "_Dyn":
        return _Dyn(lim.v_min, lim.v_max, lim.a_max, -lim.a_min, lim.v_max - lim.v_min)


def _goal_profile(
    dyn: _Dyn, D: float, k_lo: float, k_hi: float, g_lo: float, g_hi: float
) -> tuple[float, tuple[float, float, float], float] | None:
    """Fastest motion over distance D >= 0 from a start speed in [k_lo, k_hi] to an
    end speed in [g_lo, g_hi]: (start speed, (accelerate, cruise, brake) durations,
    end speed), or None when no such motion exists."""
    A, B, vmax = dyn.A, dyn.B, dyn.vmax
    if D <= _EPS:
        w = min(k_hi, g_hi)
        if w < max(k_lo, g_lo) - _EPS:
            return None
        return w, (0.0, 0.0, 0.0), w
    w = min(k_hi, math.sqrt(g_hi * g_hi + 2.0 * B * D))
    if w < k_lo - _EPS:
        return None
    w = max(w, k_lo)
    v_top2 = w * w + 2.0 * A * D
    v_fwd = min(math.sqrt(v_top2), vmax)
    if v_fwd < g_lo - _EPS:
        return None
    if v_fwd <= g_hi:
        if v_top2 <= vmax * vmax:
            return w, ((v_fwd - w) / A, 0.0, 0.0), v_fwd
        d_acc = (vmax * vmax - w * w) / (2.0 * A)
        return w, ((vmax - w) / A, max(D - d_acc, 0.0) / vmax, 0.0), vmax
    u = math.sqrt((2.0 * A * B * D + B * w * w + A * g_hi * g_hi) / (A + B))
    cruise = 0.0
    if u > vmax:
        d = D - (vmax * vmax - w * w) / (2.0 * A) - (vmax * vmax - g_hi * g_hi) / (2.0 * B)
        u, cruise = vmax, max(d, 0.0) / vmax
    u = max(u, w, g_hi)
    return w, ((u - w) / A, cruise, (u - g_hi) / B), g_hi


def _free_time(dyn: _Dyn, D: float, vs: tuple[float, float], vg: tuple[float, float]) -> float | None:
    prof = _goal_profile(dyn, D, vs[0], vs[1], vg[0], vg[1])
    return None if prof is None else sum(prof[1])


def _extremes(
    dyn: _Dyn, k_lo: FArr, k_hi: FArr, dT: FArr, dP: FArr
) -> tuple[BArr, FArr, FArr, FArr, FArr, FArr, FArr]:
    """VIP from (0, 0) with start speeds in [k_lo, k_hi] to the points (dT, dP)
    (all arrays of one length, one problem per element).

    Returns ok, and for the lowest end speed (the highest motion, fast then
    slow) its start speed, phase durations (n x 4, accelerate, cruise, brake, crawl) and end
    speed; then the same for the highest end speed (lowest motion, brake, crawl, accelerate, cruise).
    """
    A, B, V, vmin = dyn.A, dyn.B, dyn.V, dyn.vmin
    S = A + B
    n = dT.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        Dp = dP - vmin * dT  # distance in the moving frame
        ok = (Dp >= -_EPS) & (Dp <= V * dT + _EPS) & (dT > _EPS_T)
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
        ok &= wU <= wL + _EPS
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
        stop = (w0 * w0 <= 2.0 * B * Dp + _EPS) & (T0 <= dT + _EPS_T)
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
        wait = (rem >= -_EPS) & (Tu <= dT + _EPS_T)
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
    return ok, wL + vmin, durL, vL + vmin, wU + vmin, durU, vU + vmin


def _positions(w: FArr, dur: FArr, acc: FArr, s: FArr) -> FArr:
    """Positions at relative times s (k,) of k four-phase profiles (start at 0
    with speed w (k,), phase durations dur (k x 4), accelerations acc (4,))."""
    p = np.zeros_like(s)
    v = w.copy()
    c = np.zeros_like(w)
    for k in range(4):
        d = dur[:, k]
        ds = np.minimum(np.maximum(s - c, 0.0), d)
        p += (v + (0.5 * acc[k]) * ds) * ds
        c = c + d
        v = v + acc[k] * d
    return p


def _sides(
    t_c: float, p_c: float, ends: FArr, p_ends: FArr, profiles: Sequence[tuple[FArr, FArr, FArr]], bx: FArr
) -> list[tuple[BArr, BArr]]:
    """For pieces from (t_c, p_c) to (ends, p_ends) (n,), each given as several
    profiles (start speeds, n x 4 phase durations, accelerations): per profile,
    which boxes (rows of bx: t_lo, t_hi, p_lo, p_hi) it collides with and which
    it passes after (below), both n x m."""
    tlo, thi, plo, phi = bx[:, 0], bx[:, 1], bx[:, 2], bx[:, 3]
    t1 = np.maximum(tlo, t_c)
    t2 = np.minimum(thi[None, :], ends[:, None])
    active = t2 > t1[None, :] + _EPS_T
    # a piece stays within [p_c, p_end]: only boxes overlapping that need a look
    below = p_ends[:, None] <= plo[None, :] + _EPS
    need = active & ~below & (phi[None, :] > p_c + _EPS)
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
            ps = p_c + _positions(w[r2], dur[r2], acc, s)
            p1, p2 = ps[:k], ps[k:]
            hit[rows, cols] = (p1 < phi[cols] - _EPS) & (p2 > plo[cols] + _EPS)
            after[rows, cols] = p2 <= plo[cols] + _EPS
        out.append((hit, after))
    return out


# --------------------------------------------------------------------------
# motions as piecewise-constant acceleration, for the rebuild


@dataclass
class _Path:
    v0: float
    tb: FArr  # breakpoints, from t_start to the end
    acc: FArr  # len(tb) - 1 accelerations

    def extend(self, t_c: float, accs: Sequence[float], durs: Sequence[float]) -> "_Path":
        ts = [t_c]
        aa: list[float] = []
        for a, d in zip(accs, durs):
            if d > _EPS_T:
                ts.append(ts[-1] + d)
                aa.append(a)
        tb = np.concatenate([self.tb[:-1], np.asarray(ts)])
        return _Path(self.v0, tb, np.concatenate([self.acc, np.asarray(aa, dtype=float)]))


def _combine(x: _Path, y: _Path, lam: float) -> _Path:
    if lam <= 0.0:
        return x
    if lam >= 1.0:
        return y
    end = max(x.tb[-1], y.tb[-1])
    tb = np.union1d(x.tb[:-1], y.tb[:-1])
    tb = np.append(tb[np.concatenate([[True], np.diff(tb) > _EPS_T])], end)
    if tb.size >= 2 and tb[-1] - tb[-2] <= _EPS_T:
        tb = np.delete(tb, -2)
    mid = 0.5 * (tb[:-1] + tb[1:])

    def acc_at(p: _Path) -> FArr:
        if p.acc.size == 0:
            return np.zeros_like(mid)
        i = np.clip(np.searchsorted(p.tb, mid, side="right") - 1, 0, p.acc.size - 1)
        return p.acc[i]

    acc = (1.0 - lam) * acc_at(x) + lam * acc_at(y)
    return _Path((1.0 - lam) * x.v0 + lam * y.v0, tb, acc)


# Provenance of an end of a (corner, class) interval: the predecessor node, the
# speed there, and the piece from it (accelerations, durations).
_Prov = tuple[int, float, tuple[float, ...], tuple[float, ...]] | None


@dataclass
class _Node:
    t: float
    p: float
    lo: float
    hi: float
    prov_lo: _Prov
    prov_hi: _Prov


def _rebuild(nodes: list[_Node], t_start: float, nid: int, w: float) -> _Path:
    memo: dict[tuple[int, int], _Path] = {}

    def end_path(i: int, which: int) -> _Path:
        # iterative post-order over the provenance chain
        stack = [(i, which)]
        while stack:
            key = stack[-1]
            if key in memo:
                stack.pop()
                continue
            nd = nodes[key[0]]
            prov = nd.prov_lo if key[1] == 0 else nd.prov_hi
            if prov is None:
                memo[key] = _Path(nd.lo if key[1] == 0 else nd.hi, np.array([t_start]), np.zeros(0))
                stack.pop()
                continue
            pid, pw, _, _ = prov
            need = [k for k in _ends_needed(nodes[pid], pid, pw) if k not in memo]
            if need:
                stack.extend(need)
                continue
            base = _at_speed(nodes[pid], pid, pw, memo, t_start)
            memo[key] = base.extend(nodes[pid].t, prov[2], prov[3])
            stack.pop()
        return memo[(i, which)]

    for k in _ends_needed(nodes[nid], nid, w):
        end_path(*k)
    return _at_speed(nodes[nid], nid, w, memo, t_start)


def _ends_needed(nd: _Node, nid: int, w: float) -> list[tuple[int, int]]:
    if nd.hi - nd.lo <= _EPS_T or w <= nd.lo + _EPS_T:
        return [(nid, 0)]
    if w >= nd.hi - _EPS_T:
        return [(nid, 1)]
    return [(nid, 0), (nid, 1)]


def _at_speed(nd: _Node, nid: int, w: float, memo: dict[tuple[int, int], _Path], t_start: float) -> _Path:
    if nd.prov_lo is None and nd.prov_hi is None:
        return _Path(w, np.array([t_start]), np.zeros(0))
    ends = _ends_needed(nd, nid, w)
    if len(ends) == 1:
        return memo[ends[0]]
    lam = (w - nd.lo) / (nd.hi - nd.lo)
    return _combine(memo[(nid, 0)], memo[(nid, 1)], lam)


def _segments(path: _Path) -> tuple[Segment, ...]:
    segs: list[Segment] = []
    t, p, v = float(path.tb[0]), 0.0, float(path.v0)
    for k in range(path.acc.size):
        dt = float(path.tb[k + 1] - path.tb[k])
        a = float(path.acc[k])
        if dt <= 0.0:
            continue
        segs.append(Segment(t, p, v, a, dt))
        t, p, v = t + dt, p + v * dt + 0.5 * a * dt * dt, v + a * dt
    return tuple(segs)


# --------------------------------------------------------------------------
# public API


def min_time_free(
    length: float,
    limits: Limits,
    v_start: float | tuple[float, float] = 0.0,
    v_goal: float | tuple[float, float] | None = None,
) -> float:
    """Shortest duration (s) to cover ``length`` m without obstacles, from a start
    speed in ``v_start`` to a goal speed in ``v_goal`` (None: any); raises
    Infeasible when the goal speed cannot be met."""
    length, vs, vg, _, _ = _check(length, limits, v_start, v_goal, 0.0, None)
    t = _free_time(_Dyn.of(limits), length, vs, vg)
    if t is None:
        raise Infeasible(_goal_reason(length, vs, vg))
    return t


def _goal_reason(length: float, vs: tuple[float, float], vg: tuple[float, float]) -> str:
    return (
        f"goal speed unreachable: no motion over {length} m from a start speed in "
        f"[{vs[0]}, {vs[1]}] ends with a speed in [{vg[0]}, {vg[1]}]"
    )


def plan_motion(
    length: float,
    limits: Limits,
    obstacles: Iterable[Box] = (),
    v_start: float | tuple[float, float] = 0.0,
    v_goal: float | tuple[float, float] | None = None,
    t_start: float = 0.0,
    horizon: float | None = None,
) -> Trajectory:
    """Earliest collision-free motion from p = 0 at ``t_start`` to p = ``length``.

    length: path length, m (> 0).
    limits: speed and acceleration bounds.
    obstacles: open path-time boxes to avoid (touching is allowed); boxes that end
        before ``t_start`` or have no interior are ignored, and boxes are clipped
        to p <= length (the robot leaves the path when it arrives).
    v_start: start speed, m/s, or a (lo, hi) interval the planner may choose from.
    v_goal: goal speed, m/s, or a (lo, hi) interval; None means any in [v_min, v_max].
    t_start: start time, s.
    horizon: latest allowed arrival, s (absolute time); None for no limit.

    Returns the time-optimal Trajectory; raises Infeasible (with a reason) when
    no motion exists, InvalidInput for bad arguments.
    """
    length, vs, vg, t_start, horizon = _check(length, limits, v_start, v_goal, t_start, horizon)
    dyn = _Dyn.of(limits)
    bx = _relevant_boxes(obstacles, length, t_start)
    if horizon is None and bx.shape[0] == 0:
        return _free_trajectory(dyn, length, vs, vg, t_start)
    t_free = _free_time(dyn, length, vs, vg)
    if t_free is None:
        raise Infeasible(_goal_reason(length, vs, vg))
    if horizon is not None and t_start + t_free > horizon + _EPS:
        raise Infeasible(
            f"horizon too short: even without obstacles the earliest arrival is "
            f"{t_start + t_free:.6g} s > horizon {horizon:.6g} s"
        )
    if bx.shape[0] == 0:
        return _free_trajectory(dyn, length, vs, vg, t_start)
    return _Planner(dyn, limits, length, vs, vg, t_start, horizon, bx).solve()


_NO_BOXES = np.zeros((0, 4))


def _free_trajectory(
    dyn: _Dyn, length: float, vs: tuple[float, float], vg: tuple[float, float], t_start: float
) -> Trajectory:
    prof = _goal_profile(dyn, length, vs[0], vs[1], vg[0], vg[1])
    if prof is None:
        raise Infeasible(_goal_reason(length, vs, vg))
    v, durs, _ = prof
    segs = []
    t, p = t_start, 0.0
    for a, dt in zip((dyn.A, 0.0, -dyn.B), durs):
        if dt > _EPS_T:
            segs.append(Segment(t, p, v, a, dt))
            t, p, v = t + dt, p + v * dt + 0.5 * a * dt * dt, v + a * dt
    return Trajectory(tuple(segs))


def _relevant_boxes(obstacles: Iterable[Box], length: float, t_start: float) -> FArr:
    if isinstance(obstacles, (tuple, list)) and not obstacles:
        return _NO_BOXES
    rows: list[tuple[float, float, float, float]] = []
    for k, b in enumerate(obstacles):
        if not isinstance(b, Box):
            raise InvalidInput(f"obstacles[{k}] must be a Box, got {type(b).__name__}")
        if b.empty or b.t_hi <= t_start or b.p_hi <= 0.0 or b.p_lo >= length:
            continue
        if b.t_lo <= t_start < b.t_hi and b.p_lo < 0.0 < b.p_hi:
            raise Infeasible(
                f"start lies inside obstacle {k} ({b.kind}{' ' + b.source if b.source else ''}: "
                f"t in ({b.t_lo}, {b.t_hi}), p in ({b.p_lo}, {b.p_hi}))"
            )
        p_hi = min(b.p_hi, length)
        if p_hi - b.p_lo <= _EPS:
            continue
        rows.append((max(b.t_lo, t_start), b.t_hi, b.p_lo, p_hi))
    return np.asarray(rows, dtype=float).reshape(-1, 4)


class _Planner:
    def __init__(
        self,
        dyn: _Dyn,
        lim: Limits,
        length: float,
        vs: tuple[float, float],
        vg: tuple[float, float],
        t_start: float,
        horizon: float | None,
        bx: FArr,
    ) -> None:
        self.dyn, self.lim, self.L, self.vs, self.vg = dyn, lim, length, vs, vg
        self.t0 = t_start
        self.bx = bx
        self.best_t = math.inf if horizon is None else horizon + _EPS
        self.best: tuple[int, float, tuple[float, float, float]] | None = None
        self.nodes: list[_Node] = []
        self.n_box = bx.shape[0]
        self.nbytes = (self.n_box + 7) // 8
        self.accL = np.array([dyn.A, 0.0, -dyn.B, 0.0])  # phases of _extremes' highest motion
        self.accU = np.array([-dyn.B, 0.0, dyn.A, 0.0])  # and of its lowest
        self.accG = np.array([dyn.A, 0.0, -dyn.B])
        self.accG4 = np.array([dyn.A, 0.0, -dyn.B, 0.0])
        self._corners()

    def _corners(self) -> None:
        bx = self.bx
        pts = np.concatenate([bx[:, [0, 3]], bx[:, [1, 2]]])  # upper-left, lower-right
        keep = np.isfinite(pts).all(axis=1) & (pts[:, 0] > self.t0 + _EPS_T) & (pts[:, 1] >= 0.0)
        pts = pts[keep]
        inside = (
            (pts[:, None, 0] > bx[None, :, 0] + _EPS_T)
            & (pts[:, None, 0] < bx[None, :, 1] - _EPS_T)
            & (pts[:, None, 1] > bx[None, :, 2] + _EPS)
            & (pts[:, None, 1] < bx[None, :, 3] - _EPS)
        ).any(axis=1)
        pts = pts[~inside]
        pts = np.unique(pts, axis=0)  # sorted by time, then position
        self.ct = pts[:, 0].copy()
        self.cp = pts[:, 1].copy()
        self.lbv = self.ct + (self.L - self.cp) / self.dyn.vmax
        self.entries: list[dict[bytes, int]] = [{} for _ in range(self.ct.size)]

    def solve(self) -> Trajectory:
        self.nodes.append(_Node(self.t0, 0.0, self.vs[0], self.vs[1], None, None))
        self._expand(self.t0, 0.0, [(bytes(self.nbytes), 0)])
        for ci in range(self.ct.size):
            if self.entries[ci] and self.lbv[ci] <= self.best_t:
                self._expand(float(self.ct[ci]), float(self.cp[ci]), list(self.entries[ci].items()))
        if self.best is None:
            if math.isfinite(self.best_t):
                raise Infeasible("no collision-free motion reaches the goal before the horizon")
            raise Infeasible("no collision-free motion reaches the goal")
        nid, w, durs = self.best
        if log.isEnabledFor(logging.DEBUG):
            log.debug(
                "plan_motion: %d boxes, %d corners, %d (corner, class) nodes, arrival %.6g s",
                self.n_box, self.ct.size, len(self.nodes), self.best_t,
            )
        nd = self.nodes[nid]
        path = _rebuild(self.nodes, self.t0, nid, w).extend(nd.t, tuple(self.accG), durs)
        return Trajectory(_segments(path))

    def _goal(self, t_c: float, p_c: float, items: list[tuple[bytes, int]]) -> None:
        cands = []
        for _, nid in items:
            nd = self.nodes[nid]
            prof = _goal_profile(self.dyn, self.L - p_c, nd.lo, nd.hi, self.vg[0], self.vg[1])
            if prof is not None:
                t_arr = t_c + sum(prof[1])
                if t_arr <= self.best_t:
                    cands.append((t_arr, nid, prof[0], prof[1]))
        if not cands:
            return
        cands.sort()
        w = np.array([c[2] for c in cands])
        dur = np.array([c[3] + (0.0,) for c in cands])
        ends = np.array([c[0] for c in cands])
        ((hit, _),) = _sides(t_c, p_c, ends, np.full(ends.size, self.L), [(w, dur, self.accG4)], self.bx)
        free = np.nonzero(~hit.any(axis=1))[0]
        if free.size:
            t_arr, nid, w0, durs = cands[int(free[0])]
            if self.best is None or t_arr < self.best_t - _EPS_T:
                self.best_t = t_arr
                self.best = (nid, w0, durs)

    def _expand(self, t_c: float, p_c: float, items: list[tuple[bytes, int]]) -> None:
        """Propagate every (class label, node) of the corner at (t_c, p_c) to the
        goal and to all later corners, in one vectorised pass."""
        self._goal(t_c, p_c, items)
        j0 = int(np.searchsorted(self.ct, t_c + _EPS_T, side="right"))
        if j0 >= self.ct.size:
            return
        idx = np.arange(j0, self.ct.size)
        dyn = self.dyn
        sel_t = (self.cp[idx] >= p_c - _EPS) & (self.lbv[idx] <= self.best_t)
        dT0 = self.ct[idx] - t_c
        dP0 = self.cp[idx] - p_c
        sel_t &= (dP0 - dyn.vmin * dT0 >= -_EPS) & (dP0 <= dyn.vmax * dT0 + _EPS)
        idx = idx[sel_t]
        if idx.size == 0:
            return
        n_e, n_t = len(items), idx.size
        lo = np.array([self.nodes[nid].lo for _, nid in items])
        hi = np.array([self.nodes[nid].hi for _, nid in items])
        er = np.repeat(np.arange(n_e), n_t)
        tj = np.tile(idx, n_e)
        dT = self.ct[tj] - t_c
        dP = np.maximum(self.cp[tj] - p_c, 0.0)
        ok, wL, durL, vL, wU, durU, vU = _extremes(dyn, lo[er], hi[er], dT, dP)
        keep = np.nonzero(ok)[0]
        if keep.size == 0:
            return
        er, tj = er[keep], tj[keep]
        wL, durL, vL, wU, durU, vU = wL[keep], durL[keep], vL[keep], wU[keep], durU[keep], vU[keep]
        ends, p_ends = self.ct[tj], self.cp[tj]
        bx = self.bx
        sel = np.nonzero(
            (bx[:, 1] > t_c) & (bx[:, 0] < ends.max()) & (bx[:, 3] > p_c) & (bx[:, 2] < p_ends.max())
        )[0]
        n = keep.size
        base = np.frombuffer(b"".join(lab for lab, _ in items), dtype=np.uint8).reshape(n_e, self.nbytes)[er]
        if sel.size:
            (hitL, aftL), (hitU, aftU) = _sides(
                t_c, p_c, ends, p_ends, [(wL, durL, self.accL), (wU, durU, self.accU)], bx[sel]
            )
            okL: BArr = np.asarray(~hitL.any(axis=1), dtype=np.bool_)
            okU: BArr = np.asarray(~hitU.any(axis=1), dtype=np.bool_)
            full = np.zeros((n, self.n_box), dtype=bool)
            full[:, sel] = aftL
            labL = np.packbits(full, axis=1) | base
            full[:, sel] = aftU
            labU = np.packbits(full, axis=1) | base
        else:
            okL = okU = np.ones(n, dtype=bool)
            labL = labU = base
        same = okL & okU & (labL == labU).all(axis=1)
        accL_t = tuple(float(a) for a in self.accL)
        accU_t = tuple(float(a) for a in self.accU)
        nids = [nid for _, nid in items]
        erl, tjl = er.tolist(), tj.tolist()
        wLl, vLl, wUl, vUl = wL.tolist(), vL.tolist(), wU.tolist(), vU.tolist()
        okLl, okUl, samel = okL.tolist(), okU.tolist(), same.tolist()
        for r in range(n):
            if not (okLl[r] or okUl[r]):
                continue
            j, src = tjl[r], nids[erl[r]]
            if okLl[r]:
                provL: _Prov = (src, wLl[r], accL_t, tuple(durL[r].tolist()))
            if okUl[r]:
                provU: _Prov = (src, wUl[r], accU_t, tuple(durU[r].tolist()))
            if samel[r]:
                self._add_interval(j, labL[r].tobytes(), vLl[r], provL, vUl[r], provU)
                continue
            if okLl[r]:
                self._add(j, labL[r].tobytes(), vLl[r], provL)
            if okUl[r]:
                self._add(j, labU[r].tobytes(), vUl[r], provU)

    def _add(self, j: int, key: bytes, v: float, prov: _Prov) -> None:
        self._add_interval(j, key, v, prov, v, prov)

    def _add_interval(self, j: int, key: bytes, lo: float, plo: _Prov, hi: float, phi: _Prov) -> None:
        ent = self.entries[j]
        nid = ent.get(key)
        if nid is None:
            ent[key] = len(self.nodes)
            self.nodes.append(_Node(float(self.ct[j]), float(self.cp[j]), lo, hi, plo, phi))
            return
        nd = self.nodes[nid]
        if lo < nd.lo:
            nd.lo, nd.prov_lo = lo, plo
        if hi > nd.hi:
            nd.hi, nd.prov_hi = hi, phi
