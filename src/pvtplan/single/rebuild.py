"""Rebuilding the planner's answer from its back-pointers.

A (corner, class) node keeps the interval of speeds [lo, hi] with which its
class reaches the corner, and for each end the piece that brought it there
(its provenance). A speed inside the interval is reached by the convex
combination of the two end motions (the class's motions form a convex set,
and so do their accelerations over time), so the rebuild walks the
provenance chains and mixes accelerations where needed.

Numerics. A :class:`Motion` stores the state (t, p, v) at every breakpoint,
not just accelerations: each piece starts from the exact corner it leaves
(t_c, p_c) and its phases are integrated from there, and a combination takes
the combined states of its two motions at every breakpoint. So rounding never
accumulates from one piece to the next (integrating accelerations over
absolute breakpoints lost a ulp of time per phase, which at t = 1e6 s and
a = 1e3 m/s^2 left the robot millimetres short), and a phase too short to
keep as a segment still moves the state it leaves behind. Joints between
segments can therefore differ by a few ulps; :func:`finish` then makes the
arrival speed lie in the goal interval exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import Segment
from ..tolerances import TIME_TOL
from .profiles import FArr

#: Provenance of an end of a (corner, class) interval: the predecessor node, the
#: speed there, and the piece from it (accelerations, durations); None at the start.
Prov = tuple[int, float, tuple[float, ...], tuple[float, ...]] | None


def _time_tol(t: float) -> float:
    """Breakpoints closer than this are one: TIME_TOL, or a few ulps at large |t|."""
    return max(TIME_TOL, 8.0 * math.ulp(abs(t)))


@dataclass
class Motion:
    """A motion as states at its breakpoints: times t (k+1, relative to the
    start time, so that durations keep their precision at large |t|),
    positions p and speeds v there, and on each interval between them its
    duration d (k: the phase's own, not a difference of breakpoints) and
    acceleration a (k). Plain lists: most motions have a handful of phases,
    and numpy's per-call cost would dominate."""

    t: list[float]
    p: list[float]
    v: list[float]
    d: list[float]
    a: list[float]

    @staticmethod
    def at_rest(p0: float, w: float) -> "Motion":
        """The empty motion: the state (0, p0, w) and no interval yet."""
        return Motion([0.0], [p0], [w], [], [])

    def extend(
        self,
        t_c: float,
        p_c: float,
        w: float,
        accs: Sequence[float],
        durs: Sequence[float],
        end: tuple[float, float] | None = None,
    ) -> "Motion":
        """This motion up to its end, which it leaves at the corner (t_c, p_c)
        (t_c relative to the start) with speed w, then the given phases
        integrated from there; ``end`` = (t, p): where the phases are known to
        end (the next corner), set exactly."""
        ts, ps, vs = self.t[:-1], self.p[:-1], self.v[:-1]
        ds, aa = list(self.d), list(self.a)
        ts.append(t_c)
        ps.append(p_c)
        vs.append(w)
        elapsed, p, v = 0.0, p_c, w
        for a, d in zip(accs, durs):
            d = max(float(d), 0.0)
            p += (v + 0.5 * a * d) * d
            v += a * d
            elapsed += d
            ts.append(t_c + elapsed)
            ps.append(p)
            vs.append(v)
            ds.append(d)
            aa.append(float(a))
        if end is not None:
            ts[-1], ps[-1] = end
        return Motion(ts, ps, vs, ds, aa)

    def _index(self, tau: FArr) -> NDArray[np.intp]:
        return np.clip(np.searchsorted(np.asarray(self.t), tau, side="right") - 1, 0, len(self.a) - 1)

    def states(self, tau: FArr) -> tuple[FArr, FArr]:
        """Positions and speeds at the times tau, each from the interval it falls in."""
        if not self.a:
            return np.full(tau.shape, self.p[0]), np.full(tau.shape, self.v[0])
        i = self._index(tau)
        dt = tau - np.asarray(self.t)[i]
        a = np.asarray(self.a)[i]
        return (
            np.asarray(self.p)[i] + (np.asarray(self.v)[i] + 0.5 * a * dt) * dt,
            np.asarray(self.v)[i] + a * dt,
        )

    def accel(self, tau: FArr) -> FArr:
        if not self.a:
            return np.zeros_like(tau)
        return np.asarray(self.a)[self._index(tau)]


def combine(x: Motion, y: Motion, lam: float, end: tuple[float, float, float]) -> Motion:
    """(1 - lam) x + lam y on the union of their breakpoints; both end at the
    node ``end`` = (t relative to the start, p, v), whose state the result takes exactly."""
    if lam <= 0.0:
        return x
    if lam >= 1.0:
        return y
    t_end, p_end, v_end = end
    tb = np.union1d(x.t[:-1], y.t[:-1])
    tol = _time_tol(t_end)
    tb = tb[np.concatenate([[True], np.diff(tb) > tol])]
    tb = tb[tb < t_end - tol]
    tb = np.append(tb, t_end)
    px, vx = x.states(tb)
    py, vy = y.states(tb)
    p = (1.0 - lam) * px + lam * py
    v = (1.0 - lam) * vx + lam * vy
    p[0], v[0] = x.p[0], (1.0 - lam) * x.v[0] + lam * y.v[0]
    p[-1], v[-1] = p_end, v_end
    mid = 0.5 * (tb[:-1] + tb[1:])
    acc = (1.0 - lam) * x.accel(mid) + lam * y.accel(mid)
    return Motion(tb.tolist(), p.tolist(), v.tolist(), np.diff(tb).tolist(), acc.tolist())


@dataclass
class Node:
    """One (corner, class): its point, its speed interval and both ends' provenance."""

    t: float
    p: float
    lo: float
    hi: float
    prov_lo: Prov
    prov_hi: Prov


def rebuild(nodes: list[Node], t_start: float, nid: int, w: float) -> Motion:
    """The motion from the start that reaches node ``nid`` with speed ``w``."""
    memo: dict[tuple[int, int], Motion] = {}

    def end_path(i: int, which: int) -> Motion:
        # iterative post-order over the provenance chain (chains can be long)
        stack = [(i, which)]
        while stack:
            key = stack[-1]
            if key in memo:
                stack.pop()
                continue
            nd = nodes[key[0]]
            prov = nd.prov_lo if key[1] == 0 else nd.prov_hi
            if prov is None:
                memo[key] = Motion.at_rest(0.0, nd.lo if key[1] == 0 else nd.hi)
                stack.pop()
                continue
            pid, pw, _, _ = prov
            need = [k for k in _ends_needed(nodes[pid], pid, pw) if k not in memo]
            if need:
                stack.extend(need)
                continue
            pred = nodes[pid]
            base = _at_speed(pred, pid, pw, memo, t_start)
            memo[key] = base.extend(pred.t - t_start, pred.p, pw, prov[2], prov[3], end=(nd.t - t_start, nd.p))
            stack.pop()
        return memo[(i, which)]

    for k in _ends_needed(nodes[nid], nid, w):
        end_path(*k)
    return _at_speed(nodes[nid], nid, w, memo, t_start)


def _ends_needed(nd: Node, nid: int, w: float) -> list[tuple[int, int]]:
    if nd.hi - nd.lo <= TIME_TOL or w <= nd.lo + TIME_TOL:
        return [(nid, 0)]
    if w >= nd.hi - TIME_TOL:
        return [(nid, 1)]
    return [(nid, 0), (nid, 1)]


def _at_speed(nd: Node, nid: int, w: float, memo: dict[tuple[int, int], Motion], t_start: float) -> Motion:
    if nd.prov_lo is None and nd.prov_hi is None:
        return Motion.at_rest(0.0, w)
    ends = _ends_needed(nd, nid, w)
    if len(ends) == 1:
        return memo[ends[0]]
    lam = (w - nd.lo) / (nd.hi - nd.lo)
    return combine(memo[(nid, 0)], memo[(nid, 1)], lam, (nd.t - t_start, nd.p, w))


def segments(path: Motion, t_start: float) -> list[Segment]:
    """The motion as Segments from t_start, each from its own breakpoint state."""
    t, p, v, d, a = path.t, path.p, path.v, path.d, path.a
    return merge_short([Segment(t_start + t[k], p[k], v[k], a[k], d[k]) for k in range(len(a))], _time_tol(t[-1]))


def merge_short(segs: list[Segment], tol: float) -> list[Segment]:
    """Segments without those shorter than tol: each such one is absorbed by the
    next (which then starts at its start, in time and state), the last one by
    the one before; so the motion still starts at its start, and the speed it
    loses is at most its acceleration times tol."""
    out: list[Segment] = []
    pending: Segment | None = None
    for s in segs:
        if pending is not None:
            s = Segment(pending.t, pending.p, pending.v, s.a, pending.dt + s.dt)
            pending = None
        if s.dt > tol:
            out.append(s)
        else:
            pending = s
    if pending is not None and pending.dt > 0.0:
        if out:
            out[-1] = out[-1]._replace(dt=out[-1].dt + pending.dt)
        else:
            out.append(pending)
    return out


def finish(segs: list[Segment], goal: tuple[float, float]) -> tuple[Segment, ...]:
    """The segments with the last one's end speed moved into ``goal`` exactly.

    The closed forms and the combinations leave it a few ulps off (a "stop"
    at -3.6e-15 m/s). A braking or accelerating end is snapped by its
    duration, then by its start speed (ulps both: the position moves by far
    less than 1e-12 of the path); a point goal it still misses is met by
    splitting the last phase, so that the final piece starts near the goal
    speed, where float64 can land on it.
    """
    lo, hi = goal
    last = segs[-1]
    if lo <= last.v_end <= hi:
        return tuple(segs)
    target = min(max(last.v_end, lo), hi)
    if last.a == 0.0:
        segs[-1] = last._replace(v=target)
        return tuple(segs)
    dt = (target - last.v) / last.a
    if dt > 0.0:
        last = last._replace(dt=dt)
    last = _land(last, lo, hi)
    segs[-1] = last
    if not lo <= last.v_end <= hi:
        # a point goal (or an interval narrower than the spacing of floats at
        # the segment's start speed): end on a short tail starting near it
        head, tail = _split_near(last, target)
        if head is not None:
            segs[-1:] = [head, tail]
    return tuple(segs)


def _land(s: Segment, lo: float, hi: float) -> Segment:
    """Nudge the start speed and the duration by a few ulps until v + a dt lies
    in [lo, hi] (the sum rounds to even on ties, so moving v alone can skip
    the target); the closest try when none lands."""
    if lo <= s.v_end <= hi:
        return s
    up = s.v_end < lo
    first = s._replace(v=(lo if up else hi) - s.a * s.dt)  # lands whenever target - a dt is exact (0: always)
    if lo <= first.v_end <= hi:
        return first
    best, gap = s, math.inf
    dt = s.dt
    for _ in range(3):
        v = s.v
        for _ in range(6):
            end = v + s.a * dt
            if lo <= end <= hi:
                return s._replace(v=v, dt=dt)
            miss = lo - end if end < lo else end - hi
            if miss < gap:
                best, gap = s._replace(v=v, dt=dt), miss
            v = float(np.nextafter(v, math.inf if up else -math.inf))
        dt = float(np.nextafter(dt, math.inf if (s.a > 0.0) == up else 0.0))
    return best


def _split_near(s: Segment, target: float) -> tuple[Segment | None, Segment]:
    """Split s so that its tail starts in the target's binade (where float64
    spacing matches the target's), so that v + a dt can land on it."""
    mag = abs(target)
    _, e = math.frexp(mag)  # mag in [2^(e-1), 2^e)
    room = (2.0**e - mag) if (s.a < 0.0) == (target >= 0.0) else (mag - 2.0 ** (e - 1))
    dv = min(mag / 4.0, room / 2.0) if room > 0.0 else mag / 4.0
    tail_dt = min(s.dt, dv / abs(s.a)) if dv > 0.0 else s.dt
    if tail_dt >= s.dt:
        return None, s
    head = s._replace(dt=s.dt - tail_dt)
    tail = Segment(head.t_end, head.p_end, target - s.a * tail_dt, s.a, tail_dt)
    return head, _land(tail, target, target) if not target <= tail.v_end <= target else tail
