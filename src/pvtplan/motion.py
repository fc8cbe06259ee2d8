"""Evaluation of piecewise-parabolic motion along a path.

A planned motion is a list of contiguous constant-acceleration segments
(t, p, v, a, dt) (DESIGN.md section 2), from the robot's start (p = 0) to its
goal (p = L). Outside that time the planned position is clamped: before its
start the robot stands at p = 0, after its arrival at p = L, both at rest
(docs/model.md, section 2: whether the robot *exists* then is a property of
the robot, ``at_start`` and ``at_goal``, that its users apply).
:class:`Motion` evaluates that vectorised over arrays of times and finds when
a position is first reached. :meth:`pvtplan.model.Trajectory.at` and the risk
model (:class:`pvtplan.risk.Occupancy`) both evaluate through it, so they
agree to the last bit on where a robot is planned to be.

This module imports nothing from pvtplan: model imports it.
"""

from __future__ import annotations

import bisect
import math
from typing import Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["FAR", "Motion"]

Array = NDArray[np.float64]

#: Stand-in for an infinite elapsed time in the run-in or run-out, s: an
#: infinite time runs out to +-FAR * speed m, as good as infinite for every
#: probability, and zero speeds never meet infinite times (no 0 * inf).
FAR = 1e150


class SegmentLike(Protocol):
    """What Motion reads of a segment (pvtplan.model.Segment is one)."""

    @property
    def t(self) -> float: ...
    @property
    def p(self) -> float: ...
    @property
    def v(self) -> float: ...
    @property
    def a(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def t_end(self) -> float: ...
    @property
    def p_end(self) -> float: ...
    @property
    def v_end(self) -> float: ...


class Motion:
    """A non-empty run of segments and its two rests, as one table of pieces.

    Piece 0 is the rest at p = 0 before the start, pieces 1..n the segments,
    piece n + 1 the rest at p = L after the arrival. On piece k, with dt the
    elapsed time clipped to the piece (so zero speeds never meet infinite
    times),

        p(t) = p_k + dt (v_k + (a_k / 2) dt).
    """

    __slots__ = ("segments", "t_start", "arrival_time", "path_length", "v_start", "v_arrival",
                 "_bounds", "_table", "_ends", "_sorted")

    def __init__(self, segments: Sequence[SegmentLike]) -> None:
        if not segments:
            raise ValueError("a motion needs at least one segment")
        segs = tuple(segments)
        self.segments = segs
        self.t_start = segs[0].t
        self.arrival_time = segs[-1].t_end
        self.path_length = segs[-1].p_end
        vs, ve = segs[0].v, segs[-1].v_end
        self.v_start = vs
        self.v_arrival = ve
        n = len(segs)
        # piece k covers bounds[k - 1] <= t < bounds[k] (searchsorted "right")
        # (the arrival instant itself belongs to the last segment, so that at()
        # there gives the arrival speed, not the rest's)
        self._bounds = np.array([g.t for g in segs] + [math.nextafter(self.arrival_time, math.inf)])
        ref = [self.t_start] + [g.t for g in segs] + [self.arrival_time]
        p = [0.0] + [g.p for g in segs] + [self.path_length]
        # the rests before the start and after the arrival: no speed, no clip room
        v = [0.0] + [g.v for g in segs] + [0.0]
        half_acc = [0.0] + [0.5 * g.a for g in segs] + [0.0]
        cap_lo = [0.0] * (n + 2)
        cap_hi = [0.0] + [g.dt for g in segs] + [0.0]
        # rows: piece start, elapsed-time clip (lo, hi), position, speed, half acceleration
        self._table = np.array((ref, cap_lo, cap_hi, p, v, half_acc))
        self._ends = [g.p_end for g in segs]
        # unsorted only when a speed is a hair below 0 (round-off)
        self._sorted = all(self._ends[i] <= self._ends[i + 1] for i in range(n - 1))

    def position(self, t: Array) -> Array:
        """Planned position at times t (any shape), m."""
        co = self._table.take(self._bounds.searchsorted(t, "right"), axis=1)
        dt = np.minimum(np.maximum(t - co[0], co[1]), co[2])
        p: Array = co[3] + dt * (co[4] + co[5] * dt)
        return p

    def kinematics(self, t: Array) -> tuple[Array, Array, Array]:
        """Planned position (m), speed (m/s) and acceleration (m/s^2) at times t (any shape)."""
        co = self._table.take(self._bounds.searchsorted(t, "right"), axis=1)
        dt = np.minimum(np.maximum(t - co[0], co[1]), co[2])
        acc: Array = 2.0 * co[5]
        p: Array = co[3] + dt * (co[4] + co[5] * dt)
        v: Array = co[4] + acc * dt
        return p, v, acc

    def first_reach(self, x: float, strict: bool) -> float:
        """inf{t : p(t) >= x} (strict: p(t) > x), s, over all t including the
        extensions: -inf when the run-in already is there, +inf when the
        position is never reached. Assumes p non-decreasing; finds the segment
        by bisection when the segment ends are sorted."""
        if (0.0 > x) if strict else (0.0 >= x):
            return -math.inf  # standing there before the start
        segs = self.segments
        if self._sorted:
            k = bisect.bisect_right(self._ends, x) if strict else bisect.bisect_left(self._ends, x)
        else:
            k = next((i for i, e in enumerate(self._ends) if ((e > x) if strict else (e >= x))), len(segs))
        if k < len(segs):
            # the first segment whose end reaches x: the smaller root of
            # p + v tau + a tau^2 / 2 = x, written 2 dx / (v + sqrt(v^2 + 2 a dx))
            # so that it does not cancel when a is tiny, clipped to the segment
            seg = segs[k]
            if seg.dt > 0.0:
                if (seg.p > x) if strict else (seg.p >= x):
                    return seg.t
                dx = x - seg.p
                disc = math.sqrt(max(seg.v * seg.v + 2.0 * seg.a * dx, 0.0))
                den = seg.v + disc
                tau = 2.0 * dx / den if den > 0.0 else 0.0
                return seg.t + min(max(tau, 0.0), seg.dt)
            return seg.t
        return math.inf  # beyond the goal: never

