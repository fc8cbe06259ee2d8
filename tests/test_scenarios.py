"""Tests of scenarios.py: the paper's grid, the crossing pair, and the v1 file mapping."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from pvtplan.errors import InvalidInput
from pvtplan.geometry import scenario_zones
from pvtplan.geometry import polygon_interval
from pvtplan.model import KnownObstacle, Limits, Robot, Safety, Scenario, SpeedLimit, WorldObstacle
from pvtplan.scenarios import ROBOT_FIELDS, crossing, grid, lane_positions, scenario_to_dict, with_world_obstacles

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_grid_lanes_ids_and_start_speeds() -> None:
    sc = grid(4)
    assert sc.name == "grid-n4"
    assert sc.ids == ("h1", "h2", "h3", "h4", "v1", "v2", "v3", "v4")
    lanes = [14.0, 28.0, 42.0, 56.0]  # 70 k / 5
    for k, y in enumerate(lanes):
        h, v = sc.robot(f"h{k + 1}"), sc.robot(f"v{k + 1}")
        assert h.path == ((0.0, y), (70.0, y))  # left to right
        assert v.path == ((y, 70.0), (y, 0.0))  # top to bottom
        assert h.v_start == v.v_start == (k / 4 * 3.0, k / 4 * 3.0)
    for r in sc.robots:
        assert r.path_length == 70.0
        assert (r.length, r.width) == (2.0, 1.0)
        assert r.limits == Limits(0.0, 3.0, -3.0, 2.0)
        assert r.v_goal is None and r.sigma == 0.0
    assert sc.safety == Safety(p_eps=0.01, cover="safe", zones="geometric")
    assert sc.obstacles == () and sc.horizon is None


def test_grid_settings() -> None:
    sc = grid(3, sigma=0.3, p_eps=1e-3, zones="paper", cover="tight", v_max=2.0, horizon=200.0, name="x")
    assert sc.name == "x" and sc.horizon == 200.0
    assert sc.safety == Safety(p_eps=1e-3, cover="tight", zones="paper")
    assert all(r.sigma == 0.3 and r.limits.v_max == 2.0 for r in sc.robots)
    assert [r.v_start[0] for r in sc.robots[:3]] == pytest.approx([0.0, 2 / 3, 4 / 3])


def test_grid_spacing() -> None:
    assert lane_positions(3) == pytest.approx([17.5, 35.0, 52.5])
    assert lane_positions(3, spacing=5.0) == pytest.approx([5.0, 10.0, 15.0])
    sc = grid(2, spacing=[10.0, 60.0])
    assert sc.robot("h2").path == ((0.0, 60.0), (70.0, 60.0))
    assert sc.robot("v1").path == ((10.0, 70.0), (10.0, 0.0))
    with pytest.raises(InvalidInput, match="spacing"):
        grid(2, spacing=[1.0, 2.0, 3.0])
    with pytest.raises(InvalidInput, match="spacing"):
        grid(2, spacing=0.0)
    with pytest.raises(InvalidInput, match="n must be"):
        grid(0)


def test_grid_grows_with_spacing() -> None:
    sc = grid(6, spacing=10.0)  # the side grows to 10 * 7 = 70: the paper's n = 6 layout
    assert sc.robots == grid(6).robots
    big = grid(50, spacing=4.0)
    assert len(big.robots) == 100
    assert big.robot("h1").path == ((0.0, 4.0), (204.0, 4.0)) and big.robot("v50").path == ((200.0, 204.0), (200.0, 0.0))
    assert all(r.path_length == 204.0 for r in big.robots)
    with pytest.raises(InvalidInput, match="spacing or side, not both"):
        grid(3, spacing=5.0, side=100.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n=100), "grid: 100 lanes across 70 m are 0.693 m apart, closer than the robots need "
                      "(width 1 m + 0.5 m clearance = 1.5 m): at most n = 45 fits, or give spacing >= 1.5 m"),
        (dict(n=46), "at most n = 45 fits"),
        (dict(n=20, width=3.0), "(width 3 m + 0.5 m clearance = 3.5 m): at most n = 19 fits"),
        (dict(n=4, spacing=1.2), "grid: spacing 1.2 m is closer than the robots need "
                                 "(width 1 m + 0.5 m clearance): the smallest spacing is 1.5 m"),
        (dict(n=3, spacing=[10.0, 11.0, 30.0]), "grid: spacing puts two lanes 1 m apart"),
    ],
)
def test_grid_refuses_lanes_closer_than_the_footprints(kwargs: dict[str, Any], message: str) -> None:
    n = kwargs.pop("n")
    with pytest.raises(InvalidInput) as info:
        grid(n, **kwargs)
    assert message in str(info.value), str(info.value)


def test_grid_limits_are_tight() -> None:
    # the largest n the message offers does fit, and one more does not (independently: 70 / (n + 1) >= 1.5)
    for width in (0.5, 1.0, 2.0, 3.3):
        need = width + 0.5
        n_max = max(n for n in range(1, 200) if 70.0 / (n + 1) >= need)
        grid(n_max, width=width)
        with pytest.raises(InvalidInput, match=f"at most n = {n_max} fits"):
            grid(n_max + 1, width=width)
    grid(4, spacing=1.5)  # exactly width + clearance


def test_generators_write_the_paper_model() -> None:
    from pvtplan.scenarios import PAPER_MODEL, crossing, random_crossings

    for sc in (grid(3), crossing(60.0), random_crossings(4)):
        for r in sc.robots:
            assert (r.at_start, r.at_goal, r.noise, r.turn_speed) == ("absent", "leave", "time", None)
        d = scenario_to_dict(sc)
        for key, value in PAPER_MODEL.items():
            assert d["defaults"][key] == value


def test_grid_crossings_every_h_meets_every_v_once() -> None:
    n = 3
    zones = scenario_zones(grid(n))
    for (a, b), zs in zones.items():
        assert len(zs) == (1 if a[0] != b[0] else 0)


def test_crossing_generator() -> None:
    sc = crossing(30.0, arm=10.0)
    a, b = sc.robots
    assert a.path == ((-10.0, 0.0), (10.0, 0.0))
    assert b.path[1] == pytest.approx((10 * math.cos(math.pi / 6), 5.0))
    assert b.path_length == pytest.approx(20.0)
    with pytest.raises(InvalidInput, match="angle"):
        crossing(0.0)


def _read_v1(data: dict[str, Any]) -> Scenario:
    """A minimal independent reader of the v1 mapping (defaults, then per-robot fields)."""
    assert data["version"] == 1
    defaults = data.get("defaults", {})
    robots = []
    for entry in data["robots"]:
        f = {**defaults, **{k: v for k, v in entry.items() if k not in ("id", "path")}}
        assert set(f) == set(ROBOT_FIELDS)
        robots.append(
            Robot(
                entry["id"],
                tuple(tuple(pt) for pt in entry["path"]),
                length=f["length"],
                width=f["width"],
                limits=Limits(f["v_min"], f["v_max"], f["a_min"], f["a_max"]),
                v_start=f["v_start"],
                v_goal=f["v_goal"],
                sigma=f["sigma"],
                t_start=f["t_start"],
                at_start=f["at_start"],
                at_goal=f["at_goal"],
                noise=f["noise"],
                speed_limits=tuple(SpeedLimit(sl["p"][0], sl["p"][1], sl["v_max"]) for sl in f["speed_limits"]),
                turn_speed=f["turn_speed"],
                turn_angle=f["turn_angle"],
            )
        )
    raw = data.get("obstacles", [])
    world = tuple(WorldObstacle(tuple(map(tuple, o["polygon"])), tuple(o["t"])) for o in raw if "polygon" in o)
    boxes = []
    for k, w in enumerate(world):  # brute force over the robots, in order (world_obstacle_boxes uses an STRtree)
        for r in robots:
            interval = polygon_interval(r, w.polygon)
            if interval is not None:
                boxes.append(KnownObstacle(r.id, interval, w.t, world=k))
    return Scenario(
        robots=tuple(robots),
        obstacles=tuple(KnownObstacle(o["robot"], tuple(o["p"]), tuple(o["t"])) for o in raw if "polygon" not in o)
        + tuple(boxes),
        safety=Safety(**data.get("safety", {})),
        horizon=data.get("horizon"),
        name=data.get("name", "scenario"),
        world_obstacles=world,
    )


def test_scenario_to_dict_shape() -> None:
    sc = grid(2, sigma=0.1, zones="paper")
    d = scenario_to_dict(sc)
    assert list(d) == ["version", "name", "defaults", "safety", "robots", "obstacles"]
    assert d["version"] == 1 and d["name"] == "grid-n2"
    assert d["defaults"] == {
        "length": 2.0, "width": 1.0, "v_min": 0.0, "v_max": 3.0, "a_min": -3.0, "a_max": 2.0,
        "v_goal": None, "sigma": 0.1, "t_start": 0.0,
        "at_start": "absent", "at_goal": "leave", "noise": "time", "speed_limits": [], "turn_speed": None,
        "turn_angle": 30.0,
    }
    assert d["safety"] == {"p_eps": 0.01, "cover": "safe", "zones": "paper"}
    assert d["robots"][0] == {"id": "h1", "path": [[0.0, 70 / 3], [70.0, 70 / 3]], "v_start": 0.0}
    assert d["robots"][3] == {"id": "v2", "path": [[140 / 3, 70.0], [140 / 3, 0.0]], "v_start": 1.5}
    assert d["obstacles"] == []
    # plain YAML types only
    assert yaml.safe_load(yaml.safe_dump(d)) == d


def test_scenario_to_dict_round_trip() -> None:
    base = grid(2, sigma=0.2, horizon=150.0)
    odd = Robot("odd", ((0, 0), (5, 5), (10, 0)), length=1.5, v_start=(0.0, 1.0), v_goal=(0.0, 0.0), t_start=2.0,
                speed_limits=(SpeedLimit(1.0, 3.0, 0.5),), turn_angle=45.0)
    area = WorldObstacle(((20.0, 20.0), (40.0, 20.0), (40.0, 25.0)), (3.0, math.inf))
    sc = with_world_obstacles(Scenario(
        robots=base.robots + (odd,),
        obstacles=(KnownObstacle("h1", (20.0, 23.0), (5.0, 12.0)), KnownObstacle("odd", (1.0, 2.0), (0.0, math.inf))),
        safety=base.safety,
        horizon=base.horizon,
        name="mixed",
    ), [area])
    assert [o.robot for o in sc.obstacles if o.world == 0] == ["h1", "v1"]  # the lanes at 70/3 m cross the area
    d = scenario_to_dict(sc)
    assert d["horizon"] == 150.0
    assert d["robots"][-1]["v_start"] == [0.0, 1.0] and d["robots"][-1]["v_goal"] == 0.0
    assert d["robots"][-1]["at_goal"] == "stay" and d["robots"][-1]["noise"] == "distance"
    assert d["robots"][-1]["speed_limits"] == [{"p": [1.0, 3.0], "v_max": 0.5}] and d["robots"][-1]["turn_speed"] == 1.0
    assert d["obstacles"] == [
        {"robot": "h1", "p": [20.0, 23.0], "t": [5.0, 12.0]},
        {"robot": "odd", "p": [1.0, 2.0], "t": [0.0, math.inf]},
        {"polygon": [[20.0, 20.0], [40.0, 20.0], [40.0, 25.0]], "t": [3.0, math.inf]},  # written once, as drawn
    ]
    assert _read_v1(yaml.safe_load(yaml.safe_dump(d))) == sc


def test_scenario_to_dict_reads_back_through_io() -> None:
    io = pytest.importorskip("pvtplan.io")
    sc = grid(3, sigma=0.1, p_eps=0.05, zones="paper")
    assert io.scenario_from_dict(scenario_to_dict(sc)) == sc
    floor = with_world_obstacles(sc, [WorldObstacle(((10.0, 10.0), (30.0, 10.0), (30.0, 30.0), (10.0, 30.0)), (5.0, 9.0))])
    assert io.scenario_from_dict(scenario_to_dict(floor)) == floor


EXAMPLE_FILES = ["fig1.yaml", "single_obstacle.yaml", "angled.yaml", "merge.yaml", "obstacle_crossing.yaml",
                 "parking.yaml", "convoy.yaml", "merge_queue.yaml", "slow_zone.yaml", "closed_area.yaml"]


def test_examples_load_and_say_their_model() -> None:
    from pvtplan.io import load_scenario

    for path in EXAMPLES.glob("*.yaml"):
        load_scenario(path)
    for name in EXAMPLE_FILES:
        header = "".join(line for line in (EXAMPLES / name).read_text().splitlines(keepends=True)
                         if line.startswith("#")).lower()
        assert "model" in header and ("noise" in header or "drift" in header), name


@pytest.mark.parametrize("name", EXAMPLE_FILES)
def test_example_files(name: str) -> None:
    data = yaml.safe_load((EXAMPLES / name).read_text())
    sc = _read_v1(data)
    assert 1 <= len(sc.robots) <= 8
    zones = scenario_zones(sc)
    if len(sc.robots) > 1:
        assert any(zones.values())
    io = pytest.importorskip("pvtplan.io")
    assert io.scenario_from_dict(data) == sc


def test_fig1_is_the_generated_grid() -> None:
    data = yaml.safe_load((EXAMPLES / "fig1.yaml").read_text())
    assert data == scenario_to_dict(grid(4, sigma=0.1, p_eps=0.01, zones="paper", name="fig1"))


def test_example_geometry() -> None:
    angled = _read_v1(yaml.safe_load((EXAMPLES / "angled.yaml").read_text()))
    assert any(len(r.path) > 2 for r in angled.robots)
    merge = _read_v1(yaml.safe_load((EXAMPLES / "merge.yaml").read_text()))
    zones = scenario_zones(merge)
    (shared,) = zones[(merge.robots[0].id, merge.robots[1].id)]
    assert shared.zone_a[1] - shared.zone_a[0] > 20.0  # the shared stretch makes one long zone
