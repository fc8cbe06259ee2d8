"""Robots that wait at a station beside their path (``at_start: station``,
docs/model.md section 2): off the path until they depart, at rest, when the
planner decides; on it from their departure. The planner, verify, simulate
and the layouts read it alike."""

from __future__ import annotations

import math

import pytest

from pvtplan import Box, Limits
from pvtplan.coordinate import plan
from pvtplan.errors import Infeasible, InvalidInput
from pvtplan.io import scenario_from_dict
from pvtplan.model import Robot
from pvtplan.simulate import simulate
from pvtplan.single import plan_motion
from pvtplan.verify import verify_plan

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)


def free_arrival(length: float) -> float:
    return plan_motion(length, LIM).arrival_time


def test_a_box_over_the_start_holds_a_station_robot_back_instead_of_failing() -> None:
    # something occupies the first 2 m of the path until t = 5 (and the stretch behind the start)
    box = Box(0.0, 5.0, -2.0, 2.0)
    with pytest.raises(Infeasible, match="start lies inside"):
        plan_motion(30.0, LIM, [box])  # absent: it appears at p = 0 at t = 0, inside
    traj = plan_motion(30.0, LIM, [box], at_start="station")
    # the brute-force answer: depart when the box ends, then drive freely
    # (DEPART_GAP after it: not at the instant the box ends)
    assert 5.0 < traj.t_start <= 5.0 + 2e-6
    assert traj.arrival_time == pytest.approx(5.0 + free_arrival(30.0), abs=2e-6)
    first = traj.segments[0]
    assert first.p == 0.0 and first.v == 0.0 and first.a > 0.0  # it starts by driving off


def test_a_station_robot_without_reason_to_wait_departs_at_once() -> None:
    traj = plan_motion(30.0, LIM, [Box(20.0, 30.0, 10.0, 12.0)], at_start="station", t_start=2.0)
    assert traj.t_start == 2.0 and traj.arrival_time == pytest.approx(2.0 + free_arrival(30.0))


def test_waiting_is_at_the_station_not_on_the_path() -> None:
    # a box from t = 1 over p in (1, 4): an absent robot waits on the path at p <= 1 or passes first;
    # at its station it waits before p = 0: its trajectory has no standing still at p = 0
    box = Box(1.0, 9.0, -1.0, 4.0)
    traj = plan_motion(20.0, LIM, [box], at_start="station")
    assert traj.t_start >= 9.0 - 1e-9
    assert not any(g.p == 0.0 and g.v == 0.0 and g.a == 0.0 for g in traj.segments)


def test_a_station_needs_a_start_at_rest() -> None:
    with pytest.raises(InvalidInput, match="station"):
        plan_motion(30.0, LIM, v_start=1.0, at_start="station")
    with pytest.raises(InvalidInput, match="at_start 'station' needs v_start 0"):
        Robot("r", ((0.0, 0.0), (10.0, 0.0)), v_start=1.0, at_start="station")


CROSSING = {
    "version": 1,
    "name": "station-crossing",
    "defaults": {"sigma": 0.1},
    "robots": [
        # b's start lies on a's path: parked on the floor it would stand in a's way
        {"id": "a", "path": [[0, 0], [40, 0]], "at_start": "absent", "at_goal": "leave"},
        {"id": "b", "path": [[20, 0.5], [20, 30]], "at_start": "station", "at_goal": "leave"},
    ],
}


@pytest.mark.parametrize("method", ["prior", "pcbs", "pbs", "auto"])
def test_a_fleet_with_stations_plans_verifies_and_simulates(method: str) -> None:
    sc = scenario_from_dict(CROSSING)
    got = plan(sc, method, time_limit=20)
    assert got.solved, got.reason
    report = verify_plan(sc, got)
    assert report.ok, report.violations
    b = got.trajectories["b"]
    assert b.t_start >= 0.0
    sim = simulate(sc, got, samples=4000, seed=1)
    assert not sim.violation


def test_a_station_robot_lets_an_unstoppable_one_pass_its_start() -> None:
    # a drives at 3 m/s and can hardly slow down (v_min 2.99); it passes b's start within its first 2 s
    data = {
        "version": 1, "name": "unstoppable",
        "defaults": {"sigma": 0.0, "at_goal": "leave", "turn_speed": None},
        "robots": [
            {"id": "a", "path": [[17, 0], [40, 0]], "at_start": "absent", "v_start": 3.0, "v_min": 2.99},
            {"id": "b", "path": [[20, 0.5], [20, 30]], "at_start": "absent"},
        ],
    }
    on_floor = scenario_from_dict(data)
    assert plan(on_floor, "pcbs").status == "infeasible"  # b stands in a's way from t = 0
    data["robots"][1]["at_start"] = "station"
    sc = scenario_from_dict(data)
    got = plan(sc, "pcbs")
    assert got.solved and verify_plan(sc, got).ok
    a, b = got.trajectories["a"], got.trajectories["b"]
    # b departs once a's footprint has cleared its start (2 m long, 1 m wide: a's centre at x > 21.5)
    assert a.arrival_time == pytest.approx(23.0 / 3.0, rel=1e-3)
    assert b.t_start >= (21.5 - 17.0) / 3.0 - 1e-6


