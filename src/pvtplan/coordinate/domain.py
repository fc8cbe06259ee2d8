"""The multi-robot domain the coordinators search over.

The coordinators (:mod:`.cbs`, :mod:`.prioritized`) are generic: they ask a
:class:`Domain` to plan one robot under constraints, to find the earliest
conflict in a set of trajectories, and to turn a conflict into constraints.
:class:`RiskDomain` is the implementation for pvtplan's Gaussian noise model
(DESIGN.md sections 3-4): conflicts are pairs whose per-instant conflict
probability P_i(t) P_j(t) exceeds p_eps at some zone, and a constraint is the
cover of the region one robot's trajectory forbids to the other.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Mapping, Protocol, Sequence

from ..errors import Infeasible
from ..model import Box, ConflictZone, Scenario, Trajectory
from ..risk import exceed_window, induced_region_cover, obstacle_cover, pair_conflict, pair_peak
from ..single import plan_motion

log = logging.getLogger(__name__)

#: A pair counts as conflicting only above p_eps * (1 + REL_TOL): the covers
#: are closed at their boundary, where the product equals p_eps exactly.
REL_TOL = 1e-6


@dataclass(frozen=True)
class Conflict:
    """Robots a and b exceed the bound at ``zone``; ``t`` is the time of the peak."""

    a: str
    b: str
    zone: ConflictZone
    t: float
    peak: float


@dataclass
class Counters:
    """Work done by a domain, reported in plan stats."""

    low_level_calls: int = 0
    low_level_time_s: float = 0.0
    conflict_checks: int = 0
    conflict_time_s: float = 0.0
    constraint_time_s: float = 0.0


class Domain(Protocol):
    """What a coordinator needs to know about the robots."""

    ids: tuple[str, ...]
    counters: Counters

    def plan_single(self, rid: str, constraints: Sequence[Box]) -> Trajectory:
        """Time-optimal motion of ``rid`` avoiding its own obstacles and ``constraints``;
        raises Infeasible."""
        ...

    def conflicts(self, solution: Mapping[str, Trajectory]) -> list[Conflict]:
        """Every conflicting (pair, zone) in ``solution``, earliest first."""
        ...

    def constraint(self, rid: str, other: str, other_traj: Trajectory) -> tuple[Box, ...]:
        """Boxes in ``rid``'s plane that ``other`` moving along ``other_traj`` forbids."""
        ...


class RiskDomain:
    """pvtplan's domain: Gaussian drift, conflict zones from geometry, cover boxes.

    Results of the two costly primitives (a pair's peak probability and the
    region one trajectory induces) are cached by trajectory identity:
    trajectories are immutable and shared between search nodes, so a pair is
    only re-examined when one of its robots was re-planned.
    """

    def __init__(self, scenario: Scenario, zones: Mapping[tuple[str, str], Sequence[ConflictZone]]) -> None:
        self.scenario = scenario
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

    # -- single robot -------------------------------------------------------
    def static_boxes(self, rid: str) -> tuple[Box, ...]:
        """Covers of the known obstacles in ``rid``'s plane."""
        return self._static[rid]

    def plan_single(self, rid: str, constraints: Sequence[Box]) -> Trajectory:
        r = self._robots[rid]
        t0 = time.perf_counter()
        self.counters.low_level_calls += 1
        try:
            return plan_motion(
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
        t_peak, peak = pair_peak(ta, ra.sigma, zone.zone_a, tb, rb.sigma, zone.zone_b)
        result = (float(t_peak), float(peak))
        self._peak_cache[key] = (ta, tb, result)
        return result

    def _window(self, zone: ConflictZone, rid: str, traj: Trajectory) -> tuple[float, float]:
        """When ``rid`` moving along ``traj`` can be in its zone with probability
        above p_eps (a conservative hull; per trajectory, shared by its pairs)."""
        key = (id(zone), rid, id(traj))
        hit = self._window_cache.get(key)
        if hit is None:
            w = exceed_window(traj, self._robots[rid].sigma, zone.zone_of(rid), self.p_eps)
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
                              self.p_eps * (1.0 + REL_TOL))
        result = None if found is None else (float(found[0]), float(found[1]))
        self._conflict_cache[key] = (ta, tb, result)
        return result

    def conflicts(self, solution: Mapping[str, Trajectory]) -> list[Conflict]:
        t0 = time.perf_counter()
        found: list[Conflict] = []
        for a, b in self.pairs:
            if a not in solution or b not in solution:
                continue
            for zone in self._zones[(a, b)]:
                self.counters.conflict_checks += 1
                hit = self._exceeds(zone, solution[zone.a], solution[zone.b])
                if hit is not None:
                    found.append(Conflict(zone.a, zone.b, zone, hit[0], hit[1]))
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
                )
            )
        result = tuple(b for b in boxes if not b.empty)
        self._region_cache[key] = (other_traj, result)
        self.counters.constraint_time_s += time.perf_counter() - t0
        return result


def enters(traj: Trajectory, boxes: Sequence[Box], tol: float = 1e-7) -> bool:
    """Whether ``traj`` passes through the interior of any box (the before/after rule)."""
    for b in boxes:
        if b.empty:
            continue
        p_lo_t = float(traj.position(b.t_lo))
        p_hi_t = float(traj.position(b.t_hi))
        if not (p_lo_t >= b.p_hi - tol or p_hi_t <= b.p_lo + tol):
            return True
    return False


def plan_all_independent(domain: Domain) -> dict[str, Trajectory]:
    """Every robot planned alone; raises Infeasible naming the first that fails."""
    sol: dict[str, Trajectory] = {}
    for rid in domain.ids:
        try:
            sol[rid] = domain.plan_single(rid, ())
        except Infeasible as exc:
            raise Infeasible(f"robot {rid!r} cannot reach its goal even alone: {exc.reason}") from exc
    return sol
