"""pvtplan's conflict model, as a :class:`~.contract.Domain` for the coordinators.

:class:`RiskDomain` implements the Domain contract for pvtplan's Gaussian
noise model (DESIGN.md sections 3-4): a trajectory is a
:class:`pvtplan.Trajectory`, a constraint a path-time :class:`pvtplan.Box`;
conflicts are pairs whose per-instant conflict probability P_i(t) P_j(t)
exceeds p_eps at some zone (the conflict's ``where`` is its
:class:`pvtplan.ConflictZone`), and a constraint is the cover of the region
one robot's trajectory forbids to the other.
"""

from __future__ import annotations

import logging
import time
from typing import Iterable, Mapping, Protocol, Sequence

from ..model import Box, ConflictZone, Limits, Scenario, Trajectory
from ..risk import OccupancyCache, exceed_window, induced_region_cover, obstacle_cover, pair_conflict, pair_peak
from ..single import plan_motion
from ..tolerances import CUT_TOL, REL_TOL
from .contract import Conflict, Counters, Domain

log = logging.getLogger(__name__)


class SinglePlanner(Protocol):
    """A single-robot planner with :func:`pvtplan.single.plan_motion`'s signature.

    Returns the earliest motion avoiding ``obstacles``; raises
    :class:`pvtplan.Infeasible` when there is none.
    """

    def __call__(
        self,
        length: float,
        limits: Limits,
        obstacles: Iterable[Box] = (),
        v_start: float | tuple[float, float] = 0.0,
        v_goal: float | tuple[float, float] | None = None,
        t_start: float = 0.0,
        horizon: float | None = None,
    ) -> Trajectory: ...


