"""What every command shares: the Typer apps, exit codes, choices, argument
types and their ranges, one-line errors, and the check of a plan against its
scenario.

Every command is wrapped by :func:`handle_errors`, which is where the rules
that hold for all of them live, so that no command can forget one:

- every number option carries a :class:`Range` and is refused outside it
  (exit 2, naming the flag and the range);
- no output may replace an input or another output (compared as files, not
  as path text), checked before anything is computed;
- every library error and every OSError is one ``pvtplan: error:`` line
  naming the file and the reason (exit 2); only a bug exits 3;
- Python warnings become one plain line each, never a source line;
- SIGTERM and SIGHUP are handled as Ctrl-C: the command stops, says what it
  kept, and exits 128 + the signal's number (130 for Ctrl-C).

Only light modules are imported here (``pvtplan --version`` and ``--help``
must not load numpy's planners, scipy, shapely or matplotlib); each command
imports what it needs when it runs.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
import signal
import sys
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Annotated, Any, Callable, TypeVar, get_args, get_origin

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
    epilog="Exit codes: 0 ok; 1 infeasible / limit / violations; 2 bad input; 3 internal error; "
           "130 Ctrl-C, 143 SIGTERM, 129 SIGHUP (what was kept is said on stderr).",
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


# --------------------------------------------------------------------------
# number options and their ranges


@dataclass(frozen=True)
class Range:
    """The values a number option accepts (``str``: "in [lo, hi] unit"); put in the option's ``Annotated``
    metadata, :func:`handle_errors` refuses anything outside (NaN included).

    The bounds are what the program handles, not only what makes sense:
    beyond them a command would overflow, run for days or fill the memory.
    """

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    zero: bool = False  # 0 is accepted too (sigma: no noise, or at least 1e-9)

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        span = f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}{unit}"
        return f"0 or in {span}" if self.zero else f"in {span}"

    def contains(self, value: float) -> bool:
        if math.isnan(value):
            return False
        if self.zero and value == 0:
            return True
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    def check(self, flag: str, value: float) -> None:
        """InvalidInput naming ``flag`` unless ``value`` is in the range."""
        if not self.contains(value):
            raise InvalidInput(f"{flag} must be {self}, got {value:g}")


TIME_LIMIT = Range(0, 1e6, lo_open=True, unit="s")
NODE_LIMIT = Range(1, 1e9)
SAMPLES = Range(1, 1e8)
SEED = Range(0, 2**63 - 1)
CHUNK = Range(1, 1e6)
FPS = Range(0.1, 100)
MAX_FRAMES = Range(1, 3000)
DURATION = Range(0, 1e5, lo_open=True, unit="s")
INSTANT = Range(-1e6, 1e6, unit="s")
LANES = Range(1, 100)
# the scenario loader's ranges (io.scenario.RANGES; a test checks they agree)
SIGMA = Range(1e-9, 100, unit="m/√s", zero=True)
P_EPS = Range(1e-12, 0.99)
SPACING = Range(0, 1e4, lo_open=True, unit="m")
JOBS = Range(1, 256)
MC_SAMPLES = Range(0, 1e8)


# --------------------------------------------------------------------------
# file arguments and options


@dataclass(frozen=True)
class Input:
    """Metadata of a path argument the command reads (``what``: how messages name it)."""

    what: str


@dataclass(frozen=True)
class Output:
    """Metadata of a path option naming a file the command writes."""


@dataclass(frozen=True)
class OutputDir:
    """Metadata of a path option naming a directory the command writes into."""


def _path(text: Any) -> Path:
    # typer would turn "" into Path("."), the current directory
    if isinstance(text, Path):
        return text
    if not str(text):
        raise typer.BadParameter("must not be empty")
    return Path(str(text))


ScenarioArg = Annotated[Path, typer.Argument(help="Scenario file (.yaml, .yml or .json).", show_default=False,
                                             parser=_path), Input("scenario file")]
PlanArg = Annotated[Path, typer.Argument(help="Plan file (JSON, pvtplan.plan/1).", show_default=False,
                                         parser=_path), Input("plan file")]


def path_option(*decls: str, help: str, **kwargs: Any) -> Any:
    """A typer option holding a path ("" is refused, not read as the current directory)."""
    return typer.Option(*decls, help=help, parser=_path, **kwargs)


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


#: Columns of output that is not a terminal (a log, a pipe): wide enough that
#: no table is cut; COLUMNS, when set, wins.
LOG_WIDTH = 160


def console(stderr: bool = False) -> Console:
    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    tty = hasattr(stream, "isatty") and stream.isatty()
    width = None if tty or os.environ.get("COLUMNS") else LOG_WIDTH
    return Console(highlight=False, stderr=stderr, width=width)


def fail(message: str, code: int) -> typer.Exit:
    """Print ``pvtplan: error: message`` and return the exit to raise."""
    # Plain echo, not rich: an error stays one line however narrow the terminal.
    typer.echo(f"pvtplan: error: {message}", err=True)
    return typer.Exit(code)


# --------------------------------------------------------------------------
# signals, time limit, what a command has written


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, SIGTERM or SIGHUP during a command. A KeyboardInterrupt, so every
    clean-up written for Ctrl-C runs for the others too."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def exit_code_of(exc: KeyboardInterrupt) -> int:
    """128 + the signal's number, as shells report a command a signal ended."""
    return 128 + (exc.signum if isinstance(exc, Interrupted) else signal.SIGINT)


