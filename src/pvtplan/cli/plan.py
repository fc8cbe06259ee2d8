"""``pvtplan plan`` and ``pvtplan verify``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InvalidInput
from .base import (EXIT_FAILED, CoverChoice, Method, PlanArg, ScenarioArg, ZonesChoice, app, console,
                   handle_errors, load_checked, no_trajectories)


def parse_order(order: str | None) -> list[str] | None:
    """``--order a,b,c`` as a list of ids (None when left out)."""
    if order is None:
        return None
    ids = [part.strip() for part in order.split(",") if part.strip()]
    if not ids:
        raise InvalidInput("--order must list robot ids separated by commas")
    return ids


@app.command("plan")
@handle_errors
def plan_cmd(
    scenario: ScenarioArg,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Plan file to write (default: <scenario stem>.plan.json in the current directory).", show_default=False)
    ] = None,
    method: Annotated[Method, typer.Option("--method", "-m", help="Coordination method (see above).")] = Method.pcbs,
    order: Annotated[
        str | None, typer.Option(help="Priority order for --method prior: robot ids separated by commas, each once.")
    ] = None,
    time_limit: Annotated[
        float | None, typer.Option(help="Wall-time limit in seconds (default: the planner's, 60 s).", show_default=False)
    ] = None,
    node_limit: Annotated[
        int | None, typer.Option(help="Most P-CBS nodes to expand (default: the planner's, 20000).", show_default=False)
    ] = None,
    cover: Annotated[CoverChoice | None, typer.Option(help="Override safety.cover.", show_default=False)] = None,
    zones: Annotated[ZonesChoice | None, typer.Option(help="Override safety.zones.", show_default=False)] = None,
) -> None:
    """Plan every robot of SCENARIO and write a plan file.

    Methods: [bold]independent[/] plans each robot alone against its known
    obstacles (robot-robot conflicts are counted, not resolved);
    [bold]prior[/] is prioritized planning (paper Alg. 3): robots in descending
    start-goal distance (or --order), each avoiding the regions induced by
    those before it; [bold]pcbs[/] is probabilistic conflict-based search
    (paper Alg. 2), best-first on (makespan, sum of arrival times).
    Exits 1 when the result is infeasible or hit a limit.
    """
    from rich.markup import escape

    from .. import coordinate
    from ..io import load_scenario, save_plan
    from .render import plan_summary, plan_table

    sc = load_scenario(scenario)
    # limits left out keep the planner's defaults (a plan call always ends)
    limits: dict[str, Any] = {k: v for k, v in (("time_limit", time_limit), ("node_limit", node_limit))
                              if v is not None}
    result = coordinate.plan(sc, method.value, order=parse_order(order), cover=cover.value if cover else None,
                             zones=zones.value if zones else None, **limits)
    target = output if output is not None else Path.cwd() / f"{scenario.stem}.plan.json"
    save_plan(result, target)
    out = console()
    out.print(plan_table(sc, result))
    out.print(plan_summary(result))
    out.print(f"wrote {escape(str(target))}")
    if not result.solved:
        raise typer.Exit(EXIT_FAILED)


@app.command("verify")
@handle_errors
def verify_cmd(scenario: ScenarioArg, plan: PlanArg) -> None:
    """Check PLAN against SCENARIO (limits, boundary conditions, obstacles, risk).

    Prints every violation; exits 1 if there is any, or when the plan is
    infeasible or hit a limit (it has no trajectories to check). A plan of
    another scenario is bad input (exit 2).
    """
    from rich.markup import escape

    from ..verify import verify_plan
    from .render import plural

    sc, pl = load_checked(scenario, plan)
    out = console()
    if not pl.trajectories:
        out.print(f"[red]not verified[/]: {escape(str(plan))}: {escape(no_trajectories(pl))}; "
                  "no trajectories to check", soft_wrap=True)
        raise typer.Exit(EXIT_FAILED)
    report = verify_plan(sc, pl)
    for v in report.violations:
        out.print(f"[red]violation[/] {escape(v.message)}", soft_wrap=True)
    if report.ok:
        out.print(f"[green]ok[/]: {escape(str(plan))} satisfies {escape(str(scenario))}")
    else:
        out.print(plural(len(report.violations), "violation"))
        raise typer.Exit(EXIT_FAILED)