class RiskDomain:
    """pvtplan's domain: Gaussian drift, conflict zones from geometry, cover boxes.

    zones: the conflict zones of each pair (:func:`pvtplan.geometry.scenario_zones`).
    planner: the single-robot planner (default :func:`pvtplan.single.plan_motion`).

    Results of the two costly primitives (a pair's peak probability and the
    region one trajectory induces) are cached by trajectory identity:
    trajectories are immutable and shared between search nodes, so a pair is
    only re-examined when one of its robots was re-planned.
    """

    def __init__(self, scenario: Scenario, zones: Mapping[tuple[str, str], Sequence[ConflictZone]],
                 planner: SinglePlanner = plan_motion) -> None:
        self.scenario = scenario
        self.planner = planner
        self.ids = scenario.ids
        self.counters = Counters()
        self.p_eps = scenario.safety.p_eps
        self.cover = scenario.safety.cover
        self._robots = {r.id: r for r in scenario.robots}
        self._order = {rid: k for k, rid in enumerate(self.ids)}
        # zones between each ordered pair, keyed both ways for lookup
        self._zones: dict[tuple[str, str], tuple[ConflictZone, ...]] = {}
        for (a, b), zs in zones.items():
            zs = tuple(zs)
            if zs:
                self._zones[(a, b)] = zs
                self._zones[(b, a)] = zs
        self.pairs: tuple[tuple[str, str], ...] = tuple(
            sorted({tuple(sorted(k, key=self._order.__getitem__)) for k in self._zones},  # type: ignore[misc]
                   key=lambda ab: (self._order[ab[0]], self._order[ab[1]]))
        )
        self.neighbours: dict[str, tuple[str, ...]] = {
            rid: tuple(o for o in self.ids if (rid, o) in self._zones) for rid in self.ids
        }
        self._static: dict[str, tuple[Box, ...]] = {}
        for r in scenario.robots:
            boxes: list[Box] = []
            for ob in scenario.obstacles_of(r.id):
                boxes.extend(obstacle_cover(ob.box(), r.sigma, r.t_start, self.p_eps, self.cover))
            self._static[r.id] = tuple(boxes)
        # keyed by id(); each entry holds its trajectories so no id is reused
        self._peak_cache: dict[tuple[int, int, int], tuple[Trajectory, Trajectory, tuple[float, float]]] = {}
        self._conflict_cache: dict[tuple[int, int, int], tuple[Trajectory, Trajectory, tuple[float, float] | None]] = {}
        self._region_cache: dict[tuple[str, str, int], tuple[Trajectory, tuple[Box, ...]]] = {}
        self._window_cache: dict[tuple[int, str, int], tuple[Trajectory, tuple[float, float]]] = {}
        # one trajectory's occupancy of a zone serves all the pairs it is in
        self._occupancies = OccupancyCache()

    # -- single robot -------------------------------------------------------
    def static_boxes(self, rid: str) -> tuple[Box, ...]:
        """Covers of the known obstacles in ``rid``'s plane."""
        return self._static[rid]

    def plan_single(self, rid: str, constraints: Sequence[Box]) -> Trajectory:
        """Earliest motion of ``rid`` avoiding its obstacles' covers and ``constraints``."""
        r = self._robots[rid]
        t0 = time.perf_counter()
        self.counters.low_level_calls += 1
        try:
            return self.planner(
                r.path_length,
                r.limits,
                obstacles=(*self._static[rid], *constraints),
                v_start=r.v_start,
                v_goal=r.v_goal,
                t_start=r.t_start,
                horizon=self.scenario.horizon,
            )
        finally:
            self.counters.low_level_time_s += time.perf_counter() - t0

    # -- pairs ----------------------------------------------------------------
    def _peak(self, zi: int, zone: ConflictZone, ta: Trajectory, tb: Trajectory) -> tuple[float, float]:
        key = (zi, id(ta), id(tb))
        hit = self._peak_cache.get(key)
        if hit is not None:
            return hit[2]
        ra, rb = self._robots[zone.a], self._robots[zone.b]
        t_peak, peak = pair_peak(ta, ra.sigma, zone.zone_a, tb, rb.sigma, zone.zone_b, cache=self._occupancies)
        result = (float(t_peak), float(peak))
        self._peak_cache[key] = (ta, tb, result)
        return result

    def _window(self, zone: ConflictZone, rid: str, traj: Trajectory) -> tuple[float, float]:
        """When ``rid`` moving along ``traj`` can be in its zone with probability
        above p_eps (a conservative hull; per trajectory, shared by its pairs)."""
        key = (id(zone), rid, id(traj))
        hit = self._window_cache.get(key)
        if hit is None:
            w = exceed_window(traj, self._robots[rid].sigma, zone.zone_of(rid), self.p_eps, cache=self._occupancies)
            hit = self._window_cache[key] = (traj, w)
        return hit[1]

    def _exceeds(self, zone: ConflictZone, ta: Trajectory, tb: Trajectory) -> tuple[float, float] | None:
        key = (id(zone), id(ta), id(tb))
        hit = self._conflict_cache.get(key)
        if hit is not None:
            return hit[2]
        # the product exceeds p_eps only where both factors do
        wa, wb = self._window(zone, zone.a, ta), self._window(zone, zone.b, tb)
        if max(wa[0], wb[0]) >= min(wa[1], wb[1]):
            self._conflict_cache[key] = (ta, tb, None)
            return None
        ra, rb = self._robots[zone.a], self._robots[zone.b]
        found = pair_conflict(ta, ra.sigma, zone.zone_a, tb, rb.sigma, zone.zone_b,
                              self.p_eps * (1.0 + REL_TOL), cache=self._occupancies)
        result = None if found is None else (float(found[0]), float(found[1]))
        self._conflict_cache[key] = (ta, tb, result)
        return result

    def conflicts(self, solution: Mapping[str, Trajectory]) -> list[Conflict]:
        """Every (pair, zone) whose conflict probability exceeds p_eps, earliest first."""
        t0 = time.perf_counter()
        found: list[Conflict] = []
        for a, b in self.pairs:
            if a not in solution or b not in solution:
                continue
            for zone in self._zones[(a, b)]:
                self.counters.conflict_checks += 1
                hit = self._exceeds(zone, solution[zone.a], solution[zone.b])
                if hit is not None:
                    found.append(Conflict(zone.a, zone.b, hit[0], hit[1], zone))
        found.sort(key=lambda c: (c.t, self._order[c.a], self._order[c.b]))
        self.counters.conflict_time_s += time.perf_counter() - t0
        return found

    def worst_peak(self, solution: Mapping[str, Trajectory]) -> float:
        """The largest per-instant conflict probability over all pairs and zones."""
        worst = 0.0
        for a, b in self.pairs:
            if a in solution and b in solution:
                for zone in self._zones[(a, b)]:
                    worst = max(worst, self._peak(id(zone), zone, solution[zone.a], solution[zone.b])[1])
        return worst

    def constraint(self, rid: str, other: str, other_traj: Trajectory) -> tuple[Box, ...]:
        """Covers, in ``rid``'s plane, of the regions ``other`` moving along ``other_traj`` forbids."""
        key = (rid, other, id(other_traj))
        hit = self._region_cache.get(key)
        if hit is not None:
            return hit[1]
        t0 = time.perf_counter()
        me, them = self._robots[rid], self._robots[other]
        boxes: list[Box] = []
        for zone in self._zones.get((rid, other), ()):
            boxes.extend(
                induced_region_cover(
                    other_traj,
                    them.sigma,
                    zone.zone_of(other),
                    zone.zone_of(rid),
                    me.sigma,
                    me.t_start,
                    self.p_eps,
                    cover=self.cover,
                    source=other,
                    cache=self._occupancies,
                )
            )
        result = tuple(b for b in boxes if not b.empty)
        self._region_cache[key] = (other_traj, result)
        self.counters.constraint_time_s += time.perf_counter() - t0
        return result


    def cuts(self, rid: str, constraints: Sequence[Box], traj: Trajectory) -> bool:
        """Whether ``traj`` passes through the interior of any of the boxes."""
        return enters(traj, constraints)

    def cost(self, solution: Mapping[str, Trajectory]) -> tuple[float, float]:
        """(makespan, sum of arrival times), s."""
        arrivals = [tr.arrival_time for tr in solution.values()]
        return (max(arrivals), sum(arrivals))


def enters(traj: Trajectory, boxes: Iterable[Box], tol: float = CUT_TOL) -> bool:
    """Whether ``traj`` passes through the interior of any box by more than ``tol``
    (the before/after rule: p is non-decreasing)."""
    for b in boxes:
        if b.empty:
            continue
        p_lo_t = float(traj.position(b.t_lo))
        p_hi_t = float(traj.position(b.t_hi))
        if not (p_lo_t >= b.p_hi - tol or p_hi_t <= b.p_lo + tol):
            return True
    return False


__all__ = ["Conflict", "Counters", "Domain", "REL_TOL", "RiskDomain", "SinglePlanner", "enters"]
