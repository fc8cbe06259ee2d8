"""An independent feasibility checker for single-robot trajectories.

It reads the segments' fields directly (not ``Trajectory.at``) and checks a
trajectory on its own time span [t_start, arrival]: a box matters only while
the robot is on the path, so a box that begins at or after the arrival is
met, and a box reaching past the goal can be passed before only by having
arrived by its t_lo. With ``at_goal='stay'`` the robot also stands at the
goal from its arrival on, so a box whose open p-range contains the goal must
end by the arrival; with ``at_start='present'`` it stands at p = 0 before
t_start, so no box may contain p = 0 then. Speed limits (p_lo, p_hi, v_max)
are checked exactly per segment: speed is linear in time on a segment, so its
largest value where p lies in [p_lo, p_hi] is at an end of that time range,
found by bisection on the segment's own position.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from pvtplan.model import Box, Limits, Segment, Trajectory

BoxLike = Box | Sequence[float]


def _interval(value: float | Sequence[float] | None, default: tuple[float, float]) -> tuple[float, float]:
    if value is None:
        return default
    if isinstance(value, (int, float)):
        return float(value), float(value)
    lo, hi = (float(x) for x in value)
    return lo, hi


def violations(
    traj: Trajectory,
    length: float,
    limits: Limits,
    boxes: Sequence[BoxLike] = (),
    v_start: float | Sequence[float] = 0.0,
    v_goal: Sequence[float] | None = None,
    t_start: float = 0.0,
    tol: float = 1e-7,
    samples_per_segment: int = 40,
    *,
    at_goal: str = "leave",
    at_start: str = "absent",
    speed_limits: Sequence[Sequence[float]] = (),
) -> list[str]:
    """Everything wrong with ``traj`` as a solution; empty when it is feasible."""
    lim = limits
    out: list[str] = []
    segs = list(traj.segments)
    s_lo, s_hi = _interval(v_start, (0.0, 0.0))
    g_lo, g_hi = _interval(v_goal, (lim.v_min, lim.v_max))
    if at_goal == "stay":
        g_lo, g_hi = 0.0, 0.0
    first, last = segs[0], segs[-1]
    if abs(first.t - t_start) > tol:
        out.append(f"starts at t={first.t}, not t_start={t_start}")
    if abs(first.p) > tol:
        out.append(f"starts at p={first.p}, not 0")
    if not (s_lo - tol <= first.v <= s_hi + tol):
        out.append(f"start speed {first.v} not in [{s_lo}, {s_hi}]")

    # Recomputed here rather than taken from Segment's properties.
    def p_end(s: Segment) -> float:
        return s.p + s.v * s.dt + 0.5 * s.a * s.dt * s.dt

    def v_end(s: Segment) -> float:
        return s.v + s.a * s.dt

    for i, s in enumerate(segs):
        if s.dt < -tol:
            out.append(f"segment {i}: negative duration {s.dt}")
        if s.dt > tol and not (lim.a_min - tol <= s.a <= lim.a_max + tol):
            out.append(f"segment {i}: a={s.a} outside [{lim.a_min}, {lim.a_max}]")
        for name, v in (("start", s.v), ("end", v_end(s))):
            if not (lim.v_min - tol <= v <= lim.v_max + tol):
                out.append(f"segment {i}: {name} speed {v} outside [{lim.v_min}, {lim.v_max}]")
        if i + 1 < len(segs):
            n = segs[i + 1]
            scale = max(1.0, abs(n.t), abs(n.p))
            if abs(s.t + s.dt - n.t) > tol * scale:
                out.append(f"segments {i},{i + 1}: time gap {n.t - (s.t + s.dt)}")
            if abs(p_end(s) - n.p) > tol * scale:
                out.append(f"segments {i},{i + 1}: position jump {n.p - p_end(s)}")
            if abs(v_end(s) - n.v) > tol * max(1.0, abs(n.v)):
                out.append(f"segments {i},{i + 1}: speed jump {n.v - v_end(s)}")
    t_arr = last.t + last.dt
    if abs(p_end(last) - length) > tol * max(1.0, length):
        out.append(f"ends at p={p_end(last)}, not length={length}")
    if not (max(g_lo, lim.v_min) - tol <= v_end(last) <= min(g_hi, lim.v_max) + tol):
        out.append(f"arrival speed {v_end(last)} not in goal [{g_lo}, {g_hi}]")

    t0 = np.array([s.t for s in segs])
    p0 = np.array([s.p for s in segs])
    v0 = np.array([s.v for s in segs])
    a0 = np.array([s.a for s in segs])

    def pos(t: np.ndarray) -> np.ndarray:
        idx = np.clip(np.searchsorted(t0, t, side="right") - 1, 0, len(segs) - 1)
        d = t - t0[idx]
        return p0[idx] + v0[idx] * d + 0.5 * a0[idx] * d * d

    fine = [np.linspace(s.t, s.t + s.dt, samples_per_segment) for s in segs if s.dt > 0]
    for b in (bb if isinstance(bb, Box) else Box(*bb) for bb in boxes):
        if b.empty or b.t_hi <= t_start or b.t_lo >= t_arr or b.p_hi <= 0 or b.p_lo >= length:
            continue
        t_in = max(b.t_lo, t_start)
        p_in = float(pos(np.array([t_in]))[0])
        ok_before = p_in >= min(b.p_hi, length) - tol
        ok_after = b.t_hi <= t_arr + tol and float(pos(np.array([b.t_hi]))[0]) <= b.p_lo + tol
        if not (ok_before or ok_after):
            out.append(
                f"box {b.t_lo, b.t_hi, b.p_lo, b.p_hi}: p(t_lo)={p_in}, "
                f"p(t_hi)={'arrived' if b.t_hi > t_arr else pos(np.array([b.t_hi]))[0]}"
            )
        # Direct check, independent of the before/after argument.
        ts = np.concatenate(fine + [np.array([t_in, min(b.t_hi, t_arr)])])
        ts = ts[(ts > b.t_lo + tol) & (ts < b.t_hi - tol)]
        ps = pos(ts)
        inside = (ps > b.p_lo + tol) & (ps < b.p_hi - tol)
        if np.any(inside):
            k = int(np.argmax(inside))
            out.append(f"box {b.t_lo, b.t_hi, b.p_lo, b.p_hi}: inside at t={ts[k]}, p={ps[k]}")
    boxes_ = [bb if isinstance(bb, Box) else Box(*bb) for bb in boxes]
    if at_goal == "stay":
        for b in boxes_:
            if not b.empty and b.p_lo < length - tol and b.p_hi > length + tol and b.t_hi > t_arr + tol:
                out.append(f"box {b.t_lo, b.t_hi, b.p_lo, b.p_hi}: parked inside it from t={t_arr}")
    if at_start == "present":
        for b in boxes_:
            if not b.empty and b.p_lo < -tol and b.p_hi > tol and b.t_lo < t_start - tol:
                out.append(f"box {b.t_lo, b.t_hi, b.p_lo, b.p_hi}: standing inside it before t_start")
    for k, (z_lo, z_hi, z_v) in enumerate(speed_limits):
        for i, s in enumerate(segs):
            worst = _fastest_in(s, float(z_lo), float(z_hi))
            if worst is not None and worst > z_v + tol:
                out.append(f"segment {i}: speed {worst} above speed limit {k} ({z_v} on [{z_lo}, {z_hi}])")
    if not math.isfinite(t_arr):
        out.append("arrival time is not finite")
    return out


def _fastest_in(s: Segment, z_lo: float, z_hi: float) -> float | None:
    """Largest speed of segment s while its position lies in [z_lo, z_hi] (None: never)."""
    if s.dt <= 0:
        return None

    def p(t: float) -> float:
        return s.p + s.v * t + 0.5 * s.a * t * t

    def first(level: float) -> float:
        # first time in [0, dt] with p >= level; p is non-decreasing when v >= 0 on the segment
        lo, hi = 0.0, s.dt
        if p(lo) >= level:
            return lo
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if p(mid) >= level:
                hi = mid
            else:
                lo = mid
        return hi

    p0, p1 = p(0.0), p(s.dt)
    if p1 < z_lo or p0 > z_hi:
        return None
    t_in = first(z_lo)
    t_out = s.dt if p1 <= z_hi else first(z_hi)  # beyond z_hi right after t_out
    return max(s.v + s.a * t_in, s.v + s.a * t_out)
