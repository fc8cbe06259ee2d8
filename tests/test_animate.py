"""Animations: frame counts, frames that show the scene, zones lighting up, file types."""

from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from pvtplan.errors import InvalidInput
from pvtplan.io import scenario_from_dict
from pvtplan.model import Plan, Segment, Trajectory
from pvtplan.plot import animate_plan
from pvtplan.scenarios import grid

# r1 drives along y = 0, r2 along x = 35; both reach the crossing (35, 0) at the same time
SCENARIO = scenario_from_dict(
    {
        "version": 1,
        "name": "cross",
        "defaults": {"sigma": 0.3},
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


def frames_of(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]


def red_pixels(frame: np.ndarray) -> int:
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return int(np.sum((r > 180) & (g < 60) & (b < 60)))


def test_gif_frame_count_and_frames(tmp_path: Path) -> None:
    target = tmp_path / "cross.gif"
    fps = 2
    count = animate_plan(SCENARIO, CLASH, target, fps=fps)
    assert count == math.ceil(MAKESPAN * fps) + 1 == 50
    frames = frames_of(target)
    assert len(frames) == count
    assert frames[0].shape == (480, 480, 3)  # 6 in at 80 dpi
    with Image.open(target) as im:
        assert im.info["duration"] == 1000 / fps and im.info["loop"] == 0
    for k in (0, count // 2, count - 1):
        drawn = np.sum(np.any(frames[k] < 200, axis=-1))
        assert drawn > 2000, f"frame {k} is (nearly) empty"
    assert not np.array_equal(frames[0], frames[count // 2]), "the robots move"


def test_conflict_zone_turns_red_while_both_robots_are_in(tmp_path: Path) -> None:
    target = tmp_path / "cross.gif"
    fps = 2
    animate_plan(SCENARIO, CLASH, target, fps=fps)
    frames = frames_of(target)
    clash = frames[round(AT_CROSSING * fps)]
    assert red_pixels(clash) > 50, "both robots in the zone: it is drawn red"
    assert red_pixels(frames[0]) == 0 and red_pixels(frames[-1]) == 0

    apart = Plan("cross", "pcbs", "solved", {"r1": lane(), "r2": lane(t0=5.0)})
    animate_plan(SCENARIO, apart, target, fps=fps)
    assert max(red_pixels(f) for f in frames_of(target)) == 0, "never both in: never red"


def test_frame_cap_and_duration(tmp_path: Path) -> None:
    target = tmp_path / "a.gif"
    assert animate_plan(SCENARIO, CLASH, target, fps=10, max_frames=20) == 20
    assert len(frames_of(target)) == 20
    assert animate_plan(SCENARIO, CLASH, target, fps=5, duration=2.0) == 11
    assert len(frames_of(target)) == 11
    assert animate_plan(SCENARIO, CLASH, target, fps=5, max_frames=1) == 1


def test_mp4_needs_ffmpeg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(InvalidInput, match="mp4 needs ffmpeg on PATH; write a .gif instead"):
        animate_plan(SCENARIO, CLASH, tmp_path / "a.mp4")
    assert not (tmp_path / "a.mp4").exists()


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not on PATH")
def test_mp4(tmp_path: Path) -> None:
    assert animate_plan(SCENARIO, CLASH, tmp_path / "a.mp4", fps=4, max_frames=12) == 12
    assert (tmp_path / "a.mp4").stat().st_size > 1000


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"path": "a.avi"}, "must end in .gif or .mp4"),
        ({"fps": 0}, "fps must be > 0"),
        ({"max_frames": 0}, "max_frames must be >= 1"),
        ({"duration": -1.0}, "duration must be > 0"),
    ],
)
def test_bad_arguments(tmp_path: Path, kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"path": "a.gif", **kwargs}
    target = tmp_path / str(args.pop("path"))
    with pytest.raises(InvalidInput, match=message):
        animate_plan(SCENARIO, CLASH, target, **args)  # type: ignore[arg-type]
    assert not target.exists()


def test_unsolved_plan(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="infeasible and has no trajectories"):
        animate_plan(SCENARIO, Plan("cross", "pcbs", "infeasible", reason="test"), tmp_path / "a.gif")


def test_eight_robots_render_fast(tmp_path: Path) -> None:
    """The paper's 8-robot grid, a 27 s plan at 10 fps: well under 20 s."""
    sc = grid(4, sigma=0.1, zones="paper")
    plan = Plan(sc.name, "pcbs", "solved",
                {r.id: lane(t0=0.5 * k) for k, r in enumerate(sc.robots)})
    began = time.perf_counter()
    count = animate_plan(sc, plan, tmp_path / "grid.gif", fps=10)
    seconds = time.perf_counter() - began
    assert count == math.ceil((MAKESPAN + 3.5) * 10) + 1
    assert seconds < 20, f"{count} frames took {seconds:.1f} s"
