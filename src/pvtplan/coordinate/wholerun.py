"""Whole-run planning (``safety: {mode: whole-run, p_fleet: ...}``, docs/model.md 7).

The fleet's budget p_fleet bounds the chance that some pair conflicts at some
time during the run. By Boole's inequality it is enough that the pairs'
whole-run bounds (:func:`pvtplan.risk.pair_whole_run`) sum to at most
p_fleet, so the budget is split into one share per pair that can interact
(a pair with a conflict zone), and each share into one per zone of the pair.

:class:`WholeRunDomain` is :class:`~.domain.RiskDomain` with the whole-run
conflict model: a pair conflicts when its bound exceeds its share; the
constraint that resolves it is, per zone, one box in the constrained robot's
plane (:func:`pvtplan.risk.follower_box`) that keeps the zone's bound below
its share whichever way the robot passes it (after it: late enough behind
the zone; before it: early enough past it). A pair that respects such a box
is certified by the box itself (its bound is the box's certificate when that
is lower than the pair's own), so the search never chases a conflict its
constraint has already settled. Every coordinator plans against these boxes
unchanged.

Splitting the budget (:func:`plan_whole_run`): ``even`` gives every
interacting pair p_fleet / pairs; each pair then ends at or below its share,
so the plan is within budget by construction. ``adaptive`` starts there and
calibrates: the boxes certify a worst case, so a plan's pair bounds are
usually well below their shares, and what the guarantee needs is only that
they sum to at most p_fleet. Each round scales the shares of the pairs whose
constraint binds (bound at least _BINDING of the share) so that the bounds
would sum to _TARGET p_fleet if they grew in proportion, and plans again; a
round's plan counts only if its certified fleet bound is within p_fleet, and
the one with the shortest makespan (then the earliest) is returned.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any, Mapping, Sequence

from ..model import Box, ConflictZone, Plan, Scenario, Trajectory
from ..risk import BoxCertificate, ZoneRisk, follower_box, zone_whole_run
from ..single import plan_motion
from ..tolerances import CUT_TOL, REL_TOL
from .contract import Conflict
from .domain import RiskDomain, SinglePlanner

log = logging.getLogger(__name__)

Pair = tuple[str, str]

#: Rounds of the adaptive split (the first one is the even split).
ADAPTIVE_ROUNDS = 4
#: A pair whose bound is at least this fraction of its share is bound by it.
_BINDING = 0.05
#: The adaptive split aims the fleet's bound at this fraction of p_fleet...
_TARGET = 0.9
#: ...scaling the binding pairs' shares by at most this per round.
_GROWTH = 30.0
#: The least share a pair is given, as a fraction of p_fleet.
_FLOOR = 1e-6


def even_shares(pairs: Sequence[Pair], p_fleet: float) -> dict[Pair, float]:
    """p_fleet split evenly over the pairs that can interact."""
    if not pairs:
        return {}
    share = p_fleet / len(pairs)
    return {p: share for p in pairs}


def adapt_shares(shares: Mapping[Pair, float], bounds: Mapping[Pair, float], p_fleet: float,
                 target: float = _TARGET) -> dict[Pair, float]:
    """The next round's shares: the pairs at their share (bound at least
    _BINDING of it: their constraint binds) get theirs scaled by one factor,
    chosen so that the bounds, if they grew in proportion, would sum to
    ``target`` p_fleet; the others keep theirs (their bound does not need
    it). The factor is at most _GROWTH (and may be below 1 after a round
    that went over)."""
    binding = [p for p, s in shares.items() if bounds.get(p, 0.0) >= _BINDING * s]
    rest = sum(v for p, v in bounds.items() if p not in binding)
    grow = sum(bounds.get(p, 0.0) for p in binding)
    out = dict(shares)
    if not binding or grow <= 0.0:
        return out
    factor = min(_GROWTH, max((target * p_fleet - rest) / grow, 0.1))
    for p in binding:
        out[p] = min(shares[p] * factor, 0.5)
    return out


class WholeRunDomain(RiskDomain):
    """:class:`RiskDomain` with the whole-run conflict model (module docstring).

    shares: each pair's budget (default: p_fleet split evenly over
        :attr:`pairs`); each zone of a pair gets the pair's share divided by
        its number of zones.
    """

    def __init__(self, scenario: Scenario, zones: Mapping[Pair, Sequence[ConflictZone]],
                 planner: SinglePlanner = plan_motion, shares: Mapping[Pair, float] | None = None) -> None:
        super().__init__(scenario, zones, planner)
        self.p_fleet = scenario.safety.fleet_budget
        given = dict(shares) if shares is not None else even_shares(self.pairs, self.p_fleet)
        self.shares: dict[Pair, float] = {}
        for a, b in self.pairs:
            share = given.get((a, b), given.get((b, a)))
            if share is None or not share > 0.0:
                share = _FLOOR * self.p_fleet
            self.shares[(a, b)] = float(share)
        self._bounds: dict[tuple[int, int, int], tuple[Trajectory, Trajectory, ZoneRisk]] = {}
        self._boxes: dict[tuple[str, int, int], tuple[Trajectory, BoxCertificate]] = {}
        # the boxes each planned trajectory was planned against (by identity):
        # a trajectory planned against a certificate's boxes passes them, so
        # its pair is certified without building anything at check time
        self._made_with: dict[int, tuple[Trajectory, frozenset[int]]] = {}

    def plan_single(self, rid: str, constraints: Sequence[Box]) -> Trajectory:
        """As :meth:`RiskDomain.plan_single`, remembering the boxes it was planned against."""
        traj = super().plan_single(rid, constraints)
        self._made_with[id(traj)] = (traj, frozenset(id(b) for b in constraints))
        return traj

    # -- the budget -------------------------------------------------------
    def share(self, a: str, b: str) -> float:
        """The pair's budget."""
        return self.shares[(a, b)] if (a, b) in self.shares else self.shares[(b, a)]

    def zone_share(self, zone: ConflictZone) -> float:
        """A zone's budget: its pair's, split evenly over the pair's zones."""
        return self.share(zone.a, zone.b) / len(self._zones[(zone.a, zone.b)])

    # -- bounds -------------------------------------------------------------
    def zone_risk(self, zone: ConflictZone, ta: Trajectory, tb: Trajectory) -> ZoneRisk:
        """The zone's certified whole-run bound for these trajectories (cached)."""
        key = (id(zone), id(ta), id(tb))
        hit = self._bounds.get(key)
        if hit is not None:
            return hit[2]
        ra, rb = self._robots[zone.a], self._robots[zone.b]
        risk = zone_whole_run(ta, ra.sigma, zone.zone_a, tb, rb.sigma, zone.zone_b, zone.band_for(zone.b),
                              model_a=self._models[zone.a], model_b=self._models[zone.b], cache=self._occupancies)
        self._bounds[key] = (ta, tb, risk)
        return risk

    def _box(self, rid: str, other: str, zone: ConflictZone, other_traj: Trajectory) -> BoxCertificate:
        """The boxes ``other`` moving along ``other_traj`` puts in ``rid``'s
        plane at ``zone`` (cached: a function of the trajectory alone)."""
        key = (rid, id(zone), id(other_traj))
        hit = self._boxes.get(key)
        if hit is not None and hit[0] is other_traj:
            return hit[1]
        me, them = self._robots[rid], self._robots[other]
        cert = follower_box(other_traj, them.sigma, zone.zone_of(other), zone.zone_of(rid), me.sigma, me.t_start,
                            me.path_length, me.limits.v_max, self.zone_share(zone), model_i=self._models[other],
                            model_j=self._models[rid], cache=self._occupancies, source=other)
        self._boxes[key] = (other_traj, cert)
        return cert

    def zone_bound(self, zone: ConflictZone, ta: Trajectory, tb: Trajectory, certify: bool = True) -> tuple[float, float]:
        """(bound, time) of one zone: its own bound, or when that is above the
        zone's share (and ``certify``) the certificate of the boxes either
        robot's plan puts in the other's plane, if the other passes them; the
        time is when the second robot is planned to enter (for ordering)."""
        risk = self.zone_risk(zone, ta, tb)
        bound = risk.bound
        if certify and bound > self.zone_share(zone):
            for rid, mine, other_traj in ((zone.b, tb, ta), (zone.a, ta, tb)):
                cert = self._planned_against(rid, zone, mine, other_traj)
                got = cert.bound_for(mine, CUT_TOL) if cert is not None else None
                if got is not None:
                    bound = min(bound, got)
        return bound, risk.t

    def _planned_against(self, rid: str, zone: ConflictZone, mine: Trajectory,
                         other_traj: Trajectory) -> BoxCertificate | None:
        """The certificate of the boxes ``other_traj`` puts in ``rid``'s plane at
        ``zone``, when ``mine`` was planned against them (else None: the pair's
        own bound stands). A function of the two trajectories: each one's
        constraints are fixed when it is planned."""
        hit = self._boxes.get((rid, id(zone), id(other_traj)))
        made = self._made_with.get(id(mine))
        if hit is None or hit[0] is not other_traj or made is None or made[0] is not mine:
            return None
        cert = hit[1]
        if all(id(b) in made[1] for b in cert.boxes if not b.empty):
            return cert
        return None

    def pair_bounds(self, solution: Mapping[str, Trajectory]) -> dict[Pair, float]:
        """Every pair's whole-run bound (sum over its zones, capped at 1)."""
        out: dict[Pair, float] = {}
        for a, b in self.pairs:
            if a in solution and b in solution:
                total = sum(self.zone_bound(z, solution[z.a], solution[z.b])[0] for z in self._zones[(a, b)])
                out[(a, b)] = min(1.0, total)
        return out

    def fleet_bound(self, solution: Mapping[str, Trajectory]) -> float:
        """The fleet's whole-run bound: the sum of the pairs', capped at 1."""
        return min(1.0, sum(self.pair_bounds(solution).values()))

    # -- the Domain contract ---------------------------------------------
    def _pair_conflicts(self, a: str, b: str, ta: Trajectory, tb: Trajectory) -> tuple[Conflict, ...]:
        """The pair (a before b in ``ids``) as one conflict when its whole-run
        bound exceeds its share (``peak`` the bound, ``where`` the zone with
        the largest), else none; cached per pair of trajectories. What
        :meth:`conflicts` and :meth:`conflicts_of` of the base class report."""
        key = (a, b, id(ta), id(tb))
        hit = self._pair_cache.get(key)
        if hit is not None:
            return hit[2]
        rows = []
        for zone in self._zones[(a, b)]:
            self.counters.conflict_checks += 1
            za, zb = (ta, tb) if zone.a == a else (tb, ta)
            rows.append((zone, *self.zone_bound(zone, za, zb)))
        total = min(1.0, sum(r[1] for r in rows))
        found: tuple[Conflict, ...] = ()
        if total > self.share(a, b) * (1.0 + REL_TOL):
            zone, _bound, t = max(rows, key=lambda r: r[1])
            found = (Conflict(zone.a, zone.b, t if math.isfinite(t) else 0.0, total, zone),)
        self._pair_cache[key] = (ta, tb, found)
        return found

    def constraint(self, rid: str, other: str, other_traj: Trajectory) -> tuple[Box, ...]:
        """Per zone of the pair, the boxes in ``rid``'s plane that keep the zone's
        whole-run bound below its share given ``other``'s plan (either side
        certified: :func:`pvtplan.risk.follower_box`)."""
        key = (rid, other, id(other_traj))
        hit = self._region_cache.get(key)
        if hit is not None:
            return hit[1]
        t0 = time.perf_counter()
        boxes: list[Box] = []
        for zone in self._zones.get((rid, other), ()):
            boxes.extend(b for b in self._box(rid, other, zone, other_traj).boxes if not b.empty)
        result = tuple(boxes)
        self._region_cache[key] = (other_traj, result)
        self.counters.constraint_time_s += time.perf_counter() - t0
        return result


