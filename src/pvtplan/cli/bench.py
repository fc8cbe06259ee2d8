"""``pvtplan bench noise`` and ``pvtplan bench threshold``: the paper's Fig. 7 and Fig. 8 sweeps.

Both commands take the same options (lanes, methods, models, limits,
executor, output), defined once in :data:`_SHARED`; each adds the values it
sweeps and the one it holds fixed.
"""

from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Callable, Sequence

import typer

from ..errors import InvalidInput
from . import base
from .base import (JOBS, LANES, MC_SAMPLES, P_EPS, SIGMA, TIME_LIMIT, CoverChoice, ExecutorChoice, OutputDir, Range,
                   ZonesChoice, bench_app, console, exit_code_of, handle_errors, path_option)

if TYPE_CHECKING:
    from ..experiments import Instance


@dataclass(frozen=True)
class SweepOptions:
    """What ``bench noise`` and ``bench threshold`` share, as given on the command line."""

    n: str
    methods: str
    zones: ZonesChoice
    cover: CoverChoice
    time_limit: float
    jobs: int | None
    mc: int
    resume: bool
    executor: ExecutorChoice
    scheduler: str | None
    out_dir: Path


# each shared option's command-line form and default, in --help order (and
# in SweepOptions' field order)
_SHARED: dict[str, tuple[Any, Any]] = {
    "n": (Annotated[str, typer.Option("--n", help=f"Lanes per direction (2n robots), each {LANES}, separated by commas.")],
          "2,4,6"),
    "methods": (Annotated[str, typer.Option(help="Methods separated by commas: prior, pcbs.")], "prior,pcbs"),
    "zones": (Annotated[ZonesChoice, typer.Option(help="Conflict zone model.")], ZonesChoice.paper),
    "cover": (Annotated[CoverChoice, typer.Option(help="Cover of probabilistic regions.")], CoverChoice.safe),
    "time_limit": (Annotated[float, typer.Option(help=f"Seconds per instance, {TIME_LIMIT}."), TIME_LIMIT], 60.0),
    "jobs": (Annotated[int | None, typer.Option(help=f"Worker processes, {JOBS} (default: the number of cores).",
                                                show_default=False), JOBS], None),
    "mc": (Annotated[int, typer.Option(help=f"Monte Carlo samples per solved instance, {MC_SAMPLES} (0: off)."),
                     MC_SAMPLES], 0),
    "resume": (Annotated[bool, typer.Option("--resume", help="Keep the rows already in the CSV and skip them.")],
               False),
    "executor": (Annotated[ExecutorChoice, typer.Option(help="Run on local processes or on a Dask cluster.")],
                 ExecutorChoice.process),
    "scheduler": (Annotated[str | None, typer.Option(help="Dask scheduler address (implies --executor dask).",
                                                     show_default=False)], None),
    "out_dir": (Annotated[Path, path_option("-o", "--out", help="Directory for the CSV and the figure."), OutputDir()],
                Path("pvtplan-bench")),
}


def _sweep_command(name: str) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """Register ``bench NAME`` with the shared options followed by the
    function's own; the function's first parameter receives the shared ones
    as a :class:`SweepOptions`."""

    def register(func: Callable[..., None]) -> Callable[..., None]:
        own = list(inspect.signature(func, eval_str=True).parameters.values())[1:]
        shared = [inspect.Parameter(key, inspect.Parameter.KEYWORD_ONLY, annotation=annotation, default=default)
                  for key, (annotation, default) in _SHARED.items()]
        signature = inspect.Signature([*shared, *(p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own)])

        @functools.wraps(func)
        def command(**kwargs: Any) -> None:
            options = SweepOptions(**{key: kwargs.pop(key) for key in _SHARED})
            func(options, **kwargs)

        # Typer reads the options from the signature: this one, not func's
        del command.__wrapped__
        command.__signature__ = signature  # type: ignore[attr-defined]
        command.__annotations__ = {p.name: p.annotation for p in signature.parameters.values()}
        bench_app.command(name)(handle_errors(command))
        return func

    return register


def _numbers(option: str, text: str, kind: Callable[[str], Any], allowed: Range) -> list[Any]:
    """The values of a comma-separated option, each checked against ``allowed``."""
    parts = [part.strip() for part in text.split(",")]
    if not any(parts):
        raise InvalidInput(f"{option} must list values separated by commas, got {text!r}")
    out = []
    for part in parts:
        if not part:
            raise InvalidInput(f"{option}: an empty value in {text!r}")
        try:
            value = kind(part)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise InvalidInput(f"{option}: {part!r} is not {what}") from None
        if not allowed.contains(value):
            raise InvalidInput(f"{option} values must be {allowed}, got {part}")
        out.append(value)
    return out


_NOISE_SIGMAS = ",".join(f"{0.1 * k:.1f}" for k in range(1, 10))
_THRESHOLDS = "1e-4,1e-3,1e-2,1e-1"


