"""Scenario and plan files: validation at the boundary, atomic writes.

Scenario files (version 1) are YAML or JSON with the same fields; plan files
are JSON with ``"format": "pvtplan.plan/1"``. Every problem with a file is
reported as ONE :class:`InvalidScenario` / :class:`InvalidPlan` whose message
names the file, the robot (id, or index when the id is unusable) and the
field, e.g. ``"examples/x.yaml: robot 'h3': a_min must be < 0, got 0.5"``.

Every file this package writes goes through :func:`atomic_write_text` or
:func:`atomic_write_bytes`: a reader never sees a half-written file, and a
failed write leaves the previous file untouched.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Mapping, Sequence

import numpy as np
import yaml
from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    StrictStr,
    ValidationError,
)
from pydantic_core import ErrorDetails, PydanticCustomError

from .errors import InvalidInput, InvalidPlan, InvalidScenario
from .model import (
    KnownObstacle,
    Limits,
    Plan,
    Robot,
    Safety,
    Scenario,
    Segment,
    Trajectory,
)
from .scenarios import SCENARIO_VERSION, scenario_to_dict

if TYPE_CHECKING:  # only whoever draws a figure imports matplotlib
    from matplotlib.figure import Figure

__all__ = [
    "PLAN_FORMAT",
    "SCENARIO_VERSION",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_plan_against",
    "figure_format",
    "load_plan",
    "load_scenario",
    "plan_from_dict",
    "plan_to_dict",
    "save_figure",
    "save_plan",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
]

PLAN_FORMAT = "pvtplan.plan/1"

_LIMIT_FIELDS = ("v_min", "v_max", "a_min", "a_max")


# --------------------------------------------------------------------------
# Atomic writes


def _new_file_mode() -> int:
    # mkstemp creates 0600 files; a plan or figure should get the usual
    # permissions (0666 minus the umask), as open() would give it.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never a part.

    The bytes go to a temporary file in the same directory, are flushed to
    disk, and the temporary file then replaces ``path`` (os.replace). On any
    failure the temporary file is removed and ``path`` is left as it was.
    The parent directory must exist (FileNotFoundError otherwise).
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = _new_file_mode()
    fd, tmp_name = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, mode)
        os.replace(tmp_name, target)
    except BaseException:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Text version of :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode(encoding))


#: Figure file formats, named by the file's suffix.
FIGURE_FORMATS = ("png", "pdf", "svg")


def figure_format(path: str | os.PathLike[str]) -> str:
    """The format a figure file's suffix names (``png``, ``pdf`` or ``svg``); InvalidInput otherwise."""
    suffix = Path(path).suffix
    if suffix.lower().lstrip(".") not in FIGURE_FORMATS:
        named = f"suffix {suffix!r}" if suffix else "no suffix"
        raise InvalidInput(f"{os.fspath(path)}: a figure file must end in .png, .pdf or .svg, got {named}")
    return suffix.lower().lstrip(".")


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Write a matplotlib figure atomically in the format its suffix names, at the figure's dpi."""
    from io import BytesIO

    fmt = figure_format(path)
    buf = BytesIO()
    fig.savefig(buf, format=fmt, dpi="figure")
    atomic_write_bytes(path, buf.getvalue())


# --------------------------------------------------------------------------
# Boundary schema (pydantic). Only shapes and types are checked here; the
# domain rules (v_min < v_max, a_min < 0, ...) live in model.py's constructors.


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_number(x: object) -> float:
    if not _is_number(x):
        raise PydanticCustomError("number", "must be a number, got {value}", {"value": repr(x)})
    value = float(x)  # type: ignore[arg-type]
    if not math.isfinite(value):
        raise PydanticCustomError("finite", "must be finite, got {value}", {"value": repr(x)})
    return value


def _interval(x: object) -> float | tuple[float, float]:
    if _is_number(x):
        return _check_number(x)
    if isinstance(x, (list, tuple)) and len(x) == 2 and all(_is_number(v) for v in x):
        lo, hi = (_check_number(v) for v in x)
        return (lo, hi)
    raise PydanticCustomError(
        "interval", "must be a number or a [lo, hi] pair of numbers, got {value}", {"value": repr(x)}
    )


def _path(x: object) -> list[tuple[float, float]]:
    if not isinstance(x, (list, tuple)):
        raise PydanticCustomError(
            "path", "must be a list of [x, y] points, got {value}", {"value": repr(x)}
        )
    points: list[tuple[float, float]] = []
    for k, pt in enumerate(x):
        if not (isinstance(pt, (list, tuple)) and len(pt) == 2 and all(_is_number(v) for v in pt)):
            raise PydanticCustomError(
                "path", "point {k} must be an [x, y] pair of numbers, got {value}",
                {"k": k, "value": repr(pt)},
            )
        px, py = (float(v) for v in pt)
        if not (math.isfinite(px) and math.isfinite(py)):
            raise PydanticCustomError(
                "path", "point {k} must be finite, got {value}", {"k": k, "value": repr(pt)}
            )
        points.append((px, py))
    return points


