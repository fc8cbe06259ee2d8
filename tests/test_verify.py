"""The independent plan checker (pvtplan.verify) on hand-built plans:
a sound plan passes, and every kind of fault is found and named; the model
of docs/model.md (presence, parking, noise clocks, speed limits, headway
bands) against closed forms and a brute-force dense grid; plans that once
crashed or took minutes.

Most of the older tests here were written for the paper's model and keep it
explicitly (``PAPER``): robots default to present / stay / the distance clock
since docs/model.md, which the tests further down exercise."""

from __future__ import annotations

import dataclasses
import inspect
import math
from typing import Any

import numpy as np
import pytest
from scipy.stats import norm

from pvtplan.errors import InvalidInput
from pvtplan.model import (
    Band,
    ConflictZone,
    KnownObstacle,
    Limits,
    Plan,
    Robot,
    Safety,
    Scenario,
    Segment,
    SpeedLimit,
    Trajectory,
)
from pvtplan.verify import (
    KINDS,
    Track,
    VerifyReport,
    analytic_pair_peak,
    bounded_peak,
    crossing_times,
    gaussian_inside,
    verify_plan,
)

L = 20.0
Zones = dict[tuple[str, str], list[ConflictZone]]
PAPER: dict[str, Any] = {"at_start": "absent", "at_goal": "leave", "noise": "time", "turn_speed": None}


def robot(rid: str, sigma: float = 0.0, t0: float = 0.0, **kw: Any) -> Robot:
    """A robot on the straight 20 m path, in the paper's model unless ``kw`` says otherwise."""
    return Robot(rid, ((0.0, 0.0), (L, 0.0)), sigma=sigma, t_start=t0, **{**PAPER, **kw})


def go(t0: float = 0.0, v: float = 2.0, a: float = 2.0, length: float = L) -> Trajectory:
    """From rest: accelerate at a up to v, then cruise to the end of the path."""
    t_acc = v / a
    p_acc = 0.5 * a * t_acc * t_acc
    return Trajectory((Segment(t0, 0.0, 0.0, a, t_acc), Segment(t0 + t_acc, p_acc, v, 0.0, (length - p_acc) / v)))


def go_stop(t0: float = 0.0) -> Trajectory:
    """From rest to 2 m/s, cruise, brake to rest exactly at the goal (arrives t0 + 11 s)."""
    return Trajectory(
        (Segment(t0, 0.0, 0.0, 2.0, 1.0), Segment(t0 + 1.0, 1.0, 2.0, 0.0, 9.0), Segment(t0 + 10.0, 19.0, 2.0, -2.0, 1.0))
    )


def solved(**trajs: Trajectory) -> Plan:
    return Plan("hand", "hand", "solved", dict(trajs))


def check(sc: Scenario, plan: Plan, zones: Zones | None = None, **kw: float) -> VerifyReport:
    return verify_plan(sc, plan, zones={} if zones is None else zones, **kw)


# go(0) is at p = 1 + 2 (t - 1) for t >= 1: at 9 m at t = 5, at 11 m at t = 6
ZONE = (9.0, 11.0)


def two_robots(sigma: float, lag: float, p_eps: float = 0.01) -> tuple[Scenario, Plan, Zones]:
    sc = Scenario((robot("a", sigma), robot("b", sigma, lag)), safety=Safety(p_eps=p_eps))
    return sc, solved(a=go(0.0), b=go(lag)), {("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)]}


# --------------------------------------------------------------------------- an independent reading of the model


def ref_inside(r: Robot, traj: Trajectory, lo: float, hi: float, t: np.ndarray) -> np.ndarray:
    """docs/model.md sections 2-3 written out again with scipy's normal: the
    probability that robot r exists and lies in (lo, hi) at times t."""
    q = traj.position(t)
    t0, t1 = traj.t_start, traj.arrival_time
    tau = np.clip(t, t0, t1) - t0 if r.noise == "time" else np.maximum(q, 0.0)
    s = r.sigma * np.sqrt(tau)
    alive = np.ones(t.shape, dtype=bool)
    if r.at_start == "absent":
        alive &= t >= t0
    if r.at_goal == "leave":
        alive &= t <= t1
    with np.errstate(divide="ignore", invalid="ignore"):
        p = norm.cdf((hi - q) / s) - norm.cdf((lo - q) / s)
    p = np.where(s > 0, p, (q > lo + 1e-6) & (q < hi - 1e-6))
    return np.where(alive, p, 0.0)


def dense_pair_max(sc: Scenario, plan: Plan, z: ConflictZone, t: np.ndarray) -> float:
    ra, rb = sc.robot(z.a), sc.robot(z.b)
    pa = ref_inside(ra, plan.trajectories[z.a], *z.zone_a, t)
    pb = ref_inside(rb, plan.trajectories[z.b], *z.zone_b, t)
    return float(np.max(pa * pb))


# --------------------------------------------------------------------------- the plain checks


def test_sound_plan_passes() -> None:
    # b follows 8 s behind a; an obstacle on a's path well after it has passed
    sc = Scenario(
        (robot("a", 0.1), robot("b", 0.1, 8.0)),
        obstacles=(KnownObstacle("a", (4.0, 6.0), (12.0, 14.0)),),
        safety=Safety(p_eps=0.01),
        horizon=30.0,
    )
    plan = solved(a=go(0.0), b=go(8.0))
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)]}
    rep = check(sc, plan, zones)
    assert rep.ok, [v.message for v in rep.violations]
    assert rep.checked["robots"] == 2 and rep.checked["segments"] == 4
    assert rep.checked["obstacles"] == 1 and rep.checked["zones"] == 1
    # "instants" counts evaluations of the curves: a fixed number per elementary
    # interval now (the 5 ms grid it counted before grew with the makespan)
    assert 0 < rep.checked["instants"] < 20000
    assert rep.pairs[0].peak < 1e-6 and rep.pairs[0].ok
    assert rep.to_dict()["ok"] is True


