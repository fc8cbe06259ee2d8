"""Figures: what the path-time planes draw (artists and pixels), the regions
they are given, files in the format their suffix names, matplotlib only when
plotting."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from matplotlib.patches import Rectangle
from PIL import Image

from pvtplan.errors import InvalidInput
from pvtplan.io import save_figure, scenario_from_dict
from pvtplan.model import Box, Plan, Segment, Trajectory
from pvtplan.plot import plot_plan, plot_profile
from pvtplan.plot.planes import _source_palette
from pvtplan.regions import Regions, plan_regions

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
OBSTACLE = Box(5.0, 12.0, 20.0, 23.0, source="r1")


def lane(t0: float) -> Trajectory:
    """Accelerate at 2 m/s^2 for 1.5 s (2.25 m), then cruise at 3 m/s to 70 m."""
    return Trajectory((Segment(t0, 0.0, 0.0, 2.0, 1.5), Segment(t0 + 1.5, 2.25, 3.0, 0.0, 67.75 / 3.0)))


def lane_position(t0: float, t: float) -> float:
    """The same motion by hand, for checking what is drawn."""
    s = t - t0
    return 0.0 if s <= 0 else (s * s if s <= 1.5 else 2.25 + 3.0 * (s - 1.5))


PLAN = Plan("two", "pcbs", "solved", {"r1": lane(0.0), "r2": lane(1.0)})


def png_pixels(fig: object, tmp_path: Path, name: str = "fig.png") -> np.ndarray:
    out = tmp_path / name
    save_figure(fig, out)  # type: ignore[arg-type]
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    with Image.open(out) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB")).astype(int)


def rectangles(ax: object) -> list[Rectangle]:
    return [p for p in ax.patches if isinstance(p, Rectangle)]  # type: ignore[attr-defined]


def legend_labels(ax: object) -> list[str]:
    legend = ax.get_legend()  # type: ignore[attr-defined]
    return [t.get_text() for t in legend.get_texts()]


# ---------------------------------------------------------------- what is drawn


def test_the_trajectory_line_is_the_plan() -> None:
    drawn = plot_plan(SCENARIO, PLAN)
    assert drawn.panels == 2 and set(drawn.axes) == {"r1", "r2"}
    for rid, t0 in (("r1", 0.0), ("r2", 1.0)):
        ax = drawn.axes[rid]
        (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "plan"]
        t, p = np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)
        assert t[0] == pytest.approx(t0) and t[-1] == pytest.approx(t0 + 1.5 + 67.75 / 3.0)
        assert np.all(np.diff(t) >= 0) and len(t) > 10
        assert np.allclose(p, [lane_position(t0, x) for x in t], atol=1e-9)
        arrival = [ln for ln in ax.get_lines() if ln.get_label().startswith("arrival")]
        assert len(arrival) == 1 and list(arrival[0].get_ydata()) == [70.0]
        assert ax.get_title() == f"{rid}: arrival {t0 + 1.5 + 67.75 / 3.0:.2f} s"
    assert legend_labels(drawn.axes["r1"]) == ["known obstacle", "plan", "arrival 24.08 s"]
    assert legend_labels(drawn.axes["r2"]) == ["plan", "arrival 25.08 s"]
    assert "two — pcbs — solved, makespan 25.08 s" in drawn.figure.get_suptitle()


def test_one_rectangle_per_box_given() -> None:
    regions = {
        "r1": Regions(covers=(Box(4.0, 13.0, 18.0, 25.0, source="r1"),),
                      induced=(Box(2.0, 3.0, 40.0, 45.0, kind="robot", source="r2"),
                               Box(14.0, 16.0, 50.0, 55.0, kind="robot", source="r2"))),
        "r2": Regions(induced=(Box(3.0, 9.0, 30.0, 40.0, kind="robot", source="r1"),)),
    }
    drawn = plot_plan(SCENARIO, PLAN, regions)
    r1, r2 = drawn.axes["r1"], drawn.axes["r2"]
    assert len(rectangles(r1)) == 4  # two induced, the obstacle, its cover
    assert len(rectangles(r2)) == 1
    corners = {(round(p.get_x(), 9), round(p.get_y(), 9), round(p.get_width(), 9), round(p.get_height(), 9))
               for p in rectangles(r1)}
    assert corners == {(2.0, 40.0, 1.0, 5.0), (14.0, 50.0, 2.0, 5.0), (5.0, 20.0, 7.0, 3.0), (4.0, 18.0, 9.0, 7.0)}
    assert legend_labels(r1) == ["induced by r2", "known obstacle", "obstacle cover", "plan", "arrival 24.08 s"]
    assert legend_labels(r2)[0] == "induced by r1"
    # the two sources get different colours, neither grey
    c1, c2 = rectangles(r2)[0].get_facecolor(), rectangles(r1)[0].get_facecolor()
    assert c1[:3] != c2[:3]
    assert drawn.boxes["r2"] == (Box(3.0, 9.0, 30.0, 40.0, kind="robot", source="r1"),)


def test_many_sources_are_named_on_their_regions_not_in_a_legend() -> None:
    from pvtplan.plot.planes import LEGEND_SOURCES

    def induced(count: int) -> dict[str, Regions]:
        # count sources, each with a small and a large box; the name goes on the large one
        boxes = []
        for k in range(count):
            boxes.append(Box(1.0 + 2 * k, 1.5 + 2 * k, 5.0, 6.0, kind="robot", source=f"s{k}"))
            boxes.append(Box(1.0 + 2 * k, 2.5 + 2 * k, 30.0, 40.0, kind="robot", source=f"s{k}"))
        return {"r1": Regions(induced=tuple(boxes)), "r2": Regions()}

    many = plot_plan(SCENARIO, PLAN, induced(LEGEND_SOURCES + 1)).axes["r1"]
    texts = {t.get_text(): t.get_position() for t in many.texts}
    assert set(texts) == {f"s{k}" for k in range(LEGEND_SOURCES + 1)}
    assert texts["s0"] == pytest.approx((1.75, 35.0))  # the centre of its larger box
    assert not any(label.startswith("induced by") for label in legend_labels(many))
    assert "plan" in legend_labels(many)
    few = plot_plan(SCENARIO, PLAN, induced(LEGEND_SOURCES)).axes["r1"]
    assert not few.texts and sum(label.startswith("induced by") for label in legend_labels(few)) == LEGEND_SOURCES


def test_a_box_in_two_roles_is_drawn_once() -> None:
    # an induced box equal to a cover, and a cover equal to its obstacle (a noiseless robot's)
    regions = {"r1": Regions(covers=(OBSTACLE,), induced=(Box(5.0, 12.0, 20.0, 23.0, kind="robot", source="r2"),))}
    drawn = plot_plan(SCENARIO, PLAN, regions, robot="r1")
    assert len(rectangles(drawn.axes["r1"])) == 1
    assert drawn.boxes["r1"] == (OBSTACLE,)


def test_pixels_where_the_trajectory_lies(tmp_path: Path) -> None:
    drawn = plot_plan(SCENARIO, PLAN, robot="r1")
    pixels = png_pixels(drawn.figure, tmp_path)
    height = pixels.shape[0]
    ax = drawn.axes["r1"]

    def darkest(t: float, p: float) -> int:
        x, y = ax.transData.transform((t, p))  # display pixels, origin at the bottom left
        col, row = int(round(x)), int(round(height - y))
        return int(pixels[row - 1:row + 2, col - 1:col + 2].max(axis=-1).min())

    times = np.linspace(3.0, 22.0, 20)
    on_line = [darkest(t, lane_position(0.0, t)) for t in times]
    assert sum(v < 80 for v in on_line) >= 18, on_line  # black, except where the legend may sit
    below = [darkest(t, lane_position(0.0, t) - 12.0) for t in times if lane_position(0.0, t) > 14.0]
    assert sum(v > 200 for v in below) >= len(below) - 2, below  # white paper under the line


def test_an_unsolved_plan_draws_its_obstacles() -> None:
    failed = Plan("two", "prior", "infeasible", reason="no way")
    drawn = plot_plan(SCENARIO, failed)
    assert drawn.axes["r1"].get_title() == "r1: no trajectory (infeasible)"
    assert not [ln for ln in drawn.axes["r1"].get_lines() if ln.get_label() == "plan"]
    assert drawn.boxes["r1"] == (OBSTACLE,)


def test_into_a_given_figure() -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 4))
    drawn = plot_plan(SCENARIO, PLAN, robot="r2", fig=fig)
    assert drawn.figure is fig and fig.axes == [drawn.axes["r2"]]


def test_profile_draws_each_robots_speeds() -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    assert plot_profile(SCENARIO, PLAN, ax=ax) is fig
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert list(lines["r1"].get_xdata()) == pytest.approx([0.0, 1.5, 1.5 + 67.75 / 3.0])
    assert list(lines["r1"].get_ydata()) == [0.0, 3.0, 3.0]
    assert list(lines["r2"].get_xdata())[0] == 1.0
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["r1", "r2"]
    one = plot_profile(SCENARIO, PLAN, robot="r2")
    assert [ln.get_label() for ln in one.axes[0].get_lines() if not ln.get_label().startswith("_")] == ["r2"]


def test_unknown_robot() -> None:
    with pytest.raises(InvalidInput, match="robot 'zz'"):
        plot_plan(SCENARIO, PLAN, robot="zz")


def test_boxes_with_infinite_times_are_drawn() -> None:
    """A region from -inf (another robot already in the zone at the start) or to
    +inf (a robot that stays in the zone) is drawn up to the panel's edge,
    without matplotlib's 'invalid value' warnings."""
    regions = {"r2": Regions(induced=(Box(-math.inf, 19.7, 25.0, 64.0, kind="robot", source="r1"),
                                      Box(30.0, math.inf, 10.0, 20.0, kind="robot", source="r1"))),
               "r1": Regions(induced=(Box(-math.inf, math.inf, 60.0, 62.0, kind="robot", source="r2"),))}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drawn = plot_plan(SCENARIO, PLAN, regions)
        drawn.figure.canvas.draw()
    t0, t1 = drawn.t_range
    assert t0 == 0.0 and math.isfinite(t1) and t1 >= 30.0, "finite ends only set the time axis"
    assert drawn.boxes["r2"] == (Box(0.0, 19.7, 25.0, 64.0, kind="robot", source="r1"),
                                 Box(30.0, t1, 10.0, 20.0, kind="robot", source="r1"))
    assert Box(t0, t1, 60.0, 62.0, kind="robot", source="r2") in drawn.boxes["r1"]
    assert drawn.boxes["r1"][-1] == OBSTACLE, "the known obstacle"
    assert drawn.panels == 2


