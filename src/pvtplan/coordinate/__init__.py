"""Multi-robot coordination: one entry point, :func:`plan`, over three methods.

- ``independent``: every robot planned alone against its known obstacles
  (for scenarios without interaction; conflicts are counted, not resolved);
- ``prior``: prioritized planning (paper Algorithm 3), :mod:`.prioritized`;
- ``pcbs``: probabilistic conflict-based search (paper Algorithm 2), :mod:`.cbs`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Any, Sequence

from ..errors import Infeasible, InvalidInput
from ..geometry import scenario_zones
from ..model import COVERS, ZONE_MODELS, Plan, Scenario, Trajectory
from .cbs import pcbs
from .domain import Conflict, RiskDomain, plan_all_independent
from .prioritized import check_order, default_order, prioritized

log = logging.getLogger(__name__)

METHODS: tuple[str, ...] = ("independent", "prior", "pcbs")

#: Default search limits: a plan call always ends.
DEFAULT_TIME_LIMIT_S = 60.0
DEFAULT_NODE_LIMIT = 20000


def _conflict_rows(conflicts: Sequence[Conflict]) -> list[dict[str, Any]]:
    return [{"a": c.a, "b": c.b, "t": round(c.t, 6), "peak": c.peak} for c in conflicts]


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


def plan(
    scenario: Scenario,
    method: str = "pcbs",
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT_S,
    node_limit: int | None = DEFAULT_NODE_LIMIT,
    order: Sequence[str] | None = None,
    cover: str | None = None,
    zones: str | None = None,
) -> Plan:
    """Plan every robot of ``scenario`` with ``method`` (independent | prior | pcbs).

    time_limit: seconds of wall time for the whole call (None: no limit).
    node_limit: most constraint-tree nodes P-CBS expands (None: no limit).
    order: explicit priority order for ``prior`` (default: longest start-goal
        distance first, ties by id).
    cover, zones: override the scenario's ``safety.cover`` / ``safety.zones``.

    Never raises for an unsolvable scenario: the plan's ``status`` is
    ``infeasible`` or ``limit`` and ``reason`` says why.
    """
    if method not in METHODS:
        raise InvalidInput(f"method must be one of {METHODS}, got {method!r}")
    if time_limit is not None and not time_limit > 0:
        raise InvalidInput(f"time_limit must be > 0 s, got {time_limit}")
    if node_limit is not None and node_limit < 1:
        raise InvalidInput(f"node_limit must be >= 1, got {node_limit}")
    if order is not None and method != "prior":
        raise InvalidInput("order applies to method 'prior' only")
    scenario = with_safety(scenario, cover, zones)
    settings: dict[str, Any] = {
        "p_eps": scenario.safety.p_eps,
        "cover": scenario.safety.cover,
        "zones": scenario.safety.zones,
        "time_limit_s": time_limit,
    }
    if method == "prior":
        settings["order"] = list(check_order(order, scenario.ids) if order else default_order(scenario))
    if method == "pcbs":
        settings["node_limit"] = node_limit

    t_begin = time.perf_counter()
    deadline = None if time_limit is None else t_begin + time_limit
    zones_map = scenario_zones(scenario)
    t_zones = time.perf_counter()
    domain = RiskDomain(scenario, zones_map)
    n_zones = sum(len(z) for z in zones_map.values())

    status = "solved"
    reason = ""
    trajectories: dict[str, Trajectory] = {}
    extra: dict[str, Any] = {}
    residual: list[Conflict] = []
    t_root = t_zones
    try:
        if method == "prior":
            res = prioritized(domain, settings["order"], deadline)
            status, reason, trajectories = res.status, res.reason, res.trajectories
            extra.update(res.stats)
            t_root = time.perf_counter()
        else:
            root = plan_all_independent(domain)
            t_root = time.perf_counter()
            if method == "independent":
                trajectories = root
            else:
                cres = pcbs(domain, root, deadline, node_limit)
                status, reason, trajectories = cres.status, cres.reason, cres.trajectories
                residual = cres.residual
                extra.update(cres.stats)
    except Infeasible as exc:
        status, reason, trajectories = "infeasible", exc.reason, {}
        t_root = time.perf_counter()
    t_end = time.perf_counter()

    if trajectories:
        remaining = domain.conflicts(trajectories)
        extra["conflicts_remaining"] = len(remaining)
        if remaining:
            extra["remaining"] = _conflict_rows(remaining[:50])
            if method in ("prior", "pcbs") and not residual:
                # the plan says so in stats["conflicts_remaining"]; callers report it
                log.info("%s plan leaves %d pair(s) above p_eps", method, len(remaining))
    if residual:
        extra["residual"] = _conflict_rows(residual[:50])

    c = domain.counters
    stats: dict[str, Any] = {
        "robots": len(scenario.robots),
        "conflict_pairs": len(domain.pairs),
        "zones": n_zones,
        "low_level_calls": c.low_level_calls,
        "conflict_checks": c.conflict_checks,
        "time_zones_s": t_zones - t_begin,
        "time_root_s": t_root - t_zones,
        "time_search_s": t_end - t_root,
        "time_low_level_s": c.low_level_time_s,
        "time_conflicts_s": c.conflict_time_s,
        "time_constraints_s": c.constraint_time_s,
        **extra,
    }
    return Plan(
        scenario=scenario.name,
        method=method,
        status=status,  # type: ignore[arg-type]
        trajectories={rid: trajectories[rid] for rid in scenario.ids if rid in trajectories},
        reason=reason,
        compute_time_s=t_end - t_begin,
        stats=stats,
        settings=settings,
    )


__all__ = ["METHODS", "plan", "with_safety", "default_order"]