def test_noiseless_touching_within_round_off_passes() -> None:
    # b enters ZONE exactly as a leaves it (t = 6 s), up to 1e-12
    sc, plan, zones = two_robots(0.0, 1.0 - 1e-12)
    assert check(sc, plan, zones).ok


def test_discontinuity_is_found() -> None:
    bad = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.3, 2.0, 0.0, 9.35)))
    rep = check(Scenario((robot("h1"),)), solved(h1=bad))
    (v,) = rep.of_kind("discontinuity")
    assert v.robots == ("h1",)
    assert "robot 'h1': segments 0 and 1 do not join: position 1.0 m then 1.3 m" in v.message
    assert v.value == pytest.approx(0.3)
    gap_t = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.5, 1.0, 2.0, 0.0, 9.5)))
    assert "time" in check(Scenario((robot("h1"),)), solved(h1=gap_t)).of_kind("discontinuity")[0].message


def test_speed_above_v_max_is_found() -> None:
    lim = Limits(v_max=3.0, a_max=2.0)
    cruise = (L - 2.89 - 0.64) / 3.4  # up to 3.4 m/s, cruise, brake back to 3.0 at the goal
    fast = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.7), Segment(1.7, 2.89, 3.4, 0.0, cruise), Segment(1.7 + cruise, L - 0.64, 3.4, -2.0, 0.2))
    )
    rep = check(Scenario((robot("h2", limits=lim),)), solved(h2=fast))
    assert rep.kinds == {"speed"}
    (v,) = rep.violations
    assert v.message == "robot 'h2': speed 3.4 m/s above v_max 3.0 at t=1.70 s"
    assert v.value == pytest.approx(3.4) and v.limit == 3.0 and v.t == pytest.approx(1.7)


def test_messages_show_the_digits_that_make_a_violation() -> None:
    # 3.0000012 m/s against v_max 3.0: rounded to 4 decimals both read "3.0"
    lim = Limits(v_max=3.0, a_max=2.0)
    v_hi = 3.0 + 1.2e-6
    t_acc = v_hi / 2.0
    p_acc = 0.5 * 2.0 * t_acc * t_acc
    fast = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, t_acc), Segment(t_acc, p_acc, v_hi, 0.0, (L - p_acc) / v_hi)))
    rep = check(Scenario((robot("m", limits=lim),)), solved(m=fast))
    (v,) = rep.of_kind("speed")
    speed, bound = v.message.split("speed ")[1].split(" m/s above v_max ")
    bound = bound.split(" at ")[0]
    assert speed != bound and float(speed) > float(bound) == 3.0, v.message
    # the same for a probability a hair above p_eps, and a start a hair late
    sc, plan, zones = two_robots(0.3, 1.5)
    peak = check(sc, plan, zones).pairs[0].peak
    tight = Scenario(sc.robots, safety=Safety(p_eps=peak * (1 - 3e-6)))
    (pv,) = check(tight, plan, zones).of_kind("pair_risk")
    got = pv.message.split("conflict probability ")[1].split(" ")[0]
    eps = pv.message.split("above p_eps ")[1]
    assert got != eps and float(got) > float(eps), pv.message
    late = check(Scenario((robot("s", t0=1.0),)), solved(s=go(1.0 + 2e-5)))
    (sv,) = late.of_kind("start")
    assert "starts at t=1.00002 s, not at its t_start 1.00000 s" in sv.message


def test_speed_below_v_min_is_found() -> None:
    back = Trajectory((Segment(0.0, 0.0, 0.0, -1.0, 1.0), Segment(1.0, -0.5, -1.0, 2.0, 1.0)))
    rep = check(Scenario((robot("r"),)), solved(r=back))
    assert "below v_min 0.0" in rep.of_kind("speed")[0].message
    assert rep.of_kind("speed")[0].robots == ("r",)


def test_acceleration_bounds_are_found() -> None:
    rep = check(Scenario((robot("h3"),)), solved(h3=go(a=2.5)))
    (v,) = rep.of_kind("accel")
    assert v.message.startswith("robot 'h3': acceleration 2.5 m/s^2 above a_max 2.0 at t=0.00 s")
    braking = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 9.25), Segment(10.25, 19.5, 2.0, -4.0, 0.5))
    )
    rep = check(Scenario((robot("h3"),)), solved(h3=braking))
    assert "below a_min -3.0" in rep.of_kind("accel")[0].message
    assert rep.kinds == {"accel"}


def test_wrong_arrival_is_found() -> None:
    short = go(length=18.0)
    rep = check(Scenario((robot("g1"),)), solved(g1=short))
    (v,) = rep.of_kind("goal")
    assert "robot 'g1': ends at p=18.0 m, not at its path length 20.0 m" in v.message
    # the goal speed must lie in v_goal
    rep = check(Scenario((robot("g2", v_goal=(0.0, 0.5)),)), solved(g2=go()))
    assert "robot 'g2': arrival speed 2.0 m/s outside v_goal [0.0, 0.5]" in rep.of_kind("goal")[0].message


def test_a_robot_that_stays_must_arrive_at_rest() -> None:
    # at_goal 'stay' parks the robot: its goal speed is 0 (Robot.goal_speed)
    rep = check(Scenario((robot("p", at_goal="stay"),)), solved(p=go()))
    (v,) = rep.of_kind("goal")
    assert "robot 'p': arrival speed 2.0 m/s outside v_goal [0.0, 0.0] (it stays at its goal" in v.message
    assert check(Scenario((robot("p", at_goal="stay"),)), solved(p=go_stop())).ok
    # a leaving robot keeps "any speed in [v_min, v_max]"
    assert check(Scenario((robot("p"),)), solved(p=go())).ok


