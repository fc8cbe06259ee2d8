"""Tests of scenarios.py: the paper's grid, the crossing pair, and the v1 file mapping."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from pvtplan.errors import InvalidInput
from pvtplan.geometry import scenario_zones
from pvtplan.model import KnownObstacle, Limits, Robot, Safety, Scenario
from pvtplan.scenarios import ROBOT_FIELDS, crossing, grid, lane_positions, scenario_to_dict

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
    assert lane_positions(3, spacing=5.0) == pytest.approx([30.0, 35.0, 40.0])
    assert lane_positions(2, spacing=4.0) == pytest.approx([33.0, 37.0])
    sc = grid(2, spacing=[10.0, 60.0])
    assert sc.robot("h2").path == ((0.0, 60.0), (70.0, 60.0))
    assert sc.robot("v1").path == ((10.0, 70.0), (10.0, 0.0))
    with pytest.raises(InvalidInput, match="spacing"):
        grid(2, spacing=[1.0, 2.0, 3.0])
    with pytest.raises(InvalidInput, match="spacing"):
        grid(2, spacing=0.0)
    with pytest.raises(InvalidInput, match="n must be"):
        grid(0)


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
            )
        )
    return Scenario(
        robots=tuple(robots),
        obstacles=tuple(KnownObstacle(o["robot"], tuple(o["p"]), tuple(o["t"])) for o in data.get("obstacles", [])),
        safety=Safety(**data.get("safety", {})),
        horizon=data.get("horizon"),
        name=data.get("name", "scenario"),
    )


def test_scenario_to_dict_shape() -> None:
    sc = grid(2, sigma=0.1, zones="paper")
    d = scenario_to_dict(sc)
    assert list(d) == ["version", "name", "defaults", "safety", "robots", "obstacles"]
    assert d["version"] == 1 and d["name"] == "grid-n2"
    assert d["defaults"] == {
        "length": 2.0, "width": 1.0, "v_min": 0.0, "v_max": 3.0, "a_min": -3.0, "a_max": 2.0,
        "v_goal": None, "sigma": 0.1, "t_start": 0.0,
    }
    assert d["safety"] == {"p_eps": 0.01, "cover": "safe", "zones": "paper"}
    assert d["robots"][0] == {"id": "h1", "path": [[0.0, 70 / 3], [70.0, 70 / 3]], "v_start": 0.0}
    assert d["robots"][3] == {"id": "v2", "path": [[140 / 3, 70.0], [140 / 3, 0.0]], "v_start": 1.5}
    assert d["obstacles"] == []
    # plain YAML types only
    assert yaml.safe_load(yaml.safe_dump(d)) == d


def test_scenario_to_dict_round_trip() -> None:
    base = grid(2, sigma=0.2, horizon=150.0)
    odd = Robot("odd", ((0, 0), (5, 5), (10, 0)), length=1.5, v_start=(0.0, 1.0), v_goal=(0.0, 0.0), t_start=2.0)
    sc = Scenario(
        robots=base.robots + (odd,),
        obstacles=(KnownObstacle("h1", (20.0, 23.0), (5.0, 12.0)),),
        safety=base.safety,
        horizon=base.horizon,
        name="mixed",
    )
    d = scenario_to_dict(sc)
    assert d["horizon"] == 150.0
    assert d["robots"][-1]["v_start"] == [0.0, 1.0] and d["robots"][-1]["v_goal"] == 0.0
    assert d["obstacles"] == [{"robot": "h1", "p": [20.0, 23.0], "t": [5.0, 12.0]}]
    assert _read_v1(yaml.safe_load(yaml.safe_dump(d))) == sc


def test_scenario_to_dict_reads_back_through_io() -> None:
    io = pytest.importorskip("pvtplan.io")
    sc = grid(3, sigma=0.1, p_eps=0.05, zones="paper")
    assert io.scenario_from_dict(scenario_to_dict(sc)) == sc


EXAMPLE_FILES = ["fig1.yaml", "single_obstacle.yaml", "angled.yaml", "merge.yaml", "obstacle_crossing.yaml"]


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