def test_verify_allows_a_late_departure_only_from_a_station() -> None:
    sc = scenario_from_dict(CROSSING)
    got = plan(sc, "pcbs")
    late = {rid: tr for rid, tr in got.trajectories.items()}
    from pvtplan.model import Plan, Segment, Trajectory

    def shifted(tr: Trajectory, dt: float) -> Trajectory:
        return Trajectory(tuple(Segment(g.t + dt, g.p, g.v, g.a, g.dt) for g in tr.segments))

    # b (station) may depart 3 s later than planned; a (absent) may not start late
    b_late = Plan(got.scenario, got.method, "solved", {**late, "b": shifted(late["b"], 3.0)})
    assert not verify_plan(sc, b_late).of_kind("start")
    a_late = Plan(got.scenario, got.method, "solved", {**late, "a": shifted(late["a"], 3.0)})
    assert verify_plan(sc, a_late).of_kind("start")
    # and nobody may start before t_start
    early = Plan(got.scenario, got.method, "solved", {**late, "b": shifted(late["b"], -1.0 - late["b"].t_start)})
    assert any("before its t_start" in v.message for v in verify_plan(sc, early).of_kind("start"))


def test_warehouse_robots_wait_at_stations() -> None:
    from pvtplan.layouts import warehouse

    sc = warehouse(robots=12, seed=0)
    assert {r.at_start for r in sc.robots} == {"station"}
    got = plan(sc, "auto", time_limit=20)
    assert got.solved and verify_plan(sc, got).ok
    assert all(got.trajectories[r.id].t_start >= r.t_start - 1e-9 for r in sc.robots)
    assert math.isfinite(got.makespan or math.nan)


def test_departing_where_another_robot_leaves_the_floor_waits_past_that_instant() -> None:
    """Found on a 50-robot one-lane warehouse: r47 drives to r07's start and
    leaves the floor there at its arrival; r07 departed at that very instant,
    both existing then at one point (verify: conflict probability 1). Now it
    departs just after, and plan and verify agree."""
    data = {
        "version": 1, "name": "hand-over",
        "defaults": {"sigma": 0.1, "at_start": "station", "at_goal": "leave"},
        "robots": [
            {"id": "r07", "path": [[8, 16], [24, 16], [24, 12]]},
            {"id": "r47", "path": [[12, 16], [8, 16]]},
        ],
    }
    sc = scenario_from_dict(data)
    for method in ("prior", "pcbs", "pbs"):
        got = plan(sc, method, order=["r47", "r07"]) if method == "prior" else plan(sc, method)
        assert got.solved, got.reason
        report = verify_plan(sc, got)
        assert report.ok, (method, report.violations)
        first, second = sorted(got.trajectories.values(), key=lambda tr: tr.t_start)
        if second.t_start > 0.0:  # one waits at its station for the other
            assert second.t_start > first.arrival_time or second.t_start > first.t_start


def test_the_plan_table_shows_a_station_robots_departure(tmp_path: pytest.TempPathFactory) -> None:
    from typer.testing import CliRunner

    from pvtplan.cli import app
    from pvtplan.io import save_scenario

    # a cannot slow down and passes b's start: b waits at its station until a has gone by
    sc = scenario_from_dict({
        "version": 1, "name": "unstoppable",
        "defaults": {"sigma": 0.0, "at_goal": "leave", "turn_speed": None},
        "robots": [
            {"id": "a", "path": [[17, 0], [40, 0]], "at_start": "absent", "v_start": 3.0, "v_min": 2.99},
            {"id": "b", "path": [[20, 0.5], [20, 30]], "at_start": "station"},
        ],
    })
    src, out = tmp_path / "s.yaml", tmp_path / "p.json"  # type: ignore[operator]
    save_scenario(sc, src)
    res = CliRunner().invoke(app, ["plan", str(src), "-o", str(out), "--method", "pcbs", "--quiet"])
    assert res.exit_code == 0, res.output
    from pvtplan.io import load_plan

    b = load_plan(out).trajectories["b"]
    assert b.t_start > 1.0  # it departs late
    row = next(line for line in res.output.splitlines() if line.strip("│ ").startswith("b "))
    assert f"{b.t_start:.3f}" in row
