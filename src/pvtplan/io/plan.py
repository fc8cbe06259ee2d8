"""Plan files: JSON with ``"format": "pvtplan.plan/1"``.

A plan file that does not validate, or whose summary fields (makespan,
arrival times, path lengths) disagree with its segments, is ONE
:class:`InvalidPlan` naming the file, the robot and the field. A file larger
than :data:`~pvtplan.io.reading.MAX_PLAN_BYTES`, or whose ``stats`` or
``settings`` nest deeper than :data:`~pvtplan.io.reading.MAX_DEPTH`, is
refused before validation.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from pydantic import ValidationError

from ..errors import InvalidInput, InvalidPlan
from ..model import Plan, Scenario, Segment, Trajectory, shown
from .files import atomic_write_text
from .reading import MAX_PLAN_BYTES, ShapeError, check_shape, parse_json, read_input
from .schema import PlanIn, first_error

PLAN_FORMAT = "pvtplan.plan/1"


def _jsonable(value: Any) -> Any:
    """Plain JSON data: numpy scalars/arrays become numbers/lists, non-finite floats null."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return str(value)


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The ``pvtplan.plan/1`` JSON form of a plan."""
    robots = []
    for rid, tr in plan.trajectories.items():
        robots.append(
            {
                "id": rid,
                "path_length": tr.path_length,
                "t_start": tr.t_start,
                "arrival_time": tr.arrival_time,
                "segments": [
                    {"t": s.t, "p": s.p, "v": s.v, "a": s.a, "dt": s.dt} for s in tr.segments
                ],
            }
        )
    return {
        "format": PLAN_FORMAT,
        "scenario": plan.scenario,
        "method": plan.method,
        "status": plan.status,
        "reason": plan.reason,
        "makespan": plan.makespan,
        "sum_of_arrival_times": plan.sum_of_arrival_times,
        "compute_time_s": plan.compute_time_s,
        "stats": _jsonable(plan.stats),
        "settings": _jsonable(plan.settings),
        "robots": _jsonable(robots),
    }


def _agrees(stated: float, actual: float) -> bool:
    """A summary field of a plan file matches what its segments say."""
    return abs(stated - actual) <= 1e-6 * max(1.0, abs(actual))


def plan_from_dict(data: Any, source: str = "<dict>") -> Plan:
    """Validate a ``pvtplan.plan/1`` mapping and build the Plan (InvalidPlan on any problem)."""

    def fail(message: str) -> InvalidPlan:
        return InvalidPlan(f"{source}: {message}")

    if not isinstance(data, Mapping):
        raise fail(f"a plan must be a JSON object, got {type(data).__name__}")
    fmt = data.get("format")
    if fmt != PLAN_FORMAT:
        raise fail(f"format must be {PLAN_FORMAT!r}, got {shown(fmt)} (is this a pvtplan plan file?)")
    # the free-form parts may nest without end; the rest has a fixed shape pydantic checks
    for part in ("stats", "settings"):
        try:
            check_shape(data.get(part), string_keys=False)
        except ShapeError as exc:
            raise fail(f"{part}: {exc.message}") from None
    try:
        spec = PlanIn.model_validate(dict(data))
    except ValidationError as exc:
        raise fail(first_error(exc, data)) from None
    trajectories: dict[str, Trajectory] = {}
    for rs in spec.robots:
        if rs.id in trajectories:
            raise fail(f"robot {shown(rs.id)}: appears twice")
        try:
            trajectories[rs.id] = Trajectory(
                tuple(Segment(s.t, s.p, s.v, s.a, s.dt) for s in rs.segments)
            )
        except InvalidInput as exc:
            raise fail(f"robot {shown(rs.id)}: {exc}") from None
        tr = trajectories[rs.id]
        for name, stated, actual in (("path_length", rs.path_length, tr.path_length),
                                     ("t_start", rs.t_start, tr.t_start),
                                     ("arrival_time", rs.arrival_time, tr.arrival_time)):
            if stated is not None and not _agrees(stated, actual):
                raise fail(f"robot {shown(rs.id)}: {name} {stated:g} disagrees with its segments ({actual:.6g})")
    if trajectories:
        arrivals = [tr.arrival_time for tr in trajectories.values()]
        for name, stated, actual in (("makespan", spec.makespan, max(arrivals)),
                                     ("sum_of_arrival_times", spec.sum_of_arrival_times, sum(arrivals))):
            if stated is not None and not _agrees(stated, actual):
                raise fail(f"{name} {stated:g} disagrees with the robots' segments ({actual:.6g})")
    return Plan(
        scenario=spec.scenario,
        method=spec.method,
        status=spec.status,
        trajectories=trajectories,
        reason=spec.reason,
        compute_time_s=spec.compute_time_s,
        stats=dict(spec.stats),
        settings=dict(spec.settings),
    )


def save_plan(plan: Plan, path: str | os.PathLike[str]) -> None:
    """Write a plan as ``pvtplan.plan/1`` JSON, atomically."""
    text = json.dumps(plan_to_dict(plan), indent=1, allow_nan=False) + "\n"
    atomic_write_text(path, text)


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """Read and validate a plan file (FileNotFoundError if missing, InvalidPlan if malformed)."""
    p = Path(path)
    try:
        text = read_input(p, MAX_PLAN_BYTES)
    except InvalidInput as exc:
        raise InvalidPlan(str(exc)) from None
    try:
        data = parse_json(text, max_values=None)
    except json.JSONDecodeError as exc:
        raise InvalidPlan(f"{p}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except ShapeError as exc:
        raise InvalidPlan(f"{p}: {exc.message}") from None
    return plan_from_dict(data, source=str(p))


def check_plan_against(scenario: Scenario, plan: Plan, source: str = "plan") -> None:
    """Raise InvalidPlan when a plan names robots its scenario lacks, or
    when a solved plan misses a robot (a shallow match; pvtplan.verify checks the motion)."""
    ids = set(scenario.ids)
    unknown = [rid for rid in plan.trajectories if rid not in ids]
    if unknown:
        raise InvalidPlan(
            f"{source}: robot {unknown[0]!r} is not in scenario {scenario.name!r}"
            f" (robots: {', '.join(repr(i) for i in scenario.ids)})"
        )
    if plan.solved:
        missing = [rid for rid in scenario.ids if rid not in plan.trajectories]
        if missing:
            raise InvalidPlan(f"{source}: solved plan has no trajectory for robot {missing[0]!r}")