def test_start_and_horizon_are_checked() -> None:
    rep = check(Scenario((robot("s1", t0=1.0),), horizon=5.0), solved(s1=go(0.0)))
    assert rep.kinds == {"start", "horizon"}
    assert "robot 's1': starts at t=0.00 s, before its t_start 1.00 s" in rep.of_kind("start")[0].message
    # the horizon is written like the arrival (two decimals) since both are times
    assert "robot 's1': arrives at t=10.50 s, after the horizon 5.00 s" == rep.of_kind("horizon")[0].message
    moving = robot("s2", v_start=(1.0, 1.0))
    rep = check(Scenario((moving,)), solved(s2=go()))
    assert "start speed 0.0 m/s outside v_start [1.0, 1.0]" in rep.of_kind("start")[0].message


def test_negative_duration_and_non_finite_segments_are_found() -> None:
    neg = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, -1.0)))
    assert "robot 'n': segment 1 has negative duration" in check(Scenario((robot("n"),)), solved(n=neg)).of_kind(
        "duration"
    )[0].message
    nan = Trajectory((Segment(0.0, 0.0, 0.0, math.nan, 1.0),))
    rep = check(Scenario((robot("n"),)), solved(n=nan))
    assert rep.kinds == {"non_finite"} and rep.violations[0].robots == ("n",)
    # finite data whose end overflows is as unreadable
    huge = Trajectory((Segment(0.0, 0.0, 1e308, 1e308, 1e10),))
    rep = check(Scenario((robot("n"),)), solved(n=huge))
    assert rep.kinds == {"non_finite"} and "overflow" in rep.violations[0].message


# --------------------------------------------------------------------------- speed limits


def test_speed_limits_and_turn_speeds_are_checked() -> None:
    lim = Limits(v_max=3.0, a_max=2.0)
    slow = robot("s", limits=lim, speed_limits=(SpeedLimit(5.0, 8.0, 1.5),))
    # go() cruises at 2 m/s through 5-8 m: above the 1.5 m/s there
    rep = check(Scenario((slow,)), solved(s=go()))
    (v,) = rep.of_kind("speed")
    assert v.limit == 1.5 and v.value == pytest.approx(2.0)
    assert "speed 2.0 m/s above speed_limits[0] 1.5 m/s on [5.0, 8.0] m" in v.message
    assert v.t is not None and 2.5 - 1e-9 <= v.t <= 4.0 + 1e-9
    # at 1.5 m/s it passes; 1.5 + 1e-4 does not, and says by how much
    assert check(Scenario((slow,)), solved(s=go(v=1.5))).ok
    (v,) = check(Scenario((slow,)), solved(s=go(v=1.5 + 1e-4))).of_kind("speed")
    assert "speed 1.5001 m/s above speed_limits[0] 1.5 m/s" in v.message
    # entering the stretch while braking: the speed where it enters counts
    # (p = 4 + 2 tau - tau^2 / 4 reaches 5 m at tau = 4 - 2 sqrt 3, at sqrt 3 m/s)
    brake = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 1.5), Segment(2.5, 4.0, 2.0, -0.5, 2.0),
         Segment(4.5, 7.0, 1.0, 0.0, 13.0))
    )
    (v,) = check(Scenario((slow,)), solved(s=brake)).of_kind("speed")
    assert v.value == pytest.approx(math.sqrt(3.0), abs=1e-9)
    assert v.t == pytest.approx(2.5 + 4.0 - 2.0 * math.sqrt(3.0), abs=1e-9)
    # a turn: 90 degrees at 10 m, turn speed 1 m/s over one footprint length (9-11 m)
    bend = Robot("t", ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)), limits=lim, at_goal="leave")
    (v,) = check(Scenario((bend,)), solved(t=go())).of_kind("speed")
    assert "above the turn speed 1.0 m/s on [9.0, 11.0] m" in v.message and v.limit == 1.0


# --------------------------------------------------------------------------- obstacles


def test_obstacle_hit_is_found() -> None:
    # a is between 9 and 11 m during 5-6 s; the obstacle holds 8-12 m during 4-7 s
    sc = Scenario((robot("o1"),), obstacles=(KnownObstacle("o1", (8.0, 12.0), (4.0, 7.0)),))
    rep = check(sc, solved(o1=go()))
    (v,) = rep.of_kind("obstacle")
    assert v.robots == ("o1",)
    assert "robot 'o1': enters known obstacle 0 (p 8.0-12.0 m, t 4.00-7.00 s)" in v.message
    assert rep.kinds == {"obstacle"}  # sigma = 0: the raw box is the whole story


def test_obstacle_probability_too_high_is_found() -> None:
    # passes 0.2 m above the box's upper-left corner: misses the raw box, not the drift
    t_lo = 5.0
    p_at = 9.0  # go() is at 9 m at t = 5
    sc = Scenario(
        (robot("o2", 0.3),),
        obstacles=(KnownObstacle("o2", (p_at - 3.0, p_at - 0.2), (t_lo, t_lo + 2.0)),),
        safety=Safety(p_eps=0.01),
    )
    rep = check(sc, solved(o2=go()))
    assert rep.kinds == {"obstacle_risk"}
    (v,) = rep.violations
    s = 0.3 * math.sqrt(t_lo)
    expect = norm.cdf(-0.2 / s) - norm.cdf(-3.0 / s)
    assert v.value is not None and v.value >= expect - 1e-9
    assert v.t == pytest.approx(t_lo, abs=1e-6)
    assert v.message.startswith("robot 'o2': probability ")
    assert "above p_eps 0.01" in v.message
    # far enough away it passes
    far = Scenario((robot("o2", 0.3),), obstacles=(KnownObstacle("o2", (0.0, 3.0), (t_lo, t_lo + 2.0)),))
    assert check(far, solved(o2=go())).ok