class TimeLimitReached(BaseException):
    """The whole command ran out of its ``--time-limit``. A BaseException, so
    that no ``except Exception`` in library code swallows it."""


@dataclass
class Run:
    """What the running command has read and written, for its messages and checks."""

    began: float = field(default_factory=time.perf_counter)
    inputs: dict[str, Path] = field(default_factory=dict)
    outputs: dict[str, Path] = field(default_factory=dict)
    written: list[Path] = field(default_factory=list)
    # what a Ctrl-C keeps, when the command knows better than "what was written"
    kept: str | None = None


_run = Run()


def current_run() -> Run:
    return _run


def output(label: str, path: Path) -> Path:
    """``path`` as the output ``label`` of the running command, once it is known that
    it replaces no input and no other output (InvalidInput otherwise)."""
    from ..io.files import check_outputs

    check_outputs({**_run.outputs, label: path}, _run.inputs)
    _run.outputs[label] = path
    return path


def wrote(path: Path) -> None:
    """Record that the running command has written ``path`` (what an interrupt reports)."""
    _run.written.append(path)


def _what_was_kept() -> str:
    if _run.kept is not None:
        return _run.kept
    if not _run.written:
        return "nothing written"
    return "wrote " + ", ".join(str(p) for p in _run.written)


class Watchdog:
    """Ends the command when its time limit is spent, wherever it is.

    The planner stops by itself at its deadline (a ``limit`` plan); this
    catches what does not look at a deadline (reading a huge file, importing)
    by raising :class:`TimeLimitReached` from SIGALRM, at ``arm``'s time.
    Without a main thread (a command called from a thread) it does nothing.
    """

    def __init__(self) -> None:
        self.phase = ""
        self._previous: Any = None
        self._active = threading.current_thread() is threading.main_thread()

    def __enter__(self) -> Watchdog:
        global _watchdog
        if self._active:
            self._previous = signal.signal(signal.SIGALRM, self._fire)
            _watchdog = self
        return self

    def arm(self, at: float, phase: str) -> None:
        """Fire at ``time.perf_counter() == at``; ``phase`` is the message (what ran out, while doing what)."""
        self.phase = phase
        if self._active:
            signal.setitimer(signal.ITIMER_REAL, max(at - time.perf_counter(), 1e-3))

    def _fire(self, signum: int, frame: FrameType | None) -> None:
        raise TimeLimitReached(self.phase)

    def __exit__(self, *exc: object) -> None:
        global _watchdog
        if self._active:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self._previous)
            _watchdog = None

    def fire_again(self) -> None:
        """Raise once more, at once: the last raise landed where Python ignores exceptions."""
        if self._active:
            signal.setitimer(signal.ITIMER_REAL, 1e-3)


