"""Large neighbourhood search (coordinate/lns.py) and auto (coordinate/auto.py):
every plan kept is valid, costs only go down, the best plan is there when the
time runs out, the lower bound ends the run."""

from __future__ import annotations

import dataclasses
import time

import pytest
from test_toy_domain import GridWorld, _valid, corridor_pocket_near_b, junction

from pvtplan import Robot, Safety, Scenario
from pvtplan.coordinate import RiskDomain, plan
from pvtplan.coordinate import auto as auto_module
from pvtplan.coordinate import lns as lns_module
from pvtplan.coordinate.lns import LnsStats, better, improve, lns
from pvtplan.coordinate.search import SearchOptions, SearchResult
from pvtplan.geometry import scenario_zones
from pvtplan.io import load_scenario
from pvtplan.scenarios import PAPER_MODEL, grid
from pvtplan.verify import verify_plan


def test_better_is_lexicographic() -> None:
    assert better((1.0, 9.0), (2.0, 1.0))
    assert better((2.0, 1.0), (2.0, 1.5))
    assert not better((2.0, 1.5), (2.0, 1.5))
    assert better((2.0 + 1e-12, 1.0), (2.0, 1.5))  # within the tolerance: the same makespan, then the sum decides
    assert not better((2.1, 0.0), (2.0, 9.0))


def _late_junction(world: GridWorld) -> dict[str, tuple[tuple[int, int], ...]]:
    """A valid but poor junction plan: a goes at once, b waits three steps."""
    a = ((0, 1), (1, 1), (2, 1))
    b = ((1, 0), (1, 0), (1, 0), (1, 0), (1, 1), (1, 2))
    plan_ = {"a": a, "b": b}
    assert world.conflicts(plan_) == []
    return plan_


def test_lns_repairs_a_poor_toy_plan_to_the_optimum() -> None:
    world = junction()
    start = _late_junction(world)
    assert world.cost(start) == (5.0, 7.0)
    got = improve(world, SearchOptions(seed=1), start)
    assert got.status == "solved"
    _valid(world, got.trajectories)
    assert world.cost(got.trajectories) == (3.0, 5.0)  # one agent waits one step: the optimum
    stats = got.stats
    assert isinstance(stats, LnsStats)
    assert stats.improvements >= 1 and stats.first_makespan == 5.0 and stats.lower_bound_makespan == 2.0
    assert stats.stopped == "stall" and stats.optimal is False  # (3, 5) is above the bound (2, 4) of each alone


