"""Parameter sweeps over the paper's grid experiment (its Fig. 7 and Fig. 8).

A sweep is a list of :class:`Instance` (one grid scenario, one method); each
runs in a worker process (or on a Dask cluster) and gives one CSV row. Rows
are written as they finish, atomically and in a fixed order, so an
interrupted sweep keeps what it finished and ``resume`` skips it; a resumed
sweep gives the same rows as an uninterrupted one (up to compute times).

An interrupt (KeyboardInterrupt, or any exception) stops the sweep at once:
queued instances are cancelled, local worker processes are terminated, and
every row that had finished is in the file. Dask workers must run the same
pvtplan version as the client; a scheduler without workers is waited for,
with a warning in the log.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
import signal
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from .errors import InvalidInput

log = logging.getLogger(__name__)

NOISE_SIGMAS: tuple[float, ...] = tuple(round(0.1 * k, 1) for k in range(1, 10))
THRESHOLD_P_EPS: tuple[float, ...] = (1e-4, 1e-3, 1e-2, 1e-1)

COLUMNS: tuple[str, ...] = (
    "n", "robots", "sigma", "p_eps", "method", "zones", "cover", "time_limit_s", "mc", "seed", "status", "makespan",
    "sum_of_arrival_times", "compute_time_s", "nodes", "low_level_calls",
    "conflicts_remaining", "analytic_worst", "whole_run_bound", "mc_samples", "mc_worst_freq", "mc_worst_ci_hi",
    "mc_at_analytic_peak", "mc_at_analytic_peak_ci_lo", "mc_at_analytic_peak_ci_hi", "mc_violation",
    "mc_p_any", "mc_fleet_p_any", "reason",
)
#: columns that are measurements of the machine, not of the plan
TIMING_COLUMNS: frozenset[str] = frozenset({"compute_time_s"})
#: the columns that identify an instance: every setting that changes its row
KEY_COLUMNS: tuple[str, ...] = ("n", "sigma", "p_eps", "method", "zones", "cover", "time_limit_s", "mc", "seed")
_STATUSES = ("solved", "infeasible", "limit")

#: seconds between two looks at the workers while waiting for results
_POLL_S = 0.2
#: seconds between two "waiting for a dask worker" warnings
_WAIT_REPORT_S = 30.0
#: seconds to connect to a dask scheduler
_CONNECT_S = 10.0


@dataclass(frozen=True)
class Instance:
    """One grid scenario solved by one method."""

    n: int
    sigma: float
    p_eps: float
    method: str
    zones: str = "paper"
    cover: str = "safe"
    time_limit: float = 60.0
    mc: int = 0
    seed: int = 0

    def key(self) -> tuple[str, ...]:
        """Identity of the instance in a CSV (everything that changes the result): :data:`KEY_COLUMNS`."""
        return (str(self.n), _fmt(self.sigma), _fmt(self.p_eps), self.method, self.zones, self.cover,
                _fmt(self.time_limit), str(self.mc), str(self.seed))


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _check(ns: Sequence[int], methods: Sequence[str], zones: str, cover: str) -> None:
    from .coordinate import METHODS
    from .model import COVERS, ZONE_MODELS

    for n in ns:
        if n < 1:
            raise InvalidInput(f"n must be >= 1, got {n}")
    for m in methods:
        if m not in METHODS or m == "independent":
            raise InvalidInput(f"method must be 'prior' or 'pcbs', got {m!r}")
    if zones not in ZONE_MODELS:
        raise InvalidInput(f"zones must be one of {ZONE_MODELS}, got {zones!r}")
    if cover not in COVERS:
        raise InvalidInput(f"cover must be one of {COVERS}, got {cover!r}")


def noise_sweep(ns: Sequence[int] = (2, 4, 6), sigmas: Sequence[float] = NOISE_SIGMAS,
                methods: Sequence[str] = ("prior", "pcbs"), p_eps: float = 0.01,
                zones: str = "paper", cover: str = "safe", time_limit: float = 60.0,
                mc: int = 0) -> list[Instance]:
    """The paper's Fig. 7: sigma swept at fixed p_eps."""
    _check(ns, methods, zones, cover)
    for s in sigmas:
        if not (math.isfinite(s) and s >= 0):
            raise InvalidInput(f"sigma must be >= 0, got {s}")
    return [Instance(n, s, p_eps, m, zones, cover, time_limit, mc)
            for n in ns for s in sigmas for m in methods]