def _pair(x: object) -> tuple[float, float]:
    if isinstance(x, (list, tuple)) and len(x) == 2 and all(_is_number(v) for v in x):
        lo, hi = (_check_number(v) for v in x)
        if lo > hi:
            raise PydanticCustomError(
                "pair", "must have lo <= hi, got [{lo}, {hi}]", {"lo": lo, "hi": hi}
            )
        return (lo, hi)
    raise PydanticCustomError(
        "pair", "must be a [lo, hi] pair of numbers, got {value}", {"value": repr(x)}
    )


Num = Annotated[float, Strict(), AllowInfNan(False)]
IntervalIn = Annotated[float | tuple[float, float], BeforeValidator(_interval)]
PathIn = Annotated[list[tuple[float, float]], BeforeValidator(_path)]
PairIn = Annotated[tuple[float, float], BeforeValidator(_pair)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _RobotFieldsIn(_Strict):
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


class _RobotIn(_RobotFieldsIn):
    id: StrictStr
    path: PathIn


class _SafetyIn(_Strict):
    p_eps: Num = 0.01
    cover: Literal["paper", "safe", "tight"] = "safe"
    zones: Literal["geometric", "paper"] = "geometric"


class _ObstacleIn(_Strict):
    robot: StrictStr
    p: PairIn
    t: PairIn


class _ScenarioIn(_Strict):
    version: Literal[1]
    name: StrictStr | None = None
    defaults: _RobotFieldsIn = Field(default_factory=_RobotFieldsIn)
    safety: _SafetyIn = Field(default_factory=_SafetyIn)
    horizon: Num | None = None
    robots: list[_RobotIn] = Field(min_length=1)
    obstacles: list[_ObstacleIn] = Field(default_factory=list)


class _SegmentIn(_Strict):
    t: Num
    p: Num
    v: Num
    a: Num
    dt: Annotated[Num, Field(ge=0)]


class _PlanRobotIn(_Strict):
    id: StrictStr
    path_length: Num | None = None
    t_start: Num | None = None
    arrival_time: Num | None = None
    segments: list[_SegmentIn] = Field(min_length=1)


class _PlanIn(_Strict):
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
    robots: list[_PlanRobotIn] = Field(default_factory=list)


# --------------------------------------------------------------------------
# Error messages


def _who(raw: object, index: int) -> str:
    """'robot <id>' when the raw record has a usable id, else 'robots[<index>]'."""
    if isinstance(raw, Mapping) and isinstance(raw.get("id"), str) and raw["id"]:
        return f"robot {raw['id']!r}"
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
        text = f"unknown field {str(loc[-1])!r}" if loc else "unknown field"
        parent = _loc_text(loc[:-1])
        if parent:
            text = f"{parent}: {text}"
    elif kind == "missing":
        text = f"missing required field {field!r}"
    elif kind == "literal_error":
        expected = err.get("ctx", {}).get("expected", "")
        text = f"{field} must be one of {expected}, got {value!r}"
    elif kind in ("float_type", "float_parsing"):
        text = f"{field} must be a number, got {value!r}"
    elif kind == "finite_number":
        text = f"{field} must be finite, got {value!r}"
    elif kind in ("string_type",):
        text = f"{field} must be a string, got {value!r}"
    elif kind in ("model_type", "model_attributes_type", "dict_type"):
        text = f"{field or 'the file'} must be a mapping, got {type(value).__name__}"
    elif kind == "list_type":
        text = f"{field} must be a list, got {type(value).__name__}"
    elif kind == "too_short":
        text = f"{field} must not be empty"
    elif kind == "greater_than_equal":
        text = f"{field} must be >= {err.get('ctx', {}).get('ge')}, got {value!r}"
    else:
        text = f"{field} {err['msg']}" if field else err["msg"]
    return f"{where}: {text}" if where else text


def _first_error(exc: ValidationError, data: object) -> str:
    errors = exc.errors()
    # A missing `version` or an unknown top-level key is the first thing to
    # fix in a file, so it is reported before anything nested; within a
    # record a bad id comes first, as later messages would name the robot by it.
    errors.sort(key=lambda e: (len(e["loc"]), e["loc"][-1:] != ("id",)))
    return _describe(errors[0], data)


# --------------------------------------------------------------------------
# Scenarios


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
        spec = _ScenarioIn.model_validate(dict(data))
    except ValidationError as exc:
        raise fail(_first_error(exc, data)) from None

    try:
        safety = Safety(p_eps=spec.safety.p_eps, cover=spec.safety.cover, zones=spec.safety.zones)
    except InvalidInput as exc:
        raise fail(str(exc)) from None

    defaults = spec.defaults
    robots: list[Robot] = []
    first_index: dict[str, int] = {}
    for k, rs in enumerate(spec.robots):
        who = f"robot {rs.id!r}" if rs.id else f"robots[{k}]"
        if rs.id in first_index:
            raise fail(f"robots[{k}]: duplicate id {rs.id!r} (also robots[{first_index[rs.id]}])")
        first_index[rs.id] = k
        robots.append(_build_robot(rs, defaults, who, fail))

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
        )
    except InvalidInput as exc:
        raise fail(str(exc)) from None


