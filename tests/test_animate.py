"""Animations: frame counts, frames that show the scene, zones lighting up, GIF and MP4."""

from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from pvtplan.errors import InvalidInput
from pvtplan.geometry import points_at
from pvtplan.io import scenario_from_dict
from pvtplan.model import Plan, Scenario, Segment, Trajectory
from pvtplan.plot import Animation, animate_plan
from pvtplan.plot.animation import _label_positions, _mover
from pvtplan.regions import plan_zones
from pvtplan.scenarios import grid

# r1 drives along y = 0, r2 along x = 35; both reach the crossing (35, 0) at the same time
SCENARIO = scenario_from_dict(
    {
        "version": 1,
        "name": "cross",
        # the time clock keeps the noise bands as narrow as these pixel counts expect
        "defaults": {"sigma": 0.3, "noise": "time"},
        "robots": [
            {"id": "r1", "path": [[0, 0], [70, 0]]},
            {"id": "r2", "path": [[35, -35], [35, 35]]},
        ],
    }
)


def lane(t0: float = 0.0, length: float = 70.0) -> Trajectory:
    """Accelerate at 2 m/s^2 to 3 m/s, then cruise to the end of the path."""
    return Trajectory((Segment(t0, 0.0, 0.0, 2.0, 1.5), Segment(t0 + 1.5, 2.25, 3.0, 0.0, (length - 2.25) / 3.0)))


CLASH = Plan("cross", "pcbs", "solved", {"r1": lane(), "r2": lane()})
MAKESPAN = 1.5 + 67.75 / 3.0  # 24.083 s
AT_CROSSING = 1.5 + (35 - 2.25) / 3.0  # 12.417 s: both robots at p = 35


def animate(scenario: Scenario, plan: Plan, **kwargs: object) -> Animation:
    return animate_plan(scenario, plan, plan_zones(scenario, plan), **kwargs)  # type: ignore[arg-type]


def write_gif(scenario: Scenario, plan: Plan, target: Path, **kwargs: object) -> int:
    """Render the GIF to ``target``; returns the frame count."""
    animation = animate(scenario, plan, **kwargs)
    target.write_bytes(animation.gif())
    return animation.frames


def frames_of(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]


def red_pixels(frame: np.ndarray) -> int:
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return int(np.sum((r > 180) & (g < 60) & (b < 60)))


def red_zones(frames: list[np.ndarray]) -> list[int]:
    """Red pixels per frame beyond those every frame has (the legend's red swatch)."""
    counts = [red_pixels(f) for f in frames]
    return [c - min(counts) for c in counts]


