"""``pvtplan plan`` and ``pvtplan verify``."""

from __future__ import annotations

import dataclasses
import time
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Mapping

import typer

from ..errors import InvalidInput
from . import base
from .base import (EXIT_FAILED, NODE_LIMIT, TIME_LIMIT, CoverChoice, Output, PlanArg, Range, ScenarioArg, Watchdog,
                   ZonesChoice, app, console, current_run, handle_errors, load_checked, no_trajectories, path_option)

if TYPE_CHECKING:
    from rich.console import Console
    from rich.live import Live

    from ..coordinate.search import Progress
    from ..model import Plan, Scenario
    from ..verify import VerifyReport


class PlanMethod(str, Enum):
    """``--method``: the coordinators of :mod:`pvtplan.coordinate` (auto first: the default)."""

    auto = "auto"
    independent = "independent"
    prior = "prior"
    pcbs = "pcbs"
    pbs = "pbs"
    lns = "lns"


#: Seconds into a plan after which its progress is shown (shorter runs stay quiet).
PROGRESS_AFTER_S = 2.0

#: Seconds between two plain progress lines when stderr is not a terminal.
PLAIN_EVERY_S = 10.0


def progress_text(p: Progress, elapsed: float) -> str:
    """One line for a progress report: what runs, how far, the bound, the best plan, the conflicts left."""
    unit = "neighbourhoods" if p.method == "lns" else "nodes"
    parts = [f"{p.method} ({p.phase}) {elapsed:.0f} s", f"{p.nodes} {unit}"]
    if p.bound is not None:
        parts.append(f"bound {p.bound:.3f} s")
    if p.best is not None:
        parts.append(f"best makespan {p.best[0]:.3f} s (sum {p.best[1]:.1f} s)")
    if p.conflicts is not None:
        parts.append(f"{p.conflicts} conflict{'' if p.conflicts == 1 else 's'} left")
    return "planning: " + ", ".join(parts)


class ProgressLine:
    """The planner's progress reports on stderr, from PROGRESS_AFTER_S into the
    command on: one live line on a terminal (rich, cleared at the end), else a
    plain line every PLAIN_EVERY_S. Called in the planning thread."""

    def __init__(self, began: float, out: Console) -> None:
        self.began, self.out = began, out
        self.live: Live | None = None
        self.next_plain = began + PROGRESS_AFTER_S

    def __call__(self, p: Progress) -> None:
        now = time.perf_counter()
        if now - self.began < PROGRESS_AFTER_S:
            return
        from rich.text import Text

        text = Text(progress_text(p, now - self.began))
        if self.out.is_terminal:
            if self.live is None:
                from rich.live import Live

                self.live = Live(text, console=self.out, transient=True, auto_refresh=False)
                self.live.start()
            self.live.update(text, refresh=True)
        elif now >= self.next_plain:
            self.out.print(text, soft_wrap=True)
            self.next_plain = now + PLAIN_EVERY_S

    def close(self) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None


class BestSoFar:
    """The progress callback of ``pvtplan plan``: keeps the best valid plan a
    coordinator has reported (LNS does), so that a run stopped by Ctrl-C or
    SIGTERM still writes it, and passes every report on to the display."""

    def __init__(self, show: ProgressLine | None) -> None:
        self.show = show
        self.solution: Mapping[str, Any] | None = None

    def __call__(self, p: Progress) -> None:
        if p.solution is not None:
            self.solution = p.solution
        if self.show is not None:
            self.show(p)


def interrupted_plan(sc: Scenario, method: str, solution: Mapping[str, Any], elapsed: float,
                     settings: Mapping[str, Any], why: str) -> Plan:
    """The best valid plan found before an interrupt, as a plan file holds it:
    solved (every accepted LNS plan has no conflict left), not proven optimal."""
    from ..model import Plan

    trajectories = {rid: solution[rid] for rid in sc.ids if rid in solution}
    stats = {"optimal": False, "optimality": "not proven", "stopped": why, "interrupted": True}
    return Plan(scenario=sc.name, method=method, status="solved", trajectories=trajectories,
                compute_time_s=elapsed, stats=stats, settings=dict(settings))


class ModeChoice(str, Enum):
    per_instant = "per-instant"
    whole_run = "whole-run"


#: The whole-run budget's range (as p_eps's).
P_FLEET = Range(1e-12, 0.99)


