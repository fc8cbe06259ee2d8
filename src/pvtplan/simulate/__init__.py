"""Monte Carlo execution of a plan, and its safety statistics.

Each sample executes the plan under the model of docs/model.md (sections
2-4): robot i is at X_i(t) = p_i(t) + sigma_i W_i(tau_i(t)) while it exists,
with W_i independent standard Brownian motions and tau_i its noise clock
(``time``: clamp(t, t_start, arrival) - t_start; ``distance``: p_i(t)); a
``present`` robot stands at p = 0 without drift before its start, one that
``stay``s stands at p = L after its arrival with the drift it arrived with,
an ``absent`` or ``leave`` robot does not exist then and cannot conflict.
Brownian paths are exact at the instants of a time grid: cumulative sums of
N(0, sigma_i^2 delta tau) increments, which are zero while the clock stands
still (a ``distance`` robot waiting, every robot parked); nothing is drawn at
instants where a robot does not exist. A pair conflicts at an instant when,
at one of its zones, a is strictly inside zone_a and b strictly inside zone_b
(and, for a zone with a headway band, |X_b - X_a - offset| < half); a robot
without drift at that instant is inside (lo, hi) when lo + DET_TOL < p <
hi - DET_TOL, DET_TOL = 1e-6 m from :mod:`pvtplan.tolerances`, as in
:mod:`pvtplan.verify`.

The report gives, per pair, the largest per-instant conflict frequency over
the grid with its Wilson confidence interval, the analytic per-instant peak
(computed independently of the planner by :func:`pvtplan.verify.analytic_pair_peak`),
the frequency at the analytic peak instant, and the probability of any
conflict observed on the grid; for the fleet, the probability that any pair
conflicts.

Time grid. Instants are placed only where something can happen: per zone,
inside every elementary interval between its events (segment breakpoints,
starts, arrivals, crossings of the zone's ends and centre) in which both
robots exist and are within reach of it (8 drift standard deviations), a
regular step ``dt`` (default 0.02 s), at most
:data:`~.sampling.MAX_PER_INTERVAL` instants and at least the midpoint (so a
short noiseless overlap is never stepped over), a few instants near both
ends, and the events themselves; one instant where nothing moves and no clock
runs (both waiting, both parked: each sample's state is constant there);
plus every analytic peak instant, so the frequency there is an unbiased
estimate of the analytic peak. The grid's size therefore depends on the
number of zone crossings, not on the length of time: long waits, late starts
and far-future tails cost nothing. "Any conflict" is observed at the grid
instants only, so it is a slight under-estimate that tends to the continuous
value as dt -> 0.

Random numbers and chunking. Samples are cut into fixed blocks of 100
(:data:`BLOCK`); block b of robot i draws its increments from its own stream,
``SeedSequence(entropy, spawn_key=(b, i))``, always the same count. A chunk is
a whole number of blocks, so the draws of every sample, and hence every count
in the report, do not depend on ``chunk``; and a robot's noise does not depend
on the other robots. Memory is O(chunk x grid instants) whatever ``samples``
is.

Violation. ``violation`` is True when some zone's per-instant frequency is
above p_eps with 95 % confidence *simultaneously over every instant and zone
tested* (Wilson lower bound at level 0.05/m, Bonferroni over the m tested
(zone, instant) cells). The rows also give the plain pointwise 95 % interval
at their peak; testing that pointwise bound at the maximum over thousands of
instants would flag, far more often than 5 % of the time, a plan whose peak
sits exactly at p_eps, as an optimal plan's does.

Layout: :mod:`.sampling` (grid, zone jobs, draws and tally), :mod:`.results`
(the report types and :func:`wilson`); this module checks the arguments,
runs the steps and builds the report.
"""

from __future__ import annotations

import logging
import math
from typing import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri

from ..errors import InvalidInput, InvalidPlan
from ..model import ConflictZone, Interval, Plan, Scenario, Trajectory
from ..tolerances import DET_TOL
from ..verify import Peak, analytic_pair_peak, zone_band, zones_list
from ..verify.wholerun import zone_run
from .results import CONFIDENCE, PairStats, SimulationReport, ZoneStats, wilson
from .sampling import (
    BLOCK,
    MAX_PER_INTERVAL,
    Fleet,
    Grid,
    Tally,
    ZoneJob,
    noise_columns,
    sample_chunks,
    tested_cells,
    time_grid,
    zone_jobs,
)

__all__ = [
    "BLOCK",
    "CONFIDENCE",
    "DEFAULT_DT",
    "MAX_PER_INTERVAL",
    "PairStats",
    "SimulationReport",
    "ZoneStats",
    "simulate",
    "wilson",
]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
Zones = Mapping[tuple[str, str], Sequence[ConflictZone]]
Seed = int | np.random.Generator | np.random.SeedSequence

