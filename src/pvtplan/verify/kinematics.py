"""Per-robot checks of a trajectory's own data: finite values, durations,
joints, start and goal, speed and acceleration bounds, the horizon.

Each check is one function from the robot and its segments to the
violations it finds; :func:`check_robot` runs them in that order.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import Robot, Segment, Trajectory
from .report import Violation, interval_text, num

#: Segments as rows (t, p, v, a, dt).
SegmentRows = NDArray[np.float64]


def check_robot(robot: Robot, traj: Trajectory, horizon: float | None, tol: float) -> list[Violation]:
    """Every kinematic violation of ``traj`` as ``robot``'s motion; a trajectory
    with a non-finite value gets that one violation only (nothing else can be read)."""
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
        *_acceleration_bounds(robot, data, tol),
        *_horizon(robot, traj, horizon, tol),
    ]


def _who(robot: Robot) -> str:
    return f"robot {robot.id!r}"


def _non_finite(robot: Robot, segs: Sequence[Segment], data: SegmentRows) -> Violation | None:
    finite = np.all(np.isfinite(data), axis=1)
    if np.all(finite):
        return None
    k = int(np.flatnonzero(~finite)[0])
    return Violation("non_finite", (robot.id,), f"{_who(robot)}: segment {k} holds a non-finite value {segs[k]}")


def _negative_durations(robot: Robot, segs: Sequence[Segment], tol: float) -> list[Violation]:
    neg = [k for k, s in enumerate(segs) if s.dt < -tol]
    if not neg:
        return []
    k = neg[0]
    more = f" (and {len(neg) - 1} more)" if len(neg) > 1 else ""
    return [
        Violation(
            "duration", (robot.id,), f"{_who(robot)}: segment {k} has negative duration {num(segs[k].dt)} s{more}",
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
                breaks.append((k, f"{what} {num(end)} {unit} then {num(nxt)} {unit}", end, nxt))
                break
    if not breaks:
        return []
    k, text, end, nxt = breaks[0]
    more = f" (and {len(breaks) - 1} more joints)" if len(breaks) > 1 else ""
    return [
        Violation(
            "discontinuity", (robot.id,),
            f"{_who(robot)}: segments {k} and {k + 1} do not join: {text} at t={segs[k].t_end:.2f} s{more}",
            value=abs(end - nxt), t=segs[k].t_end, limit=tol,
        )
    ]


def _start(robot: Robot, first: Segment, tol: float) -> list[Violation]:
    who, rid = _who(robot), (robot.id,)
    out: list[Violation] = []
    if abs(first.t - robot.t_start) > tol:
        out.append(
            Violation(
                "start", rid, f"{who}: starts at t={first.t:.2f} s, not at its t_start {robot.t_start:.2f} s",
                value=first.t, t=first.t, limit=robot.t_start,
            )
        )
    if abs(first.p) > tol:
        out.append(
            Violation("start", rid, f"{who}: starts at p={num(first.p)} m, not at 0", value=first.p, t=first.t, limit=0.0)
        )
    vs_lo, vs_hi = robot.v_start
    if first.v < vs_lo - tol or first.v > vs_hi + tol:
        out.append(
            Violation(
                "start", rid,
                f"{who}: start speed {num(first.v)} m/s outside v_start {interval_text(robot.v_start)}",
                value=first.v, t=first.t,
            )
        )
    return out


def _goal(robot: Robot, last: Segment, tol: float) -> list[Violation]:
    who, rid = _who(robot), (robot.id,)
    out: list[Violation] = []
    length = robot.path_length
    if abs(last.p_end - length) > tol:
        out.append(
            Violation(
                "goal", rid,
                f"{who}: ends at p={num(last.p_end)} m, not at its path length {num(length)} m "
                f"(arrival t={last.t_end:.2f} s)",
                value=last.p_end, t=last.t_end, limit=length,
            )
        )
    lim = robot.limits
    v_goal = robot.v_goal if robot.v_goal is not None else (lim.v_min, lim.v_max)
    if last.v_end < v_goal[0] - tol or last.v_end > v_goal[1] + tol:
        out.append(
            Violation(
                "goal", rid,
                f"{who}: arrival speed {num(last.v_end)} m/s outside v_goal {interval_text(v_goal)} "
                f"at t={last.t_end:.2f} s",
                value=last.v_end, t=last.t_end,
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
        out.append(
            Violation(
                "speed", rid,
                f"{who}: speed {num(vs[k_hi])} m/s above v_max {num(lim.v_max)} at t={ts[k_hi]:.2f} s",
                value=float(vs[k_hi]), t=float(ts[k_hi]), limit=lim.v_max,
            )
        )
    if vs[k_lo] < lim.v_min - tol:
        out.append(
            Violation(
                "speed", rid,
                f"{who}: speed {num(vs[k_lo])} m/s below v_min {num(lim.v_min)} at t={ts[k_lo]:.2f} s",
                value=float(vs[k_lo]), t=float(ts[k_lo]), limit=lim.v_min,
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
        out.append(
            Violation(
                "accel", rid,
                f"{who}: acceleration {num(acc[k_hi])} m/s^2 above a_max {num(lim.a_max)} "
                f"at t={data[k_hi, 0]:.2f} s (segment {k_hi})",
                value=float(acc[k_hi]), t=float(data[k_hi, 0]), limit=lim.a_max,
            )
        )
    if acc[k_lo] < lim.a_min - tol:
        out.append(
            Violation(
                "accel", rid,
                f"{who}: acceleration {num(acc[k_lo])} m/s^2 below a_min {num(lim.a_min)} "
                f"at t={data[k_lo, 0]:.2f} s (segment {k_lo})",
                value=float(acc[k_lo]), t=float(data[k_lo, 0]), limit=lim.a_min,
            )
        )
    return out


def _horizon(robot: Robot, traj: Trajectory, horizon: float | None, tol: float) -> list[Violation]:
    if horizon is None or not traj.arrival_time > horizon + tol:
        return []
    return [
        Violation(
            "horizon", (robot.id,),
            f"{_who(robot)}: arrives at t={traj.arrival_time:.2f} s, after the horizon {num(horizon)} s",
            value=traj.arrival_time, t=traj.arrival_time, limit=horizon,
        )
    ]
