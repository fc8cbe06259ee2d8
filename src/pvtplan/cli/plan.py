"""``pvtplan plan`` and ``pvtplan verify``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import InvalidInput
from . import base
from .base import (EXIT_FAILED, NODE_LIMIT, TIME_LIMIT, CoverChoice, Method, Output, PlanArg, ScenarioArg, Watchdog,
                   ZonesChoice, app, console, current_run, handle_errors, load_checked, no_trajectories, path_option)


def parse_order(order: str | None) -> list[str] | None:
    """``--order a,b,c`` as a list of ids (None when left out)."""
    if order is None:
        return None
    ids = [part.strip() for part in order.split(",") if part.strip()]
    if not ids:
        raise InvalidInput("--order must list robot ids separated by commas")
    return ids


#: Seconds the command may run past ``--time-limit``: the planner stops at the
#: limit by itself; this is for its last step, the final check and the write.
GRACE_S = 2.0


@app.command("plan")
@handle_errors
def plan_cmd(
    scenario: ScenarioArg,
    output: Annotated[
        Path | None, path_option("-o", "--output", help="Plan file to write (default: <scenario stem>.plan.json in the current directory).", show_default=False), Output()
    ] = None,
    method: Annotated[Method, typer.Option("--method", "-m", help="Coordination method (see above).")] = Method.pcbs,
    order: Annotated[
        str | None, typer.Option(help="Priority order for --method prior: robot ids separated by commas, each once.")
    ] = None,
    time_limit: Annotated[
        float | None, typer.Option(help=f"Wall-time limit of the whole command (reading, planning, writing), {TIME_LIMIT} (default: the planner's, 60 s).", show_default=False), TIME_LIMIT
    ] = None,
    node_limit: Annotated[
        int | None, typer.Option(help=f"Most P-CBS nodes to expand, {NODE_LIMIT} (default: the planner's, 20000).", show_default=False), NODE_LIMIT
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
    from .render import g, plan_summary, plan_table

    run = current_run()
    limit = time_limit if time_limit is not None else coordinate.DEFAULT_TIME_LIMIT_S
    target = output if output is not None else Path.cwd() / f"{scenario.stem}.plan.json"
    base.output("-o", target)
    with Watchdog() as watchdog:
        # the limit counts from the command's start: reading a huge file uses it up too
        watchdog.arm(run.began + limit, f"the time limit of {g(limit)} s ran out while reading {scenario}")
        sc = load_scenario(scenario)
        watchdog.arm(run.began + limit + GRACE_S, f"the time limit of {g(limit)} s ran out while planning")
        limits: dict[str, Any] = {} if node_limit is None else {"node_limit": node_limit}
        result = coordinate.plan(sc, method.value, order=parse_order(order), cover=cover.value if cover else None,
                                 zones=zones.value if zones else None, time_limit=limit,
                                 deadline=run.began + limit, **limits)
        save_plan(result, target)
        base.wrote(target)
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
