"""An independent feasibility checker for single-robot trajectories.

It reads the segments' fields directly (not ``Trajectory.at``) and checks a
trajectory on its own time span [t_start, arrival]: a box matters only while
the robot is on the path, so a box that begins at or after the arrival is
met, and a box reaching past the goal can be passed before only by having
arrived by its t_lo.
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
) -> list[str]:
    """Everything wrong with ``traj`` as a solution; empty when it is feasible."""
    lim = limits
    out: list[str] = []
    segs = list(traj.segments)
    s_lo, s_hi = _interval(v_start, (0.0, 0.0))
    g_lo, g_hi = _interval(v_goal, (lim.v_min, lim.v_max))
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
    if not math.isfinite(t_arr):
        out.append("arrival time is not finite")
    return out
