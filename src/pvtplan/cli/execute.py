"""``pvtplan execute``, ``pvtplan replan`` and ``pvtplan export``: running a
plan on a real floor (docs/execution.md)."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from . import base
from .base import (EXIT_FAILED, SEED, TIME_LIMIT, Input, Output, PlanArg, Range, ScenarioArg, app, console, fail,
                   handle_errors, load_checked, no_trajectories, path_option)

if TYPE_CHECKING:
    from rich.table import Table

    from ..execute import ExecutionReport

RUNS = Range(1, 100_000)
TRACE_RUNS = Range(0, 1000)
MARGIN = Range(0, 100, unit="m")
STEP = Range(0.001, 0.2, unit="s")
REPLAN_EVERY = Range(0.1, 1e4, unit="s")
AT = Range(-1e9, 1e9, unit="s")
RATE = Range(0, 1000, lo_open=True, unit="Hz")


class Mode(str, Enum):
    both = "both"
    supervised = "supervised"
    timetable = "timetable"


def _report_table(reports: list[ExecutionReport]) -> Table:
    from rich import box
    from rich.table import Table

    from .render import fmt

    table = Table(box=box.SIMPLE_HEAD, title=f"{reports[0].runs} closed-loop runs",
                  caption="collided, deadlock: runs; plan, median, p95: makespan (s); wait (s), stops: per run")
    table.add_column("mode", no_wrap=True)
    for col in ("collided", "deadlock", "plan", "median", "p95", "wait", "stops"):
        table.add_column(col, justify="right", no_wrap=True)
    for rep in reports:
        s = rep.summary()
        coll = str(rep.n_collisions)
        dead = str(rep.n_deadlocks) + (f" +{rep.n_unfinished} unfinished" if rep.n_unfinished else "")
        table.add_row(rep.label, coll, dead, fmt(rep.plan_makespan, 2), fmt(s["makespan_median_s"], 2),
                      fmt(s["makespan_p95_s"], 2), fmt(s["waiting_total_mean_s"], 1), fmt(s["stops_mean"], 1))
    return table


@app.command("execute")
@handle_errors
def execute_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    samples: Annotated[int, typer.Option(help=f"Closed-loop runs, {RUNS}."), RUNS] = 1000,
    delay: Annotated[
        list[str] | None,
        typer.Option("--delay", help="An injected fault (repeatable): stop:<robot>:<at>:<for>, "
                     "slow:<robot>:<at>:<for>:<fraction> or random:<rate>:<duration>; * for a random robot or time, "
                     "e.g. stop:*:*:10 (docs/execution.md).",
                     show_default=False),
    ] = None,
    mode: Annotated[Mode, typer.Option(help="Run with the supervisor, the timetable alone, or both.")] = Mode.both,
    seed: Annotated[int, typer.Option(help=f"Random seed, {SEED} (results are reproducible)."), SEED] = 0,
    margin: Annotated[
        float | None,
        typer.Option(help=f"Supervisor margin before a zone, {MARGIN} (default: each robot's, from its noise).",
                     show_default=False), MARGIN,
    ] = None,
    dt: Annotated[float, typer.Option(help=f"Simulation step, {STEP}."), STEP] = 0.05,
    replan_every: Annotated[
        float | None,
        typer.Option(help=f"Also run with the supervisor and replanning every this many s, {REPLAN_EVERY} "
                     "(slow: one replan per run each time).", show_default=False), REPLAN_EVERY,
    ] = None,
    trace: Annotated[
        Path | None, path_option("--trace", help="Write the executed motions as CSV (run, t, robot, s, x, y, "
                                 "heading, v).", show_default=False), Output(),
    ] = None,
    trace_runs: Annotated[int, typer.Option(help=f"Runs written by --trace, {TRACE_RUNS}."), TRACE_RUNS] = 10,
    figure: Annotated[
        Path | None, path_option("--figure", help="Figure of the makespans and the waiting (.png, .pdf, .svg).",
                                 show_default=False), Output(),
    ] = None,
    report: Annotated[
        Path | None, path_option("--report", help="Write the summary as JSON.", show_default=False), Output(),
    ] = None,
) -> None:
    """Execute PLAN closed-loop, many runs at once, under the scenario's noise and
    the injected faults: each robot tracks its timetable; with the supervisor
    it enters a zone only after every robot planned before it there has left.

    Reports footprint collisions, deadlocks, the makespan against the plan's,
    waiting and stops. Exits 1 when a run with the supervisor collided or
    deadlocked (or the plan has nothing to execute).
    """
    import json

    from rich.markup import escape

    from ..execute import execute_plan, parse_faults
    from ..io import atomic_write_text, figure_format, save_figure

    if figure is not None:
        figure_format(figure)
    sc, pl = load_checked(scenario, plan)
    if not pl.solved:
        raise fail(f"nothing to execute: {no_trajectories(pl)}", EXIT_FAILED)
    faults = parse_faults(tuple(delay or ()), sc.ids)
    out = console()
    common: dict[str, Any] = dict(runs=samples, faults=faults, margin=margin, dt=dt)
    wanted = ([("timetable", False)] if mode in (Mode.both, Mode.timetable) else []) + \
             ([("supervisor", True)] if mode in (Mode.both, Mode.supervised) else [])
    reports = []
    with console(stderr=True).status("executing") as status:
        for label, sup in wanted:
            status.update(f"executing: {label}, {samples} runs")
            reports.append(execute_plan(sc, pl, supervisor=sup, seed=seed, label=label,
                                        trace_runs=trace_runs if (trace is not None and sup == (mode != Mode.timetable))
                                        else 0, **common))
        if replan_every is not None:
            from ..execute import closed_loop_replanner

            status.update(f"executing: supervisor + replanning every {replan_every:g} s, {samples} runs")
            reports.append(execute_plan(sc, pl, supervisor=True, seed=seed, label=f"replan {replan_every:g} s",
                                        replanner=closed_loop_replanner(sc), replan_every=replan_every, **common))
    out.print(_report_table(reports))
    if faults:
        out.print("faults: " + ", ".join(escape(f.spec) for f in faults))
    traced = next((r for r in reports if r.trace is not None), None)
    if trace is not None and traced is not None and traced.trace is not None:
        _write_trace(traced, trace)
        out.print(f"wrote {escape(str(trace))} ({traced.trace.runs} runs, {escape(traced.label)})")
    if figure is not None:
        from ..plot.execution import plot_execution

        save_figure(plot_execution(reports), figure)
        base.wrote(figure)
        out.print(f"wrote {escape(str(figure))}")
    if report is not None:
        atomic_write_text(report, json.dumps({"scenario": sc.name, "reports": [r.to_dict() for r in reports]},
                                             indent=1, allow_nan=False) + "\n")
        base.wrote(report)
        out.print(f"wrote {escape(str(report))}")
    bad = [r for r in reports if r.supervisor and not r.ok]
    if bad:
        out.print("[red]the supervisor did not keep every run safe and live[/]")
        raise typer.Exit(EXIT_FAILED)


def _write_trace(rep: ExecutionReport, path: Path) -> None:
    import csv
    import io

    from ..io import atomic_write_text

    if rep.trace is None:
        return
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["run", "t", "robot", "s", "x", "y", "heading", "v"])
    for r, t, rid, s, x, y, h, v in rep.trace.rows():
        w.writerow([r, f"{t:.4f}", rid, f"{s:.5f}", f"{x:.5f}", f"{y:.5f}", f"{h:.5f}", f"{v:.5f}"])
    atomic_write_text(path, buf.getvalue())
    base.wrote(path)


def _beside(plan_file: Path, suffix: str) -> Path:
    name = plan_file.name
    for ext in (".plan.json", ".json"):
        if name.endswith(ext):
            return plan_file.with_name(name[: -len(ext)] + suffix)
    return plan_file.with_name(name + suffix)


@app.command("replan")
@handle_errors
def replan_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    at: Annotated[float, typer.Option("--at", help=f"The time of the measured states, {AT}."), AT],
    states: Annotated[
        Path, path_option("--states", help="Measured states: YAML/JSON {robots: {ID: {s: m, v: m/s}}} or CSV "
                          "robot,s,v; robots left out take their planned state."), Input("states file"),
    ],
    output: Annotated[Path, path_option("-o", "--output", help="The new plan file."), Output()],
    scenario_out: Annotated[
        Path | None, path_option("--scenario-out", help="The derived scenario the new plan is for (default: beside "
                                 "the new plan, .scenario.yaml).", show_default=False), Output(),
    ] = None,
    time_limit: Annotated[
        float, typer.Option(help=f"Planning time limit, {TIME_LIMIT}."), TIME_LIMIT,
    ] = 10.0,
) -> None:
    """Replan from measured states at time --at, keeping the previous plan's
    orders where they are still feasible and re-deciding the rest.

    Writes the new plan and the derived scenario (each robot on the rest of its
    path from where it was measured); check them with
    [bold]pvtplan verify DERIVED NEW[/]. Bad states exit 2 naming the robot and
    the field; an unsolvable fleet exits 1.
    """
    from rich.markup import escape

    from ..execute import load_states, replan
    from ..io import save_plan, save_scenario

    sc, pl = load_checked(scenario, plan)
    if not pl.solved:
        raise fail(f"nothing to replan: {no_trajectories(pl)}", EXIT_FAILED)
    target_scenario = base.output("--scenario-out", scenario_out if scenario_out is not None
                                  else _beside(output, ".scenario.yaml"))
    result = replan(sc, pl, load_states(states), at, time_limit=time_limit, name=f"{sc.name}@{at:g}",
                    source=str(states))
    save_scenario(result.scenario, target_scenario)
    base.wrote(target_scenario)
    save_plan(result.plan, output)
    base.wrote(output)
    out = console()
    new = result.plan
    out.print(f"replanned at t = {at:g} s: {len(result.scenario.robots)} robots on the floor"
              + (f", {len(result.gone)} gone ({', '.join(result.gone)})" if result.gone else ""))
    out.print(f"orders kept: {len(result.kept)}, re-decided: {len(result.redecided)}"
              + (" (" + ", ".join(f"{o.follower} after {o.leader}: {o.why}" for o in result.redecided[:6])
                 + (", ..." if len(result.redecided) > 6 else "") + ")" if result.redecided else ""))
    if new.solved:
        out.print(f"status solved, makespan {new.makespan:.3f} s (was {pl.makespan:.3f} s), "
                  f"{result.seconds * 1000:.0f} ms")
    else:
        out.print(f"[red]status {new.status}[/]: {escape(new.reason)}")
    out.print(f"wrote {escape(str(output))} and {escape(str(target_scenario))}; check with: "
              f"pvtplan verify {escape(str(target_scenario))} {escape(str(output))}", soft_wrap=True)
    if not new.solved:
        raise typer.Exit(EXIT_FAILED)


@app.command("export")
@handle_errors
def export_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    rate: Annotated[float, typer.Option(help=f"Samples per second, {RATE}."), RATE],
    output: Annotated[Path, path_option("-o", "--output", help="Samples file: .csv or .jsonl."), Output()],
    deps: Annotated[
        Path | None, path_option("--deps", help="Also write the dependency graph (JSON): for each robot and "
                                 "zone, whom it waits for.", show_default=False), Output(),
    ] = None,
    margin: Annotated[
        float | None,
        typer.Option(help=f"Stop-line margin in --deps, {MARGIN} (default: each robot's, from its noise).",
                     show_default=False), MARGIN,
    ] = None,
) -> None:
    """Write PLAN as fixed-rate samples (t, robot, s, x, y, heading, v, a) in
    world coordinates for a fleet controller, and with --deps the orders it
    must keep (docs/execution.md)."""
    from rich.markup import escape

    from ..errors import InvalidInput
    from ..execute import dependency_graph, export_samples, write_deps, write_samples

    if output.suffix.lower() not in (".csv", ".jsonl"):
        raise InvalidInput(f"-o {output}: export files end in .csv or .jsonl")
    sc, pl = load_checked(scenario, plan)
    if not pl.solved:
        raise fail(f"nothing to export: {no_trajectories(pl)}", EXIT_FAILED)
    rows = write_samples(export_samples(sc, pl, rate), output)
    base.wrote(output)
    out = console()
    out.print(f"wrote {escape(str(output))}: {rows} samples at {rate:g} Hz")
    if deps is not None:
        graph = dependency_graph(sc, pl, margin=margin)
        write_deps(graph, deps, scenario=sc.name)
        base.wrote(deps)
        out.print(f"wrote {escape(str(deps))}: {len(graph.dependencies)} dependencies")
