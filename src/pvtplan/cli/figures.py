"""``pvtplan plot`` and ``pvtplan animate``: compute what to draw, draw it,
write the file atomically in the format its suffix names."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import InvalidInput
from . import base
from .base import (DURATION, EXIT_FAILED, FPS, INSTANT, MAX_FRAMES, Output, PlanArg, ScenarioArg, app, console, fail,
                   handle_errors, load_checked, no_trajectories, path_option)

if TYPE_CHECKING:
    from ..plot import Animation

ANIMATION_SUFFIXES = (".gif", ".mp4")


def beside(plan_file: Path, suffix: str) -> Path:
    """The plan file's name with ``suffix`` instead of ``.json``."""
    return plan_file.with_name(plan_file.name.removesuffix(".json") + suffix)


@app.command("plot")
@handle_errors
def plot_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    output: Annotated[
        Path | None, path_option("-o", "--output", help="Figure to write, .png, .pdf or .svg (default: the plan file's name with .png).", show_default=False), Output()
    ] = None,
    robot: Annotated[str | None, typer.Option(help="Plot only this robot.")] = None,
    induced: Annotated[
        bool,
        typer.Option("--induced/--no-induced",
                     help="Draw the regions the other robots' plans induce: exact (shaded) and covered (boxes)."),
    ] = True,
    speed: Annotated[
        Path | None, path_option("--speed", help="Also write a speed-over-time figure to this file (.png, .pdf or .svg).", show_default=False), Output()
    ] = None,
) -> None:
    """Draw each robot's path-time plane: obstacles and their covers, the regions
    other robots induce (exact and covered), the trajectory.

    A plan without trajectories (infeasible or limit) is still drawn, obstacles
    and covers only, with a note; the exit code is then 1.
    """
    from rich.markup import escape

    from ..io import figure_format, save_figure
    from ..plot import plot_plan, plot_profile
    from ..regions import plan_regions

    sc, pl = load_checked(scenario, plan)
    if robot is not None and robot not in sc.ids:
        raise InvalidInput(f"--robot {robot!r} is not in the scenario (robots: {', '.join(sc.ids)})")
    target = base.output("-o", output if output is not None else beside(plan, ".png"))
    figure_format(target)  # a bad suffix is bad input before anything is computed
    if speed is not None:
        figure_format(speed)
    regions = plan_regions(sc, pl, induced=induced, exact=induced)
    save_figure(plot_plan(sc, pl, regions, robot=robot).figure, target)
    base.wrote(target)
    out = console()
    out.print(f"wrote {escape(str(target))}")
    if speed is not None:
        save_figure(plot_profile(sc, pl, robot=robot), speed)
        base.wrote(speed)
        out.print(f"wrote {escape(str(speed))}")
    if not pl.trajectories:
        out.print(f"[yellow]note[/]: the plan has no trajectories, drew obstacles and covers only: "
                  f"{escape(no_trajectories(pl))}", soft_wrap=True)
        raise typer.Exit(EXIT_FAILED)


def check_animation_file(target: Path) -> None:
    """A .gif, or a .mp4 with ffmpeg on PATH; anything else is bad input (before rendering)."""
    import shutil

    suffix = target.suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise InvalidInput(f"animation file must end in .gif or .mp4, got {str(target)!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise InvalidInput(f"{target}: mp4 needs ffmpeg on PATH; write a .gif instead")


def save_animation(animation: Animation, target: Path) -> None:
    """Write ``animation`` to ``target`` atomically: GIF bytes, or an MP4 that
    ffmpeg renders in a temporary directory and that then replaces the target."""
    import tempfile

    from ..io import atomic_write_bytes

    check_animation_file(target)
    if target.suffix.lower() == ".gif":
        atomic_write_bytes(target, animation.gif())
        return
    # not beside the target: that may be /dev or a directory ffmpeg should not litter
    with tempfile.TemporaryDirectory(prefix="pvtplan-") as tmp:
        scratch = Path(tmp) / "animation.mp4"
        animation.mp4(scratch)
        atomic_write_bytes(target, scratch.read_bytes())


@app.command("animate")
@handle_errors
def animate_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    output: Annotated[
        Path | None, path_option("-o", "--output", help="Animation to write, .gif or .mp4 (mp4 needs ffmpeg; default: the plan file's name with .gif).", show_default=False), Output()
    ] = None,
    fps: Annotated[float, typer.Option(help=f"Frames per second, {FPS}."), FPS] = 10.0,
    max_frames: Annotated[int, typer.Option(help=f"Most frames, {MAX_FRAMES}; a longer plan plays faster."),
                          MAX_FRAMES] = 300,
    duration: Annotated[
        float | None, typer.Option(help=f"Playback length, {DURATION} (default: real time).", show_default=False),
        DURATION
    ] = None,
    at: Annotated[
        float | None,
        typer.Option(help=f"Write one still at this plan instant, {INSTANT}, to a .png, .pdf or .svg instead of an "
                          "animation.", show_default=False),
        INSTANT
    ] = None,
) -> None:
    """Animate PLAN seen from above (GIF, or MP4 with ffmpeg), or draw one
    instant of it (--at).

    Robots move along their paths with their +-2 sigma noise bands; a
    conflict zone turns red while both of its robots are inside it.
    Exits 1 when the plan is infeasible or hit a limit (nothing to animate).
    """
    import time

    from rich.markup import escape

    from ..plot import animate_plan
    from ..regions import plan_zones
    from .render import g, plural

    sc, pl = load_checked(scenario, plan)
    if not pl.trajectories:
        raise fail(f"nothing to animate: {no_trajectories(pl)}", EXIT_FAILED)
    if at is not None:
        from ..io import figure_format, save_figure

        target = base.output("-o", output if output is not None else beside(plan, ".png"))
        figure_format(target)
        still = animate_plan(sc, pl, plan_zones(sc, pl), at=at)
        save_figure(still.figure, target)
        base.wrote(target)
        console().print(f"wrote {escape(str(target))} (the plan at t = {g(at)} s)", soft_wrap=True)
        return
    target = base.output("-o", output if output is not None else beside(plan, ".gif"))
    check_animation_file(target)
    began = time.perf_counter()
    animation = animate_plan(sc, pl, plan_zones(sc, pl), fps=fps, duration=duration, max_frames=max_frames)
    save_animation(animation, target)
    base.wrote(target)
    rendered = time.perf_counter() - began
    frames = animation.frames
    console().print(f"wrote {escape(str(target))} ({plural(frames, 'frame')}, plays {frames / fps:.1f} s "
                    f"at {g(fps)} fps; rendered in {rendered:.1f} s)", soft_wrap=True)