def test_obstacles_see_presence_and_parking() -> None:
    # an obstacle over the goal from t = 15 s on, closed until further notice
    over_goal = KnownObstacle("g", (19.0, 21.0), (15.0, math.inf))
    parks = Scenario((robot("g", at_goal="stay"),), obstacles=(over_goal,))
    (v,) = check(parks, solved(g=go_stop())).of_kind("obstacle")  # parked at 20 m inside it
    assert "known obstacle 0 (p 19.0-21.0 m, t 15.00-inf s)" in v.message
    assert check(Scenario((robot("g"),), obstacles=(over_goal,)), solved(g=go_stop())).ok  # it left at 11 s
    # an obstacle over the start before a late start: a present robot stands in it
    over_start = KnownObstacle("s", (-1.0, 1.0), (0.0, 3.0))
    present = Scenario((robot("s", t0=5.0, at_start="present"),), obstacles=(over_start,))
    assert check(present, solved(s=go(5.0))).kinds == {"obstacle"}
    assert check(Scenario((robot("s", t0=5.0),), obstacles=(over_start,)), solved(s=go(5.0))).ok
    # beyond the goal, a parked noisy robot keeps the drift it arrived with: the
    # probability is the closed form at s = sigma sqrt(L) (distance clock), for ever
    beyond = KnownObstacle("d", (L + 0.3, L + 3.0), (0.0, math.inf))
    sc = Scenario((robot("d", 0.2, at_goal="stay", noise="distance"),), obstacles=(beyond,), safety=Safety(p_eps=0.5))
    rep = check(sc, solved(d=go_stop()))
    s = 0.2 * math.sqrt(L)
    assert rep.ok and rep.obstacles[0].peak == pytest.approx(norm.cdf(3.0 / s) - norm.cdf(0.3 / s), rel=1e-9)
    assert rep.obstacles[0].t_peak >= 11.0 - 1e-9


# --------------------------------------------------------------------------- pairs


def test_noiseless_pair_overlap_is_a_conflict() -> None:
    sc, plan, zones = two_robots(0.0, 0.5)
    rep = check(sc, plan, zones)
    (v,) = rep.violations
    assert v.kind == "pair_conflict" and v.robots == ("a", "b")
    assert v.message.startswith("robots 'a' and 'b' are both inside zone 0 of the pair")
    assert v.value == 1.0 and v.t is not None and 5.5 < v.t < 6.0


def test_noiseless_overlap_of_a_millisecond_is_a_conflict() -> None:
    sc, plan, zones = two_robots(0.0, 0.999)  # 1 ms of overlap
    rep = check(sc, plan, zones)
    assert rep.kinds == {"pair_conflict"}
    sc, plan, zones = two_robots(0.0, 1.0 - 1e-8)  # 10 ns: 2e-8 m, under the 1e-6 m tolerance
    assert check(sc, plan, zones).ok


def test_noisy_pair_probability_above_p_eps_is_found() -> None:
    sc, plan, zones = two_robots(0.3, 1.5, p_eps=0.01)
    rep = check(sc, plan, zones)
    (v,) = rep.violations
    assert v.kind == "pair_risk" and v.robots == ("a", "b")
    assert "robots 'a' and 'b': conflict probability" in v.message and "above p_eps 0.01" in v.message
    # brute force on a very fine grid, with scipy's normal, as a reference
    t = np.linspace(0.0, 12.5, 250001)
    pa = gauss_ref(go(0.0).position(t), 0.3 * np.sqrt(t))
    pb = gauss_ref(go(1.5).position(t), 0.3 * np.sqrt(np.maximum(t - 1.5, 0.0)))
    ref = float(np.max(pa * pb))
    assert v.value is not None and v.value == pytest.approx(ref, rel=1e-6)
    assert v.value > 0.01
    # with a lenient bound the same plan passes
    sc_ok = Scenario(sc.robots, safety=Safety(p_eps=ref * 1.01))
    assert check(sc_ok, plan, zones).ok


def gauss_ref(q: np.ndarray, s: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        p = norm.cdf((ZONE[1] - q) / s) - norm.cdf((ZONE[0] - q) / s)
    return np.asarray(np.where(s > 0, p, (q > ZONE[0]) & (q < ZONE[1])), dtype=float)


def test_a_present_robot_waiting_in_a_zone_is_an_obstacle() -> None:
    # b starts at 10 s; its start (p = 0) lies in the zone [-1, 1.5] while a
    # crosses the zone's other side at 5-6 s
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, (-1.0, 1.5))]}
    present = Scenario((robot("a"), robot("b", t0=10.0, at_start="present")))
    rep = check(present, solved(a=go(0.0), b=go(10.0)), zones)
    (v,) = rep.violations
    assert v.kind == "pair_conflict" and v.t is not None and 5.0 < v.t < 6.0
    assert "('b' waits at its start)" in v.message
    assert check(Scenario((robot("a"), robot("b", t0=10.0))), solved(a=go(0.0), b=go(10.0)), zones).ok


def test_a_robot_parked_in_a_zone_is_an_obstacle_and_a_leaving_one_is_not() -> None:
    # a parks at its goal (20 m), inside its zone [19, 21], from t = 11 s; b crosses at 25-26 s
    zones = {("a", "b"): [ConflictZone("a", "b", (19.0, 21.0), ZONE)]}
    parks = Scenario((robot("a", at_goal="stay"), robot("b", t0=20.0)))
    rep = check(parks, solved(a=go_stop(), b=go(20.0)), zones)
    (v,) = rep.violations
    assert v.kind == "pair_conflict" and v.t is not None and 25.0 < v.t < 26.0
    assert "('a' is parked at its goal)" in v.message
    assert check(Scenario((robot("a"), robot("b", t0=20.0))), solved(a=go_stop(), b=go(20.0)), zones).ok


