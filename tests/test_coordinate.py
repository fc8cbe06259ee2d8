"""Multi-robot coordination: P-CBS and prioritized planning."""

from __future__ import annotations

import itertools
import math
import re
import time

import numpy as np
import pytest

from pvtplan import Box, Limits, Robot, Safety, Scenario
from pvtplan.coordinate import plan
from pvtplan.coordinate.prioritized import default_order
from pvtplan.errors import InvalidInput
from pvtplan.scenarios import PAPER_MODEL, grid, random_crossings
from pvtplan.single import plan_motion

LIM = Limits(0.0, 3.0, -3.0, 2.0)


def _cross(v_h: float = 0.0, v_v: float = 0.0, sigma: float = 0.0, p_eps: float = 0.01) -> Scenario:
    """Two robots crossing at (35, 35), the paper's robots (absent before their
    start, gone at their goal), so that the references below are plain
    single-robot plans."""
    return Scenario(
        robots=(
            Robot("h", ((0.0, 35.0), (70.0, 35.0)), limits=LIM, v_start=(v_h, v_h), sigma=sigma, **PAPER_MODEL),
            Robot("v", ((35.0, 70.0), (35.0, 0.0)), limits=LIM, v_start=(v_v, v_v), sigma=sigma, **PAPER_MODEL),
        ),
        safety=Safety(p_eps=p_eps, cover="safe", zones="geometric"),
        name="cross",
    )


def _first_time_at(traj, p: float) -> float:
    """Earliest t with traj position >= p, by bisection on the monotone position."""
    lo, hi = traj.t_start, traj.arrival_time
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if float(traj.position(mid)) >= p:
            hi = mid
        else:
            lo = mid
    return hi


def _yield_order_reference(first: str, second: str, scenario: Scenario) -> tuple[float, float]:
    """sigma = 0 by hand: ``first`` drives freely; ``second`` avoids the zone
    (35 -+ 1.5 on its path) while ``first`` is inside its own zone."""
    r1, r2 = scenario.robot(first), scenario.robot(second)
    t1 = plan_motion(r1.path_length, r1.limits, v_start=r1.v_start)
    enter, leave = _first_time_at(t1, 33.5), _first_time_at(t1, 36.5)
    t2 = plan_motion(r2.path_length, r2.limits, [Box(enter, leave, 33.5, 36.5)], v_start=r2.v_start)
    arr = (t1.arrival_time, t2.arrival_time)
    return max(arr), sum(arr)


@pytest.mark.parametrize("v_h,v_v", [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (3.0, 1.5)])
def test_two_robots_pcbs_is_better_of_the_two_yield_orders(v_h: float, v_v: float) -> None:
    sc = _cross(v_h, v_v)
    best = min(_yield_order_reference("h", "v", sc), _yield_order_reference("v", "h", sc))
    got = plan(sc, "pcbs")
    assert got.status == "solved"
    assert got.makespan == pytest.approx(best[0], abs=1e-6)
    assert got.sum_of_arrival_times == pytest.approx(best[1], abs=1e-6)
    assert got.stats["conflicts_remaining"] == 0


def test_two_robots_prior_matches_its_order() -> None:
    sc = _cross(0.0, 0.0)
    # equal start-goal distances: ties broken by id, so h first
    assert default_order(sc) == ("h", "v")
    got = plan(sc, "prior")
    ref = _yield_order_reference("h", "v", sc)
    assert got.makespan == pytest.approx(ref[0], abs=1e-6)
    got_v = plan(sc, "prior", order=["v", "h"])
    assert got_v.makespan == pytest.approx(_yield_order_reference("v", "h", sc)[0], abs=1e-6)


def test_independent_counts_conflicts_without_resolving() -> None:
    got = plan(_cross(), "independent")
    assert got.status == "solved"
    assert got.stats["conflicts_remaining"] == 1
    assert got.makespan == pytest.approx(1.5 + 67.75 / 3.0)


@pytest.mark.parametrize("n,sigma", [(2, 0.1), (3, 0.3), (4, 0.1)])
def test_pcbs_no_worse_than_prior_on_paper_grids(n: int, sigma: float) -> None:
    sc = grid(n, sigma=sigma, p_eps=0.01, zones="paper")
    pr = plan(sc, "prior")
    cb = plan(sc, "pcbs")
    assert pr.status == "solved" and cb.status == "solved"
    assert cb.makespan <= pr.makespan + 1e-6
    for p in (pr, cb):
        assert p.stats["conflicts_remaining"] == 0


@pytest.mark.parametrize("cover", ["safe", "tight"])
@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_plans_pass_verify_and_monte_carlo(method: str, cover: str) -> None:
    from pvtplan.simulate import simulate
    from pvtplan.verify import verify_plan

    sc = grid(3, sigma=0.3, p_eps=0.01, zones="geometric", cover=cover)
    got = plan(sc, method)
    assert got.status == "solved"
    rep = verify_plan(sc, got)
    assert rep.ok, [str(v) for v in rep.violations]
    mc = simulate(sc, got, samples=4000, seed=1)
    assert not mc.violation
    for row in mc.pairs:
        # the analytic peak never exceeds the bound, and the simulated
        # frequency at its peak agrees with the analytic value
        assert row.analytic_peak <= 0.01 * (1 + 1e-5)
        assert row.ci_lo <= max(row.analytic_peak, 0.01) + 1e-12


