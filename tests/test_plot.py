"""Figures: non-empty PNGs, one panel per robot, matplotlib only when plotting."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from pvtplan.errors import InvalidInput
from pvtplan.io import scenario_from_dict
from pvtplan.model import Box, Plan, Segment, Trajectory
from pvtplan.plot import obstacle_covers, plot_plan, plot_profile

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
