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
import sys
import traceback
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, Callable, Iterable, Sequence, TypeVar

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


def _plan_table(scenario: Scenario, plan: Plan) -> Table:
    table = Table(title=escape(f"{plan.scenario} — {plan.method}"), title_justify="left")
    table.add_column("robot")
    table.add_column("start (s)", justify="right")
    table.add_column("arrival (s)", justify="right")
    table.add_column("path length (m)", justify="right")
    for robot in scenario.robots:
        tr = plan.trajectories.get(robot.id)
        table.add_row(
            escape(robot.id),
            _fmt(robot.t_start),
            _fmt(tr.arrival_time if tr is not None else None),
            _fmt(robot.path_length),
        )
    return table


def _plan_summary(plan: Plan) -> str:
    status = {"solved": "[green]solved[/]", "infeasible": "[red]infeasible[/]", "limit": "[yellow]limit[/]"}
    line = (
        f"status {status.get(plan.status, plan.status)}   makespan {_fmt(plan.makespan)} s   "
        f"sum of arrivals {_fmt(plan.sum_of_arrival_times)} s   compute {plan.compute_time_s:.3f} s"
    )
    if plan.reason:
        line += f"\nreason: {escape(plan.reason)}"
    remaining = plan.stats.get("conflicts_remaining")
    if isinstance(remaining, int) and remaining > 0:
        line += f"\n[yellow]{remaining} pair(s) remain above p_eps[/]"
        if plan.method == "independent":
            line += " (method independent does not resolve robot-robot conflicts)"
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

    Prints every violation; exits 1 if there is any.
    """
    sc = load_scenario(scenario)
    pl = load_plan(plan)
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
        out.print(f"{len(violations)} violation(s)")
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
        bool, typer.Option("--induced/--no-induced", help="Also draw the regions other robots' plans induce.")
    ] = False,
    speed: Annotated[
        Path | None, typer.Option(help="Also write a speed-over-time figure to this PNG.", show_default=False)
    ] = None,
) -> None:
    """Draw each robot's path-time plane: obstacles, their covers, the trajectory."""
    from . import plot

    sc = load_scenario(scenario)
    pl = load_plan(plan)
    check_plan_against(sc, pl, source=str(plan))
    if robot is not None and robot not in sc.ids:
        raise InvalidInput(f"--robot {robot!r} is not in the scenario (robots: {', '.join(sc.ids)})")
    target = output if output is not None else plan.with_name(plan.name.removesuffix(".json") + ".png")
    if target == plan:
        raise InvalidInput(f"-o {target} would overwrite the plan file")
    regions = _call_library(plot.induced_regions, sc, pl) if induced else None
    _call_library(plot.plot_plan, sc, pl, target, robot=robot, regions=regions)
    out = _out()
    out.print(f"wrote {escape(str(target))}")
    if speed is not None:
        _call_library(plot.plot_profile, sc, pl, speed, robot=robot)
        out.print(f"wrote {escape(str(speed))}")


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

    Exits 1 when the simulation finds a pair above its bound.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    sc = load_scenario(scenario)
    pl = load_plan(plan)
    check_plan_against(sc, pl, source=str(plan))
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