def with_mode(sc: Scenario, mode: ModeChoice | None, p_fleet: float | None) -> Scenario:
    """The scenario with ``--mode`` and ``--p-fleet`` applied (None keeps the
    file's); --p-fleet needs whole-run mode, from the file or --mode."""
    if mode is None and p_fleet is None:
        return sc
    new_mode = mode.value if mode is not None else sc.safety.mode
    if p_fleet is not None and new_mode != "whole-run":
        raise InvalidInput("--p-fleet applies to --mode whole-run only (the scenario's safety.mode is per-instant); "
                           "add --mode whole-run")
    budget = (p_fleet if p_fleet is not None else sc.safety.p_fleet) if new_mode == "whole-run" else None
    return dataclasses.replace(sc, safety=dataclasses.replace(sc.safety, mode=new_mode, p_fleet=budget))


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
    method: Annotated[
        PlanMethod, typer.Option("--method", "-m", help="Coordination method (see above).")
    ] = PlanMethod.auto,
    order: Annotated[
        str | None, typer.Option(help="Priority order for --method prior: robot ids separated by commas, each once.")
    ] = None,
    time_limit: Annotated[
        float | None, typer.Option(help=f"Wall-time limit of the whole command (reading, planning, writing), {TIME_LIMIT} (default: the planner's, 60 s).", show_default=False), TIME_LIMIT
    ] = None,
    node_limit: Annotated[
        int | None, typer.Option(help=f"Most search nodes to expand (P-CBS, PBS; each of auto's searches), {NODE_LIMIT} (default: the planner's, 20000).", show_default=False), NODE_LIMIT
    ] = None,
    cover: Annotated[CoverChoice | None, typer.Option(help="Override safety.cover.", show_default=False)] = None,
    zones: Annotated[ZonesChoice | None, typer.Option(help="Override safety.zones.", show_default=False)] = None,
    mode: Annotated[ModeChoice | None, typer.Option(
        help="Override safety.mode: per-instant (every pair below p_eps at every instant) or whole-run (the chance "
             "that any pair conflicts during the run below p_fleet).", show_default=False)] = None,
    p_fleet: Annotated[float | None, typer.Option(
        "--p-fleet", help=f"Override safety.p_fleet, the whole-run budget {P_FLEET} (with --mode whole-run).",
        show_default=False), P_FLEET] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Do not show the search's progress on stderr.")] = False,
) -> None:
    """Plan every robot of SCENARIO and write a plan file.

    Methods: [bold]auto[/] (the default) finds a valid plan fast (PBS), then
    better ones until the time limit (P-CBS on small fleets, LNS), and
    returns the best; when the limit ends it, the plan is valid but not
    proven optimal (the summary says so). [bold]independent[/] plans each
    robot alone against its known obstacles (robot-robot conflicts are
    counted, not resolved); [bold]prior[/] is prioritized planning (paper
    Alg. 3): robots in descending start-goal distance (or --order), each
    avoiding the regions induced by those before it; [bold]pcbs[/] is
    probabilistic conflict-based search (paper Alg. 2), best-first on
    (makespan, sum of arrival times); [bold]pbs[/] is priority-based search
    (Ma et al. 2019), fast on large fleets; [bold]lns[/] is PBS's plan
    improved by large neighbourhood search until the limit. Runs longer than
    2 s show their progress on stderr (--quiet: not).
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
        sc = with_mode(load_scenario(scenario), mode, p_fleet)
        watchdog.arm(run.began + limit + GRACE_S, f"the time limit of {g(limit)} s ran out while planning")
        limits: dict[str, Any] = {} if node_limit is None else {"node_limit": node_limit}
        shown = None if quiet else ProgressLine(run.began, console(stderr=True))
        keeper = BestSoFar(shown)
        limits["progress"] = keeper
        try:
            result = coordinate.plan(sc, method.value, order=parse_order(order),
                                     cover=cover.value if cover else None, zones=zones.value if zones else None,
                                     time_limit=limit, deadline=run.began + limit, **limits)
        except KeyboardInterrupt as exc:
            # an anytime search stopped by the user: its best valid plan is not lost
            # (whole-run rounds are checked against p_fleet only at their end: not kept)
            if keeper.solution is not None and not sc.safety.whole_run:
                why = f"interrupted ({exc.args[0] if exc.args else 'SIGINT'})"
                settings = {"p_eps": sc.safety.p_eps, "cover": cover.value if cover else sc.safety.cover,
                            "zones": zones.value if zones else sc.safety.zones, "time_limit_s": limit,
                            "node_limit": node_limit}
                save_plan(interrupted_plan(sc, method.value, keeper.solution, time.perf_counter() - run.began,
                                           settings, why), target)
                base.wrote(target)
                run.kept = (f"wrote the best valid plan found so far to {target} (not proven optimal; "
                            f"pvtplan verify checks it)")
            raise
        finally:
            if shown is not None:
                shown.close()
        save_plan(result, target)
        base.wrote(target)
    out = console()
    out.print(plan_table(sc, result))
    out.print(plan_summary(result))
    optimality = result.stats.get("optimality")
    if result.solved and isinstance(optimality, str):
        out.print(f"optimality: {escape(optimality_text(optimality, result.stats.get('stopped')))}", soft_wrap=True)
    bound = result.stats.get("whole_run_fleet_bound")
    if sc.safety.whole_run and isinstance(bound, float):
        out.print(f"whole-run bound {g(bound)} of p_fleet {g(sc.safety.fleet_budget)} "
                  f"({sc.safety.split} split, {len(result.stats.get('whole_run_rounds', []))} round(s))")
    out.print(f"wrote {escape(str(target))}")
    if not result.solved:
        raise typer.Exit(EXIT_FAILED)


#: What the search's optimality verdicts and reasons for stopping mean, in words.
OPTIMALITY_WORDS = {
    "lower bound": "proven optimal (the cost of every robot planned alone: no plan is shorter)",
    "pcbs": "proven optimal by P-CBS (its search finished; makespan-optimal within its branching)",
}
STOPPED_WORDS = {
    "stall": "the improvement stopped finding better plans",
    "time limit": "the time limit ended the improvement",
    "no neighbourhood": "no robots left to re-plan",
}


def optimality_text(optimality: str, stopped: object) -> str:
    """The plan summary's optimality line: the verdict in words and, when not
    proven, why the search stopped."""
    if optimality in OPTIMALITY_WORDS:
        return OPTIMALITY_WORDS[optimality]
    if optimality == "not proven" and isinstance(stopped, str) and stopped:
        return f"not proven ({STOPPED_WORDS.get(stopped, stopped)})"
    return optimality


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
    if pl.settings.get("mode") == "whole-run" and not sc.safety.whole_run:
        # the plan was made for a whole-run budget (plan --mode whole-run): hold it to it
        budget = pl.settings.get("p_fleet")
        sc = with_mode(sc, ModeChoice.whole_run, budget if isinstance(budget, float) else None)
    report = verify_plan(sc, pl)
    for v in report.violations:
        out.print(f"[red]violation[/] {escape(v.message)}", soft_wrap=True)
    _print_whole_run(report, sc)
    if report.ok:
        out.print(f"[green]ok[/]: {escape(str(plan))} satisfies {escape(str(scenario))}")
    else:
        out.print(plural(len(report.violations), "violation"))
        raise typer.Exit(EXIT_FAILED)


#: Pairs listed by verify's whole-run table, at most (the largest bounds).
_LISTED = 10


def _print_whole_run(report: VerifyReport, sc: Scenario) -> None:
    """The pairs with the largest whole-run bounds next to their per-instant
    peaks, and the fleet's whole-run bound (docs/model.md 7)."""
    from rich.markup import escape
    from rich.table import Table

    from .render import g, num

    if report.fleet_whole_run is None:
        return
    peaks: dict[tuple[str, str], float] = {}
    for c in report.pairs:
        key = (c.robots[0], c.robots[1])
        peaks[key] = max(peaks.get(key, 0.0), c.peak)
    rows = sorted(report.whole_run, key=lambda w: -w.bound)
    out = console()
    if rows:
        more = f" (the {_LISTED} largest of {len(rows)})" if len(rows) > _LISTED else ""
        table = Table(title=f"whole-run bounds per pair{more}", title_justify="left")
        for col in ("a", "b", "per-instant peak", "whole-run bound"):
            table.add_column(col, justify="left" if col in ("a", "b") else "right")
        for w in rows[:_LISTED]:
            table.add_row(escape(w.robots[0]), escape(w.robots[1]), num(peaks.get(w.robots, 0.0)), num(w.bound))
        out.print(table)
    budget = f" (p_fleet {g(sc.safety.fleet_budget)})" if sc.safety.whole_run else ""
    out.print(f"fleet whole-run bound: P(any conflict in the run) <= {num(report.fleet_whole_run)}{budget}")
    if not sc.safety.whole_run and report.fleet_whole_run > sc.safety.p_eps:
        out.print(f"[yellow]note[/]: p_eps {g(sc.safety.p_eps)} bounds each pair at each instant, not the run: "
                  f"the certified bound on a conflict at some time during it is {num(report.fleet_whole_run)}; "
                  "to bound the whole run, plan with --mode whole-run --p-fleet P", soft_wrap=True)
