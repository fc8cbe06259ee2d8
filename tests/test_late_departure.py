"""A station robot departs as late as its time-optimal arrival allows
(pvtplan.single.late): it waits at its station, not standing on the floor in
someone's way. Checked against the planner's own first motion (the same
arrival), by sampling positions inside every box, and by the domain's
before/after rule (coordinate.domain.enters), which shares no code with it."""

from __future__ import annotations

import numpy as np
import pytest

import pvtplan.single as single
from pvtplan import Box, Limits
from pvtplan.coordinate.domain import enters
from pvtplan.model import Trajectory
from pvtplan.single import plan_motion
from pvtplan.single.late import depart_late

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)


def floor_wait(traj: Trajectory) -> float:
    """Seconds spent standing still on the path (p > 0)."""
    return sum(g.dt for g in traj.segments if g.a == 0.0 and abs(g.v) < 1e-9 and g.p > 0.0)


def inside_somewhere(traj: Trajectory, boxes: list[Box], n: int = 400) -> bool:
    """Brute force: the robot's position strictly inside a box (by 1e-7) at a sampled instant it exists."""
    for b in boxes:
        lo, hi = max(b.t_lo, traj.t_start), min(b.t_hi, traj.arrival_time)
        if not lo < hi:
            continue
        t = np.linspace(lo, hi, n)[1:-1]
        p = traj.position(t)
        if np.any((p > max(b.p_lo, 0.0) + 1e-7) & (p < b.p_hi - 1e-7)):
            return True
    return False


def first_motion(monkeypatch: pytest.MonkeyPatch, *args: object, **kwargs: object) -> Trajectory:
    """The planner's motion before the late departure (depart_late turned off)."""
    with monkeypatch.context() as m:
        m.setattr(single, "depart_late", lambda traj, rows: traj)
        return plan_motion(*args, **kwargs)  # type: ignore[arg-type]


def test_a_wall_ahead_alone_is_waited_for_at_the_station() -> None:
    wall = Box(0.0, 20.0, 5.0, 10.0)  # p in (5, 10) closed until t = 20
    late = plan_motion(30.0, LIM, [wall], at_start="station")
    # the earliest arrival: through p = 5 at full speed as the wall opens (the absent robot's arrival)
    assert late.arrival_time == pytest.approx(plan_motion(30.0, LIM, [wall]).arrival_time, abs=1e-9)
    assert floor_wait(late) == 0.0 and late.t_start > 15.0
    assert not inside_somewhere(late, [wall])
    assert not enters(late, [wall], at_start="absent", at_goal="leave")


def test_a_box_over_the_start_later_moves_the_departure_up_to_it(monkeypatch: pytest.MonkeyPatch) -> None:
    wall = Box(0.0, 20.0, 5.0, 10.0)
    start = Box(10.0, 40.0, -1.0, 1.0)  # the start's first metre is taken from t = 10 to 40
    early = first_motion(monkeypatch, 30.0, LIM, [wall, start], at_start="station")
    late = plan_motion(30.0, LIM, [wall, start], at_start="station")
    # the planner's motion departs at once, drives past p = 1 and stands there until the wall opens
    assert early.t_start == 0.0 and floor_wait(early) > 15.0
    assert late.arrival_time == pytest.approx(early.arrival_time, abs=1e-9)
    # the same drive to p = 1, departing so as to be there when the start box begins (t = 10)
    drive = next(g.t for g in early.segments if g.p > 0.0 and g.v == 0.0 and g.a == 0.0) - early.t_start
    assert late.t_start == pytest.approx(10.0 - drive, abs=1e-4)
    assert late.position(10.0) >= 1.0 - 1e-9
    assert 0.0 < floor_wait(late) < floor_wait(early) - 8.0
    assert not inside_somewhere(late, [wall, start])


@pytest.mark.parametrize("seed", range(40))
def test_random_boxes_same_arrival_clear_of_every_box(monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    rng = np.random.default_rng(seed)
    length = float(rng.uniform(10.0, 40.0))
    boxes = []
    for _ in range(int(rng.integers(1, 9))):
        t_lo = float(rng.uniform(0.0, 25.0))
        p_lo = float(rng.uniform(-2.0, length))
        boxes.append(Box(t_lo, t_lo + float(rng.uniform(0.3, 8.0)), p_lo, p_lo + float(rng.uniform(0.5, 6.0))))
    kwargs = dict(at_start="station", t_start=float(rng.uniform(0.0, 3.0)))
    try:
        early = first_motion(monkeypatch, length, LIM, boxes, **kwargs)
    except single.Infeasible:
        pytest.skip("no motion")
    late = plan_motion(length, LIM, boxes, **kwargs)  # type: ignore[arg-type]
    assert late.arrival_time == pytest.approx(early.arrival_time, abs=1e-9)
    assert late.t_start >= early.t_start
    assert floor_wait(late) <= floor_wait(early) + 1e-9
    assert not inside_somewhere(late, boxes)
    # as the planner reads boxes for a station robot: from p = 0 on
    seen = [Box(b.t_lo, b.t_hi, max(b.p_lo, 0.0), b.p_hi) for b in boxes if b.p_hi > 0.0]
    assert not enters(late, seen, at_start="absent", at_goal="leave")
    for g in late.segments:
        assert LIM.a_min <= g.a <= LIM.a_max and -1e-9 <= g.v <= LIM.v_max + 1e-9
    ends = [(g.t_end, g.p_end) for g in late.segments[:-1]]
    starts = [(g.t, g.p) for g in late.segments[1:]]
    assert np.allclose(ends, starts, atol=1e-9)


def test_nothing_to_move_returns_the_motion_itself() -> None:
    traj = plan_motion(20.0, LIM, at_start="station")
    assert depart_late(traj, np.zeros((0, 4))) is traj
