"""Scenario files (version 1, YAML or JSON): validation and building.

Every problem with a file is reported as ONE :class:`InvalidScenario` whose
message names the file, the robot (id, or index when the id is unusable) and
the field, e.g. ``"examples/x.yaml: robot 'h3': a_min must be < 0, got 0.5"``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

from pydantic import ValidationError

from ..errors import InvalidInput, InvalidScenario
from ..model import KnownObstacle, Limits, Robot, Safety, Scenario
from ..scenarios import SCENARIO_VERSION, scenario_to_dict
from .files import atomic_write_text, dump_yaml, parse, read_text
from .roadmap import add_edge_speeds, apply_roadmap
from .schema import RobotFieldsIn, RobotIn, ScenarioIn, first_error

_LIMIT_FIELDS = ("v_min", "v_max", "a_min", "a_max")


def scenario_from_dict(data: Any, source: str = "<dict>") -> Scenario:
    """Validate a scenario mapping (the parsed content of a v1 file) and build it.

    ``source`` names the origin in error messages. Robots take every field
    from ``defaults`` unless they set it themselves; ``name`` defaults to the
    file stem (or ``"scenario"``).
    """

    def fail(message: str) -> InvalidScenario:
        return InvalidScenario(f"{source}: {message}")

    if not isinstance(data, Mapping):
        raise fail(f"a scenario must be a mapping of fields, got {type(data).__name__}")
    version = data.get("version")
    if "version" in data and (type(version) is not int or version != SCENARIO_VERSION):
        raise fail(f"version must be {SCENARIO_VERSION}, got {version!r}")
    try:
        spec = ScenarioIn.model_validate(dict(data))
    except ValidationError as exc:
        raise fail(first_error(exc, data)) from None

    try:
        safety = Safety(p_eps=spec.safety.p_eps, cover=spec.safety.cover, zones=spec.safety.zones)
    except InvalidInput as exc:
        raise fail(str(exc)) from None

    spec, routing = apply_roadmap(spec, fail)  # routed robots get their paths
    defaults = spec.defaults
    robots: list[Robot] = []
    first_index: dict[str, int] = {}
    for k, rs in enumerate(spec.robots):
        who = f"robot {rs.id!r}" if rs.id else f"robots[{k}]"
        if rs.id in first_index:
            raise fail(f"robots[{k}]: duplicate id {rs.id!r} (also robots[{first_index[rs.id]}])")
        first_index[rs.id] = k
        robots.append(_build_robot(rs, defaults, who, fail))
    robots = add_edge_speeds(robots, routing, fail)

    obstacles: list[KnownObstacle] = []
    for k, ob in enumerate(spec.obstacles):
        if ob.robot not in first_index:
            known = ", ".join(repr(i) for i in first_index)
            raise fail(f"obstacles[{k}]: robot {ob.robot!r} is not in the scenario (robots: {known})")
        obstacles.append(KnownObstacle(robot=ob.robot, p=ob.p, t=ob.t))

    name = spec.name if spec.name is not None else _default_name(source)
    try:
        return Scenario(
            robots=tuple(robots),
            obstacles=tuple(obstacles),
            safety=safety,
            horizon=spec.horizon,
            name=name,
            roadmap=routing.roadmap,
        )
    except InvalidInput as exc:
        raise fail(str(exc)) from None


def _default_name(source: str) -> str:
    if source.startswith("<"):
        return "scenario"
    return Path(source).name.split(".")[0] or "scenario"


def _build_robot(rs: RobotIn, defaults: RobotFieldsIn, who: str, fail: Any) -> Robot:
    own = rs.model_fields_set

    def pick(name: str) -> Any:
        if name in own:
            return getattr(rs, name)
        return getattr(defaults, name)

    def origin(name: str) -> str:
        return "" if name in own or name not in defaults.model_fields_set else " (from defaults)"

    def reword(message: str) -> str:
        # model.py prefixes robot-level messages with "robot 'id': "; strip it
        # so the prefix is ours (robot id or index), then say where the value came from.
        prefix = f"robot {rs.id!r}: "
        message = message.removeprefix(prefix)
        head = message.split(" ", 1)[0]
        return f"{who}: {message}{origin(head)}"

    limit_values = {n: pick(n) for n in _LIMIT_FIELDS if pick(n) is not None}
    try:
        limits = Limits(**limit_values)
    except InvalidInput as exc:
        raise fail(reword(str(exc))) from None

    kwargs: dict[str, Any] = {}
    for name in ("length", "width", "v_start", "sigma", "t_start"):
        value = pick(name)
        if value is not None:
            kwargs[name] = value
    # v_goal: None means "any speed"; an explicit null on the robot overrides a default.
    kwargs["v_goal"] = pick("v_goal")
    try:
        return Robot(id=rs.id, path=tuple(rs.path or ()), limits=limits, **kwargs)
    except InvalidInput as exc:
        raise fail(reword(str(exc))) from None


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a v1 scenario file (.yaml/.yml/.json; anything else is read as YAML).

    Raises FileNotFoundError when the file is missing and InvalidScenario
    (one message naming the file, robot and field) when it does not validate.
    """
    p = Path(path)
    try:
        text = read_text(p)
    except InvalidInput as exc:
        raise InvalidScenario(str(exc)) from None
    return scenario_from_dict(parse(p, text, InvalidScenario), source=str(p))


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Write a scenario as a v1 file (JSON for .json, YAML otherwise), atomically."""
    p = Path(path)
    data = scenario_to_dict(scenario)
    if p.suffix.lower() == ".json":
        text = json.dumps(data, indent=2) + "\n"
    else:
        text = dump_yaml(data)
    atomic_write_text(p, text)
