"""The boundary schema of scenario and plan files (pydantic), and its messages.

Only shapes, types and the supported ranges of coordinates are checked
here; the domain rules (v_min < v_max, a_min < 0, ...) live in model.py's
constructors and the supported ranges of the other numbers in io/scenario.py. :func:`first_error` turns a
pydantic error into ONE line naming the robot (id, or index when the id is
unusable) and the field.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Mapping, Sequence

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictStr,
    ValidationError,
)
from pydantic_core import ErrorDetails, PydanticCustomError

from ..model import shown
from .reading import OutOfRange
from .roadmap import NodeIdIn, RoadmapIn


#: m. Path and polygon coordinates must lie within +-MAX_COORD (a floor of
#: 2,000 km: far beyond any fleet, and far from where squares of distances overflow).
MAX_COORD = 1e6

#: Input size limits (docs/formats.md, "Input limits"), checked on the parsed
#: data before any validation, so that a huge list costs no more than counting it.
MAX_ROBOTS = 2_000
MAX_PATH_POINTS = 10_000
MAX_ALL_PATH_POINTS = 200_000
MAX_OBSTACLES = 10_000
MAX_POLYGON_POINTS = 1_000
MAX_SPEED_LIMITS = 1_000


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_number(x: object) -> float:
    if isinstance(x, OutOfRange):
        size = "large" if x.too_large else "small (it would read as 0)"
        raise PydanticCustomError(
            "number_range", "is too {size} for a number (supported: within +-1.8e308), got {value}",
            {"size": size, "value": shown(x)},
        )
    if not _is_number(x):
        raise PydanticCustomError("number", "must be a number, got {value}", {"value": shown(x)})
    try:
        value = float(x)  # type: ignore[arg-type]
    except OverflowError:  # an int beyond the float range
        raise PydanticCustomError(
            "number_range", "is too large for a number (supported: within +-1.8e308), got {value}",
            {"value": shown(x)},
        ) from None
    if not math.isfinite(value):
        raise PydanticCustomError("finite", "must be finite, got {value}", {"value": shown(x)})
    return value


def _interval(x: object) -> float | tuple[float, float]:
    if _is_number(x) or isinstance(x, OutOfRange):
        return _check_number(x)
    if isinstance(x, (list, tuple)) and len(x) == 2 and all(_is_number(v) or isinstance(v, OutOfRange) for v in x):
        lo, hi = (_check_number(v) for v in x)
        return (lo, hi)
    raise PydanticCustomError(
        "interval", "must be a number or a [lo, hi] pair of numbers, got {value}", {"value": shown(x)}
    )


def _points(x: object, what: str) -> list[tuple[float, float]]:
    if not isinstance(x, (list, tuple)):
        raise PydanticCustomError(
            what, "must be a list of [x, y] points, got {value}", {"value": shown(x)}
        )
    points: list[tuple[float, float]] = []
    for k, pt in enumerate(x):
        if not (isinstance(pt, (list, tuple)) and len(pt) == 2
                and all(_is_number(v) or isinstance(v, OutOfRange) for v in pt)):
            raise PydanticCustomError(
                what, "point {k} must be an [x, y] pair of numbers, got {value}",
                {"k": k, "value": shown(pt)},
            )
        try:
            px, py = (_check_number(v) for v in pt)
        except PydanticCustomError as exc:
            raise PydanticCustomError(
                what, "point {k} {problem}", {"k": k, "problem": exc.message()}
            ) from None
        if not (abs(px) <= MAX_COORD and abs(py) <= MAX_COORD):
            raise PydanticCustomError(
                what, "point {k} must lie within +-{limit} m (the supported range), got {value}",
                {"k": k, "limit": f"{MAX_COORD:g}", "value": shown(pt)},
            )
        points.append((px, py))
    return points


def _path(x: object) -> list[tuple[float, float]]:
    return _points(x, "path")


def _polygon(x: object) -> list[tuple[float, float]]:
    points = _points(x, "polygon")
    if len(points) < 3:
        raise PydanticCustomError(
            "polygon", "needs at least 3 points, got {n}", {"n": len(points)}
        )
    return points


def _pair(x: object) -> tuple[float, float]:
    if isinstance(x, (list, tuple)) and len(x) == 2 and all(_is_number(v) or isinstance(v, OutOfRange) for v in x):
        lo, hi = (_check_number(v) for v in x)
        if lo > hi:
            raise PydanticCustomError(
                "pair", "must have lo <= hi, got [{lo}, {hi}]", {"lo": lo, "hi": hi}
            )
        return (lo, hi)
    raise PydanticCustomError(
        "pair", "must be a [lo, hi] pair of numbers, got {value}", {"value": shown(x)}
    )


def _window(x: object) -> tuple[float, float]:
    """[t0, t1] with t1 possibly .inf (YAML), Infinity or null (JSON): until further notice."""
    if isinstance(x, (list, tuple)) and len(x) == 2:
        end = x[1]
        if end is None or (isinstance(end, float) and end == math.inf):
            lo = _check_number(x[0])
            return (lo, math.inf)
    return _pair(x)


Num = Annotated[float, BeforeValidator(_check_number)]
IntervalIn = Annotated[float | tuple[float, float], BeforeValidator(_interval)]
PathIn = Annotated[list[tuple[float, float]], BeforeValidator(_path)]
PolygonIn = Annotated[list[tuple[float, float]], BeforeValidator(_polygon)]
PairIn = Annotated[tuple[float, float], BeforeValidator(_pair)]
WindowIn = Annotated[tuple[float, float], BeforeValidator(_window)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SpeedLimitIn(_Strict):
    p: PairIn
    v_max: Num


class RobotFieldsIn(_Strict):
    length: Num | None = None
    width: Num | None = None
    v_min: Num | None = None
    v_max: Num | None = None
    a_min: Num | None = None
    a_max: Num | None = None
    v_start: IntervalIn | None = None
    v_goal: IntervalIn | None = None
    sigma: Num | None = None
    t_start: Num | None = None
    at_start: Literal["present", "absent", "station"] | None = None
    at_goal: Literal["stay", "leave"] | None = None
    noise: Literal["time", "distance"] | None = None
    speed_limits: list[SpeedLimitIn] | None = None
    turn_speed: Num | None = None
    turn_angle: Num | None = None


class RobotIn(RobotFieldsIn):
    id: StrictStr
    # exactly one of path, route, or start and goal (checked in io/roadmap.py)
    path: PathIn | None = None
    route: list[NodeIdIn] | None = None
    start: NodeIdIn | None = None
    goal: NodeIdIn | None = None


class SafetyIn(_Strict):
    p_eps: Num = 0.01
    cover: Literal["paper", "safe", "tight"] = "safe"
    zones: Literal["geometric", "paper"] = "geometric"
    mode: Literal["per-instant", "whole-run"] = "per-instant"
    p_fleet: Num | None = None
    split: Literal["even", "adaptive"] = "adaptive"


class ObstacleIn(_Strict):
    """A box on one robot's path (robot, p) or an area of the floor (polygon),
    closed during t; which of the two is checked in io/scenario.py."""

    robot: StrictStr | None = None
    p: PairIn | None = None
    polygon: PolygonIn | None = None
    t: WindowIn


class ScenarioIn(_Strict):
    version: Literal[1]
    name: StrictStr | None = None
    defaults: RobotFieldsIn = Field(default_factory=RobotFieldsIn)
    safety: SafetyIn = Field(default_factory=SafetyIn)
    horizon: Num | None = None
    robots: list[RobotIn] = Field(min_length=1)
    obstacles: list[ObstacleIn] = Field(default_factory=list)
    roadmap: RoadmapIn | None = None


class SegmentIn(_Strict):
    t: Num
    p: Num
    v: Num
    a: Num
    dt: Annotated[Num, Field(ge=0)]


class PlanRobotIn(_Strict):
    id: StrictStr
    path_length: Num | None = None
    t_start: Num | None = None
    arrival_time: Num | None = None
    segments: list[SegmentIn] = Field(min_length=1)


class PlanIn(_Strict):
    # Unknown top-level keys are tolerated (forward-compatible readers);
    # the per-robot and per-segment records stay strict.
    model_config = ConfigDict(extra="ignore", frozen=True)

    format: Literal["pvtplan.plan/1"]
    scenario: StrictStr
    method: StrictStr
    status: Literal["solved", "infeasible", "limit"]
    reason: StrictStr = ""
    makespan: Num | None = None
    sum_of_arrival_times: Num | None = None
    compute_time_s: Num = 0.0
    stats: dict[str, Any] = Field(default_factory=dict)
    settings: dict[str, Any] = Field(default_factory=dict)
    robots: list[PlanRobotIn] = Field(default_factory=list)


# --------------------------------------------------------------------------
# Error messages


def _who(raw: object, index: int) -> str:
    """'robot <id>' when the raw record has a usable id, else 'robots[<index>]'."""
    if isinstance(raw, Mapping) and isinstance(raw.get("id"), str) and raw["id"]:
        return f"robot {shown(raw['id'])}"
    return f"robots[{index}]"


def _loc_text(loc: Sequence[int | str]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else part
    return out


def _describe(err: ErrorDetails, data: object) -> str:
    """One human line for one pydantic error, naming the robot and the field."""
    loc = list(err["loc"])
    where = ""
    if len(loc) >= 2 and loc[0] == "robots" and isinstance(loc[1], int):
        raw_list = data.get("robots") if isinstance(data, Mapping) else None
        raw = raw_list[loc[1]] if isinstance(raw_list, list) and loc[1] < len(raw_list) else None
        where = _who(raw, loc[1])
        loc = loc[2:]
    elif len(loc) >= 2 and loc[0] == "obstacles" and isinstance(loc[1], int):
        where = f"obstacles[{loc[1]}]"
        loc = loc[2:]
    field = _loc_text(loc)
    kind = err["type"]
    value = err.get("input")
    if kind == "extra_forbidden":
        text = f"unknown field {shown(str(loc[-1]), 40)}" if loc else "unknown field"
        parent = _loc_text(loc[:-1])
        if parent:
            text = f"{parent}: {text}"
    elif kind == "missing":
        text = f"missing required field {field!r}"
    elif kind == "literal_error":
        expected = err.get("ctx", {}).get("expected", "")
        text = f"{field} must be one of {expected}, got {shown(value)}"
    elif kind in ("float_type", "float_parsing"):
        text = f"{field} must be a number, got {shown(value)}"
    elif kind == "finite_number":
        text = f"{field} must be finite, got {shown(value)}"
    elif kind in ("string_type",):
        text = f"{field} must be a string, got {shown(value)}"
    elif kind in ("model_type", "model_attributes_type", "dict_type"):
        text = f"{field or 'the file'} must be a mapping, got {type(value).__name__}"
    elif kind == "list_type":
        text = f"{field} must be a list, got {type(value).__name__}"
    elif kind == "too_short":
        text = f"{field} must not be empty"
    elif kind == "greater_than_equal":
        text = f"{field} must be >= {err.get('ctx', {}).get('ge')}, got {shown(value)}"
    else:
        text = f"{field} {err['msg']}" if field else err["msg"]
    return f"{where}: {text}" if where else text


def first_error(exc: ValidationError, data: object) -> str:
    errors = exc.errors()
    # A missing `version` or an unknown top-level key is the first thing to
    # fix in a file, so it is reported before anything nested; within a
    # record a bad id comes first, as later messages would name the robot by it.
    errors.sort(key=lambda e: (len(e["loc"]), e["loc"][-1:] != ("id",)))
    return _describe(errors[0], data)
