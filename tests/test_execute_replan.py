"""Replanning from measured states (pvtplan.execute.replan): the derived
scenario, kept and re-decided orders, verify on the new plan, bad states."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pvtplan.coordinate import plan
from pvtplan.errors import InvalidInput
from pvtplan.execute import (closed_loop_replanner, dependency_graph, execute_plan, load_states, parse_fault,
                             plan_tracks, replan)
from pvtplan.io import load_scenario, save_scenario
from pvtplan.model import Plan, Scenario
from pvtplan.scenarios import grid
from pvtplan.verify import verify_plan


@pytest.fixture(scope="module")
def fleet() -> tuple[Scenario, Plan]:
    sc = grid(4, sigma=0.1, zones="paper", name="g4")
    pl = plan(sc, "pcbs")
    assert pl.solved
    return sc, pl


def planned_states(pl: Plan, t: float) -> dict[str, tuple[float, float]]:
    out = {}
    for rid, tr in pl.trajectories.items():
        p, v, _a = tr.at(t)
        out[rid] = (float(p), float(v))
    return out


def test_replanning_after_a_delay_gives_a_plan_verify_accepts(fleet: tuple[Scenario, Plan], tmp_path: Path) -> None:
    sc, pl = fleet
    t = 8.0
    states = planned_states(pl, t)
    s, _v = states["h2"]
    states["h2"] = (s - 6.0, 0.0)  # h2 stopped: 6 m behind its timetable, at rest
    rp = replan(sc, pl, states, t)
    assert rp.plan.solved, rp.plan.reason
    report = verify_plan(rp.scenario, rp.plan)
    assert report.ok, [v.message for v in report.violations]
    # every robot starts where it was measured, at its measured speed, at t
    for r in rp.scenario.robots:
        tr = rp.plan.trajectories[r.id]
        assert tr.t_start == pytest.approx(t)
        assert tr.v_start == pytest.approx(states[r.id][1])
        assert rp.offsets[r.id] == pytest.approx(states[r.id][0])
        assert r.path_length == pytest.approx(sc.robot(r.id).path_length - states[r.id][0])
    # the derived scenario is a real scenario: it survives a file and verify reads it again
    save_scenario(rp.scenario, tmp_path / "d.yaml")
    again = load_scenario(tmp_path / "d.yaml")
    assert again.ids == rp.scenario.ids
    assert verify_plan(again, rp.plan).ok
    # the kept orders hold in the new plan
    new_graph = dependency_graph(sc, rp.tracks(sc))
    got = {(d.zone, d.leader, d.follower) for d in new_graph.dependencies}
    assert rp.kept
    for o in rp.kept:
        assert (o.zone, o.leader, o.follower) in got
    # a robot on its way cannot arrive before it could have alone
    assert rp.plan.makespan >= pl.makespan - 1e-6


def test_an_order_whose_follower_cannot_stop_is_redecided(fleet: tuple[Scenario, Plan]) -> None:
    sc, pl = fleet
    g = dependency_graph(sc, pl)
    tracks = plan_tracks(sc, pl)
    t = 6.0
    states = planned_states(pl, t)
    # a follower that is now right before its zone at full speed, its leader far behind
    cand = [d for d in g.dependencies if tracks[d.follower].position(t) < d.entry - 3.0
            and tracks[d.leader].position(t) < d.release - 8.0]
    assert cand
    d = cand[0]
    lead_s, _ = states[d.leader]
    states[d.follower] = (d.entry - 0.5, 3.0)  # braking needs 1.5 m
    states[d.leader] = (max(lead_s - 5.0, 0.0), 0.0)
    rp = replan(sc, pl, states, t)
    why = {(o.leader, o.follower, o.zone): o.why for o in rp.redecided}
    assert why.get((d.leader, d.follower, d.zone)) == "cannot stop"
    assert rp.plan.solved, rp.plan.reason
    assert verify_plan(rp.scenario, rp.plan).ok
    new = {(x.zone, x.leader) for x in dependency_graph(sc, rp.tracks(sc)).dependencies}
    assert (d.zone, d.follower) in new  # it goes first now


def test_robots_that_left_are_gone_and_parked_robots_stay(tmp_path: Path) -> None:
    sc = grid(3, sigma=0.0, zones="paper")
    pl = plan(sc, "prior")
    t = pl.trajectories["h1"].arrival_time + 0.1
    states = planned_states(pl, t)
    rp = replan(sc, pl, states, t)
    assert "h1" in rp.gone and "h1" not in rp.scenario.ids  # the grid's robots leave the floor
    # a robot parked at its goal stands on the last millimetre of its path
    parked_sc = Scenario(tuple(dataclasses.replace(r, at_goal="stay", at_start="present") for r in sc.robots),
                         name="stay")
    parked_plan = plan(parked_sc, "prior")
    assert parked_plan.solved, parked_plan.reason
    if parked_plan.solved:
        first = min(parked_plan.trajectories.values(), key=lambda tr: tr.arrival_time)
        t2 = first.arrival_time + 0.1
        rid = next(k for k, tr in parked_plan.trajectories.items() if tr is first)
        rp2 = replan(parked_sc, parked_plan, planned_states(parked_plan, t2), t2)
        stub = rp2.scenario.robot(rid)
        assert stub.path_length == pytest.approx(1e-3)
        assert stub.goal == parked_sc.robot(rid).goal


@pytest.mark.parametrize("states, message", [
    ({"zz": (1.0, 0.0)}, "unknown robot 'zz'"),
    ({"h1": (75.0, 0.0)}, "robot 'h1': s must lie on the path"),
    ({"h1": (-1.0, 0.0)}, "robot 'h1': s must lie on the path"),
    ({"h1": (10.0, 3.5)}, "robot 'h1': v must lie in"),
    ({"h1": {"s": 10.0}}, "robot 'h1': field 'v' is missing"),
    ({"h1": {"s": 10.0, "v": 1.0, "w": 2}}, "robot 'h1': unknown field 'w'"),
    ({"h1": {"s": "ten", "v": 1.0}}, "robot 'h1': s must be a number"),
    ({"h1": (math.nan, 1.0)}, "robot 'h1': s must be finite"),
])
def test_bad_states_name_the_robot_and_the_field(fleet: tuple[Scenario, Plan], states: dict, message: str) -> None:
    sc, pl = fleet
    with pytest.raises(InvalidInput, match=message):
        replan(sc, pl, states, 5.0)


def test_states_files(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text(json.dumps({"t": 3, "robots": {"h1": {"s": 1, "v": 2}}}))
    assert load_states(tmp_path / "a.json") == {"h1": {"s": 1, "v": 2}}
    (tmp_path / "b.yaml").write_text("robots:\n  - {id: h1, s: 1.5, v: 0}\n  - {id: v1, s: 2, v: 1}\n")
    assert load_states(tmp_path / "b.yaml") == {"h1": {"s": 1.5, "v": 0}, "v1": {"s": 2, "v": 1}}
    (tmp_path / "c.csv").write_text("robot,s,v\nh1,1.5,0\nv1,2,1\n")
    assert load_states(tmp_path / "c.csv") == {"h1": {"s": 1.5, "v": 0.0}, "v1": {"s": 2.0, "v": 1.0}}
    (tmp_path / "d.csv").write_text("robot,s,v\nh1,x,0\n")
    with pytest.raises(InvalidInput, match="line 2: robot 'h1': s must be a number"):
        load_states(tmp_path / "d.csv")
    (tmp_path / "e.csv").write_text("id,s,v\n")
    with pytest.raises(InvalidInput, match="header robot,s,v"):
        load_states(tmp_path / "e.csv")


def test_replanning_twelve_robots_is_fast() -> None:
    sc = grid(6, sigma=0.1, zones="paper")
    pl = plan(sc, "pcbs")
    states = planned_states(pl, 9.0)
    states["h3"] = (states["h3"][0] - 5.0, 0.0)
    rp = replan(sc, pl, states, 9.0)
    assert rp.plan.solved
    # the benchmark's bar is 0.2 s (benchmarks/bench_execute.py); here only an order of magnitude
    assert rp.seconds < 2.0


def test_replanning_every_few_seconds_in_the_closed_loop(fleet: tuple[Scenario, Plan]) -> None:
    sc, pl = fleet
    faults = [parse_fault("stop:*:*:10")]
    rep = execute_plan(sc, pl, runs=4, faults=faults, seed=1, replanner=closed_loop_replanner(sc), replan_every=5.0)
    assert rep.replans > 0
    assert rep.n_collisions == 0 and rep.n_deadlocks == 0 and rep.n_unfinished == 0
    assert np.isfinite(rep.makespan).all()