def threshold_sweep(ns: Sequence[int] = (2, 4, 6), p_epss: Sequence[float] = THRESHOLD_P_EPS,
                    methods: Sequence[str] = ("prior", "pcbs"), sigma: float = 0.3,
                    zones: str = "paper", cover: str = "safe", time_limit: float = 60.0,
                    mc: int = 0) -> list[Instance]:
    """The paper's Fig. 8: p_eps swept at fixed sigma."""
    _check(ns, methods, zones, cover)
    if not (math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"sigma must be >= 0, got {sigma}")
    for p in p_epss:
        if not 0 < p < 1:
            raise InvalidInput(f"p_eps must be in (0, 1), got {p}")
    return [Instance(n, sigma, p, m, zones, cover, time_limit, mc)
            for n in ns for p in p_epss for m in methods]


_WARM = False


def _warm_up() -> None:
    """Plan a tiny scenario once per process, so that the first instance a
    worker runs does not time imports and first-call caches."""
    global _WARM
    if not _WARM:
        from .coordinate import plan
        from .scenarios import grid

        for method in ("prior", "pcbs"):
            plan(grid(1, sigma=0.1), method)
        _WARM = True


def run_instance(inst: Instance) -> dict[str, Any]:
    """Plan one instance (and Monte Carlo it when ``inst.mc`` > 0); one CSV row."""
    from .coordinate import plan
    from .scenarios import grid

    _warm_up()
    scenario = grid(inst.n, sigma=inst.sigma, p_eps=inst.p_eps,
                    zones=inst.zones, cover=inst.cover)  # type: ignore[arg-type]  # checked by _check
    result = plan(scenario, inst.method, time_limit=inst.time_limit)
    stats = result.stats
    row: dict[str, Any] = {
        "n": inst.n, "robots": len(scenario.robots), "sigma": _fmt(inst.sigma),
        "p_eps": _fmt(inst.p_eps), "method": inst.method, "zones": inst.zones, "cover": inst.cover,
        "time_limit_s": _fmt(inst.time_limit), "mc": inst.mc, "seed": inst.seed, "status": result.status,
        "makespan": "" if result.makespan is None else f"{result.makespan:.6f}",
        "sum_of_arrival_times": "" if result.sum_of_arrival_times is None
        else f"{result.sum_of_arrival_times:.6f}",
        "compute_time_s": f"{result.compute_time_s:.4f}",
        "nodes": stats.get("nodes_expanded", ""),
        "low_level_calls": stats.get("low_level_calls", ""),
        "conflicts_remaining": stats.get("conflicts_remaining", ""),
        "analytic_worst": "", "whole_run_bound": "", "mc_samples": "", "mc_worst_freq": "", "mc_worst_ci_hi": "",
        "mc_at_analytic_peak": "", "mc_at_analytic_peak_ci_lo": "", "mc_at_analytic_peak_ci_hi": "",
        "mc_violation": "", "mc_p_any": "", "mc_fleet_p_any": "",
        "reason": result.reason,
    }
    if result.solved:
        from .coordinate.domain import RiskDomain
        from .geometry import scenario_zones

        from .risk import fleet_whole_run

        zone_map = scenario_zones(scenario)
        domain = RiskDomain(scenario, zone_map)
        row["analytic_worst"] = f"{domain.worst_peak(result.trajectories):.6g}"
        # the certified bound of P(some pair conflicts at some time), docs/model.md 7
        row["whole_run_bound"] = f"{fleet_whole_run(scenario, result.trajectories, zone_map).bound:.6g}"
    if inst.mc > 0 and result.solved:
        from .simulate import simulate

        rep = simulate(scenario, result, samples=inst.mc, seed=inst.seed)
        zones = [z for r in rep.pairs for z in r.zones]
        if zones:
            top = max(zones, key=lambda z: z.peak_freq)
            row["mc_worst_freq"] = f"{top.peak_freq:.6g}"
            row["mc_worst_ci_hi"] = f"{top.ci_hi:.6g}"
            # the unbiased comparison with the analytic value: the frequency
            # at the instant where the analytic probability peaks (the largest
            # frequency over time is biased upwards by taking a maximum)
            crit = max(zones, key=lambda z: z.analytic_peak)
            row["mc_at_analytic_peak"] = f"{crit.freq_at_analytic_peak:.6g}"
            row["mc_at_analytic_peak_ci_lo"] = f"{crit.ci_at_analytic_peak[0]:.6g}"
            row["mc_at_analytic_peak_ci_hi"] = f"{crit.ci_at_analytic_peak[1]:.6g}"
            # whole-run frequencies: a conflict at some time, between the instants too (bridge-corrected)
            row["mc_p_any"] = f"{max(r.run_freq for r in rep.pairs):.6g}"
        else:
            for col in ("mc_worst_freq", "mc_worst_ci_hi", "mc_at_analytic_peak", "mc_p_any"):
                row[col] = "0"
        row["mc_violation"] = str(bool(rep.violation)).lower()
        row["mc_samples"] = inst.mc
        row["mc_fleet_p_any"] = f"{rep.fleet_run_freq:.6g}"
    return row