def test_region_colours_are_never_the_obstacles_grey() -> None:
    for n in (1, 8, 9, 10, 25):
        colours = _source_palette(n)
        assert len(colours) == n
        greys = [c for c in colours if max(c[:3]) - min(c[:3]) < 0.05]
        assert not greys, f"{n} sources: {greys}"
    assert len(set(_source_palette(9))) == 9 and len(set(_source_palette(18))) == 18


# ---------------------------------------------------------------- regions (computed apart from drawing)


def test_noiseless_regions_are_the_obstacles_and_the_zones() -> None:
    """Without noise an obstacle's cover is the obstacle, and the region one
    robot induces is its zone interval while the other is in its own (DESIGN.md 3)."""
    regions = plan_regions(SCENARIO, PLAN, exact=False)
    assert regions["r1"].covers == (OBSTACLE,) and regions["r2"].covers == ()
    assert regions["r1"].exact is None
    # the paths cross at 35 m on both; 2 m x 1 m footprints touch within 1.5 m of it
    zone = (33.5, 36.5)
    inside = [1.5 + (zone[0] - 2.25) / 3.0, 1.5 + (zone[1] - 2.25) / 3.0]  # r1 (t0 = 0) in its zone
    (b2,) = regions["r2"].induced
    assert (b2.t_lo, b2.t_hi, b2.p_lo, b2.p_hi) == pytest.approx((*inside, *zone), abs=1e-6)
    assert (b2.kind, b2.source) == ("robot", "r1")
    (b1,) = regions["r1"].induced
    assert (b1.t_lo, b1.t_hi, b1.p_lo, b1.p_hi) == pytest.approx((inside[0] + 1, inside[1] + 1, *zone), abs=1e-6)
    assert plan_regions(SCENARIO, PLAN, induced=False, exact=False)["r2"].induced == ()


