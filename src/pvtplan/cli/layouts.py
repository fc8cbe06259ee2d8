"""``pvtplan scenario warehouse`` and ``pvtplan scenario movingai``: layouts on roadmaps."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import InvalidInput
from .base import SEED, CoverChoice, Input, Output, Range, ZonesChoice, console, handle_errors, scenario_app
from .base import P_EPS as P_EPS_RANGE
from .base import SIGMA as SIGMA_RANGE

if TYPE_CHECKING:
    from ..model import Scenario

# the library's defaults (layouts.warehouse, layouts.movingai), shown in --help
AISLES, CROSS, SPACING, LANES, ROBOTS = 10, 6, 8.0, 2, 20
SIGMA, P_EPS, CELL = 0.1, 0.01, 2.5
MAX_AISLES = 100
MAX_ROBOTS = 10_000

_PARAMETER = re.compile(r"^(aisles|cross|spacing|lanes|robots|agents|cell)\b")


def _flagged(exc: InvalidInput) -> InvalidInput:
    """The library's message with its leading parameter name written as the flag."""
    return InvalidInput(_PARAMETER.sub(lambda m: f"--{m.group(1)}", str(exc)))


def _check_int(flag: str, value: int, lo: int, hi: int) -> None:
    if not lo <= value <= hi:
        raise InvalidInput(f"{flag} must be an integer in [{lo}, {hi}], got {value}")


def _check_noise(sigma: float, p_eps: float) -> None:
    if not (math.isfinite(sigma) and 0 <= sigma <= 100):
        raise InvalidInput(f"--sigma must be in [0, 100] sqrt(m), got {sigma:g}")
    if not (math.isfinite(p_eps) and 0 < p_eps < 1):
        raise InvalidInput(f"--p-eps must be in (0, 1), got {p_eps:g}")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and a.samefile(b)
    except OSError:
        return False


def _report(sc: Scenario, output: Path) -> None:
    from rich.markup import escape

    from .render import plural

    extra = ""
    if sc.roadmap is not None:
        extra = f", roadmap of {plural(len(sc.roadmap.nodes), 'node')} and {plural(len(sc.roadmap.edges), 'edge')}"
    console().print(f"wrote {escape(str(output))} ({plural(len(sc.robots), 'robot')}{extra})")


@scenario_app.command("warehouse")
@handle_errors
def scenario_warehouse_cmd(
    output: Annotated[Path, typer.Option("-o", "--output", help="Scenario file to write (.yaml or .json).", show_default=False), Output()],
    aisles: Annotated[int, typer.Option(help=f"Aisles (horizontal), in [2, {MAX_AISLES}]."), Range(2, MAX_AISLES)] = AISLES,
    cross: Annotated[int, typer.Option(help=f"Cross aisles (vertical), in [2, {MAX_AISLES}]."), Range(2, MAX_AISLES)] = CROSS,
    spacing: Annotated[float, typer.Option(help="Distance between neighbouring (cross) aisles, m."), Range(0, 1e4, lo_open=True, unit="m")] = SPACING,
    lanes: Annotated[int, typer.Option(help="Lanes per aisle: 1 (both ways) or 2 (one per direction)."), Range(1, 2)] = LANES,
    robots: Annotated[int, typer.Option(help=f"Robots, in [1, {MAX_ROBOTS}] and at most the layout's spots."), Range(1, MAX_ROBOTS)] = ROBOTS,
    seed: Annotated[int, typer.Option(help="Random seed of the start and goal spots, >= 0."), SEED] = 0,
    park: Annotated[bool, typer.Option("--park", help="Robots stand at their start and park at their goal "
                                                      "(default: they come from and leave to stations).")] = False,
    sigma: Annotated[float, typer.Option(help="Noise of every robot, sqrt(m) (distance clock), >= 0."), SIGMA_RANGE] = SIGMA,
    p_eps: Annotated[float, typer.Option("--p-eps", help="Per-instant conflict bound, in (0, 1)."), P_EPS_RANGE] = P_EPS,
    zones: Annotated[ZonesChoice, typer.Option(help="Conflict zone model.")] = ZonesChoice.geometric,
    cover: Annotated[CoverChoice, typer.Option(help="Cover of probabilistic regions.")] = CoverChoice.safe,
) -> None:
    """Write a warehouse scenario: aisles and cross aisles on a lattice.

    The default is the reference layout: 10 aisles by 6 cross aisles, 8 m
    apart, two lanes each (one per direction, right-hand traffic). Robots
    (2 m x 1 m, v in [0, 3] m/s, a in [-3, 2] m/s^2, turn speed 1 m/s) start
    and end at random spots at intersections and aisle midpoints (a spot on
    each lane of a two-lane midpoint), no two closer than a footprint length
    plus 0.5 m, each on its shortest route. They come from and leave to
    stations beside the aisles (absent before the start, gone after the
    goal) unless --park. The file holds the computed paths and the roadmap.
    """
    from ..io import save_scenario
    from ..layouts import warehouse
    from ..layouts.warehouse import min_spacing

    _check_int("--aisles", aisles, 2, MAX_AISLES)
    _check_int("--cross", cross, 2, MAX_AISLES)
    if lanes not in (1, 2):
        raise InvalidInput(f"--lanes must be 1 or 2, got {lanes}")
    if not (math.isfinite(spacing) and 0 < spacing <= 1e4):
        raise InvalidInput(f"--spacing must be in (0, 10000] m, got {spacing:g}")
    least = min_spacing(lanes)
    if spacing < least:
        raise InvalidInput(f"--spacing {spacing:g} is too small for --lanes {lanes}: robots on neighbouring aisles "
                           f"must keep 0.5 m apart, so it must be >= {least:g} m")
    _check_int("--robots", robots, 1, MAX_ROBOTS)
    if seed < 0:
        raise InvalidInput(f"--seed must be >= 0, got {seed}")
    _check_noise(sigma, p_eps)
    try:
        sc = warehouse(aisles, cross, spacing, lanes, robots, seed, park=park, sigma=sigma, p_eps=p_eps,
                       zones=zones.value, cover=cover.value)
    except InvalidInput as exc:
        raise _flagged(exc) from None
    save_scenario(sc, output)
    _report(sc, output)


