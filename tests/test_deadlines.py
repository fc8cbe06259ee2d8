"""A deadline reaches the zone geometry and the coordinator (issue 12, item 7)."""

from __future__ import annotations

import time

import pytest

from pvtplan.coordinate import plan
from pvtplan.geometry import ZonesDeadline, scenario_zones
from pvtplan.scenarios import grid


def test_zones_stop_at_a_passed_deadline() -> None:
    sc = grid(2, sigma=0.1)
    with pytest.raises(ZonesDeadline, match=r"conflict zones \(swept areas of 0 of 4 robots\)"):
        scenario_zones(sc, deadline=time.perf_counter() - 1.0)


def test_zones_with_a_far_deadline_are_the_zones() -> None:
    sc = grid(2, sigma=0.1)
    assert scenario_zones(sc, deadline=time.perf_counter() + 600) == scenario_zones(sc)


def test_plan_past_its_deadline_is_a_limit_status() -> None:
    sc = grid(2, sigma=0.1)
    began = time.perf_counter()
    result = plan(sc, "pcbs", deadline=began - 1.0)
    assert time.perf_counter() - began < 1.0
    assert result.status == "limit" and not result.trajectories
    assert "conflict zones" in result.reason
    assert result.stats["failed_phase"] == "time"
    assert result.settings["time_limit_s"] == 60.0  # the default limit is still recorded


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_the_earlier_of_deadline_and_time_limit_applies(method: str) -> None:
    sc = grid(2, sigma=0.1)
    free = plan(sc, method, time_limit=600, deadline=time.perf_counter() + 600)
    assert free.solved
    assert plan(sc, method, time_limit=600).makespan == free.makespan
    # a deadline earlier than the time limit wins
    assert plan(sc, method, time_limit=600, deadline=time.perf_counter() - 1).status == "limit"
    # a time limit earlier than the deadline wins (a tiny one: the search stops before its first node)
    assert plan(sc, method, time_limit=1e-9, deadline=time.perf_counter() + 600).status == "limit"