def parked_pair(sigma: float, noise: str) -> tuple[Scenario, Plan, Zones]:
    both = {"at_goal": "stay", "noise": noise}
    sc = Scenario((robot("a", sigma, **both), robot("b", sigma, **both)), safety=Safety(p_eps=0.01))
    return sc, solved(a=go_stop(), b=go_stop()), {("a", "b"): [ConflictZone("a", "b", BEYOND, BEYOND)]}


BEYOND = (L + 0.5, L + 2.0)  # just past both goals: reached only by drift


@pytest.mark.parametrize("noise, tau", [("time", 11.0), ("distance", L)])
def test_parked_robots_keep_the_drift_they_arrived_with(noise: str, tau: float) -> None:
    # Under the paper's old reading the drift kept growing after the arrival
    # and the peak came near t = 100 s; in docs/model.md a parked robot keeps
    # the drift it arrived with, so the peak is reached at the arrival (11 s)
    # and stays: sigma sqrt(tau) with tau = 11 s (time) or L = 20 m (distance)
    sc, plan, zones = parked_pair(0.3, noise)
    rep = check(sc, plan, zones)
    (v,) = rep.violations
    s = 0.3 * math.sqrt(tau)
    one = norm.cdf((BEYOND[1] - L) / s) - norm.cdf((BEYOND[0] - L) / s)
    assert v.kind == "pair_risk" and v.t is not None and v.t >= 11.0 - 1e-9
    assert v.value == pytest.approx(one * one, rel=1e-9)


def waiting_pair(noise: str) -> tuple[Scenario, Plan, Zones]:
    """a drives to 8 m (1 m short of its zone 9-11 m), waits there until 47 s,
    then drives on; b, without noise, stands at its start inside its zone
    (present) until it starts at 45 s and has left it at 46 s."""
    wait = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 3.0), Segment(4.0, 7.0, 2.0, -2.0, 1.0),
         Segment(5.0, 8.0, 0.0, 0.0, 42.0), Segment(47.0, 8.0, 0.0, 2.0, 1.0), Segment(48.0, 9.0, 2.0, 0.0, 5.5))
    )
    sc = Scenario((robot("a", 0.3, noise=noise), robot("b", t0=45.0, at_start="present")), safety=Safety(p_eps=0.01))
    return sc, solved(a=wait, b=go(45.0)), {("a", "b"): [ConflictZone("a", "b", ZONE, (-1.0, 1.0))]}


def test_a_distance_clock_robot_waiting_next_to_a_zone_keeps_its_drift() -> None:
    # the pair's probability is a's chance of reaching into its zone while b
    # stands in its own: with the distance clock a's drift is frozen at
    # sigma sqrt(8 m) while it waits, with the time clock it grows to its worst
    # (the closed form's maximum over s, at s = 2 / sqrt(ln 3) < 0.3 sqrt(46))
    rep = check(*waiting_pair("distance"))
    s = 0.3 * math.sqrt(8.0)
    assert rep.pairs[0].peak == pytest.approx(norm.cdf(3.0 / s) - norm.cdf(1.0 / s), rel=1e-9)
    assert 5.0 - 1e-9 <= rep.pairs[0].t_peak <= 46.0
    rep = check(*waiting_pair("time"))
    s_best = 2.0 / math.sqrt(math.log(3.0))
    assert rep.pairs[0].peak == pytest.approx(norm.cdf(3.0 / s_best) - norm.cdf(1.0 / s_best), rel=1e-9)
    assert rep.pairs[0].t_peak == pytest.approx((s_best / 0.3) ** 2, rel=1e-4)


def test_a_long_wait_is_searched_without_a_grid() -> None:
    # the same wait, a million seconds long, with an obstacle over the zone
    # closed until further notice: the time clock's worst instant (t = 40.4 s)
    # is 4e-5 of the way into the waiting piece
    wait = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 3.0), Segment(4.0, 7.0, 2.0, -2.0, 1.0),
         Segment(5.0, 8.0, 0.0, 0.0, 1e6), Segment(1e6 + 5.0, 8.0, 0.0, 2.0, 1.0), Segment(1e6 + 6.0, 9.0, 2.0, 0.0, 5.5))
    )
    sc = Scenario((robot("a", 0.3),), obstacles=(KnownObstacle("a", ZONE, (0.0, 1e6)),), safety=Safety(p_eps=0.5))
    rep = check(sc, solved(a=wait))
    s_best = 2.0 / math.sqrt(math.log(3.0))
    assert rep.ok and rep.obstacles[0].peak == pytest.approx(norm.cdf(3.0 / s_best) - norm.cdf(1.0 / s_best), rel=1e-9)
    assert rep.checked["instants"] < 5000


