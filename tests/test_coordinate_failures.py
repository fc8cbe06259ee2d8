"""Failures that say why (issue 9, item 4): pairs no plan can serve are named
before any search; prioritized planning names the robots that block the one
it could not plan."""

from __future__ import annotations

import dataclasses

import pytest

from pvtplan import Robot, Safety, Scenario
from pvtplan.coordinate import RiskDomain, plan
from pvtplan.coordinate.hopeless import unservable
from pvtplan.errors import Infeasible
from pvtplan.geometry import scenario_zones

PAPER = dict(at_start="absent", at_goal="leave")


def _facing(**fields: object) -> Scenario:
    """a drives east from x = 0, b west from x = 10 on the same line: each
    starts inside the head-on stretch they share; c crosses both at x = 5."""
    a = Robot("a", ((0.0, 0.0), (20.0, 0.0)), sigma=0.1, **fields)  # type: ignore[arg-type]
    b = Robot("b", ((10.0, 0.0), (-10.0, 0.0)), sigma=0.1, **fields)  # type: ignore[arg-type]
    c = Robot("c", ((5.0, -10.0), (5.0, 10.0)), sigma=0.1, **fields)  # type: ignore[arg-type]
    return Scenario(robots=(a, b, c), safety=Safety(p_eps=0.01), name="facing")


def test_two_robots_facing_each_other_are_named_with_their_stretch() -> None:
    sc = _facing()
    zones = scenario_zones(sc)
    found = unservable(sc, zones)
    assert [(u.a, u.b) for u in found] == [("a", "b")]
    (z,) = zones[("a", "b")]
    assert found[0].zone == z and z.zone_a[0] < 0.0 < z.zone_a[1] and z.zone_b[0] < 0.0 < z.zone_b[1]
    text = found[0].message()
    assert "'a' and 'b' cannot be served" in text and "t = 0 s" in text
    assert f"[{z.zone_a[0]:.6g}, {z.zone_a[1]:.6g}] m on the path of 'a'" in text and "whatever the plan" in text


@pytest.mark.parametrize("presence,t_b,hopeless", [
    ({"at_start": "absent", "at_goal": "leave"}, 0.0, True),
    ({"at_start": "absent", "at_goal": "leave"}, 5.0, False),   # a has 5 s to leave before b appears
    ({"at_start": "present", "at_goal": "leave"}, 5.0, True),   # both stand there before a moves
])
def test_standing_at_the_start_counts_only_when_both_must_stand_at_once(presence: dict[str, str], t_b: float,
                                                                        hopeless: bool) -> None:
    sc = _facing(**presence)
    b = dataclasses.replace(sc.robot("b"), t_start=t_b)
    sc = dataclasses.replace(sc, robots=(sc.robot("a"), b, sc.robot("c")))
    assert bool(unservable(sc, scenario_zones(sc))) is hopeless


def _parking(noise: str) -> Scenario:
    """a and b come from opposite sides of one line and park 1 m apart, in one zone."""
    a = Robot("a", ((0.0, 0.0), (20.0, 0.0)), sigma=0.1, noise=noise, at_start="absent", at_goal="stay")  # type: ignore[arg-type]
    b = Robot("b", ((41.0, 0.0), (21.0, 0.0)), sigma=0.1, noise=noise, at_start="absent", at_goal="stay")  # type: ignore[arg-type]
    return Scenario(robots=(a, b), safety=Safety(p_eps=0.01), name="parking")


def test_two_robots_parked_in_one_zone_for_ever() -> None:
    sc = _parking("distance")
    found = unservable(sc, scenario_zones(sc))
    assert len(found) == 1 and "park at their goals for ever" in found[0].why
    # on the time clock the drift at parking depends on the plan: not certain, left to the search
    assert unservable(_parking("time"), scenario_zones(_parking("time"))) == []


def test_a_servable_fleet_has_no_hopeless_pair() -> None:
    from pvtplan.scenarios import grid

    sc = grid(4, sigma=0.3)
    assert unservable(sc, scenario_zones(sc)) == []


def _blocked() -> Scenario:
    """L appears at t = 0 inside its crossing with H, which arrives there at
    full speed within 2 s: with H first, L cannot get out of the way. M
    crosses L's path too, far up, but L can always pass M."""
    h = Robot("H", ((-5.0, 0.0), (30.0, 0.0)), v_start=3.0, **PAPER)  # type: ignore[arg-type]
    m = Robot("M", ((-5.0, 20.0), (30.0, 20.0)), **PAPER)  # type: ignore[arg-type]
    low = Robot("L", ((0.0, -1.0), (0.0, 30.0)), **PAPER)  # type: ignore[arg-type]
    return Scenario(robots=(h, m, low), safety=Safety(p_eps=0.01), name="blocked")


@pytest.mark.parametrize("order", [["H", "M", "L"], ["M", "H", "L"]])
def test_prior_names_the_robots_whose_regions_block_the_failed_one(order: list[str]) -> None:
    sc = _blocked()
    got = plan(sc, "prior", order=order)
    assert got.status == "infeasible" and got.stats["failed_robot"] == "L"
    assert got.stats["blocking"] == ["H"]
    assert "has no motion that avoids the regions of robot 'H':" in got.reason
    # the same, checked directly: H's regions alone leave L stuck, M's alone do not
    domain = RiskDomain(sc, scenario_zones(sc))
    solo = {rid: domain.plan_single(rid, ()) for rid in ("H", "M")}
    with pytest.raises(Infeasible):
        domain.plan_single("L", domain.constraint("L", "H", solo["H"]))
    assert domain.constraint("L", "M", solo["M"])
    domain.plan_single("L", domain.constraint("L", "M", solo["M"]))
    # another order serves everyone
    assert plan(sc, "pbs").status == "solved"


@pytest.mark.parametrize("method", ["auto", "pcbs", "pbs", "prior", "lns"])
def test_plan_names_the_hopeless_pair_before_searching(method: str) -> None:
    for sc in (_facing(), _parking("distance")):
        got = plan(sc, method)
        assert got.status == "infeasible" and got.stats["failed_phase"] == "root"
        assert "'a' and 'b' cannot be served" in got.reason and "whatever the plan" in got.reason
        assert "low_level_calls" not in got.stats  # no search was run
    alone = plan(_facing(), "independent")  # it does not resolve conflicts: it plans and counts them
    assert alone.status == "solved" and alone.stats["conflicts_remaining"] >= 1
