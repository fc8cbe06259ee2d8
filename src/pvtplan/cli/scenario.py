"""``pvtplan scenario grid``: the paper's lane grid as a scenario file."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InvalidInput
from .base import CoverChoice, ZonesChoice, console, handle_errors, scenario_app

# scenarios.grid's defaults, shown in --help (tests check they still match).
GRID_SIDE = 70.0
GRID_SIGMA = 0.0
GRID_P_EPS = 0.01
GRID_ZONES = ZonesChoice.geometric
GRID_COVER = CoverChoice.safe


def check_grid_options(n: int, sigma: float, p_eps: float, spacing: float | None) -> None:
    """Reject bad `scenario grid` options naming the flag, before the library sees them."""
    from ..scenarios import lane_positions
    from .render import closed_range, g

    if n < 1:
        raise InvalidInput(f"--n must be >= 1, got {n}")
    if not (math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"--sigma must be >= 0, got {g(sigma)}")
    if not (math.isfinite(p_eps) and 0 < p_eps < 1):
        raise InvalidInput(f"--p-eps must be in (0, 1), got {g(p_eps)}")
    if spacing is None:
        return
    if not (math.isfinite(spacing) and spacing > 0):
        raise InvalidInput(f"--spacing must be > 0 m, got {g(spacing)}")
    lanes = lane_positions(n, GRID_SIDE, spacing)
    if min(lanes) <= 0 or max(lanes) >= GRID_SIDE:
        widest = GRID_SIDE / (n - 1)  # n >= 2 here: one lane always sits at the centre
        raise InvalidInput(
            f"--spacing {g(spacing)} puts the lanes at {closed_range(min(lanes), max(lanes))} m, outside the "
            f"{g(GRID_SIDE)} m square; with --n {n} it must be < {widest:.3f} m"
        )


@scenario_app.command("grid")
@handle_errors
def scenario_grid_cmd(
    n: Annotated[int, typer.Option("--n", help="Lanes per direction (n x n grid, 2n robots), >= 1.", show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="Scenario file to write (.yaml or .json).", show_default=False)],
    sigma: Annotated[float, typer.Option(help="Velocity noise of every robot, m/sqrt(s), >= 0.")] = GRID_SIGMA,
    p_eps: Annotated[float, typer.Option("--p-eps", help="Per-instant conflict bound, in (0, 1).")] = GRID_P_EPS,
    zones: Annotated[ZonesChoice, typer.Option(help="Conflict zone model (the paper's experiments: paper).")] = GRID_ZONES,
    cover: Annotated[CoverChoice, typer.Option(help="Cover of probabilistic regions.")] = GRID_COVER,
    spacing: Annotated[
        float | None,
        typer.Option(help="Distance between neighbouring lanes, m, lanes centred in the 70 m square.",
                     show_default="the paper's: lane k at 70 k / (n + 1) m"),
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

    check_grid_options(n, sigma, p_eps, spacing)
    sc = grid(n, sigma=sigma, p_eps=p_eps, zones=zones.value, cover=cover.value, spacing=spacing)
    save_scenario(sc, output)
    console().print(f"wrote {escape(str(output))} ({plural(len(sc.robots), 'robot')})")
