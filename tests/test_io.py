"""Scenario and plan files: every bad input gets one message naming file, robot and field."""

from __future__ import annotations

import copy
import json
import math
import os
import stat
import time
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
    ("v_start-above-v_max", _set("robots", 0, "v_start", value=5), ("robot 'r1': v_start must lie in", "got 5")),
    ("v_goal-reversed", _set("robots", 0, "v_goal", value=[2, 1]), ("robot 'r1': v_goal must have lo <= hi",)),
    ("horizon-negative", _set("horizon", value=-5), ("horizon must be > 0",)),
    ("robots-not-list", _set("robots", value={"id": "r1"}), ("robots must be a list",)),
    ("name-not-string", _set("name", value=3), ("name must be a string",)),
    # the real-floor model's fields (docs/model.md)
    ("at_goal-unknown", _set("robots", 0, "at_goal", value="park"), ("robot 'r1'", "at_goal must be one of", "'park'")),
    ("at_start-unknown", _set("defaults", "at_start", value="here"), ("defaults.at_start must be one of", "'here'")),
    ("noise-unknown", _set("robots", 1, "noise", value="odometry"), ("robot 'r2'", "noise must be one of", "'odometry'")),
    ("at_goal-bool", _set("robots", 0, "at_goal", value=True), ("robot 'r1'", "at_goal must be one of", "True")),
    ("v_goal-with-stay", _set("robots", 0, "v_goal", value=[0.5, 1.0]),
     ("robot 'r1'", "v_goal must be 0 with at_goal 'stay'", "[0.5, 1.0]")),
    ("v_goal-default-with-stay", _set("defaults", "v_goal", value=2.0), ("robot 'r1'", "v_goal must be 0", "(from defaults)")),
    ("stay-with-v_min", _both(_set("robots", 0, "v_min", value=0.5), _set("robots", 0, "v_start", value=1.0)),
     ("robot 'r1'", "at_goal 'stay' needs v_min 0")),
    ("speed-limits-overlap", _set("robots", 0, "speed_limits", value=[{"p": [10, 20], "v_max": 1}, {"p": [15, 25], "v_max": 2}]),
     ("robot 'r1'", "speed_limits[0] [10.0, 20.0]", "speed_limits[1] [15.0, 25.0]", "overlap")),
    ("speed-limit-above-v_max", _set("robots", 0, "speed_limits", value=[{"p": [10, 20], "v_max": 4}]),
     ("robot 'r1'", "speed_limits[0].v_max must lie in (v_min, v_max] = (0.0, 3.0], got 4.0")),
    ("speed-limit-zero", _set("robots", 0, "speed_limits", value=[{"p": [10, 20], "v_max": 0}]),
     ("robot 'r1'", "speed_limits[0].v_max must be > 0")),
    ("speed-limit-negative", _set("robots", 1, "speed_limits", value=[{"p": [10, 20], "v_max": -1}]),
     ("robot 'r2'", "speed_limits[0].v_max must be > 0")),
    ("speed-limit-at-v_min", _both(_set("robots", 0, "v_min", value=0.5), _set("robots", 0, "at_goal", value="leave"),
                                   _set("robots", 0, "v_start", value=1.0),
                                   _set("robots", 0, "speed_limits", value=[{"p": [10, 20], "v_max": 0.5}])),
     ("robot 'r1'", "speed_limits[0].v_max must lie in (v_min, v_max] = (0.5, 3.0]")),
    ("speed-limit-reversed", _set("robots", 0, "speed_limits", value=[{"p": [20, 10], "v_max": 1}]),
     ("robot 'r1'", "speed_limits[0].p must have lo <= hi")),
    ("speed-limit-empty-stretch", _set("robots", 0, "speed_limits", value=[{"p": [10, 10], "v_max": 1}]),
     ("robot 'r1'", "speed_limits[0].p must have lo < hi")),
    ("speed-limit-off-the-path", _set("robots", 0, "speed_limits", value=[{"p": [80, 90], "v_max": 1}]),
     ("robot 'r1'", "speed_limits[0].p [80, 90] lies outside the path [0, 70] m")),
    ("speed-limit-unknown-key", _set("robots", 0, "speed_limits", value=[{"p": [1, 2], "v_max": 1, "v": 1}]),
     ("robot 'r1'", "speed_limits[0]: unknown field 'v'")),
    ("speed-limit-from-defaults", _set("defaults", "speed_limits", value=[{"p": [10, 20], "v_max": 9}]),
     ("robot 'r1'", "speed_limits[0].v_max must lie in", "(from defaults)")),
    ("turn-speed-zero", _set("robots", 0, "turn_speed", value=0), ("robot 'r1'", "turn_speed must be > v_min")),
    ("turn-angle-180", _set("robots", 0, "turn_angle", value=180), ("robot 'r1'", "turn_angle must be in [0, 180)")),
    ("turn-speed-string", _set("robots", 0, "turn_speed", value="slow"), ("robot 'r1'", "turn_speed must be a number")),
    # obstacles: closed until further notice, and areas of the floor
    ("obstacle-open-start", _set("obstacles", 0, "t", value=[None, 5]), ("obstacles[0]", "t", "[lo, hi] pair of numbers")),
    ("obstacle-minus-inf-end", _set("obstacles", 0, "t", value=[5, -math.inf]), ("obstacles[0]", "t must be finite")),
    ("polygon-two-points", _set("obstacles", 0, value={"polygon": [[0, 0], [1, 1]], "t": [0, 5]}),
     ("obstacles[0]", "polygon needs at least 3 points, got 2")),
    ("polygon-self-intersecting", _set("obstacles", 0, value={"polygon": [[0, 0], [4, 4], [4, 0], [0, 4]], "t": [0, 5]}),
     ("obstacles[0]", "polygon is not a simple polygon", "self-intersection at (")),
    ("polygon-on-a-line", _set("obstacles", 0, value={"polygon": [[0, 0], [1, 1], [2, 2]], "t": [0, 5]}),
     ("obstacles[0]", "polygon has no area")),
    ("polygon-and-robot", _set("obstacles", 0, "polygon", value=[[0, 0], [1, 0], [1, 1]]),
     ("obstacles[0]", "either robot and p", "or polygon", "not both")),
    ("polygon-bad-point", _set("obstacles", 0, value={"polygon": [[0, 0], [1, 0], ["a", 1]], "t": [0, 5]}),
     ("obstacles[0]", "polygon point 2 must be an [x, y] pair of numbers")),
    ("polygon-far-away", _set("obstacles", 0, value={"polygon": [[0, 0], [2e6, 0], [0, 1]], "t": [0, 5]}),
     ("obstacles[0]", "polygon point 1 must lie within +-1e+06 m (the supported range)")),
    ("obstacle-neither", _set("obstacles", 0, value={"t": [0, 5]}), ("obstacles[0]", "missing required field 'robot'", "polygon")),
    ("obstacle-no-p", _set("obstacles", 0, value={"robot": "r1", "t": [0, 5]}), ("obstacles[0]", "missing required field 'p'")),
    # numbers a float cannot hold, and the supported ranges (docs/formats.md)
    ("int-above-float-range", _set("robots", 0, "v_max", value=10**400), ("robot 'r1'", "v_max is too large for a number")),
    ("int-of-4000-digits", _set("robots", 0, "path", value=[[0, 0], [10**4000, 0]]),
     ("robot 'r1'", "path point 1 is too large for a number", "(4001 characters)")),
    ("int-in-interval", _set("robots", 0, "v_start", value=[0, 10**400]), ("robot 'r1'", "v_start", "too large")),
    ("path-far-apart", _set("robots", 0, "path", value=[[-1e308, 0], [1e308, 0]]),
     ("robot 'r1'", "path point 0 must lie within +-1e+06 m (the supported range)")),
    ("path-too-short", _set("robots", 0, "path", value=[[0, 0], [1e-10, 0]]),
     ("robot 'r1'", "path is 1e-10 m long, shorter than the supported 0.001 m")),
    ("p_eps-tiny", _set("safety", "p_eps", value=1e-201), ("safety.p_eps must be in [1e-12, 0.99] (the supported range), got 1e-201",)),
    ("p_eps-near-one", _set("safety", "p_eps", value=0.9999999999), ("safety.p_eps must be in [1e-12, 0.99]",)),
    ("sigma-tiny", _set("robots", 1, "sigma", value=1e-156), ("robot 'r2': sigma must be 0 or in [1e-09, 100] (the supported range)",)),
    ("sigma-tiny-default", _set("defaults", "sigma", value=1e-156), ("robot 'r1': sigma must be 0 or in", "(from defaults)")),
    ("v_max-tiny", _set("defaults", "v_max", value=1e-308),
     ("robot 'r1': v_max must be in [0.001, 100] m/s (the supported range), got 1e-308 (from defaults)",)),
    ("a_max-huge", _set("robots", 0, "a_max", value=1e9), ("robot 'r1': a_max must be in [0.001, 100] m/s^2",)),
    ("length-huge", _set("robots", 0, "length", value=1e5), ("robot 'r1': length must be in [0.001, 1000] m",)),
    ("t_start-far", _set("robots", 0, "t_start", value=1e12), ("robot 'r1': t_start must be in [-1e+06, 1e+06] s",)),
    ("horizon-tiny", _set("horizon", value=1e-9), ("horizon must be in [0.001, 1e+06] s",)),
    ("obstacle-t-far", _set("obstacles", 0, "t", value=[0, 1e300]), ("obstacles[0]", "t must lie in [-1e+06, 1e+06] s")),
    ("long-value-cut", _set("robots", 0, "at_goal", value="x" * 100_000), ("robot 'r1'", "at_goal must be one of", "...")),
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
    assert len(message) < 400, message  # values are quoted cut short, never whole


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
    data["defaults"].update(noise="time", turn_angle=45.0)
    data["robots"][0].update(v_goal=[0.5, 1.0], t_start=1.0, at_goal="leave", at_start="absent",
                             speed_limits=[{"p": [30, 40], "v_max": 1.5}, {"p": [5, 10], "v_max": 0.5}])
    data["robots"][1].update(turn_speed=None, path=[[35, -35], [35, 0], [50, 10]])
    data["obstacles"] += [
        {"robot": "r2", "p": [1, 2], "t": [40, math.inf]},
        {"polygon": [[40, 3], [44, 3], [44, 7], [40, 7]], "t": [10, math.inf]},
    ]
    sc = scenario_from_dict(data)
    assert [o.world for o in sc.obstacles] == [None, None, 0]  # the polygon crosses r2's path only
    path = tmp_path / f"out.{suffix}"
    save_scenario(sc, path)
    assert load_scenario(path) == sc
    assert scenario_from_dict(scenario_to_dict(sc)) == sc
    if suffix == "json":
        text = path.read_text()
        assert "Infinity" not in text and "NaN" not in text  # null ends the open windows
        assert json.loads(text)["obstacles"][1]["t"] == [40.0, None]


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
        "obstacles:\n  - {robot: a, p: [2, 3], t: [0, 1E5]}\n"
    )
    sc = load_scenario(path)
    assert sc.safety.p_eps == 1e-3
    assert sc.robots[0].path_length == 10.0
    assert sc.obstacles[0].t == (0.0, 1e5)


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