@scenario_app.command("grid")
@_handle_errors
def scenario_grid_cmd(
    n: Annotated[int, typer.Option("--n", min=1, help="Lanes per direction (n x n grid, 2n robots).", show_default=False)],
    output: Annotated[Path, typer.Option("-o", "--output", help="Scenario file to write (.yaml or .json).", show_default=False)],
    sigma: Annotated[float | None, typer.Option(help="Velocity noise, m/sqrt(s).", show_default=False)] = None,
    p_eps: Annotated[float | None, typer.Option("--p-eps", help="Per-instant conflict bound.", show_default=False)] = None,
    zones: Annotated[ZonesChoice | None, typer.Option(help="Conflict zone model.", show_default=False)] = None,
    cover: Annotated[CoverChoice | None, typer.Option(help="Cover of probabilistic regions.", show_default=False)] = None,
    spacing: Annotated[float | None, typer.Option(help="Distance between lanes, m.", show_default=False)] = None,
) -> None:
    """Write the paper's grid scenario (perpendicular lanes crossing) to a file."""
    grid = _need("scenarios", "grid")
    kwargs: dict[str, Any] = {}
    for key, value in (("sigma", sigma), ("p_eps", p_eps), ("spacing", spacing),
                       ("zones", zones.value if zones else None), ("cover", cover.value if cover else None)):
        if value is not None:
            kwargs[key] = value
    sc: Scenario = _call_library(grid, n, **kwargs)
    save_scenario(sc, output)
    _out().print(f"wrote {escape(str(output))} ({len(sc.robots)} robots)")


# --------------------------------------------------------------------------
# Demo


def _example_dirs() -> Iterable[Path]:
    yield Path.cwd() / "examples"
    here = Path(__file__).resolve().parent
    yield here / "examples"
    yield here.parents[1] / "examples"  # src layout: <repo>/src/pvtplan


def _example_files() -> list[Path]:
    for directory in _example_dirs():
        if directory.is_dir():
            files = sorted(p for p in directory.iterdir() if p.suffix.lower() in (".yaml", ".yml", ".json"))
            if files:
                return files
    return []


_BUILTIN_DEMO: dict[str, Any] = {
    "version": 1,
    "name": "lane",
    "robots": [{"id": "r1", "path": [[0, 0], [70, 0]]}],
    "obstacles": [{"robot": "r1", "p": [20, 23], "t": [5, 12]}],
}


@app.command("demo")
@_handle_errors
def demo_cmd(
    out_dir: Annotated[Path, typer.Option("-o", "--output", help="Directory for plans and figures.")] = Path(DEMO_DIR),
    time_limit: Annotated[float, typer.Option(help="Seconds per scenario.")] = 30.0,
) -> None:
    """Plan every example scenario; write plans and figures into ./pvtplan-demo/."""
    from . import plot
    from .io import scenario_from_dict

    out_dir.mkdir(parents=True, exist_ok=True)
    files = _example_files()
    jobs: list[tuple[str, Callable[[], Scenario]]] = [
        (f.stem, functools.partial(load_scenario, f)) for f in files
    ]
    if not jobs:
        jobs = [("lane", functools.partial(scenario_from_dict, _BUILTIN_DEMO, "<built-in>"))]
    table = Table(title=escape(f"pvtplan demo -> {out_dir}/"), title_justify="left")
    for col in ("file", "robots", "method", "status", "makespan (s)", "compute (s)"):
        table.add_column(col, justify="right" if col in ("robots", "makespan (s)", "compute (s)") else "left")
    out = _out()
    problems: list[str] = []
    for stem, load in jobs:
        try:
            sc = load()
        except InvalidInput as exc:
            problems.append(str(exc))
            table.add_row(escape(stem), "-", "-", "[red]invalid file[/]", "-", "-")
            continue
        with out.status(f"planning {escape(sc.name)} ({len(sc.robots)} robots)"):
            result = _run_plan(sc, "pcbs", time_limit=time_limit)
        save_plan(result, out_dir / f"{stem}.plan.json")
        if result.trajectories:
            regions = _call_library(plot.induced_regions, sc, result)
            _call_library(plot.plot_plan, sc, result, out_dir / f"{stem}.png", regions=regions)
        table.add_row(escape(stem), str(len(sc.robots)), result.method, result.status,
                      _fmt(result.makespan), f"{result.compute_time_s:.2f}")
    out.print(table)
    for message in problems:
        typer.echo(f"pvtplan: error: {message}", err=True)
    if problems:
        raise typer.Exit(EXIT_BAD_INPUT)


def main() -> None:
    """Console entry point (``pvtplan``)."""
    app()


if __name__ == "__main__":
    main()
