"""The ``pvtplan`` command line: the only module that prints or exits.

Exit codes: 0 success; 1 infeasible, search limit, violations found or
simulated risk above the bound; 2 bad input (unreadable or invalid file,
bad option); 3 a part of pvtplan that is not available, or an internal error.
Commands stay thin: they read files, call the library, and render results.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import logging
import math
import sys
import traceback
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, Callable, Sequence, TypeVar

import typer
import click
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .errors import InvalidInput, InvalidPlan, InvalidScenario
from .io import check_plan_against, load_plan, load_scenario, save_plan, save_scenario
from .model import Plan, Scenario

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3

DEMO_DIR = "pvtplan-demo"

app = typer.Typer(
    name="pvtplan",
    help="Time-optimal, risk-bounded motion planning for robot fleets on fixed paths.",
    epilog="Exit codes: 0 ok; 1 infeasible / limit / violations; 2 bad input; 3 unavailable or internal error.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
scenario_app = typer.Typer(help="Generate scenario files.", no_args_is_help=True)
app.add_typer(scenario_app, name="scenario")


class Method(str, Enum):
    independent = "independent"
    prior = "prior"
    pcbs = "pcbs"


class CoverChoice(str, Enum):
    paper = "paper"
    safe = "safe"
    tight = "tight"


class ZonesChoice(str, Enum):
    geometric = "geometric"
    paper = "paper"


def _print_version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"pvtplan {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_print_version, is_eager=True, help="Print the version and exit."),
    ] = False,
) -> None:
    """Time-optimal, risk-bounded motion planning for robot fleets on fixed paths."""


class Unavailable(Exception):
    """A part of pvtplan this command needs is not installed or not written yet."""


def _out() -> Console:
    return Console(highlight=False)


def _fail(message: str, code: int) -> typer.Exit:
    # Plain echo, not rich: an error stays one line however narrow the terminal.
    typer.echo(f"pvtplan: error: {message}", err=True)
    return typer.Exit(code)


F = TypeVar("F", bound=Callable[..., Any])


def _handle_errors(func: F) -> F:
    """Turn library errors into one stderr line and an exit code (no traceback)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (typer.Exit, typer.Abort, click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except (InvalidScenario, InvalidPlan, InvalidInput) as exc:
            raise _fail(str(exc), EXIT_BAD_INPUT) from None
        except FileNotFoundError as exc:
            raise _fail(f"{exc.filename or exc}: no such file or directory", EXIT_BAD_INPUT) from None
        except (IsADirectoryError, PermissionError) as exc:
            raise _fail(f"{exc.filename or exc}: {exc.strerror}", EXIT_BAD_INPUT) from None
        except Unavailable as exc:
            raise _fail(str(exc), EXIT_INTERNAL) from None
        except Exception as exc:  # a bug: show where, but still exit with our code
            traceback.print_exc(file=sys.stderr)
            raise _fail(f"internal error: {type(exc).__name__}: {exc}", EXIT_INTERNAL) from None

    return wrapper  # type: ignore[return-value]


def _need(module: str, attr: str) -> Any:
    """``pvtplan.<module>.<attr>``, or Unavailable naming what is missing."""
    name = f"pvtplan.{module}"
    try:
        mod = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        missing = exc.name or name
        raise Unavailable(f"{missing} is not available in this installation (needed by {name}.{attr})") from None
    try:
        return getattr(mod, attr)
    except AttributeError:
        raise Unavailable(f"{name} has no {attr} yet") from None


def _call_library(func: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Call into the core; a pvtplan module it imports lazily may still be missing."""
    try:
        return func(*args, **kwargs)
    except ImportError as exc:
        # a missing module, or one that lacks a function yet (work in progress)
        if exc.name and exc.name.startswith("pvtplan"):
            what = "is not available" if isinstance(exc, ModuleNotFoundError) else f"is incomplete ({exc})"
            raise Unavailable(f"{exc.name} {what} in this installation") from None
        raise


def _fmt(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _g(x: float) -> str:
    """A number as the user typed it: -1 not -1.0, 0.05 not 0.050."""
    return f"{x:g}"


def _range(lo: float, hi: float, digits: int = 3) -> str:
    """A closed range, ``[a, b]`` with 3 decimals."""
    return f"[{lo:.{digits}f}, {hi:.{digits}f}]"


def _interval(iv: tuple[float, float] | None, digits: int = 3) -> str:
    """A speed interval: a scalar one (v, v) as ``v``, else ``[a, b]``; None (free) as ``free``."""
    if iv is None:
        return "free"
    lo, hi = iv
    return _fmt(lo, digits) if lo == hi else _range(lo, hi, digits)


def _plural(count: int, noun: str, plural: str | None = None) -> str:
    """``1 region``, ``2 regions``; ``plural`` for irregular nouns."""
    return f"{count} {noun if count == 1 else (plural or noun + 's')}"


def _no_trajectories(plan: Plan) -> str:
    """Why a plan has nothing to execute: its status and, when recorded, the reason."""
    why = f" ({plan.reason})" if plan.reason else ""
    return f"plan status is {plan.status}{why}"


def _check_plan(scenario: Scenario, plan: Plan, source: Path) -> None:
    """The shallow check every command that reads a plan does first (exit 2 on a mismatch).

    When the plan was made for a scenario of another name, the message says
    so; a renamed scenario whose robots still match passes, with a note.
    """
    other = plan.scenario != scenario.name
    try:
        check_plan_against(scenario, plan, source=str(source))
    except InvalidPlan as exc:
        if other:
            raise InvalidPlan(f"{exc}; the plan was made for scenario {plan.scenario!r}, "
                              f"the scenario file is {scenario.name!r}") from None
        raise
    if other:
        typer.echo(f"pvtplan: note: {source} was made for scenario {plan.scenario!r}, "
                   f"checking it against {scenario.name!r}", err=True)


def _plan_table(scenario: Scenario, plan: Plan) -> Table:
    table = Table(title=escape(f"{plan.scenario} — {plan.method}"), title_justify="left")
    table.add_column("robot")
    table.add_column("start (s)", justify="right")
    table.add_column("start speed (m/s)", justify="right")
    table.add_column("arrival (s)", justify="right")
    table.add_column("path length (m)", justify="right")
    for robot in scenario.robots:
        tr = plan.trajectories.get(robot.id)
        table.add_row(
            escape(robot.id),
            _fmt(robot.t_start),
            _interval(robot.v_start),
            _fmt(tr.arrival_time if tr is not None else None),
            _fmt(robot.path_length),
        )
    return table


def _plan_summary(plan: Plan) -> str:
    status = {"solved": "[green]solved[/]", "infeasible": "[red]infeasible[/]", "limit": "[yellow]limit[/]"}
    shown = status.get(plan.status, escape(plan.status))
    nodes = plan.stats.get("nodes_expanded")
    search = f"   {_plural(nodes, 'node')} expanded" if isinstance(nodes, int) and plan.method == "pcbs" else ""
    compute = f"compute {plan.compute_time_s:.3f} s{search}"
    if plan.makespan is None:
        why = f": {escape(plan.reason)}" if plan.reason else ""
        line = f"status {shown}   {compute}\nno makespan ({escape(plan.status)}{why})"
    else:
        line = (f"status {shown}   makespan {_fmt(plan.makespan)} s   "
                f"sum of arrivals {_fmt(plan.sum_of_arrival_times)} s   {compute}")
        if plan.reason:
            line += f"\nreason: {escape(plan.reason)}"
    remaining = plan.stats.get("conflicts_remaining")
    if isinstance(remaining, int) and not isinstance(remaining, bool) and remaining > 0:
        p_eps = plan.settings.get("p_eps")
        bound = f"p_eps = {_g(float(p_eps))}" if isinstance(p_eps, (int, float)) else "p_eps"
        pairs, one = _plural(remaining, "pair"), remaining == 1
        if plan.method == "independent":
            line += (f"\n[yellow]warning: the plan is not coordinated: {pairs} of robots "
                     f"{'exceeds' if one else 'exceed'} {bound}[/] "
                     "(method independent does not resolve robot-robot conflicts; use --method pcbs or prior)")
        else:
            line += f"\n[yellow]warning: {pairs} of robots {'remains' if one else 'remain'} above {bound}[/]"
    return line


def _parse_order(order: str | None) -> list[str] | None:
    if order is None:
        return None
    ids = [part.strip() for part in order.split(",") if part.strip()]
    if not ids:
        raise InvalidInput("--order must list robot ids separated by commas")
    return ids


def _run_plan(
    scenario: Scenario,
    method: str,
    time_limit: float | None = None,
    node_limit: int | None = None,
    order: Sequence[str] | None = None,
    cover: str | None = None,
    zones: str | None = None,
) -> Plan:
    coordinate_plan = _need("coordinate", "plan")
    # Limits left out keep coordinate's defaults (a plan call always ends).
    kwargs: dict[str, Any] = {"method": method}
    for key, value in (("time_limit", time_limit), ("node_limit", node_limit), ("order", order),
                       ("cover", cover), ("zones", zones)):
        if value is not None:
            kwargs[key] = value
    result: Plan = _call_library(coordinate_plan, scenario, **kwargs)
    return result


# --------------------------------------------------------------------------
# Commands

ScenarioArg = Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml or .json).", show_default=False)]
PlanArg = Annotated[Path, typer.Argument(help="Plan file (JSON, pvtplan.plan/1).", show_default=False)]


@app.command("plan")
@_handle_errors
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
    sc = load_scenario(scenario)
    result = _run_plan(
        sc,
        method.value,
        time_limit=time_limit,
        node_limit=node_limit,
        order=_parse_order(order),
        cover=cover.value if cover else None,
        zones=zones.value if zones else None,
    )
    target = output if output is not None else Path.cwd() / f"{scenario.stem}.plan.json"
    save_plan(result, target)
    out = _out()
    out.print(_plan_table(sc, result))
    out.print(_plan_summary(result))
    out.print(f"wrote {escape(str(target))}")
    if not result.solved:
        raise typer.Exit(EXIT_FAILED)


@app.command("verify")
@_handle_errors
def verify_cmd(scenario: ScenarioArg, plan: PlanArg) -> None:
    """Check PLAN against SCENARIO (limits, boundary conditions, obstacles, risk).

    Prints every violation; exits 1 if there is any, or when the plan is
    infeasible or hit a limit (it has no trajectories to check). A plan of
    another scenario is bad input (exit 2).
    """
    sc = load_scenario(scenario)
    pl = load_plan(plan)
    _check_plan(sc, pl, plan)
    if not pl.trajectories:
        _out().print(f"[red]not verified[/]: {escape(str(plan))}: {escape(_no_trajectories(pl))}; "
                     "no trajectories to check", soft_wrap=True)
        raise typer.Exit(EXIT_FAILED)
    verify_plan = _need("verify", "verify_plan")
    report = _call_library(verify_plan, sc, pl)
    violations = list(getattr(report, "violations", []))
    ok = bool(getattr(report, "ok", not violations))
    out = _out()
    for v in violations:
        message = getattr(v, "message", None)
        out.print(f"[red]violation[/] {escape(str(message if message is not None else v))}", soft_wrap=True)
    if ok and not violations:
        out.print(f"[green]ok[/]: {escape(str(plan))} satisfies {escape(str(scenario))}")
    else:
        out.print(_plural(len(violations), "violation"))
        raise typer.Exit(EXIT_FAILED)


@app.command("plot")
@_handle_errors
def plot_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="PNG to write (default: the plan file's name with .png).", show_default=False)
    ] = None,
    robot: Annotated[str | None, typer.Option(help="Plot only this robot.")] = None,
    induced: Annotated[
        bool,
        typer.Option("--induced/--no-induced",
                     help="Draw the regions the other robots' plans induce: exact (shaded) and covered (boxes)."),
    ] = True,
    speed: Annotated[
        Path | None, typer.Option(help="Also write a speed-over-time figure to this PNG.", show_default=False)
    ] = None,
) -> None:
    """Draw each robot's path-time plane: obstacles and their covers, the regions
    other robots induce (exact and covered), the trajectory.

    A plan without trajectories (infeasible or limit) is still drawn, obstacles
    and covers only, with a note; the exit code is then 1.
    """
    from . import plot

    sc = load_scenario(scenario)
    pl = load_plan(plan)
    _check_plan(sc, pl, plan)
    if robot is not None and robot not in sc.ids:
        raise InvalidInput(f"--robot {robot!r} is not in the scenario (robots: {', '.join(sc.ids)})")
    target = output if output is not None else plan.with_name(plan.name.removesuffix(".json") + ".png")
    if target == plan:
        raise InvalidInput(f"-o {target} would overwrite the plan file")
    regions = _call_library(plot.induced_regions, sc, pl) if induced else None
    _call_library(plot.plot_plan, sc, pl, target, robot=robot, regions=regions, raw=induced)
    out = _out()
    out.print(f"wrote {escape(str(target))}")
    if speed is not None:
        _call_library(plot.plot_profile, sc, pl, speed, robot=robot)
        out.print(f"wrote {escape(str(speed))}")
    if not pl.trajectories:
        out.print(f"[yellow]note[/]: the plan has no trajectories, drew obstacles and covers only: "
                  f"{escape(_no_trajectories(pl))}", soft_wrap=True)
        raise typer.Exit(EXIT_FAILED)


def _field(row: Any, *names: str) -> Any:
    for name in names:
        if isinstance(row, dict) and name in row:
            return row[name]
        if hasattr(row, name):
            return getattr(row, name)
    return None


def _num(x: Any, fmt: str = ".3g") -> str:
    if x is None:
        return "-"
    try:
        return format(float(x), fmt)
    except (TypeError, ValueError):
        return str(x)


def _simulation_table(report: Any) -> Table:
    table = Table(title="Monte Carlo conflict frequencies", title_justify="left")
    for col in ("a", "b", "peak freq", "95% CI", "analytic peak", "p_eps", "P(any conflict)"):
        table.add_column(col, justify="left" if col in ("a", "b") else "right")
    for row in list(_field(report, "pairs") or []):
        peak, p_eps = _field(row, "peak_freq"), _field(row, "p_eps")
        lo, hi = _field(row, "ci_lo"), _field(row, "ci_hi")
        exceeds = _field(row, "exceeds")
        if exceeds is None:
            exceeds = lo is not None and p_eps is not None and float(lo) > float(p_eps)
        style = "red" if exceeds else None
        table.add_row(
            escape(str(_field(row, "a"))),
            escape(str(_field(row, "b"))),
            _num(peak),
            f"[{_num(lo)}, {_num(hi)}]",
            _num(_field(row, "analytic_peak")),
            _num(p_eps),
            _num(_field(row, "p_any")),
            style=style,
        )
    return table


@app.command("simulate")
@_handle_errors
def simulate_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    samples: Annotated[int, typer.Option(min=1, help="Monte Carlo executions.")] = 10000,
    seed: Annotated[int, typer.Option(help="Random seed (results are reproducible).")] = 0,
    chunk: Annotated[
        int | None, typer.Option(min=1, help="Samples per batch (memory vs. speed).", show_default=False)
    ] = None,
) -> None:
    """Execute PLAN many times under the scenario's noise and report conflict frequencies.

    Exits 1 when the simulation finds a pair above its bound, or when the plan
    is infeasible or hit a limit (nothing to simulate).
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    sc = load_scenario(scenario)
    pl = load_plan(plan)
    _check_plan(sc, pl, plan)
    if not pl.trajectories:
        raise _fail(f"nothing to simulate: {_no_trajectories(pl)}", EXIT_FAILED)
    simulate = _need("simulate", "simulate")
    kwargs: dict[str, Any] = {"samples": samples, "seed": seed}
    params = inspect.signature(simulate).parameters
    if chunk is not None:
        if "chunk" not in params:
            raise Unavailable("this pvtplan.simulate does not take a chunk size")
        kwargs["chunk"] = chunk
    out = _out()
    with Progress(
        TextColumn("simulating"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
        console=Console(stderr=True), transient=True,
    ) as progress:
        task = progress.add_task("simulate", total=samples)

        def on_progress(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        if "progress" in params:
            kwargs["progress"] = on_progress
        report = _call_library(simulate, sc, pl, **kwargs)
    if list(_field(report, "pairs") or []):
        out.print(_simulation_table(report))
    else:
        out.print("no two robots share a conflict zone: nothing can collide")
    fleet = _field(report, "fleet_p_any")
    if fleet is not None:
        out.print(f"P(any conflict in the fleet) = {_num(fleet)}")
    if bool(_field(report, "violation")):
        out.print("[red]simulated conflict frequency exceeds p_eps[/]")
        raise typer.Exit(EXIT_FAILED)
    out.print("[green]ok[/]: within the bound")


# scenarios.grid's defaults, shown in --help (tests check they still match).
GRID_SIDE = 70.0
GRID_SIGMA = 0.0
GRID_P_EPS = 0.01
GRID_ZONES = ZonesChoice.geometric
GRID_COVER = CoverChoice.safe


def _check_grid_options(n: int, sigma: float, p_eps: float, spacing: float | None) -> None:
    """Reject bad `scenario grid` options naming the flag, before the library sees them."""
    if n < 1:
        raise InvalidInput(f"--n must be >= 1, got {n}")
    if not (math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"--sigma must be >= 0, got {_g(sigma)}")
    if not (math.isfinite(p_eps) and 0 < p_eps < 1):
        raise InvalidInput(f"--p-eps must be in (0, 1), got {_g(p_eps)}")
    if spacing is None:
        return
    if not (math.isfinite(spacing) and spacing > 0):
        raise InvalidInput(f"--spacing must be > 0 m, got {_g(spacing)}")
    lane_positions = _need("scenarios", "lane_positions")
    lanes: list[float] = _call_library(lane_positions, n, GRID_SIDE, spacing)
    if min(lanes) <= 0 or max(lanes) >= GRID_SIDE:
        widest = GRID_SIDE / (n - 1)  # n >= 2 here: one lane always sits at the centre
        raise InvalidInput(
            f"--spacing {_g(spacing)} puts the lanes at {_range(min(lanes), max(lanes))} m, outside the "
            f"{_g(GRID_SIDE)} m square; with --n {n} it must be < {widest:.3f} m"
        )


@scenario_app.command("grid")
@_handle_errors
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
    _check_grid_options(n, sigma, p_eps, spacing)
    grid = _need("scenarios", "grid")
    kwargs: dict[str, Any] = {"sigma": sigma, "p_eps": p_eps, "zones": zones.value, "cover": cover.value}
    if spacing is not None:
        kwargs["spacing"] = spacing
    sc: Scenario = _call_library(grid, n, **kwargs)
    save_scenario(sc, output)
    _out().print(f"wrote {escape(str(output))} ({_plural(len(sc.robots), 'robot')})")


# --------------------------------------------------------------------------
# Demo


@app.command("demo")
@_handle_errors
def demo_cmd(
    out_dir: Annotated[Path, typer.Option("-o", "--output", help="Directory for plans, figures and the report.")] = Path(DEMO_DIR),
) -> None:
    """Run the main demo and write a report into ./pvtplan-demo/.

    Plans the paper's 8-robot scenario (examples/fig1.yaml) with both
    methods, verifies and simulates the plans, draws and animates them, runs
    a small noise sweep, and writes index.html.
    """
    import time

    run_demo = _need("demo", "run_demo")
    out = _out()
    began = time.perf_counter()

    def say(message: str) -> None:
        out.print(f"[dim]{time.perf_counter() - began:6.1f} s[/]  {escape(message)}", soft_wrap=True)

    result = _call_library(run_demo, out_dir=str(out_dir), say=say)
    rows = list(getattr(result, "rows", []) or [])
    if rows:
        out.print(_rows_table("pvtplan demo", rows))
        if any("mc_worst_freq" in row for row in rows):
            out.print("[dim]analytic worst p: the largest per-instant conflict probability of any pair, from "
                      "the plan; MC max freq: the largest simulated frequency over all instants, a maximum "
                      "of many noisy estimates and so biased upwards (the report explains)[/]")
    report = getattr(result, "report", None)
    if report is not None:
        out.print(f"report: {escape(str(report))}")


_DEMO_COLUMNS = {
    "scenario": "scenario", "method": "method", "status": "status", "makespan_s": "makespan\n(s)",
    "compute_s": "compute\n(s)", "verify": "verify", "analytic_worst": "analytic\nworst p",
    "mc_worst_freq": "MC max\nfreq",
}
_PROBABILITY_COLUMNS = ("analytic_worst", "mc_worst_freq")


def _rows_table(title: str, rows: Sequence[dict[str, Any]]) -> Table:
    """The demo's rows, in the columns that fit a terminal (all of them when none is known)."""
    present: list[str] = []
    for row in rows:
        present += [c for c in row if c not in present]
    columns = [c for c in _DEMO_COLUMNS if c in present] or present
    from rich import box

    table = Table(title=escape(title), title_justify="left", box=box.SIMPLE_HEAD, show_edge=False,
                  padding=0)
    for col in columns:
        label = _DEMO_COLUMNS.get(col, col)
        if col in ("scenario", "method", "status"):
            table.add_column(escape(label), no_wrap=True)
        elif col == "verify":  # the free text wraps first, the numbers never do
            table.add_column(escape(label), min_width=len(label))
        else:
            table.add_column(escape(label), justify="right", no_wrap=True,
                             min_width=max(len(part) for part in label.split("\n")))
    for row in rows:
        table.add_row(*(escape(_probability(row.get(c)) if c in _PROBABILITY_COLUMNS else _cell(row.get(c)))
                        for c in columns))
    return table


def _probability(x: Any) -> str:
    """A probability to 3 significant digits (0.0125, not 0.013)."""
    if x is None or x == "":
        return "-"
    return _num(x, ".3g")


def _cell(x: Any) -> str:
    if x is None or x == "":
        return "-"
    if isinstance(x, float):
        return f"{x:.3g}" if x != 0 and abs(x) < 1e-2 else f"{x:.3f}"
    return str(x)


# --------------------------------------------------------------------------
# Animation


@app.command("animate")
@_handle_errors
def animate_cmd(
    scenario: ScenarioArg,
    plan: PlanArg,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Animation to write, .gif or .mp4 (mp4 needs ffmpeg; default: the plan file's name with .gif).", show_default=False)
    ] = None,
    fps: Annotated[float, typer.Option(help="Frames per second.")] = 10.0,
    max_frames: Annotated[int, typer.Option(help="Most frames; a longer plan plays faster.")] = 300,
    duration: Annotated[
        float | None, typer.Option(help="Playback length in seconds (default: real time).", show_default=False)
    ] = None,
) -> None:
    """Animate PLAN seen from above (GIF, or MP4 with ffmpeg).

    Robots move along their paths with their +-2 sigma noise bands; a
    conflict zone turns red while both of its robots are inside it.
    Exits 1 when the plan is infeasible or hit a limit (nothing to animate).
    """
    import time

    from . import plot

    sc = load_scenario(scenario)
    pl = load_plan(plan)
    _check_plan(sc, pl, plan)
    if not pl.trajectories:
        raise _fail(f"nothing to animate: {_no_trajectories(pl)}", EXIT_FAILED)
    target = output if output is not None else plan.with_name(plan.name.removesuffix(".json") + ".gif")
    began = time.perf_counter()
    frames = _call_library(plot.animate_plan, sc, pl, target, fps=fps, duration=duration, max_frames=max_frames)
    rendered = time.perf_counter() - began
    _out().print(f"wrote {escape(str(target))} ({_plural(frames, 'frame')}, plays {frames / fps:.1f} s "
                 f"at {_g(fps)} fps; rendered in {rendered:.1f} s)", soft_wrap=True)


# --------------------------------------------------------------------------
# Benchmarks: the paper's experiments

bench_app = typer.Typer(
    help="Reproduce the paper's experiments: makespan and compute time over a grid of lanes.",
    no_args_is_help=True,
)
app.add_typer(bench_app, name="bench")


class ExecutorChoice(str, Enum):
    process = "process"
    dask = "dask"


def _numbers(option: str, text: str, kind: Callable[[str], Any]) -> list[Any]:
    parts = [part.strip() for part in text.split(",") if part.strip()]
    if not parts:
        raise InvalidInput(f"{option} must list values separated by commas, got {text!r}")
    out = []
    for part in parts:
        try:
            value = kind(part)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise InvalidInput(f"{option}: {part!r} is not {what}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise InvalidInput(f"{option}: {part!r} is not finite")
        out.append(value)
    return out


NsOpt = Annotated[str, typer.Option("--n", help="Lanes per direction (2n robots), separated by commas.")]
MethodsOpt = Annotated[str, typer.Option(help="Methods separated by commas: prior, pcbs.")]
BenchZonesOpt = Annotated[ZonesChoice, typer.Option(help="Conflict zone model.")]
BenchCoverOpt = Annotated[CoverChoice, typer.Option(help="Cover of probabilistic regions.")]
TimeLimitOpt = Annotated[float, typer.Option(help="Seconds per instance.")]
JobsOpt = Annotated[
    int | None, typer.Option(help="Worker processes (default: the number of cores).", show_default=False)
]
McOpt = Annotated[int, typer.Option(help="Monte Carlo samples per solved instance (0: off).")]
ResumeOpt = Annotated[bool, typer.Option("--resume", help="Keep the rows already in the CSV and skip them.")]
ExecutorOpt = Annotated[ExecutorChoice, typer.Option(help="Run on local processes or on a Dask cluster.")]
SchedulerOpt = Annotated[
    str | None, typer.Option(help="Dask scheduler address (implies --executor dask).", show_default=False)
]
BenchOutOpt = Annotated[Path, typer.Option("-o", "--out", help="Directory for the CSV and the figure.")]


def _bench(
    kind: str,
    swept_values: list[float],
    fixed: float,
    n: str,
    methods: str,
    zones: ZonesChoice,
    cover: CoverChoice,
    time_limit: float,
    jobs: int | None,
    mc: int,
    resume: bool,
    executor: ExecutorChoice,
    scheduler: str | None,
    out_dir: Path,
) -> None:
    import os
    import time

    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                               TimeRemainingColumn)

    from . import plot
    from .experiments import noise_sweep, run_sweep, threshold_sweep

    ns = _numbers("--n", n, int)
    method_list = [m.strip() for m in methods.split(",") if m.strip()]
    if not method_list:
        raise InvalidInput("--methods must list prior and/or pcbs, separated by commas")
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise InvalidInput(f"--time-limit must be > 0 s, got {time_limit}")
    if mc < 0:
        raise InvalidInput(f"--mc must be >= 0, got {mc}")
    workers = jobs if jobs is not None else max(1, os.cpu_count() or 1)
    if workers < 1:
        raise InvalidInput(f"--jobs must be >= 1, got {workers}")
    chosen_executor = "dask" if scheduler is not None else executor.value
    if chosen_executor == "dask" and scheduler is None:
        raise InvalidInput("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    common: dict[str, Any] = {"ns": ns, "methods": method_list, "zones": zones.value, "cover": cover.value,
                              "time_limit": time_limit, "mc": mc}
    if kind == "noise":
        if not (0.0 < fixed < 1.0):
            raise InvalidInput(f"--p-eps must be in (0, 1), got {fixed}")
        instances = _call_library(noise_sweep, sigmas=swept_values, p_eps=fixed, **common)
        swept = "sigma"
    else:
        instances = _call_library(threshold_sweep, p_epss=swept_values, sigma=fixed, **common)
        swept = "p_eps"

    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = out_dir / f"{kind}.csv", out_dir / f"{kind}.png"
    out = _out()
    began = time.perf_counter()
    with Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TimeRemainingColumn(), console=Console(stderr=True),
    ) as progress:
        task = progress.add_task(f"{kind} sweep", total=len(instances))

        def on_progress(done: int, total: int, row: dict[str, Any] | None) -> None:
            if row is None:
                progress.update(task, completed=done, total=total,
                                description=f"{kind} sweep" + (f" (resumed, {done} kept)" if done else ""))
                return
            last = f"n={row.get('n')} {swept}={row.get(swept)} {row.get('method')}: {row.get('status')}"
            progress.update(task, completed=done, total=total, description=escape(last))

        try:
            rows = _call_library(run_sweep, instances, csv_path, jobs=workers, executor=chosen_executor,
                                 scheduler=scheduler, resume=resume, progress=on_progress)
        except KeyboardInterrupt:
            progress.stop()
            typer.echo(f"pvtplan: interrupted; finished rows are in {csv_path} (rerun with --resume)", err=True)
            raise typer.Exit(130) from None
        except (OSError, TimeoutError) as exc:
            if chosen_executor != "dask":
                raise
            raise InvalidInput(f"cannot use the dask scheduler {scheduler!r}: {exc}") from None
    drawn = _call_library(plot.plot_sweep, rows, swept, png_path)
    out.print(f"{kind} sweep, makespan (s) by {swept}:")
    out.print(_bench_table(swept, rows))
    statuses = [str(r.get("status")) for r in rows]
    counts = ", ".join(f"{statuses.count(s)} {s}" for s in ("solved", "infeasible", "limit") if s in statuses)
    where = (_plural(workers, "local process", "local processes") if chosen_executor == "process"
             else f"dask at {scheduler}")
    unsolved = drawn.infeasible + drawn.limit
    out.print(f"{_plural(len(rows), 'instance')} ({counts}) in {time.perf_counter() - began:.1f} s on {escape(where)}"
              + (f"; the {unsolved} without a solution are marked in the figure" if unsolved else ""),
              soft_wrap=True)
    out.print(f"wrote {escape(str(csv_path))}", soft_wrap=True)
    out.print(f"wrote {escape(str(png_path))}", soft_wrap=True)


def _bench_table(swept: str, rows: Sequence[dict[str, Any]]) -> Table:
    """Makespan per (method, n) and swept value: the numbers behind panel (a)."""

    def num(x: Any) -> float:
        try:
            return float(x)
        except (TypeError, ValueError):
            return math.nan

    values = sorted({str(r.get(swept)) for r in rows}, key=num)
    series = sorted({(str(r.get("method")), str(r.get("n"))) for r in rows}, key=lambda k: (num(k[1]), k[0]))
    table = Table()
    table.add_column("method")
    table.add_column("n", justify="right")
    for v in values:
        table.add_column(escape(v), justify="right")
    cells = {(str(r.get("method")), str(r.get("n")), str(r.get(swept))): r for r in rows}
    style = {"infeasible": "[red]infeasible[/]", "limit": "[yellow]limit[/]"}
    for method, n in series:
        line = []
        for v in values:
            row = cells.get((method, n, v))
            if row is None:
                line.append("")
            elif row.get("status") == "solved":
                line.append(_num(row.get("makespan"), ".2f"))
            else:
                line.append(style.get(str(row.get("status")), escape(str(row.get("status")))))
        table.add_row(escape(method), escape(n), *line)
    return table


_NOISE_SIGMAS = ",".join(f"{0.1 * k:.1f}" for k in range(1, 10))
_THRESHOLDS = "1e-4,1e-3,1e-2,1e-1"


@bench_app.command("noise")
@_handle_errors
def bench_noise_cmd(
    n: NsOpt = "2,4,6",
    methods: MethodsOpt = "prior,pcbs",
    zones: BenchZonesOpt = ZonesChoice.paper,
    cover: BenchCoverOpt = CoverChoice.safe,
    time_limit: TimeLimitOpt = 60.0,
    jobs: JobsOpt = None,
    mc: McOpt = 0,
    resume: ResumeOpt = False,
    executor: ExecutorOpt = ExecutorChoice.process,
    scheduler: SchedulerOpt = None,
    out_dir: BenchOutOpt = Path("pvtplan-bench"),
    sigmas: Annotated[str, typer.Option(help="Noise intensities to sweep, m/sqrt(s), separated by commas.")] = _NOISE_SIGMAS,
    p_eps: Annotated[float, typer.Option("--p-eps", help="Per-instant conflict bound, fixed.")] = 0.01,
) -> None:
    """The paper's Fig. 7: sweep the noise sigma at a fixed p_eps; writes DIR/noise.csv and DIR/noise.png."""
    _bench("noise", _numbers("--sigmas", sigmas, float), p_eps, n, methods, zones, cover, time_limit, jobs,
           mc, resume, executor, scheduler, out_dir)


@bench_app.command("threshold")
@_handle_errors
def bench_threshold_cmd(
    n: NsOpt = "2,4,6",
    methods: MethodsOpt = "prior,pcbs",
    zones: BenchZonesOpt = ZonesChoice.paper,
    cover: BenchCoverOpt = CoverChoice.safe,
    time_limit: TimeLimitOpt = 60.0,
    jobs: JobsOpt = None,
    mc: McOpt = 0,
    resume: ResumeOpt = False,
    executor: ExecutorOpt = ExecutorChoice.process,
    scheduler: SchedulerOpt = None,
    out_dir: BenchOutOpt = Path("pvtplan-bench"),
    p_eps_values: Annotated[str, typer.Option("--p-eps-values", help="Conflict bounds to sweep, in (0, 1), separated by commas.")] = _THRESHOLDS,
    sigma: Annotated[float, typer.Option(help="Noise intensity, m/sqrt(s), fixed.")] = 0.3,
) -> None:
    """The paper's Fig. 8: sweep p_eps at a fixed sigma; writes DIR/threshold.csv and DIR/threshold.png."""
    _bench("threshold", _numbers("--p-eps-values", p_eps_values, float), sigma, n, methods, zones, cover,
           time_limit, jobs, mc, resume, executor, scheduler, out_dir)


def main() -> None:
    """Console entry point (``pvtplan``, and ``python -m pvtplan``)."""
    # the library only logs; here its warnings become one plain line each
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("pvtplan: warning: %(message)s"))
    handler.setLevel(logging.WARNING)
    root = logging.getLogger("pvtplan")
    root.addHandler(handler)
    root.propagate = False
    app(prog_name="pvtplan")


if __name__ == "__main__":
    main()