def verified_fleet_bound(scenario: Scenario, zones: Mapping[Pair, Sequence[ConflictZone]],
                         trajectories: Mapping[str, Trajectory]) -> float:
    """The fleet's whole-run bound as ``verify`` computes it (the sum over
    zones of :func:`pvtplan.verify.zone_run`, capped at 1): the check a plan
    made in whole-run mode must pass before it is returned as solved."""
    from ..verify import tracks, zone_band, zone_run, zones_list

    fleet = tracks(scenario, trajectories)
    total = 0.0
    for _key, _k, z in zones_list(scenario, zones):
        if z.a in fleet and z.b in fleet:
            total += zone_run(fleet[z.a], z.zone_a, fleet[z.b], z.zone_b, zone_band(z)).value
    return min(1.0, total)


def plan_whole_run(scenario: Scenario, method: str, planner: SinglePlanner | None, deadline: float | None,
                   settings: Mapping[str, Any], **kwargs: Any) -> Plan:
    """Plan in whole-run mode: one plan with the even split, or with the
    adaptive split :data:`ADAPTIVE_ROUNDS` plans, each through
    :func:`pvtplan.coordinate.plan` with a :class:`WholeRunDomain` whose
    shares come from the plan before (:func:`adapt_shares`), all within
    ``deadline``. Returns the solved plan
    with the shortest makespan (the first one when none is solved), its
    compute time the whole loop's; its stats record every round
    (``whole_run_rounds``) and the shares and pair bounds of the one kept."""
    from ..geometry import ZonesDeadline, scenario_zones
    from . import plan  # the entry point: one code path for limits, checks and stats

    t_begin = time.perf_counter()
    p_fleet = scenario.safety.fleet_budget
    record = {**settings, "mode": "whole-run", "p_fleet": p_fleet, "split": scenario.safety.split}
    try:
        zones = scenario_zones(scenario, deadline=deadline)
    except ZonesDeadline as exc:
        return Plan(scenario=scenario.name, method=method, status="limit", trajectories={}, reason=str(exc),
                    compute_time_s=time.perf_counter() - t_begin, stats={"failed_phase": "time"}, settings=record)

    first: Plan | None = None
    best: tuple[Plan, WholeRunDomain, dict[Pair, float]] | None = None
    kept: list[tuple[Plan, WholeRunDomain, dict[Pair, float]]] = []
    history: list[dict[str, Any]] = []
    shares: dict[Pair, float] | None = None
    for k in range(ADAPTIVE_ROUNDS if scenario.safety.split == "adaptive" else 1):
        if k and deadline is not None and time.perf_counter() >= deadline:
            break
        domain = WholeRunDomain(scenario, zones, shares=shares) if planner is None else \
            WholeRunDomain(scenario, zones, planner, shares=shares)
        result = plan(scenario, method, domain=domain, time_limit=None, deadline=deadline, **kwargs)
        first = first or result
        bounds = domain.pair_bounds(result.trajectories) if result.solved else {}
        fleet = min(1.0, sum(bounds.values()))
        # the even split is within budget by construction (every pair at most
        # its share, the shares summing to p_fleet); later rounds are checked
        within = result.solved and fleet <= p_fleet
        history.append({"round": k, "status": result.status, "makespan": result.makespan,
                        "fleet_bound": fleet if result.solved else None, "within_budget": within})
        if not result.solved and k == 0:
            break
        if within:
            kept.append((result, domain, bounds))
        if within and (best is None or (result.makespan or math.inf) < (best[0].makespan or math.inf) - 1e-9):
            best = (result, domain, bounds)
        if result.solved:
            new = adapt_shares(domain.shares, bounds, p_fleet)
        elif best is not None:  # too generous to be solved in time: halfway back
            new = {p: math.sqrt(v * best[1].shares.get(p, v)) for p, v in domain.shares.items()}
        else:
            break
        if new == domain.shares:
            break
        shares = new
    # one model everywhere: the plan returned must pass verify's independent
    # evaluation of the whole-run bound too (pvtplan.verify.wholerun, computed
    # apart from the planner's certificates); the shortest round that does
    checked: float | None = None
    refused: list[str] = []
    t_check, cpu_check = time.perf_counter(), time.process_time()
    if kept:
        kept.sort(key=lambda c: c[0].makespan or math.inf)  # stable: the earliest round among equals
        best = None
        for cand in kept:
            value = verified_fleet_bound(scenario, zones, cand[0].trajectories)
            if value <= p_fleet * (1.0 + REL_TOL):
                best, checked = cand, value
                break
            refused.append(f"{value:.4g}")
        if refused:
            log.warning("whole-run %s: %d round(s) within p_fleet by the planner's bound but not by verify's "
                        "(%s > %g)", method, len(refused), ", ".join(refused), p_fleet)
    t_check, cpu_check = time.perf_counter() - t_check, time.process_time() - cpu_check
    if best is not None:
        chosen, domain, bounds = best
        stats = {**chosen.stats, "whole_run_fleet_bound": min(1.0, sum(bounds.values())),
                 "whole_run_verified_bound": checked,
                 "whole_run_shares": {f"{a}|{b}": v for (a, b), v in domain.shares.items()},
                 "whole_run_pairs": {f"{a}|{b}": v for (a, b), v in bounds.items()}}
    else:
        assert first is not None
        chosen, stats = first, dict(first.stats)
        if refused:  # solved by the planner's bound, refused by verify's: not a plan to execute
            reason = (f"every plan within p_fleet {p_fleet:g} by the planner's certified bound is above it by "
                      f"verify's independent bound ({', '.join(refused)}); please report this instance")
            chosen = dataclasses.replace(chosen, status="infeasible", trajectories={}, reason=reason)
            stats["failed_phase"] = "check"
    stats["whole_run_rounds"] = history
    stats["whole_run_check_s"] = t_check  # wall, and CPU of this process
    stats["whole_run_check_cpu_s"] = cpu_check
    log.debug("whole-run %s: %d round(s), %.3f s", method, len(history), time.perf_counter() - t_begin)
    return dataclasses.replace(chosen, compute_time_s=time.perf_counter() - t_begin, stats=stats, settings=record)
