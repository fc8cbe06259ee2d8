"""Scenario files (version 1, YAML or JSON): validation and building.

Every problem with a file is reported as ONE :class:`InvalidScenario` whose
message names the file, the robot (id, or index when the id is unusable) and
the field, e.g. ``"examples/x.yaml: robot 'h3': a_min must be < 0, got 0.5"``.

Work is bounded before it starts: the file's size (io/reading.py), then the
nesting and number of values, then the counts of robots, points and
obstacles (:data:`~pvtplan.io.schema.MAX_ROBOTS` and the others), and only
then validation; numbers outside the supported ranges (:data:`RANGES`,
docs/formats.md) are refused naming the field and the range.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping

from pydantic import ValidationError

from ..errors import InvalidInput, InvalidScenario
from ..geometry import floor_polygon
from ..model import KnownObstacle, Limits, Robot, Safety, Scenario, SpeedLimit, WorldObstacle, shown
from ..scenarios import SCENARIO_VERSION, scenario_to_dict, world_obstacle_boxes
from .files import atomic_write_text, dump_yaml
from .reading import MAX_SCENARIO_BYTES, ShapeError, check_shape, parse_file, read_input
from ..single import RANGE as PLANNER_RANGE
from .roadmap import add_edge_speeds, apply_roadmap
from .schema import (
    MAX_ALL_PATH_POINTS,
    MAX_OBSTACLES,
    MAX_PATH_POINTS,
    MAX_POLYGON_POINTS,
    MAX_ROBOTS,
    MAX_SPEED_LIMITS,
    ObstacleIn,
    RobotFieldsIn,
    RobotIn,
    ScenarioIn,
    first_error,
)

_LIMIT_FIELDS = ("v_min", "v_max", "a_min", "a_max")

#: The supported ranges of a scenario's numbers: (lowest, highest, unit).
#: Outside them the planner's tolerances (1e-9 m, 1e-12 s) or the float range
#: stop meaning what they say, so such files are refused instead of planned
#: wrongly. sigma may also be exactly 0 (no noise).
# The planner's own range (pvtplan.single.RANGE) bounds what a file may ask
# for: a file that loads must also plan, so the two cannot disagree.
_V, _A, _T, _LEN = PLANNER_RANGE.speed, PLANNER_RANGE.accel, PLANNER_RANGE.time, PLANNER_RANGE.length
RANGES: dict[str, tuple[float, float, str]] = {
    "length": (1e-3, 1e3, "m"),
    "width": (1e-3, 1e3, "m"),
    "path length": (max(1e-3, _LEN[0]), _LEN[1], "m"),
    "v_max": (_V[0], _V[1], "m/s"),
    "a_min": (-_A[1], -_A[0], "m/s^2"),
    "a_max": (_A[0], _A[1], "m/s^2"),
    "sigma": (1e-9, 100.0, ""),
    "t_start": (-_T, _T, "s"),
    "turn_speed": (_V[0], _V[1], "m/s"),
    "speed limit v_max": (_V[0], _V[1], "m/s"),
    "p_eps": (1e-12, 0.99, ""),
    "p_fleet": (1e-12, 0.99, ""),
    "horizon": (1e-3, _T, "s"),
    "obstacle t": (-_T, _T, "s"),
    "obstacle p": (-1e9, 1e9, "m"),
}

_Fail = Callable[[str], InvalidScenario]


def _range_text(key: str) -> str:
    lo, hi, unit = RANGES[key]
    top = "inf" if hi == math.inf else f"{hi:g}"
    return f"[{lo:g}, {top}]{' ' + unit if unit else ''}"


def _out_of_range(key: str, value: float) -> bool:
    lo, hi, _ = RANGES[key]
    return not lo <= value <= hi


def scenario_from_dict(data: Any, source: str = "<dict>") -> Scenario:
    """Validate a scenario mapping (the parsed content of a v1 file) and build it.

    ``source`` names the origin in error messages. Robots take every field
    from ``defaults`` unless they set it themselves; ``name`` defaults to the
    file stem (or ``"scenario"``).
    """
    return _from_dict(data, source, shape_checked=False)


def _from_dict(data: Any, source: str, shape_checked: bool) -> Scenario:
    def fail(message: str) -> InvalidScenario:
        return InvalidScenario(f"{source}: {message}")

    if not isinstance(data, Mapping):
        raise fail(f"a scenario must be a mapping of fields, got {type(data).__name__}")
    if not shape_checked:
        try:
            check_shape(data)
        except ShapeError as exc:
            raise fail(exc.message) from None
    version = data.get("version")
    if "version" in data and (type(version) is not int or version != SCENARIO_VERSION):
        raise fail(f"version must be {SCENARIO_VERSION}, got {shown(version)}")
    _check_sizes(data, fail)
    try:
        spec = ScenarioIn.model_validate(dict(data))
    except ValidationError as exc:
        raise fail(first_error(exc, data)) from None

    try:
        safety = Safety(p_eps=spec.safety.p_eps, cover=spec.safety.cover, zones=spec.safety.zones,
                        mode=spec.safety.mode, p_fleet=spec.safety.p_fleet, split=spec.safety.split)
    except InvalidInput as exc:
        raise fail(str(exc)) from None
    if _out_of_range("p_eps", safety.p_eps):
        raise fail(f"safety.p_eps must be in {_range_text('p_eps')} (the supported range), got {safety.p_eps:g}")
    if safety.p_fleet is not None and _out_of_range("p_fleet", safety.p_fleet):
        raise fail(f"safety.p_fleet must be in {_range_text('p_fleet')} (the supported range), got {safety.p_fleet:g}")
    if spec.horizon is not None and spec.horizon > 0 and _out_of_range("horizon", spec.horizon):
        raise fail(f"horizon must be in {_range_text('horizon')} (the supported range), got {spec.horizon:g}")

    spec, routing = apply_roadmap(spec, fail)  # routed robots get their paths
    defaults = spec.defaults
    robots: list[Robot] = []
    first_index: dict[str, int] = {}
    for k, rs in enumerate(spec.robots):
        who = f"robot {shown(rs.id)}" if rs.id else f"robots[{k}]"
        if rs.id in first_index:
            raise fail(f"robots[{k}]: duplicate id {shown(rs.id)} (also robots[{first_index[rs.id]}])")
        first_index[rs.id] = k
        robots.append(_build_robot(rs, defaults, who, fail))
    robots = add_edge_speeds(robots, routing, fail)

    obstacles: list[KnownObstacle] = []
    world: list[WorldObstacle] = []
    for k, ob in enumerate(spec.obstacles):
        built = _build_obstacle(k, ob, first_index, fail)
        if isinstance(built, WorldObstacle):
            world.append(built)
        else:
            obstacles.append(built)

    name = spec.name if spec.name is not None else _default_name(source)
    try:
        return Scenario(
            robots=tuple(robots),
            obstacles=tuple(obstacles) + world_obstacle_boxes(robots, world),
            safety=safety,
            horizon=spec.horizon,
            name=name,
            roadmap=routing.roadmap,
            world_obstacles=tuple(world),
        )
    except InvalidInput as exc:
        raise fail(str(exc)) from None


def _check_sizes(data: Mapping[str, Any], fail: _Fail) -> None:
    """Refuse inputs above the size limits by counting, before validating anything."""
    robots = data.get("robots")
    if isinstance(robots, list):
        if len(robots) > MAX_ROBOTS:
            raise fail(f"robots: {len(robots):,} robots, more than the supported {MAX_ROBOTS:,}")
        total = 0
        for k, raw in enumerate(robots):
            if not isinstance(raw, Mapping):
                continue
            rid = raw.get("id")
            who = f"robot {shown(rid)}" if isinstance(rid, str) and rid else f"robots[{k}]"
            path = raw.get("path")
            if isinstance(path, list):
                if len(path) > MAX_PATH_POINTS:
                    raise fail(f"{who}: path has {len(path):,} points, more than the supported {MAX_PATH_POINTS:,}")
                total += len(path)
            limits = raw.get("speed_limits")
            if isinstance(limits, list) and len(limits) > MAX_SPEED_LIMITS:
                raise fail(f"{who}: {len(limits):,} speed_limits, more than the supported {MAX_SPEED_LIMITS:,}")
        if total > MAX_ALL_PATH_POINTS:
            raise fail(f"robots: {total:,} path points in all, more than the supported {MAX_ALL_PATH_POINTS:,}")
    defaults = data.get("defaults")
    if isinstance(defaults, Mapping):
        limits = defaults.get("speed_limits")
        if isinstance(limits, list) and len(limits) > MAX_SPEED_LIMITS:
            raise fail(f"defaults: {len(limits):,} speed_limits, more than the supported {MAX_SPEED_LIMITS:,}")
    obstacles = data.get("obstacles")
    if isinstance(obstacles, list):
        if len(obstacles) > MAX_OBSTACLES:
            raise fail(f"obstacles: {len(obstacles):,} obstacles, more than the supported {MAX_OBSTACLES:,}")
        for k, raw in enumerate(obstacles):
            poly = raw.get("polygon") if isinstance(raw, Mapping) else None
            if isinstance(poly, list) and len(poly) > MAX_POLYGON_POINTS:
                raise fail(
                    f"obstacles[{k}]: polygon has {len(poly):,} points, more than the supported {MAX_POLYGON_POINTS:,}"
                )


def _build_obstacle(k: int, ob: ObstacleIn, robots: Mapping[str, int], fail: _Fail) -> KnownObstacle | WorldObstacle:
    where = f"obstacles[{k}]"
    t0, t1 = ob.t
    for name, value in (("t", t0), ("t", t1)):
        if math.isfinite(value) and _out_of_range("obstacle t", value):
            raise fail(f"{where}: {name} must lie in {_range_text('obstacle t')} (the supported range), "
                       f"got [{t0:g}, {t1:g}]")
    if ob.polygon is not None:
        if ob.robot is not None or ob.p is not None:
            raise fail(f"{where}: give either robot and p (a box on one robot's path) or polygon "
                       "(an area of the floor), not both")
        try:
            floor_polygon(ob.polygon)
            return WorldObstacle(polygon=tuple(ob.polygon), t=ob.t)
        except InvalidInput as exc:
            raise fail(f"{where}: {exc}") from None
    if ob.robot is None:
        raise fail(f"{where}: missing required field 'robot' (or give a polygon)")
    if ob.p is None:
        raise fail(f"{where}: missing required field 'p'")
    if ob.robot not in robots:
        known = ", ".join(shown(i) for i in list(robots)[:10]) + (", ..." if len(robots) > 10 else "")
        raise fail(f"{where}: robot {shown(ob.robot)} is not in the scenario (robots: {known})")
    if _out_of_range("obstacle p", ob.p[0]) or _out_of_range("obstacle p", ob.p[1]):
        raise fail(f"{where}: p must lie in {_range_text('obstacle p')} (the supported range), "
                   f"got [{ob.p[0]:g}, {ob.p[1]:g}]")
    try:
        return KnownObstacle(robot=ob.robot, p=ob.p, t=ob.t)
    except InvalidInput as exc:
        raise fail(f"{where}: {str(exc).split(': ', 1)[-1]}") from None


def _default_name(source: str) -> str:
    if source.startswith("<"):
        return "scenario"
    return Path(source).name.split(".")[0] or "scenario"


def _build_robot(rs: RobotIn, defaults: RobotFieldsIn, who: str, fail: _Fail) -> Robot:
    own = rs.model_fields_set

    def given(name: str) -> bool:
        return name in own or name in defaults.model_fields_set

    def pick(name: str) -> Any:
        if name in own:
            return getattr(rs, name)
        return getattr(defaults, name)

    def origin(name: str) -> str:
        return "" if name in own or name not in defaults.model_fields_set else " (from defaults)"

    def reword(message: str) -> str:
        # model.py prefixes robot-level messages with "robot 'id': "; strip it
        # so the prefix is ours (robot id or index), then say where the value came from.
        prefix = f"robot {shown(rs.id)}: "
        message = message.removeprefix(prefix)
        head = message.split(" ", 1)[0].split("[", 1)[0].split(".", 1)[0]
        return f"{who}: {message}{origin(head)}"

    limit_values = {n: pick(n) for n in _LIMIT_FIELDS if pick(n) is not None}
    try:
        limits = Limits(**limit_values)
    except InvalidInput as exc:
        raise fail(reword(str(exc))) from None

    kwargs: dict[str, Any] = {}
    for name in ("length", "width", "v_start", "sigma", "t_start", "at_start", "at_goal", "noise", "turn_angle"):
        value = pick(name)
        if value is not None:
            kwargs[name] = value
    # v_goal: None means "any speed"; an explicit null on the robot overrides a default.
    kwargs["v_goal"] = pick("v_goal")
    # turn_speed: an explicit null turns the rule off; left out, the model's default applies.
    if given("turn_speed"):
        kwargs["turn_speed"] = pick("turn_speed")
    raw_limits = pick("speed_limits") or []
    pieces: list[SpeedLimit] = []
    for j, sl in enumerate(raw_limits):
        try:
            pieces.append(SpeedLimit(sl.p[0], sl.p[1], sl.v_max))
        except InvalidInput as exc:
            text = str(exc).removeprefix("speed limit ")
            raise fail(f"{who}: speed_limits[{j}].{text}{origin('speed_limits')}") from None
    kwargs["speed_limits"] = tuple(pieces)
    try:
        robot = Robot(id=rs.id, path=tuple(rs.path or ()), limits=limits, **kwargs)
    except InvalidInput as exc:
        raise fail(reword(str(exc))) from None
    _check_robot_ranges(robot, who, origin, fail)
    return robot


def _check_robot_ranges(robot: Robot, who: str, origin: Callable[[str], str], fail: _Fail) -> None:
    """The supported ranges (RANGES) of a robot that the model accepted."""
    lim = robot.limits
    values: list[tuple[str, str, float]] = [
        ("length", "length", robot.length),
        ("width", "width", robot.width),
        ("v_max", "v_max", lim.v_max),
        ("a_min", "a_min", lim.a_min),
        ("a_max", "a_max", lim.a_max),
        ("t_start", "t_start", robot.t_start),
    ]
    if robot.sigma != 0.0:
        values.append(("sigma", "sigma", robot.sigma))
    if robot.turn_speed is not None:
        values.append(("turn_speed", "turn_speed", robot.turn_speed))
    for j, sl in enumerate(robot.speed_limits):
        values.append((f"speed_limits[{j}].v_max", "speed limit v_max", sl.v_max))
    for field, key, value in values:
        if _out_of_range(key, value):
            zero = "0 or " if key == "sigma" else ""
            raise fail(f"{who}: {field} must be {zero}in {_range_text(key)} (the supported range), "
                       f"got {value:g}{origin(field.split('[', 1)[0])}")
    if _out_of_range("path length", robot.path_length):
        raise fail(f"{who}: path is {robot.path_length:g} m long, shorter than the supported "
                   f"{RANGES['path length'][0]:g} m")


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a v1 scenario file (.yaml/.yml/.json; anything else is read as YAML).

    Raises FileNotFoundError when the file is missing and InvalidScenario
    (one message naming the file, robot and field) when it does not validate.
    """
    p = Path(path)
    try:
        text = read_input(p, MAX_SCENARIO_BYTES)
    except InvalidInput as exc:
        raise InvalidScenario(str(exc)) from None
    return _from_dict(parse_file(p, text, InvalidScenario), str(p), shape_checked=True)


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Write a scenario as a v1 file (JSON for .json, YAML otherwise), atomically.

    An obstacle window that never ends is ``.inf`` in YAML and ``null`` in JSON.
    """
    p = Path(path)
    data = scenario_to_dict(scenario)
    if p.suffix.lower() == ".json":
        for ob in data["obstacles"]:
            if ob["t"][1] == math.inf:
                ob["t"][1] = None
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    else:
        text = dump_yaml(data)
    atomic_write_text(p, text)