# ---------------------------------------------------------------- input that means what a reader sees

LANE = "version: 1\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n"


def _lane(**extra: str) -> str:
    """LANE with extra lines under robot r1 (key: raw YAML value)."""
    return LANE + "".join(f"    {k}: {v}\n" for k, v in extra.items())


def _alias_bomb(levels: int = 9) -> str:
    lines = ["version: 1", "a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for k in range(1, levels):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]")
    return "\n".join(lines) + "\n" + LANE.split("\n", 1)[1]


# (case id, file name, text, parts of the message besides the file name)
RAW_CASES: list[tuple[str, str, str, tuple[str, ...]]] = [
    ("sexagesimal-is-a-string", "s.yaml", _lane(t_start="1:30"), ("robot 'r1': t_start must be a number, got '1:30'",)),
    ("yes-is-a-string", "s.yaml", LANE + "safety: {cover: yes}\n", ("safety.cover must be one of", "got 'yes'")),
    ("on-is-a-string", "s.yaml", _lane(at_goal="on"), ("robot 'r1': at_goal must be one of", "got 'on'")),
    ("no-is-a-string", "s.yaml", _lane(sigma="no"), ("robot 'r1': sigma must be a number, got 'no'",)),
    ("date-is-a-string", "s.yaml", _lane(t_start="2024-01-01"), ("t_start must be a number, got '2024-01-01'",)),
    ("underscores-are-a-string", "s.yaml", _lane(t_start="1_000"), ("t_start must be a number, got '1_000'",)),
    ("duplicate-key", "s.yaml", "version: 1\nname: a\nrobots:\n  - {id: r1, path: [[0, 0], [9, 0]]}\nname: b\n",
     ("duplicate key 'name' (lines 2 and 5)",)),
    ("duplicate-robot-key", "s.yaml", _lane(sigma="0.1", v_max="2", **{"sigma ": "0.2"}).replace("sigma :", "sigma:"),
     ("duplicate key 'sigma' (lines 5 and 7)",)),
    ("duplicate-key-json", "s.json", '{"version": 1, "version": 1, "robots": []}', ("duplicate key 'version'",)),
    ("alias-bomb", "s.yaml", _alias_bomb(), ("more than the supported 1,000,000 values as its aliases expand",)),
    ("alias-cycle", "s.yaml", "version: 1\nx: &a [1, *a]\n" + LANE.split("\n", 1)[1], ("alias *a refers to a node that contains it",)),
    ("deep-under-unknown-key", "s.yaml", LANE + "extra: " + "[" * 1000 + "]" * 1000 + "\n", ("nest",)),
    ("deep-100-under-unknown-key", "s.yaml", LANE + "extra: " + "[" * 100 + "]" * 100 + "\n",
     ("line 5: nested more than 64 levels deep",)),
    ("deep-json", "s.json", '{"version": 1, "x": ' + "[" * 100_000 + "]" * 100_000 + "}", ("nested more than 64 levels deep",)),
    ("deep-json-100", "s.json", '{"version": 1, "x": ' + "[" * 100 + "]" * 100 + "}", ("nested more than 64 levels deep",)),
    ("int-5000-digits", "s.yaml", LANE.replace("[70, 0]", "[" + "9" * 5000 + ", 0]"),
     ("robot 'r1': path point 1 is too large for a number", "(5000 characters)")),
    ("int-5000-digits-json", "s.json", '{"version": 1, "robots": [{"id": "a", "path": [[0, 0], [' + "9" * 5000 + ", 0]]}]}",
     ("robot 'a': path point 1 is too large for a number",)),
    ("float-overflow", "s.yaml", _lane(v_max="1e400"), ("robot 'r1': v_max is too large for a number", "'1e400'")),
    ("float-overflow-json", "s.json", '{"version": 1, "robots": [{"id": "a", "path": [[0, 0], [1, 0]], "v_max": 1e400}]}',
     ("robot 'a': v_max is too large for a number",)),
    ("float-underflow", "s.yaml", _lane(sigma="1e-400"), ("robot 'r1': sigma is too small (it would read as 0)",)),
    ("bad-int-tag", "s.yaml", _lane(v_max="!!int 2.5"), ("line 5", "'2.5' is not a valid !!int")),
    ("python-tag", "s.yaml", _lane(v_max="!!python/object:os.system ls"), ("unsupported tag",)),
    ("local-tag", "s.yaml", _lane(v_max="!metres 3"), ("unsupported tag '!metres'",)),
    ("two-documents", "s.yaml", LANE + "---\n" + LANE, ("more than one YAML document",)),
    ("list-key", "s.yaml", "version: 1\n? [a, b]\n: 1\n", ("a mapping key must be a plain value",)),
    ("int-key", "s.yaml", LANE + "1: 2\n", ("field names must be strings, got 1",)),
]


