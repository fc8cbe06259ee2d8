"""The coordinators on a domain that is not pvtplan's: a 4-connected grid world.

As libMultiRobotPlanning's example environment: agents move one cell per step
or wait, two agents may not be in one cell at once nor swap cells, and an
agent stays at its goal once there. Constraints are (cell, time) pairs. A swap
becomes a vertex conflict on the grid refined by half-steps: at odd half-steps
an agent is at the midpoint of its move, so cells are written in doubled
coordinates (cell (x, y) is point (2x, 2y) at even half-steps).

Costs are (makespan, sum of arrival times) in steps, worked out by hand in the
comments and cross-checked by a breadth-first search over joint states.
"""

from __future__ import annotations

import collections
import itertools
import time
from typing import Mapping, Sequence

import pytest

from pvtplan.coordinate.cbs import CbsStats, pcbs
from pvtplan.coordinate.contract import Conflict, Counters, Domain
from pvtplan.coordinate.prioritized import PrioritizedStats, prioritized
from pvtplan.coordinate.registry import COORDINATORS
from pvtplan.coordinate.search import SearchOptions, SearchResult
from pvtplan.errors import Infeasible

Cell = tuple[int, int]
Path = tuple[Cell, ...]  # the cell at each step; the agent stays at the last one
Con = tuple[Cell, int]  # (point in doubled coordinates, half-step)
MOVES = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))


