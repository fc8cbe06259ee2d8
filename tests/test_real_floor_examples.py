"""The real-floor examples that tests/test_following.py does not cover (a robot
parking at a crossing, a slow zone with a turn, an area closed until further
notice), each planned by both methods, re-checked by verify and by a Monte
Carlo run, and held to what its header comment says it shows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pvtplan.coordinate import plan
from pvtplan.io import load_scenario
from pvtplan.model import Plan, Scenario
from pvtplan.simulate import simulate
from pvtplan.verify import verify_plan

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ORDERS = {"parking.yaml": ("b", "a")}  # the order of the issue: a waits for b


def planned(name: str, method: str) -> tuple[Scenario, Plan]:
    sc = load_scenario(EXAMPLES / name)
    p = plan(sc, method, order=ORDERS.get(name) if method == "prior" else None, time_limit=60)
    assert p.status == "solved", p.reason
    return sc, p


@pytest.mark.parametrize("method", ["prior", "pcbs"])
@pytest.mark.parametrize("name", ["parking.yaml", "slow_zone.yaml", "closed_area.yaml"])
def test_example_plans_verify_and_simulate_within_the_bound(name: str, method: str) -> None:
    sc, p = planned(name, method)
    report = verify_plan(sc, p)
    assert report.ok, [v.message for v in report.violations]
    mc = simulate(sc, p, samples=4000, seed=3)
    assert not mc.violation
    for row in mc.pairs:
        # the simulated frequency at the analytic peak instant agrees with the
        # analytic value up to a wide (99.99 %) sampling margin
        z = 3.9
        sd = math.sqrt(max(row.analytic_peak * (1 - row.analytic_peak), 1e-12) / mc.samples)
        crit = max(row.zones, key=lambda zr: zr.analytic_peak)
        assert abs(crit.freq_at_analytic_peak - crit.analytic_peak) <= z * sd + 2.0 / mc.samples


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_parking_robot_waits_for_the_crossing_robot_then_parks(method: str) -> None:
    """a parks on b's path for good, so it may arrive only after b has crossed:
    b drives as if alone, and a's arrival is after b's passage of x = 30."""
    sc, p = planned("parking.yaml", method)
    a, b = p.trajectories["a"], p.trajectories["b"]
    alone = plan(Scenario((sc.robot("b"),), name="b-alone"), "independent").trajectories["b"]
    assert b.arrival_time == pytest.approx(alone.arrival_time, abs=1e-6)
    # b is past the crossing (its footprint clear of a's lane) before a arrives at it
    t = np.linspace(b.t_start, b.arrival_time, 20001)
    clear = t[b.position(t) > 30.0 + 0.5 + 1.0]
    assert a.arrival_time >= float(clear[0]) - 1e-6
    assert a.v_arrival == 0.0


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_slow_zone_is_driven_at_its_limit(method: str) -> None:
    sc, p = planned("slow_zone.yaml", method)
    for robot in sc.robots:
        tr = p.trajectories[robot.id]
        t = np.linspace(tr.t_start, tr.arrival_time, 20001)
        q, v, _ = tr.at(t)
        for lim in robot.effective_speed_limits:
            inside = (q > lim.p_lo) & (q < lim.p_hi)
            assert np.all(v[inside] <= lim.v_max + 1e-9), (robot.id, lim)
    # r1: the slow stretch and the turn speed over 2 m around its corner at p = 40
    r1 = sc.robot("r1")
    assert [(sl.p_lo, sl.p_hi, sl.v_max) for sl in r1.effective_speed_limits] == [(10.0, 25.0, 1.0), (39.0, 41.0, 1.0)]
    tr = p.trajectories["r1"]
    t = np.linspace(tr.t_start, tr.arrival_time, 200001)
    in_slow = (tr.position(t) > 10.0) & (tr.position(t) < 25.0)
    assert float(np.sum(in_slow)) * (t[1] - t[0]) >= 15.0 - 1e-3, "15 m at no more than 1 m/s"


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_closed_area_is_passed_before_it_closes_or_not_at_all(method: str) -> None:
    """The floor polygon closes until further notice: every robot whose path it
    meets is past it (or short of it, for ever) when it closes."""
    sc, p = planned("closed_area.yaml", method)
    assert sc.world_obstacles, "the example closes a floor polygon"
    boxes = [ob for ob in sc.obstacles if ob.world is not None]
    assert boxes and all(math.isinf(ob.t[1]) for ob in boxes)
    for ob in boxes:
        tr = p.trajectories[ob.robot]
        at_close = float(tr.position(ob.t[0]))
        assert at_close >= ob.p[1] - 1e-6 or tr.path_length <= ob.p[0] + 1e-6, (ob.robot, at_close, ob.p)
