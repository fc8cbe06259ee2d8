"""The ``roadmap`` of scenario files, and robots given by ``route`` or ``start``/``goal``.

Schema (docs/formats.md, "Roadmaps and routes")::

    roadmap:
      nodes: {a: [0, 0], b: [20, 0], c: [20, 15]}   # id: [x, y], m
      edges:
        - [a, b]                                     # one lane, both ways
        - [b, c, {lanes: 2, speed: 1.5}]             # options: one_way, lanes, speed
      lanes: 1            # optional: lanes of edges that do not say (1 or 2)
      lane_offset: 0.75   # optional, m: (widest routed robot's width + 0.5) / 2
    robots:
      - {id: r1, route: [a, b, c]}                   # or
      - {id: r2, start: c, goal: a}                  # shortest route

Each robot has exactly one of ``path``, ``route``, or ``start`` and ``goal``.
Routes become paths once, here: :func:`apply_roadmap` fills every routed
robot's ``path`` before the robots are built, :func:`add_edge_speeds` adds its
edges' speed limits after. Messages name the robot, the node or the edge; the
caller prefixes the file.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Annotated, Any, Callable, NamedTuple

from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict, Field, Strict, StrictBool, StrictInt, model_validator
from pydantic_core import PydanticCustomError

from ..errors import InvalidInput, InvalidScenario
from ..model import Robot
from ..roadmap import CLEARANCE, Edge, Node, Roadmap, RoutedPath, lane_offset_for

if TYPE_CHECKING:
    from .schema import RobotIn, ScenarioIn

__all__ = ["EdgeIn", "RoadmapIn", "Routing", "add_edge_speeds", "apply_roadmap", "roadmap_from_spec"]

_DEFAULT_WIDTH = 1.0  # Robot's default width, m
Fail = Callable[[str], InvalidScenario]


def _node_id(x: object) -> str:
    # YAML reads `1` as an integer: node ids may be written as numbers and mean their text
    if isinstance(x, str) and x:
        return x
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    raise PydanticCustomError("node_id", "must be a node id (a non-empty string), got {value}", {"value": repr(x)})


def _point(x: object) -> tuple[float, float]:
    if isinstance(x, (list, tuple)) and len(x) == 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in x
    ):
        return (float(x[0]), float(x[1]))
    raise PydanticCustomError("point", "must be an [x, y] pair of finite numbers, got {value}", {"value": repr(x)})


NodeIdIn = Annotated[str, BeforeValidator(_node_id)]
PointIn = Annotated[tuple[float, float], BeforeValidator(_point)]
Num = Annotated[float, Strict(), AllowInfNan(False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class EdgeIn(_Strict):
    """``[u, v]`` or ``[u, v, {one_way, lanes, speed}]``."""

    u: NodeIdIn
    v: NodeIdIn
    one_way: StrictBool = False
    lanes: StrictInt | None = None
    speed: Num | None = None

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, data: Any) -> Any:
        if isinstance(data, (list, tuple)) and len(data) == 2:
            return {"u": data[0], "v": data[1]}
        if isinstance(data, (list, tuple)) and len(data) == 3 and isinstance(data[2], dict):
            return {"u": data[0], "v": data[1], **data[2]}
        raise PydanticCustomError(
            "edge", "must be [u, v] or [u, v, {{one_way, lanes, speed}}], got {value}", {"value": repr(data)}
        )


class RoadmapIn(_Strict):
    nodes: dict[NodeIdIn, PointIn] = Field(min_length=1)
    edges: list[EdgeIn] = Field(min_length=1)
    lanes: StrictInt = 1
    lane_offset: Num | None = None


def roadmap_from_spec(spec: RoadmapIn, width: float = _DEFAULT_WIDTH) -> Roadmap:
    """The Roadmap of a validated ``roadmap`` block; ``width``: the widest robot
    on it, for the default lane offset. InvalidInput names the node or edge."""
    offset = spec.lane_offset if spec.lane_offset is not None else lane_offset_for(width, CLEARANCE)
    if isinstance(spec.lanes, bool) or spec.lanes not in (1, 2):
        raise InvalidInput(f"roadmap lanes must be 1 or 2, got {spec.lanes!r}")
    nodes = tuple(Node(nid, x, y) for nid, (x, y) in spec.nodes.items())
    edges = tuple(Edge(e.u, e.v, e.one_way, spec.lanes if e.lanes is None else e.lanes, e.speed) for e in spec.edges)
    return Roadmap(nodes, edges, offset)


class Routing(NamedTuple):
    """The scenario's roadmap (None without one) and each routed robot's path, by robot index."""

    roadmap: Roadmap | None
    routed: dict[int, RoutedPath]


def _who(rs: RobotIn, k: int) -> str:
    return f"robot {rs.id!r}" if rs.id else f"robots[{k}]"


def _given(rs: RobotIn) -> list[str]:
    return [name for name in ("path", "route", "start", "goal") if getattr(rs, name) is not None]


def apply_roadmap(spec: ScenarioIn, fail: Fail) -> tuple[ScenarioIn, Routing]:
    """``spec`` with every routed robot's ``path`` filled in from the roadmap.

    Checks that each robot has exactly one of path, route, or start and goal,
    that routes drive existing edges in allowed directions, and that every
    goal can be reached; ``fail`` turns a message into the error to raise.
    """
    given = [_given(rs) for rs in spec.robots]
    for k, (rs, names) in enumerate(zip(spec.robots, given)):
        who = _who(rs, k)
        if not names:
            raise fail(f"{who}: missing required field 'path' (or 'route', or 'start' and 'goal' on the roadmap)")
        routed = [n for n in names if n != "path"]
        if "path" in names and routed:
            raise fail(f"{who}: give one of path, route, or start and goal; got {' and '.join(names)}")
        if "route" in names and len(names) > 1:
            raise fail(f"{who}: give one of path, route, or start and goal; got {' and '.join(names)}")
        if routed in (["start"], ["goal"]):
            missing = "goal" if routed == ["start"] else "start"
            raise fail(f"{who}: {routed[0]} needs {missing} (or give a route or a path)")
        if routed and spec.roadmap is None:
            raise fail(f"{who}: {routed[0]} needs a roadmap (top-level 'roadmap' with nodes and edges)")
    if spec.roadmap is None:
        return spec, Routing(None, {})

    widths = [_width(spec, rs) for rs, names in zip(spec.robots, given) if "path" not in names]
    try:
        roadmap = roadmap_from_spec(spec.roadmap, max(widths, default=_DEFAULT_WIDTH))
    except InvalidInput as exc:
        raise fail(str(exc)) from None

    robots = list(spec.robots)
    routed_paths: dict[int, RoutedPath] = {}
    for k, rs in enumerate(spec.robots):
        if rs.path is not None:
            continue
        who = _who(rs, k)
        try:
            if rs.route is not None:
                rp = roadmap.route_path(rs.route)
            elif rs.start is not None and rs.goal is not None:
                rp = roadmap.route_path(roadmap.shortest_route(rs.start, rs.goal))
            else:  # the checks above leave no other case
                continue
        except InvalidInput as exc:
            raise fail(f"{who}: {exc}") from None
        routed_paths[k] = rp
        robots[k] = rs.model_copy(update={"path": list(rp.path)})
    return spec.model_copy(update={"robots": robots}), Routing(roadmap, routed_paths)


def _width(spec: ScenarioIn, rs: RobotIn) -> float:
    if rs.width is not None:
        return float(rs.width)
    if spec.defaults.width is not None:
        return float(spec.defaults.width)
    return _DEFAULT_WIDTH


def add_edge_speeds(robots: list[Robot], routing: Routing, fail: Fail) -> list[Robot]:
    """``robots`` with each routed robot's edge speed limits (those below its
    v_max) added to its ``speed_limits``."""
    out = list(robots)
    for k, rp in routing.routed.items():
        robot = out[k]
        who = f"robot {robot.id!r}"
        lim = robot.limits
        pieces = [sl for sl in rp.speed_limits if sl.v_max < lim.v_max]
        if not pieces:
            continue
        slow = [sl for sl in pieces if sl.v_max <= lim.v_min]
        if slow:
            raise fail(f"{who}: its route drives an edge with speed {slow[0].v_max:g} m/s, "
                       f"which must be > its v_min {lim.v_min:g}")
        if robot.speed_limits:
            raise fail(f"{who}: speed_limits cannot be combined with a route over edges with a speed; "
                       "give the edges their speeds instead")
        try:
            out[k] = dataclasses.replace(robot, speed_limits=tuple(pieces))
        except InvalidInput as exc:
            raise fail(f"{who}: {str(exc).removeprefix(f'{who}: ')}") from None
    return out