def test_regions_follow_the_plans_cover() -> None:
    from pvtplan.coordinate import plan
    from pvtplan.scenarios import crossing

    sc = crossing(90.0, sigma=0.3)
    got = plan(sc, "pcbs")
    assert got.settings["cover"] == "safe"
    safe = plan_regions(sc, got, exact=False)
    tight = plan_regions(sc, dataclasses.replace(got, settings={**got.settings, "cover": "tight"}), exact=False)
    assert len(safe["b"].induced) == 1 < len(tight["b"].induced), "tight splits the window into several boxes"
    hull = safe["b"].induced[0]
    for b in tight["b"].induced:  # a tighter cover of the same region: inside the safe box
        assert hull.t_lo - 1e-9 <= b.t_lo and b.t_hi <= hull.t_hi + 1e-9
        assert hull.p_lo - 1e-9 <= b.p_lo and b.p_hi <= hull.p_hi + 1e-9


def test_exact_regions_are_shaded_where_they_exist() -> None:
    from pvtplan.coordinate import plan
    from pvtplan.scenarios import crossing

    sc = crossing(90.0, sigma=0.3)
    got = plan(sc, "pcbs")
    regions = plan_regions(sc, got)
    for rid, other in (("a", "b"), ("b", "a")):
        reg = regions[rid]
        assert reg.exact is not None and [(x.kind, x.source) for x in reg.exact] == [("robot", other)]
        mask = reg.exact[0].mask
        assert mask.shape == (len(reg.t_grid), len(reg.q_grid)) and mask.any()
        # the exact region lies inside its cover (the cover is a true cover)
        (cover,) = reg.induced
        t, q = np.meshgrid(reg.t_grid, reg.q_grid, indexing="ij")
        assert np.all((t[mask] >= cover.t_lo) & (t[mask] <= cover.t_hi))
        assert np.all((q[mask] >= cover.p_lo) & (q[mask] <= cover.p_hi))
    shaded = plot_plan(sc, got, regions)
    assert shaded.raw == {"a": 1, "b": 1}
    assert all(len(ax.collections) > 0 for ax in shaded.axes.values())
    plain = plot_plan(sc, got, plan_regions(sc, got, exact=False))
    assert plain.raw == {} and all(len(ax.collections) == 0 for ax in plain.axes.values())
    # with only a planned, a's region shows in b's plane and nothing in a's
    alone = plan(sc, "independent")
    one = Plan(alone.scenario, alone.method, alone.status, {"a": alone.trajectories["a"]})
    assert plot_plan(sc, one, plan_regions(sc, one)).raw == {"a": 0, "b": 1}