@pytest.mark.parametrize("case, name, text, expected", RAW_CASES, ids=[c[0] for c in RAW_CASES])
def test_raw_scenario_message(tmp_path: Path, case: str, name: str, text: str, expected: tuple[str, ...]) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InvalidScenario) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"
    assert "\n" not in message and len(message) < 400, message


@pytest.mark.parametrize("case, name, text, expected", RAW_CASES, ids=[c[0] for c in RAW_CASES])
def test_raw_scenario_exit_2(tmp_path: Path, case: str, name: str, text: str, expected: tuple[str, ...]) -> None:
    from typer.testing import CliRunner

    from pvtplan.cli import app

    path = tmp_path / name
    path.write_text(text)
    result = CliRunner().invoke(app, ["plan", str(path), "-o", str(tmp_path / "out.json")])
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    err = result.stderr.strip()
    assert err.startswith(f"pvtplan: error: {path}: ") and "\n" not in err and "Traceback" not in err, err
    for part in expected:
        assert part in err, f"{part!r} not in {err!r}"
    assert not (tmp_path / "out.json").exists()


def test_yaml_core_schema_values(tmp_path: Path) -> None:
    # YAML 1.2 core: 010 is ten (not octal 8), 0o10 is eight, 0x10 sixteen, .inf never ends
    path = tmp_path / "s.yaml"
    path.write_text(
        "version: 1\nrobots:\n  - id: r1\n    path: [[0, 0], [010, 0], [0x10, 0], [0o10, 3]]\n"
        "    v_max: !!float 2\n    at_goal: !!str leave\n    v_goal: ~\n    turn_speed: null\n"
        "obstacles:\n  - {robot: r1, p: [1, 2], t: [5, .inf]}\n  - {robot: r1, p: [3, 4], t: [5, .INF]}\n"
        "  - {polygon: [[2, -1], [3, -1], [3, 1]], t: [0, null]}\n"
    )
    sc = load_scenario(path)
    r = sc.robots[0]
    assert r.path == ((0.0, 0.0), (10.0, 0.0), (16.0, 0.0), (8.0, 3.0))
    assert r.limits.v_max == 2.0 and r.at_goal == "leave" and r.v_goal is None and r.turn_speed is None
    assert [o.t for o in sc.obstacles] == [(5.0, math.inf), (5.0, math.inf), (0.0, math.inf)]
    assert sc.obstacles[2].world == 0 and sc.world_obstacles[0].t == (0.0, math.inf)


