"""plan_motion on a real floor (docs/model.md section 2): robots that stay at
their goal or stand at their start, exact arrival speeds, and the supported
numeric range (docs/formats.md).

Hand-computed cases use the grid limits: v in [0, 3] m/s, a in [-3, 2] m/s^2
(free motion from rest: 1.5 s and 2.25 m to 3 m/s; braking from 3 m/s: 1 s, 1.5 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pvtplan.errors import Infeasible, InvalidInput
from pvtplan.model import Box, Limits, Trajectory
from pvtplan.single import RANGE, plan_motion
from reference.feasibility import violations
from reference.milp import milp_min_arrival

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)


def test_readme_example_is_unchanged() -> None:
    traj = plan_motion(70.0, LIM, [Box(5, 12, 20, 23)])
    assert traj.arrival_time == pytest.approx(28.0 + 2.0 / 3.0, abs=1e-9)


# --------------------------------------------------------------------------
# at_goal


def test_stay_arrives_at_rest_exactly() -> None:
    traj = plan_motion(70.0, LIM, at_goal="stay")
    assert traj.v_arrival == 0.0
    assert traj.arrival_time == pytest.approx(1.5 + 66.25 / 3.0 + 1.0, abs=1e-12)
    traj = plan_motion(70.0, LIM, [Box(5, 12, 20, 23)], at_goal="stay", v_goal=(0.0, 1.0))
    assert traj.v_arrival == 0.0


def test_stay_waits_for_a_parking_box() -> None:
    # (0,30) x (L - 0.01, L + 0.01): be at p <= 69.99 at t = 30, at most at
    # sqrt(2 * 3 * 0.01) m/s to stop in the last centimetre.
    park = Box(0.0, 30.0, 69.99, 70.01, kind="parking")
    traj = plan_motion(70.0, LIM, [park], at_goal="stay")
    assert traj.arrival_time == pytest.approx(30.0 + math.sqrt(0.06) / 3.0, abs=1e-9)
    assert traj.v_arrival == 0.0
    assert traj.position(30.0) <= 69.99 + 1e-9
    # a robot that leaves only needs p(30) <= 69.99 and crosses the rest at 3 m/s
    leave = plan_motion(70.0, LIM, [park])
    assert leave.arrival_time == pytest.approx(30.0 + 0.01 / 3.0, abs=1e-9)


def test_stay_cannot_park_in_a_box_that_starts_later() -> None:
    # the free stop arrives at 24.58 s; parked at p = 70 the robot would be inside
    # (40,50)x(69,71): it must be at p <= 69 at t = 50, then stop within 1 m.
    box = Box(40.0, 50.0, 69.0, 71.0)
    assert plan_motion(70.0, LIM, [box], v_goal=0.0).arrival_time == pytest.approx(24.0 + 7.0 / 12.0, abs=1e-9)
    traj = plan_motion(70.0, LIM, [box], at_goal="stay")
    assert traj.arrival_time == pytest.approx(50.0 + math.sqrt(6.0) / 3.0, abs=1e-9)
    assert not violations(traj, 70.0, LIM, [box], at_goal="stay")


def test_stay_refusals() -> None:
    with pytest.raises(Infeasible, match="forever"):
        plan_motion(70.0, LIM, [Box(40.0, math.inf, 69.0, 71.0)], at_goal="stay")
    with pytest.raises(Infeasible, match="horizon"):
        plan_motion(70.0, LIM, [Box(0.0, 30.0, 69.0, 71.0)], at_goal="stay", horizon=29.0)
    with pytest.raises(InvalidInput, match="v_goal"):
        plan_motion(70.0, LIM, at_goal="stay", v_goal=(1.0, 2.0))
    with pytest.raises(InvalidInput, match="v_min"):
        plan_motion(70.0, Limits(0.5, 3.0, -3.0, 2.0), v_start=0.5, at_goal="stay")
    with pytest.raises(InvalidInput, match="at_goal"):
        plan_motion(70.0, LIM, at_goal="park")  # type: ignore[arg-type]


def test_box_touching_the_goal_from_above_does_not_block_parking() -> None:
    # p in (70, 75): the parked robot at p = 70 only touches it
    traj = plan_motion(70.0, LIM, [Box(0.0, 100.0, 70.0, 75.0)], at_goal="stay")
    assert traj.arrival_time == pytest.approx(1.5 + 66.25 / 3.0 + 1.0, abs=1e-9)


# --------------------------------------------------------------------------
# at_start


def test_present_robot_stands_in_a_box_before_its_start() -> None:
    box = Box(2.0, 5.0, -1.0, 1.0, source="h2")
    free = plan_motion(70.0, LIM, [box], t_start=10.0)
    assert free.arrival_time == pytest.approx(10.0 + 1.5 + 67.75 / 3.0, abs=1e-9)
    with pytest.raises(Infeasible, match=r"before t_start = 10.0, inside obstacle 0 \(obstacle h2"):
        plan_motion(70.0, LIM, [box], t_start=10.0, at_start="present")
    # a box that only touches p = 0 from above is no obstacle to standing there
    plan_motion(70.0, LIM, [Box(2.0, 5.0, 0.0, 1.0)], t_start=10.0, at_start="present")
    with pytest.raises(InvalidInput, match="at_start"):
        plan_motion(70.0, LIM, at_start="here")  # type: ignore[arg-type]


def test_present_and_absent_agree_on_a_box_over_the_start() -> None:
    # a box that begins at t_start: the robot is inside right after its start either way
    for at_start in ("present", "absent"):
        with pytest.raises(Infeasible, match="start lies inside"):
            plan_motion(70.0, LIM, [Box(10.0, 12.0, -1.0, 1.0)], t_start=10.0, at_start=at_start)  # type: ignore[arg-type]
    # one that began earlier already held the robot that stood there
    with pytest.raises(Infeasible, match="stands at its start"):
        plan_motion(70.0, LIM, [Box(5.0, 12.0, -1.0, 1.0)], t_start=10.0, at_start="present")


# --------------------------------------------------------------------------
# supported range (issue 12 item 4: these used to be "solved" wrongly)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"limits": Limits(0.0, 3.0, -3.0, 1e13)}, "a_max"),
        ({"limits": Limits(0.0, 1e-12, -3.0, 2.0)}, "v_max"),
        ({"limits": Limits(0.0, 3.0, -1e13, 2.0), "v_goal": 0.0}, "-a_min"),
        ({"limits": Limits(0.0, 3.0, -3.0, 1e3)}, "a_max"),
        ({"limits": Limits(2.9999, 3.0, -3.0, 2.0), "v_start": 3.0}, "v_max - v_min"),
        ({"length": 1e-9}, "length"),
        ({"length": 1e6}, "length"),
        ({"limits": Limits(0.0, 1e-3, -3.0, 2.0), "length": 2e3}, "length / v_max"),
        ({"t_start": 2e6}, "t_start"),
        ({"obstacles": [Box(0.0, 5e6, 10.0, 12.0)]}, r"obstacles\[0\].t_hi"),
        ({"speed_limits": [(5.0, 10.0, 1e-4)]}, r"speed_limits\[0\].v_max"),
    ],
)
def test_outside_the_supported_range_is_refused_by_name(kwargs: dict[str, object], name: str) -> None:
    args: dict[str, object] = {"length": 70.0, "limits": LIM, **kwargs}
    with pytest.raises(InvalidInput, match=f"{name} must lie in .*docs/formats.md"):
        plan_motion(**args)  # type: ignore[arg-type]


def test_range_edges_are_accepted() -> None:
    lo_s, hi_s = RANGE.speed
    lo_a, hi_a = RANGE.accel
    for lim in (Limits(0.0, hi_s, -hi_a, hi_a), Limits(0.0, lo_s, -lo_a, lo_a), Limits(0.0, hi_s, -lo_a, hi_a)):
        traj = plan_motion(min(RANGE.length[1], lim.v_max * RANGE.time), lim, v_goal=0.0, t_start=-RANGE.time)
        assert traj.v_arrival == 0.0
        assert traj.path_length == pytest.approx(min(RANGE.length[1], lim.v_max * RANGE.time), rel=1e-12)
    # an endless box is not a time out of range
    plan_motion(70.0, LIM, [Box(10.0, math.inf, 5.0, 8.0)])


# --------------------------------------------------------------------------
# exactness over extreme but accepted inputs


def _log_uniform(draw: st.DrawFn, lo: float, hi: float) -> float:
    return float(10.0 ** draw(st.floats(math.log10(lo), math.log10(hi))))


@st.composite
def extreme_instances(draw: st.DrawFn) -> dict[str, object]:
    v_max = _log_uniform(draw, *RANGE.speed)
    lim = Limits(0.0, v_max, -_log_uniform(draw, *RANGE.accel), _log_uniform(draw, *RANGE.accel))
    length = _log_uniform(draw, RANGE.length[0], min(RANGE.length[1], v_max * RANGE.time))
    span = length / v_max + v_max / lim.a_max - v_max / lim.a_min
    t_start = draw(st.sampled_from([0.0, -RANGE.time, RANGE.time - 3.0 * span, 0.5 * RANGE.time]))
    t_start = max(t_start, -RANGE.time)
    boxes = []
    for _ in range(draw(st.integers(0, 4))):
        t_lo = t_start + draw(st.floats(-0.2, 1.5)) * span
        p_lo = draw(st.floats(-0.1, 1.0)) * length
        t_hi = t_lo + draw(st.floats(0.05, 0.5)) * span
        if abs(t_hi) <= RANGE.time:
            boxes.append(Box(t_lo, t_hi, p_lo, p_lo + draw(st.floats(0.05, 0.3)) * length))
    goal = draw(st.sampled_from(["any", "stop", "point", "interval", "stay"]))
    v_goal: object = None
    if goal == "stop":
        v_goal = 0.0
    elif goal == "point":
        v_goal = draw(st.floats(0.0, 1.0)) * v_max
    elif goal == "interval":
        a, b = sorted(draw(st.floats(0.0, 1.0)) * v_max for _ in range(2))
        v_goal = (a, b)
    v_start = draw(st.floats(0.0, 1.0)) * v_max if draw(st.booleans()) else 0.0
    return {"length": length, "limits": lim, "obstacles": boxes, "v_start": v_start, "v_goal": v_goal,
            "t_start": t_start, "at_goal": "stay" if goal == "stay" else "leave"}


def assert_exact(traj: Trajectory, inst: dict[str, object]) -> None:
    """Ends at p = L (1e-9 relative), with a speed in v_goal exactly, within the
    limits and contiguous (1e-9 relative to the path's speed and length scales)."""
    length = float(inst["length"])  # type: ignore[arg-type]
    lim: Limits = inst["limits"]  # type: ignore[assignment]
    vg = inst["v_goal"]
    goal = (0.0, 0.0) if inst["at_goal"] == "stay" else (0.0, lim.v_max) if vg is None else (
        (float(vg), float(vg)) if isinstance(vg, float) else vg)  # type: ignore[arg-type]
    # bounds below RANGE.speed_zero are 0 (docs/formats.md)
    goal = tuple(0.0 if abs(g) < RANGE.speed_zero else g for g in goal)  # type: ignore[union-attr]
    segs = traj.segments
    assert segs[0].t == inst["t_start"] and segs[0].p == 0.0
    assert traj.path_length == pytest.approx(length, rel=1e-9, abs=0.0)
    assert goal[0] <= traj.v_arrival <= goal[1], (traj.v_arrival, goal)  # type: ignore[index]
    vtol = 1e-9 * lim.v_max
    for s in segs:
        assert s.dt > 0.0
        assert lim.a_min <= s.a <= lim.a_max
        assert -vtol <= min(s.v, s.v_end) and max(s.v, s.v_end) <= lim.v_max + vtol, s
    for a, b in zip(segs, segs[1:]):
        assert b.t == pytest.approx(a.t_end, rel=0.0, abs=1e-9 + 4.0 * math.ulp(abs(b.t)))
        assert b.p == pytest.approx(a.p_end, rel=0.0, abs=1e-9 * length)
        assert b.v == pytest.approx(a.v_end, rel=0.0, abs=vtol)


@settings(max_examples=300, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(extreme_instances())
def test_extreme_inputs_plan_exactly(inst: dict[str, object]) -> None:
    try:
        traj = plan_motion(**inst)  # type: ignore[arg-type]
    except Infeasible:
        return
    assert_exact(traj, inst)


def test_a_stop_is_exactly_zero_on_random_instances() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        length = float(rng.uniform(5, 40))
        lim = Limits(0.0, float(rng.uniform(1, 3)), -float(rng.uniform(0.5, 3)), float(rng.uniform(0.5, 3)))
        boxes = []
        for _ in range(int(rng.integers(0, 6))):
            t, p = float(rng.uniform(0, 20)), float(rng.uniform(0, length))
            boxes.append(Box(t, t + float(rng.uniform(0.5, 5)), p, p + float(rng.uniform(0.5, 5))))
        for kwargs in ({"v_goal": 0.0}, {"at_goal": "stay"}):
            try:
                traj = plan_motion(length, lim, boxes, **kwargs)  # type: ignore[arg-type]
            except Infeasible:
                continue
            assert traj.v_arrival == 0.0


def test_stay_against_the_milp() -> None:
    # random boxes near the goal: the MILP's own parking rule must not find an
    # earlier arrival, and must find one whenever the planner does
    rng = np.random.default_rng(11)
    for _ in range(6):
        length = float(rng.uniform(8, 15))
        boxes = [Box(t, t + float(rng.uniform(1, 4)), p, p + float(rng.uniform(1, 3)))
                 for t, p in zip(rng.uniform(0, 10, 3), rng.uniform(length - 3, length - 0.5, 3))]
        try:
            traj = plan_motion(length, LIM, boxes, at_goal="stay")
        except Infeasible:
            traj = None
        ref = milp_min_arrival(length, LIM, boxes, dt=0.1, at_goal="stay")
        if ref.found:
            assert traj is not None and ref.arrival_time is not None
            assert traj.arrival_time <= ref.arrival_time + 1e-6
        if traj is not None:
            assert not violations(traj, length, LIM, boxes, v_goal=(0.0, 0.0), at_goal="stay")



def test_accelerations_a_few_ulps_outside_the_limits_are_set_to_them() -> None:
    """A property run found a segment at a = -0.013335214321633242 under
    a_min = -0.01333521432163324 (2e-18 past it, rounding in a closed form):
    such accelerations are set to the bound; anything farther is left as it is."""
    from pvtplan.model import Segment
    from pvtplan.single import _within

    lim = Limits(v_min=0.0, v_max=1.0, a_min=-0.01333521432163324, a_max=1.0)
    tiny = Trajectory((Segment(0.0, 0.0, 0.5, -0.013335214321633242, 2.0),
                       Segment(2.0, 0.9733, 0.4733, 1.0 + 2e-16, 0.1)))
    fixed = _within(tiny, lim)
    assert [g.a for g in fixed.segments] == [lim.a_min, lim.a_max]
    far = Trajectory((Segment(0.0, 0.0, 0.5, lim.a_min - 1e-9, 2.0),))
    assert _within(far, lim) is far