def test_headway_band_bounds_the_pair_probability() -> None:
    # a following zone: b drives 3 m behind a on the same lane; the zone holds
    # both for a long stretch, but the band (offset 0, half 2 m) says they touch
    # only when |p_b - p_a| < 2, which a 3 m gap never is without noise
    band = Band(0.0, 2.0)
    zone = ConflictZone("a", "b", (2.0, 18.0), (2.0, 18.0), band=band)
    zones = {("a", "b"): [zone]}
    sc = Scenario((robot("a"), robot("b", t0=1.5)))
    plan = solved(a=go(0.0), b=go(1.5))
    assert check(sc, plan, {("a", "b"): [ConflictZone("a", "b", (2.0, 18.0), (2.0, 18.0))]}).kinds == {"pair_conflict"}
    assert check(sc, plan, zones).ok
    # with noise: min(P_a P_b, P(|X_b - X_a| < 2)), against a dense grid
    noisy = Scenario((robot("a", 0.4), robot("b", 0.4, 1.5)))
    rep = check(noisy, plan, zones)
    t = np.linspace(-1.0, 14.0, 150001)
    ra, rb = noisy.robot("a"), noisy.robot("b")
    prod = ref_inside(ra, plan.trajectories["a"], 2.0, 18.0, t) * ref_inside(rb, plan.trajectories["b"], 2.0, 18.0, t)
    g = plan.trajectories["b"].position(t) - plan.trajectories["a"].position(t)
    sg = 0.4 * np.sqrt(np.clip(t, 0, 10.5) + np.clip(t - 1.5, 0, 10.5))
    with np.errstate(divide="ignore", invalid="ignore"):
        gap = np.where(sg > 0, norm.cdf((2.0 - g) / sg) - norm.cdf((-2.0 - g) / sg), np.abs(g) < 2.0 - 1e-6)
    ref = float(np.max(np.minimum(prod, gap)))
    assert rep.pairs[0].peak == pytest.approx(ref, rel=1e-5)
    assert rep.pairs[0].peak < float(np.max(prod)) * 0.5


# --------------------------------------------------------------------------- bookkeeping


def test_status_missing_and_unknown_robots() -> None:
    sc, plan, zones = two_robots(0.0, 0.5)
    rep = check(sc, Plan("hand", "hand", "infeasible", reason="no gap"), zones)
    assert rep.kinds == {"status"} and "'infeasible' (no gap)" in rep.violations[0].message
    rep = check(sc, solved(a=go(), c=go()), zones)
    assert rep.kinds == {"missing", "unknown_robot"}
    assert rep.of_kind("missing")[0].message == "robot 'b': the plan has no trajectory for it"
    assert rep.checked["zones"] == 0  # pairs are only checked on a complete plan


def test_bad_arguments_are_rejected() -> None:
    sc, plan, zones = two_robots(0.0, 0.5)
    with pytest.raises(InvalidInput, match="tol"):
        verify_plan(sc, plan, zones=zones, tol=-1.0)
    with pytest.raises(InvalidInput, match="'q'"):
        verify_plan(sc, plan, zones={("a", "q"): [ConflictZone("a", "q", ZONE, ZONE)]})


def test_kinds_are_documented() -> None:
    assert {"discontinuity", "speed", "accel", "goal", "obstacle", "obstacle_risk", "pair_conflict", "pair_risk"} <= set(
        KINDS
    )


def test_helpers_against_references() -> None:
    q = np.array([-1.0, 9.5, 10.0, 30.0, 10.0])
    s = np.array([0.5, 0.5, 0.0, 2.0, 1e-3])
    got = gaussian_inside(q, s, *ZONE)
    ref = [
        norm.sf(9, -1, 0.5) - norm.sf(11, -1, 0.5),  # far tails: the side without cancellation
        norm.cdf(11, 9.5, 0.5) - norm.cdf(9, 9.5, 0.5),
        1.0,
        norm.cdf(11, 30, 2) - norm.cdf(9, 30, 2),
        1.0,
    ]
    assert ref[0] > 0 and ref[3] > 0
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=0)
    # crossing times of go(): 9 m at t = 5, and the start ramp p = t^2 at 0.25 m is t = 0.5
    np.testing.assert_allclose(crossing_times(go(), 9.0, 0.0, 20.0), [5.0])
    np.testing.assert_allclose(crossing_times(go(), 0.25, 0.0, 20.0), [0.5])
    # nothing moves before the start or after the arrival: no crossings there
    assert crossing_times(go(), 25.0).size == 0 and crossing_times(go(), -1.0).size == 0
    peak = analytic_pair_peak(Track(robot("a"), go(0.0)), ZONE, Track(robot("b"), go(0.5)), ZONE)
    assert peak.value == 1.0 and 5.5 < peak.t < 6.0


def test_bounded_peak_evaluates_a_constant_tail_once() -> None:
    calls: list[int] = []

    def fn(t: np.ndarray) -> np.ndarray:
        calls.append(t.size)
        return np.asarray(np.where(t > 5.0, 0.7, 0.2), dtype=float)

    tail = bounded_peak(fn, [0.0, 5.0])
    assert tail.value == 0.7 and tail.t > 5.0
    assert tail.evaluations == sum(calls) < 1000
    # a closed window that ends at the last event has no tail
    assert bounded_peak(fn, [0.0, 5.0], 0.0, 5.0).value == 0.2