#: Default grid step, s: a 2 m zone crossed at 3 m/s spans about 35 steps.
DEFAULT_DT = 0.02


# --------------------------------------------------------------------------- entry point


def simulate(
    scenario: Scenario,
    plan: Plan,
    samples: int = 10000,
    seed: Seed = 0,
    dt: float | None = None,
    chunk: int = 2000,
    zones: Zones | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimulationReport:
    """Execute ``plan`` ``samples`` times under the scenario's noise and report conflicts.

    scenario: fleet (sigma, noise clock, presence per robot) and safety (p_eps).
    plan: must hold a trajectory for every robot of the scenario (else InvalidPlan).
    samples: number of executions (default 10000).
    seed: int >= 0, SeedSequence or numpy Generator (one draw of it seeds everything).
    dt: regular grid step inside zone crossings, s (default 0.02); see the module docstring.
    chunk: samples processed at once (default 2000): rounded up to whole blocks of
        100 and lowered if its working set would pass ~32 MB; results do not depend on it.
    zones: conflict zones per pair; None asks ``pvtplan.geometry.scenario_zones``.
    progress: called as progress(done, samples) after each chunk.
    """
    samples, step = _check_arguments(samples, chunk, dt)
    entropy = _entropy(seed)
    fleet = Fleet.of(scenario, _trajectories(scenario, plan))
    zone_list = zones_list(scenario, zones)
    analytic = [_analytic_peak(fleet, z) for _key, _k, z in zone_list]
    grid = time_grid(fleet, step, zone_list, analytic)
    jobs = zone_jobs(fleet, grid, zone_list, analytic)
    noise = noise_columns(fleet, grid, jobs)
    tally = sample_chunks(fleet, grid, jobs, noise, samples, chunk, entropy, progress)
    bounds = [_run_bound(fleet, z) for _key, _k, z in zone_list]
    safety = scenario.safety
    return _report(jobs, tally, grid.times, samples, step, _window(fleet, grid, jobs), safety.p_eps, bounds,
                   safety.fleet_budget if safety.whole_run else None)


def _run_bound(fleet: Fleet, z: ConflictZone) -> float:
    """The zone's whole-run bound (pvtplan.verify's, independent of the planner)."""
    a, b = fleet.tracks[fleet.index[z.a]], fleet.tracks[fleet.index[z.b]]
    return zone_run(a, z.zone_a, b, z.zone_b, zone_band(z), DET_TOL).value


def _analytic_peak(fleet: Fleet, z: ConflictZone) -> Peak:
    """The zone's analytic per-instant peak and its instant (pvtplan.verify's, independent of the planner)."""
    a, b = fleet.tracks[fleet.index[z.a]], fleet.tracks[fleet.index[z.b]]
    return analytic_pair_peak(a, z.zone_a, b, z.zone_b, zone_band(z), DET_TOL)


def _window(fleet: Fleet, grid: Grid, jobs: Sequence[ZoneJob]) -> Interval:
    """(first, last) instant tested at some zone; the plan's span from the
    earliest start to the last arrival when no zone is ever within reach."""
    tested = [j.cols for j in jobs if j.cols.size]
    if tested:
        cols = np.concatenate(tested)
        return (float(grid.times[cols.min()]), float(grid.times[cols.max()]))
    return (min(t.traj.t_start for t in fleet.tracks), max(t.traj.arrival_time for t in fleet.tracks))


# --------------------------------------------------------------------------- set-up


def _entropy(seed: Seed) -> int | Sequence[int]:
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63))
    if isinstance(seed, np.random.SeedSequence):
        ent = seed.entropy
        if ent is None:
            raise InvalidInput("seed: a SeedSequence needs entropy")
        return ent
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise InvalidInput(f"seed must be >= 0, got {seed}")
        return int(seed)
    raise InvalidInput(f"seed must be an int or a numpy Generator, got {type(seed).__name__}")


def _trajectories(scenario: Scenario, plan: Plan) -> dict[str, Trajectory]:
    if not plan.trajectories:
        why = f" ({plan.reason})" if plan.reason else ""
        raise InvalidPlan(f"plan status is {plan.status!r}{why} and it has no trajectories to simulate")
    for rid in plan.trajectories:
        if rid not in scenario.ids:
            raise InvalidPlan(f"plan has a trajectory for robot {rid!r}, which is not in the scenario")
    for rid in scenario.ids:
        if rid not in plan.trajectories:
            raise InvalidPlan(f"robot {rid!r}: the plan has no trajectory for it")
    return dict(plan.trajectories)


