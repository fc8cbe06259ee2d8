"""plan_motion under speed limits along the path (docs/model.md section 5).

Cross-checks, each independent of the planner's phase-plane code:
- hand-computed arrivals (grid limits: v in [0, 3] m/s, a in [-3, 2] m/s^2;
  from rest 1.5 s and 2.25 m to 3 m/s; 3 -> 1 m/s: 2/3 s, 4/3 m braking,
  1 s, 2 m accelerating);
- free motion against numerical phase-plane integration (tests/reference/topp.py);
- one limit over the whole path against the planner without limits run
  with v_max lowered to it (a different code path: the closed forms);
- boxes and limits together against the time-discretised MILP
  (tests/reference/milp.py): never later, never infeasible when it finds a motion;
- every trajectory against the independent checker (tests/reference/feasibility.py)
  and against ``pvtplan.verify``'s own per-robot check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pvtplan.errors import Infeasible, InvalidInput
from pvtplan.model import Box, Limits, Robot, SpeedLimit, Trajectory
from pvtplan.single import min_time_free, plan_motion
from reference.feasibility import violations
from reference.instances import random_instance
from reference.milp import milp_min_arrival
from reference.topp import topp_free_arrival

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
Z = ((5.0, 10.0, 1.0),)  # a slow zone


def speeds_in_zone(traj: Trajectory, lo: float, hi: float) -> float:
    """Largest speed sampled while the robot is in [lo, hi]."""
    ts = np.linspace(traj.t_start, traj.arrival_time, 20001)
    p, v, _ = traj.at(ts)
    inside = (p >= lo) & (p <= hi)
    return float(v[inside].max())


# --------------------------------------------------------------------------
# hand-computed


def test_slow_zone_on_free_motion() -> None:
    # up to 3 m/s (1.5 s), cruise 2.25 -> 11/3 m (17/36 s), brake to 1 m/s by p = 5
    # (2/3 s), 5 m at 1 m/s, back up to 3 m/s (1 s, 2 m), the last 8 m (8/3 s)
    traj = plan_motion(20.0, LIM, speed_limits=Z)
    assert traj.arrival_time == pytest.approx(1.5 + 17 / 36 + 2 / 3 + 5 + 1 + 8 / 3, abs=1e-12)
    assert not violations(traj, 20.0, LIM, speed_limits=Z)
    assert speeds_in_zone(traj, 5.0, 10.0) <= 1.0 + 1e-9
    assert min_time_free(20.0, LIM, speed_limits=Z) == pytest.approx(traj.duration, abs=1e-12)


def test_slow_zone_just_before_the_goal() -> None:
    zone = ((17.0, 20.0, 1.0),)
    # cruise to 17 - 4/3 m (161/36 s after the 1.5 s ramp), brake (2/3 s), 3 m at 1 m/s
    leave = plan_motion(20.0, LIM, speed_limits=zone)
    assert leave.arrival_time == pytest.approx(1.5 + 161 / 36 + 2 / 3 + 3.0, abs=1e-12)
    assert leave.v_arrival == pytest.approx(1.0, abs=1e-12)
    # stopping from 1 m/s takes 1/3 s over the last 1/6 m
    stay = plan_motion(20.0, LIM, speed_limits=zone, at_goal="stay")
    assert stay.arrival_time == pytest.approx(1.5 + 161 / 36 + 2 / 3 + (3.0 - 1 / 6) + 1 / 3, abs=1e-12)
    assert stay.v_arrival == 0.0
    for traj in (leave, stay):
        assert not violations(traj, 20.0, LIM, v_goal=(0.0, traj.v_arrival), speed_limits=zone)


def test_slow_zone_with_a_box_inside() -> None:
    # in the zone at 1 m/s from t = 2.64 the robot is at p = 6.36 > 6 at t = 4,
    # inside (4, 6.5) x (6, 8); before (p(4) >= 8) is impossible, so after:
    # p(6.5) <= 6 at 1 m/s, 4 m to the zone's end, 1 s up to 3 m/s, 8 m at 3 m/s
    box = Box(4.0, 6.5, 6.0, 8.0)
    traj = plan_motion(20.0, LIM, [box], speed_limits=Z)
    assert traj.arrival_time == pytest.approx(10.5 + 1.0 + 8.0 / 3.0, abs=1e-9)
    assert traj.position(6.5) <= 6.0 + 1e-9
    assert not violations(traj, 20.0, LIM, [box], speed_limits=Z)


def test_limits_at_v_max_change_nothing() -> None:
    box = Box(5.0, 12.0, 20.0, 23.0)
    plain = plan_motion(70.0, LIM, [box])
    same = plan_motion(70.0, LIM, [box], speed_limits=[(10.0, 30.0, 3.0), (80.0, 90.0, 1.0)])
    assert same.segments == plain.segments


def test_speedlimit_objects_and_touching_pieces() -> None:
    a = plan_motion(20.0, LIM, speed_limits=[SpeedLimit(5.0, 7.0, 1.0), SpeedLimit(7.0, 10.0, 1.5)])
    b = plan_motion(20.0, LIM, speed_limits=[(5.0, 7.0, 1.0), (7.0, 10.0, 1.5)])
    assert a.segments == b.segments
    assert not violations(a, 20.0, LIM, speed_limits=[(5.0, 7.0, 1.0), (7.0, 10.0, 1.5)])


# --------------------------------------------------------------------------
# refusals


@pytest.mark.parametrize(
    "pieces, match",
    [
        ([(5.0, 10.0, 1.0), (8.0, 12.0, 1.0)], r"speed_limits\[1\].*sorted and disjoint"),
        ([(8.0, 12.0, 1.0), (5.0, 6.0, 1.0)], r"speed_limits\[1\].*sorted and disjoint"),
        ([(5.0, 10.0, 4.0)], r"speed_limits\[0\].v_max must lie in \(v_min, v_max\]"),
        ([(5.0, 10.0, 0.0)], r"speed_limits\[0\].v_max must lie in \(v_min, v_max\]"),
        ([(10.0, 5.0, 1.0)], r"speed_limits\[0\] must have p_lo < p_hi"),
        ([(5.0, float("nan"), 1.0)], r"speed_limits\[0\] must be finite"),
        ([(5.0, 10.0)], r"speed_limits\[0\] must be a SpeedLimit or \(p_lo, p_hi, v_max\)"),
    ],
)
def test_bad_speed_limits_are_refused(pieces: list[tuple[float, ...]], match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        plan_motion(20.0, LIM, speed_limits=pieces)


def test_speed_limits_need_v_min_zero() -> None:
    lim = Limits(0.5, 3.0, -3.0, 2.0)
    with pytest.raises(InvalidInput, match="speed_limits need v_min 0"):
        plan_motion(20.0, lim, v_start=0.5, speed_limits=Z)
    # a piece that limits nothing does not count
    plan_motion(20.0, lim, v_start=0.5, speed_limits=[(5.0, 10.0, 3.0)])


def test_start_and_goal_speeds_against_the_limits() -> None:
    # 3 m/s at p = 0 cannot brake to 1 m/s within 1 m: at most sqrt(1 + 2 * 3 * 1)
    with pytest.raises(Infeasible, match="start speed 3.0 m/s is above"):
        plan_motion(20.0, LIM, v_start=3.0, speed_limits=[(1.0, 5.0, 1.0)])
    traj = plan_motion(20.0, LIM, v_start=(0.0, 3.0), speed_limits=[(1.0, 5.0, 1.0)])
    assert traj.v_start == pytest.approx(math.sqrt(7.0), abs=1e-12)
    # an end speed above the limit at the goal
    with pytest.raises(Infeasible, match="goal speed unreachable.*under the speed limits"):
        plan_motion(20.0, LIM, v_goal=2.0, speed_limits=[(15.0, 20.0, 1.0)])


# --------------------------------------------------------------------------
# free motion against numerical phase-plane integration


def _pieces(rng: np.random.Generator, length: float, v_max: float, k: int) -> list[tuple[float, float, float]]:
    out: list[tuple[float, float, float]] = []
    p = float(rng.uniform(0.0, 0.2 * length))
    for _ in range(k):
        a = p + float(rng.uniform(0.0, 0.25 * length))
        b = a + float(rng.uniform(0.02, 0.25) * length)
        if b >= length:
            break
        out.append((round(a, 3), round(b, 3), round(float(rng.uniform(0.1, 1.0)) * v_max, 3)))
        p = b
    return out


@pytest.mark.parametrize("seed", range(60))
def test_free_motion_matches_numerical_integration(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lim = Limits(0.0, float(rng.uniform(1.0, 4.0)), -float(rng.uniform(0.5, 4.0)), float(rng.uniform(0.5, 4.0)))
    length = float(rng.uniform(2.0, 60.0))
    pieces = _pieces(rng, length, lim.v_max, int(rng.integers(1, 6)))
    v_start = tuple(sorted(rng.uniform(0.0, lim.v_max, 2))) if rng.random() < 0.5 else 0.0
    v_goal = None if rng.random() < 0.4 else tuple(sorted(rng.uniform(0.0, lim.v_max, 2)))
    ref = topp_free_arrival(length, lim, pieces, v_start, v_goal, n=100_000)  # type: ignore[arg-type]
    try:
        traj = plan_motion(length, lim, v_start=v_start, v_goal=v_goal, speed_limits=pieces)  # type: ignore[arg-type]
    except Infeasible:
        assert ref is None or _borderline(length, lim, pieces, v_start, v_goal), (length, lim, pieces, v_start, v_goal)
        return
    assert ref is not None, (length, lim, pieces, v_start, v_goal)
    # the reference is an upper bound converging as h^2: 1e-7 relative at this grid
    assert traj.arrival_time <= ref * (1 + 1e-12) and traj.arrival_time == pytest.approx(ref, rel=1e-6)
    assert not violations(traj, length, lim, v_start=v_start, v_goal=v_goal, speed_limits=pieces)  # type: ignore[arg-type]


def _borderline(length: float, lim: Limits, pieces: list[tuple[float, float, float]],
                v_start: object, v_goal: object) -> bool:
    """Infeasible within round-off: the reference on looser speed intervals fails too."""
    def widen(iv: object, d: float) -> object:
        if iv is None:
            return None
        lo, hi = (iv, iv) if isinstance(iv, float) else iv  # type: ignore[misc]
        return (max(lo - d, 0.0), min(hi + d, lim.v_max))
    return topp_free_arrival(length, lim, pieces, widen(v_start, -1e-6) or 0.0, widen(v_goal, -1e-6)) is None  # type: ignore[arg-type]


# --------------------------------------------------------------------------
# one limit over the whole path = a lower v_max (the closed-form planner)


@pytest.mark.parametrize("seed", range(120))
def test_whole_path_limit_equals_lower_v_max(seed: int) -> None:
    inst = random_instance(50_000 + seed, allow_v_min=False)
    lim = inst.limits
    v = round(0.7 * lim.v_max, 3)
    low = Limits(0.0, v, lim.a_min, lim.a_max)
    kw = inst.kwargs()

    def clip(iv: object) -> object:
        if iv is None or isinstance(iv, float):
            return iv if iv is None or iv <= v else None
        lo, hi = iv  # type: ignore[misc]
        return (lo, min(hi, v)) if lo <= v else None

    vs, vg = clip(kw["v_start"]), clip(kw["v_goal"])
    if vs is None or (kw["v_goal"] is not None and vg is None):
        pytest.skip("start or goal speed above the limit")
    kw.update(v_start=vs, v_goal=vg)
    try:
        plain: Trajectory | None = plan_motion(inst.length, low, inst.boxes, **kw)
    except Infeasible:
        plain = None
    try:
        limited: Trajectory | None = plan_motion(
            inst.length, lim, inst.boxes, speed_limits=[(0.0, inst.length, v)], **kw)
    except Infeasible:
        limited = None
    assert (plain is None) == (limited is None), str(inst)
    if plain is not None and limited is not None:
        assert limited.arrival_time == pytest.approx(plain.arrival_time, abs=1e-7), str(inst)
        assert not violations(limited, inst.length, lim, inst.boxes, speed_limits=[(0.0, inst.length, v)], **kw)


# --------------------------------------------------------------------------
# boxes and limits against the MILP


@st.composite
def limited_instances(draw: st.DrawFn) -> dict[str, object]:
    def f(lo: float, hi: float) -> float:
        return round(draw(st.floats(lo, hi, allow_nan=False)), 2)

    length = f(6.0, 14.0)
    lim = Limits(0.0, f(1.5, 3.0), -f(1.0, 3.0), f(1.0, 2.5))
    pieces: list[tuple[float, float, float]] = []
    p = f(0.0, 2.0)
    for _ in range(draw(st.integers(0, 5))):
        a = round(p + f(0.0, 3.0), 2)
        b = round(a + f(0.3, 3.0), 2)
        if b >= length:
            break
        pieces.append((a, b, f(0.3, lim.v_max)))
        p = b
    boxes = []
    for _ in range(draw(st.integers(0, 6))):
        t, q = f(-0.5, 8.0), f(-0.5, length)
        boxes.append(Box(t, round(t + f(0.3, 3.0), 2), q, round(q + f(0.3, 3.0), 2)))
    at_goal = draw(st.sampled_from(["leave", "leave", "stay"]))
    v_goal = draw(st.sampled_from([None, (0.0, 0.0)])) if at_goal == "leave" else None
    return {"length": length, "lim": lim, "pieces": pieces, "boxes": tuple(boxes), "v_goal": v_goal,
            "at_goal": at_goal}


def check_against_milp(inst: dict[str, object]) -> None:
    length, lim, pieces, boxes = inst["length"], inst["lim"], inst["pieces"], inst["boxes"]
    kw = {"v_goal": inst["v_goal"], "at_goal": inst["at_goal"], "speed_limits": pieces}
    try:
        traj: Trajectory | None = plan_motion(length, lim, boxes, **kw)  # type: ignore[arg-type]
    except Infeasible:
        traj = None
    # a horizon a little past the planner's arrival keeps the MILP small; any
    # earlier grid motion is still inside it, so the check stays one-sided
    t_max = None if traj is None else traj.arrival_time + 2.0
    ref = milp_min_arrival(length, lim, boxes, dt=0.2, t_max=t_max, **kw)  # type: ignore[arg-type]
    if ref.found:
        assert ref.arrival_time is not None
        assert not violations(ref.trajectory(), length, lim, boxes, tol=1e-5, **kw)  # type: ignore[arg-type]
        assert traj is not None, f"planner infeasible, MILP arrives at {ref.arrival_time}: {inst}"
        assert traj.arrival_time <= ref.arrival_time + 1e-6 * max(1.0, ref.arrival_time), inst
    if traj is not None:
        bad = violations(traj, length, lim, boxes, **kw)  # type: ignore[arg-type]
        assert not bad, f"{inst}: {bad}"


@settings(max_examples=8, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(limited_instances())
def test_limits_and_boxes_against_milp(inst: dict[str, object]) -> None:
    check_against_milp(inst)


@pytest.mark.slow
@settings(max_examples=200, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(limited_instances())
def test_limits_and_boxes_against_milp_slow(inst: dict[str, object]) -> None:
    check_against_milp(inst)


# --------------------------------------------------------------------------
# exactness and feasibility over many random instances


@settings(max_examples=300, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(limited_instances(), st.floats(0.0, 1e5), st.sampled_from([1e-2, 1.0, 30.0]))
def test_limited_trajectories_are_exact_and_feasible(inst: dict[str, object], t_start: float, scale: float) -> None:
    # the same instance scaled in length (speeds and accelerations with it) and shifted in time
    lim0: Limits = inst["lim"]  # type: ignore[assignment]
    lim = Limits(0.0, lim0.v_max * scale, lim0.a_min * scale, lim0.a_max * scale)
    length = float(inst["length"]) * scale  # type: ignore[arg-type]
    pieces = [(a * scale, b * scale, v * scale) for a, b, v in inst["pieces"]]  # type: ignore[attr-defined]
    boxes = [Box(b.t_lo + t_start, b.t_hi + t_start, b.p_lo * scale, b.p_hi * scale) for b in inst["boxes"]]  # type: ignore[attr-defined]
    kw = {"v_goal": inst["v_goal"], "at_goal": inst["at_goal"], "speed_limits": pieces, "t_start": t_start}
    try:
        traj = plan_motion(length, lim, boxes, **kw)  # type: ignore[arg-type]
    except Infeasible:
        return
    segs = traj.segments
    goal = (0.0, 0.0) if inst["at_goal"] == "stay" or inst["v_goal"] else (0.0, lim.v_max)
    assert goal[0] <= traj.v_arrival <= goal[1]
    assert traj.path_length == pytest.approx(length, rel=1e-9, abs=0.0)
    for a, b in zip(segs, segs[1:]):
        assert b.t == pytest.approx(a.t_end, rel=0.0, abs=1e-9)
        assert b.p == pytest.approx(a.p_end, rel=0.0, abs=1e-9 * length)
        assert b.v == pytest.approx(a.v_end, rel=0.0, abs=1e-9 * lim.v_max)
    assert not violations(traj, length, lim, boxes, tol=1e-7 * scale, **kw)  # type: ignore[arg-type]


# --------------------------------------------------------------------------
# a robot's own limits (turn speeds), checked by pvtplan.verify


def test_robot_turn_speeds_pass_verify() -> None:
    from pvtplan.verify.kinematics import check_robot

    robot = Robot("r", path=((0.0, 0.0), (20.0, 0.0), (20.0, 15.0), (35.0, 15.0)),
                  speed_limits=(SpeedLimit(30.0, 33.0, 0.8),))
    pieces = robot.effective_speed_limits
    assert len(pieces) == 3  # two turns and the robot's own stretch
    boxes = [Box(8.0, 12.0, 22.0, 26.0), Box(14.0, 18.0, 30.0, 40.0)]
    traj = plan_motion(robot.path_length, robot.limits, boxes, v_start=robot.v_start, v_goal=robot.goal_speed,
                       t_start=robot.t_start, at_goal=robot.at_goal, at_start=robot.at_start, speed_limits=pieces)
    assert traj.v_arrival == 0.0
    assert not check_robot(robot, traj, None, 1e-6)
    assert not violations(traj, robot.path_length, robot.limits, boxes, v_goal=(0.0, 0.0), at_goal="stay",
                          speed_limits=[(s.p_lo, s.p_hi, s.v_max) for s in pieces])


# --------------------------------------------------------------------------
# the VIP under limits itself


def test_phase_plane_extremes_reduce_to_the_closed_forms() -> None:
    # no limits: the one-parameter families must give the closed-form extremes
    from pvtplan.single.limited import Limited
    from pvtplan.single.profiles import Dyn, extremes

    rng = np.random.default_rng(0)
    for _ in range(60):
        lim = Limits(0.0, float(rng.uniform(1, 3)), -float(rng.uniform(0.5, 3)), float(rng.uniform(0.5, 3)))
        dyn = Dyn.of(lim)
        prof = Limited(dyn, (), 50.0)
        n = 100
        p_c = float(rng.uniform(0, 20))
        k_lo = rng.uniform(0, lim.v_max, n)
        k_hi = np.minimum(k_lo + rng.uniform(0, 1, n) * (rng.random(n) < 0.5), lim.v_max)
        dT = rng.uniform(0.05, 10, n)
        dP = np.minimum(rng.uniform(0, 1, n) * lim.v_max * dT, 50.0 - p_c)
        ref = extremes(dyn, k_lo, k_hi, dT, dP)
        with np.errstate(all="ignore"):
            got = prof._extremes(k_lo, k_hi, p_c, dT, dP)  # the families, not the fast path
        np.testing.assert_array_equal(got.ok, ref.ok)
        m = ref.ok
        for a, b in ((got.slowest, ref.slowest), (got.fastest, ref.fastest)):
            np.testing.assert_allclose(a.start[m], b.start[m], atol=1e-11)
            np.testing.assert_allclose(a.end[m], b.end[m], atol=1e-11)
            np.testing.assert_allclose(a.durations[m].sum(axis=1), dT[m], atol=1e-11)


def _reachable(v0: float, w: float, D: float, T: float, lim: Limits, pieces: list[tuple[float, float, float]]) -> bool:
    """w at distance D after exactly T from v0: T_min (numerically, topp) <= T <= T_max (closed form)."""
    A, B = lim.a_max, -lim.a_min
    if w * w > v0 * v0 + 2 * A * D or w * w < v0 * v0 - 2 * B * D:
        return False
    t_min = topp_free_arrival(D, lim, pieces, v_start=v0, v_goal=(w, w), n=3000)
    if t_min is None or t_min > T + 1e-6:
        return False
    if v0 * v0 / (2 * B) <= D - w * w / (2 * A):
        return True  # the lowest curve stops: any duration by waiting
    meet = (w * w - v0 * v0 + 2 * A * D) / (2 * (A + B))
    vm = math.sqrt(max(v0 * v0 - 2 * B * meet, 0.0))
    return 2 * meet / (v0 + vm) + 2 * (D - meet) / (vm + w) >= T - 1e-6


def test_extreme_end_speeds_match_brute_force() -> None:
    from pvtplan.single.limited import Limited
    from pvtplan.single.profiles import Dyn

    rng = np.random.default_rng(1)
    step = 0.05
    checked = 0
    for _ in range(8):
        lim = Limits(0.0, 3.0, -float(rng.uniform(1, 3)), float(rng.uniform(1, 3)))
        pieces, p = [], float(rng.uniform(0, 4))
        for _ in range(int(rng.integers(1, 4))):
            a = p + float(rng.uniform(0.5, 4))
            b = a + float(rng.uniform(0.5, 4))
            pieces.append((a, b, float(rng.uniform(0.5, 2.5))))
            p = b
        prof = Limited(Dyn.of(lim), [z for z in pieces if z[1] < 30.0], 30.0)
        p_c, D = float(rng.uniform(0, 3)), float(rng.uniform(2, 12))
        T = float(rng.uniform(D / 3, D / 0.7))
        cap = math.sqrt(float(prof.G.x_at(np.array([p_c]))[0]))
        k_lo = float(rng.uniform(0, cap))
        k_hi = min(k_lo + float(rng.uniform(0, 1)), cap)
        e = prof.extremes(np.array([k_lo]), np.array([k_hi]), p_c, np.array([T]), np.array([D]))
        rel = [(a - p_c, b - p_c, v) for a, b, v in pieces]
        # zones beyond p_c + D still cap the end speed: the robot must brake for them later
        w_cap = min([9.0] + [v * v - 2 * lim.a_min * max(a - (p_c + D), 0) for a, b, v in pieces if b >= p_c + D])
        v0s = np.linspace(k_lo, k_hi, 7) if k_hi > k_lo else np.array([k_lo])
        reach = [w for w in np.arange(0.0, 3.0 + 1e-9, step)
                 if w * w <= w_cap + 1e-9 and any(_reachable(float(v0), float(w), D, T, lim, rel) for v0 in v0s)]
        assert bool(e.ok[0]) == bool(reach), (pieces, p_c, D, T, k_lo, k_hi, reach)
        if reach:
            checked += 1
            # every grid speed found lies in [slowest end, fastest end], and both ends are near one found
            assert e.slowest.end[0] - 1e-6 <= min(reach) <= e.slowest.end[0] + step
            assert e.fastest.end[0] - step <= max(reach) <= e.fastest.end[0] + 1e-6
    assert checked >= 4
