"""pvtplan's conflict model, as a :class:`~.contract.Domain` for the coordinators.

:class:`RiskDomain` implements the Domain contract for pvtplan's Gaussian
noise model on the real-floor model of docs/model.md (presence before the
start and after the arrival, a noise clock per robot): a trajectory is a
:class:`pvtplan.Trajectory`, a constraint a path-time :class:`pvtplan.Box`;
conflicts are pairs whose per-instant conflict probability exceeds p_eps at
some zone (P_i(t) P_j(t) at a crossing, min(P_i P_j, gap probability) at a
following zone with a headway band: :mod:`pvtplan.risk.bands`; the
conflict's ``where`` is its :class:`pvtplan.ConflictZone`), and a constraint
is the cover of the region one robot's trajectory forbids to the other. Each robot's presence goes to
the single-robot planner too, and :meth:`RiskDomain.cuts` reads boxes with
the same presence rules as the planner.
"""

from __future__ import annotations

import inspect
import logging
import math
import time
from typing import Any, Callable, Iterable, Mapping, Protocol, Sequence

from ..errors import Infeasible
from ..model import AtGoal, AtStart, Box, ConflictZone, Limits, Robot, Scenario, Trajectory
from ..risk import (
    Occupancy,
    OccupancyCache,
    RobotModel,
    exceed_window,
    induced_region_cover,
    obstacle_cover,
    pair_conflict,
    pair_peak,
)
from ..risk.bands import BAND_STEP, band_cover, band_peak
from ..risk.occupancy import backward_segment
from ..single import plan_motion
from ..tolerances import CUT_TOL, DET_TOL, POS_TOL, REL_TOL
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


#: The keyword arguments that carry a robot's presence and speed limits to
#: the planner (docs/model.md, sections 2 and 5); a planner gets those it accepts.
_MODEL_KWARGS = ("at_goal", "at_start", "speed_limits")


def _accepted(planner: Callable[..., Any]) -> frozenset[str]:
    """Which of _MODEL_KWARGS ``planner`` takes (all of them with a **kwargs)."""
    try:
        params = inspect.signature(planner).parameters
    except (TypeError, ValueError):
        return frozenset()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return frozenset(_MODEL_KWARGS)
    return frozenset(k for k in _MODEL_KWARGS if k in params)


#: What pvtplan.single.plan_motion takes, looked up once.
_PLAN_MOTION_KWARGS = _accepted(plan_motion)


def planner_kwargs(robot: Robot, accepted: Iterable[str] = _PLAN_MOTION_KWARGS) -> dict[str, Any]:
    """The single-robot planner's arguments for ``robot`` (without obstacles):
    its limits, start and goal speeds (0 for a robot that stays), start time,
    and of its presence and speed limits those in ``accepted``."""
    kwargs: dict[str, Any] = {
        "v_start": robot.v_start,
        "v_goal": robot.goal_speed,
        "t_start": robot.t_start,
    }
    extra: dict[str, Any] = {
        "at_goal": robot.at_goal,
        "at_start": robot.at_start,
        "speed_limits": tuple((s.p_lo, s.p_hi, s.v_max) for s in robot.effective_speed_limits),
    }
    for key in _MODEL_KWARGS:
        if key in accepted and (key != "speed_limits" or extra[key]):
            kwargs[key] = extra[key]
    return kwargs


def free_duration(robot: Robot) -> float | None:
    """How long ``robot`` takes alone, without obstacles or horizon (s), as
    :func:`pvtplan.single.plan_motion` plans it; None when it cannot reach
    its goal even so."""
    try:
        return plan_motion(robot.path_length, robot.limits, (), **planner_kwargs(robot)).duration
    except Infeasible:
        return None



#: How far apart (s, m, m/s) two segments of a planned motion may join: well
#: above the planner's rounding, half of what verify accepts (its tol, 1e-6).
JOIN_TOL = 5e-7