def test_gif_frame_count_and_frames(tmp_path: Path) -> None:
    target = tmp_path / "cross.gif"
    fps = 2
    count = write_gif(SCENARIO, CLASH, target, fps=fps)
    assert count == math.ceil(MAKESPAN * fps) + 1 == 50
    frames = frames_of(target)
    assert len(frames) == count
    assert frames[0].shape == (630, 630, 3)  # 7 in at 90 dpi
    with Image.open(target) as im:
        assert im.info["duration"] == 1000 / fps and im.info["loop"] == 0
    for k in (0, count // 2, count - 1):
        drawn = np.sum(np.any(frames[k] < 200, axis=-1))
        assert drawn > 2000, f"frame {k} is (nearly) empty"
    assert not np.array_equal(frames[0], frames[count // 2]), "the robots move"


def test_conflict_zone_turns_red_while_both_robots_are_in(tmp_path: Path) -> None:
    target = tmp_path / "cross.gif"
    fps = 2
    write_gif(SCENARIO, CLASH, target, fps=fps)
    red = red_zones(frames_of(target))
    # the zone is p in [33.5, 36.5] on both paths (footprint 2 m x 1 m): both are in for t in [11.92, 12.92]
    both_in = [k for k in range(len(red)) if 11.92 <= k / fps <= 12.92]
    assert both_in == [24, 25]
    assert min(red[k] for k in both_in) > 0 and max(red[k] for k in both_in) > 50, \
        "both robots in the zone: it is drawn red (partly under the robots)"
    assert all(red[k] == 0 for k in range(len(red)) if k not in both_in)
    assert red[0] == 0 and red[-1] == 0

    apart = Plan("cross", "pcbs", "solved", {"r1": lane(), "r2": lane(t0=5.0)})
    write_gif(SCENARIO, apart, target, fps=fps)
    frames = frames_of(target)
    assert max(red_zones(frames)) == 0, "never both in: never red"
    assert 0 < red_pixels(frames[0]) < 400, "the legend explains red (a small swatch)"


def test_frame_cap_and_duration(tmp_path: Path) -> None:
    target = tmp_path / "a.gif"
    assert write_gif(SCENARIO, CLASH, target, fps=10, max_frames=20) == 20
    assert len(frames_of(target)) == 20
    assert write_gif(SCENARIO, CLASH, target, fps=5, duration=2.0) == 11
    assert len(frames_of(target)) == 11
    assert write_gif(SCENARIO, CLASH, target, fps=5, max_frames=1) == 1
    assert np.allclose(animate(SCENARIO, CLASH, fps=5, duration=2.0).times, np.linspace(0.0, MAKESPAN, 11))


def test_mp4_needs_ffmpeg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    animation = animate(SCENARIO, CLASH, fps=2)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(InvalidInput, match="mp4 needs ffmpeg on PATH; write a .gif instead"):
        animation.mp4(tmp_path / "a.mp4")
    assert not (tmp_path / "a.mp4").exists()


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not on PATH")
def test_mp4(tmp_path: Path) -> None:
    animation = animate(SCENARIO, CLASH, fps=4, max_frames=12)
    assert animation.frames == 12
    animation.mp4(tmp_path / "a.mp4")
    assert (tmp_path / "a.mp4").stat().st_size > 1000


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"fps": 0}, "fps must be > 0"),
        ({"max_frames": 0}, "max_frames must be >= 1"),
        ({"duration": -1.0}, "duration must be > 0"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(InvalidInput, match=message):
        animate(SCENARIO, CLASH, **kwargs)


def test_unsolved_plan() -> None:
    with pytest.raises(InvalidInput, match="infeasible and has no trajectories"):
        animate(SCENARIO, Plan("cross", "pcbs", "infeasible", reason="test"))


def test_the_zones_drawn_are_the_zones_given(tmp_path: Path) -> None:
    """The animation computes no zones: without any, nothing lights up even
    when both robots are at the crossing; with the plan's, the zone does."""
    fps = 2
    bare = animate_plan(SCENARIO, CLASH, {}, fps=fps)
    (tmp_path / "bare.gif").write_bytes(bare.gif())
    assert max(red_zones(frames_of(tmp_path / "bare.gif"))) == 0
    zones = plan_zones(SCENARIO, CLASH)
    assert [(z.zone_a, z.zone_b) for z in zones[("r1", "r2")]] == [((33.5, 36.5), (33.5, 36.5))]
    drawn = animate_plan(SCENARIO, CLASH, zones, fps=fps)
    segments = drawn.figure.axes[0].collections[0].get_segments()
    assert len(segments) == 2  # the zone's stretch on each path
    xs = sorted(round(float(x), 6) for seg in segments for x in (seg[0][0], seg[-1][0]))
    assert xs == [33.5, 35.0, 35.0, 36.5], "r1's stretch along x, r2's at x = 35"


def test_eight_robots_render_fast(tmp_path: Path) -> None:
    """The paper's 8-robot grid, a 27 s plan at 10 fps: well under 20 s."""
    sc = grid(4, sigma=0.1, zones="paper")
    plan = Plan(sc.name, "pcbs", "solved",
                {r.id: lane(t0=0.5 * k) for k, r in enumerate(sc.robots)})
    began = time.perf_counter()
    count = write_gif(sc, plan, tmp_path / "grid.gif", fps=10)
    seconds = time.perf_counter() - began
    assert count == math.ceil((MAKESPAN + 3.5) * 10) + 1
    assert seconds < 20, f"{count} frames took {seconds:.1f} s"


def test_robots_are_where_the_model_puts_them() -> None:
    """docs/model.md section 2: a robot that stays stands at its goal after
    arriving (faded), one that leaves is gone; a present robot stands at its
    start before it starts, an absent one is not there."""
    times = np.array([-1.0, 0.0, AT_CROSSING, MAKESPAN, MAKESPAN + 2.0, MAKESPAN + 5.0])
    traj = lane()  # arrives at MAKESPAN with 3 m/s
    stays = scenario_from_dict({"version": 1, "robots": [
        {"id": "s", "path": [[0, 0], [70, 0]], "at_goal": "leave", "at_start": "present"}]}).robot("s")
    m = _mover(stays, traj, times)
    assert np.allclose(m.model_p, traj.position(times))
    assert np.allclose(m.centre[-2:], [[70.0, 0.0], [70.0, 0.0]]), "clamped at the goal"
    assert list(m.exists) == [True, True, True, True, False, False], "leaves at its arrival"
    assert list(m.parked) == [True, False, False, False, True, True]

    absent = scenario_from_dict({"version": 1, "robots": [
        {"id": "a", "path": [[0, 0], [70, 0]], "at_goal": "leave", "at_start": "absent"}]}).robot("a")
    assert list(_mover(absent, lane(t0=0.5), times).exists) == [False, False, True, True, False, False]

    stop = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 3.0), Segment(3.0, 9.0, 6.0, -3.0, 2.0)))  # ends at 15 m, 0 m/s
    short = scenario_from_dict({"version": 1, "name": "stop",
                                "robots": [{"id": "s", "path": [[0, 0], [10, 0], [10, 5]]}]}).robot("s")
    m = _mover(short, stop, np.array([5.0, 9.0, 30.0]))
    assert np.allclose(m.centre, [[10.0, 5.0]] * 3), "at_goal stay (the default): stands at its goal"
    assert list(m.exists) == [True, True, True]
    assert np.allclose(m.corners[-1].mean(axis=0), m.centre[-1])


