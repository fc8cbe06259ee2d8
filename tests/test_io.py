"""Scenario and plan files: every bad input gets one message naming file, robot and field."""

from __future__ import annotations

import copy
import json
import math
import os
import stat
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
import yaml

from pvtplan.errors import InvalidInput, InvalidPlan, InvalidScenario
from pvtplan.io import (
    PLAN_FORMAT,
    atomic_write_bytes,
    atomic_write_text,
    check_plan_against,
    load_plan,
    load_scenario,
    plan_from_dict,
    plan_to_dict,
    save_plan,
    save_scenario,
    scenario_from_dict,
    scenario_to_dict,
)
from pvtplan.io.schema import RobotFieldsIn
from pvtplan.model import Limits, Plan, Segment, Trajectory
from pvtplan.scenarios import ROBOT_FIELDS

BASE: dict[str, Any] = {
    "version": 1,
    "name": "base",
    "defaults": {"v_max": 3.0, "a_max": 2.0},
    "safety": {"p_eps": 0.01, "cover": "safe", "zones": "geometric"},
    "robots": [
        {"id": "r1", "path": [[0, 0], [70, 0]]},
        {"id": "r2", "path": [[35, -35], [35, 35]], "sigma": 0.2},
    ],
    "obstacles": [{"robot": "r1", "p": [20, 23], "t": [5, 12]}],
}


def _set(*keys: Any, value: Any) -> Callable[[dict[str, Any]], None]:
    def mutate(d: dict[str, Any]) -> None:
        target: Any = d
        for k in keys[:-1]:
            target = target[k]
        target[keys[-1]] = value

    return mutate


def _delete(*keys: Any) -> Callable[[dict[str, Any]], None]:
    def mutate(d: dict[str, Any]) -> None:
        target: Any = d
        for k in keys[:-1]:
            target = target[k]
        del target[keys[-1]]

    return mutate


def _rename(index: int, new_id: Any) -> Callable[[dict[str, Any]], None]:
    return _set("robots", index, "id", value=new_id)


def _both(*fns: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, Any]], None]:
    def mutate(d: dict[str, Any]) -> None:
        for fn in fns:
            fn(d)

    return mutate


