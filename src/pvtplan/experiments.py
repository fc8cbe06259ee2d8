"""Parameter sweeps over the paper's grid experiment (its Fig. 7 and Fig. 8).

A sweep is a list of :class:`Instance` (one grid scenario, one method); each
runs in a worker process (or on a Dask cluster) and gives one CSV row. Rows
are written as they finish, atomically and in a fixed order, so an
interrupted sweep keeps what it finished and ``resume`` skips it; a resumed
sweep gives the same rows as an uninterrupted one (up to compute times).
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

from .errors import InvalidInput

log = logging.getLogger(__name__)

NOISE_SIGMAS: tuple[float, ...] = tuple(round(0.1 * k, 1) for k in range(1, 10))
THRESHOLD_P_EPS: tuple[float, ...] = (1e-4, 1e-3, 1e-2, 1e-1)

COLUMNS: tuple[str, ...] = (
    "n", "robots", "sigma", "p_eps", "method", "zones", "cover", "status", "makespan",
    "sum_of_arrival_times", "compute_time_s", "nodes", "low_level_calls",
    "conflicts_remaining", "analytic_worst", "mc_samples", "mc_worst_freq", "mc_worst_ci_hi",
    "mc_at_analytic_peak", "mc_at_analytic_peak_ci_lo", "mc_at_analytic_peak_ci_hi", "mc_violation",
    "mc_p_any", "mc_fleet_p_any", "reason",
)
#: columns that are measurements of the machine, not of the plan
TIMING_COLUMNS: frozenset[str] = frozenset({"compute_time_s"})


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
        """Identity of the instance in a CSV (everything that changes the result)."""
        return (str(self.n), _fmt(self.sigma), _fmt(self.p_eps), self.method, self.zones, self.cover)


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
        "status": result.status,
        "makespan": "" if result.makespan is None else f"{result.makespan:.6f}",
        "sum_of_arrival_times": "" if result.sum_of_arrival_times is None
        else f"{result.sum_of_arrival_times:.6f}",
        "compute_time_s": f"{result.compute_time_s:.4f}",
        "nodes": stats.get("nodes_expanded", ""),
        "low_level_calls": stats.get("low_level_calls", ""),
        "conflicts_remaining": stats.get("conflicts_remaining", ""),
        "analytic_worst": "", "mc_samples": "", "mc_worst_freq": "", "mc_worst_ci_hi": "",
        "mc_at_analytic_peak": "", "mc_at_analytic_peak_ci_lo": "", "mc_at_analytic_peak_ci_hi": "",
        "mc_violation": "", "mc_p_any": "", "mc_fleet_p_any": "",
        "reason": result.reason,
    }
    if result.solved:
        from .coordinate.domain import RiskDomain
        from .geometry import scenario_zones

        domain = RiskDomain(scenario, scenario_zones(scenario))
        row["analytic_worst"] = f"{domain.worst_peak(result.trajectories):.6g}"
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
            row["mc_p_any"] = f"{max(r.p_any for r in rep.pairs):.6g}"
        else:
            for col in ("mc_worst_freq", "mc_worst_ci_hi", "mc_at_analytic_peak", "mc_p_any"):
                row[col] = "0"
        row["mc_violation"] = str(bool(rep.violation)).lower()
        row["mc_samples"] = inst.mc
        row["mc_fleet_p_any"] = f"{rep.fleet_p_any:.6g}"
    return row


def _row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return (str(row["n"]), str(row["sigma"]), str(row["p_eps"]), str(row["method"]),
            str(row["zones"]), str(row["cover"]))


def read_rows(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep CSV (empty if the file does not exist)."""
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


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


def _local_results(todo: Sequence[Instance], jobs: int) -> Iterator[dict[str, Any]]:
    if jobs <= 1:
        for inst in todo:
            yield run_instance(inst)
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures: list[Future[dict[str, Any]]] = [pool.submit(run_instance, i) for i in todo]
        for fut in as_completed(futures):
            yield fut.result()


def _dask_results(todo: Sequence[Instance], scheduler: str | Any) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise InvalidInput("the dask executor needs the optional extra: pip install 'pvtplan[dask]'") from exc
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)  # type: ignore[no-untyped-call]
    try:
        futures = [client.submit(run_instance, inst, pure=False) for inst in todo]
        for fut in dask_completed(futures):  # type: ignore[no-untyped-call]
            yield fut.result()
    finally:
        if client is not scheduler:
            client.close()  # type: ignore[no-untyped-call]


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
        (rows of instances not in this sweep are kept in the file too).
    progress: called as ``progress(done, total, row)`` (row None at the start).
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
        for r in read_rows(path):
            (rows if _row_key(r) in wanted else foreign).append(r)
    elif path.exists():
        log.info("overwriting %s", path)
    done_keys = {_row_key(r) for r in rows}
    todo = [i for i in instances if i.key() not in done_keys]
    total = len(instances)
    if progress:
        progress(len(rows), total, None)
    results = _dask_results(todo, scheduler) if executor == "dask" else _local_results(todo, jobs)
    for row in results:
        rows.append(row)
        write_rows(path, rows + foreign, order)
        if progress:
            progress(len(rows), total, row)
    write_rows(path, rows + foreign, order)
    return _in_order(rows, order)


def _in_order(rows: Iterable[dict[str, Any]], order: Sequence[tuple[str, ...]]) -> list[dict[str, Any]]:
    rank = {k: i for i, k in enumerate(order)}
    return sorted(rows, key=lambda r: rank.get(_row_key(r), len(rank)))