def test_noise_band_follows_the_noise_clock() -> None:
    """The +-2 sigma band grows with the distance travelled under the distance
    clock (frozen while waiting and after arriving), with elapsed time under
    the time clock (frozen after arriving)."""
    wait = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, -2.0, 1.0),
                       Segment(2.0, 2.0, 0.0, 0.0, 10.0), Segment(12.0, 2.0, 0.0, 2.0, 2.0)))
    times = np.array([2.0, 11.0, 30.0])  # waiting at p = 2 from t = 2 to 12, arrives at t = 14 at p = 6
    for clock, expect in (("distance", [2.0, 2.0, 6.0]), ("time", [2.0, 11.0, 14.0])):
        r = scenario_from_dict({"version": 1, "robots": [
            {"id": "w", "path": [[0, 0], [6, 0]], "sigma": 0.5, "noise": clock, "at_goal": "leave"}]}).robot("w")
        m = _mover(r, wait, times)
        half = (m.band[:, -1, 0] - m.band[:, 0, 0]) / 2.0  # the band spans p +- 2 sigma sqrt(tau)
        assert np.allclose(half, 2.0 * 0.5 * np.sqrt(expect)), clock


def test_labels_of_robots_at_one_point_do_not_overlap() -> None:
    anchors = np.array([[[0.0, 0.0], [0.0, 0.0], [0.2, 0.1], [9.0, 0.0]]])  # one frame, three robots together
    placed = _label_positions(anchors, [1.0, 1.0, 1.0, 1.0], 0.5)[0]
    for i in range(4):
        for j in range(i):
            apart_x = abs(placed[i, 0] - placed[j, 0]) >= 1.0
            apart_y = abs(placed[i, 1] - placed[j, 1]) >= 0.5 - 1e-12
            assert apart_x or apart_y, (i, j, placed)
    assert np.allclose(placed[0], [0.0, 0.0]) and np.allclose(placed[3], [9.0, 0.0]), "lone labels stay put"


