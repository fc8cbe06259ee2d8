"""Tests of pvtplan.single.plan_motion: hand-computed answers, errors, ruckig
cross-check in free space, and a seeded random sweep of feasibility invariants.

Default limits here are the grid experiments': v in [0, 3] m/s, a in [-3, 2] m/s^2.
Free motion from rest: 1.5 s and 2.25 m to reach 3 m/s; braking from 3 m/s
takes 1 s and 1.5 m.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pvtplan.errors import Infeasible, InvalidInput
from pvtplan.model import Box, Limits, Trajectory
from pvtplan.single import min_time_free, plan_motion
from reference.milp import free_space_min_arrival, milp_min_arrival

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)


def check_feasible(
    traj: Trajectory,
    length: float,
    lim: Limits,
    boxes: tuple[Box, ...] = (),
    v_start: float | tuple[float, float] = 0.0,
    v_goal: tuple[float, float] | None = None,
    t_start: float = 0.0,
    tol: float = 1e-7,
) -> None:
    segs = traj.segments
    s_lo, s_hi = (v_start, v_start) if isinstance(v_start, (int, float)) else v_start
    g_lo, g_hi = (lim.v_min, lim.v_max) if v_goal is None else v_goal
    assert segs[0].t == pytest.approx(t_start, abs=1e-12)
    assert segs[0].p == 0.0
    assert s_lo - 1e-9 <= segs[0].v <= s_hi + 1e-9
    for a, b in zip(segs, segs[1:]):
        assert b.t == pytest.approx(a.t_end, abs=1e-9)
        assert b.p == pytest.approx(a.p_end, abs=1e-9)
        assert b.v == pytest.approx(a.v_end, abs=1e-9)
    for s in segs:
        assert s.dt > 0
        assert lim.a_min - 1e-9 <= s.a <= lim.a_max + 1e-9
        for v in (s.v, s.v_end):
            assert lim.v_min - 1e-9 <= v <= lim.v_max + 1e-9
    assert traj.path_length == pytest.approx(length, abs=1e-9)
    assert max(g_lo, lim.v_min) - 1e-9 <= traj.v_arrival <= min(g_hi, lim.v_max) + 1e-9
    # at() agrees with the segments' own ends
    ends = np.array([s.t_end for s in segs])
    p, v, _ = traj.at(ends)
    np.testing.assert_allclose(p, [s.p_end for s in segs], atol=1e-9)
    np.testing.assert_allclose(v, [s.v_end for s in segs], atol=1e-9)
    # boxes, by the before/after rule and by dense sampling
    t_arr = traj.arrival_time
    ts = np.concatenate([np.linspace(s.t, s.t_end, 30) for s in segs])
    ps = traj.position(ts)
    for b in boxes:
        if b.empty or b.t_hi <= t_start or b.t_lo >= t_arr or b.p_hi <= 0 or b.p_lo >= length:
            continue
        t_in = max(b.t_lo, t_start)
        before = traj.position(t_in) >= min(b.p_hi, length) - tol
        after = b.t_hi <= t_arr + tol and traj.position(b.t_hi) <= b.p_lo + tol
        assert before or after, f"box {b} is hit"
        inside = (ts > b.t_lo + tol) & (ts < b.t_hi - tol) & (ps > b.p_lo + tol) & (ps < min(b.p_hi, length) - tol)
        assert not inside.any(), f"box {b} is entered"


# --------------------------------------------------------------------------
# hand-computed answers


def test_free_from_rest_any_goal_speed() -> None:
    traj = plan_motion(70.0, LIM)
    assert traj.arrival_time == pytest.approx(1.5 + 67.75 / 3.0, abs=1e-12)  # 24.0833...
    assert traj.v_arrival == pytest.approx(3.0)
    check_feasible(traj, 70.0, LIM)


def test_free_stop_at_goal() -> None:
    # 1.5 s up (2.25 m), 66.25 m at 3 m/s, 1 s down (1.5 m)
    traj = plan_motion(70.0, LIM, v_goal=0.0)
    assert traj.arrival_time == pytest.approx(1.5 + 66.25 / 3.0 + 1.0, abs=1e-12)
    assert traj.v_arrival == pytest.approx(0.0, abs=1e-12)
    check_feasible(traj, 70.0, LIM, v_goal=(0.0, 0.0))
    assert min_time_free(70.0, LIM, 0.0, 0.0) == pytest.approx(traj.duration, abs=1e-12)


def test_box_over_path_forces_wait_at_start() -> None:
    # p(10) <= 0: wait at p = 0 until t = 10, then the free motion.
    box = Box(0.0, 10.0, 0.0, 30.0)
    traj = plan_motion(70.0, LIM, [box])
    assert traj.arrival_time == pytest.approx(10.0 + 1.5 + 67.75 / 3.0, abs=1e-9)
    check_feasible(traj, 70.0, LIM, (box,))


def test_stop_and_wait_between_boxes() -> None:
    # before (2,3)x(-1,3) needs p(2) >= 3; after (3,10)x(6,40) needs p(10) <= 6.
    # Passing (10, 6) at 3 m/s is possible (reach p = 3 at t = 2 slowly enough
    # to stop by p = 3.75, wait, then 1.5 s + 0.75 m/3 of acceleration and cruise),
    # and nothing is faster after p(10) <= 6: arrival 10 + 14 / 3.
    boxes = (Box(2.0, 3.0, -1.0, 3.0), Box(3.0, 10.0, 6.0, 40.0))
    traj = plan_motion(20.0, LIM, boxes)
    assert traj.arrival_time == pytest.approx(10.0 + 14.0 / 3.0, abs=1e-9)
    check_feasible(traj, 20.0, LIM, boxes)
    assert traj.position(2.0) >= 3.0 - 1e-9
    assert traj.position(10.0) <= 6.0 + 1e-9


def test_pass_before_touching_upper_left_corner() -> None:
    # the free motion has p(5) = 2.25 + 3.5 * 3 = 12.75 exactly: before, touching.
    box = Box(5.0, 8.0, -5.0, 12.75)
    traj = plan_motion(70.0, LIM, [box])
    assert traj.arrival_time == pytest.approx(1.5 + 67.75 / 3.0, abs=1e-9)
    assert traj.position(5.0) == pytest.approx(12.75, abs=1e-9)
    check_feasible(traj, 70.0, LIM, (box,))


def test_box_too_high_to_pass_before_is_passed_after() -> None:
    # p(5) <= 12.75 < 13 rules out before; after: p(8) <= 13 at 3 m/s, then 57 m.
    box = Box(5.0, 8.0, 13.0, 20.0)
    traj = plan_motion(70.0, LIM, [box])
    assert traj.arrival_time == pytest.approx(8.0 + 57.0 / 3.0, abs=1e-9)
    check_feasible(traj, 70.0, LIM, (box,))


def test_v_min_positive_slow_then_fast() -> None:
    # v >= 1: after (0,4)x(5,70) needs p(4) <= 5: crawl 3 s (3 m), accelerate 1 s
    # (2 m) to 3 m/s, then 65 m at 3 m/s.
    lim = Limits(v_min=1.0, v_max=3.0, a_min=-3.0, a_max=2.0)
    box = Box(0.0, 4.0, 5.0, 70.0)
    traj = plan_motion(70.0, lim, [box], v_start=1.0)
    assert traj.arrival_time == pytest.approx(4.0 + 65.0 / 3.0, abs=1e-9)
    check_feasible(traj, 70.0, lim, (box,), v_start=1.0)


def test_v_min_positive_cannot_wait() -> None:
    lim = Limits(v_min=1.0, v_max=3.0, a_min=-3.0, a_max=2.0)
    with pytest.raises(Infeasible):
        plan_motion(70.0, lim, [Box(0.0, 10.0, 8.0, 70.0)], v_start=1.0)  # p(10) >= 10 > 8


def test_start_speed_interval() -> None:
    traj = plan_motion(70.0, LIM, v_start=(0.0, 3.0))
    assert traj.arrival_time == pytest.approx(70.0 / 3.0, abs=1e-12)
    assert traj.v_start == pytest.approx(3.0)
    # with a stop at the goal: cruise 68.5 m, brake 1 s
    traj = plan_motion(70.0, LIM, v_start=(1.0, 3.0), v_goal=(0.0, 0.0))
    assert traj.arrival_time == pytest.approx(68.5 / 3.0 + 1.0, abs=1e-12)
    # too close to stop from the top of the interval: start at sqrt(2 * 3 * 1)
    traj = plan_motion(1.0, LIM, v_start=(0.0, 3.0), v_goal=(0.0, 0.0))
    assert traj.v_start == pytest.approx(math.sqrt(6.0))
    assert traj.arrival_time == pytest.approx(math.sqrt(6.0) / 3.0, abs=1e-12)


def test_goal_speed_interval_and_t_start() -> None:
    # from rest at t = 5, end in [1, 2] m/s: brake 3 -> 2 m/s (1/3 s, 5/6 m)
    traj = plan_motion(70.0, LIM, v_goal=(1.0, 2.0), t_start=5.0)
    expected = 5.0 + 1.5 + (70.0 - 2.25 - 5.0 / 6.0) / 3.0 + 1.0 / 3.0
    assert traj.arrival_time == pytest.approx(expected, abs=1e-12)
    assert traj.v_arrival == pytest.approx(2.0)
    check_feasible(traj, 70.0, LIM, v_goal=(1.0, 2.0), t_start=5.0)


# --------------------------------------------------------------------------
# infeasible and invalid


def test_box_over_start_is_infeasible() -> None:
    with pytest.raises(Infeasible, match="start lies inside"):
        plan_motion(70.0, LIM, [Box(-1.0, 5.0, -1.0, 1.0)])


def test_horizon_too_short() -> None:
    with pytest.raises(Infeasible, match="horizon"):
        plan_motion(70.0, LIM, horizon=24.0)
    assert plan_motion(70.0, LIM, horizon=24.09).arrival_time == pytest.approx(24.0833333333)
    # met without the box, not with it (the wait makes it 34.08 s)
    with pytest.raises(Infeasible, match="horizon"):
        plan_motion(70.0, LIM, [Box(0.0, 10.0, 0.0, 30.0)], horizon=30.0)


def test_goal_speed_unreachable() -> None:
    with pytest.raises(Infeasible, match="goal speed unreachable"):
        plan_motion(1.0, LIM, v_goal=3.0)  # from rest over 1 m the top speed is 2
    with pytest.raises(Infeasible, match="goal speed unreachable"):
        plan_motion(1.0, LIM, v_start=3.0, v_goal=0.0)  # stopping from 3 m/s needs 1.5 m


def test_no_channel_is_infeasible() -> None:
    # after (0,4)x(3,20) needs p(4) <= 3, before (5,20)x(-1,6.5) needs p(5) >= 6.5 > 3 + 3
    boxes = [Box(0.0, 4.0, 3.0, 20.0), Box(5.0, 20.0, -1.0, 6.5)]
    with pytest.raises(Infeasible, match="no collision-free motion"):
        plan_motion(10.0, LIM, boxes)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"length": 0.0}, "length"),
        ({"length": float("nan")}, "length"),
        ({"v_start": 4.0}, "v_start"),
        ({"v_start": (2.0, 1.0)}, "v_start"),
        ({"v_goal": 5.0}, "v_goal"),
        ({"t_start": float("inf")}, "t_start"),
        ({"horizon": float("nan")}, "horizon"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs: dict[str, float], name: str) -> None:
    args = {"length": 70.0, "limits": LIM, **kwargs}
    with pytest.raises(InvalidInput, match=name):
        plan_motion(**args)  # type: ignore[arg-type]


# --------------------------------------------------------------------------
# free space against ruckig


@pytest.mark.parametrize("seed", range(40))
def test_free_space_matches_ruckig(seed: int) -> None:
    ruckig = pytest.importorskip("ruckig")
    rng = np.random.default_rng(seed)
    v_max = float(rng.uniform(1.0, 4.0))
    lim = Limits(0.0, v_max, -float(rng.uniform(0.5, 4.0)), float(rng.uniform(0.5, 4.0)))
    length = float(rng.uniform(0.5, 80.0))
    v0 = float(rng.uniform(0.0, v_max))
    vg = None if rng.random() < 0.4 else float(rng.uniform(0.0, v_max))
    goal = None if vg is None else (vg, vg)
    expected = free_space_min_arrival(length, lim, v0, goal)  # independent closed form
    try:
        traj = plan_motion(length, lim, v_start=v0, v_goal=vg)
    except Infeasible as e:
        # v_min = 0 here: over `length` the end speed can be anything between
        # full braking and full acceleration from v0 (capped at v_max); the
        # planner may call the goal unreachable only outside that, with a margin
        assert vg is not None and expected is None, e.reason
        lowest = math.sqrt(max(v0 * v0 + 2.0 * lim.a_min * length, 0.0))
        highest = min(math.sqrt(v0 * v0 + 2.0 * lim.a_max * length), lim.v_max)
        assert not (lowest + 1e-6 <= vg <= highest - 1e-6), (v0, vg, lowest, highest)
        assert e.reason.startswith("goal speed unreachable") and f"{length} m" in e.reason
        return
    assert expected is not None and traj.arrival_time == pytest.approx(expected, abs=1e-9)
    check_feasible(traj, length, lim, v_start=v0, v_goal=goal)
    otg = ruckig.Ruckig(1, 0.001)
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [0.0]
    v_arr = min(max(traj.v_arrival, lim.v_min), lim.v_max)  # ruckig rejects v_max + 1 ulp
    inp.target_position, inp.target_velocity, inp.target_acceleration = [length], [v_arr], [0.0]
    inp.max_velocity, inp.min_velocity = [lim.v_max], [lim.v_min]
    inp.max_acceleration, inp.min_acceleration = [lim.a_max], [lim.a_min]
    inp.max_jerk = [1e6]
    out = ruckig.Trajectory(1)
    otg.calculate(inp, out)
    # each of the <= 3 acceleration switches costs ruckig about |da| / jerk
    assert traj.duration == pytest.approx(out.duration, abs=3 * 8.0 / 1e6 + 1e-9)


def test_goal_speed_reachability_matches_closed_form() -> None:
    # Over a distance L with speeds kept in [v_min, v_max], the end speeds
    # reachable from start speeds [s_lo, s_hi] are [low, high]: full braking
    # from s_lo (floored at v_min) to full acceleration from s_hi (capped at
    # v_max). plan_motion must call the goal unreachable exactly when
    # [g_lo, g_hi] misses that, and otherwise match the closed-form arrival.
    rng = np.random.default_rng(2024)
    refused = 0
    for _ in range(3000):
        v_max = float(rng.uniform(1.0, 4.0))
        v_min = float(rng.uniform(0.0, 0.5 * v_max)) if rng.random() < 0.3 else 0.0
        lim = Limits(v_min, v_max, -float(rng.uniform(0.5, 4.0)), float(rng.uniform(0.5, 4.0)))
        length = float(10.0 ** rng.uniform(-1.3, 1.3))  # 5 cm to 20 m: short ones refuse often
        s_lo, s_hi = sorted(rng.uniform(v_min, v_max, 2)) if rng.random() < 0.3 else [float(rng.uniform(v_min, v_max))] * 2
        g_lo, g_hi = sorted(rng.uniform(v_min, v_max, 2)) if rng.random() < 0.5 else [float(rng.uniform(v_min, v_max))] * 2
        low = math.sqrt(max(s_lo * s_lo + 2.0 * lim.a_min * length, v_min * v_min))
        high = min(math.sqrt(s_hi * s_hi + 2.0 * lim.a_max * length), v_max)
        gap = max(g_lo - high, low - g_hi)  # > 0: unreachable
        if abs(gap) < 1e-6:
            continue  # within round-off of the boundary: either answer is right
        try:
            traj = plan_motion(length, lim, v_start=(s_lo, s_hi), v_goal=(g_lo, g_hi))
        except Infeasible as e:
            assert gap > 0, (length, lim, (s_lo, s_hi), (g_lo, g_hi), e.reason)
            assert e.reason.startswith("goal speed unreachable")
            refused += 1
            continue
        assert gap < 0, (length, lim, (s_lo, s_hi), (g_lo, g_hi))
        expected = free_space_min_arrival(length, lim, (s_lo, s_hi), (g_lo, g_hi))
        assert expected is not None and traj.arrival_time == pytest.approx(expected, abs=1e-9)
    assert 300 < refused < 2700  # both answers were exercised


# --------------------------------------------------------------------------
# seeded random sweep of invariants


@st.composite
def instances(draw: st.DrawFn) -> dict[str, object]:
    def f(lo: float, hi: float) -> float:
        return round(draw(st.floats(lo, hi, allow_nan=False)), 2)

    v_max = f(1.0, 3.5)
    v_min = round(f(0.05, 0.4) * v_max, 2) if draw(st.integers(0, 5)) == 0 else 0.0
    lim = Limits(v_min, v_max, -f(0.8, 3.0), f(0.8, 2.5))
    length = f(5.0, 40.0)
    boxes = []
    for _ in range(draw(st.integers(0, 6))):
        t_lo = f(-2.0, 20.0)
        p_lo = f(-1.0, length)
        boxes.append(Box(t_lo, t_lo + f(0.0, 6.0), p_lo, p_lo + f(0.0, 8.0)))
    kind = draw(st.integers(0, 2))
    v_start: float | tuple[float, float] = (
        v_min if kind == 0 else f(v_min, v_max) if kind == 1 else tuple(sorted((f(v_min, v_max), f(v_min, v_max))))  # type: ignore[assignment]
    )
    kind = draw(st.integers(0, 2))
    v_goal = None if kind == 0 else (v_min, v_min) if kind == 1 else tuple(sorted((f(v_min, v_max), f(v_min, v_max))))
    return {"length": length, "lim": lim, "boxes": tuple(boxes), "v_start": v_start, "v_goal": v_goal,
            "t_start": f(0.0, 3.0) if draw(st.booleans()) else 0.0}


def check_infeasible_claim(reason: str, inst: dict[str, object]) -> None:
    """An Infeasible from plan_motion must say why, and the why must hold when
    checked without the planner: by the closed form, by the start box itself,
    or by the MILP reference (any motion it finds is feasible, so it must find none)."""
    length, lim, boxes = inst["length"], inst["lim"], inst["boxes"]
    kwargs = {"v_start": inst["v_start"], "v_goal": inst["v_goal"], "t_start": inst["t_start"]}
    if reason.startswith("goal speed unreachable"):
        assert free_space_min_arrival(length, lim, **kwargs) is None, reason  # type: ignore[arg-type]
        return
    inside = re.fullmatch(r"start lies inside obstacle (\d+) .*", reason)
    if inside:
        b = boxes[int(inside.group(1))]  # type: ignore[index]
        t0 = kwargs["t_start"]
        assert b.t_lo <= t0 < b.t_hi and b.p_lo < 0.0 < b.p_hi, (reason, b, t0)  # type: ignore[operator]
        return
    assert reason == "no collision-free motion reaches the goal", reason
    ref = milp_min_arrival(length, lim, boxes, dt=0.05, **kwargs)  # type: ignore[arg-type]
    assert not ref.found, f"{reason}, but the MILP reference arrives at {ref.arrival_time}: {inst}"


def check_horizon_reason(reason: str, horizon: float, free_arrival: float | None) -> None:
    """A horizon just short of the optimum is refused with a reason naming the
    horizon and the obstacle-free earliest arrival (from the closed form)."""
    assert free_arrival is not None
    short = re.fullmatch(r"horizon too short: even without obstacles the earliest arrival is (\S+) s > horizon (\S+) s", reason)
    blocked = re.fullmatch(
        r"no collision-free motion reaches the goal by the horizon (\S+) s "
        r"\(without obstacles the earliest arrival is (\S+) s\)", reason
    )
    assert short or blocked, reason
    if short:
        said_free, said_horizon = float(short.group(1)), float(short.group(2))
        assert free_arrival > horizon
    else:
        assert blocked is not None
        said_horizon, said_free = float(blocked.group(1)), float(blocked.group(2))
        assert free_arrival <= horizon + 1e-9  # else the first reason applies
    assert said_horizon == pytest.approx(horizon, rel=1e-5)
    assert said_free == pytest.approx(free_arrival, rel=1e-5)


@settings(max_examples=300, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_random_sweep_invariants(inst: dict[str, object]) -> None:
    length, lim, boxes = inst["length"], inst["lim"], inst["boxes"]
    v_start, v_goal, t_start = inst["v_start"], inst["v_goal"], inst["t_start"]
    try:
        traj = plan_motion(length, lim, boxes, v_start=v_start, v_goal=v_goal, t_start=t_start)  # type: ignore[arg-type]
    except Infeasible as e:
        check_infeasible_claim(e.reason, inst)
        return
    check_feasible(traj, length, lim, boxes, v_start, v_goal, t_start)  # type: ignore[arg-type]
    # never earlier than the obstacle-free optimum
    free = min_time_free(length, lim, v_start, v_goal)  # type: ignore[arg-type]
    assert traj.duration >= free - 1e-9
    # and a horizon at the optimum is met, one just short of it is not
    again = plan_motion(length, lim, boxes, v_start=v_start, v_goal=v_goal, t_start=t_start,  # type: ignore[arg-type]
                        horizon=traj.arrival_time)
    assert again.arrival_time == pytest.approx(traj.arrival_time, abs=1e-9)
    horizon = traj.arrival_time - 1e-4
    with pytest.raises(Infeasible) as info:
        plan_motion(length, lim, boxes, v_start=v_start, v_goal=v_goal, t_start=t_start,  # type: ignore[arg-type]
                    horizon=horizon)
    check_horizon_reason(info.value.reason, horizon, free_space_min_arrival(length, lim, v_start, v_goal, t_start))  # type: ignore[arg-type]
