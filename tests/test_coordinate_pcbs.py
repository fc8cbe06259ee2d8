"""P-CBS's bookkeeping (coordinate/cbs.py): nodes that keep only what changed,
conflicts re-checked only for the re-planned robot, duplicates found by hash
and confirmed exactly, an incumbent that prunes, and the memory per node."""

from __future__ import annotations

import time
import tracemalloc

from typing import Sequence

import pytest
from test_toy_domain import Con, GridWorld, Path, corridor_pocket_near_b, goal_on_the_way, junction

from pvtplan.coordinate import RiskDomain
from pvtplan.coordinate import cbs as cbs_module
from pvtplan.coordinate.cbs import CbsStats, pcbs
from pvtplan.coordinate.search import SearchOptions, SearchResult
from pvtplan.errors import Infeasible
from pvtplan.geometry import scenario_zones
from pvtplan.scenarios import grid


def _run(sc, **kw):  # type: ignore[no-untyped-def]
    domain = RiskDomain(sc, scenario_zones(sc))
    return domain, pcbs(domain, SearchOptions(**kw))


def test_every_node_holds_the_conflicts_a_full_check_finds(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = grid(6, sigma=0.3)
    domain = RiskDomain(sc, scenario_zones(sc))
    pushed = []
    original = cbs_module._Search.push

    def push(self, node):  # type: ignore[no-untyped-def]
        solution = node.solution(self.roots)
        assert node.conflicts == tuple(domain.conflicts(solution))  # every pair, every zone, same order
        assert node.cost == domain.cost(solution)
        pushed.append(node)
        return original(self, node)

    monkeypatch.setattr(cbs_module._Search, "push", push)
    got = pcbs(domain, SearchOptions())
    assert got.status == "solved" and len(pushed) > 20


def test_hash_collisions_are_told_apart_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    # every constraint set hashes alike when the modulus is 1 (the duplicate
    # table's and the low-level memo's): the exact comparison alone must keep
    # the search what it was
    sc = grid(6, sigma=0.5, zones="paper")
    _, normal = _run(sc)
    monkeypatch.setattr(cbs_module, "_MOD", 1)
    _, colliding = _run(sc)
    assert normal.status == colliding.status == "solved"
    assert isinstance(normal.stats, CbsStats) and isinstance(colliding.stats, CbsStats)
    assert (normal.stats.nodes_expanded, normal.stats.children_duplicate, normal.stats.low_level_reused) == (
        colliding.stats.nodes_expanded, colliding.stats.children_duplicate, colliding.stats.low_level_reused)
    assert normal.stats.low_level_reused > 0  # the memo's sets collide too, and are told apart
    for rid in sc.ids:
        assert normal.trajectories[rid].segments == colliding.trajectories[rid].segments


def test_constraints_are_shared_with_the_parent() -> None:
    # a child's chain ends in its parent's: nothing is copied along a branch
    sc = grid(5, sigma=0.3)
    domain = RiskDomain(sc, scenario_zones(sc))
    search = cbs_module._Search(domain, {rid: domain.plan_single(rid, ()) for rid in domain.ids}, SearchOptions(),
                                True, CbsStats(), None)
    got = search.run()
    assert got.status == "solved"
    nodes = [entry[-1] for entry in search.open] + list(search.seen.values())
    shared = 0
    for node in nodes:
        if node.parent is None or node.rid is None:
            continue
        up = node.parent.chain_of(node.rid)
        if node.chain is not None and node.chain is not up:
            assert node.chain[1] is up  # the new chunk on top of the parent's chain, not a copy
            shared += 1
    assert shared > 5


@pytest.mark.parametrize("instance,cost", [(junction, (3.0, 5.0)), (corridor_pocket_near_b, (7.0, 11.0)),
                                           (goal_on_the_way, (4.0, 8.0))])
def test_an_incumbent_prunes_what_cannot_beat_it(instance: object, cost: tuple[float, float]) -> None:
    world = instance()  # type: ignore[operator]
    worse = pcbs(world, SearchOptions(), incumbent=(cost[0] + 5.0, cost[1] + 5.0))
    assert worse.status == "solved" and world.cost(worse.trajectories) == cost
    same = pcbs(world, SearchOptions(), incumbent=cost)
    assert same.status == "infeasible" and same.failed == "search" and "beats the incumbent" in same.reason
    assert isinstance(same.stats, CbsStats) and same.stats.pruned_by_incumbent is not None
    assert same.stats.pruned_by_incumbent >= 1


def test_an_incumbent_on_the_grid_ends_the_search_sooner() -> None:
    sc = grid(8, sigma=0.3)
    _, free = _run(sc)
    assert free.status == "solved" and isinstance(free.stats, CbsStats)
    domain = RiskDomain(sc, scenario_zones(sc))
    bounded = pcbs(domain, SearchOptions(), incumbent=domain.cost(free.trajectories))
    assert bounded.status == "infeasible" and isinstance(bounded.stats, CbsStats)
    assert bounded.stats.nodes_expanded <= free.stats.nodes_expanded


def test_memory_per_node_is_small() -> None:
    # the search's own structures (nodes, constraint chains, conflict tuples,
    # the duplicate table), measured while the open list is alive: the
    # issue's figure for the old nodes (dict copies of every robot's
    # constraints and trajectory, a frozenset of every constraint) was 33 KB
    sc = grid(8, sigma=0.3)
    domain = RiskDomain(sc, scenario_zones(sc))
    roots = {rid: domain.plan_single(rid, ()) for rid in domain.ids}
    search = cbs_module._Search(domain, roots, SearchOptions(node_limit=60), True, CbsStats(), None)
    tracemalloc.start()
    try:
        got = search.run()
        snapshot = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    assert got.status == "limit"
    own = sum(stat.size for stat in snapshot.statistics("filename")
              if stat.traceback[0].filename.endswith(("coordinate/cbs.py", "coordinate/search.py")))
    per_node = own / search.stats.nodes_generated
    assert per_node < 1500, per_node  # measured: ~0.5 KB (before: ~1.9 KB, and ~31 KB with the domain caches)


def test_past_deadline_and_node_limit_still_end_it() -> None:
    sc = grid(6, sigma=0.5)
    _, late = _run(sc, deadline=time.perf_counter() - 1.0)
    assert late.status == "limit" and late.failed == "time"
    _, few = _run(sc, node_limit=3)
    assert isinstance(few, SearchResult) and few.status == "limit" and few.failed == "nodes"


def _plain_plan(self, rid, constraints, chain):  # type: ignore[no-untyped-def]
    # the search before the memo: the domain asked for every child
    try:
        return self.domain.plan_single(rid, constraints)
    except Infeasible:
        return None


@pytest.mark.parametrize("n,sigma,zones", [(6, 0.3, "geometric"), (8, 0.3, "geometric"), (6, 0.5, "paper")])
def test_planning_once_per_constraint_set_changes_nothing(monkeypatch: pytest.MonkeyPatch, n: int, sigma: float,
                                                         zones: str) -> None:
    # the memo serves a child from a set planned before: the tree, the costs
    # and the trajectories are those of asking the domain every time
    sc = grid(n, sigma=sigma, zones=zones)
    domain, memo = _run(sc)
    asked: list[tuple[str, frozenset[int]]] = []
    original = domain.plan_single

    def plan_single(rid, constraints):  # type: ignore[no-untyped-def]
        asked.append((rid, frozenset(map(id, constraints))))
        return original(rid, constraints)

    monkeypatch.setattr(domain, "plan_single", plan_single)
    again = pcbs(domain, SearchOptions())
    assert len(asked) == len(set(asked))  # never the same robot and constraint objects twice
    monkeypatch.setattr(cbs_module._Search, "_plan", _plain_plan)
    plain_domain, plain = _run(sc)
    for got in (memo, again):
        assert got.status == plain.status == "solved"
        assert isinstance(got.stats, CbsStats) and isinstance(plain.stats, CbsStats)
        assert (got.stats.nodes_expanded, got.stats.nodes_generated, got.stats.bypasses) == (
            plain.stats.nodes_expanded, plain.stats.nodes_generated, plain.stats.bypasses)
        for rid in sc.ids:
            assert got.trajectories[rid].segments == plain.trajectories[rid].segments
    assert isinstance(again.stats, CbsStats) and isinstance(plain.stats, CbsStats)
    assert plain.stats.low_level_reused == 0 and again.stats.low_level_reused > 0
    # every call the plain search made (the roots too) is made, or served from the memo
    assert len(asked) + again.stats.low_level_reused == plain_domain.counters.low_level_calls


class _Counting(GridWorld):
    """The junction, whose agent a cannot pass a wall constraint (infeasible), counting its calls."""

    def __init__(self) -> None:
        base = junction()
        super().__init__(["#.#", "...", "#.#"], base.agents)
        self.calls = 0

    def plan_single(self, rid: str, constraints: Sequence[Con]) -> Path:
        self.calls += 1
        if any(c[1] < 0 for c in constraints):
            raise Infeasible("walled in")
        return super().plan_single(rid, constraints)


def test_the_memo_matches_constraint_objects_not_equal_values() -> None:
    world = _Counting()
    search = cbs_module._Search(world, {rid: world.plan_single(rid, ()) for rid in world.ids}, SearchOptions(),
                                True, CbsStats(), None)
    world.calls = 0
    wall = (tuple([1, 1]), -1)  # built at run time: a new object each call
    same_wall = (tuple([1, 1]), -1)
    assert wall == same_wall and wall is not same_wall
    first = search._plan("a", (wall,), ((wall,), None))
    assert first is None and world.calls == 1
    assert search._plan("a", (wall,), ((wall,), None)) is None and world.calls == 1  # the answer kept, infeasible
    assert search._plan("a", (same_wall,), ((same_wall,), None)) is None and world.calls == 2  # other objects: asked
    step = (tuple([2, 2]), 2)
    went = search._plan("b", (step,), ((step,), None))
    assert went is not None and world.calls == 3
    assert search._plan("b", (step,), ((step,), None)) is went and world.calls == 3
    assert search._plan("a", (step,), ((step,), None)) is not None and world.calls == 4  # per robot
    assert search.stats.low_level_reused == 2