def test_known_obstacles_are_drawn_while_active(tmp_path: Path) -> None:
    """The obstacle on r1's path at p in [20, 23] during t in [5, 12] is
    hatched only then (a dotted outline otherwise)."""
    with_ob = scenario_from_dict({"version": 1, "name": "cross", "defaults": {"sigma": 0.3, "noise": "time"},
                                  "robots": [{"id": "r1", "path": [[0, 0], [70, 0]]},
                                             {"id": "r2", "path": [[35, -35], [35, 35]]}],
                                  "obstacles": [{"robot": "r1", "p": [20, 23], "t": [5, 12]}]})
    apart = Plan("cross", "pcbs", "solved", {"r1": lane(t0=9.0), "r2": lane()})
    fps = 2
    write_gif(with_ob, apart, tmp_path / "ob.gif", fps=fps)
    write_gif(SCENARIO, apart, tmp_path / "plain.gif", fps=fps)
    ob, plain = frames_of(tmp_path / "ob.gif"), frames_of(tmp_path / "plain.gif")
    assert len(ob) == len(plain)

    def changed(k: int) -> int:
        return int(np.sum(np.any(np.abs(ob[k].astype(int) - plain[k]) > 40, axis=-1)))

    outline = changed(2 * fps)  # t = 2 s: only the outline (and the legend entry) differ
    assert outline > 0
    for t in (5.0, 8.0, 12.0):
        assert changed(round(t * fps)) > outline + 100, f"t = {t}: the active obstacle is hatched"
    assert abs(changed(round(13.0 * fps)) - outline) <= 20, "inactive again"


# two robots on one lane, the same direction: a following zone (a headway band)
FOLLOW = scenario_from_dict(
    {
        "version": 1,
        "name": "follow",
        # they appear at the start and leave at the end: only the lane is shared
        "defaults": {"sigma": 0.0, "at_start": "absent", "at_goal": "leave"},
        "robots": [
            {"id": "lead", "path": [[0, 0], [70, 0]]},
            {"id": "back", "path": [[0, 0], [70, 0]]},
        ],
    }
)


def test_following_zone_is_red_only_when_closer_than_its_band() -> None:
    zones = plan_zones(FOLLOW, Plan("follow", "pcbs", "solved", {"lead": lane(), "back": lane(t0=3.0)}))
    assert any(z.band is not None for pair in zones.values() for z in pair)

    def states(plan: Plan) -> np.ndarray:
        animation = animate_plan(FOLLOW, plan, zones, fps=2)
        update = animation._update  # the scene's frame states
        scene = update.__self__  # type: ignore[attr-defined]
        return np.asarray(scene.state)

    # 3 s apart at up to 3 m/s: both on the lane for most of the run, never within 2 m
    apart = states(Plan("follow", "pcbs", "solved", {"lead": lane(), "back": lane(t0=3.0)}))
    assert (apart == 1).any() and not (apart == 2).any(), "following at a distance is no conflict"
    # 0.3 s apart: 0.9 m behind once both cruise, footprints 2 m long overlap
    close = states(Plan("follow", "pcbs", "solved", {"lead": lane(), "back": lane(t0=0.3)}))
    assert (close == 2).any()


def test_still_at_an_instant(tmp_path: Path) -> None:
    def red_at(t: float) -> int:
        still = animate(SCENARIO, CLASH, at=t)
        assert still.frames == 1 and still.times[0] == t
        target = tmp_path / f"still-{t}.png"
        still.figure.savefig(target)
        return red_pixels(np.asarray(Image.open(target).convert("RGB")))

    legend = red_at(1.0)  # neither robot in the zone: only the legend's swatch is red
    assert red_at(20.0) == legend
    assert red_at(12.0) > legend + 50, "both robots in the zone at 12 s (11.92-12.92): drawn red"
    with pytest.raises(InvalidInput, match="at must be"):
        animate(SCENARIO, CLASH, at=math.inf)