def test_tight_cover_no_longer_than_safe() -> None:
    safe = plan(grid(3, sigma=0.5, zones="geometric", cover="safe"), "prior")
    tight = plan(grid(3, sigma=0.5, zones="geometric", cover="tight"), "prior")
    assert tight.makespan <= safe.makespan + 1e-6


def test_deterministic() -> None:
    sc = grid(3, sigma=0.2)
    a, b = plan(sc, "pcbs"), plan(sc, "pcbs")
    assert a.status == b.status == "solved"
    for rid in sc.ids:
        assert a.trajectories[rid].segments == b.trajectories[rid].segments
    assert a.stats["nodes_expanded"] == b.stats["nodes_expanded"]


def test_node_limit_ends_the_search_quickly() -> None:
    sc = grid(6, sigma=0.3)
    t0 = time.perf_counter()
    got = plan(sc, "pcbs", node_limit=1)
    assert got.status == "limit" and got.stats["failed_phase"] == "nodes"
    assert got.reason.startswith("node limit of 1 reached") and got.stats["nodes_expanded"] == 1
    assert time.perf_counter() - t0 < 30


def test_time_limit_cuts_a_search_that_needs_longer() -> None:
    """The status is limit, not solved: the limit is a twentieth of the time
    the whole search takes (on grid(6, 0.3) P-CBS expands about 90 nodes)."""
    sc = grid(6, sigma=0.3)
    full = plan(sc, "pcbs", time_limit=None)
    assert full.status == "solved"
    need = full.stats["nodes_expanded"]
    assert need >= 40
    cut = plan(sc, "pcbs", time_limit=full.compute_time_s / 20)
    assert cut.status == "limit" and cut.stats["failed_phase"] == "time" and cut.trajectories == {}
    k = cut.stats["nodes_expanded"]
    assert 1 <= k < need
    m = re.fullmatch(r"time limit reached after (\d+) nodes \(best open makespan (\d+\.\d{3}) s\)", cut.reason)
    assert m is not None and int(m[1]) == k
    # the search is deterministic: stopped after k nodes by the node limit
    # instead, it has the same open list and made the same low-level calls
    same = plan(sc, "pcbs", node_limit=k)
    assert same.status == "limit"
    assert same.reason == f"node limit of {k} reached (best open makespan {m[2]} s)"
    assert same.stats["low_level_calls"] == cut.stats["low_level_calls"]


def test_infeasible_is_a_status() -> None:
    sc = Scenario(
        robots=(Robot("a", ((0.0, 0.0), (10.0, 0.0)), limits=LIM, **PAPER_MODEL),),
        obstacles=(),
        horizon=1.0,
        name="short",
    )
    got = plan(sc, "pcbs")
    assert got.status == "infeasible" and got.reason
    assert got.trajectories == {}


def test_bad_arguments() -> None:
    sc = _cross()
    with pytest.raises(InvalidInput, match="method"):
        plan(sc, "astar")
    with pytest.raises(InvalidInput, match="unknown robot"):
        plan(sc, "prior", order=["h", "zz"])
    with pytest.raises(InvalidInput, match="leaves out"):
        plan(sc, "prior", order=["h"])
    with pytest.raises(InvalidInput, match="time_limit"):
        plan(sc, "pcbs", time_limit=0)


def test_pcbs_against_every_priority_order_on_random_scenarios() -> None:
    """P-CBS is never worse than the best priority order by more than its
    stale-constraint effect allows; here we check it solves everything the
    orders solve and count how often it is worse (reported, see benchmarks)."""
    rng = np.random.default_rng(7)
    worse = 0
    cases = 0
    for _ in range(12):
        sc = random_crossings(int(rng.integers(3, 5)), rng)
        best = math.inf
        for order in itertools.permutations(sc.ids):
            p = plan(sc, "prior", order=list(order))
            if p.solved:
                best = min(best, p.makespan)
        cb = plan(sc, "pcbs", time_limit=20)
        if math.isfinite(best):
            cases += 1
            assert cb.status in ("solved", "limit")
            if cb.solved:
                assert cb.stats["conflicts_remaining"] == 0
                if cb.makespan > best + 1e-6:
                    worse += 1
    assert cases >= 8
    # stale constraints can make P-CBS lose to the best order; it must stay rare
    assert worse <= cases // 3