def _broken_join(traj: Trajectory) -> int | None:
    """The first segment k of ``traj`` whose end does not meet segment k + 1's
    start (time, position, speed), or None."""
    segs = traj.segments
    for k in range(len(segs) - 1):
        g, h = segs[k], segs[k + 1]
        if abs(h.t - g.t_end) > JOIN_TOL or abs(h.p - g.p_end) > JOIN_TOL or abs(h.v - g.v_end) > JOIN_TOL:
            return k
    return None


class RiskDomain:
    """pvtplan's domain: Gaussian drift, conflict zones from geometry, cover boxes.

    zones: the conflict zones of each pair (:func:`pvtplan.geometry.scenario_zones`).
    planner: the single-robot planner (default :func:`pvtplan.single.plan_motion`).

    Each robot's presence and noise clock (``Robot.at_start``, ``at_goal``,
    ``noise``) go to the risk model and, with its speed limits, to the
    planner, when it takes them (:data:`_MODEL_KWARGS`).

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
        self._models = {r.id: RobotModel.of(r) for r in scenario.robots}
        # when a robot that parks on the time clock can arrive at the earliest
        # (its parked drift is at least the one it has then)
        self._arrive = {r.id: r.t_start + (free_duration(r) or 0.0) if r.at_goal == "stay" and r.noise == "time"
                        else r.t_start for r in scenario.robots}
        accepted = _PLAN_MOTION_KWARGS if planner is plan_motion else _accepted(planner)
        self._single_kwargs = {r.id: planner_kwargs(r, accepted) for r in scenario.robots}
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
                boxes.extend(obstacle_cover(ob.box(), r.sigma, r.t_start, self.p_eps, self.cover,
                                            model=self._models[r.id], length=r.path_length,
                                            arrive=self._arrive[r.id]))
            self._static[r.id] = tuple(boxes)
        # keyed by id(); each entry holds its trajectories so no id is reused
        self._peak_cache: dict[tuple[int, int, int], tuple[Trajectory, Trajectory, tuple[float, float]]] = {}
        self._region_cache: dict[tuple[str, str, int], tuple[Trajectory, tuple[Box, ...]]] = {}
        self._window_cache: dict[tuple[int, str, int], tuple[Trajectory, tuple[float, float]]] = {}
        # a pair's conflicts over all its zones, for one trajectory each: a
        # search node re-checks only the pairs whose trajectories changed
        self._pair_cache: dict[tuple[str, str, int, int], tuple[Trajectory, Trajectory, tuple[Conflict, ...]]] = {}
        self._planner_failed: set[str] = set()
        #: every robot waits at a station until it departs and leaves at its goal,
        #: with no horizon: the last robot planned can always wait until all the
        #: others are gone, so prioritized planning succeeds in any order (what
        #: contract.py calls ``any_order``; obstacles alone may still block a robot)
        self.any_order = scenario.horizon is None and all(
            r.at_start == "station" and r.at_goal == "leave" for r in scenario.robots)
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
            traj = self.planner(
                r.path_length,
                r.limits,
                obstacles=(*self._static[rid], *constraints),
                horizon=self.scenario.horizon,
                **self._single_kwargs[rid],
            )
        except RuntimeError as exc:
            # the planner's own consistency checks ("please report this
            # instance"): one robot's failure must not end a fleet's search
            if rid not in self._planner_failed:  # once per robot: searches ask again and again
                self._planner_failed.add(rid)
                log.warning("the single-robot planner failed for robot %r (%d constraints), treated as no motion "
                            "(said once per robot): %s", rid, len(constraints), exc)
            raise Infeasible(f"the single-robot planner failed: {exc}") from exc
        finally:
            self.counters.low_level_time_s += time.perf_counter() - t0
        if not all(math.isfinite(g.t + g.p + g.v + g.a + g.dt) for g in traj.segments):
            # a planner bug must not reach the risk model (which refuses such a
            # motion) nor a plan: the search treats it as no motion, and says so
            log.warning("the single-robot planner returned a motion with non-finite segments for robot %r "
                        "(%d constraints); treated as no motion", rid, len(constraints))
            raise Infeasible("the single-robot planner returned a motion with non-finite segments")
        broken = _broken_join(traj)
        if broken is not None:
            # likewise a motion whose segments do not join (seen once: time ran
            # back 0.26 s at a speed zone's end in whole-run mode); verify would reject the plan
            log.warning("the single-robot planner returned a motion whose segments %d and %d do not join for "
                        "robot %r (%d constraints); treated as no motion", broken, broken + 1, rid, len(constraints))
            raise Infeasible(f"the single-robot planner returned a motion whose segments {broken} and "
                             f"{broken + 1} do not join")
        back = backward_segment(traj)
        if back is not None:
            # a motion that runs backwards (seen once: -2.4e-8 m/s after a braking
            # phase of 1e-13 m, tests/data/backward_wait.json) would make the risk
            # model refuse the whole search as bad input
            seg = traj.segments[back]
            log.warning("the single-robot planner returned a motion whose segment %d runs backwards (v %.3g to "
                        "%.3g m/s, dt %.3g s) for robot %r (%d constraints); treated as no motion", back, seg.v,
                        seg.v_end, seg.dt, rid, len(constraints))
            raise Infeasible(f"the single-robot planner returned a motion whose segment {back} runs backwards")
        return traj

    # -- pairs ----------------------------------------------------------------
    def _peak(self, zi: int, zone: ConflictZone, ta: Trajectory, tb: Trajectory) -> tuple[float, float]:
        key = (zi, id(ta), id(tb))
        hit = self._peak_cache.get(key)
        if hit is not None:
            return hit[2]
        ra, rb = self._robots[zone.a], self._robots[zone.b]
        band = zone.band_for(zone.b)
        if band is not None:
            at = band_peak(self._occupancy(zone, zone.a, ta), self._occupancy(zone, zone.b, tb), band)
            assert at is not None
            t_peak, peak = at
        else:
            t_peak, peak = pair_peak(ta, ra.sigma, zone.zone_a, tb, rb.sigma, zone.zone_b,
                                     model_i=self._models[ra.id], model_j=self._models[rb.id], cache=self._occupancies)
        result = (float(t_peak), float(peak))
        self._peak_cache[key] = (ta, tb, result)
        return result

    def _occupancy(self, zone: ConflictZone, rid: str, traj: Trajectory, det_tol: float = DET_TOL) -> Occupancy:
        """``rid``'s occupancy of its interval of ``zone`` along ``traj`` (pair
        checks: with the pair-check tolerance), from the domain's cache."""
        return self._occupancies.get(traj, self._robots[rid].sigma, zone.zone_of(rid), model=self._models[rid],
                                     det_tol=det_tol, who=f"robot {rid!r}: ")

    def _window(self, zone: ConflictZone, rid: str, traj: Trajectory) -> tuple[float, float]:
        """When ``rid`` moving along ``traj`` can be in its zone with probability
        above p_eps (a conservative hull; per trajectory, shared by its pairs)."""
        key = (id(zone), rid, id(traj))
        hit = self._window_cache.get(key)
        if hit is None:
            w = exceed_window(traj, self._robots[rid].sigma, zone.zone_of(rid), self.p_eps,
                              model=self._models[rid], cache=self._occupancies)
            hit = self._window_cache[key] = (traj, w)
        return hit[1]

    def _exceeds(self, zone: ConflictZone, ta: Trajectory, tb: Trajectory) -> tuple[float, float] | None:
        """(time, peak) where ``zone``'s pair exceeds p_eps, or None (not cached:
        :meth:`_pair_conflicts` caches every zone of the pair at once)."""
        # the product exceeds p_eps only where both factors do
        wa, wb = self._window(zone, zone.a, ta), self._window(zone, zone.b, tb)
        if max(wa[0], wb[0]) >= min(wa[1], wb[1]):
            return None
        ra, rb = self._robots[zone.a], self._robots[zone.b]
        level = self.p_eps * (1.0 + REL_TOL)
        found: tuple[float, float] | None
        band = zone.band_for(zone.b)
        if band is not None:
            # a following zone: min(P_a P_b, gap probability), never above the product
            found = band_peak(self._occupancy(zone, zone.a, ta), self._occupancy(zone, zone.b, tb), band, level=level)
        else:
            found = pair_conflict(ta, ra.sigma, zone.zone_a, tb, rb.sigma, zone.zone_b, level,
                                  model_i=self._models[ra.id], model_j=self._models[rb.id], cache=self._occupancies)
        return None if found is None else (float(found[0]), float(found[1]))

    def _pair_conflicts(self, a: str, b: str, ta: Trajectory, tb: Trajectory) -> tuple[Conflict, ...]:
        """The zones of pair (a, b) (a before b in ``ids``) where ``ta`` and
        ``tb`` exceed p_eps, in zone order (cached per pair of trajectories)."""
        key = (a, b, id(ta), id(tb))
        hit = self._pair_cache.get(key)
        if hit is not None:
            return hit[2]
        found: list[Conflict] = []
        for zone in self._zones[(a, b)]:
            self.counters.conflict_checks += 1
            za, zb = (ta, tb) if zone.a == a else (tb, ta)
            got = self._exceeds(zone, za, zb)
            if got is not None:
                found.append(Conflict(zone.a, zone.b, got[0], got[1], zone))
        result = tuple(found)
        self._pair_cache[key] = (ta, tb, result)
        return result

    def _sorted(self, found: list[Conflict]) -> list[Conflict]:
        found.sort(key=lambda c: (c.t, self._order[c.a], self._order[c.b]))
        return found

    def conflicts(self, solution: Mapping[str, Trajectory]) -> list[Conflict]:
        """Every (pair, zone) whose conflict probability exceeds p_eps, earliest first."""
        t0 = time.perf_counter()
        found: list[Conflict] = []
        for a, b in self.pairs:
            if a in solution and b in solution:
                found.extend(self._pair_conflicts(a, b, solution[a], solution[b]))
        self.counters.conflict_time_s += time.perf_counter() - t0
        return self._sorted(found)

    def conflicts_of(self, rid: str, solution: Mapping[str, Trajectory]) -> list[Conflict]:
        """The conflicts between ``rid`` and the other robots of ``solution``,
        earliest first (as :meth:`conflicts` orders them): only ``rid``'s pairs
        are looked at."""
        t0 = time.perf_counter()
        found: list[Conflict] = []
        mine = solution[rid]
        for other in self.neighbours[rid]:
            theirs = solution.get(other)
            if theirs is not None:
                if self._order[rid] < self._order[other]:
                    found.extend(self._pair_conflicts(rid, other, mine, theirs))
                else:
                    found.extend(self._pair_conflicts(other, rid, theirs, mine))
        self.counters.conflict_time_s += time.perf_counter() - t0
        return self._sorted(found)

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
            product = induced_region_cover(
                other_traj,
                them.sigma,
                zone.zone_of(other),
                zone.zone_of(rid),
                me.sigma,
                me.t_start,
                self.p_eps,
                cover=self.cover,
                source=other,
                model_i=self._models[other],
                model_j=self._models[rid],
                length_j=me.path_length,
                arrive_j=self._arrive[rid],
                cache=self._occupancies,
            )
            band = zone.band_for(rid)
            if band is not None:
                # a following zone forbids only where the gap can close too: the
                # product's boxes cut down to the band's staircase (finer with tight)
                product = band_cover(self._occupancy(zone, other, other_traj, det_tol=0.0), band, product, me.sigma,
                                     self._models[rid], me.t_start, me.path_length, self.p_eps,
                                     step=BAND_STEP / 2 if self.cover == "tight" else BAND_STEP)
            boxes.extend(product)
        result = tuple(b for b in boxes if not b.empty)
        self._region_cache[key] = (other_traj, result)
        self.counters.constraint_time_s += time.perf_counter() - t0
        return result


    def unservable(self) -> list[str]:
        """Why some pairs conflict whatever their plans, one sentence each,
        naming the pair and the stretch (:mod:`.hopeless`): both robots stand
        at p = 0 without drift at a common instant (both present before their
        starts, or one appearing while the other still waits) inside their
        intervals of one zone and, for a following zone, inside its headway
        band (docs/model.md, section 4); or both park in one zone for ever
        with a drift the plan does not decide; or both park for ever and
        neither can drive past the other once it is parked. Empty when none does."""
        from .hopeless import unservable

        zones = {pair: self._zones[pair] for pair in self.pairs}
        return [u.message() for u in unservable(self.scenario, zones)]

    def cuts(self, rid: str, constraints: Sequence[Box], traj: Trajectory) -> bool:
        """Whether ``traj`` violates any of the boxes, read as the planner reads
        them for this robot's presence (see :func:`enters`)."""
        r = self._robots[rid]
        return enters(traj, constraints, at_start=r.at_start, at_goal=r.at_goal)

    def cost(self, solution: Mapping[str, Trajectory]) -> tuple[float, float]:
        """(makespan, sum of arrival times), s."""
        arrivals = [tr.arrival_time for tr in solution.values()]
        return (max(arrivals), sum(arrivals))