def test_pair_peak_agrees_with_risk_module() -> None:
    # cases on which the old and the new model agree (zones inside the path,
    # paper robots that leave): risk's peak from its own code
    risk = pytest.importorskip("pvtplan.risk")
    if not hasattr(risk, "pair_peak"):
        pytest.skip("pvtplan.risk has no pair_peak")
    params = list(inspect.signature(risk.pair_peak).parameters)
    if params[:6] != ["tr_i", "sigma_i", "zone_i", "tr_j", "sigma_j", "zone_j"]:
        pytest.skip(f"pvtplan.risk.pair_peak takes {params}: update this cross-check to its new form")
    rng = np.random.default_rng(42)
    for _ in range(25):
        lag = float(rng.uniform(-3.0, 3.0))
        sa, sb = (float(x) for x in rng.uniform(0.0, 0.6, 2))
        za = (float(rng.uniform(2.0, 14.0)),)
        zb = (float(rng.uniform(2.0, 14.0)),)
        zone_a = (za[0], za[0] + float(rng.uniform(0.5, 4.0)))
        zone_b = (zb[0], zb[0] + float(rng.uniform(0.5, 4.0)))
        ta, tb = go(0.0), go(max(lag, 0.0))
        mine = analytic_pair_peak(Track(robot("a", sa), ta), zone_a, Track(robot("b", sb, max(lag, 0.0)), tb), zone_b)
        theirs = risk.pair_peak(ta, sa, zone_a, tb, sb, zone_b)
        assert mine.value == pytest.approx(float(theirs.p), rel=1e-4, abs=1e-12)
    if "model_i" not in params:
        return
    # risk on the real-floor model too: presence, parking and both clocks
    rng = np.random.default_rng(43)
    for case in range(40):
        (ra, ta), (rb, tb) = _random_robot(rng, "a"), _random_robot(rng, "b")
        lo_a, lo_b = (float(x) for x in rng.uniform(-1.0, 19.0, 2))
        zone_a, zone_b = (lo_a, lo_a + float(rng.uniform(0.5, 3.0))), (lo_b, lo_b + float(rng.uniform(0.5, 3.0)))
        mine = analytic_pair_peak(Track(ra, ta), zone_a, Track(rb, tb), zone_b, tol=1e-6)
        theirs = risk.pair_peak(ta, ra.sigma, zone_a, tb, rb.sigma, zone_b,
                                model_i=risk.RobotModel.of(ra), model_j=risk.RobotModel.of(rb))
        assert mine.value == pytest.approx(float(theirs.p), rel=1e-4, abs=1e-9), (case, ra, rb, zone_a, zone_b)


def random_motion(rng: np.random.Generator, lim: Limits) -> tuple[Trajectory, float]:
    """A random contiguous motion within ``lim`` from rest at p = 0; returns it and its length."""
    segs: list[Segment] = []
    t, p, v = 0.0, 0.0, 0.0
    for _ in range(int(rng.integers(1, 8))):
        a = float(rng.uniform(lim.a_min, lim.a_max))
        dt = float(rng.uniform(0.1, 3.0))
        # stop the piece where the speed would leave [v_min, v_max]
        if a > 0:
            dt = min(dt, (lim.v_max - v) / a)
        elif a < 0:
            dt = min(dt, (lim.v_min - v) / a)
        seg = Segment(t, p, v, a, max(dt, 0.0))
        segs.append(seg)
        t, p, v = seg.t_end, seg.p_end, seg.v_end
    return Trajectory(tuple(segs)), p


def test_random_motions_within_limits_pass_and_a_moved_joint_fails() -> None:
    rng = np.random.default_rng(2024)
    lim = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
    for case in range(300):
        traj, length = random_motion(rng, lim)
        if length < 1e-3:
            continue
        # leave: these motions end at any speed, which a robot that stays may not
        r = Robot(f"r{case}", ((0.0, 0.0), (length, 0.0)), limits=lim, at_goal="leave")
        rep = check(Scenario((r,)), solved(**{r.id: traj}))
        assert rep.ok, (case, [v.message for v in rep.violations])
        if len(traj.segments) > 1:
            k = int(rng.integers(1, len(traj.segments)))
            segs = list(traj.segments)
            s = segs[k]
            segs[k] = Segment(s.t, s.p + 1e-3, s.v, s.a, s.dt)
            moved = check(Scenario((r,)), solved(**{r.id: Trajectory(tuple(segs))}))
            assert "discontinuity" in moved.kinds
            assert f"segments {k - 1} and {k} do not join" in moved.of_kind("discontinuity")[0].message


def test_report_repr_is_one_line_with_the_verdict_and_the_kinds() -> None:
    sc, plan, zones = two_robots(0.0, 0.0)  # both inside the zone at once, no noise
    bad = check(sc, plan, zones)
    r = repr(bad)
    assert "\n" not in r and len(r) < 160 and "Violation(" not in r and "PeakCheck(" not in r
    assert r.startswith("VerifyReport(ok=False, ")
    assert f"violations={len(bad.violations)}" in r and "kinds=['pair_conflict']" in r
    assert "robots=2" in r and "zones=1" in r
    sc, plan, zones = two_robots(0.0, 8.0)
    good = check(sc, plan, zones)
    assert good.ok and repr(good).startswith("VerifyReport(ok=True, violations=0, robots=2")
    assert "kinds" not in repr(good)


# --------------------------------------------------------------------------- against a dense grid


def _random_robot(rng: np.random.Generator, rid: str) -> tuple[Robot, Trajectory]:
    t0 = float(rng.uniform(0.0, 4.0))
    noise = str(rng.choice(["time", "distance"]))
    at_start = str(rng.choice(["present", "absent"]))
    at_goal = str(rng.choice(["stay", "leave"]))
    sigma = float(rng.uniform(0.05, 0.5))
    wait = float(rng.uniform(0.0, 3.0))
    # accelerate, cruise, brake to a stop at 8 m, wait, accelerate, cruise, brake to rest at L
    segs = [Segment(t0, 0.0, 0.0, 2.0, 1.0), Segment(t0 + 1.0, 1.0, 2.0, 0.0, 2.5), Segment(t0 + 3.5, 6.0, 2.0, -2.0, 1.0)]
    t = t0 + 4.5
    segs += [Segment(t, 7.0, 0.0, 0.0, wait), Segment(t + wait, 7.0, 0.0, 2.0, 1.0)]
    t += wait + 1.0
    segs += [Segment(t, 8.0, 2.0, 0.0, 5.5), Segment(t + 5.5, 19.0, 2.0, -2.0, 1.0)]
    r = Robot(rid, ((0.0, 0.0), (L, 0.0)), sigma=sigma, t_start=t0, noise=noise,  # type: ignore[arg-type]
              at_start=at_start, at_goal=at_goal, turn_speed=None)  # type: ignore[arg-type]
    return r, Trajectory(tuple(segs))