def _row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return tuple(str(row[c]) for c in KEY_COLUMNS)


def read_rows(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep CSV as they are (empty if the file does not exist); see
    :func:`finished_rows` for the rows a resumed sweep can trust."""
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _valid(row: dict[str, str]) -> bool:
    """Whether a CSV row is a whole row this module wrote: a truncated or edited one is not."""

    def number(col: str, kind: Callable[[str], Any] = float) -> Any:
        value = kind(row[col])
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(col)
        return value

    try:
        ok = (number("n", int) >= 1 and number("sigma") >= 0 and 0 < number("p_eps") < 1
              and number("time_limit_s") > 0 and number("mc", int) >= 0 and number("seed", int) >= 0
              and number("robots", int) >= 1 and row["method"] in ("prior", "pcbs") and row["status"] in _STATUSES)
        if ok and row["status"] == "solved":
            ok = number("makespan") > 0 and number("compute_time_s") >= 0
        if ok and row["mc"] != "0" and row["status"] == "solved":
            number("mc_fleet_p_any")  # the last value an MC row writes
        return ok
    except (KeyError, TypeError, ValueError):
        return False


def finished_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a sweep CSV that a resumed sweep keeps (empty if the file does not exist).

    The header must name every column of :data:`KEY_COLUMNS` (InvalidInput
    otherwise: the file is not a sweep CSV of this version). Rows that are
    malformed, truncated (the last line without its end) or repeated are
    dropped, with a warning, so that their instances run again.
    """
    if not path.exists():
        return []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InvalidInput(f"{path}: cannot resume: not a sweep CSV (not UTF-8 text)") from None
    if not text.strip():
        return []
    try:
        records = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InvalidInput(f"{path}: cannot resume: not a sweep CSV ({exc})") from None
    header, body = records[0], records[1:]
    missing = [c for c in KEY_COLUMNS if c not in header]
    if missing:
        raise InvalidInput(
            f"{path}: cannot resume: the header lacks the column{'s' if len(missing) > 1 else ''} "
            f"{', '.join(missing)} (not a sweep CSV of this pvtplan version; move it away, or run without "
            "--resume to replace it)")
    if not text.endswith(("\n", "\r")) and body:
        body = body[:-1]  # the writer ends every row: this one was cut short
    rows: list[dict[str, str]] = []
    seen: set[tuple[str, ...]] = set()
    for record in body:
        if len(record) != len(header):
            continue
        row = dict(zip(header, record))
        if _valid(row) and _row_key(row) not in seen:
            seen.add(_row_key(row))
            rows.append(row)
    dropped = len(records) - 1 - len(rows)
    if dropped:
        log.warning("%s: dropped %d malformed, truncated or repeated row%s; %s run again", path, dropped,
                    "" if dropped == 1 else "s", "it will" if dropped == 1 else "they will")
    return rows


def write_rows(path: Path, rows: Iterable[dict[str, Any]], order: Sequence[tuple[str, ...]]) -> None:
    """Write ``rows`` atomically, in the order of the instance keys ``order``."""
    from .io import atomic_write_text

    ordered = _in_order(rows, order)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for r in ordered:
        writer.writerow({c: r.get(c, "") for c in COLUMNS})
    atomic_write_text(path, buf.getvalue())


#: where a runner hands each finished row: ``sink(row, report)``; report is
#: False for rows collected while stopping (no progress call then)
Sink = Callable[[dict[str, Any], bool], None]


def _worker_init() -> None:
    """Set up a local worker process: the parent alone answers Ctrl-C (it stops the
    workers), a worker dies with its parent, and warnings go to the log, one line each."""
    import warnings

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a forked worker inherits the CLI's handlers, which turn SIGTERM into an
    # exception the pool would report instead of dying: the parent's terminate() must end it
    for name in ("SIGTERM", "SIGHUP", "SIGALRM"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes

        try:  # prctl(PR_SET_PDEATHSIG, SIGTERM): even a parent killed with SIGKILL leaves no worker
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass

    def to_log(message: Warning | str, category: type[Warning], filename: str, lineno: int,
               file: Any = None, line: str | None = None) -> None:
        text = str(message).strip().splitlines()
        log.warning("%s: %s", category.__name__, text[0] if text else "")

    warnings.showwarning = to_log


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel the pool's queued instances and terminate its workers now, whatever they run."""
    stop = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if callable(stop):
        pool.shutdown(wait=False, cancel_futures=True)
        stop()
        return
    # Before 3.14 there is no public way to stop a running worker: _processes
    # is the pool's own map, taken before shutdown() drops it. Shutting down
    # first lets the pool cancel its queued futures itself (cancelling them
    # from here races with its own clean-up when it sees the workers die).
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(timeout=2.0)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=2.0)


def _run_local(todo: Sequence[Instance], jobs: int, sink: Sink) -> None:
    if jobs <= 1 or len(todo) <= 1:
        for inst in todo:
            sink(run_instance(inst), True)
        return
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), initializer=_worker_init)
    futures: list[Future[dict[str, Any]]] = []
    delivered: set[Future[dict[str, Any]]] = set()
    try:
        futures = [pool.submit(run_instance, inst) for inst in todo]
        pending = set(futures)
        while pending:
            # a timeout, so that a signal is answered at once however long an instance runs
            done, pending = wait(pending, timeout=_POLL_S, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=futures.index):
                row = fut.result()
                delivered.add(fut)
                sink(row, True)
    except BaseException:
        _stop_workers(pool)
        _keep_finished(futures, delivered, sink)
        raise
    pool.shutdown(wait=True)


