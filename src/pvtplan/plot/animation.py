"""A plan seen from above, animated: footprints, noise bands, zones lighting up.

:func:`animate_plan` builds the scene once from data (the scenario, the plan
and the conflict zones it is given) and returns an :class:`Animation`, which
renders to GIF bytes or, through ffmpeg, to an MP4 file. Writing the bytes
where they belong (atomically) is the caller's job.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import InvalidInput
from ..model import ConflictZone, Plan, Robot, Scenario, Trajectory
from .common import new_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["Animation", "animate_plan"]

_ANIM_SIZE_IN, _ANIM_DPI = 7.0, 90  # a 630 x 630 pixel frame
_ANIM_AXES = (0.085, 0.13, 0.895, 0.82)  # left, bottom, width, height (figure fractions); legend below
_ANIM_LABEL_PT = 7.0
_BAND_POINTS = 12
# zone colours: free, its robot inside its half, both robots inside (a conflict at this instant)
_ZONE_RGBA = ((1.0, 0.6, 0.2, 0.3), (1.0, 0.55, 0.0, 0.75), (0.85, 0.0, 0.0, 0.95))


@dataclass
class _Mover:
    """Everything one robot needs per frame, precomputed for all frames."""

    robot: Robot
    corners: np.ndarray[Any, Any]  # (frames, 4, 2) footprint
    centre: np.ndarray[Any, Any]  # (frames, 2)
    band: np.ndarray[Any, Any]  # (frames, _BAND_POINTS, 2) the +-2 sigma stretch
    parked: np.ndarray[Any, Any]  # (frames,) bool: standing at its start or its goal (or no trajectory), faded
    model_p: np.ndarray[Any, Any]  # (frames,) position as the planner models it
    exists: np.ndarray[Any, Any]  # (frames,) bool: there at all (docs/model.md section 2); hidden otherwise


def _frame_times(t0: float, t1: float, fps: float, duration: float | None, max_frames: int) -> np.ndarray[Any, Any]:
    if duration is None:
        wanted = math.ceil(round((t1 - t0) * fps, 9)) + 1
        if wanted <= max_frames:
            return t0 + np.arange(wanted) / fps  # real time: one frame every 1/fps s of the plan
        count = max_frames
    else:
        count = min(max_frames, math.ceil(round(duration * fps, 9)) + 1)
    return np.linspace(t0, t1, count) if count > 1 else np.array([t1])


def _mover(robot: Robot, traj: Trajectory | None, times: np.ndarray[Any, Any]) -> _Mover:
    """The robot where the model puts it at every frame time (docs/model.md):
    before its start it stands at p = 0 if it is ``present`` and is not there
    if ``absent``; after its arrival it stands at its goal if it ``stay``s and
    is gone if it ``leave``s. Standing robots are drawn faded. Its +-2 sigma
    band follows its noise clock (elapsed time, frozen at the arrival, or
    distance travelled). Without a trajectory it stands at its start."""
    from ..geometry import points_at

    length = robot.path_length
    if traj is None:
        model_p = np.zeros_like(times)
        parked = np.ones(times.shape, dtype=bool)
        exists = np.ones(times.shape, dtype=bool)
        tau = np.zeros_like(times)
    else:
        model_p = traj.position(times)
        before, after = times < traj.t_start, times > traj.arrival_time
        parked = before | after
        exists = ~((before & (robot.at_start != "present")) | (after & (robot.at_goal == "leave")))
        if robot.noise == "time":
            tau = np.clip(times, traj.t_start, traj.arrival_time) - traj.t_start
        else:
            tau = np.maximum(model_p, 0.0)
    centre = points_at(robot.path, model_p)
    eps = 1e-3 * max(length, 1.0)
    ahead = points_at(robot.path, model_p + eps) - points_at(robot.path, model_p - eps)
    d = ahead / np.maximum(np.hypot(ahead[:, 0], ahead[:, 1]), 1e-12)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
    hl, hw = robot.length / 2, robot.width / 2
    corners = np.stack([centre + sl * hl * d + sw * hw * nrm
                        for sl, sw in ((1, 1), (-1, 1), (-1, -1), (1, -1))], axis=1)
    spread = 2.0 * robot.sigma * np.sqrt(tau)
    u = np.linspace(-1.0, 1.0, _BAND_POINTS)
    band = points_at(robot.path, model_p[:, None] + spread[:, None] * u[None, :])
    return _Mover(robot, corners, centre, band, parked, model_p, exists)


def _label_positions(anchors: np.ndarray[Any, Any], widths: Sequence[float], height: float) -> np.ndarray[Any, Any]:
    """Label corners (frames, robots, 2) so that no two labels overlap.

    anchors: (frames, robots, 2) where each label would go (lower left, m);
    widths: each label's width (m); height: a label's height (m). In robot
    order, a label that would overlap one placed before is moved up by a line
    until it overlaps none (robots at the same point get stacked labels).
    """
    out = np.array(anchors, dtype=float, copy=True)
    w = np.asarray(widths, dtype=float)
    for i in range(1, out.shape[1]):
        for _ in range(i):  # i labels before it: at most i moves
            dx = out[:, i:i + 1, 0] - out[:, :i, 0]  # (frames, i): its left edge from theirs
            dy = np.abs(out[:, i:i + 1, 1] - out[:, :i, 1])
            clash = np.any((dx > -w[i]) & (dx < w[None, :i]) & (dy < height), axis=1)
            if not np.any(clash):
                break
            out[clash, i, 1] += height
    return out


def _stretch_outline(path: Sequence[tuple[float, float]], lo: float, hi: float, half: float) -> np.ndarray[Any, Any]:
    """Polygon (k, 2) around the path stretch [lo, hi] (arc length), ``half`` m to each side."""
    from ..geometry import points_at

    s = np.linspace(lo, hi, 16)
    centre = points_at(path, s)
    eps = 1e-3 * max(hi - lo, 1e-3)
    ahead = points_at(path, s + eps) - points_at(path, s - eps)
    d = ahead / np.maximum(np.hypot(ahead[:, 0], ahead[:, 1]), 1e-12)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
    out: np.ndarray[Any, Any] = np.concatenate([centre + half * nrm, (centre - half * nrm)[::-1]])
    return out


def _robot_palette(n: int) -> list[Any]:
    """``n`` colours for robots: no grey (obstacles, faded robots), orange or
    red (zone states); tab10's seven, then their light tab20 variants, then
    round again."""
    from matplotlib import colormaps

    tab10, tab20 = colormaps["tab10"], colormaps["tab20"]
    colours = [tab10(k) for k in (0, 2, 4, 5, 6, 8, 9)] + [tab20(k) for k in (1, 5, 9, 11, 13, 17, 19)]
    return [colours[k % len(colours)] for k in range(n)]


@dataclass
class Animation:
    """A plan's top-down animation: the scene, built once, and its frames.

    figure: the scene; it shows the last frame drawn (frame 0 at first).
    times: the plan instant of each frame, s.
    fps: frames per second of playback.
    """

    figure: Figure
    times: np.ndarray[Any, Any]
    fps: float
    _update: Callable[[int], list[Any]] = field(repr=False)

    @property
    def frames(self) -> int:
        return len(self.times)

    def frame(self, k: int) -> list[Any]:
        """Move the scene to frame ``k``; returns the artists that change, in drawing order."""
        return self._update(k)

    def gif(self) -> bytes:
        """Every frame as a looping GIF (one palette per frame)."""
        from PIL import Image

        artists = self.frame(0)
        canvas = self.figure.canvas
        ax = self.figure.axes[0]
        # the static scene is drawn once; only the moving artists are drawn per frame over it
        for artist in artists:
            artist.set_animated(True)
        try:
            canvas.draw()
            background = canvas.copy_from_bbox(self.figure.bbox)  # type: ignore[attr-defined]
            images = []
            for k in range(self.frames):
                canvas.restore_region(background)  # type: ignore[attr-defined]
                for artist in self.frame(k):
                    ax.draw_artist(artist)
                rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])  # type: ignore[attr-defined]
                # a palette per frame: a zone turning red later still gets its own colour
                images.append(rgb.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
        finally:
            for artist in artists:
                artist.set_animated(False)
        from io import BytesIO

        buf = BytesIO()
        images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                       duration=1000.0 / self.fps, loop=0, disposal=1)
        return buf.getvalue()

    def mp4(self, path: str | os.PathLike[str]) -> None:
        """Write every frame to ``path`` as H.264 through ffmpeg (which must be on PATH).

        ffmpeg writes the file as it goes: render to a scratch file and move
        it into place for an atomic result.
        """
        import shutil

        if shutil.which("ffmpeg") is None:
            raise InvalidInput(f"{os.fspath(path)}: mp4 needs ffmpeg on PATH; write a .gif instead")
        from matplotlib.animation import FFMpegWriter

        # ffmpeg takes fractional rates; the stub says int
        writer = FFMpegWriter(fps=self.fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])  # type: ignore[arg-type]
        with writer.saving(self.figure, os.fspath(path), dpi=self.figure.dpi):
            for k in range(self.frames):
                self.frame(k)
                writer.grab_frame()


def animate_plan(
    scenario: Scenario,
    plan: Plan,
    zones: Mapping[tuple[str, str], Sequence[ConflictZone]],
    *,
    fps: float = 10,
    duration: float | None = None,
    max_frames: int = 300,
    at: float | None = None,
    fig: Figure | None = None,
) -> Animation:
    """The animation of ``plan`` seen from above, drawn into ``fig`` (default:
    a new 7 x 7 in figure).

    Shows each robot's path, its footprint (length x width, along the path
    tangent) at its planned position, a translucent band over the path
    stretch p +- 2 sigma sqrt(t - t_start) (where noise puts it 95% of the
    time), the conflict ``zones`` of every pair (e.g. from
    :func:`pvtplan.regions.plan_zones`; each as the stretch of each robot's
    path its zone interval covers: light while free, amber while its robot is
    inside it, red while both robots are inside their intervals at that
    instant, planned positions), the known obstacles (the stretch of their
    robot's path, hatched black while active, dotted otherwise), robot ids, a
    clock and a legend. Robots are where the model puts them
    (docs/model.md section 2): standing at their start before it (if
    present) and at their goal after arriving (if they stay), drawn faded
    then; not drawn at all while they do not exist (absent before the
    start, gone after arriving when they leave).

    fps: frames per second of playback (and of plan time, see below).
    duration: playback length in seconds; left out, the plan plays in real
        time. Either way the count is capped at ``max_frames``
        (ceil(seconds * fps) + 1 frames), the plan then playing faster.
    at: a single frame at this plan instant, s (a still: save ``figure``);
        fps, duration and max_frames are then unused.
    """
    if not (math.isfinite(fps) and fps > 0):
        raise InvalidInput(f"fps must be > 0, got {fps}")
    if max_frames < 1:
        raise InvalidInput(f"max_frames must be >= 1, got {max_frames}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InvalidInput(f"duration must be > 0 s, got {duration}")
    makespan = plan.makespan
    if makespan is None:
        raise InvalidInput(f"plan {plan.scenario!r} is {plan.status} and has no trajectories to animate")

    if at is not None and not (math.isfinite(at) and abs(at) <= 1e6):
        raise InvalidInput(f"at must be a finite instant within 1e6 s, got {at}")
    t0 = min(r.t_start for r in scenario.robots)
    if at is not None:
        times = np.array([float(at)])
    else:
        times = _frame_times(t0, max(makespan, t0), fps, duration, max_frames)
    movers = [_mover(r, plan.trajectories.get(r.id), times) for r in scenario.robots]
    figure = fig if fig is not None else new_figure(_ANIM_SIZE_IN, _ANIM_SIZE_IN, dpi=_ANIM_DPI, constrained=False)
    update = _Scene(figure, scenario, plan, zones, movers, times, fps).update
    update(0)
    return Animation(figure, times, fps, update)


class _Scene:
    """The figure's artists and, for every frame, what they show."""

    def __init__(
        self,
        fig: Figure,
        scenario: Scenario,
        plan: Plan,
        zones: Mapping[tuple[str, str], Sequence[ConflictZone]],
        movers: Sequence[_Mover],
        times: np.ndarray[Any, Any],
        fps: float,
    ) -> None:
        from matplotlib.collections import LineCollection
        from matplotlib.patches import Polygon

        self.movers, self.times = movers, times
        ax = self.ax = fig.add_axes(_ANIM_AXES)
        per_metre = self._frame(fig, ax, plan)
        colours = _robot_palette(len(movers))
        if scenario.roadmap is not None:  # its lanes, light grey under the paths, a robot wide
            lane_lw = max(1.0, min(m.robot.width for m in movers) * per_metre)
            ax.add_collection(LineCollection(scenario.roadmap.lane_segments(), colors=[(0.88, 0.88, 0.88)],
                                             linewidths=lane_lw, zorder=0.5, capstyle="butt"))
        for m, colour in zip(movers, colours):
            xy = np.asarray(m.robot.path)
            ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.8, alpha=0.6, zorder=1)
            ax.plot([xy[-1, 0]], [xy[-1, 1]], marker="o", ms=3, color=colour, alpha=0.6, zorder=1)

        self.index = {m.robot.id: k for k, m in enumerate(movers)}
        stretches, self.state = self._zone_states(zones)
        width = min(m.robot.width for m in movers)
        self.zone_lw = (max(2.0, 1.4 * width * per_metre),) * 2 + (max(3.0, 2.2 * width * per_metre),)
        band_lw = max(4.0, 2.0 * width * per_metre)
        self.zone_lines = LineCollection(stretches, colors=[_ZONE_RGBA[0]] * len(stretches),
                                         linewidths=self.zone_lw[0], zorder=2, capstyle="butt")
        ax.add_collection(self.zone_lines)
        self.obstacles = self._obstacles(scenario)

        self.bands, self.bodies, self.labels = [], [], []
        for m, colour in zip(movers, colours):
            (band,) = ax.plot([], [], color=colour, lw=band_lw, alpha=0.3, solid_capstyle="butt", zorder=3)
            body = Polygon(m.corners[0], closed=True, facecolor=colour, edgecolor="black", lw=0.6, zorder=4)
            ax.add_patch(body)
            label = ax.text(0.0, 0.0, m.robot.id, fontsize=_ANIM_LABEL_PT, zorder=5, ha="left", va="bottom",
                            clip_on=True)
            self.bands.append(band)
            self.bodies.append(body)
            self.labels.append(label)
        self.clock = ax.text(0.02, 0.975, "", transform=ax.transAxes, fontsize=10, va="top", zorder=6,
                             bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.85})
        step = float(np.min(np.diff(times))) if len(times) > 1 else 1.0 / fps
        # enough decimals that consecutive frames never show the same clock
        self.digits = max(1, min(4, math.ceil(-math.log10(max(step, 1e-4)) - 1e-9)))

        # labels up and to the right of each robot; stacked where robots (nearly) meet
        reach = np.array([0.6, 0.6]) + max(max(m.robot.length, m.robot.width) for m in movers) / 2
        line_m = 1.25 * _ANIM_LABEL_PT / per_metre
        widths = [(0.62 * len(m.robot.id) + 0.3) * _ANIM_LABEL_PT / per_metre for m in movers]
        anchors = np.stack([m.centre for m in movers], axis=1) + reach
        self.label_at = _label_positions(anchors, widths, line_m)
        self._legend(fig)
        self.artists: list[Any] = [self.zone_lines, *self.bands, *(a for a, _, _ in self.obstacles),
                                   *self.bodies, *self.labels, self.clock]

    def _frame(self, fig: Figure, ax: Axes, plan: Plan) -> float:
        """Square limits around every path plus a margin (whatever leaves them,
        robots going on past their goals, is cut at the axes); returns points per metre."""
        movers = self.movers
        pts = np.concatenate([np.asarray(m.robot.path) for m in movers])
        margin = 1.5 + max(max(m.robot.length, m.robot.width) for m in movers)
        (x0, y0), (x1, y1) = pts.min(axis=0) - margin, pts.max(axis=0) + margin
        half = max(x1 - x0, y1 - y0) / 2
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel("y (m)", fontsize=8)
        ax.set_title(f"{plan.scenario} — {plan.method} — makespan {plan.makespan or 0.0:.2f} s", fontsize=9)
        # the axes are square (equal aspect, square limits): its side in inches sets points per metre
        width_in, height_in = fig.get_size_inches()
        side_in = min(_ANIM_AXES[2] * width_in, _ANIM_AXES[3] * height_in)
        return float(72.0 * side_in / (2 * half))

    def _zone_states(
        self, zones: Mapping[tuple[str, str], Sequence[ConflictZone]]
    ) -> tuple[list[np.ndarray[Any, Any]], np.ndarray[Any, Any]]:
        """Each zone's stretch on each of its two paths, and per stretch and
        frame its state: 0 free, 1 its robot inside, 2 both robots inside (a
        conflict at this instant; in a following zone, both inside and closer
        than its headway band allows)."""
        from ..geometry import points_at

        stretches: list[np.ndarray[Any, Any]] = []
        states: list[np.ndarray[Any, Any]] = []
        for (a, b), pair in zones.items():
            ma, mb = self.movers[self.index[a]], self.movers[self.index[b]]
            for z in pair:
                (alo, ahi), (blo, bhi) = z.zone_a, z.zone_b
                in_a = ma.exists & (ma.model_p >= alo) & (ma.model_p <= ahi)
                in_b = mb.exists & (mb.model_p >= blo) & (mb.model_p <= bhi)
                on = in_a & in_b
                if z.band is not None:  # a following zone: touching only within the headway band
                    on &= np.abs(mb.model_p - ma.model_p - z.band.offset) < z.band.half
                for mover, (lo, hi), inside in ((ma, z.zone_a, in_a), (mb, z.zone_b, in_b)):
                    stretches.append(points_at(mover.robot.path, np.linspace(lo, hi, 8)))
                    states.append(np.where(on, 2, np.where(inside, 1, 0)))
        return stretches, np.array(states, dtype=int).reshape(len(states), len(self.times))

    def _obstacles(self, scenario: Scenario) -> list[tuple[Any, float, float]]:
        """Known obstacles: a dotted outline of their stretch all along, and a
        hatched patch shown while active (with its time window)."""
        from matplotlib.patches import Polygon

        out: list[tuple[Any, float, float]] = []
        for ob in scenario.obstacles:
            r = self.movers[self.index[ob.robot]].robot
            outline = _stretch_outline(r.path, ob.p[0], ob.p[1], 0.5 * max(r.width, 1.0) + 0.3)
            self.ax.add_patch(Polygon(outline, closed=True, fill=False, edgecolor="0.35", ls=":", lw=0.8,
                                      zorder=2.5))
            active = Polygon(outline, closed=True, facecolor=(0.55, 0.55, 0.55, 0.5), edgecolor="black",
                             hatch="////", lw=1.2, zorder=3.5, visible=False)
            self.ax.add_patch(active)
            out.append((active, ob.t[0], ob.t[1]))
        return out

    def _legend(self, fig: Figure) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles: list[Any] = [
            Line2D([], [], color=_ZONE_RGBA[0], lw=5, solid_capstyle="butt", label="conflict zone, free"),
            Line2D([], [], color=_ZONE_RGBA[1], lw=5, solid_capstyle="butt", label="zone: its robot inside"),
            Line2D([], [], color=_ZONE_RGBA[2], lw=5, solid_capstyle="butt", label="zone: both robots inside (too close)"),
            Line2D([], [], color="0.3", alpha=0.3, lw=5, solid_capstyle="butt", label="±2σ band (95% of noise)"),
            Patch(facecolor="0.5", edgecolor="black", alpha=0.3, lw=0.6, label="standing at its start or goal"),
        ]
        if self.obstacles:
            handles.append(Patch(facecolor=(0.55, 0.55, 0.55, 0.5), edgecolor="black", hatch="////",
                                 label="known obstacle, active"))
        fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False,
                   bbox_to_anchor=(0.5, 0.0), handlelength=2.2, columnspacing=1.2)

    def update(self, k: int) -> list[Any]:
        """Move every artist to frame ``k``; returns those that change, in drawing order."""
        self.zone_lines.set_colors([_ZONE_RGBA[z] for z in self.state[:, k]])
        self.zone_lines.set_linewidth([self.zone_lw[z] for z in self.state[:, k]])
        t = self.times[k]
        for active, lo, hi in self.obstacles:
            active.set_visible(bool(lo <= t <= hi))
        for i, (m, band, body, label) in enumerate(zip(self.movers, self.bands, self.bodies, self.labels)):
            parked, there = bool(m.parked[k]), bool(m.exists[k])
            body.set_xy(m.corners[k])
            body.set_visible(there)
            label.set_visible(there)
            body.set_alpha(0.3 if parked else 0.95)
            if not there or m.robot.sigma == 0:
                band.set_data([], [])
            else:
                band.set_data(m.band[k, :, 0], m.band[k, :, 1])
            label.set_position(tuple(self.label_at[k, i]))
            label.set_alpha(0.4 if parked else 1.0)
        self.clock.set_text(f"t = {t:.{self.digits}f} s")
        return self.artists
