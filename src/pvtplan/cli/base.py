"""What every command shares: the Typer apps, exit codes, choices, argument
types, one-line errors, and the check of a plan against its scenario.

Only light modules are imported here (``pvtplan --version`` and ``--help``
must not load numpy's planners, scipy, shapely or matplotlib); each command
imports what it needs when it runs.
"""

from __future__ import annotations

import functools
import sys
import traceback
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Callable, TypeVar

import typer

from ..errors import InvalidInput, InvalidPlan, InvalidScenario

if TYPE_CHECKING:
    from rich.console import Console

    from ..model import Plan, Scenario

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3

app = typer.Typer(
    name="pvtplan",
    help="Time-optimal, risk-bounded motion planning for robot fleets on fixed paths.",
    epilog="Exit codes: 0 ok; 1 infeasible / limit / violations; 2 bad input; 3 internal error.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
scenario_app = typer.Typer(help="Generate scenario files.", no_args_is_help=True)
bench_app = typer.Typer(
    help="Reproduce the paper's experiments: makespan and compute time over a grid of lanes.",
    no_args_is_help=True,
)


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


class ExecutorChoice(str, Enum):
    process = "process"
    dask = "dask"


ScenarioArg = Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml or .json).", show_default=False)]
PlanArg = Annotated[Path, typer.Argument(help="Plan file (JSON, pvtplan.plan/1).", show_default=False)]


def _print_version(value: bool) -> None:
    if value:
        from .. import __version__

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


def console(stderr: bool = False) -> Console:
    from rich.console import Console

    return Console(highlight=False, stderr=stderr)


def fail(message: str, code: int) -> typer.Exit:
    """Print ``pvtplan: error: message`` and return the exit to raise."""
    # Plain echo, not rich: an error stays one line however narrow the terminal.
    typer.echo(f"pvtplan: error: {message}", err=True)
    return typer.Exit(code)


F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn library errors into one stderr line and an exit code (no traceback)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (typer.Exit, typer.Abort):
            raise
        except (InvalidScenario, InvalidPlan, InvalidInput) as exc:
            raise fail(str(exc), EXIT_BAD_INPUT) from None
        except FileNotFoundError as exc:
            raise fail(f"{exc.filename or exc}: no such file or directory", EXIT_BAD_INPUT) from None
        except (IsADirectoryError, PermissionError) as exc:
            raise fail(f"{exc.filename or exc}: {exc.strerror}", EXIT_BAD_INPUT) from None
        except Exception as exc:  # a bug: show where, but still exit with our code
            traceback.print_exc(file=sys.stderr)
            raise fail(f"internal error: {type(exc).__name__}: {exc}", EXIT_INTERNAL) from None

    return wrapper  # type: ignore[return-value]


def no_trajectories(plan: Plan) -> str:
    """Why a plan has nothing to execute: its status and, when recorded, the reason."""
    why = f" ({plan.reason})" if plan.reason else ""
    return f"plan status is {plan.status}{why}"


def load_checked(scenario_file: Path, plan_file: Path) -> tuple[Scenario, Plan]:
    """The scenario and the plan, after the shallow check every command that
    reads a plan does first (exit 2 on a mismatch).

    When the plan was made for a scenario of another name, the message says
    so; a renamed scenario whose robots still match passes, with a note.
    """
    from ..io import check_plan_against, load_plan, load_scenario

    scenario = load_scenario(scenario_file)
    plan = load_plan(plan_file)
    other = plan.scenario != scenario.name
    try:
        check_plan_against(scenario, plan, source=str(plan_file))
    except InvalidPlan as exc:
        if other:
            raise InvalidPlan(f"{exc}; the plan was made for scenario {plan.scenario!r}, "
                              f"the scenario file is {scenario.name!r}") from None
        raise
    if other:
        typer.echo(f"pvtplan: note: {plan_file} was made for scenario {plan.scenario!r}, "
                   f"checking it against {scenario.name!r}", err=True)
    return scenario, plan