def _keep_finished(futures: Sequence[Any], delivered: set[Any], sink: Sink) -> None:
    """Hand over the rows that finished but were not collected yet (stopping a sweep keeps them)."""
    for fut in futures:
        if fut in delivered or not fut.done() or fut.cancelled():
            continue
        try:
            row = fut.result(timeout=0) if isinstance(fut, Future) else fut.result()
        except BaseException:  # noqa: BLE001 - a failed or cancelled instance has no row to keep
            continue
        if isinstance(row, dict) and _WORKER_ERROR not in row:
            sink(row, False)


_WORKER_ERROR = "_pvtplan_worker_error"


def _version_probe() -> Callable[[], str]:
    """A function that tells the pvtplan version of the process it runs in. It is
    defined inside this function so that it is pickled by value: a worker with
    another pvtplan (or none) still runs it."""

    def probe() -> str:
        try:
            import pvtplan
        except ImportError:
            return "none (pvtplan is not installed)"
        return str(getattr(pvtplan, "__version__", "unknown"))

    return probe


def _checked_task(version: str) -> Callable[[Instance], dict[str, Any]]:
    """The dask task: run an instance after checking the worker's pvtplan version
    (a worker that joins after the first check is checked too). Pickled by value."""

    def task(inst: Instance) -> dict[str, Any]:
        import pvtplan

        theirs = str(getattr(pvtplan, "__version__", "unknown"))
        if theirs != version:
            return {_WORKER_ERROR: f"a dask worker runs pvtplan {theirs}, this client pvtplan {version}"}
        from pvtplan.experiments import run_instance as run

        return run(inst)

    return task


def _check_versions(client: Any) -> None:
    from . import __version__

    found = client.run(_version_probe())
    wrong = {addr: v for addr, v in found.items() if v != __version__}
    if wrong:
        addr, version = sorted(wrong.items())[0]
        others = f" (and {len(wrong) - 1} more)" if len(wrong) > 1 else ""
        raise InvalidInput(f"dask worker {addr}{others} runs pvtplan {version}, this client pvtplan "
                           f"{__version__}: install the same version on every worker")