# (case id, mutation of BASE, substrings the message must contain besides the file name)
BAD_CASES: list[tuple[str, Callable[[dict[str, Any]], None], tuple[str, ...]]] = [
    ("unknown-top-key", _set("colour", value="red"), ("unknown field 'colour'",)),
    ("unknown-robot-key", _set("robots", 0, "speed", value=3), ("robot 'r1'", "unknown field 'speed'")),
    ("unknown-default-key", _set("defaults", "mass", value=3), ("defaults", "unknown field 'mass'")),
    ("unknown-safety-key", _set("safety", "p", value=3), ("safety", "unknown field 'p'")),
    ("wrong-type", _set("robots", 1, "v_max", value="fast"), ("robot 'r2'", "v_max must be a number", "'fast'")),
    ("bool-is-not-a-number", _set("robots", 0, "length", value=True), ("robot 'r1'", "length must be a number")),
    ("nan", _set("robots", 1, "sigma", value=float("nan")), ("robot 'r2'", "sigma must be finite")),
    ("inf-default", _set("defaults", "v_max", value=float("inf")), ("defaults.v_max must be finite",)),
    ("inf-horizon", _set("horizon", value=float("inf")), ("horizon must be finite",)),
    ("v_min-above-v_max", _set("robots", 1, "v_min", value=4.0), ("robot 'r2'", "v_max must be > v_min", "4.0")),
    (
        "a_min-nonnegative",
        _both(_rename(1, "h3"), _set("robots", 1, "a_min", value=0.5)),
        ("robot 'h3': a_min must be < 0, got 0.5",),
    ),
    ("a_min-from-defaults", _set("defaults", "a_min", value=0.0), ("robot 'r1': a_min must be < 0", "(from defaults)")),
    ("a_max-nonpositive", _set("robots", 0, "a_max", value=-1.0), ("robot 'r1'", "a_max must be > 0")),
    ("p_eps-one", _set("safety", "p_eps", value=1.0), ("safety.p_eps must be in (0, 1)", "1.0")),
    ("p_eps-zero", _set("safety", "p_eps", value=0), ("safety.p_eps must be in (0, 1)",)),
    ("cover-unknown", _set("safety", "cover", value="loose"), ("safety.cover must be one of", "'loose'")),
    ("zones-unknown", _set("safety", "zones", value="round"), ("safety.zones must be one of", "'round'")),
    ("sigma-negative", _set("robots", 0, "sigma", value=-0.1), ("robot 'r1': sigma must be >= 0, got -0.1",)),
    ("width-zero", _set("robots", 0, "width", value=0.0), ("robot 'r1': width must be > 0",)),
    ("duplicate-id", _rename(1, "r1"), ("robots[1]: duplicate id 'r1'", "robots[0]")),
    ("obstacle-unknown-robot", _set("obstacles", 0, "robot", value="zz"), ("obstacles[0]", "'zz'", "not in the scenario")),
    ("obstacle-reversed", _set("obstacles", 0, "t", value=[12, 5]), ("obstacles[0]", "t must have lo <= hi")),
    ("obstacle-missing-t", _delete("obstacles", 0, "t"), ("obstacles[0]", "missing required field 't'")),
    ("path-one-point", _set("robots", 0, "path", value=[[0, 0]]), ("robot 'r1': path needs at least 2 points, got 1",)),
    ("path-zero-length", _set("robots", 1, "path", value=[[1, 1], [1, 1]]), ("robot 'r2': path must have positive length",)),
    ("path-bad-point", _set("robots", 0, "path", value=[[0, 0], [1]]), ("robot 'r1'", "path", "point 1")),
    ("path-not-list", _set("robots", 0, "path", value="A to B"), ("robot 'r1'", "path must be a list")),
    ("path-nan", _set("robots", 0, "path", value=[[0, 0], [float("nan"), 1]]), ("robot 'r1'", "path", "finite")),
    ("version-2", _set("version", value=2), ("version must be 1, got 2",)),
    ("version-string", _set("version", value="1"), ("version must be 1, got '1'",)),
    ("version-missing", _delete("version"), ("missing required field 'version'",)),
    ("id-missing", _delete("robots", 1, "id"), ("robots[1]: missing required field 'id'",)),
    ("id-not-string", _both(_rename(0, 7), _set("robots", 0, "v_max", value="x")), ("robots[0]", "id must be a string")),
    ("no-robots", _set("robots", value=[]), ("robots must not be empty",)),
    ("v_start-triple", _set("robots", 0, "v_start", value=[0, 1, 2]), ("robot 'r1'", "v_start", "[lo, hi]")),
    ("v_start-above-v_max", _set("robots", 0, "v_start", value=5), ("robot 'r1': v_start must lie in",)),
    ("v_goal-reversed", _set("robots", 0, "v_goal", value=[2, 1]), ("robot 'r1': v_goal must have lo <= hi",)),
    ("horizon-negative", _set("horizon", value=-5), ("horizon must be > 0",)),
    ("robots-not-list", _set("robots", value={"id": "r1"}), ("robots must be a list",)),
    ("name-not-string", _set("name", value=3), ("name must be a string",)),
]


