"""Priority-based search (coordinate/pbs.py): on the toy grid world, against
its joint-state BFS, and on pvtplan's domain, against verify and a dense grid."""

from __future__ import annotations

import itertools
import random
import time

import numpy as np
import pytest
from scipy.special import ndtr
from test_toy_domain import (GridWorld, _joint_makespan, _valid, corridor_pocket_middle, corridor_pocket_near_b,
                             goal_on_the_way, junction)

from pvtplan import Box, Robot, Safety, Scenario
from pvtplan.coordinate import RiskDomain, plan
from pvtplan.coordinate import pbs as pbs_module
from pvtplan.coordinate.pbs import PbsStats, pbs
from pvtplan.coordinate.search import SearchOptions, conflict_order, conflicts_of, merge_conflicts
from pvtplan.errors import Infeasible
from pvtplan.geometry import scenario_zones
from pvtplan.scenarios import grid
from pvtplan.verify import verify_plan


# ---------------------------------------------------------------------------
# The toy world: costs worked out by hand in test_toy_domain's docstrings.

@pytest.mark.parametrize("instance,cost", [(junction, (3.0, 5.0)), (corridor_pocket_near_b, (7.0, 11.0)),
                                           (goal_on_the_way, (4.0, 8.0))])
def test_known_costs_on_the_toy_world(instance: object, cost: tuple[float, float]) -> None:
    world = instance()  # type: ignore[operator]
    got = pbs(world, SearchOptions())
    assert got.status == "solved" and got.failed is None and got.reason == ""
    assert world.cost(got.trajectories) == cost
    assert _joint_makespan(world) == cost[0]
    _valid(world, got.trajectories)
    assert world.conflicts(got.trajectories) == []


def test_the_search_on_the_pocket_near_b() -> None:
    # one conflict; "a before b" re-plans b into the pocket, "b before a" leaves
    # a no motion avoiding b's straight run: one expansion, one child, one dead child
    got = pbs(corridor_pocket_near_b(), SearchOptions())
    assert isinstance(got.stats, PbsStats)
    assert (got.stats.nodes_expanded, got.stats.nodes_generated, got.stats.children_infeasible) == (1, 2, 1)
    assert (got.stats.priority_pairs, got.stats.residual_conflicts, got.stats.replans) == (1, 0, 1)


def test_a_pair_without_an_order_ends_the_search_naming_it() -> None:
    # a solution exists, but neither agent can avoid the other's whole run:
    # the pair alone has no order, so no deeper node can do better
    got = pbs(corridor_pocket_middle(), SearchOptions())
    assert got.status == "infeasible" and got.failed == "search"
    assert got.reason.startswith("robots 'a' and 'b' cannot be served together by any priority between them")
    assert isinstance(got.stats, PbsStats) and got.stats.hopeless_pair == ["a", "b"]


def test_two_robots_parking_just_past_a_shared_stretch_are_named() -> None:
    # MovingAI-like agents (present at the start, parked for ever, distance
    # clock): both drive down x = 50; b turns off at y = 37.5 and parks 2.5 m
    # to the west, a parks 2.5 m further south. Whoever parks first, the
    # other still has to drive past it close enough for p_eps; the layout
    # rules (both start / both park in one zone) do not see it. plan()
    # refuses it before searching (coordinate.hopeless: neither can pass the
    # other); PBS, given it, finds the same on its own
    a = Robot("a", ((52.5, 55.0), (55.0, 52.5), (55.0, 47.5), (50.0, 42.5), (50.0, 35.0)), sigma=0.1)
    b = Robot("b", ((65.0, 45.0), (52.5, 45.0), (50.0, 42.5), (50.0, 37.5), (47.5, 37.5)), sigma=0.1)
    sc = Scenario(robots=(a, b), safety=Safety(p_eps=0.01), name="park-past")
    domain = RiskDomain(sc, scenario_zones(sc))
    got = pbs(domain, SearchOptions())
    assert got.status == "infeasible" and got.failed == "search"
    assert isinstance(got.stats, PbsStats) and got.stats.hopeless_pair == ["a", "b"]
    assert "'a' and 'b' cannot be served together" in got.reason and "near (" in got.reason
    assert "'b' after 'a': " in got.reason and "; 'a' after 'b': " in got.reason  # why, for each order
    # the same, checked directly: each order leaves the second without a motion
    for hi, lo in (("a", "b"), ("b", "a")):
        with pytest.raises(Infeasible):
            domain.plan_single(lo, domain.constraint(lo, hi, domain.plan_single(hi, ())))
    for method in ("pbs", "auto", "pcbs"):
        refused = plan(sc, method)
        assert refused.status == "infeasible" and refused.stats["failed_phase"] == "root"
        assert "neither can pass the other" in refused.reason


def test_a_walled_in_agent_fails_at_the_root() -> None:
    world = GridWorld(["..#."], {"a": ((0, 0), (3, 0)), "b": ((1, 0), (0, 0))})
    got = pbs(world, SearchOptions())
    assert got.status == "infeasible" and got.failed == "root"
    assert got.reason.startswith("robot 'a' cannot reach its goal even alone")


def test_limits() -> None:
    late = pbs(junction(), SearchOptions(deadline=time.perf_counter() - 1.0))
    assert late.status == "limit" and late.failed == "time" and "time limit" in late.reason
    few = pbs(corridor_pocket_near_b(), SearchOptions(node_limit=1))  # the root is the one node; its child solves
    assert few.status == "limit" and few.failed == "nodes" and few.reason == "node limit of 1 reached"