@_sweep_command("noise")
def bench_noise_cmd(
    options: SweepOptions,
    sigmas: Annotated[str, typer.Option(help=f"Noise intensities to sweep, each {SIGMA}, separated by commas.")] = _NOISE_SIGMAS,
    p_eps: Annotated[float, typer.Option("--p-eps", help=f"Per-instant conflict bound, fixed, {P_EPS}."), P_EPS] = 0.01,
) -> None:
    """The paper's Fig. 7: sweep the noise sigma at a fixed p_eps; writes DIR/noise.csv and DIR/noise.png."""
    _bench("noise", _numbers("--sigmas", sigmas, float, SIGMA), p_eps, options)


@_sweep_command("threshold")
def bench_threshold_cmd(
    options: SweepOptions,
    p_eps_values: Annotated[str, typer.Option("--p-eps-values", help=f"Conflict bounds to sweep, each {P_EPS}, separated by commas.")] = _THRESHOLDS,
    sigma: Annotated[float, typer.Option(help=f"Noise intensity, fixed, {SIGMA}."), SIGMA] = 0.3,
) -> None:
    """The paper's Fig. 8: sweep p_eps at a fixed sigma; writes DIR/threshold.csv and DIR/threshold.png."""
    _bench("threshold", _numbers("--p-eps-values", p_eps_values, float, P_EPS), sigma, options)


def _bench(kind: str, swept_values: list[float], fixed: float, opts: SweepOptions) -> None:
    import os
    import time

    from rich.markup import escape

    from ..experiments import noise_sweep, threshold_sweep
    from ..io import save_figure
    from ..plot import plot_sweep
    from .render import bench_table, plural

    ns = _numbers("--n", opts.n, int, LANES)
    method_list = [m.strip() for m in opts.methods.split(",") if m.strip()]
    if not method_list:
        raise InvalidInput("--methods must list prior and/or pcbs, separated by commas")
    workers = opts.jobs if opts.jobs is not None else max(1, os.cpu_count() or 1)
    executor = "dask" if opts.scheduler is not None else opts.executor.value
    if executor == "dask" and opts.scheduler is None:
        raise InvalidInput("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    common: dict[str, Any] = {"ns": ns, "methods": method_list, "zones": opts.zones.value,
                              "cover": opts.cover.value, "time_limit": opts.time_limit, "mc": opts.mc}
    if kind == "noise":
        instances = noise_sweep(sigmas=swept_values, p_eps=fixed, **common)
        swept = "sigma"
    else:
        instances = threshold_sweep(p_epss=swept_values, sigma=fixed, **common)
        swept = "p_eps"

    csv_path, png_path = opts.out_dir / f"{kind}.csv", opts.out_dir / f"{kind}.png"
    base.output("the CSV", csv_path)
    base.output("the figure", png_path)
    opts.out_dir.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    rows = _run_with_progress(instances, csv_path, kind, swept, workers, executor, opts)
    drawn = plot_sweep(rows, swept)
    save_figure(drawn.figure, png_path)
    base.wrote(png_path)
    out = console()
    out.print(f"{kind} sweep, makespan (s) by {swept}:")
    out.print(bench_table(swept, rows))
    statuses = [str(r.get("status")) for r in rows]
    counts = ", ".join(f"{statuses.count(s)} {s}" for s in ("solved", "infeasible", "limit") if s in statuses)
    where = (plural(workers, "local process", "local processes") if executor == "process"
             else f"dask at {opts.scheduler}")
    unsolved = drawn.infeasible + drawn.limit
    out.print(f"{plural(len(rows), 'instance')} ({counts}) in {time.perf_counter() - began:.1f} s on {escape(where)}"
              + (f"; the {unsolved} without a solution are marked in the figure" if unsolved else ""),
              soft_wrap=True)
    out.print(f"wrote {escape(str(csv_path))}", soft_wrap=True)
    out.print(f"wrote {escape(str(png_path))}", soft_wrap=True)


def _run_with_progress(
    instances: Sequence[Instance], csv_path: Path, kind: str, swept: str, workers: int, executor: str,
    opts: SweepOptions,
) -> list[dict[str, Any]]:
    """Run the sweep under a progress bar on stderr; Ctrl-C keeps the finished rows (exit 130)."""
    from rich.markup import escape
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                               TimeRemainingColumn)

    from ..experiments import read_rows, run_sweep
    from .render import plural

    with Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TimeRemainingColumn(), console=console(stderr=True),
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
            return run_sweep(instances, csv_path, jobs=workers, executor=executor, scheduler=opts.scheduler,
                             resume=opts.resume, progress=on_progress)
        except KeyboardInterrupt as exc:
            progress.stop()
            kept = len(read_rows(csv_path)) if csv_path.exists() else 0
            typer.echo(f"pvtplan: interrupted; {plural(kept, 'finished row')} in {csv_path} "
                       "(rerun with --resume to go on)", err=True)
            raise typer.Exit(exit_code_of(exc)) from None
        except (OSError, TimeoutError) as exc:
            if executor != "dask":
                raise
            raise InvalidInput(f"cannot use the dask scheduler {opts.scheduler!r}: {exc}") from None