@scenario_app.command("movingai")
@handle_errors
def scenario_movingai_cmd(
    map_file: Annotated[Path, typer.Argument(metavar="MAP", help="MovingAI .map file (type octile).", show_default=False), Input("map file")],
    scen_file: Annotated[Path, typer.Argument(metavar="SCEN", help="MovingAI .scen file (version 1).", show_default=False), Input("scen file")],
    agents: Annotated[int, typer.Option(help="Agents: the first N of the .scen file.", show_default=False), Range(1, MAX_ROBOTS)],
    output: Annotated[Path, typer.Option("-o", "--output", help="Scenario file to write (.yaml or .json).", show_default=False), Output()],
    cell: Annotated[float, typer.Option(help="Cell size, m (2.5: robots in neighbouring cells never touch)."), Range(0, 1e3, lo_open=True, unit="m")] = CELL,
    sigma: Annotated[float, typer.Option(help="Noise of every robot, sqrt(m) (distance clock), >= 0."), SIGMA_RANGE] = SIGMA,
    p_eps: Annotated[float, typer.Option("--p-eps", help="Per-instant conflict bound, in (0, 1)."), P_EPS_RANGE] = P_EPS,
    no_skip: Annotated[bool, typer.Option("--no-skip", help="Take the first N agents as they are, even pairs "
                                                            "that no plan can separate.")] = False,
) -> None:
    """Write a scenario from a MovingAI MAPF benchmark map and scenario file.

    Free cells become a roadmap (8-connected, no corner cutting, as the
    benchmark's optimal lengths assume); each agent takes a shortest route,
    among equally short ones the one passing the fewest other agents' start
    and goal cells (then the fewest turns), straight runs becoming single
    segments. MAPF semantics: agents stand at
    their start and stay at their goal. MAPF agents may step aside, ours keep
    to their paths: an agent that no plan could separate from one before it
    (both starting in one conflict zone, or one standing in the other's way
    for ever) is skipped for the next one of the file, with a warning, unless
    --no-skip. A malformed file, an agent on a blocked cell or without a
    route exits 2 naming the file and line.
    """
    from ..io import save_scenario
    from ..layouts import movingai

    _check_int("--agents", agents, 1, MAX_ROBOTS)
    if not (math.isfinite(cell) and 0 < cell <= 1e3):
        raise InvalidInput(f"--cell must be in (0, 1000] m, got {cell:g}")
    _check_noise(sigma, p_eps)
    for what, given in (("map file", map_file), ("scen file", scen_file)):
        if _same_file(output, given):
            raise InvalidInput(f"-o {output} would replace the {what}")
    try:
        sc = movingai(map_file, scen_file, agents, cell=cell, sigma=sigma, p_eps=p_eps, skip_blocking=not no_skip)
    except InvalidInput as exc:
        raise _flagged(exc) from None
    save_scenario(sc, output)
    _report(sc, output)