_watchdog: Watchdog | None = None


def _unraisable(info: Any) -> None:
    """``sys.unraisablehook`` of a command. A signal's exception that landed in a
    finalizer (a weakref callback, a __del__) is ignored by Python: raise it again
    from where the program is, so that the command still stops. Anything else is
    one warning line, not a traceback."""
    exc = info.exc_value
    if isinstance(exc, TimeLimitReached):
        if _watchdog is not None:
            _watchdog.fire_again()
        return
    if isinstance(exc, KeyboardInterrupt):
        os.kill(os.getpid(), exc.signum if isinstance(exc, Interrupted) else signal.SIGINT)
        return
    where = f" in {info.object!r}" if info.object is not None else ""
    typer.echo(f"pvtplan: warning: ignored {type(exc).__name__}{where}: {exc}", err=True)


def _raise_interrupted(signum: int, frame: FrameType | None) -> None:
    raise Interrupted(signum)


_HANDLED_SIGNALS = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
                         if s is not None)


class _Signals:
    """SIGTERM and SIGHUP raise :class:`Interrupted` for the command's duration (main thread only)."""

    def __enter__(self) -> None:
        self._previous: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in _HANDLED_SIGNALS:
                self._previous[sig] = signal.signal(sig, _raise_interrupted)

    def __exit__(self, *exc: object) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)


def _plain_warnings() -> Callable[..., None]:
    """A ``warnings.showwarning`` that prints each distinct warning once, on one line, without source."""
    seen: set[str] = set()

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        text = str(message).strip().splitlines()
        line_text = f"{category.__name__}: {text[0] if text else ''}"
        if line_text not in seen:
            seen.add(line_text)
            typer.echo(f"pvtplan: warning: {line_text}", err=True)

    return show


# --------------------------------------------------------------------------
# OSError messages

_REASONS = {
    "ENOENT": "no such file or directory",
    "ENOTDIR": "a part of the path is a file, not a directory",
    "ELOOP": "too many levels of symbolic links (a symlink loop?)",
    "ENAMETOOLONG": "file name too long",
    "EEXIST": "file exists",
    "EISDIR": "is a directory",
    "EACCES": "permission denied",
    "EPERM": "operation not permitted",
    "ENOSPC": "no space left on device",
    "EROFS": "read-only file system",
}


def describe_os_error(exc: OSError) -> str:
    """``path: reason`` for an OSError, in words a user reads (no errno, no repr)."""
    import errno as errno_names

    name = errno_names.errorcode.get(exc.errno) if isinstance(exc.errno, int) else None
    reason = _REASONS.get(name or "") or exc.strerror or str(exc) or type(exc).__name__
    reason = reason[:1].lower() + reason[1:]
    where = [os.fsdecode(f) for f in (exc.filename, exc.filename2) if f is not None and os.fsdecode(f)]
    if not where and exc.filename is not None:
        where = ["''"]
    return f"{' -> '.join(where)}: {reason}" if where else reason


# --------------------------------------------------------------------------
# the wrapper of every command


@dataclass(frozen=True)
class _Declared:
    """What a command's signature says about its parameters."""

    ranges: tuple[tuple[str, str, Range], ...]  # parameter, flag, range
    inputs: tuple[tuple[str, str], ...]  # parameter, what
    outputs: tuple[tuple[str, str], ...]  # parameter, flag
    dirs: tuple[tuple[str, str], ...]  # parameter, flag


