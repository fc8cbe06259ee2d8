"""Per-robot checks of a trajectory's own data: finite values, durations,
joints, start and goal, speed and acceleration bounds, speed limits, the horizon.

Each check is one function from the robot and its segments to the
violations it finds; :func:`check_robot` runs them in that order. Messages
write the offending value and its bound with the digits it takes to tell
them apart (:func:`.report.apart`).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import Robot, Segment, SpeedLimit, Trajectory
from .report import Violation, interval_text, nums, when, whens

#: Segments as rows (t, p, v, a, dt).
SegmentRows = NDArray[np.float64]


def check_robot(robot: Robot, traj: Trajectory, horizon: float | None, tol: float) -> list[Violation]:
    """Every kinematic violation of ``traj`` as ``robot``'s motion; a trajectory
    with a non-finite value (given, or reached at a segment's end) gets that
    one violation only (nothing else can be read)."""
    segs = traj.segments
    data = np.array([[s.t, s.p, s.v, s.a, s.dt] for s in segs], dtype=float)
    non_finite = _non_finite(robot, segs, data)
    if non_finite is not None:
        return [non_finite]
    return [
        *_negative_durations(robot, segs, tol),
        *_joints(robot, segs, tol),
        *_start(robot, segs[0], tol),
        *_goal(robot, segs[-1], tol),
        *_speed_bounds(robot, data, tol),
        *_speed_limits(robot, segs, tol),
        *_acceleration_bounds(robot, data, tol),
        *_horizon(robot, traj, horizon, tol),
    ]


def _who(robot: Robot) -> str:
    return f"robot {robot.id!r}"


def _non_finite(robot: Robot, segs: Sequence[Segment], data: SegmentRows) -> Violation | None:
    with np.errstate(over="ignore", invalid="ignore"):
        t, p, v, a, dt = data.T
        ends = np.stack([t + dt, p + v * dt + 0.5 * a * dt * dt, v + a * dt], axis=1)
    given = np.all(np.isfinite(data), axis=1)
    reached = np.all(np.isfinite(ends), axis=1)
    if np.all(given) and np.all(reached):
        return None
    if not np.all(given):
        k = int(np.flatnonzero(~given)[0])
        text = f"segment {k} holds a non-finite value {segs[k]}"
    else:
        k = int(np.flatnonzero(~reached)[0])
        text = f"segment {k} {segs[k]} ends at a non-finite time, position or speed (overflow)"
    return Violation("non_finite", (robot.id,), f"{_who(robot)}: {text}")


def _negative_durations(robot: Robot, segs: Sequence[Segment], tol: float) -> list[Violation]:
    neg = [k for k, s in enumerate(segs) if s.dt < -tol]
    if not neg:
        return []
    k = neg[0]
    more = f" (and {len(neg) - 1} more)" if len(neg) > 1 else ""
    return [
        Violation(
            "duration", (robot.id,),
            f"{_who(robot)}: segment {k} has negative duration {nums(segs[k].dt, 0.0)[0]} s{more}",
            value=segs[k].dt, t=segs[k].t, limit=0.0,
        )
    ]


def _joints(robot: Robot, segs: Sequence[Segment], tol: float) -> list[Violation]:
    """Consecutive segments must join in time, position and speed (the first
    mismatch of each joint is reported, for the first broken joint)."""
    breaks: list[tuple[int, str, float, float]] = []
    for k in range(len(segs) - 1):
        s0, s1 = segs[k], segs[k + 1]
        for what, end, nxt, unit in (
            ("time", s0.t_end, s1.t, "s"),
            ("position", s0.p_end, s1.p, "m"),
            ("speed", s0.v_end, s1.v, "m/s"),
        ):
            if abs(end - nxt) > tol:
                e_txt, n_txt = nums(end, nxt)
                breaks.append((k, f"{what} {e_txt} {unit} then {n_txt} {unit}", end, nxt))
                break
    if not breaks:
        return []
    k, text, end, nxt = breaks[0]
    more = f" (and {len(breaks) - 1} more joints)" if len(breaks) > 1 else ""
    return [
        Violation(
            "discontinuity", (robot.id,),
            f"{_who(robot)}: segments {k} and {k + 1} do not join: {text} at t={when(segs[k].t_end)} s{more}",
            value=abs(end - nxt), t=segs[k].t_end, limit=tol,
        )
    ]


def _start(robot: Robot, first: Segment, tol: float) -> list[Violation]:
    who, rid = _who(robot), (robot.id,)
    out: list[Violation] = []
    # a robot at its station departs at t_start or later (docs/model.md, section 2)
    late_ok = robot.at_start == "station"
    if first.t < robot.t_start - tol or (not late_ok and first.t > robot.t_start + tol):
        got, want = whens(first.t, robot.t_start)
        where = "before" if first.t < robot.t_start else "not at"
        out.append(
            Violation(
                "start", rid, f"{who}: starts at t={got} s, {where} its t_start {want} s",
                value=first.t, t=first.t, limit=robot.t_start,
            )
        )
    if abs(first.p) > tol:
        out.append(
            Violation(
                "start", rid, f"{who}: starts at p={nums(first.p, 0.0)[0]} m, not at 0",
                value=first.p, t=first.t, limit=0.0,
            )
        )
    vs_lo, vs_hi = robot.v_start
    if first.v < vs_lo - tol or first.v > vs_hi + tol:
        out.append(
            Violation(
                "start", rid,
                f"{who}: start speed {nums(first.v, vs_lo if first.v < vs_lo else vs_hi)[0]} m/s "
                f"outside v_start {interval_text(robot.v_start, first.v)}",
                value=first.v, t=first.t,
            )
        )
    return out


def _goal(robot: Robot, last: Segment, tol: float) -> list[Violation]:
    """Arrival at the path's end, at a speed in the goal speed (0 for a robot that stays)."""
    who, rid = _who(robot), (robot.id,)
    out: list[Violation] = []
    length = robot.path_length
    if abs(last.p_end - length) > tol:
        got, want = nums(last.p_end, length)
        out.append(
            Violation(
                "goal", rid,
                f"{who}: ends at p={got} m, not at its path length {want} m (arrival t={when(last.t_end)} s)",
                value=last.p_end, t=last.t_end, limit=length,
            )
        )
    lim = robot.limits
    goal = robot.goal_speed
    v_goal = goal if goal is not None else (lim.v_min, lim.v_max)
    v_end = last.v_end
    if v_end < v_goal[0] - tol or v_end > v_goal[1] + tol:
        why = " (it stays at its goal, so it must arrive at rest)" if robot.at_goal == "stay" else ""
        bound = v_goal[0] if v_end < v_goal[0] else v_goal[1]
        out.append(
            Violation(
                "goal", rid,
                f"{who}: arrival speed {nums(v_end, bound)[0]} m/s outside v_goal "
                f"{interval_text(v_goal, v_end)}{why} at t={when(last.t_end)} s",
                value=v_end, t=last.t_end, limit=bound,
            )
        )
    return out


def _speed_bounds(robot: Robot, data: SegmentRows, tol: float) -> list[Violation]:
    who, rid, lim = _who(robot), (robot.id,), robot.limits
    out: list[Violation] = []
    # speed is linear within a segment, so its extremes sit at segment ends
    ts = np.concatenate([data[:, 0], data[:, 0] + data[:, 4]])
    vs = np.concatenate([data[:, 2], data[:, 2] + data[:, 3] * data[:, 4]])
    k_hi, k_lo = int(np.argmax(vs)), int(np.argmin(vs))
    if vs[k_hi] > lim.v_max + tol:
        got, want = nums(float(vs[k_hi]), lim.v_max)
        out.append(
            Violation(
                "speed", rid, f"{who}: speed {got} m/s above v_max {want} at t={when(ts[k_hi])} s",
                value=float(vs[k_hi]), t=float(ts[k_hi]), limit=lim.v_max,
            )
        )
    if vs[k_lo] < lim.v_min - tol:
        got, want = nums(float(vs[k_lo]), lim.v_min)
        out.append(
            Violation(
                "speed", rid, f"{who}: speed {got} m/s below v_min {want} at t={when(ts[k_lo])} s",
                value=float(vs[k_lo]), t=float(ts[k_lo]), limit=lim.v_min,
            )
        )
    return out


def _reach_time(seg: Segment, level: float) -> float:
    """Elapsed time in ``seg`` at which its position reaches ``level`` (which
    lies within the segment's range of positions), clipped to [0, dt]: the
    smaller root of p + v tau + a tau^2 / 2 = level, written without cancellation."""
    d = level - seg.p
    if d <= 0.0:
        return 0.0
    if level >= seg.p_end:
        return seg.dt
    disc = math.sqrt(max(seg.v * seg.v + 2.0 * seg.a * d, 0.0))
    den = seg.v + disc
    tau = 2.0 * d / den if den > 0.0 else seg.dt
    return min(max(tau, 0.0), seg.dt)


def _limit_name(robot: Robot, sl: SpeedLimit) -> str:
    """Where a stretch of ``effective_speed_limits`` comes from, for messages."""
    for k, own in enumerate(robot.speed_limits):
        if own.v_max == sl.v_max and own.p_lo <= sl.p_lo and sl.p_hi <= own.p_hi:
            return f"speed_limits[{k}]"
    if robot.turn_speed is not None and sl.v_max == robot.turn_speed:
        return "the turn speed"
    return "a speed limit"


def _speed_limits(robot: Robot, segs: Sequence[Segment], tol: float) -> list[Violation]:
    """v <= v_max(p) on every stretch of ``robot.effective_speed_limits``: the
    speed is linear in time within a segment and the position monotone, so the
    extremes over the part of a segment inside a stretch sit where it enters
    and leaves the stretch (or at the segment's ends). The worst point per
    stretch is reported."""
    out: list[Violation] = []
    for sl in robot.effective_speed_limits:
        worst: tuple[float, float, float] | None = None  # speed, t, p
        for seg in segs:
            if not seg.dt > 0.0:
                continue
            lo, hi = max(seg.p, sl.p_lo), min(seg.p_end, sl.p_hi)
            if lo > hi:
                continue
            for tau in (_reach_time(seg, lo), _reach_time(seg, hi)):
                v = seg.v + seg.a * tau
                if v > sl.v_max + tol and (worst is None or v > worst[0]):
                    worst = (v, seg.t + tau, seg.p + tau * (seg.v + 0.5 * seg.a * tau))
        if worst is not None:
            v, t, p = worst
            got, want = nums(v, sl.v_max)
            out.append(
                Violation(
                    "speed", (robot.id,),
                    f"{_who(robot)}: speed {got} m/s above {_limit_name(robot, sl)} {want} m/s "
                    f"on {interval_text((sl.p_lo, sl.p_hi))} m, at p={nums(p, sl.p_lo)[0]} m, t={when(t)} s",
                    value=v, t=t, limit=sl.v_max,
                )
            )
    return out


def _acceleration_bounds(robot: Robot, data: SegmentRows, tol: float) -> list[Violation]:
    who, rid, lim = _who(robot), (robot.id,), robot.limits
    moving = data[:, 4] > 0  # a zero-length piece carries no motion
    if not np.any(moving):
        return []
    out: list[Violation] = []
    acc = np.where(moving, data[:, 3], 0.0)
    k_hi, k_lo = int(np.argmax(acc)), int(np.argmin(acc))
    if acc[k_hi] > lim.a_max + tol:
        got, want = nums(float(acc[k_hi]), lim.a_max)
        out.append(
            Violation(
                "accel", rid,
                f"{who}: acceleration {got} m/s^2 above a_max {want} at t={when(data[k_hi, 0])} s (segment {k_hi})",
                value=float(acc[k_hi]), t=float(data[k_hi, 0]), limit=lim.a_max,
            )
        )
    if acc[k_lo] < lim.a_min - tol:
        got, want = nums(float(acc[k_lo]), lim.a_min)
        out.append(
            Violation(
                "accel", rid,
                f"{who}: acceleration {got} m/s^2 below a_min {want} at t={when(data[k_lo, 0])} s (segment {k_lo})",
                value=float(acc[k_lo]), t=float(data[k_lo, 0]), limit=lim.a_min,
            )
        )
    return out


def _horizon(robot: Robot, traj: Trajectory, horizon: float | None, tol: float) -> list[Violation]:
    if horizon is None or not traj.arrival_time > horizon + tol:
        return []
    got, want = whens(traj.arrival_time, horizon)
    return [
        Violation(
            "horizon", (robot.id,),
            f"{_who(robot)}: arrives at t={got} s, after the horizon {want} s",
            value=traj.arrival_time, t=traj.arrival_time, limit=horizon,
        )
    ]