def enters(traj: Trajectory, boxes: Iterable[Box], tol: float = CUT_TOL, *, at_start: AtStart = "absent",
           at_goal: AtGoal = "leave") -> bool:
    """Whether ``traj`` passes through the interior of any box by more than ``tol``
    (the before/after rule: p is non-decreasing), with the robot's presence
    (docs/model.md, sections 2 and 6), as :func:`pvtplan.single.plan_motion`
    reads boxes:

    - boxes without positions in (0, L) never matter;
    - a robot ``present`` before its start stands at p = 0: a box over a time
      before t_start that covers p = 0 cuts it; an ``absent`` one does not
      exist then, so a box counts only from t_start on;
    - a robot that leaves is gone at its goal: boxes are clipped to p <= L; one
      that stays stands at p = L forever: a box across L cuts it unless it
      arrives after the box ends (the trajectory's clamped position is L from
      its arrival on).
    """
    length, t_start = traj.path_length, traj.t_start
    present, stay = at_start == "present", at_goal == "stay"
    for b in boxes:
        if b.empty or b.p_hi <= 0.0 or b.p_lo >= length:
            continue
        covers_start = b.p_lo < -POS_TOL and b.p_hi > POS_TOL
        if present and covers_start and b.t_lo < t_start:
            return True  # standing in it before the start
        if b.t_hi <= t_start:
            continue
        if covers_start and b.t_lo <= t_start:
            return True  # starting inside it
        p_hi = b.p_hi
        if not (stay and b.p_lo < length - POS_TOL and p_hi > length + POS_TOL):
            p_hi = min(p_hi, length)
        if p_hi - b.p_lo <= POS_TOL:
            continue
        t_lo = max(b.t_lo, t_start)
        if b.t_hi == math.inf and p_hi > length:
            return True  # parked inside it forever
        p_lo_t = float(traj.position(t_lo))
        p_hi_t = float(traj.position(b.t_hi))
        if not (p_lo_t >= p_hi - tol or p_hi_t <= b.p_lo + tol):
            return True
    return False


__all__ = ["Conflict", "Counters", "Domain", "REL_TOL", "RiskDomain", "SinglePlanner", "enters", "free_duration",
           "planner_kwargs"]