# ---------------------------------------------------------------- files


@pytest.mark.parametrize("suffix, magic", [(".png", PNG_SIGNATURE), (".pdf", b"%PDF"), (".svg", b"<?xml"),
                                           (".PNG", PNG_SIGNATURE)])
def test_save_figure_writes_the_suffixs_format(tmp_path: Path, suffix: str, magic: bytes) -> None:
    out = tmp_path / f"fig{suffix}"
    save_figure(plot_plan(SCENARIO, PLAN).figure, out)
    assert out.read_bytes().startswith(magic)
    assert [p.name for p in tmp_path.iterdir()] == [out.name], "no temporary file left"


def test_saved_png_has_the_figures_size(tmp_path: Path) -> None:
    both, one = plot_plan(SCENARIO, PLAN).figure, plot_plan(SCENARIO, PLAN, robot="r1").figure
    assert png_pixels(one, tmp_path, "one.png").shape[1] < png_pixels(both, tmp_path, "both.png").shape[1]
    width, height = both.get_size_inches() * both.dpi
    with Image.open(tmp_path / "both.png") as im:
        assert im.size == (round(width), round(height))


@pytest.mark.parametrize("name, named", [("fig.jpg", "suffix '.jpg'"), ("fig", "no suffix")])
def test_save_figure_rejects_other_suffixes(tmp_path: Path, name: str, named: str) -> None:
    with pytest.raises(InvalidInput, match=f"must end in .png, .pdf or .svg, got {named}"):
        save_figure(plot_plan(SCENARIO, PLAN).figure, tmp_path / name)
    assert not list(tmp_path.iterdir())


def test_importing_does_not_load_matplotlib() -> None:
    code = ("import sys, pvtplan.plot, pvtplan.cli, pvtplan.io, pvtplan.regions; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