def _random_world(rng: random.Random) -> GridWorld:
    """A 5 x 4 room with a few walls and three agents between random free cells."""
    while True:
        rows = ["".join("#" if rng.random() < 0.15 else "." for _ in range(5)) for _ in range(4)]
        free = [(x, y) for y, row in enumerate(rows) for x, ch in enumerate(row) if ch == "."]
        if len(free) < 8:
            continue
        cells = rng.sample(free, 6)
        agents = {name: (cells[2 * k], cells[2 * k + 1]) for k, name in enumerate("abc")}
        world = GridWorld(rows, agents, horizon=16)
        try:
            for rid in world.ids:
                world.plan_single(rid, ())
        except Exception:
            continue
        return world


def test_random_toy_worlds_give_valid_plans_no_shorter_than_possible() -> None:
    rng = random.Random(7)
    solved = 0
    for _ in range(30):
        world = _random_world(rng)
        got = pbs(world, SearchOptions(node_limit=500))
        if got.status != "solved":
            assert got.failed in ("search", "nodes")
            continue
        solved += 1
        _valid(world, got.trajectories)  # the cell rules, checked independently of the domain
        alone = max(len(world.plan_single(rid, ())) - 1 for rid in world.ids)
        assert world.cost(got.trajectories)[0] >= alone
    assert solved >= 20


# ---------------------------------------------------------------------------
# pvtplan's domain


def _paper_prob(sigma: float, traj, zone: tuple[float, float], ts: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """P(t) of the paper's model (absent before the start, gone after the goal,
    noise on the time clock), written from docs/model.md, not from pvtplan.risk."""
    q = traj.position(ts)
    s = sigma * np.sqrt(np.clip(ts - traj.t_start, 0.0, None))
    with np.errstate(all="ignore"):
        p = np.where(s > 0, ndtr((zone[1] - q) / s) - ndtr((zone[0] - q) / s),
                     ((zone[0] + 1e-6 < q) & (q < zone[1] - 1e-6)).astype(float))
    return np.where((ts >= traj.t_start) & (ts <= traj.arrival_time), p, 0.0)


def _dense_worst(sc, trajectories) -> float:  # type: ignore[no-untyped-def]
    t_hi = max(tr.arrival_time for tr in trajectories.values())
    ts = np.linspace(0.0, t_hi, 60001)
    worst = 0.0
    for (a, b), zones in scenario_zones(sc).items():
        for z in zones:
            prod = (_paper_prob(sc.robot(a).sigma, trajectories[a], z.zone_a, ts)
                    * _paper_prob(sc.robot(b).sigma, trajectories[b], z.zone_b, ts))
            worst = max(worst, float(prod.max()))
    return worst


@pytest.mark.parametrize("n,sigma", [(4, 0.0), (4, 0.3), (6, 0.5)])
def test_grid_plans_pass_verify_and_a_dense_grid(n: int, sigma: float) -> None:
    sc = grid(n, sigma=sigma)
    got = plan(sc, "pbs", time_limit=30)
    assert got.status == "solved" and got.stats["conflicts_remaining"] == 0
    assert verify_plan(sc, got).ok
    assert _dense_worst(sc, got.trajectories) <= sc.safety.p_eps * (1 + 1e-6)
    free = max(plan(sc, "independent").trajectories[r].arrival_time for r in sc.ids)
    assert got.makespan is not None and got.makespan >= free - 1e-9


def test_every_node_holds_the_conflicts_a_full_check_finds(monkeypatch: pytest.MonkeyPatch) -> None:
    # the children re-check only the re-planned robots' pairs; a full check of
    # every pair must agree, node by node, in the same order
    sc = grid(5, sigma=0.3)
    domain = RiskDomain(sc, scenario_zones(sc))
    checked = []
    original = pbs_module._Search._finish

    def child(self, node, start):  # type: ignore[no-untyped-def]
        made = original(self, node, start)
        if made is not None:
            assert made.conflicts == tuple(domain.conflicts(made.solution))
            checked.append(len(made.conflicts))
        return made

    monkeypatch.setattr(pbs_module._Search, "_finish", child)
    got = pbs(domain, SearchOptions())
    assert got.status == "solved" and len(checked) >= 5 and max(checked) > 0


def test_merge_conflicts_is_a_recheck() -> None:
    # random plans of the grid, one robot changed at a time
    sc = grid(4, sigma=0.3)
    domain = RiskDomain(sc, scenario_zones(sc))
    key = conflict_order(domain)
    rng = random.Random(3)
    solution = {rid: domain.plan_single(rid, ()) for rid in domain.ids}
    held = tuple(domain.conflicts(solution))
    for _ in range(12):
        rid = rng.choice(domain.ids)
        t0 = rng.uniform(0.0, 20.0)
        solution[rid] = domain.plan_single(rid, (Box(t0, t0 + rng.uniform(1.0, 6.0), 20.0, 45.0),))
        held = merge_conflicts(held, (rid,), conflicts_of(domain, rid, solution), key)
        assert held == tuple(domain.conflicts(solution))


def test_pbs_is_deterministic_and_registered() -> None:
    sc = grid(5, sigma=0.3)
    a, b = plan(sc, "pbs"), plan(sc, "pbs")
    assert a.status == b.status == "solved"
    for rid in sc.ids:
        assert a.trajectories[rid].segments == b.trajectories[rid].segments
    assert a.settings["node_limit"] == 20000 and a.method == "pbs"


def test_pbs_orders_only_pairs_that_conflict() -> None:
    # 2n robots on the grid: an order of every pair would be n^2 pairs of h, v
    sc = grid(6, sigma=0.1)
    got = plan(sc, "pbs")
    assert got.status == "solved"
    assert 0 < got.stats["priority_pairs"] <= sum(1 for _ in itertools.combinations(sc.ids, 2))
    assert got.stats["nodes_expanded"] < 36
