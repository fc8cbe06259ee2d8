"""Rebuilding the planner's answer from its back-pointers.

A (corner, class) node keeps the interval of speeds [lo, hi] with which its
class reaches the corner, and for each end the piece that brought it there
(its provenance). A speed inside the interval is reached by the convex
combination of the two end motions (the class's motions form a convex set,
and so do their accelerations over time), so the rebuild walks the
provenance chains and mixes accelerations where needed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..model import Segment
from ..tolerances import TIME_TOL
from .profiles import FArr

#: Provenance of an end of a (corner, class) interval: the predecessor node, the
#: speed there, and the piece from it (accelerations, durations); None at the start.
Prov = tuple[int, float, tuple[float, ...], tuple[float, ...]] | None


@dataclass
class Motion:
    """A motion as piecewise-constant acceleration: start speed, breakpoints
    from t_start to the end, one acceleration per interval between them."""

    v0: float
    tb: FArr
    acc: FArr

    def extend(self, t_c: float, accs: Sequence[float], durs: Sequence[float]) -> "Motion":
        """This motion up to t_c, followed by the given phases (shorter ones dropped)."""
        ts = [t_c]
        aa: list[float] = []
        for a, d in zip(accs, durs):
            if d > TIME_TOL:
                ts.append(ts[-1] + d)
                aa.append(a)
        tb = np.concatenate([self.tb[:-1], np.asarray(ts)])
        return Motion(self.v0, tb, np.concatenate([self.acc, np.asarray(aa, dtype=float)]))


def combine(x: Motion, y: Motion, lam: float) -> Motion:
    """(1 - lam) x + lam y, on the union of their breakpoints."""
    if lam <= 0.0:
        return x
    if lam >= 1.0:
        return y
    end = max(x.tb[-1], y.tb[-1])
    tb = np.union1d(x.tb[:-1], y.tb[:-1])
    tb = np.append(tb[np.concatenate([[True], np.diff(tb) > TIME_TOL])], end)
    if tb.size >= 2 and tb[-1] - tb[-2] <= TIME_TOL:
        tb = np.delete(tb, -2)
    mid = 0.5 * (tb[:-1] + tb[1:])

    def acc_at(p: Motion) -> FArr:
        if p.acc.size == 0:
            return np.zeros_like(mid)
        i = np.clip(np.searchsorted(p.tb, mid, side="right") - 1, 0, p.acc.size - 1)
        return p.acc[i]

    acc = (1.0 - lam) * acc_at(x) + lam * acc_at(y)
    return Motion((1.0 - lam) * x.v0 + lam * y.v0, tb, acc)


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
                memo[key] = Motion(nd.lo if key[1] == 0 else nd.hi, np.array([t_start]), np.zeros(0))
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


def _ends_needed(nd: Node, nid: int, w: float) -> list[tuple[int, int]]:
    if nd.hi - nd.lo <= TIME_TOL or w <= nd.lo + TIME_TOL:
        return [(nid, 0)]
    if w >= nd.hi - TIME_TOL:
        return [(nid, 1)]
    return [(nid, 0), (nid, 1)]


def _at_speed(nd: Node, nid: int, w: float, memo: dict[tuple[int, int], Motion], t_start: float) -> Motion:
    if nd.prov_lo is None and nd.prov_hi is None:
        return Motion(w, np.array([t_start]), np.zeros(0))
    ends = _ends_needed(nd, nid, w)
    if len(ends) == 1:
        return memo[ends[0]]
    lam = (w - nd.lo) / (nd.hi - nd.lo)
    return combine(memo[(nid, 0)], memo[(nid, 1)], lam)


def segments(path: Motion) -> tuple[Segment, ...]:
    """The motion as contiguous Segments (zero-length pieces dropped)."""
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