def _default_name(source: str) -> str:
    if source.startswith("<"):
        return "scenario"
    return Path(source).name.split(".")[0] or "scenario"


def _build_robot(rs: _RobotIn, defaults: _RobotFieldsIn, who: str, fail: Any) -> Robot:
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
        return Robot(id=rs.id, path=tuple(rs.path), limits=limits, **kwargs)
    except InvalidInput as exc:
        raise fail(reword(str(exc))) from None


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except IsADirectoryError:
        raise InvalidInput(f"{path}: is a directory, not a file") from None
    except UnicodeDecodeError:
        raise InvalidInput(f"{path}: not a UTF-8 text file") from None


class _Loader(yaml.SafeLoader):
    """YAML with YAML 1.2 floats: PyYAML follows YAML 1.1, where ``1e-3`` (no
    dot) is a string, which is exactly how people write p_eps."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*)?(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"""),
    list("-+0123456789."),
)


def _parse(path: Path, text: str, error: type[InvalidInput]) -> Any:
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise error(f"{path}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        raise error(f"{path}: not valid YAML: {problem}{where}") from None


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a v1 scenario file (.yaml/.yml/.json; anything else is read as YAML).

    Raises FileNotFoundError when the file is missing and InvalidScenario
    (one message naming the file, robot and field) when it does not validate.
    """
    p = Path(path)
    try:
        text = _read_text(p)
    except InvalidInput as exc:
        raise InvalidScenario(str(exc)) from None
    return scenario_from_dict(_parse(p, text, InvalidScenario), source=str(p))


class _FlowListDumper(yaml.SafeDumper):
    """Block style for mappings, flow style for short lists of scalars ([x, y])."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(not isinstance(x, (list, dict)) for x in data) or all(
        isinstance(x, list) and all(not isinstance(y, (list, dict)) for y in x) for x in data
    )
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Write a scenario as a v1 file (JSON for .json, YAML otherwise), atomically."""
    p = Path(path)
    data = scenario_to_dict(scenario)
    if p.suffix.lower() == ".json":
        text = json.dumps(data, indent=2) + "\n"
    else:
        text = yaml.dump(data, Dumper=_FlowListDumper, sort_keys=False, width=100)
    atomic_write_text(p, text)


# --------------------------------------------------------------------------
# Plans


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
        raise fail(f"format must be {PLAN_FORMAT!r}, got {fmt!r} (is this a pvtplan plan file?)")
    try:
        spec = _PlanIn.model_validate(dict(data))
    except ValidationError as exc:
        raise fail(_first_error(exc, data)) from None
    trajectories: dict[str, Trajectory] = {}
    for rs in spec.robots:
        if rs.id in trajectories:
            raise fail(f"robot {rs.id!r}: appears twice")
        try:
            trajectories[rs.id] = Trajectory(
                tuple(Segment(s.t, s.p, s.v, s.a, s.dt) for s in rs.segments)
            )
        except InvalidInput as exc:
            raise fail(f"robot {rs.id!r}: {exc}") from None
        tr = trajectories[rs.id]
        for name, stated, actual in (("path_length", rs.path_length, tr.path_length),
                                     ("t_start", rs.t_start, tr.t_start),
                                     ("arrival_time", rs.arrival_time, tr.arrival_time)):
            if stated is not None and not _agrees(stated, actual):
                raise fail(f"robot {rs.id!r}: {name} {stated:g} disagrees with its segments ({actual:.6g})")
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
        text = _read_text(p)
    except InvalidInput as exc:
        raise InvalidPlan(str(exc)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidPlan(f"{p}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    return plan_from_dict(data, source=str(p))


def check_plan_against(scenario: Scenario, plan: Plan, source: str = "plan") -> None:
    """Raise InvalidPlan when a plan names robots its scenario lacks, or
    when a solved plan misses a robot (a shallow match; verify.py checks the motion)."""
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
