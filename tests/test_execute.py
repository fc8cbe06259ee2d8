"""Executing plans on a real floor (pvtplan.execute): footprints, the dependency
graph, the closed loop with and without the supervisor, faults, deadlocks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from shapely.geometry import Polygon

from pvtplan.coordinate import plan
from pvtplan.errors import InvalidInput
from pvtplan.execute import (Stop, Track, default_margin, dependency_graph, execute_plan, explicit_graph,
                             parse_fault, plan_tracks)
from pvtplan.execute.footprints import Paths, overlap
from pvtplan.geometry import footprint, points_at, scenario_zones, tangent_at
from pvtplan.io import load_scenario
from pvtplan.model import Limits, Plan, Robot, Scenario, Segment, Trajectory
from pvtplan.scenarios import grid, random_crossings
from pvtplan.single import plan_motion

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# --------------------------------------------------------------------------- footprints


def _rect(c: np.ndarray, u: np.ndarray, hl: float, hw: float) -> Polygon:
    n = np.array([-u[1], u[0]])
    return Polygon([c - hl * u - hw * n, c + hl * u - hw * n, c + hl * u + hw * n, c - hl * u + hw * n])


def test_overlap_agrees_with_shapely_on_random_rectangles() -> None:
    rng = np.random.default_rng(7)
    n = 4000
    ca, cb = rng.uniform(-3, 3, (n, 2)), rng.uniform(-3, 3, (n, 2))
    ta, tb = rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 2 * math.pi, n)
    ua, ub = np.c_[np.cos(ta), np.sin(ta)], np.c_[np.cos(tb), np.sin(tb)]
    la, wa, lb, wb = (rng.uniform(0.2, 2.0, n) for _ in range(4))
    got = overlap(ca, ua, la, wa, cb, ub, lb, wb)
    agree = 0
    for k in range(n):
        pa, pb = _rect(ca[k], ua[k], la[k], wa[k]), _rect(cb[k], ub[k], lb[k], wb[k])
        inter = pa.intersection(pb).area
        if 1e-9 < inter or pa.distance(pb) > 1e-9:  # skip the touching borderline
            assert got[k] == (inter > 1e-9), k
            agree += 1
    assert agree > 0.99 * n
    assert 0.2 * n < got.sum() < 0.8 * n  # both answers occur


def test_touching_rectangles_do_not_overlap() -> None:
    c0, c1 = np.array([[0.0, 0.0]]), np.array([[2.0, 0.0]])
    u = np.array([[1.0, 0.0]])
    assert not overlap(c0, u, 1.0, 0.5, c1, u, 1.0, 0.5)[0]
    assert overlap(c0, u, 1.0, 0.5, c1 - [[1e-6, 0.0]], u, 1.0, 0.5)[0]


def test_poses_agree_with_geometry_inside_and_beyond_the_path() -> None:
    robots = [Robot("a", ((0, 0), (10, 0), (10, 5), (3, 9))), Robot("b", ((5, -5), (5, 5))),
              Robot("c", ((0, 0), (0, 0), (4, 3), (8, 0)))]
    paths = Paths.of(robots)
    rng = np.random.default_rng(1)
    s = np.stack([rng.uniform(-3, r.path_length + 3, 200) for r in robots], axis=1)
    pts, u = paths.poses(s)
    for j, r in enumerate(robots):
        np.testing.assert_allclose(pts[:, j], points_at(r.path, s[:, j]), atol=1e-9)
        for k in range(0, 200, 17):
            np.testing.assert_allclose(u[k, j], tangent_at(r.path, float(s[k, j])), atol=1e-12)


# --------------------------------------------------------------------------- the dependency graph


def _first_in_zone_by_sampling(tr: Track, lo: float, hi: float, times: np.ndarray) -> tuple[float, float] | None:
    """Occupancy of (lo, hi) read off a dense grid of planned positions (and presence)."""
    p = tr.offset + tr.traj.position(times)
    exists = (times >= tr.exists_from) & (times <= tr.exists_until)
    inside = (p > lo + 1e-6) & (p < hi - 1e-6) & exists
    if not inside.any():
        return None
    idx = np.flatnonzero(inside)
    return float(times[idx[0]]), float(times[idx[-1]])


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_orders_agree_with_a_dense_reading_of_the_plan(method: str) -> None:
    solved = 0
    for seed in range(12):
        sc = random_crossings(6, seed, sigmas=(0.0, 0.1))
        pl = plan(sc, method, time_limit=20)
        if not pl.solved:  # dense random crossings: prioritized planning fails on some
            continue
        solved += 1
        g = dependency_graph(sc, pl)
        tracks = plan_tracks(sc, pl)
        times = np.arange(-1.0, pl.makespan + 1.0, 1e-3)
        seen = 0
        for k, z in enumerate(g.zones):
            oa = _first_in_zone_by_sampling(tracks[z.a], *z.zone_a, times)
            ob = _first_in_zone_by_sampling(tracks[z.b], *z.zone_b, times)
            got = g.order(k)
            if oa is None or ob is None:
                assert got is None
                continue
            seen += 1
            # who is inside first also leaves first: the plans never overlap in a zone
            first = z.a if oa[0] < ob[0] else z.b
            assert got is not None and got[0] == first, (seed, k, oa, ob, got)
            assert max(oa[0], ob[0]) >= min(oa[1], ob[1]) - 2e-3
        assert seen > 0
        assert g.warnings == ()
        assert g.cycle() is None
        for d in g.dependencies:
            assert d.t_release <= d.t_entry + 1e-6
            assert d.stop == pytest.approx(d.entry - g.margins[d.follower])
    assert solved >= 6


def _twice_crossing() -> tuple[Scenario, list[int]]:
    """'a' drives east along y = 0; 'b' crosses it at x = 40 going south, then at
    x = 20 going north: the two zones come in opposite orders on their paths."""
    a = Robot("a", ((0.0, 0.0), (60.0, 0.0)))
    b = Robot("b", ((40.0, 10.0), (40.0, -10.0), (20.0, -10.0), (20.0, 10.0)))
    sc = Scenario((a, b), name="twice")
    zones = scenario_zones(sc)[("a", "b")]
    at20 = [k for k, z in enumerate(zones) if z.zone_a[0] < 30]
    at40 = [k for k, z in enumerate(zones) if z.zone_a[0] > 30]
    return sc, [at20[0], at40[0]]


def test_a_cyclic_order_is_found_and_deadlocks() -> None:
    sc, (k20, k40) = _twice_crossing()
    zones = scenario_zones(sc)[("a", "b")]
    # a waits for b at x = 20, b waits for a at x = 40: each stops before the
    # zone the other will only reach after passing its own
    bad = explicit_graph(sc, zones, [(k20, "b"), (k40, "a")])
    cyc = bad.cycle()
    assert cyc is not None and {r for r, _ in cyc} == {"a", "b"}
    good = explicit_graph(sc, zones, [(k20, "a"), (k40, "a")])
    assert good.cycle() is None
    alone = {r.id: plan_motion(r.path_length, r.limits, v_goal=(0.0, 0.0)) for r in sc.robots}
    pl = Plan("twice", "independent", "solved", alone)
    rep = execute_plan(sc, pl, runs=20, graph=bad, seed=0)
    assert rep.n_deadlocks == 20 and rep.n_collisions == 0
    rep = execute_plan(sc, pl, runs=20, graph=good, seed=0)
    assert rep.n_deadlocks == 0 and rep.n_collisions == 0 and rep.n_unfinished == 0


def test_a_parked_leader_inside_the_zone_is_bad_input() -> None:
    a = Robot("a", ((0.0, 0.0), (30.0, 0.0)))  # parks at (30, 0), on b's path
    b = Robot("b", ((30.0, -20.0), (30.0, 20.0)))
    sc = Scenario((a, b), name="park")
    ta = plan_motion(30.0, a.limits, v_goal=(0.0, 0.0))
    tb = plan_motion(40.0, b.limits, v_goal=(0.0, 0.0), t_start=30.0)  # b comes after a parked
    with pytest.raises(InvalidInput, match="parks inside it"):
        dependency_graph(sc, Plan("park", "x", "solved", {"a": ta, "b": tb}))


def test_default_margin_grows_with_the_noise() -> None:
    quiet = Robot("q", ((0, 0), (10, 0)))
    noisy = Robot("n", ((0, 0), (10, 0)), sigma=0.3, noise="time")
    assert default_margin(quiet) == pytest.approx(0.25)
    # 4 standard deviations of the drift over a stop from 3 m/s at 3 m/s^2 (1 s)
    assert default_margin(noisy) == pytest.approx(0.25 + 4 * 0.3 * 1.0)


# --------------------------------------------------------------------------- the closed loop


@pytest.fixture(scope="module")
def fig1() -> tuple[Scenario, Plan]:
    sc = grid(4, sigma=0.1, zones="paper", name="fig1")
    pl = plan(sc, "pcbs")
    assert pl.solved
    return sc, pl


def test_without_faults_or_supervisor_the_timetable_is_kept_exactly() -> None:
    sc = grid(3, sigma=0.0, zones="paper")
    pl = plan(sc, "pcbs")
    rep = execute_plan(sc, pl, runs=5, supervisor=False, trace_runs=1)
    np.testing.assert_allclose(rep.makespan, pl.makespan, rtol=0, atol=1e-9)
    for j, rid in enumerate(sc.ids):
        np.testing.assert_allclose(rep.arrival[:, j], pl.trajectories[rid].arrival_time, atol=1e-9)
    assert rep.trace is not None
    for j, rid in enumerate(sc.ids):
        live = rep.trace.exists[:, 0, j] & (rep.trace.times < pl.trajectories[rid].arrival_time)
        np.testing.assert_allclose(rep.trace.s[live, 0, j], pl.trajectories[rid].position(rep.trace.times[live]),
                                   atol=1e-9)
    assert rep.n_collisions == 0 and rep.waiting.sum() == 0


@pytest.mark.parametrize("noise", ["distance", "time"])
def test_open_loop_positions_follow_the_noise_model(noise: str) -> None:
    """Without faults and supervisor the executed position is p(t) + sigma W(tau(t))
    (docs/model.md section 3): standardised, it must be N(0, 1) (a KS test)."""
    r = Robot("r", ((0.0, 0.0), (70.0, 0.0)), sigma=0.3, noise=noise, at_goal="leave", at_start="absent",
              turn_speed=None)
    traj = plan_motion(70.0, r.limits, v_start=(1.0, 1.0))  # never at rest: both clocks run all the way
    sc = Scenario((r,), name="one")
    rep = execute_plan(sc, Plan("one", "x", "solved", {"r": traj}), runs=3000, supervisor=False, trace_runs=3000,
                       seed=3)
    assert rep.trace is not None
    times = rep.trace.times
    for t_check in (4.0, 12.0):
        k = int(np.argmin(np.abs(times - t_check)))
        p = float(traj.position(times[k]))
        tau = p if noise == "distance" else times[k] - traj.t_start
        z = (rep.trace.s[k, :, 0] - p) / (r.sigma * math.sqrt(tau))
        assert stats.kstest(z, "norm").pvalue > 1e-3, (t_check, z.mean(), z.std())
        assert abs(z.std() - 1.0) < 0.06


def _zone_overlaps(rep_trace: object, g: object) -> int:
    """Runs in which some follower and its leader are inside their zone intervals at once."""
    tr = rep_trace
    idx = {rid: k for k, rid in enumerate(tr.ids)}  # type: ignore[attr-defined]
    bad = np.zeros(tr.s.shape[1], dtype=bool)  # type: ignore[attr-defined]
    for d in g.dependencies:  # type: ignore[attr-defined]
        if d.kind != "crossing":
            continue
        z = g.zones[d.zone]  # type: ignore[attr-defined]
        (f0, f1), (l0, l1) = z.zone_of(d.follower), z.zone_of(d.leader)
        sf, sl = tr.s[:, :, idx[d.follower]], tr.s[:, :, idx[d.leader]]  # type: ignore[attr-defined]
        ex = tr.exists[:, :, idx[d.follower]] & tr.exists[:, :, idx[d.leader]]  # type: ignore[attr-defined]
        bad |= ((sf > f0 + 1e-6) & (sf < f1 - 1e-6) & (sl > l0 + 1e-6) & (sl < l1 - 1e-6) & ex).any(axis=0)
    return int(bad.sum())


def test_a_robot_stopped_for_10_s_collides_open_loop_and_not_with_the_supervisor(fig1: tuple[Scenario, Plan]) -> None:
    sc, pl = fig1
    faults = [parse_fault("stop:*:*:10")]
    g = dependency_graph(sc, pl)
    open_loop = execute_plan(sc, pl, runs=300, faults=faults, supervisor=False, seed=2, trace_runs=300)
    closed = execute_plan(sc, pl, runs=300, faults=faults, supervisor=True, seed=2, trace_runs=300)
    assert open_loop.n_collisions > 10
    assert _zone_overlaps(open_loop.trace, g) > 10
    assert closed.n_collisions == 0 and closed.n_deadlocks == 0 and closed.n_unfinished == 0
    assert _zone_overlaps(closed.trace, g) == 0
    assert closed.waiting.sum() > 0
    # the supervisor pays for safety in time, never in more than the fault plus a few seconds
    assert np.median(closed.makespan) >= np.median(open_loop.makespan) - 1e-9
    assert np.nanmax(closed.makespan) < pl.makespan + 10.0 + 15.0


EXAMPLE_FILES = sorted(p.name for p in EXAMPLES.glob("*.yaml"))


@pytest.mark.parametrize("name", EXAMPLE_FILES)
def test_the_supervisor_keeps_every_example_safe_under_a_long_stop(name: str) -> None:
    sc = load_scenario(EXAMPLES / name)
    pl = plan(sc, "pcbs", time_limit=30)
    if not pl.solved:
        pl = plan(sc, "prior", time_limit=30)
    if not pl.solved:  # nothing to execute: the planners' business, said out loud
        pytest.xfail(f"neither planner solves {name}: {pl.reason}")
    closed = execute_plan(sc, pl, runs=150, faults=[parse_fault("stop:*:*:10")], seed=5)
    assert closed.n_collisions == 0, closed.collisions[:3]
    assert closed.n_deadlocks == 0 and closed.n_unfinished == 0
    if not any(math.isinf(ob.t[1]) for ob in sc.obstacles):
        assert closed.n_blocked == 0


def test_a_robot_too_late_for_a_closure_waits_until_it_opens() -> None:
    from pvtplan.model import KnownObstacle

    r = Robot("r", ((0.0, 0.0), (70.0, 0.0)))
    closed = KnownObstacle("r", (30.0, 35.0), (14.0, 25.0))
    sc = Scenario((r,), obstacles=(closed,), name="late")
    traj = plan_motion(70.0, r.limits, obstacles=[closed.box()], v_goal=(0.0, 0.0))
    assert float(traj.position(14.0)) >= 35.0  # planned to pass before it closes
    pl = Plan("late", "x", "solved", {"r": traj})
    late = [Stop("r", 5.0, 4.0)]  # then it cannot reach 35 m by 14 s
    held = execute_plan(sc, pl, runs=3, faults=late, trace_runs=3)
    free = execute_plan(sc, pl, runs=3, faults=late, supervisor=False)
    assert held.n_intrusions == 0 and free.n_intrusions == 3
    assert held.trace is not None
    inside = (held.trace.times > 14.0) & (held.trace.times < 25.0)
    assert held.trace.s[inside, :, 0].max() <= 30.0
    assert np.all(held.arrival[:, 0] > 25.0) and held.n_deadlocks == 0
    # a closure that never opens leaves the late robot blocked, reported apart from deadlocks
    forever = KnownObstacle("r", (30.0, 35.0), (14.0, math.inf))
    sc2 = Scenario((r,), obstacles=(forever,), name="shut")
    shut = execute_plan(sc2, pl, runs=3, faults=late)
    assert shut.n_blocked == 3 and shut.n_deadlocks == 0 and shut.n_intrusions == 0


def test_kinematics_of_executed_motions_stay_within_the_limits(fig1: tuple[Scenario, Plan]) -> None:
    sc, pl = fig1
    faults = [parse_fault("stop:*:*:6"), parse_fault("random:0.05:1-3"), parse_fault("slow:*:*:8:0.3")]
    rep = execute_plan(sc, pl, runs=60, faults=faults, seed=4, trace_runs=60)
    tr = rep.trace
    assert tr is not None
    both = tr.exists[1:] & tr.exists[:-1]
    acc = np.diff(tr.v, axis=0) / rep.dt
    lim = sc.robots[0].limits
    assert acc[both].min() >= lim.a_min - 1e-9 and acc[both].max() <= lim.a_max + 1e-9
    assert tr.v.min() >= 0.0 and tr.v.max() <= lim.v_max + 1e-9
    # nominal motion never goes back: the true position only by its noise
    assert rep.n_collisions == 0 and rep.n_deadlocks == 0


def test_a_stopped_leader_holds_the_follower_before_its_stop_line() -> None:
    """Noise-free: the follower brakes within a_min and stands before its stop line
    as long as the leader, stopped dead inside the zone, has not left it."""
    a = Robot("a", ((0.0, 0.0), (60.0, 0.0)))
    b = Robot("b", ((30.0, -30.0), (30.0, 30.0)), v_start=(3.0, 3.0))
    sc = Scenario((a, b), name="hold")
    ta = plan_motion(60.0, a.limits, v_goal=(0.0, 0.0))
    reach = float(ta.motion.first_reach(31.5, strict=False))
    tb = plan_motion(60.0, b.limits, v_start=3.0, v_goal=(0.0, 0.0), t_start=reach - 28.5 / 3.0 + 0.5)
    pl = Plan("hold", "x", "solved", {"a": ta, "b": tb})
    g = dependency_graph(sc, pl)
    (dep,) = g.dependencies
    assert (dep.leader, dep.follower) == ("a", "b")
    t_stop = float(ta.motion.first_reach(27.5, strict=False))  # it comes to rest inside the zone
    rep = execute_plan(sc, pl, runs=1, faults=[Stop("a", t_stop, 20.0)], trace_runs=1)
    tr = rep.trace
    assert tr is not None
    s_b = tr.s[:, 0, 1]
    s_a = tr.s[:, 0, 0]
    held = s_a < dep.release + g.margins["a"] - 1e-6
    assert s_b[held].max() <= dep.stop + 1e-9
    assert s_b[held].max() >= dep.stop - 1e-3  # it waits at the line, not far before
    assert rep.waiting[0, 1] > 15.0 and rep.n_collisions == 0 and rep.n_deadlocks == 0
    # without the supervisor b drives into a standing a
    assert execute_plan(sc, pl, runs=1, faults=[Stop("a", t_stop, 20.0)], supervisor=False).n_collisions == 1


def _margin_trap() -> tuple[Scenario, Plan, object]:
    """Three robots whose consistent orders deadlock with margins, not without:
    'b' must wait for 'c' at a zone that begins 0.5 m after the zone where 'a'
    waits for 'b'; 'c' waits for 'a' (docs/model.md, section 8)."""
    a = Robot("a", ((0.0, 0.0), (60.0, 0.0)))
    b = Robot("b", ((30.0, -30.0), (30.0, 30.0)))
    c = Robot("c", ((50.0, -20.0), (50.0, 3.5), (0.0, 3.5)), turn_speed=None)
    sc = Scenario((a, b, c), name="trap")
    zones = [z for zs in scenario_zones(sc).values() for z in zs]
    by = {(z.a, z.b): k for k, z in enumerate(zones)}
    orders = [(by[("a", "b")], "b"), (by[("a", "c")], "a"), (by[("b", "c")], "c")]
    graph = explicit_graph(sc, zones, orders, margin=1.0)
    alone = {r.id: plan_motion(r.path_length, r.limits, v_goal=(0.0, 0.0)) for r in sc.robots}
    return sc, Plan("trap", "independent", "solved", alone), graph


def test_margins_that_would_deadlock_are_dropped_on_a_cycle_of_held_robots() -> None:
    sc, pl, graph = _margin_trap()
    assert graph.cycle() is None  # the orders are consistent
    stuck = execute_plan(sc, pl, runs=5, graph=graph, resolve=False)  # type: ignore[arg-type]
    assert stuck.n_deadlocks == 5
    freed = execute_plan(sc, pl, runs=5, graph=graph)  # type: ignore[arg-type]
    assert freed.n_deadlocks == 0 and freed.n_unfinished == 0 and freed.n_collisions == 0
    assert freed.relaxations >= 5


def test_no_deadlock_and_no_collision_in_thousands_of_random_runs() -> None:
    faults = [parse_fault("stop:*:*:10"), parse_fault("random:0.05:1-4"), parse_fault("slow:*:*:5:0.3")]
    runs = 0
    for seed in range(10):
        sc = random_crossings(6, 100 + seed, sigmas=(0.0, 0.1, 0.3))
        pl = plan(sc, "prior" if seed % 2 else "pcbs", time_limit=20)
        if not pl.solved:
            continue
        rep = execute_plan(sc, pl, runs=250, faults=faults, seed=seed)
        assert rep.n_deadlocks == 0 and rep.n_unfinished == 0, seed
        assert rep.n_collisions == 0, (seed, rep.collisions[:3])
        runs += rep.runs
    assert runs >= 2000


def test_faults_parse_and_refuse_bad_specs() -> None:
    assert parse_fault("stop:h1:5:10") == Stop("h1", 5.0, 10.0)
    assert parse_fault("stop:*:*:10") == Stop(None, None, 10.0)
    s = parse_fault("slow:v2:3:8:0.5")
    assert s.spec == "slow:v2:3:8:0.5"
    r = parse_fault("random:0.02:2-5")
    assert r.spec == "random:0.02:2-5"
    for bad, msg in [("stop:h1:5", "expected stop"), ("stop:h1:x:10", "AT must be a number"),
                     ("stop:h1:5:0", "FOR must be > 0"), ("slow:h1:1:2:1.5", "FRACTION must be > 0 and <= 1"),
                     ("random:0.1:5-2", "LO <= HI"), ("jump:1", "unknown kind"), ("stop:zz:1:1", "unknown robot")]:
        with pytest.raises(InvalidInput, match=msg):
            parse_fault(bad, ("h1", "v2"))


def test_arguments_are_checked() -> None:
    sc = grid(2)
    pl = plan(sc, "prior")
    with pytest.raises(InvalidInput, match="runs"):
        execute_plan(sc, pl, runs=0)
    with pytest.raises(InvalidInput, match="dt"):
        execute_plan(sc, pl, dt=1.0)
    with pytest.raises(InvalidInput, match="margin"):
        execute_plan(sc, pl, margin=-1.0)
    with pytest.raises(InvalidInput, match="no trajectory"):
        execute_plan(sc, Plan(sc.name, "x", "infeasible", {}, reason="none"))


def test_runs_are_reproducible_and_seeds_matter(fig1: tuple[Scenario, Plan]) -> None:
    sc, pl = fig1
    f = [parse_fault("random:0.05:1-3")]
    a = execute_plan(sc, pl, runs=30, faults=f, seed=9)
    b = execute_plan(sc, pl, runs=30, faults=f, seed=9)
    c = execute_plan(sc, pl, runs=30, faults=f, seed=10)
    np.testing.assert_array_equal(a.makespan, b.makespan)
    assert not np.array_equal(a.makespan, c.makespan)


def test_a_segment_plan_with_a_wait_counts_its_planned_stop() -> None:
    segs = (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, -2.0, 1.0), Segment(2.0, 2.0, 0.0, 0.0, 3.0),
            Segment(5.0, 2.0, 0.0, 2.0, 3.0), Segment(8.0, 11.0, 6.0, -3.0, 2.0))
    traj = Trajectory(segs)
    sc = Scenario((Robot("r", ((0.0, 0.0), (traj.path_length, 0.0)), limits=Limits(v_max=6.0)),), name="w")
    rep = execute_plan(sc, Plan("w", "x", "solved", {"r": traj}), runs=2, supervisor=False)
    assert list(rep.planned_stops) == [1]
    assert (rep.stops == 1).all()
