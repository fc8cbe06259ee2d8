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
by the example from the last corner that the extremal motion touches. (An
entry whose interval lies inside another's at the same corner need not be
expanded either, since what follows a corner depends on the state there,
not on the class: ``planner.PRUNE_NESTED``, off for now.) The
goal is tried from the start and every (corner, class, interval) with the
fastest admissible profile, and the motion is rebuilt from back-pointers
(interior speeds of a class as convex combinations of its two extremes).

Everything is closed form (the profiles are pieces of parabolas) and the
propagation from one corner to all later ones is vectorised with numpy.

Presence (docs/model.md section 2). A robot that leaves (``at_goal='leave'``)
is gone once it arrives, so boxes are clipped to p <= L and "before" a box
that reaches past the goal means "arrived by its t_lo". A robot that stays
brakes to rest and stands at L forever: boxes are not clipped, a box whose
open p-range contains L can only be passed after, upper-left corners above L
are unreachable, and an arrival counts only once every such box has ended. A
robot that is present stands at p = 0 before its start, so a box containing
p = 0 before t_start leaves no motion at all.

Speed limits (docs/model.md section 5) are handled exactly in the phase
plane: :mod:`.limited` gives the theory and the profiles, :mod:`.limited_search`
the search changes (disjoint intervals per class, a rebuild by start-speed
bisection and lambda-combination).

Numerics: pieces are rebuilt from states anchored at their corners, phase by
phase, with times relative to the start (:mod:`.rebuild`), and the arrival
speed is snapped into v_goal exactly. The inputs must lie in
:data:`RANGE` (docs/formats.md), where the absolute tolerances of
:mod:`pvtplan.tolerances` are meaningful; every trajectory returned ends at
p = L within 1e-9 relative, with an arrival speed in v_goal, within the
limits and contiguous.

