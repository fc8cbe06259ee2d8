"""``pvtplan simulate``: Monte Carlo execution of a plan."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from .base import (CHUNK, EXIT_FAILED, SAMPLES, SEED, PlanArg, ScenarioArg, app, console, fail, handle_errors,
                   load_checked, no_trajectories)


@app.command("simulate")
@handle_errors
def simulate_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    samples: Annotated[int, typer.Option(help=f"Monte Carlo executions, {SAMPLES}."), SAMPLES] = 10000,
    seed: Annotated[int, typer.Option(help=f"Random seed, {SEED} (results are reproducible)."), SEED] = 0,
    chunk: Annotated[
        int | None, typer.Option(help=f"Samples per batch, {CHUNK} (memory vs. speed).", show_default=False), CHUNK
    ] = None,
) -> None:
    """Execute PLAN many times under the scenario's noise and report conflict frequencies.

    Exits 1 when the simulation finds a pair above its bound, or when the plan
    is infeasible or hit a limit (nothing to simulate).
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from ..simulate import simulate
    from .render import num, simulation_table, whole_run_table

    sc, pl = load_checked(scenario, plan)
    if pl.settings.get("mode") == "whole-run" and not sc.safety.whole_run:
        from .plan import ModeChoice, with_mode  # a plan made for a whole-run budget is held to it

        budget = pl.settings.get("p_fleet")
        sc = with_mode(sc, ModeChoice.whole_run, budget if isinstance(budget, float) else None)
    if not pl.solved:
        raise fail(f"nothing to simulate: {no_trajectories(pl)}", EXIT_FAILED)
    # a chunk left out keeps the library's default
    batch: dict[str, Any] = {} if chunk is None else {"chunk": chunk}
    with Progress(
        TextColumn("simulating"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
        console=console(stderr=True), transient=True,
    ) as progress:
        task = progress.add_task("simulate", total=samples)

        def on_progress(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        report = simulate(sc, pl, samples=samples, seed=seed, progress=on_progress, **batch)
    out = console()
    if report.pairs:
        out.print(simulation_table(report))
        out.print(whole_run_table(report))
    else:
        out.print("no two robots share a conflict zone: nothing can collide")
    lo, hi = report.fleet_run_ci
    budget = f", p_fleet {num(report.p_fleet)}" if report.p_fleet is not None else ""
    out.print(f"P(any conflict in the fleet during the run) = {num(report.fleet_run_freq)} "
              f"(95% CI [{num(lo)}, {num(hi)}]; whole-run bound {num(report.fleet_run_bound)}{budget}; "
              f"at the grid's instants only {num(report.fleet_p_any)})")
    if report.violation:
        out.print("[red]simulated conflict frequency exceeds p_eps[/]")
        raise typer.Exit(EXIT_FAILED)
    if report.run_exceeds:
        out.print("[red]simulated whole-run frequency exceeds p_fleet[/]")
        raise typer.Exit(EXIT_FAILED)
    if report.p_fleet is not None:
        out.print(f"[green]ok[/]: the whole-run frequency is within p_fleet {num(report.p_fleet)}")
        return
    out.print(f"[green]ok[/]: every pair's per-instant frequency is within p_eps {num(report.p_eps)}")
    if report.fleet_run_ci[0] > report.p_eps:
        out.print(f"[yellow]note[/]: per-instant mode does not bound the run: some conflict happened during "
                  f"{num(100 * report.fleet_run_freq)}% of the runs; plan with --mode whole-run --p-fleet P "
                  "to bound that", soft_wrap=True)