def _at(path: Path, h: int) -> Cell:
    """Where the agent is at half-step h, in doubled coordinates."""
    a, b = path[min(h // 2, len(path) - 1)], path[min((h + 1) // 2, len(path) - 1)]
    return (a[0] + b[0], a[1] + b[1])


class GridWorld:
    """The toy Domain[Con, Path]: space-time BFS, vertex conflicts on the refined grid."""

    def __init__(self, rows: Sequence[str], agents: Mapping[str, tuple[Cell, Cell]], horizon: int = 30) -> None:
        self.free = {(x, y) for y, row in enumerate(rows) for x, ch in enumerate(row) if ch != "#"}
        self.agents, self.horizon, self.counters = dict(agents), horizon, Counters()
        self.ids = tuple(agents)
        self.pairs = tuple(itertools.combinations(self.ids, 2))

    def plan_single(self, rid: str, constraints: Sequence[Con]) -> Path:
        self.counters.low_level_calls += 1
        (start, goal), banned = self.agents[rid], set(constraints)
        last = max((h for p, h in banned if p == (2 * goal[0], 2 * goal[1])), default=-1)
        layers: list[dict[Cell, Cell]] = [{start: start}]  # per step: cell -> cell one step before
        for k in range(self.horizon + 1):
            if goal in layers[k] and 2 * k > last:  # it may stay at the goal from step k on
                path = [goal]
                for j in range(k, 0, -1):
                    path.append(layers[j][path[-1]])
                return tuple(reversed(path))
            nxt: dict[Cell, Cell] = {}
            for c, (dx, dy) in itertools.product(layers[k], MOVES):
                n = (c[0] + dx, c[1] + dy)
                if (n in self.free and n not in nxt and ((2 * n[0], 2 * n[1]), 2 * k + 2) not in banned
                        and ((c[0] + n[0], c[1] + n[1]), 2 * k + 1) not in banned):
                    nxt[n] = c
            layers.append(nxt)
        raise Infeasible(f"agent {rid!r} has no path within {self.horizon} steps")

    def conflicts(self, solution: Mapping[str, Path]) -> list[Conflict]:
        found = []
        for a, b in self.pairs:
            if a in solution and b in solution:
                self.counters.conflict_checks += 1
                n = 2 * max(len(solution[a]), len(solution[b]))
                hit = next((h for h in range(n) if _at(solution[a], h) == _at(solution[b], h)), None)
                if hit is not None:
                    found.append(Conflict(a, b, hit / 2, 1.0, _at(solution[a], hit)))
        return sorted(found, key=lambda c: c.t)  # stable: ties stay in the order of pairs

    def constraint(self, rid: str, other: str, other_traj: Path) -> tuple[Con, ...]:
        return tuple((_at(other_traj, h), h) for h in range(2 * self.horizon + 1))

    def cuts(self, rid: str, constraints: Sequence[Con], traj: Path) -> bool:
        return any(_at(traj, h) == p for p, h in constraints)

    def cost(self, solution: Mapping[str, Path]) -> tuple[float, float]:
        arrivals = [len(p) - 1 for p in solution.values()]
        return (float(max(arrivals)), float(sum(arrivals)))


# ---------------------------------------------------------------------------
# Independent references: the rules checked on cells, and the joint BFS.

def _valid(world: GridWorld, solution: Mapping[str, Path]) -> None:
    """Each path starts and ends where it should, moves to a free neighbour or
    waits; no two agents share a cell or swap (they stay at their goals)."""
    assert set(solution) == set(world.ids)
    for rid, path in solution.items():
        assert (path[0], path[-1]) == world.agents[rid]
        assert all(c in world.free for c in path)
        assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 1 for a, b in itertools.pairwise(path))
    steps = max(len(p) for p in solution.values()) + 1

    def cell(rid: str, k: int) -> Cell:
        return solution[rid][min(k, len(solution[rid]) - 1)]

    for a, b in itertools.combinations(world.ids, 2):
        for k in range(steps):
            assert cell(a, k) != cell(b, k), (a, b, k)
            assert not (cell(a, k) == cell(b, k + 1) and cell(a, k + 1) == cell(b, k)), (a, b, k)


def _joint_makespan(world: GridWorld) -> int | None:
    """Fewest steps for two agents to be at their goals together (BFS over cell pairs)."""
    (sa, ga), (sb, gb) = world.agents.values()
    dist = {(sa, sb): 0}
    queue = collections.deque([(sa, sb)])
    while queue:
        a, b = queue.popleft()
        if (a, b) == (ga, gb):
            return dist[(a, b)]
        for (ax, ay), (bx, by) in itertools.product(MOVES, MOVES):
            na, nb = (a[0] + ax, a[1] + ay), (b[0] + bx, b[1] + by)
            if (na in world.free and nb in world.free and na != nb and (na, nb) != (b, a)
                    and (na, nb) not in dist):
                dist[(na, nb)] = dist[(a, b)] + 1
                queue.append((na, nb))
    return None


# ---------------------------------------------------------------------------
# Named instances.

def junction() -> GridWorld:
    """A plus-shaped crossing: a goes left to right, b top to bottom; both
    shortest paths (2 steps) meet in the centre at step 1, and the only way
    round is to wait: one agent waits a step, so (makespan, sum) = (3, 2 + 3)."""
    return GridWorld(["#.#", "...", "#.#"], {"a": ((0, 1), (2, 1)), "b": ((1, 0), (1, 2))})


def corridor_pocket_near_b() -> GridWorld:
    """A corridor x = 0..4 with a pocket under x = 3; a goes 0 -> 4, b 4 -> 0.
    They cannot pass in the corridor, so one waits in the pocket.
    b hides: b 4,3,P at steps 0-2, stays in P while a passes x = 3 at step 3,
    is back at x = 3 at step 4 (a is at its goal), then 2, 1, 0: b arrives at 7,
    a at 4. a hiding costs more (a needs 6 moves and b cannot pass x = 3 before
    step 4, so b arrives at 7 and a at 6 or later). Optimum (7, 4 + 7)."""
    return GridWorld([".....", "###.#"], {"a": ((0, 0), (4, 0)), "b": ((4, 0), (0, 0))})


def corridor_pocket_middle() -> GridWorld:
    """The same corridor with the pocket under x = 2. b is at x = 2 at step 2
    and in the pocket at step 3 while a waits a step at x = 1 and passes:
    a 0,1,1,2,3,4 arrives at 5, b 4,3,2,P,2,1,0 at 6. Whoever hides needs 6
    moves, so the makespan is 6. But neither agent can avoid the other's whole
    straight run, which is what a constraint forbids."""
    return GridWorld([".....", "##.##"], {"a": ((0, 0), (4, 0)), "b": ((4, 0), (0, 0))})


def goal_on_the_way() -> GridWorld:
    """A corridor x = 0..4 with a pocket under x = 1: a goes from the pocket up
    to x = 1 (1 step), b from x = 4 to x = 0 (4 steps), through x = 1 at step 3.
    Once a is at its goal it stays and blocks b, so a must wait in the pocket
    until b has passed: a arrives at 4 (b is at x = 0 then). Optimum (4, 4 + 4).
    b is listed first, so prioritized planning (in id order) plans it first."""
    return GridWorld([".....", "#.###"], {"b": ((4, 0), (0, 0)), "a": ((1, 1), (1, 0))})


def _run(name: str, world: GridWorld, **options: object) -> SearchResult[Path]:
    opts = SearchOptions(**options)  # type: ignore[arg-type]
    return pcbs(world, opts) if name == "pcbs" else prioritized(world, opts)


def test_the_toy_is_a_domain() -> None:
    world: Domain[Con, Path] = junction()  # mypy checks this line against the Protocol
    assert world.pairs == (("a", "b"),)


@pytest.mark.parametrize("method", ["pcbs", "prior"])
@pytest.mark.parametrize("instance,cost", [(junction, (3.0, 5.0)), (corridor_pocket_near_b, (7.0, 11.0)),
                                           (goal_on_the_way, (4.0, 8.0))])
def test_known_costs(method: str, instance: object, cost: tuple[float, float]) -> None:
    world = instance()  # type: ignore[operator]
    got = _run(method, world)
    assert got.status == "solved" and got.failed is None and got.reason == ""
    assert world.cost(got.trajectories) == cost
    assert _joint_makespan(world) == cost[0]
    _valid(world, got.trajectories)
    assert world.conflicts(got.trajectories) == []


def test_registered_methods_are_the_same_callables() -> None:
    world = corridor_pocket_near_b()
    got = COORDINATORS["pcbs"](world, SearchOptions())
    assert got.status == "solved" and world.cost(got.trajectories) == (7.0, 11.0)
    alone = COORDINATORS["independent"](world, SearchOptions())
    # both straight down the corridor: 4 steps each, meeting at x = 2 at step 2
    assert alone.status == "solved" and world.cost(alone.trajectories) == (4.0, 8.0)
    assert [(c.a, c.b, c.t, c.where) for c in world.conflicts(alone.trajectories)] == [("a", "b", 2.0, (4, 0))]


def test_pcbs_search_on_the_pocket_near_b() -> None:
    # root conflict at x = 2; a cannot avoid b's whole straight run (child
    # infeasible), b can by hiding: one expansion, one child
    got = _run("pcbs", corridor_pocket_near_b())
    assert isinstance(got.stats, CbsStats)
    assert (got.stats.nodes_expanded, got.stats.nodes_generated, got.stats.children_infeasible) == (1, 2, 1)
    assert got.stats.residual_conflicts == 0


def test_pcbs_bypass_on_the_goal_on_the_way() -> None:
    # the root already has makespan 4 (b); a's child keeps it with no conflict
    # left, so it replaces the root's motion instead of branching
    got = _run("pcbs", goal_on_the_way())
    assert isinstance(got.stats, CbsStats)
    assert (got.stats.bypasses, got.stats.nodes_expanded, got.stats.nodes_generated) == (1, 1, 1)


def test_a_bad_priority_order_fails_in_search() -> None:
    # b first, straight: a would have to hide in the pocket before b passes
    # x = 3 at step 1, which it cannot
    world = corridor_pocket_near_b()
    got = _run("prior", world, order=("b", "a"))
    assert got.status == "infeasible" and got.failed == "search" and got.trajectories == {}
    assert got.reason.startswith("robot 'a' (priority 2 of 2) has no motion that avoids")
    assert isinstance(got.stats, PrioritizedStats)
    assert (got.stats.robots_planned, got.stats.failed_robot) == (1, "a")


@pytest.mark.parametrize("method", ["pcbs", "prior"])
def test_whole_trajectory_constraints_are_not_complete(method: str) -> None:
    # a solution exists (makespan 6) but neither agent can avoid the other's
    # whole straight run: both searches say infeasible, in the search phase
    world = corridor_pocket_middle()
    assert _joint_makespan(world) == 6
    got = _run(method, world)
    assert got.status == "infeasible" and got.failed == "search" and got.reason


def test_a_walled_in_agent_fails_at_the_root() -> None:
    world = GridWorld(["..#."], {"a": ((0, 0), (3, 0)), "b": ((1, 0), (0, 0))})
    for method in ("pcbs", "prior"):
        got = _run(method, world)
        assert got.status == "infeasible" and got.failed == "root"
        assert got.reason.startswith("robot 'a' cannot reach its goal even alone")


@pytest.mark.parametrize("method", ["pcbs", "prior"])
def test_a_past_deadline_is_a_time_limit(method: str) -> None:
    got = _run(method, junction(), deadline=time.perf_counter() - 1.0)
    assert got.status == "limit" and got.failed == "time" and "time limit" in got.reason


def test_node_limit() -> None:
    # the root is expanded (1 node); its child would be the solution
    got = _run("pcbs", corridor_pocket_near_b(), node_limit=1)
    assert got.status == "limit" and got.failed == "nodes"
    assert got.reason == "node limit of 1 reached (best open makespan 7.000 s)"