def test_json_null_and_infinity_end_a_window(tmp_path: Path) -> None:
    data = copy.deepcopy(BASE)
    data["obstacles"] = [{"robot": "r1", "p": [1, 2], "t": [3, None]}]
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    assert load_scenario(path).obstacles[0].t == (3.0, math.inf)
    path.write_text(json.dumps(data).replace("null", "Infinity"))
    assert load_scenario(path).obstacles[0].t == (3.0, math.inf)


def test_yaml_anchors_and_aliases_still_work(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("version: 1\nrobots:\n  - {id: a, path: &lane [[0, 0], [70, 0]], sigma: &s 0.2}\n"
                    "  - {id: b, path: *lane, sigma: *s, t_start: 30}\n")
    a, b = load_scenario(path).robots
    assert a.path == b.path and a.sigma == b.sigma == 0.2


def test_big_file_is_refused_before_parsing(tmp_path: Path) -> None:
    from pvtplan.io.reading import MAX_SCENARIO_BYTES

    path = tmp_path / "comments.yaml"
    line = "# " + "x" * 77 + "\n"
    path.write_text(LANE + line * (MAX_SCENARIO_BYTES // len(line) + 1))
    t0 = time.perf_counter()
    with pytest.raises(InvalidScenario, match=r"comments\.yaml: the file is larger than the supported 8 MiB"):
        load_scenario(path)
    assert time.perf_counter() - t0 < 1.0
    # just under the limit it is read (comments cost nothing once libyaml parses them)
    path.write_text(LANE + line * ((MAX_SCENARIO_BYTES - len(LANE)) // len(line)))
    t0 = time.perf_counter()
    assert load_scenario(path).robots[0].id == "r1"
    assert time.perf_counter() - t0 < 5.0


@pytest.mark.parametrize(
    "field, size, expected",
    [
        ("robots", 2_001, "robots: 2,001 robots, more than the supported 2,000"),
        ("path", 10_001, "robot 'r1': path has 10,001 points, more than the supported 10,000"),
        ("all-paths", 21 * 10_000, "robots: 210,000 path points in all, more than the supported 200,000"),
        ("obstacles", 10_001, "obstacles: 10,001 obstacles, more than the supported 10,000"),
        ("polygon", 1_001, "obstacles[0]: polygon has 1,001 points, more than the supported 1,000"),
        ("speed_limits", 1_001, "robot 'r1': 1,001 speed_limits, more than the supported 1,000"),
    ],
)
def test_input_size_limits(field: str, size: int, expected: str) -> None:
    data = copy.deepcopy(BASE)
    if field == "robots":
        data["robots"] = [{"id": f"r{k}", "path": [[0, k], [1, k]]} for k in range(size)]
    elif field == "path":
        data["robots"][0]["path"] = [[float(k), 0.0] for k in range(size)]
    elif field == "all-paths":
        data["robots"] = [{"id": f"r{k}", "path": [[float(j), k] for j in range(10_000)]} for k in range(size // 10_000)]
        data["robots"][0]["id"] = "r1"
    elif field == "obstacles":
        data["obstacles"] = [{"robot": "r1", "p": [1, 2], "t": [k, k + 1]} for k in range(size)]
    elif field == "polygon":
        data["obstacles"] = [{"polygon": [[math.cos(k), math.sin(k)] for k in range(size)], "t": [0, 1]}]
    else:
        data["robots"][0]["speed_limits"] = [{"p": [k / 100, (k + 1) / 100], "v_max": 1} for k in range(size)]
    t0 = time.perf_counter()
    with pytest.raises(InvalidScenario) as info:
        scenario_from_dict(data, source="big.yaml")
    assert str(info.value) == f"big.yaml: {expected}"
    assert time.perf_counter() - t0 < 3.0  # counted, not validated (a loose bound: the machine is shared)


def test_python_data_is_bounded_too() -> None:
    deep: Any = []
    for _ in range(5000):
        deep = [deep]
    with pytest.raises(InvalidScenario, match="nested more than 64 levels deep"):
        scenario_from_dict({**BASE, "x": deep})
    cyclic: list[Any] = []
    cyclic.append(cyclic)
    with pytest.raises(InvalidScenario, match="nested more than 64 levels deep"):
        scenario_from_dict({**BASE, "x": cyclic})
    shared = [0] * 1000
    wide = [shared] * 2000  # 2,000,000 values once expanded
    with pytest.raises(InvalidScenario, match="more than the supported 1,000,000 values"):
        scenario_from_dict({**BASE, "x": wide})


def test_turn_back_path_and_tiny_limits_load() -> None:
    # a path that turns back on itself is valid input: it loads, its conflict zones are real intervals
    from pvtplan.geometry import scenario_zones

    data = copy.deepcopy(BASE)
    data["robots"][0]["path"] = [[0, 0], [40, 0], [0, 0]]
    sc = scenario_from_dict(data)
    ((zone,),) = [z for z in scenario_zones(sc).values() if z]
    assert zone.zone_a[1] - zone.zone_a[0] > 1.0 and zone.zone_b[1] - zone.zone_b[0] > 1.0
    assert sc.robots[0].effective_speed_limits[0].v_max == 1.0  # the 180 degree turn has its turn speed


def test_plan_nesting_and_size_limits(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = plan_to_dict(sample_plan())
    deep: Any = {}
    for _ in range(2000):
        deep = {"k": deep}
    data["stats"] = {"x": deep}
    with pytest.raises(InvalidPlan, match="stats: nested more than 64 levels deep"):
        plan_from_dict(data, source="p.json")
    path = tmp_path / "p.json"
    path.write_text(json.dumps(plan_to_dict(sample_plan()))[:-1] + ', "x": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(InvalidPlan, match=r"p\.json: nested more than 64 levels deep"):
        load_plan(path)
    import pvtplan.io.plan as plan_module

    save_plan(sample_plan(), path)
    monkeypatch.setattr(plan_module, "MAX_PLAN_BYTES", 100)
    with pytest.raises(InvalidPlan, match=r"p\.json: the file is larger than the supported"):
        load_plan(path)


def test_plan_numbers_out_of_range(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    text = json.dumps(plan_to_dict(sample_plan()))
    path.write_text(text.replace('"compute_time_s": 0.25', '"compute_time_s": ' + "9" * 5000))
    with pytest.raises(InvalidPlan, match="compute_time_s is too large for a number"):
        load_plan(path)


# ---------------------------------------------------------------- fuzz: a Scenario or InvalidScenario, never anything else

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_coord = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
_point = st.tuples(_coord, _coord).map(list)

_junk = st.recursive(
    st.one_of(
        st.none(), st.booleans(), st.integers(), st.integers(min_value=10**300, max_value=10**4000),
        st.floats(), st.text(max_size=20), st.sampled_from(["present", "leave", "time", "yes", "1:30", ".inf"]),
    ),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=10,
)


@st.composite
def _scenario_mapping(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 4))
    robots = []
    for k in range(n):
        robot: dict[str, Any] = {"id": f"r{k}", "path": draw(st.lists(_point, min_size=2, max_size=5))}
        for name, strategy in (
            ("sigma", st.sampled_from([0.0, 0.1, 0.5])),
            ("at_start", st.sampled_from(["present", "absent"])),
            ("at_goal", st.sampled_from(["stay", "leave"])),
            ("noise", st.sampled_from(["time", "distance"])),
            ("turn_speed", st.sampled_from([None, 0.5, 1.0])),
            ("t_start", st.floats(0, 30)),
            ("v_start", st.sampled_from([0.0, 1.0, [0.0, 2.0]])),
            ("speed_limits", st.lists(st.builds(lambda a, w, v: {"p": [a, a + w], "v_max": v},
                                                st.floats(0, 50), st.floats(0.1, 20), st.floats(0.1, 3)), max_size=2)),
        ):
            if draw(st.booleans()):
                robot[name] = draw(strategy)
        robots.append(robot)
    data: dict[str, Any] = {"version": 1, "robots": robots}
    obstacles: list[dict[str, Any]] = []
    for _ in range(draw(st.integers(0, 2))):
        t0 = draw(st.floats(0, 50))
        end = draw(st.sampled_from([t0 + 5, math.inf]))
        if draw(st.booleans()):
            obstacles.append({"robot": f"r{draw(st.integers(0, n - 1))}", "p": [1.0, 3.0], "t": [t0, end]})
        else:
            obstacles.append({"polygon": draw(st.lists(_point, min_size=3, max_size=6)), "t": [t0, end]})
    data["obstacles"] = obstacles
    return data


def _mutate(data: Any, draw: Any) -> Any:
    """Replace one randomly chosen value anywhere in ``data`` with junk, or drop or add a key."""
    spots: list[tuple[Any, Any]] = []
    todo = [data]
    while todo:
        node = todo.pop()
        keys = list(node) if isinstance(node, dict) else range(len(node)) if isinstance(node, list) else []
        for key in keys:
            spots.append((node, key))
            todo.append(node[key])
    if not spots:
        return data
    node, key = draw(st.sampled_from(spots))
    action = draw(st.sampled_from(["replace", "replace", "drop", "add"]))
    if action == "replace":
        node[key] = draw(_junk)
    elif action == "drop" and isinstance(node, dict):
        del node[key]
    elif action == "add" and isinstance(node, dict):
        node[draw(st.text(max_size=8))] = draw(_junk)
    return data


def _bounded(fn: Callable[[], Any]) -> None:
    t0 = time.perf_counter()
    try:
        fn()
    except InvalidScenario as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 600, str(exc)
    assert time.perf_counter() - t0 < 5.0


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_fuzz_scenario_mappings(data: Any) -> None:
    mapping = data.draw(_scenario_mapping())
    for _ in range(data.draw(st.integers(0, 3))):
        mapping = _mutate(mapping, data.draw)
    _bounded(lambda: scenario_from_dict(copy.deepcopy(mapping), source="fuzz.yaml"))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_fuzz_scenario_text(tmp_path_factory: pytest.TempPathFactory, data: Any) -> None:
    mapping = data.draw(_scenario_mapping())
    text = yaml.safe_dump(mapping, sort_keys=False)
    for _ in range(data.draw(st.integers(0, 4))):
        at = data.draw(st.integers(0, len(text)))
        text = text[:at] + data.draw(st.sampled_from(["[", "]", "{", ":", "&a ", "*a", "!!", "- ", "\n", "0x", "#", "'"])) + text[at:]
    suffix = data.draw(st.sampled_from([".yaml", ".json"]))
    if suffix == ".json":
        text = json.dumps(mapping) if data.draw(st.booleans()) else text
    path = tmp_path_factory.mktemp("fuzz") / f"s{suffix}"
    path.write_text(text)
    _bounded(lambda: load_scenario(path))