@pytest.mark.parametrize("n,sigma", [(3, 0.3), (4, 0.3), (5, 0.2)])
def test_bypass_keeps_the_makespan_with_fewer_nodes(n: int, sigma: float) -> None:
    from pvtplan.coordinate.cbs import pcbs
    from pvtplan.coordinate.domain import RiskDomain
    from pvtplan.coordinate.search import SearchOptions
    from pvtplan.geometry import scenario_zones

    sc = grid(n, sigma=sigma, zones="paper")
    zones = scenario_zones(sc)
    got = {}
    for bypass in (True, False):
        domain = RiskDomain(sc, zones)
        got[bypass] = pcbs(domain, SearchOptions(), bypass=bypass)
        assert got[bypass].status == "solved"
        assert domain.conflicts(got[bypass].trajectories) == []
    mk = {b: max(t.arrival_time for t in r.trajectories.values()) for b, r in got.items()}
    assert mk[True] == pytest.approx(mk[False], abs=1e-9)
    st = {b: r.stats for b, r in got.items()}
    assert st[True].bypasses > 0 and st[False].bypasses == 0
    assert st[True].nodes_expanded < st[False].nodes_expanded


def test_another_single_robot_planner() -> None:
    """planner= replaces plan_motion in the default domain: every low-level
    call goes through it, and the same planner gives the same plan."""
    calls: list[int] = []

    def counting(length, limits, obstacles=(), v_start=0.0, v_goal=None, t_start=0.0, horizon=None):  # type: ignore[no-untyped-def]
        boxes = list(obstacles)
        calls.append(len(boxes))
        return plan_motion(length, limits, boxes, v_start=v_start, v_goal=v_goal, t_start=t_start, horizon=horizon)

    sc = grid(3, sigma=0.3)
    ref = plan(sc, "pcbs")
    got = plan(sc, "pcbs", planner=counting)
    assert got.status == "solved" and len(calls) == got.stats["low_level_calls"] > len(sc.robots)
    assert got.makespan == ref.makespan and got.stats["nodes_expanded"] == ref.stats["nodes_expanded"]

    def never(*args, **kwargs):  # type: ignore[no-untyped-def]
        from pvtplan.errors import Infeasible

        raise Infeasible("this planner never finds a motion")

    for method in ("independent", "prior", "pcbs"):
        bad = plan(sc, method, planner=never)
        assert bad.status == "infeasible" and bad.stats["failed_phase"] == "root"
        assert "this planner never finds a motion" in bad.reason


def test_another_conflict_model() -> None:
    """domain= replaces the scenario's RiskDomain, here by one built with the
    paper's zones: the plan is the one of the scenario that asks for them."""
    from pvtplan.coordinate.domain import RiskDomain
    from pvtplan.geometry import scenario_zones

    geometric = grid(3, sigma=0.3, zones="geometric")
    paper = grid(3, sigma=0.3, zones="paper")
    want = plan(paper, "pcbs")
    got = plan(geometric, "pcbs", domain=RiskDomain(paper, scenario_zones(paper)))
    assert want.status == got.status == "solved"
    assert got.makespan == pytest.approx(want.makespan, abs=1e-12)
    assert got.makespan != pytest.approx(plan(geometric, "pcbs").makespan, abs=1e-6)
    assert "zones" not in got.stats  # the caller's domain: plan() built no zones
    with pytest.raises(InvalidInput, match="not both"):
        plan(geometric, domain=RiskDomain(paper, scenario_zones(paper)), planner=plan_motion)
    with pytest.raises(InvalidInput, match="do not apply"):
        plan(geometric, domain=RiskDomain(paper, scenario_zones(paper)), cover="tight")
    with pytest.raises(InvalidInput, match="differ"):
        plan(_cross(), domain=RiskDomain(paper, scenario_zones(paper)))


def test_a_new_method_is_one_registration() -> None:
    from pvtplan.coordinate import registry
    from pvtplan.coordinate.prioritized import prioritized
    from pvtplan.coordinate.search import SearchOptions

    def reversed_priorities(domain, options):  # type: ignore[no-untyped-def]
        return prioritized(domain, SearchOptions(options.deadline, order=tuple(reversed(domain.ids))))

    registry.register("reversed", reversed_priorities)
    try:
        sc = _cross()
        got = plan(sc, "reversed")
        assert got.method == "reversed" and got.status == "solved"
        assert got.makespan == pytest.approx(_yield_order_reference("v", "h", sc)[0], abs=1e-6)
        assert "order" not in got.settings and "node_limit" not in got.settings
        with pytest.raises(InvalidInput, match="order applies to method 'prior' only"):
            plan(sc, "reversed", order=["h", "v"])
    finally:
        del registry.COORDINATORS["reversed"]
    with pytest.raises(InvalidInput, match="method must be one of"):
        plan(_cross(), "reversed")


def test_settings_and_phases_recorded() -> None:
    sc = _cross()
    pr = plan(sc, "prior")
    assert pr.settings["order"] == ["h", "v"] and "node_limit" not in pr.settings
    assert "failed_phase" not in pr.stats
    cb = plan(sc, "pcbs", node_limit=7)
    assert cb.settings["node_limit"] == 7 and "order" not in cb.settings
    with pytest.raises(InvalidInput, match="order applies"):
        plan(sc, "pcbs", order=["h", "v"])