def _check_arguments(samples: int, chunk: int, dt: float | None) -> tuple[int, float]:
    """The sample count and the grid step, once both are known to be usable."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InvalidInput(f"samples must be an int >= 1, got {samples!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InvalidInput(f"chunk must be an int >= 1, got {chunk!r}")
    step = DEFAULT_DT if dt is None else float(dt)
    if not (step > 0 and math.isfinite(step)):
        raise InvalidInput(f"dt must be finite and > 0, got {dt}")
    return int(samples), step


# --------------------------------------------------------------------------- report


def _report(
    jobs: Sequence[ZoneJob],
    tally: Tally,
    times: FloatArray,
    samples: int,
    step: float,
    window: Interval,
    p_eps: float,
    bounds: Sequence[float],
    p_fleet: float | None,
) -> SimulationReport:
    """Frequencies, Wilson intervals and the family-wise test, per zone, pair
    and fleet; the whole-run frequencies next to verify's whole-run bounds."""
    tests = tested_cells(jobs)
    zone_rows = [_zone_stats(job, cnt, k_any, times, samples, tests, k_run, bound)
                 for job, cnt, k_any, k_run, bound in zip(jobs, tally.counts, tally.zone_any, tally.zone_run, bounds)]
    log.debug("simulate: %d samples, %d instants, family z %.2f", samples, times.size, float(ndtri(1.0 - 0.025 / tests)))
    pairs: list[PairStats] = []
    for key, k_any in tally.pair_any.items():
        rows = [zr for zr, job in zip(zone_rows, jobs) if job.key == key]
        pairs.append(_pair_stats(key, rows, k_any, samples, p_eps, tally.pair_run.get(key, 0)))
    return SimulationReport(
        pairs=tuple(pairs),
        fleet_p_any=tally.fleet_any / samples,
        fleet_p_any_ci=wilson(tally.fleet_any, samples),
        # per-instant mode only: in whole-run mode the pairs are held to p_fleet (run_exceeds)
        violation=p_fleet is None and any(p.exceeds for p in pairs),
        samples=samples,
        dt=step,
        window=window,
        tests=tests,
        p_eps=p_eps,
        times=times,
        fleet_run_freq=tally.fleet_run / samples,
        fleet_run_ci=wilson(tally.fleet_run, samples),
        fleet_run_bound=min(1.0, sum(p.run_bound for p in pairs)),
        p_fleet=p_fleet,
    )


def _zone_stats(
    job: ZoneJob, cnt: NDArray[np.int64], k_any: int, times: FloatArray, samples: int, tests: int, k_run: int,
    bound: float,
) -> ZoneStats:
    col = int(np.argmax(cnt))
    k = int(cnt[col])
    lo, hi = wilson(k, samples)
    lo_f, _ = wilson(k, samples, 1.0 - 0.05 / tests)
    k_at = int(cnt[job.peak_col])
    return ZoneStats(
        a=job.zone.a,
        b=job.zone.b,
        index=job.index,
        zone=job.zone,
        peak_freq=k / samples,
        ci_lo=lo,
        ci_hi=hi,
        ci_lo_family=lo_f,
        t_peak=float(times[col]) if k > 0 else job.analytic.t,
        analytic_peak=job.analytic.value,
        analytic_t_peak=job.analytic.t,
        freq_at_analytic_peak=k_at / samples,
        ci_at_analytic_peak=wilson(k_at, samples),
        p_any=k_any / samples,
        p_any_ci=wilson(k_any, samples),
        counts=cnt,
        run_freq=k_run / samples,
        run_ci=wilson(k_run, samples),
        run_bound=bound,
    )


def _pair_stats(key: tuple[str, str], rows: Sequence[ZoneStats], k_any: int, samples: int, p_eps: float,
                k_run: int) -> PairStats:
    """A pair's row: the zone with the largest frequency, the largest analytic peak."""
    top = max(rows, key=lambda r: (r.peak_freq, r.analytic_peak))
    ana = max(rows, key=lambda r: r.analytic_peak)
    return PairStats(
        a=key[0],
        b=key[1],
        peak_freq=top.peak_freq,
        ci_lo=top.ci_lo,
        ci_hi=top.ci_hi,
        ci_lo_family=top.ci_lo_family,
        t_peak=top.t_peak,
        analytic_peak=ana.analytic_peak,
        analytic_t_peak=ana.analytic_t_peak,
        p_eps=p_eps,
        p_any=k_any / samples,
        p_any_ci=wilson(k_any, samples),
        exceeds=top.ci_lo_family > p_eps,
        zones=tuple(rows),
        run_freq=k_run / samples,
        run_ci=wilson(k_run, samples),
        run_bound=min(1.0, sum(r.run_bound for r in rows)),
    )
