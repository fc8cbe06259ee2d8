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

Layout: :mod:`.profiles` holds the closed-form profiles (the VIP extremes,
the goal profile, box sides), :mod:`.planner` the corner-by-corner
propagation, :mod:`.rebuild` the back-pointers and the rebuilt motion; this
module checks the arguments and handles the cases without boxes.
"""

from __future__ import annotations

import logging
import math
from typing import Iterable, Sequence

import numpy as np

from ..errors import Infeasible, InvalidInput
from ..model import Box, Limits, Segment, Trajectory, as_interval
from ..tolerances import POS_TOL, TIME_TOL
from .planner import Planner
from .profiles import Dyn, FArr, free_time, goal_profile

__all__ = ["plan_motion", "min_time_free"]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------
# input checks


def _check(
    length: float,
    limits: Limits,
    v_start: float | Sequence[float],
    v_goal: float | Sequence[float] | None,
    t_start: float,
    horizon: float | None,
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
    tol = POS_TOL * max(1.0, v_max)
    lo, hi = as_interval("v_start", v_start)
    if lo < v_min - tol or hi > v_max + tol:
        raise InvalidInput(f"v_start must lie in [v_min, v_max] = [{v_min}, {v_max}], got {v_start!r}")
    vs = (max(lo, v_min), min(hi, v_max))
    if v_goal is None:
        return length, vs, (v_min, v_max), t_start, horizon
    glo, ghi = as_interval("v_goal", v_goal)
    if ghi < v_min - tol or glo > v_max + tol:
        raise InvalidInput(f"v_goal {v_goal!r} does not meet [v_min, v_max] = [{v_min}, {v_max}]")
    glo, ghi = max(glo, v_min), min(ghi, v_max)
    return length, vs, (min(glo, ghi), max(glo, ghi)), t_start, horizon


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
    t = free_time(Dyn.of(limits), length, vs, vg)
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
    dyn = Dyn.of(limits)
    bx = _relevant_boxes(obstacles, length, t_start)
    if horizon is None and bx.shape[0] == 0:
        return _free_trajectory(dyn, length, vs, vg, t_start)
    t_free = free_time(dyn, length, vs, vg)
    if t_free is None:
        raise Infeasible(_goal_reason(length, vs, vg))
    if horizon is not None and t_start + t_free > horizon + POS_TOL:
        raise Infeasible(
            f"horizon too short: even without obstacles the earliest arrival is "
            f"{t_start + t_free:.6g} s > horizon {horizon:.6g} s"
        )
    if bx.shape[0] == 0:
        return _free_trajectory(dyn, length, vs, vg, t_start)
    traj = Planner(dyn, limits, length, vs, vg, t_start, horizon, bx).solve()
    if traj is None:
        if horizon is None:
            raise Infeasible("no collision-free motion reaches the goal")
        raise Infeasible(
            f"no collision-free motion reaches the goal by the horizon {horizon:.6g} s "
            f"(without obstacles the earliest arrival is {t_start + t_free:.6g} s)"
        )
    return traj


_NO_BOXES = np.zeros((0, 4))


def _free_trajectory(
    dyn: Dyn, length: float, vs: tuple[float, float], vg: tuple[float, float], t_start: float
) -> Trajectory:
    prof = goal_profile(dyn, length, vs[0], vs[1], vg[0], vg[1])
    if prof is None:
        raise Infeasible(_goal_reason(length, vs, vg))
    v, durs, _ = prof
    segs = []
    t, p = t_start, 0.0
    for a, dt in zip((dyn.A, 0.0, -dyn.B), durs):
        if dt > TIME_TOL:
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
        if p_hi - b.p_lo <= POS_TOL:
            continue
        rows.append((max(b.t_lo, t_start), b.t_hi, b.p_lo, p_hi))
    return np.asarray(rows, dtype=float).reshape(-1, 4)