Layout: :mod:`.checks` validates the arguments, :mod:`.profiles` holds the
closed-form profiles (the VIP extremes, the goal profile, box sides),
:mod:`.planner` the corner-by-corner propagation, :mod:`.rebuild` the
back-pointers and the rebuilt motion, :mod:`.limited` and
:mod:`.limited_search` the same under speed limits; this module handles
presence and the cases without boxes.
"""

from __future__ import annotations

import functools
import logging
import math
from typing import Iterable, Sequence

import numpy as np

from ..errors import Infeasible, InvalidInput
from ..model import Box, Limits, Segment, SpeedLimit, Trajectory
from ..tolerances import POS_TOL, TIME_TOL
from .checks import RANGE, AtGoal, AtStart, Spec, check_args, check_box_times
from .planner import Planner
from .profiles import Dyn, FArr, free_time, goal_profile
from .limited import Limited
from .late import depart_late
from .limited_search import LimitedPlanner
from .rebuild import Motion, finish, merge_short, segments

__all__ = ["plan_motion", "min_time_free", "RANGE"]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------
# public API


def min_time_free(
    length: float,
    limits: Limits,
    v_start: float | tuple[float, float] = 0.0,
    v_goal: float | tuple[float, float] | None = None,
    *,
    speed_limits: Iterable[SpeedLimit | Sequence[float]] = (),
) -> float:
    """Shortest duration (s) to cover ``length`` m without obstacles, from a start
    speed in ``v_start`` to a goal speed in ``v_goal`` (None: any), under
    ``speed_limits`` (as for plan_motion); raises Infeasible when the goal speed
    cannot be met."""
    spec = check_args(length, limits, v_start, v_goal, 0.0, None, speed_limits=speed_limits)
    if spec.speed_limits:
        return plan_motion(length, limits, (), v_start, v_goal, speed_limits=spec.speed_limits).duration
    t = free_time(Dyn.of(limits), spec.length, spec.vs, spec.vg)
    if t is None:
        raise Infeasible(_goal_reason(spec))
    return t


def _goal_reason(spec: Spec) -> str:
    vs, vg = spec.vs, spec.vg
    return (
        f"goal speed unreachable: no motion over {spec.length} m from a start speed in "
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
    *,
    at_goal: AtGoal = "leave",
    at_start: AtStart = "absent",
    speed_limits: Iterable[SpeedLimit | Sequence[float]] = (),
) -> Trajectory:
    """Earliest collision-free motion from p = 0 at ``t_start`` to p = ``length``.

    length: path length, m (> 0).
    limits: speed and acceleration bounds.
    obstacles: open path-time boxes to avoid (touching is allowed); boxes that end
        before ``t_start`` or have no interior are ignored.
    v_start: start speed, m/s, or a (lo, hi) interval the planner may choose from.
    v_goal: goal speed, m/s, or a (lo, hi) interval; None means any in [v_min, v_max]
        (for ``at_goal='stay'``: None or an interval containing 0; the robot arrives at rest).
    t_start: start time, s.
    horizon: latest allowed arrival, s (absolute time); None for no limit.
    at_goal: ``leave`` (default): the robot is gone once it arrives, so boxes are
        clipped to p <= length; ``stay``: it brakes to rest at the goal and stands
        there forever, so it may arrive only once no box covers p = length any more.
    at_start: ``absent`` (default): the robot does not exist before t_start;
        ``present``: it stands at p = 0 before t_start, so a box covering p = 0
        before t_start makes the problem infeasible; ``station``: it waits off
        its path from t_start until it departs (at rest: v_start 0), so no box
        holds it at p = 0, and the motion returned starts at its departure.
    speed_limits: v <= v_max on path stretches, as SpeedLimit or (p_lo, p_hi, v_max)
        (m, m, m/s), sorted and disjoint (touching allowed), each v_max in
        (v_min, limits.v_max]; needs v_min = 0.

    Every value must lie in the supported numeric range (docs/formats.md,
    ``pvtplan.single.RANGE``). Returns the time-optimal Trajectory: it ends at
    p = length with a speed in v_goal exactly (0.0 for a stop). Raises Infeasible
    (with a reason) when no motion exists, InvalidInput for bad arguments.
    """
    spec = check_args(length, limits, v_start, v_goal, t_start, horizon, at_goal, at_start, speed_limits)
    if spec.at_start == "station":
        if spec.vs != (0.0, 0.0):
            raise InvalidInput(f"at_start 'station' needs v_start 0 (it departs from rest), got {v_start!r}")
        # waiting at its station the robot is off its path: no box holds it at
        # p = 0; the motion returned starts when it departs, as late as its
        # waits on the floor allow (the same arrival: late.py)
        absent = spec._replace(at_start="absent")
        bx, t_park = _relevant_boxes([_off_start(b) for b in obstacles], absent)
        return depart_late(departure(_within(_plan_relevant(limits, absent, bx, t_park), limits)), bx)
    return _within(_plan(limits, obstacles, spec), limits)


def _within(traj: Trajectory, limits: Limits) -> Trajectory:
    """``traj`` with accelerations a few ulps outside [a_min, a_max] (rounding
    in the profiles' closed forms) set to the bound; positions and speeds move
    by far less than any tolerance (0.5 da dt^2 with da ~ 1e-17)."""
    lo, hi = limits.a_min, limits.a_max
    slack = 16.0 * math.ulp(max(abs(lo), abs(hi)))
    if all(lo <= g.a <= hi for g in traj.segments):
        return traj
    segs = []
    for g in traj.segments:
        a = g.a
        if lo - slack <= a < lo:
            a = lo
        elif hi < a <= hi + slack:
            a = hi
        segs.append(g if a == g.a else Segment(g.t, g.p, g.v, a, g.dt))
    if all(new is old for new, old in zip(segs, traj.segments)):
        return traj  # outside by more than rounding: a planner error the checks downstream report
    return Trajectory(tuple(segs))


#: A robot at its station departs into a box over its start this long after
#: the box ends, s: not at the very instant (when another robot leaves the
#: floor inside the zone at its arrival, both exist at that instant: the
#: model's existence intervals are closed, docs/model.md section 2).
DEPART_GAP = 1e-6


def _off_start(b: Box) -> Box:
    """``b`` as a robot waiting at its station sees it: positions from p = 0 on
    (the open box no longer holds p = 0 itself; a box wholly behind the start
    is empty), and, when it covers the start, until DEPART_GAP after its end."""
    if not isinstance(b, Box) or b.p_lo >= 0.0:
        return b  # a bad item is refused by the planner's own checks
    covers = b.p_hi > POS_TOL and b.p_lo < -POS_TOL
    return Box(b.t_lo, b.t_hi + DEPART_GAP if covers else b.t_hi, 0.0, max(b.p_hi, 0.0), kind=b.kind,
               source=b.source)


def departure(traj: Trajectory) -> Trajectory:
    """``traj`` without its first segments of standing still at p = 0 (a robot
    at its station departs at the end of them; it is not on its path before)."""
    segs = traj.segments
    k = 0
    while k < len(segs) - 1 and segs[k].p == 0.0 and segs[k].v == 0.0 and segs[k].a == 0.0:
        k += 1
    return traj if k == 0 else Trajectory(segs[k:])


def _plan(limits: Limits, obstacles: Iterable[Box], spec: Spec) -> Trajectory:
    return _plan_relevant(limits, spec, *_relevant_boxes(obstacles, spec))


def _plan_relevant(limits: Limits, spec: Spec, bx: FArr, t_park: float) -> Trajectory:
    """:func:`_plan` on the boxes that matter (:func:`_relevant_boxes`)."""
    dyn = Dyn.of(limits)
    if spec.speed_limits:
        return _plan_limited(dyn, limits, spec, bx, t_park)
    horizon = spec.horizon
    if horizon is None and bx.shape[0] == 0:
        return _free_trajectory(dyn, spec)
    t_free = free_time(dyn, spec.length, spec.vs, spec.vg)
    if t_free is None:
        raise Infeasible(_goal_reason(spec))
    _check_horizon(spec, t_free, t_park)
    if bx.shape[0] == 0:
        return _free_trajectory(dyn, spec)
    traj = Planner(dyn, limits, spec.length, spec.vs, spec.vg, spec.t_start, horizon, bx, t_park).solve()
    if traj is None:
        raise Infeasible(_blocked_reason(spec, t_free))
    return traj


def _check_horizon(spec: Spec, t_free: float, t_park: float) -> None:
    t0, horizon = spec.t_start, spec.horizon
    if horizon is None:
        return
    if t0 + t_free > horizon + POS_TOL:
        raise Infeasible(
            f"horizon too short: even without obstacles the earliest arrival is "
            f"{t0 + t_free:.6g} s > horizon {horizon:.6g} s"
        )
    if t_park > horizon + POS_TOL:
        raise Infeasible(
            f"the goal is covered by an obstacle until {t_park:.6g} s, after the horizon {horizon:.6g} s, "
            "and a robot that stays at its goal cannot park inside it"
        )


def _blocked_reason(spec: Spec, t_free: float) -> str:
    if spec.horizon is None:
        return "no collision-free motion reaches the goal"
    return (
        f"no collision-free motion reaches the goal by the horizon {spec.horizon:.6g} s "
        f"(without obstacles the earliest arrival is {spec.t_start + t_free:.6g} s)"
    )


@functools.lru_cache(maxsize=256)
def _profiles(dyn: Dyn, pieces: tuple[tuple[float, float, float], ...], length: float) -> Limited:
    """One Limited per robot: a coordinator re-plans the same robot thousands of
    times, and building its ceiling costs about as much as a small plan.
    (Limited holds no state of a call.)"""
    return Limited(dyn, pieces, length)


def _plan_limited(dyn: Dyn, limits: Limits, spec: Spec, bx: FArr, t_park: float) -> Trajectory:
    """plan_motion with speed limits: the same steps on the phase-plane profiles."""
    prof = _profiles(dyn, spec.speed_limits, spec.length)
    cap = prof.v_cap(0.0)
    vs = spec.vs
    if vs[0] > cap + POS_TOL * max(1.0, cap):
        raise Infeasible(
            f"start speed {vs[0]} m/s is above what the speed limits allow at the start ({cap:.6g} m/s: "
            "the limit there, or the speed from which the robot can still brake for the next one)"
        )
    spec = spec._replace(vs=(vs[0], min(vs[1], cap)))
    ok, w, dur, _ = prof.goal(0.0, np.array([spec.vs[0]]), np.array([spec.vs[1]]), spec.vg[0], spec.vg[1], spec.length)
    if not ok[0]:
        raise Infeasible(_goal_reason(spec) + " under the speed limits")
    t_free = float(dur[0].sum())
    _check_horizon(spec, t_free, t_park)
    if bx.shape[0] == 0:
        path = Motion.at_rest(0.0, float(w[0])).extend(0.0, 0.0, float(w[0]), prof.acc_goal.tolist(), dur[0].tolist())
        return Trajectory(finish(segments(path, spec.t_start), spec.vg))
    planner = LimitedPlanner(
        dyn, limits, spec.length, spec.vs, spec.vg, spec.t_start, spec.horizon, bx, t_park, prof
    )
    traj = planner.solve()
    if traj is None:
        raise Infeasible(_blocked_reason(spec, t_free))
    return traj


_NO_BOXES = np.zeros((0, 4))


def _free_trajectory(dyn: Dyn, spec: Spec) -> Trajectory:
    vs, vg = spec.vs, spec.vg
    prof = goal_profile(dyn, spec.length, vs[0], vs[1], vg[0], vg[1])
    if prof is None:
        raise Infeasible(_goal_reason(spec))
    v, durs, _ = prof
    # built directly: a Motion would double the cost of a free plan
    a1, a2, a3 = durs
    t0 = spec.t_start
    if a1 > TIME_TOL and a3 <= TIME_TOL:  # the common shapes, built without the general merge
        segs = [Segment(t0, 0.0, v, dyn.A, a1)]
        if a2 > TIME_TOL:
            segs.append(Segment(t0 + a1, (v + 0.5 * dyn.A * a1) * a1, v + dyn.A * a1, 0.0, a2 + a3))
        else:
            segs[0] = segs[0]._replace(dt=a1 + a2 + a3)
    else:
        segs, t, p = [], t0, 0.0
        for a, dt in zip((dyn.A, 0.0, -dyn.B), durs):
            segs.append(Segment(t, p, v, a, dt))
            t, p, v = t + dt, p + (v + 0.5 * a * dt) * dt, v + a * dt
        segs = merge_short(segs, TIME_TOL)
    return Trajectory(finish(segs, vg))


def _describe(k: int, b: Box) -> str:
    return (
        f"obstacle {k} ({b.kind}{' ' + b.source if b.source else ''}: "
        f"t in ({b.t_lo}, {b.t_hi}), p in ({b.p_lo}, {b.p_hi}))"
    )


def _relevant_boxes(obstacles: Iterable[Box], spec: Spec) -> tuple[FArr, float]:
    """The boxes that matter, rows (t_lo, t_hi, p_lo, p_hi) with t_lo >= t_start,
    and the earliest admissible arrival of a robot that stays (-inf if none)."""
    if isinstance(obstacles, (tuple, list)) and not obstacles:
        return _NO_BOXES, -math.inf
    length, t_start = spec.length, spec.t_start
    stay, present = spec.at_goal == "stay", spec.at_start == "present"
    t_park = -math.inf
    rows: list[tuple[float, float, float, float]] = []
    for k, b in enumerate(obstacles):
        if not isinstance(b, Box):
            raise InvalidInput(f"obstacles[{k}] must be a Box, got {type(b).__name__}")
        if b.empty or b.p_hi <= 0.0 or b.p_lo >= length:
            continue
        covers_start = b.p_lo < -POS_TOL and b.p_hi > POS_TOL
        if present and covers_start and b.t_lo < t_start:
            raise Infeasible(
                f"the robot stands at its start (p = 0) before t_start = {t_start}, inside {_describe(k, b)}"
            )
        if b.t_hi <= t_start:
            continue
        check_box_times(k, b, t_start)
        if covers_start and b.t_lo <= t_start:
            raise Infeasible(f"start lies inside {_describe(k, b)}")
        p_hi = b.p_hi
        if stay and b.p_lo < length - POS_TOL and p_hi > length + POS_TOL:
            # parked at p = length, the robot would be inside it: only "after" passes it
            if b.t_hi == math.inf:
                raise Infeasible(
                    f"the goal (p = {length}) lies inside {_describe(k, b)} forever, "
                    "and a robot that stays at its goal cannot park inside it"
                )
            t_park = max(t_park, b.t_hi)
        else:
            p_hi = min(p_hi, length)
        if p_hi - b.p_lo <= POS_TOL:
            continue
        rows.append((max(b.t_lo, t_start), b.t_hi, b.p_lo, p_hi))
    return np.asarray(rows, dtype=float).reshape(-1, 4), t_park