def test_accepted_plans_are_valid_and_better_each_time(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = grid(6, sigma=0.3)  # PBS's plan: makespan 29.27 s; LNS finds 26.42 s
    domain = RiskDomain(sc, scenario_zones(sc))
    costs = []

    def watch(name: str) -> None:
        original = getattr(lns_module._Repair, name)

        def watched(self, group, cost):  # type: ignore[no-untyped-def]
            new = original(self, group, cost)
            now = self.domain.cost(self.solution)
            if new is None:
                assert now == cost  # a rejected neighbourhood leaves the plan as it was
            else:
                assert now == new and better(new, cost)
                assert self.domain.conflicts(self.solution) == []  # a full re-check of every pair
                costs.append(new)
            return new

        monkeypatch.setattr(lns_module._Repair, name, watched)

    watch("_try")  # prioritized re-planning of the neighbourhood
    watch("_try_pbs")  # PBS among its robots
    # no deadline: the run ends by itself when it stalls, the same run on any machine
    got = lns(domain, SearchOptions(seed=0))
    assert got.status == "solved" and costs
    assert isinstance(got.stats, LnsStats) and got.stats.stopped == "stall"
    assert len(costs) == got.stats.improvements
    assert all(better(b, a) for a, b in zip(costs, costs[1:]))
    assert got.stats.first_makespan is not None
    assert better(costs[-1], (got.stats.first_makespan, got.stats.first_sum or 0.0))
    assert domain.cost(got.trajectories) == costs[-1]


def test_the_best_plan_is_returned_at_the_deadline() -> None:
    world = junction()
    start = _late_junction(world)
    got = improve(world, SearchOptions(deadline=time.perf_counter() - 1.0), start)
    assert got.status == "solved" and got.trajectories == start
    assert isinstance(got.stats, LnsStats) and got.stats.stopped == "time limit" and got.stats.iterations == 0


def test_the_lower_bound_ends_the_run() -> None:
    # robots that never meet: every robot alone is the answer, proven at once
    sc = Scenario(robots=(Robot("a", ((0.0, 0.0), (30.0, 0.0)), sigma=0.2, **PAPER_MODEL),
                          Robot("b", ((0.0, 50.0), (30.0, 50.0)), sigma=0.2, **PAPER_MODEL),
                          Robot("c", ((60.0, -10.0), (60.0, 10.0)), sigma=0.2, **PAPER_MODEL)),
                  safety=Safety(p_eps=0.01, cover="safe"), name="apart")
    got = plan(sc, "lns")
    alone = plan(sc, "independent")
    assert got.status == "solved" and alone.stats["conflicts_remaining"] == 0
    assert got.stats["optimal"] is True and got.stats["stopped"] == "lower bound" and got.stats["iterations"] == 0
    assert got.makespan == pytest.approx(alone.makespan) and got.stats["lower_bound_makespan"] == got.makespan
    auto = plan(sc, "auto")
    assert auto.stats["optimality"] == "lower bound" and auto.makespan == pytest.approx(alone.makespan)


def test_lns_is_reproducible_from_its_seed() -> None:
    sc = grid(5, sigma=0.3)
    runs = []
    for _ in range(2):
        domain = RiskDomain(sc, scenario_zones(sc))
        got = lns(domain, SearchOptions(seed=5))
        assert got.status == "solved" and got.stats.stopped == "stall"  # type: ignore[attr-defined]
        runs.append({rid: tr.segments for rid, tr in got.trajectories.items()})
    assert runs[0] == runs[1]


def test_lns_improves_pbs_on_the_grid_and_verifies() -> None:
    sc = grid(6, sigma=0.3)
    first = plan(sc, "pbs")
    got = plan(sc, "lns", time_limit=30)
    assert first.status == got.status == "solved"
    assert got.stats["conflicts_remaining"] == 0 and verify_plan(sc, got).ok
    assert first.makespan is not None and got.makespan is not None
    assert got.makespan < first.makespan - 0.5  # seed 0: 29.27 s -> 26.78 s
    assert got.stats["first_makespan"] == pytest.approx(first.makespan)


# ---------------------------------------------------------------------------
# auto

def test_auto_on_fig1_ends_with_the_pcbs_makespan() -> None:
    sc = load_scenario("examples/fig1.yaml")
    got = plan(sc, "auto")
    ref = plan(sc, "pcbs")
    assert got.status == "solved" and verify_plan(sc, got).ok
    assert got.makespan == pytest.approx(ref.makespan, abs=1e-9)
    assert got.stats["first_method"] == "pbs" and got.stats["optimality"] == "pcbs" and got.stats["optimal"]
    assert got.compute_time_s < 10.0


def test_auto_returns_the_best_valid_plan_at_the_limit() -> None:
    sc = grid(10, sigma=0.3)
    began = time.perf_counter()
    got = plan(sc, "auto", time_limit=4.0)
    took = time.perf_counter() - began
    assert got.status == "solved" and verify_plan(sc, got).ok
    assert took < 4.0 + 2.0
    if not got.stats["optimal"]:
        assert got.stats["optimality"] == "not proven" and got.stats["stopped"] in ("time limit", "stall")
    assert got.makespan is not None and got.makespan <= got.stats["first_makespan"] + 1e-9


def test_auto_falls_back_to_pcbs_when_pbs_finds_no_order(monkeypatch: pytest.MonkeyPatch) -> None:
    world = corridor_pocket_near_b()

    def no_order(domain, options):  # type: ignore[no-untyped-def]
        return SearchResult("infeasible", reason="no order", failed="search")

    monkeypatch.setattr(auto_module, "pbs", no_order)
    got = auto_module.auto(world, SearchOptions())
    assert got.status == "solved" and world.cost(got.trajectories) == (7.0, 11.0)
    assert got.stats.first_method == "pcbs" and got.stats.optimality == "pcbs"  # type: ignore[attr-defined]


def test_auto_passes_on_failures() -> None:
    walled = GridWorld(["..#."], {"a": ((0, 0), (3, 0)), "b": ((1, 0), (0, 0))})
    got = auto_module.auto(walled, SearchOptions())
    assert got.status == "infeasible" and got.failed == "root" and "even alone" in got.reason
    late = auto_module.auto(junction(), SearchOptions(deadline=time.perf_counter() - 1.0))
    assert late.status == "limit" and late.failed == "time" and late.trajectories == {}


def test_auto_falls_back_to_prioritized_planning_on_a_large_fleet(monkeypatch: pytest.MonkeyPatch) -> None:
    """On more than SMALL_FLEET robots PBS gets PBS_SHARE of the time; without
    a plan by then, prioritized planning (longest robot alone first) gives the
    first one, and LNS improves it: 100 warehouse robots had no plan in 30 s."""
    from pvtplan.layouts import warehouse

    sc = warehouse(robots=auto_module.SMALL_FLEET + 6, seed=0)
    shares: list[float] = []
    real_pbs = auto_module.pbs

    def pbs_out_of_time(domain, options):  # type: ignore[no-untyped-def]
        shares.append(options.remaining())
        got = real_pbs(domain, options)
        return SearchResult("limit", reason="PBS ran out of its share", stats=got.stats, failed="time")

    monkeypatch.setattr(auto_module, "pbs", pbs_out_of_time)
    domain = RiskDomain(sc, scenario_zones(sc))
    domain.any_order = False  # as for a fleet that parks: PBS first
    got = plan(sc, "auto", time_limit=20, domain=domain)
    assert got.solved and got.stats["first_method"] == "prior", got.reason
    assert shares and shares[0] <= auto_module.PBS_SHARE * 20 + 0.5
    assert "prior" in got.stats["phases"]
    assert verify_plan(sc, got).ok


def test_auto_starts_with_prioritized_planning_when_any_order_succeeds(monkeypatch: pytest.MonkeyPatch) -> None:
    """Warehouse robots wait at stations and leave at their goals: on a large
    fleet prioritized planning is the first plan, with no time spent on PBS."""
    from pvtplan.layouts import warehouse

    sc = warehouse(robots=auto_module.SMALL_FLEET + 6, seed=0)
    assert RiskDomain(sc, scenario_zones(sc)).any_order
    called: list[str] = []
    real_pbs = auto_module.pbs

    def spy(domain, options):  # type: ignore[no-untyped-def]
        called.append("pbs")
        return real_pbs(domain, options)

    monkeypatch.setattr(auto_module, "pbs", spy)
    got = plan(sc, "auto", time_limit=15)
    assert got.solved and got.stats["first_method"] == "prior", got.reason
    assert not called and "pbs" not in got.stats["phases"]
    assert got.stats["phases"]["lns"]["iterations"] > 0
    assert verify_plan(sc, got).ok
    # a fleet that parks does not qualify, nor one with a horizon
    assert not RiskDomain(warehouse(robots=8, seed=0, park=True), {}).any_order
    assert not RiskDomain(dataclasses.replace(sc, horizon=500.0), {}).any_order


def test_auto_turns_to_pbs_when_prioritized_planning_fails_after_all(monkeypatch: pytest.MonkeyPatch) -> None:
    from pvtplan.coordinate.prioritized import PrioritizedStats
    from pvtplan.layouts import warehouse

    sc = warehouse(robots=auto_module.SMALL_FLEET + 2, seed=1)

    def fails(domain, options):  # type: ignore[no-untyped-def]
        return SearchResult("infeasible", reason="stand-in", stats=PrioritizedStats(), failed="search")

    monkeypatch.setattr(auto_module, "prioritized", fails)
    got = plan(sc, "auto", time_limit=20)
    assert got.solved and got.stats["first_method"] == "pbs", got.reason
    assert "prior" in got.stats["phases"] and "pbs" in got.stats["phases"]
    assert verify_plan(sc, got).ok
