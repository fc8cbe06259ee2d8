"""Multi-robot coordination: one entry point, :func:`plan`, over registered methods.

- ``independent``: every robot planned alone against its known obstacles
  (for scenarios without interaction; conflicts are counted, not resolved),
  :mod:`.independent`;
- ``prior``: prioritized planning (paper Algorithm 3), :mod:`.prioritized`;
- ``pcbs``: probabilistic conflict-based search (paper Algorithm 2), :mod:`.cbs`;
- ``pbs``: priority-based search (Ma et al. 2019), :mod:`.pbs`;
- ``lns``: PBS's plan, then large neighbourhood search until the limit
  (MAPF-LNS), :mod:`.lns`;
- ``auto``: a valid plan fast (PBS), then better ones until the limit (P-CBS
  on small fleets, LNS), :mod:`.auto`.

The methods see only a :class:`~.contract.Domain` (:mod:`.contract` states
the contract); :class:`~.domain.RiskDomain` is pvtplan's, built from the
scenario unless ``plan(domain=...)`` brings another. :mod:`.registry` maps
names to methods.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Any, Callable, Sequence

from ..errors import InvalidInput
from ..geometry import ZonesDeadline, scenario_zones
from ..model import COVERS, ZONE_MODELS, Plan, Scenario, Trajectory
from .contract import Conflict, Counters, Domain
from .domain import RiskDomain, SinglePlanner, free_duration
from .prioritized import check_order, default_order
from .registry import COORDINATORS, Method, register
from .search import Progress, SearchOptions, SearchResult, SearchStats, describe
from .wholerun import WholeRunDomain, plan_whole_run

log = logging.getLogger(__name__)

#: The built-in methods (:data:`.registry.COORDINATORS` also holds any registered later).
METHODS: tuple[str, ...] = tuple(COORDINATORS)

#: Default search limits: a plan call always ends.
DEFAULT_TIME_LIMIT_S = 60.0
DEFAULT_NODE_LIMIT = 20000

#: Conflicts listed in a plan's stats, at most (their count is always exact).
_MAX_LISTED = 50


def _conflict_rows(conflicts: Sequence[Conflict]) -> list[dict[str, Any]]:
    return [{"a": c.a, "b": c.b, "t": round(c.t, 6), "peak": c.peak} for c in conflicts[:_MAX_LISTED]]


def with_safety(scenario: Scenario, cover: str | None = None, zones: str | None = None,
                p_eps: float | None = None) -> Scenario:
    """The scenario with some safety settings replaced (None keeps the file's)."""
    safety = scenario.safety
    changes: dict[str, Any] = {}
    if cover is not None:
        if cover not in COVERS:
            raise InvalidInput(f"cover must be one of {COVERS}, got {cover!r}")
        changes["cover"] = cover
    if zones is not None:
        if zones not in ZONE_MODELS:
            raise InvalidInput(f"zones must be one of {ZONE_MODELS}, got {zones!r}")
        changes["zones"] = zones
    if p_eps is not None:
        changes["p_eps"] = p_eps
    if not changes:
        return scenario
    return dataclasses.replace(scenario, safety=dataclasses.replace(safety, **changes))


def _method(name: str) -> Method:
    method = COORDINATORS.get(name)
    if method is None:
        raise InvalidInput(f"method must be one of {tuple(COORDINATORS)}, got {name!r}")
    return method


def _settings(scenario: Scenario, method: Method, time_limit: float | None, node_limit: int | None,
              order: Sequence[str] | None, deadline: float | None) -> tuple[SearchOptions, dict[str, Any]]:
    """The coordinator's options and the plan's settings record; rejects options the method ignores."""
    if time_limit is not None and not time_limit > 0:
        raise InvalidInput(f"time_limit must be > 0 s, got {time_limit}")
    if node_limit is not None and node_limit < 1:
        raise InvalidInput(f"node_limit must be >= 1, got {node_limit}")
    if order is not None and "order" not in method.reads:
        users = [m.name for m in COORDINATORS.values() if "order" in m.reads]
        raise InvalidInput(f"order (--order) applies to method {' or '.join(map(repr, users))} only (--method "
                           f"{' or '.join(users)}), not to {method.name!r}")
    settings: dict[str, Any] = {
        "p_eps": scenario.safety.p_eps,
        "cover": scenario.safety.cover,
        "zones": scenario.safety.zones,
        "time_limit_s": time_limit,
    }
    if scenario.safety.whole_run:
        settings.update(mode="whole-run", p_fleet=scenario.safety.fleet_budget, split=scenario.safety.split)
    chosen: tuple[str, ...] | None = None
    if "order" in method.reads:
        chosen = check_order(order, scenario.ids) if order else default_order(scenario)
        settings["order"] = list(chosen)
    if "node_limit" in method.reads:
        settings["node_limit"] = node_limit
    return SearchOptions(deadline=deadline, node_limit=node_limit, order=chosen), settings


def _domain(scenario: Scenario, domain: Domain[Any, Trajectory] | None,
            planner: SinglePlanner | None, deadline: float | None) -> tuple[Domain[Any, Trajectory], int | None]:
    """The domain to search and its number of conflict zones (None when the caller brought it)."""
    if domain is not None:
        if planner is not None:
            raise InvalidInput("planner configures the default RiskDomain; pass planner or domain, not both")
        if sorted(domain.ids) != sorted(scenario.ids):
            raise InvalidInput(f"domain robots {list(domain.ids)} differ from the scenario's {list(scenario.ids)}")
        return domain, None
    zones = scenario_zones(scenario, deadline=deadline)
    kind = WholeRunDomain if scenario.safety.whole_run else RiskDomain  # docs/model.md 7
    built: Domain[Any, Trajectory] = kind(scenario, zones) if planner is None else kind(scenario, zones, planner)
    return built, sum(len(z) for z in zones.values())


def _final_check(domain: Domain[Any, Trajectory], method: Method,
                 result: SearchResult[Trajectory]) -> tuple[dict[str, Any], list[Conflict]]:
    """The conflicts left in the answer, looked at afresh: as plan stats, and the list."""
    stats: dict[str, Any] = {}
    remaining: list[Conflict] = []
    if result.trajectories:
        remaining = domain.conflicts(result.trajectories)
        stats["conflicts_remaining"] = len(remaining)
        if remaining:
            stats["remaining"] = _conflict_rows(remaining)
            if method.resolves and not result.residual:
                # the plan says so in stats["conflicts_remaining"]; callers report it
                log.info("%s plan leaves %d pair(s) above p_eps", method.name, len(remaining))
    if result.residual:
        stats["residual"] = _conflict_rows(result.residual)
    return stats, remaining


def _refusal(domain: Domain[Any, Trajectory], method: Method, result: SearchResult[Trajectory],
             remaining: Sequence[Conflict]) -> str | None:
    """Why a solved plan is not solved after all: a pair left above p_eps by a
    method that resolves conflicts, with a cover that is a true cover (every
    one but ``paper``, which the plan keeps with its conflicts in stats).
    None when the plan stands."""
    if result.status != "solved" or not method.resolves or not remaining:
        return None
    if getattr(domain, "cover", None) == "paper":
        return None
    worst = max(remaining, key=lambda c: c.peak)
    p_eps = getattr(domain, "p_eps", None)
    bound = f"p_eps = {p_eps:g}" if isinstance(p_eps, float) else "p_eps"
    more = f" ({len(remaining)} pairs and zones in all)" if len(remaining) > 1 else ""
    return (f"the search ended with robots {worst.a!r} and {worst.b!r} above {bound} at {describe(worst)}: "
            f"peak {worst.peak:.6g} at t = {worst.t:.6g} s{more}; the plan is refused, since its cover should "
            "have kept every pair below the bound")


#: A robot whose planned duration exceeds this many times its obstacle-free
#: duration gets a warning: it is most likely waiting for something that
#: never goes (a parked robot, an obstacle closed until further notice).
SLOW_FACTOR = 1000.0


def _slow_warnings(scenario: Scenario, trajectories: dict[str, Trajectory]) -> list[str]:
    out: list[str] = []
    for rid, tr in trajectories.items():
        robot = scenario.robot(rid)
        if tr.duration <= SLOW_FACTOR * robot.path_length / robot.limits.v_max:
            continue  # the free duration is at least L / v_max: no planner call needed
        free = free_duration(robot)
        if free is not None and free > 0.0 and tr.duration > SLOW_FACTOR * free:
            out.append(f"robot {rid!r} takes {tr.duration:.6g} s, {tr.duration / free:.3g} times its "
                       f"obstacle-free {free:.6g} s: it waits that long for something in its way (a robot "
                       "parked on its path, an obstacle closed for that long); check the scenario")
    for text in out:
        log.warning(text)
    return out


def _stats(scenario: Scenario, domain: Domain[Any, Trajectory], n_zones: int | None, time_zones_s: float,
           result: SearchResult[Trajectory], check: dict[str, Any]) -> dict[str, Any]:
    c: Counters = domain.counters
    search = result.stats.as_dict()
    stats: dict[str, Any] = {"robots": len(scenario.robots), "conflict_pairs": len(domain.pairs)}
    if n_zones is not None:
        stats["zones"] = n_zones
    stats.update({
        "low_level_calls": c.low_level_calls,
        "conflict_checks": c.conflict_checks,
        "time_zones_s": time_zones_s,
        "time_root_s": search.pop("time_root_s"),
        "time_search_s": search.pop("time_search_s"),
        "time_low_level_s": c.low_level_time_s,
        "time_conflicts_s": c.conflict_time_s,
        "time_constraints_s": c.constraint_time_s,
    })
    stats.update(search)
    if result.failed is not None:
        stats["failed_phase"] = result.failed
    stats.update(check)
    return stats


def plan(
    scenario: Scenario,
    method: str = "pcbs",
    *,
    domain: Domain[Any, Trajectory] | None = None,
    planner: SinglePlanner | None = None,
    time_limit: float | None = DEFAULT_TIME_LIMIT_S,
    node_limit: int | None = DEFAULT_NODE_LIMIT,
    order: Sequence[str] | None = None,
    cover: str | None = None,
    zones: str | None = None,
    deadline: float | None = None,
    progress: Callable[[Progress], None] | None = None,
) -> Plan:
    """Plan every robot of ``scenario`` with ``method`` (independent | prior | pcbs | pbs | lns | auto, or
    any registered).

    domain: the conflict model to search (default: a :class:`RiskDomain` of
        the scenario); its ids must be the scenario's. Its counters are
        reported as they stand after the run: pass a fresh one per call.
    planner: the single-robot planner of the default RiskDomain (default
        :func:`pvtplan.single.plan_motion`; same signature).
    time_limit: seconds of wall time for the whole call (None: no limit).
    node_limit: most nodes a tree search expands (P-CBS, PBS; each of
        auto's searches; None: no limit).
    order: explicit priority order for ``prior`` (default: longest start-goal
        distance first, ties by id).
    cover, zones: override the scenario's ``safety.cover`` / ``safety.zones``
        (for the default RiskDomain only).
    deadline: a ``time.perf_counter()`` value the call must end by, for a
        caller whose own clock started earlier (the CLI's covers reading the
        file); the earlier of it and ``time_limit`` applies.
    progress: called with a :class:`~.search.Progress` now and then (at most
        every 0.25 s) while the search runs (nodes, bound, best plan so far,
        conflicts left), for a display; the library itself prints nothing.

    Never raises for an unsolvable scenario: the plan's ``status`` is
    ``infeasible`` or ``limit``, ``reason`` says why and
    ``stats["failed_phase"]`` where (root | search | time | nodes | check).

    After the search every pair is checked afresh (``stats["conflicts_remaining"]``).
    A method that resolves conflicts never returns ``solved`` with a pair above
    p_eps under the ``safe`` or ``tight`` cover: such a plan is ``infeasible``
    (phase ``check``) with a reason naming the pair, the zone and the peak.
    Under ``paper`` (not always a cover) the plan stays ``solved`` with its
    conflicts in stats. A robot whose duration exceeds SLOW_FACTOR times its
    obstacle-free duration gets a warning in ``stats["warnings"]`` (also logged).
    """
    chosen = _method(method)
    if domain is not None and (cover is not None or zones is not None):
        raise InvalidInput("cover and zones configure the default RiskDomain; they do not apply to domain=")
    scenario = with_safety(scenario, cover, zones)
    t_begin = time.perf_counter()
    if time_limit is not None:
        deadline = t_begin + time_limit if deadline is None else min(deadline, t_begin + time_limit)
    options, settings = _settings(scenario, chosen, time_limit, node_limit, order, deadline)
    if progress is not None:
        options = dataclasses.replace(options, progress=progress)
    if domain is None and scenario.safety.whole_run:
        # the budget split over the pairs, calibrated over a few plans with split adaptive (coordinate/wholerun.py)
        return plan_whole_run(scenario, method, planner, deadline, settings, node_limit=node_limit, order=order,
                              progress=progress)
    try:
        searched, n_zones = _domain(scenario, domain, planner, deadline)
    except ZonesDeadline as exc:
        return Plan(scenario=scenario.name, method=method, status="limit", trajectories={}, reason=str(exc),
                    compute_time_s=time.perf_counter() - t_begin, stats={"failed_phase": "time"},
                    settings=settings)
    t_zones = time.perf_counter()
    blocked = searched.unservable() if chosen.resolves and isinstance(searched, RiskDomain) else []
    if blocked:
        # a pair in contact before anyone moves: no search can help
        return Plan(scenario=scenario.name, method=method, status="infeasible", trajectories={},
                    reason="; ".join(blocked), compute_time_s=time.perf_counter() - t_begin,
                    stats={"failed_phase": "root"}, settings=settings)
    result: SearchResult[Trajectory] = chosen(searched, options)
    t_end = time.perf_counter()
    check, remaining = _final_check(searched, chosen, result)
    status, reason = result.status, result.reason
    trajectories = {rid: result.trajectories[rid] for rid in scenario.ids if rid in result.trajectories}
    refused = _refusal(searched, chosen, result, remaining)
    if refused is not None:
        log.warning("%s", refused)
        status, reason, trajectories = "infeasible", refused, {}
        check["failed_phase"] = "check"
    warnings = _slow_warnings(scenario, trajectories)
    if warnings:
        check["warnings"] = warnings
    return Plan(
        scenario=scenario.name,
        method=method,
        status=status,
        trajectories=trajectories,
        reason=reason,
        compute_time_s=t_end - t_begin,
        stats=_stats(scenario, searched, n_zones, t_zones - t_begin, result, check),
        settings=settings,
    )


__all__ = ["COORDINATORS", "METHODS", "Conflict", "Domain", "Progress", "RiskDomain", "SearchOptions",
           "SearchResult", "SearchStats", "WholeRunDomain", "default_order", "plan", "register", "with_safety"]