def _flag(name: str, info: Any, short: bool = False) -> str:
    """The option's long flag (its first one with ``short``: how commands label outputs, ``-o``)."""
    # in Annotated, typer reads Option("-o", "--output")'s first string as a declaration, kept in .default
    first = getattr(info, "default", None)
    given = ((first,) if isinstance(first, str) else ()) + tuple(getattr(info, "param_decls", None) or ())
    decls: list[str] = [str(d) for d in given if str(d).startswith("-")]
    if short and decls:
        return decls[0]
    long = [d for d in decls if d.startswith("--")]
    return max(long, key=len) if long else "--" + name.replace("_", "-")


def declared(func: Callable[..., Any]) -> _Declared:
    """The ranges, inputs and outputs in a command's ``Annotated`` parameters."""
    ranges, inputs, outputs, dirs = [], [], [], []
    for name, param in inspect.signature(func, eval_str=True).parameters.items():
        if get_origin(param.annotation) is not Annotated:
            continue
        _, *meta = get_args(param.annotation)
        info = next((m for m in meta if isinstance(m, (typer.models.OptionInfo, typer.models.ArgumentInfo))), None)
        for m in meta:
            if isinstance(m, Range):
                ranges.append((name, _flag(name, info), m))
            elif isinstance(m, Input):
                inputs.append((name, m.what))
            elif isinstance(m, Output):
                outputs.append((name, _flag(name, info, short=True)))
            elif isinstance(m, OutputDir):
                dirs.append((name, _flag(name, info, short=True)))
    return _Declared(tuple(ranges), tuple(inputs), tuple(outputs), tuple(dirs))


def _check_declared(spec: _Declared, kwargs: dict[str, Any]) -> None:
    from ..io.files import check_outputs

    for name, flag, allowed in spec.ranges:
        value = kwargs.get(name)
        if value is not None:
            allowed.check(flag, value)
    _run.inputs = {what: kwargs[name] for name, what in spec.inputs if kwargs.get(name) is not None}
    given = {flag: kwargs[name] for name, flag in spec.outputs if kwargs.get(name) is not None}
    check_outputs(given, _run.inputs)
    _run.outputs = dict(given)
    for name, flag in spec.dirs:
        folder = kwargs.get(name)
        if folder is not None and os.path.lexists(folder) and not os.path.isdir(folder):
            raise InvalidInput(f"{flag} {folder}: exists and is not a directory")


F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Run a command under the rules every command keeps (see the module's docstring)."""
    spec = declared(func)

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        global _run
        _run = Run()
        previous_hook = sys.unraisablehook
        sys.unraisablehook = _unraisable
        try:
            with _Signals(), warnings.catch_warnings():
                warnings.showwarning = _plain_warnings()
                # addressed to developers (they see them under pytest), not to a user of the command
                for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                    warnings.simplefilter("ignore", category)
                try:
                    _check_declared(spec, kwargs)
                    return func(*args, **kwargs)
                except (typer.Exit, typer.Abort):
                    raise
                except KeyboardInterrupt as exc:
                    # not an error: the user stopped it
                    typer.echo(f"pvtplan: interrupted; {_what_was_kept()}", err=True)
                    raise typer.Exit(exit_code_of(exc)) from None
                except TimeLimitReached as exc:
                    raise fail(f"{exc}; {_what_was_kept()}", EXIT_FAILED) from None
                except (InvalidScenario, InvalidPlan, InvalidInput) as exc:
                    raise fail(str(exc), EXIT_BAD_INPUT) from None
                except OSError as exc:
                    raise fail(describe_os_error(exc), EXIT_BAD_INPUT) from None
                except Exception as exc:  # a bug: show where, but still exit with our code
                    traceback.print_exc(file=sys.stderr)
                    raise fail(f"internal error: {type(exc).__name__}: {exc}", EXIT_INTERNAL) from None
        finally:
            sys.unraisablehook = previous_hook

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
