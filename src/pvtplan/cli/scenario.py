"""``pvtplan scenario grid``: the paper's lane grid as a scenario file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from . import base
from .base import (LANES, P_EPS, SIGMA, SPACING, CoverChoice, Output, ZonesChoice, console, handle_errors,
                   path_option, scenario_app)

# scenarios.grid's defaults, shown in --help (tests check they still match).
GRID_SIDE = 70.0
GRID_SIGMA = 0.0
GRID_P_EPS = 0.01
GRID_ZONES = ZonesChoice.geometric
GRID_COVER = CoverChoice.safe


@scenario_app.command("grid")
@handle_errors
def scenario_grid_cmd(
    n: Annotated[int, typer.Option("--n", help=f"Lanes per direction (n x n grid, 2n robots), {LANES}.", show_default=False), LANES],
    output: Annotated[Path, path_option("-o", "--output", help="Scenario file to write (.yaml or .json).", show_default=False), Output()],
    sigma: Annotated[float, typer.Option(help=f"Velocity noise of every robot, {SIGMA}."), SIGMA] = GRID_SIGMA,
    p_eps: Annotated[float, typer.Option("--p-eps", help=f"Per-instant conflict bound, {P_EPS}."), P_EPS] = GRID_P_EPS,
    zones: Annotated[ZonesChoice, typer.Option(help="Conflict zone model (the paper's experiments: paper).")] = GRID_ZONES,
    cover: Annotated[CoverChoice, typer.Option(help="Cover of probabilistic regions.")] = GRID_COVER,
    spacing: Annotated[
        float | None,
        typer.Option(help=f"Distance between neighbouring lanes, {SPACING}; the square's side grows to "
                          "spacing * (n + 1) m.",
                     show_default="the paper's: lane k at 70 k / (n + 1) m"),
        SPACING,
    ] = None,
) -> None:
    """Write the paper's grid scenario (Section 5.1) to a file.

    The paper's set-up: n horizontal lanes (robots h1..hn, left to right) and
    n vertical ones (v1..vn, top to bottom) crossing in a 70 m square; the
    k-th robot of each family starts at k/n * 3 m/s; footprint 2 m x 1 m,
    v in [0, 3] m/s, a in [-3, 2] m/s^2.

    The paper's experiments used --zones paper (the default here is
    geometric, the scenario files' default); examples/fig1.yaml is
    --n 4 --sigma 0.1 --zones paper.
    """
    from rich.markup import escape

    from ..io import save_scenario
    from ..scenarios import grid
    from .render import plural

    sc = grid(n, sigma=sigma, p_eps=p_eps, zones=zones.value, cover=cover.value, spacing=spacing)
    save_scenario(sc, output)
    base.wrote(output)
    console().print(f"wrote {escape(str(output))} ({plural(len(sc.robots), 'robot')})")
