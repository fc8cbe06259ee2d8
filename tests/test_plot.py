"""Figures: non-empty PNGs, one panel per robot, matplotlib only when plotting."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from PIL import Image

from pvtplan.errors import InvalidInput
from pvtplan.io import scenario_from_dict
from pvtplan.model import Box, Plan, Segment, Trajectory
from pvtplan.plot import _source_palette, obstacle_covers, plot_plan, plot_profile

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

SCENARIO = scenario_from_dict(
    {
        "version": 1,
        "name": "two",
        "robots": [
            {"id": "r1", "path": [[0, 0], [70, 0]]},
            {"id": "r2", "path": [[35, -35], [35, 35]], "t_start": 1.0},
        ],
        "obstacles": [{"robot": "r1", "p": [20, 23], "t": [5, 12]}],
    }
)


def lane(t0: float) -> Trajectory:
    return Trajectory((Segment(t0, 0.0, 0.0, 2.0, 1.5), Segment(t0 + 1.5, 2.25, 3.0, 0.0, 67.75 / 3.0)))


PLAN = Plan("two", "pcbs", "solved", {"r1": lane(0.0), "r2": lane(1.0)})


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


def test_plot_plan_writes_png(tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    plot_plan(SCENARIO, PLAN, out)
    width, height = png_size(out)
    assert width > 300 and height > 200
    assert out.stat().st_size > 5000
    assert os.listdir(tmp_path) == ["fig.png"]


def test_one_robot_is_one_panel(tmp_path: Path) -> None:
    both, one = tmp_path / "both.png", tmp_path / "one.png"
    plot_plan(SCENARIO, PLAN, both)
    plot_plan(SCENARIO, PLAN, one, robot="r1")
    assert png_size(one)[0] < png_size(both)[0]


def test_regions_and_unsolved_plans(tmp_path: Path) -> None:
    regions = {"r2": [Box(3.0, 9.0, 30.0, 40.0, kind="robot", source="r1")],
               "r1": [Box(5.0, 12.0, 20.0, 23.0)]}  # equal to the cover: drawn once
    out = tmp_path / "regions.png"
    plot_plan(SCENARIO, PLAN, out, regions=regions)
    png_size(out)
    failed = Plan("two", "prior", "infeasible", reason="no way")
    out2 = tmp_path / "failed.png"
    plot_plan(SCENARIO, failed, out2)
    png_size(out2)


def test_profile(tmp_path: Path) -> None:
    out = tmp_path / "speed.png"
    plot_profile(SCENARIO, PLAN, out)
    assert png_size(out)[0] > 300


def test_unknown_robot(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="robot 'zz'"):
        plot_plan(SCENARIO, PLAN, tmp_path / "x.png", robot="zz")
    assert not (tmp_path / "x.png").exists()


def test_noiseless_covers_are_the_obstacles() -> None:
    covers = obstacle_covers(SCENARIO)
    assert covers == {"r1": [], "r2": []}, "without noise no cover is drawn beside the obstacle"


def test_importing_does_not_load_matplotlib() -> None:
    code = "import sys, pvtplan.plot, pvtplan.cli, pvtplan.io; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_boxes_with_infinite_times_are_drawn(tmp_path: Path) -> None:
    """A region from -inf (another robot already in the zone at the start) or to
    +inf (a robot that stays in the zone) is drawn up to the panel's edge,
    without matplotlib's 'invalid value' warnings."""
    regions = {"r2": [Box(-math.inf, 19.7, 25.0, 64.0, kind="robot", source="r1"),
                      Box(30.0, math.inf, 10.0, 20.0, kind="robot", source="r1")],
               "r1": [Box(-math.inf, math.inf, 60.0, 62.0, kind="robot", source="r2")]}
    out = tmp_path / "inf.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drawn = plot_plan(SCENARIO, PLAN, out, regions=regions)
    png_size(out)
    t0, t1 = drawn.t_range
    assert t0 == 0.0 and math.isfinite(t1) and t1 >= 30.0, "finite ends only set the time axis"
    assert drawn.boxes["r2"] == (Box(0.0, 19.7, 25.0, 64.0, kind="robot", source="r1"),
                                 Box(30.0, t1, 10.0, 20.0, kind="robot", source="r1"))
    assert Box(t0, t1, 60.0, 62.0, kind="robot", source="r2") in drawn.boxes["r1"]
    assert drawn.boxes["r1"][-1] == Box(5.0, 12.0, 20.0, 23.0, source="r1"), "the known obstacle"
    assert drawn.panels == 2


def test_region_colours_are_never_the_obstacles_grey() -> None:
    for n in (1, 8, 9, 10, 25):
        colours = _source_palette(n)
        assert len(colours) == n
        greys = [c for c in colours if max(c[:3]) - min(c[:3]) < 0.05]
        assert not greys, f"{n} sources: {greys}"
    assert len(set(_source_palette(9))) == 9 and len(set(_source_palette(18))) == 18


def test_raw_regions_are_shaded_where_they_exist(tmp_path: Path) -> None:
    from pvtplan.coordinate import plan
    from pvtplan.plot import induced_regions
    from pvtplan.scenarios import crossing

    sc = crossing(90.0, sigma=0.3)
    got = plan(sc, "pcbs")
    fig = plot_plan(sc, got, tmp_path / "raw.png", regions=induced_regions(sc, got), raw=True)
    # each robot's plane holds the other's exact region
    assert fig.raw == {"a": 1, "b": 1}
    plain = plot_plan(sc, got, tmp_path / "plain.png", regions=induced_regions(sc, got))
    assert plain.raw == {}
    assert (tmp_path / "raw.png").read_bytes() != (tmp_path / "plain.png").read_bytes()
    # with only a planned, a's region shows in b's plane and nothing in a's
    alone = plan(sc, "independent")
    one = Plan(alone.scenario, alone.method, alone.status, {"a": alone.trajectories["a"]})
    assert plot_plan(sc, one, tmp_path / "one.png", raw=True).raw == {"a": 0, "b": 1}
