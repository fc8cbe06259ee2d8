"""Core data: Trajectory evaluation and its before/after conventions."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pvtplan import InvalidInput, Segment, Trajectory


def test_at_matches_segment_ends_and_is_vectorised() -> None:
    tr = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.5), Segment(1.5, 2.25, 3.0, 0.0, 2.0)))
    p, v, a = tr.at(np.array([0.0, 0.75, 1.5, 2.5, 3.5]))
    assert p == pytest.approx([0.0, 0.5625, 2.25, 5.25, 8.25])
    assert v == pytest.approx([0.0, 1.5, 3.0, 3.0, 3.0])
    assert tr.arrival_time == 3.5 and tr.path_length == pytest.approx(8.25)
    assert tr.at(2.0)[0].shape == ()


def test_before_start_and_after_arrival() -> None:
    waits = Trajectory((Segment(1.0, 0.0, 0.0, 1.0, 2.0),))
    moves = Trajectory((Segment(1.0, 0.0, 1.0, -0.5, 2.0),))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no inf * 0 anywhere
        # clamped (docs/model.md section 2): at rest at p = 0 before the start,
        # at rest at p = L after the arrival, whatever the speeds at the ends
        p, v, a = waits.at([-math.inf, 0.0, 3.0, 5.0, math.inf])
        assert list(p) == [0.0, 0.0, 2.0, 2.0, 2.0]
        assert list(v) == [0.0, 0.0, 2.0, 0.0, 0.0] and list(a) == [0.0, 0.0, 1.0, 0.0, 0.0]
        p, v, _ = moves.at([-math.inf, 0.0, 1.0, 3.0, math.inf])
        assert list(p) == [0.0, 0.0, 0.0, 1.0, 1.0]
        assert list(v) == [0.0, 0.0, 1.0, 0.0, 0.0]


def test_empty_trajectory_is_rejected() -> None:
    with pytest.raises(InvalidInput, match="at least one segment"):
        Trajectory(())


# --------------------------------------------------------------------------
# one-line reprs: a plan holds dozens of segments per robot


def _many_segments(n: int, t0: float = 0.0) -> Trajectory:
    segs, t, p = [], t0, 0.0
    for _ in range(n):
        segs.append(Segment(t, p, 1.0, 0.0, 0.5))
        t, p = t + 0.5, p + 0.5
    return Trajectory(tuple(segs))


def test_trajectory_repr_is_one_short_line() -> None:
    tr = _many_segments(200, t0=2.0)
    r = repr(tr)
    assert "\n" not in r and len(r) < 120 and "Segment" not in r
    assert r.startswith("Trajectory(") and f"segments={len(tr.segments)}" in r
    assert f"arrival_time={tr.arrival_time:.6g}" in r and f"path_length={tr.path_length:.6g}" in r


def test_plan_and_scenario_reprs_name_what_a_reader_looks_for() -> None:
    from pvtplan.model import Plan, Robot, Safety, Scenario

    trajs = {f"r{k}": _many_segments(50 + k) for k in range(8)}
    plan = Plan("fig1", "pcbs", "solved", trajs)
    r = repr(plan)
    assert "\n" not in r and len(r) < 120 and "Segment" not in r
    assert r == f"Plan(scenario='fig1', method='pcbs', status='solved', robots=8, makespan={plan.makespan:.6g})"
    failed = Plan("fig1", "prior", "infeasible", reason="robot 'r3': no collision-free motion reaches the goal " * 3)
    r = repr(failed)
    assert "status='infeasible'" in r and "robots=0" in r and "makespan" not in r
    assert "reason=\"robot 'r3': no collision-free" in r and r.endswith('...")') and len(r) < 160  # cut short

    robots = tuple(Robot(f"r{k}", ((0.0, k), (70.0, k))) for k in range(30))
    sc = Scenario(robots, safety=Safety(p_eps=0.05, cover="tight"), horizon=40.0, name="lanes")
    r = repr(sc)
    assert "\n" not in r and len(r) < 140 and "Robot(" not in r
    for part in ("name='lanes'", "robots=30", "obstacles=0", "p_eps=0.05", "cover='tight'", "horizon=40"):
        assert part in r


# --------------------------------------------------------------------------
# speed limits and turn speeds (docs/model.md, section 5)

from pvtplan.model import Limits, Robot, SpeedLimit  # noqa: E402


def _limits(robot: Robot) -> list[tuple[float, float, float]]:
    return [(round(s.p_lo, 9), round(s.p_hi, 9), s.v_max) for s in robot.effective_speed_limits]


def test_turn_speed_on_an_l_shaped_path() -> None:
    r = Robot("l", ((0, 0), (10, 0), (10, 10)))  # 2 m long: 1 m either side of the corner
    assert _limits(r) == [(9.0, 11.0, 1.0)]
    assert _limits(Robot("l", ((0, 0), (10, 0), (10, 0), (10, 10)))) == [(9.0, 11.0, 1.0)]  # a repeated point is no vertex
    assert _limits(Robot("l", ((0, 0), (10, 0), (10, 10)), length=4.0, turn_speed=0.5)) == [(8.0, 12.0, 0.5)]


def test_turn_speed_on_a_path_that_turns_back() -> None:
    assert _limits(Robot("u", ((0, 0), (10, 0), (0, 0)))) == [(9.0, 11.0, 1.0)]  # 180 degrees


def test_turn_speed_near_the_ends_is_cut_to_the_path() -> None:
    assert _limits(Robot("s", ((0, 0), (0.5, 0), (0.5, 10)))) == [(0.0, 1.5, 1.0)]
    assert _limits(Robot("g", ((0, 0), (10, 0), (10, 0.3)))) == [(9.0, 10.3, 1.0)]


def test_turn_angle_threshold_and_switching_off() -> None:
    c, s = math.cos(math.radians(20)), math.sin(math.radians(20))
    bend = ((0.0, 0.0), (10.0, 0.0), (10 + 10 * c, 10 * s))  # turns by 20 degrees
    assert _limits(Robot("b", bend)) == []
    assert _limits(Robot("b", bend, turn_angle=19.0)) == [(9.0, 11.0, 1.0)]
    assert _limits(Robot("b", bend, turn_angle=20.5)) == []
    corner = ((0, 0), (10, 0), (10, 10))
    assert _limits(Robot("c", corner, turn_speed=None)) == []
    assert _limits(Robot("c", corner, turn_speed=3.0)) == []  # not below v_max: no limit
    assert _limits(Robot("c", corner, turn_speed=5.0)) == []


def test_close_turns_join_and_the_lowest_limit_wins() -> None:
    zigzag = Robot("z", ((0, 0), (10, 0), (10, 1), (20, 1)))  # corners at 10 and 11
    assert _limits(zigzag) == [(9.0, 12.0, 1.0)]
    mixed = Robot("m", ((0, 0), (10, 0), (10, 10)), speed_limits=(SpeedLimit(8, 15, 2.0), SpeedLimit(15, 18, 0.5)))
    assert _limits(mixed) == [(8.0, 9.0, 2.0), (9.0, 11.0, 1.0), (11.0, 15.0, 2.0), (15.0, 18.0, 0.5)]
    slower = Robot("s", ((0, 0), (10, 0), (10, 10)), speed_limits=(SpeedLimit(5, 15, 0.5),))
    assert _limits(slower) == [(5.0, 15.0, 0.5)]
    at_v_max = Robot("v", ((0, 0), (70, 0)), speed_limits=(SpeedLimit(5, 15, 3.0), SpeedLimit(60, 80, 2.0)))
    assert _limits(at_v_max) == [(60.0, 70.0, 2.0)]  # v_max itself is no limit; the end is cut to L


def _lowest_by_definition(robot: Robot, p: float) -> float:
    """v_max(p) straight from docs/model.md, with the vertices from geometry.turns."""
    from pvtplan.geometry import turns

    v = robot.limits.v_max
    for sl in robot.speed_limits:
        if sl.p_lo <= p <= sl.p_hi:
            v = min(v, sl.v_max)
    if robot.turn_speed is not None:
        for s, angle in turns(robot.path):
            if angle > robot.turn_angle and abs(p - s) <= robot.length / 2:
                v = min(v, robot.turn_speed)
    return v


def test_effective_limits_match_the_definition_on_random_paths() -> None:
    rng = np.random.default_rng(7)
    for case in range(300):
        pts = np.cumsum(rng.uniform(-4, 4, size=(int(rng.integers(2, 7)), 2)), axis=0)
        length = float(rng.uniform(0.5, 4))
        try:
            base = Robot("r", tuple(map(tuple, pts)), length=length)
        except Exception:
            continue
        L = base.path_length
        cuts = np.sort(rng.uniform(-1, L + 1, size=4))
        user = tuple(SpeedLimit(float(a), float(b), float(rng.uniform(0.2, 3)))
                     for a, b in ((cuts[0], cuts[1]), (cuts[2], cuts[3])) if b > 0 and a < L and b > a)
        robot = Robot("r", base.path, length=length, speed_limits=user,
                      turn_speed=float(rng.choice([0.5, 1.0, 2.5])), turn_angle=float(rng.uniform(0, 90)))
        pieces = robot.effective_speed_limits
        assert all(a.p_hi <= b.p_lo for a, b in zip(pieces, pieces[1:])), pieces  # sorted, disjoint
        assert all(0.0 <= s.p_lo < s.p_hi <= L and s.v_max < robot.limits.v_max for s in pieces)
        edges = {0.0, L} | {x for s in pieces for x in (s.p_lo, s.p_hi)}
        for p in rng.uniform(0, L, size=60):
            if min(abs(p - e) for e in edges) < 1e-7:
                continue
            got = min((s.v_max for s in pieces if s.p_lo < p < s.p_hi), default=robot.limits.v_max)
            assert got == _lowest_by_definition(robot, float(p)), (case, p, pieces)


def test_goal_speed_follows_presence() -> None:
    assert Robot("s", ((0, 0), (9, 0))).goal_speed == (0.0, 0.0)
    assert Robot("l", ((0, 0), (9, 0)), at_goal="leave").goal_speed is None
    assert Robot("l", ((0, 0), (9, 0)), at_goal="leave", v_goal=(1.0, 2.0)).goal_speed == (1.0, 2.0)
    assert Robot("s", ((0, 0), (9, 0)), v_goal=(0.0, 2.0)).goal_speed == (0.0, 0.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(at_start="here"), "robot 'r': at_start must be one of ('present', 'absent', 'station'), got 'here'"),
        (dict(at_goal="park"), "robot 'r': at_goal must be one of ('stay', 'leave'), got 'park'"),
        (dict(noise="odometry"), "robot 'r': noise must be one of ('time', 'distance'), got 'odometry'"),
        (dict(v_goal=(1.0, 2.0)), "robot 'r': v_goal must be 0 with at_goal 'stay'"),
        (dict(limits=Limits(v_min=0.5), v_start=(1.0, 1.0)), "robot 'r': at_goal 'stay' needs v_min 0"),
        (dict(speed_limits=(SpeedLimit(1, 5, 4.0),)), "robot 'r': speed_limits[0].v_max must lie in (v_min, v_max]"),
        (dict(speed_limits=(SpeedLimit(1, 5, 1.0), SpeedLimit(4, 6, 2.0))),
         "robot 'r': speed_limits[0] [1.0, 5.0] and speed_limits[1] [4.0, 6.0] overlap"),
        (dict(speed_limits=(SpeedLimit(20, 30, 1.0),)), "robot 'r': speed_limits[0].p [20, 30] lies outside the path [0, 10] m"),
        (dict(speed_limits=((1, 2, 1.0),)), "robot 'r': speed_limits[0] must be a SpeedLimit, got tuple"),
        (dict(turn_speed=0.0), "robot 'r': turn_speed must be > v_min (0.0), got 0.0"),
        (dict(turn_speed=math.nan), "robot 'r': turn_speed must be finite"),
        (dict(turn_angle=200.0), "robot 'r': turn_angle must be in [0, 180) degrees, got 200.0"),
        (dict(path=((0.0, 0.0), (1e308, 0.0), (-1e308, 0.0))), "robot 'r': path length overflows"),
        (dict(path=((0, 0), (10**400, 0))), "robot 'r': path must be a sequence of finite (x, y) points"),
        (dict(id="x" * 500), "robot 'xxxxx"),
    ],
)
def test_robot_messages_name_robot_and_field(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"id": "r", "path": ((0.0, 0.0), (10.0, 0.0))}
    args.update(kwargs)
    if "id" in kwargs:
        args["at_goal"] = "park"
    with pytest.raises(InvalidInput) as info:
        Robot(**args)  # type: ignore[arg-type]
    assert str(info.value).startswith(message), str(info.value)
    assert len(str(info.value)) < 200


def test_speed_limit_messages() -> None:
    with pytest.raises(InvalidInput, match=r"speed limit p must have lo < hi, got \[5.0, 5.0\]"):
        SpeedLimit(5, 5, 1.0)
    with pytest.raises(InvalidInput, match="speed limit v_max must be > 0, got -1.0"):
        SpeedLimit(1, 5, -1.0)


# --------------------------------------------------------------------------
# obstacles: closed until further notice, world-frame areas


def test_known_and_world_obstacles() -> None:
    from pvtplan.model import KnownObstacle, Scenario, WorldObstacle

    ob = KnownObstacle("r", (1, 2), (3, math.inf))
    assert ob.t == (3.0, math.inf) and ob.box().t_hi == math.inf
    for bad, msg in [(dict(t=(math.inf, 5)), "must start at a finite time"), (dict(t=(5, 3)), "lo <= hi"),
                     (dict(p=(2, 1)), "p must have lo <= hi"), (dict(p=(1, math.inf)), "p must be finite"),
                     (dict(t=(1, 2, 3)), "t must be a [t0, t1] pair"), (dict(world=-1), "world must be an index")]:
        args: dict[str, object] = {"robot": "r", "p": (1, 2), "t": (3, 4), **bad}
        with pytest.raises(InvalidInput, match=msg.replace("[", r"\[")):
            KnownObstacle(**args)  # type: ignore[arg-type]
    area = WorldObstacle(((0, 0), (1, 0), (1, 1), (0, 0)), (0, math.inf))
    assert area.polygon == ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0))  # the closing point dropped
    with pytest.raises(InvalidInput, match="polygon needs at least 3 points, got 2"):
        WorldObstacle(((0, 0), (1, 0), (0, 0)), (0, 1))
    robot = Robot("r", ((0.0, 0.0), (10.0, 0.0)))
    with pytest.raises(InvalidInput, match="obstacles\\[0\\]: world 0 names no world obstacle"):
        Scenario((robot,), obstacles=(KnownObstacle("r", (1, 2), (0, 1), world=0),))
    sc = Scenario((robot,), obstacles=(KnownObstacle("r", (1, 2), (0, 1), world=0),), world_obstacles=(area,))
    assert sc.world_obstacles == (area,)