def _dask_results(todo: Sequence[Instance], scheduler: str | Any, sink: Sink) -> None:
    try:
        from distributed import Client
        from distributed import wait as dask_wait
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise InvalidInput("the dask executor needs the optional extra: pip install 'pvtplan[dask]'") from exc
    from . import __version__

    own = not isinstance(scheduler, Client)
    try:
        client: Any = Client(scheduler, timeout=_CONNECT_S) if own else scheduler  # type: ignore[no-untyped-call]
    except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address at all
        raise InvalidInput(f"cannot use the dask scheduler {scheduler!r}: {exc}") from None
    where = scheduler if own else client.scheduler.address
    futures: list[Any] = []
    delivered: set[Any] = set()
    last_report = -math.inf

    def no_workers() -> bool:
        nonlocal last_report
        if client.nthreads():
            return False
        if time.monotonic() - last_report >= _WAIT_REPORT_S:
            log.warning("no dask worker is connected to the scheduler at %s; waiting for one (Ctrl-C to stop)",
                        where)
            last_report = time.monotonic()
        return True

    try:
        while no_workers():
            time.sleep(_POLL_S)
        _check_versions(client)
        task = _checked_task(__version__)
        futures = [client.submit(task, inst, pure=False) for inst in todo]
        pending = set(futures)
        while pending:
            try:
                done, pending = dask_wait(pending, timeout=_POLL_S,  # type: ignore[no-untyped-call]
                                          return_when="FIRST_COMPLETED")
            except TimeoutError:
                no_workers()
                continue
            for fut in sorted(done, key=futures.index):
                row = fut.result()
                delivered.add(fut)
                if _WORKER_ERROR in row:
                    raise InvalidInput(f"{row[_WORKER_ERROR]}: install the same version on every worker")
                sink(row, True)
    except BaseException:
        if futures:
            client.cancel(futures)
        _keep_finished(futures, delivered, sink)
        raise
    finally:
        if own:
            client.close()


def run_sweep(
    instances: Sequence[Instance],
    csv_path: str | os.PathLike[str],
    *,
    jobs: int = 1,
    executor: str = "process",
    scheduler: str | Any = None,
    resume: bool = False,
    progress: Callable[[int, int, dict[str, Any] | None], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``instances`` and write their rows to ``csv_path`` as they finish.

    jobs: worker processes for the local executor (1: in this process).
    executor: ``process`` (local cores) or ``dask`` (an existing cluster at
        ``scheduler``, an address or a ``distributed.Client``).
    resume: keep the rows already in ``csv_path`` and skip their instances
        (matched on every column of :data:`KEY_COLUMNS`; rows of instances
        not in this sweep are kept in the file too; malformed or truncated
        rows are dropped and run again, see :func:`finished_rows`).
    progress: called as ``progress(done, total, row)`` (row None at the start).

    Any exception, KeyboardInterrupt included, stops the sweep at once and
    leaves every finished row in the file.
    """
    if executor not in ("process", "dask"):
        raise InvalidInput(f"executor must be 'process' or 'dask', got {executor!r}")
    if executor == "dask" and scheduler is None:
        raise InvalidInput("the dask executor needs --scheduler ADDRESS")
    if jobs < 1:
        raise InvalidInput(f"jobs must be >= 1, got {jobs}")
    path = Path(csv_path)
    order = [i.key() for i in instances]
    wanted = set(order)
    rows: list[dict[str, Any]] = []
    # rows of other settings already in the file are kept when resuming, so a
    # resumed run with different options adds to the file instead of erasing it
    foreign: list[dict[str, Any]] = []
    if resume:
        for r in finished_rows(path):
            (rows if _row_key(r) in wanted else foreign).append(r)
    elif path.exists():
        log.info("overwriting %s", path)
    done_keys = {_row_key(r) for r in rows}
    todo = [i for i in instances if i.key() not in done_keys]
    total = len(instances)
    if progress:
        progress(len(rows), total, None)

    def sink(row: dict[str, Any], report: bool) -> None:
        rows.append(row)
        write_rows(path, rows + foreign, order)
        if report and progress:
            progress(len(rows), total, row)

    try:
        if executor == "dask":
            _dask_results(todo, scheduler, sink)
        else:
            _run_local(todo, jobs, sink)
    finally:
        # also when stopped: a row whose own write was interrupted is written now
        write_rows(path, rows + foreign, order)
    return _in_order(rows, order)


def _in_order(rows: Iterable[dict[str, Any]], order: Sequence[tuple[str, ...]]) -> list[dict[str, Any]]:
    rank = {k: i for i, k in enumerate(order)}
    return sorted(rows, key=lambda r: rank.get(_row_key(r), len(rank)))

