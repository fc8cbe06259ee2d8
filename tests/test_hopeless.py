"""coordinate.hopeless, "neither can pass the other" (two robots that park
for ever): it refuses only pairs no plan can serve. Held to that on seeded
random pairs: every pair it refuses is one no method solves, and every pair
a method solves (the plan checked by verify) is one it leaves alone."""

from __future__ import annotations

import random

import pytest

from pvtplan import Robot, Safety, Scenario
from pvtplan.coordinate import RiskDomain, plan
from pvtplan.coordinate.cbs import pcbs
from pvtplan.coordinate.hopeless import _passing, unservable
from pvtplan.coordinate.pbs import pbs
from pvtplan.coordinate.search import SearchOptions
from pvtplan.geometry import scenario_zones
from pvtplan.verify import verify_plan


def _pair(rng: random.Random) -> Scenario:
    """a drives 20 m east along y = 0 and parks; b comes from the north or
    the south, crosses or joins that line, and parks near a's path."""
    sigma = rng.choice([0.0, 0.05, 0.1, 0.2])
    a_end = rng.uniform(12.0, 20.0)
    a = Robot("a", ((0.0, 0.0), (a_end, 0.0)), sigma=sigma)
    x = rng.uniform(4.0, 18.0)
    side = rng.choice([-1.0, 1.0])
    turn = rng.uniform(-1.0, 1.0) * 2.5  # where b turns, near a's line
    goal = (x + rng.uniform(-6.0, 6.0), side * -rng.uniform(0.5, 4.0))
    b = Robot("b", ((x, side * 12.0), (x, turn), goal), sigma=sigma)
    return Scenario(robots=(a, b), safety=Safety(p_eps=0.01), name="pair")


def test_refused_pairs_are_never_served_and_served_pairs_never_refused() -> None:
    rng = random.Random(20261216)
    refused = served = 0
    for _ in range(60):
        sc = _pair(rng)
        zones = scenario_zones(sc)
        if not zones:
            continue
        flagged = any(_passing(sc.robot(z.a), sc.robot(z.b), z, sc.safety.p_eps) is not None
                      for zs in zones.values() for z in zs)
        if flagged:
            refused += 1
            assert unservable(sc, zones)
            # the searches themselves, without plan()'s refusal, find no plan either
            assert pbs(RiskDomain(sc, zones), SearchOptions(node_limit=200)).status != "solved"
            assert pcbs(RiskDomain(sc, zones), SearchOptions(node_limit=200)).status != "solved"
            continue
        got = plan(sc, "pbs", node_limit=200)
        if got.status == "solved":
            assert verify_plan(sc, got).ok
            served += 1
    # both sides were exercised
    assert served >= 10 and refused >= 3, (served, refused)


def test_robots_that_leave_are_never_refused_by_it() -> None:
    rng = random.Random(7)
    for _ in range(20):
        sc = _pair(rng)
        leaving = Scenario(robots=tuple(Robot(r.id, r.path, sigma=r.sigma, at_goal="leave") for r in sc.robots),
                           safety=sc.safety, name="leaving")
        # its rule is for robots parked for ever: one that leaves is gone after its goal
        assert not any("neither can pass" in u.why for u in unservable(leaving, scenario_zones(leaving)))


@pytest.mark.parametrize("sigma", [0.0, 0.1])
def test_two_robots_parked_apart_are_left_to_the_search(sigma: float) -> None:
    # b parks 4 m beside a's line: a passes it at a distance, whatever the order
    a = Robot("a", ((0.0, 0.0), (20.0, 0.0)), sigma=sigma)
    b = Robot("b", ((10.0, 12.0), (10.0, 4.0)), sigma=sigma)
    sc = Scenario(robots=(a, b), safety=Safety(p_eps=0.01), name="apart")
    assert unservable(sc, scenario_zones(sc)) == []