def bad_scenario(tmp_path: Path, mutate: Callable[[dict[str, Any]], None], name: str = "bad.yaml") -> Path:
    data = copy.deepcopy(BASE)
    mutate(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def write_base(tmp_path: Path, name: str = "base.yaml", **changes: Any) -> Path:
    data = copy.deepcopy(BASE)
    data.update(changes)
    path = tmp_path / name
    if name.endswith(".json"):
        path.write_text(json.dumps(data))
    else:
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("case, mutate, expected", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_scenario_message(tmp_path: Path, case: str, mutate: Callable[[dict[str, Any]], None], expected: tuple[str, ...]) -> None:
    path = bad_scenario(tmp_path, mutate)
    with pytest.raises(InvalidScenario) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"
    assert "\n" not in message
    assert "pydantic" not in message and "errors.pydantic.dev" not in message


def test_exact_message_of_the_style_guide(tmp_path: Path) -> None:
    data = copy.deepcopy(BASE)
    data["robots"][1].update(id="h3", a_min=0.5)
    with pytest.raises(InvalidScenario) as info:
        scenario_from_dict(data, source="examples/x.yaml")
    assert str(info.value) == "examples/x.yaml: robot 'h3': a_min must be < 0, got 0.5"


def test_errors_are_value_errors() -> None:
    with pytest.raises(ValueError):
        scenario_from_dict({"version": 1, "robots": []})


def test_not_a_mapping(tmp_path: Path) -> None:
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(InvalidScenario, match=r"list\.yaml: a scenario must be a mapping"):
        load_scenario(path)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.yaml"
    path.write_text("")
    with pytest.raises(InvalidScenario, match=r"empty\.yaml: a scenario must be a mapping"):
        load_scenario(path)


def test_yaml_syntax_error_names_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("version: 1\nrobots: [\n  {id: r1\n")
    with pytest.raises(InvalidScenario, match=r"broken\.yaml: not valid YAML: .*line \d+"):
        load_scenario(path)


def test_json_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"version": 1,')
    with pytest.raises(InvalidScenario, match=r"broken\.json: not valid JSON"):
        load_scenario(path)


def test_missing_file_is_file_not_found(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        load_scenario(tmp_path / "nope.yaml")


def test_directory_is_invalid(tmp_path: Path) -> None:
    with pytest.raises(InvalidScenario, match="is a directory"):
        load_scenario(tmp_path)


def test_defaults_and_overrides(tmp_path: Path) -> None:
    data = copy.deepcopy(BASE)
    data["defaults"].update(v_goal=[0, 1], sigma=0.1, t_start=2.0, v_start=[0, 1])
    data["robots"][1].update(v_goal=None, v_max=2.5, v_start=1.5)
    sc = scenario_from_dict(data)
    r1, r2 = sc.robots
    assert r1.limits == Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
    assert r1.v_goal == (0.0, 1.0) and r1.v_start == (0.0, 1.0)
    assert r1.sigma == 0.1 and r1.t_start == 2.0
    assert r2.v_goal is None, "an explicit null on a robot overrides the default"
    assert r2.v_start == (1.5, 1.5)
    assert r2.limits.v_max == 2.5 and r2.sigma == 0.2
    assert sc.obstacles[0].p == (20.0, 23.0) and sc.obstacles[0].t == (5.0, 12.0)
    assert sc.safety.p_eps == 0.01


def test_minimal_file_uses_model_defaults(tmp_path: Path) -> None:
    path = tmp_path / "lane.yml"
    path.write_text("version: 1\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n")
    sc = load_scenario(path)
    assert sc.name == "lane"
    r = sc.robots[0]
    assert (r.length, r.width, r.sigma, r.t_start, r.v_start, r.v_goal) == (2.0, 1.0, 0.0, 0.0, (0.0, 0.0), None)
    assert r.limits == Limits()
    assert sc.horizon is None and sc.obstacles == ()


def test_yaml_and_json_agree(tmp_path: Path) -> None:
    a = load_scenario(write_base(tmp_path, "s.yaml"))
    b = load_scenario(write_base(tmp_path, "s.json"))
    c = load_scenario(write_base(tmp_path, "s.scenario"))  # unknown extension: read as YAML
    assert a == b == c


@pytest.mark.parametrize("suffix", ["yaml", "json"])
def test_save_load_round_trip(tmp_path: Path, suffix: str) -> None:
    data = copy.deepcopy(BASE)
    data["horizon"] = 300
    data["robots"][0].update(v_goal=[0.5, 1.0], t_start=1.0)
    sc = scenario_from_dict(data)
    path = tmp_path / f"out.{suffix}"
    save_scenario(sc, path)
    assert load_scenario(path) == sc
    assert scenario_from_dict(scenario_to_dict(sc)) == sc


def test_saved_yaml_is_readable(tmp_path: Path) -> None:
    sc = scenario_from_dict(BASE)
    path = tmp_path / "out.yaml"
    save_scenario(sc, path)
    text = path.read_text()
    assert "path: [[0.0, 0.0], [70.0, 0.0]]" in text
    assert yaml.safe_load(text)["version"] == 1


def test_schema_fields_match_the_writer() -> None:
    assert set(RobotFieldsIn.model_fields) == set(ROBOT_FIELDS)


# ---------------------------------------------------------------- plans


def lane_trajectory(t0: float = 0.0) -> Trajectory:
    """70 m from rest with v_max 3, a_max 2: 1.5 s accelerating, then cruising."""
    return Trajectory((Segment(t0, 0.0, 0.0, 2.0, 1.5), Segment(t0 + 1.5, 2.25, 3.0, 0.0, 67.75 / 3.0)))


def sample_plan() -> Plan:
    return Plan(
        scenario="base",
        method="pcbs",
        status="solved",
        trajectories={"r1": lane_trajectory(), "r2": lane_trajectory(2.0)},
        compute_time_s=0.25,
        stats={"nodes_expanded": np.int64(3), "bound": math.inf, "times": np.array([0.1, 0.2])},
        settings={"p_eps": 0.01, "order": ("r1", "r2")},
    )


def test_plan_round_trip(tmp_path: Path) -> None:
    plan = sample_plan()
    path = tmp_path / "p.plan.json"
    save_plan(plan, path)
    back = load_plan(path)
    assert back.trajectories.keys() == plan.trajectories.keys()
    for rid, tr in plan.trajectories.items():
        assert back.trajectories[rid].segments == tr.segments
    assert (back.scenario, back.method, back.status, back.compute_time_s) == ("base", "pcbs", "solved", 0.25)
    assert back.makespan == plan.makespan
    assert back.stats == {"nodes_expanded": 3, "bound": None, "times": [0.1, 0.2]}
    assert back.settings == {"p_eps": 0.01, "order": ["r1", "r2"]}


def test_plan_file_fields(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    save_plan(sample_plan(), path)
    data = json.loads(path.read_text())
    assert data["format"] == PLAN_FORMAT == "pvtplan.plan/1"
    assert set(data) >= {"scenario", "method", "status", "reason", "makespan", "sum_of_arrival_times",
                         "compute_time_s", "stats", "settings", "robots"}
    r1 = data["robots"][0]
    assert r1["id"] == "r1" and r1["t_start"] == 0.0
    assert r1["path_length"] == pytest.approx(70.0)
    assert r1["arrival_time"] == pytest.approx(24.0833333, abs=1e-6)
    assert set(r1["segments"][0]) == {"t", "p", "v", "a", "dt"}
    assert data["makespan"] == pytest.approx(26.0833333, abs=1e-6)


def test_unsolved_plan_round_trip(tmp_path: Path) -> None:
    plan = Plan(scenario="s", method="prior", status="infeasible", reason="robot 'r1' cannot reach its goal")
    path = tmp_path / "p.json"
    save_plan(plan, path)
    back = load_plan(path)
    assert back.status == "infeasible" and back.reason == plan.reason and back.trajectories == {}
    assert json.loads(path.read_text())["makespan"] is None


BAD_PLANS: list[tuple[str, Callable[[dict[str, Any]], None], str]] = [
    ("format", _set("format", value="other/1"), "format must be 'pvtplan.plan/1'"),
    ("format-missing", _delete("format"), "format must be 'pvtplan.plan/1'"),
    ("status", _set("status", value="done"), "status must be one of"),
    ("segments-empty", _set("robots", 0, "segments", value=[]), "robot 'r1': segments must not be empty"),
    ("negative-dt", _set("robots", 0, "segments", 1, "dt", value=-1.0), "robot 'r1': segments[1].dt must be >= 0"),
    ("segment-key", _set("robots", 1, "segments", 0, "j", value=0.0), "robot 'r2': segments[0]: unknown field 'j'"),
    ("segment-nan", _set("robots", 1, "segments", 0, "v", value=float("nan")), "robot 'r2': segments[0].v must be finite"),
    ("duplicate", _set("robots", 1, "id", value="r1"), "robot 'r1': appears twice"),
    ("method-missing", _delete("method"), "missing required field 'method'"),
]


@pytest.mark.parametrize("case, mutate, expected", BAD_PLANS, ids=[c[0] for c in BAD_PLANS])
def test_bad_plan_message(tmp_path: Path, case: str, mutate: Callable[[dict[str, Any]], None], expected: str) -> None:
    data = plan_to_dict(sample_plan())
    mutate(data)
    path = tmp_path / "bad.plan.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InvalidPlan) as info:
        load_plan(path)
    assert str(info.value).startswith(f"{path}: ")
    assert expected in str(info.value)


def test_plan_not_json(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    path.write_text("version: 1\n")
    with pytest.raises(InvalidPlan, match=r"p\.json: not valid JSON"):
        load_plan(path)


def test_plan_not_an_object() -> None:
    with pytest.raises(InvalidPlan, match="must be a JSON object"):
        plan_from_dict([1, 2])


def test_plan_against_scenario() -> None:
    sc = scenario_from_dict(BASE)
    check_plan_against(sc, sample_plan())
    stranger = Plan("s", "pcbs", "solved", {"r1": lane_trajectory(), "zz": lane_trajectory()})
    with pytest.raises(InvalidPlan, match="robot 'zz' is not in scenario 'base'"):
        check_plan_against(sc, stranger)
    partial = Plan("s", "pcbs", "solved", {"r1": lane_trajectory()})
    with pytest.raises(InvalidPlan, match="no trajectory for robot 'r2'"):
        check_plan_against(sc, partial)


# ---------------------------------------------------------------- atomic writes


def test_atomic_write_leaves_no_temp_file(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    atomic_write_text(target, "first\n")
    atomic_write_text(target, "second\n")
    assert target.read_text() == "second\n"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_atomic_write_does_not_clobber_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "plan.json"
    target.write_text("old")

    def broken_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(target, b"new")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["plan.json"]


def test_atomic_write_failure_during_write(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "not bytes")  # type: ignore[arg-type]
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_atomic_write_permissions(tmp_path: Path) -> None:
    fresh = tmp_path / "fresh.txt"
    atomic_write_text(fresh, "x")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o666 & ~mask
    kept = tmp_path / "kept.txt"
    kept.write_text("x")
    kept.chmod(0o640)
    atomic_write_text(kept, "y")
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640


def test_atomic_write_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        atomic_write_text(tmp_path / "no" / "such" / "dir.txt", "x")


def test_invalid_input_is_base_class() -> None:
    assert issubclass(InvalidScenario, InvalidInput) and issubclass(InvalidPlan, InvalidInput)


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path: Path) -> None:
    # PyYAML follows YAML 1.1, where 1e-3 is a string; people write p_eps that way
    path = tmp_path / "s.yaml"
    path.write_text(
        "version: 1\nsafety: {p_eps: 1e-3}\nrobots:\n  - id: a\n    path: [[0, 0], [1e1, 0]]\n"
        "obstacles:\n  - {robot: a, p: [2, 3], t: [0, 1E9]}\n"
    )
    sc = load_scenario(path)
    assert sc.safety.p_eps == 1e-3
    assert sc.robots[0].path_length == 10.0
    assert sc.obstacles[0].t == (0.0, 1e9)


@pytest.mark.parametrize(
    "where,field,value",
    [("robot", "arrival_time", 1.0), ("robot", "path_length", 30.0), ("robot", "t_start", 3.0),
     ("top", "makespan", 5.0), ("top", "sum_of_arrival_times", 1.0)],
)
def test_plan_summary_fields_must_match_the_segments(where: str, field: str, value: float) -> None:
    data = plan_to_dict(sample_plan())
    plan_from_dict(copy.deepcopy(data))  # as written, it loads
    if where == "robot":
        data["robots"][0][field] = value
    else:
        data[field] = value
    with pytest.raises(InvalidPlan, match=f"{field} .* disagrees"):
        plan_from_dict(data, source="p.json")