def test_pair_peaks_match_a_dense_grid_on_random_small_cases() -> None:
    rng = np.random.default_rng(7)
    for case in range(40):
        (ra, ta), (rb, tb) = _random_robot(rng, "a"), _random_robot(rng, "b")
        lo_a = float(rng.uniform(-1.0, 19.0))
        lo_b = float(rng.uniform(-1.0, 19.0))
        z = ConflictZone("a", "b", (lo_a, lo_a + float(rng.uniform(0.5, 3.0))), (lo_b, lo_b + float(rng.uniform(0.5, 3.0))))
        sc = Scenario((ra, rb), safety=Safety(p_eps=0.5))
        plan = solved(a=ta, b=tb)
        rep = check(sc, plan, {("a", "b"): [z]})
        got = rep.pairs[0].peak
        t_end = max(ta.arrival_time, tb.arrival_time)
        # the breakpoints too: a robot that leaves has its last chance at its arrival instant
        t = np.concatenate([
            np.linspace(-1.0, t_end + 1.0, 300001), [-5.0, t_end + 50.0],
            [g.t for g in ta.segments + tb.segments], [ta.arrival_time, tb.arrival_time],
        ])
        ref = dense_pair_max(sc, plan, z, t)
        # the search may find a higher point than the grid (between its nodes),
        # never a lower one; and the grid is fine enough to come within 1e-4
        assert got >= ref * (1 - 1e-9) - 1e-12, (case, got, ref)
        assert got <= ref * (1 + 1e-4) + 1e-9, (case, got, ref)
        # the reported instant gives the reported value
        at = dense_pair_max(sc, plan, z, np.array([rep.pairs[0].t_peak]))
        assert at == pytest.approx(got, rel=1e-9, abs=1e-12)


# --------------------------------------------------------------------------- plans that once crashed or took minutes


def test_round_off_arrival_speed_is_tolerated() -> None:
    # a plan's last segment brakes to -4.4e-16 m/s (round-off): the old checker
    # extended it backwards in time and built a grid "too big" for numpy
    dt = 1.0 + 2.2e-16
    stop = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 9.0), Segment(10.0, 19.0, 2.0, -2.0, dt))
    )
    assert stop.v_arrival < 0
    sc = Scenario((robot("a", 0.2, at_goal="stay"), robot("b", 0.2, 5.0)), safety=Safety(p_eps=0.01))
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, (15.0, 17.0))]}
    rep = check(sc, solved(a=stop, b=go(5.0)), zones)
    assert rep.ok, [v.message for v in rep.violations]


def _late(shift: float) -> tuple[Scenario, Plan, Zones]:
    sc = Scenario(
        (robot("a", 0.3, shift, at_start="present", at_goal="stay"), robot("b", 0.3, shift + 1.5, noise="distance")),
        obstacles=(KnownObstacle("a", (L + 1.0, L + 3.0), (0.0, 1e9)), KnownObstacle("b", (3.0, 4.0), (0.0, math.inf))),
        safety=Safety(p_eps=0.01),
    )
    return sc, solved(a=go_stop(shift), b=go(shift + 1.5)), {("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)]}


@pytest.mark.parametrize("shift", [86400.0, 1e6])
def test_cost_does_not_grow_with_time(shift: float) -> None:
    near = check(*_late(10.0))
    far = check(*_late(shift))
    # the same events in the same order, so about the same work (a 5 ms grid
    # would take 1e5 to 1e8 times more), and the same answers
    assert {k: v for k, v in far.checked.items() if k != "instants"} == {
        k: v for k, v in near.checked.items() if k != "instants"
    }
    assert far.checked["instants"] <= 2 * near.checked["instants"] < 50000
    assert far.pairs[0].peak == pytest.approx(near.pairs[0].peak, rel=1e-6)
    # (the peak's instant to round-off of positions at 1e6 s, flat at the top)
    assert far.pairs[0].t_peak == pytest.approx(near.pairs[0].t_peak + shift - 10.0, abs=1e-3)
    assert far.kinds == near.kinds


def test_extreme_values_do_not_crash() -> None:
    tiny_a = Trajectory((Segment(0.0, 0.0, 2.0, 5e-324, 10.0),))  # a subnormal acceleration
    cases: list[tuple[Robot, Trajectory, tuple[KnownObstacle, ...]]] = [
        (robot("r", 0.3, v_start=2.0), tiny_a, (KnownObstacle("r", (5.0, 6.0), (0.0, math.inf)),)),
        (robot("r", 0.3, 1e300, v_start=2.0), Trajectory((Segment(1e300, 0.0, 2.0, 0.0, 10.0),)),
         (KnownObstacle("r", (5.0, 6.0), (-1e308, 1e308)),)),
        (robot("r", 0.3, v_start=2.0), Trajectory((Segment(0.0, 0.0, 2.0, 0.0, 10.0),)),
         (KnownObstacle("r", (25.0, 1e308), (1e308, math.inf)), KnownObstacle("r", (-1e308, -1.0), (-1e308, 1e308)))),
        (robot("r", 1e10, v_start=2.0, noise="distance"), Trajectory((Segment(0.0, 0.0, 2.0, 0.0, 10.0),)),
         (KnownObstacle("r", (5.0, 6.0), (0.0, 1e9)),)),
    ]
    for r, traj, obs in cases:
        other = robot("o", 0.1, v_start=2.0)
        sc = Scenario((r, other), obstacles=obs, safety=Safety(p_eps=0.01))
        plan = solved(r=traj, o=Trajectory((Segment(0.0, 0.0, 2.0, 0.0, 10.0),)))
        rep = check(sc, plan, {("r", "o"): [ConflictZone("r", "o", ZONE, (15.0, 17.0))]})
        assert isinstance(rep, VerifyReport) and rep.checked["instants"] < 50000
