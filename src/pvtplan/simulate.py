"""Monte Carlo execution of a plan, and its safety statistics.

Each sample executes the plan under the noise model of DESIGN.md section 1:
robot i is at p_i(t) + sigma_i W_i(t - t0_i), with W_i independent standard
Brownian motions and t0_i its trajectory's start. Brownian paths are exact at
the instants of a time grid (cumulative sums of N(0, sigma_i^2 dt_k)
increments). A pair conflicts at an instant when, at one of its zones, a is
strictly inside zone_a and b strictly inside zone_b (a robot without noise is
inside (lo, hi) when lo + 1e-6 < p < hi - 1e-6, as in :mod:`pvtplan.verify`).

The report gives, per pair, the largest per-instant conflict frequency over
the grid with its Wilson confidence interval, the analytic per-instant peak
(computed independently of the planner by :func:`pvtplan.verify.analytic_pair_peak`),
the frequency at the analytic peak instant, and the probability of any
conflict during the motion; for the fleet, the probability that any pair
conflicts.

Time grid. A regular step ``dt`` (default 0.02 s) over [earliest start,
last arrival + tail], merged with: every start time (so each Brownian motion
starts exactly on the grid), every analytic peak instant (so the frequency
there is an unbiased estimate of the analytic peak, even when that instant
lies after the last arrival), and every instant at which a planned position
crosses a zone end or centre plus the midpoints between them (so a short
noiseless overlap is never stepped over). "Any conflict during the motion"
is observed at the grid instants only, so it is a slight under-estimate that
tends to the continuous value as dt -> 0; after the last arrival (plus
``tail``) only those isolated instants are observed.

Random numbers and chunking. Samples are cut into fixed blocks of 100
(:data:`BLOCK`); block b of robot i draws its increments from its own stream,
``SeedSequence(entropy, spawn_key=(b, i))``, always the same count. A chunk is
a whole number of blocks, so the draws of every sample, and hence every count
in the report, do not depend on ``chunk``; and a robot's noise does not depend
on the other robots. Memory is O(chunk x grid instants) whatever ``samples``
is. Columns where a zone is out of reach (either robot more than 8 drift
standard deviations outside its zone, probability < 1e-15) are skipped.

Violation. ``violation`` is True when some zone's per-instant frequency is
above p_eps with 95 % confidence *simultaneously over every instant and zone
tested* (Wilson lower bound at level 0.05/m, Bonferroni over the m tested
(zone, instant) cells). The rows also give the plain pointwise 95 % interval
at their peak; testing that pointwise bound at the maximum over thousands of
instants would flag, far more often than 5 % of the time, a plan whose peak
sits exactly at p_eps, as an optimal plan's does.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri

from .errors import InvalidInput, InvalidPlan
from .model import ConflictZone, Interval, Plan, Scenario, Trajectory
from .verify import analytic_pair_peak, drift_sigma, event_times, fine_grid, plan_window, zones_list

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Zones = Mapping[tuple[str, str], Sequence[ConflictZone]]
Seed = int | np.random.Generator | np.random.SeedSequence

#: Samples per random stream; a chunk is a whole number of blocks.
BLOCK = 100
#: Default grid step, s: a 2 m zone crossed at 3 m/s spans about 35 steps.
DEFAULT_DT = 0.02
#: Confidence of every interval in the report.
CONFIDENCE = 0.95

_REACH = 8.0  # drift standard deviations beyond which a zone is out of reach
_DET_TOL = 1e-6  # m; a noiseless robot within this of a zone end is outside
_CHUNK_BYTES = 32 * 2**20  # working-set target of one chunk


# --------------------------------------------------------------------------- results


def wilson(k: int | NDArray[np.int64], n: int, confidence: float = CONFIDENCE) -> tuple[Any, Any]:
    """Wilson score interval of a binomial proportion k/n (vectorised over k)."""
    z = float(ndtri(0.5 + 0.5 * confidence))
    kk = np.asarray(k, dtype=float)
    p = kk / n
    z2n = z * z / n
    centre = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z * np.sqrt(p * (1.0 - p) / n + 0.25 * z2n / n) / (1.0 + z2n)
    lo = np.where(kk <= 0, 0.0, np.clip(centre - half, 0.0, 1.0))
    hi = np.where(kk >= n, 1.0, np.clip(centre + half, 0.0, 1.0))
    if np.ndim(lo) == 0:
        return float(lo), float(hi)
    return lo, hi


@dataclass(frozen=True)
class ZoneStats:
    """Monte Carlo statistics of one conflict zone.

    index: the zone's position in its pair's list.
    peak_freq: largest per-instant conflict frequency over the grid, at t_peak
        (the analytic peak instant when no conflict was seen).
    ci_lo, ci_hi: pointwise 95 % Wilson interval at t_peak.
    ci_lo_family: Wilson lower bound at t_peak at the Bonferroni level of the report.
    analytic_peak, analytic_t_peak: largest analytic P_a(t) P_b(t) and its instant.
    freq_at_analytic_peak, ci_at_analytic_peak: frequency at analytic_t_peak and its interval.
    p_any, p_any_ci: fraction of samples in conflict at some grid instant, and its interval.
    counts: per grid instant, the number of samples in conflict (not in to_dict
        unless asked).
    """

    a: str
    b: str
    index: int
    zone: ConflictZone
    peak_freq: float
    ci_lo: float
    ci_hi: float
    ci_lo_family: float
    t_peak: float
    analytic_peak: float
    analytic_t_peak: float
    freq_at_analytic_peak: float
    ci_at_analytic_peak: Interval
    p_any: float
    p_any_ci: Interval
    counts: NDArray[np.int64] = field(repr=False, compare=False)

    def to_dict(self, curves: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "index": self.index,
            "zone_a": list(self.zone.zone_a),
            "zone_b": list(self.zone.zone_b),
            "peak_freq": self.peak_freq,
            "ci_lo": self.ci_lo,
            "ci_hi": self.ci_hi,
            "ci_lo_family": self.ci_lo_family,
            "t_peak": self.t_peak,
            "analytic_peak": self.analytic_peak,
            "analytic_t_peak": self.analytic_t_peak,
            "freq_at_analytic_peak": self.freq_at_analytic_peak,
            "ci_at_analytic_peak": list(self.ci_at_analytic_peak),
            "p_any": self.p_any,
            "p_any_ci": list(self.p_any_ci),
        }
        if curves:
            out["counts"] = self.counts.tolist()
        return out


@dataclass(frozen=True)
class PairStats:
    """Monte Carlo statistics of one pair: the maximum over its zones.

    peak_freq, ci_lo, ci_hi, ci_lo_family, t_peak: those of the zone with the
        largest per-instant frequency.
    analytic_peak, analytic_t_peak: the largest analytic peak over the zones.
    p_eps: the bound the plan was meant to keep.
    p_any, p_any_ci: fraction of samples with a conflict at some zone and instant.
    exceeds: ci_lo_family > p_eps (this pair makes the report a violation).
    zones: per-zone statistics.
    """

    a: str
    b: str
    peak_freq: float
    ci_lo: float
    ci_hi: float
    ci_lo_family: float
    t_peak: float
    analytic_peak: float
    analytic_t_peak: float
    p_eps: float
    p_any: float
    p_any_ci: Interval
    exceeds: bool
    zones: tuple[ZoneStats, ...]

    def to_dict(self, curves: bool = False) -> dict[str, Any]:
        return {
            "a": self.a,
            "b": self.b,
            "peak_freq": self.peak_freq,
            "ci_lo": self.ci_lo,
            "ci_hi": self.ci_hi,
            "ci_lo_family": self.ci_lo_family,
            "t_peak": self.t_peak,
            "analytic_peak": self.analytic_peak,
            "analytic_t_peak": self.analytic_t_peak,
            "p_eps": self.p_eps,
            "p_any": self.p_any,
            "p_any_ci": list(self.p_any_ci),
            "exceeds": self.exceeds,
            "zones": [z.to_dict(curves) for z in self.zones],
        }


@dataclass(frozen=True)
class SimulationReport:
    """What :func:`simulate` found.

    pairs: one row per pair that has at least one zone, in the zones' order.
    fleet_p_any, fleet_p_any_ci: fraction of samples in which some pair
        conflicts at some grid instant, and its 95 % interval.
    violation: some pair's per-instant frequency exceeds p_eps with 95 %
        family-wise confidence (see the module docstring).
    samples, dt: sample count and regular grid step, s.
    window: (first, last) grid instant, s.
    tests: m, the number of (zone, instant) cells tested (Bonferroni divisor).
    p_eps: the scenario's bound.
    times: the grid instants (not in to_dict unless asked).
    """

    pairs: tuple[PairStats, ...]
    fleet_p_any: float
    fleet_p_any_ci: Interval
    violation: bool
    samples: int
    dt: float
    window: Interval
    tests: int
    p_eps: float
    confidence: float = CONFIDENCE
    analytic_source: str = "pvtplan.verify.analytic_pair_peak (fine grid + bounded refinement)"
    times: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)

    def pair(self, a: str, b: str) -> PairStats:
        for row in self.pairs:
            if {row.a, row.b} == {a, b}:
                return row
        raise KeyError((a, b))

    def to_dict(self, curves: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "samples": self.samples,
            "dt": self.dt,
            "window": list(self.window),
            "grid_size": int(self.times.size),
            "tests": self.tests,
            "confidence": self.confidence,
            "p_eps": self.p_eps,
            "analytic_source": self.analytic_source,
            "violation": self.violation,
            "fleet_p_any": self.fleet_p_any,
            "fleet_p_any_ci": list(self.fleet_p_any_ci),
            "pairs": [p.to_dict(curves) for p in self.pairs],
        }
        if curves:
            out["times"] = self.times.tolist()
        return out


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


@dataclass
class _Side:
    """One robot's half of one zone, restricted to the zone's reachable columns."""

    robot: int
    lo: float
    hi: float
    c0: int
    c1: int


@dataclass
class _ZoneJob:
    key: tuple[str, str]
    index: int
    zone: ConflictZone
    sides: tuple[_Side, _Side] | None  # None: out of reach during the whole window
    analytic: tuple[float, float]
    peak_col: int


def _reach(q: FloatArray, s: FloatArray, lo: float, hi: float) -> BoolArray:
    noisy = s > 0
    near = (q > lo - _REACH * s) & (q < hi + _REACH * s)
    exact = (q > lo + _DET_TOL) & (q < hi - _DET_TOL)
    return np.asarray(np.where(noisy, near, exact), dtype=bool)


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
    *,
    tail: float = 0.0,
    analytic_dt: float = 0.005,
) -> SimulationReport:
    """Execute ``plan`` ``samples`` times under the scenario's noise and report conflicts.

    scenario: fleet (sigma per robot) and safety (p_eps).
    plan: must hold a trajectory for every robot of the scenario (else InvalidPlan).
    samples: number of executions (default 10000).
    seed: int >= 0, SeedSequence or numpy Generator (one draw of it seeds everything).
    dt: regular grid step, s (default 0.02); see the module docstring for the extra instants.
    chunk: samples processed at once (default 2000): rounded up to whole blocks of
        100 and lowered if its working set would pass ~32 MB; results do not depend on it.
    zones: conflict zones per pair; None asks ``pvtplan.geometry.scenario_zones``.
    progress: called as progress(done, samples) after each chunk.
    tail: seconds simulated after the last arrival (default 0).
    analytic_dt: grid step of the analytic peak search, s (default 0.005).
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InvalidInput(f"samples must be an int >= 1, got {samples!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InvalidInput(f"chunk must be an int >= 1, got {chunk!r}")
    step = DEFAULT_DT if dt is None else float(dt)
    if not (step > 0 and math.isfinite(step)):
        raise InvalidInput(f"dt must be finite and > 0, got {dt}")
    if not (tail >= 0 and math.isfinite(tail)):
        raise InvalidInput(f"tail must be finite and >= 0, got {tail}")
    if not (analytic_dt > 0 and math.isfinite(analytic_dt)):
        raise InvalidInput(f"analytic_dt must be finite and > 0, got {analytic_dt}")
    samples = int(samples)
    entropy = _entropy(seed)
    trajs = _trajectories(scenario, plan)
    robots = scenario.robots
    order = {r.id: k for k, r in enumerate(robots)}
    sig = [r.sigma for r in robots]
    tr = [trajs[r.id] for r in robots]
    p_eps = scenario.safety.p_eps
    t_first, t_last = plan_window(plan, tail)
    zone_list = zones_list(scenario, zones)

    analytic = []
    extra: list[FloatArray] = [np.array([t.t_start for t in tr], dtype=float)]
    for _key, _k, z in zone_list:
        ia, ib = order[z.a], order[z.b]
        peak = analytic_pair_peak(tr[ia], sig[ia], z.zone_a, tr[ib], sig[ib], z.zone_b, analytic_dt, _DET_TOL)
        analytic.append(peak)
        extra.append(np.array([peak[1]]))
        extra.append(event_times([(tr[ia], z.zone_a), (tr[ib], z.zone_b)]))
    extra_t = np.concatenate(extra)
    times = fine_grid(t_first, t_last, step, extra_t)
    n_t = times.size
    q = [t.position(times) for t in tr]
    s = [drift_sigma(sig[i], tr[i].t_start, times) for i in range(len(robots))]
    start_col = [int(np.searchsorted(times, t.t_start)) for t in tr]

    jobs: list[_ZoneJob] = []
    for (key, k, z), peak in zip(zone_list, analytic):
        ia, ib = order[z.a], order[z.b]
        both = _reach(q[ia], s[ia], *z.zone_a) & _reach(q[ib], s[ib], *z.zone_b)
        cols = np.flatnonzero(both)
        sides = None
        if cols.size:
            c0, c1 = int(cols[0]), int(cols[-1]) + 1
            sides = (_Side(ia, z.zone_a[0], z.zone_a[1], c0, c1), _Side(ib, z.zone_b[0], z.zone_b[1], c0, c1))
        jobs.append(_ZoneJob(key, k, z, sides, peak, int(np.searchsorted(times, peak[1]))))

    # Each noisy robot's Brownian path is drawn only at the columns some zone needs
    # (from its start on): a first N(0, t - t0) draw, then independent increments
    # between needed columns -- exact in law at those instants, and always the
    # same count per sample.
    needed: dict[int, list[NDArray[np.intp]]] = {}
    for job in jobs:
        if job.sides is None:
            continue
        for sd in job.sides:
            first = max(sd.c0, start_col[sd.robot])
            if sig[sd.robot] > 0 and sd.c1 > first:
                needed.setdefault(sd.robot, []).append(np.arange(first, sd.c1))
    cols_of = {i: np.unique(np.concatenate(parts)) for i, parts in needed.items()}
    sd_step = {
        i: np.sqrt(np.diff(np.concatenate([[tr[i].t_start], times[c]]))) * sig[i] for i, c in cols_of.items()
    }
    tests = max(1, sum(j.sides[0].c1 - j.sides[0].c0 for j in jobs if j.sides is not None))
    per_sample = 8 * (3 * max([c.size for c in cols_of.values()], default=1)) + sum(
        2 * (j.sides[0].c1 - j.sides[0].c0) for j in jobs if j.sides is not None
    )
    blocks_per_chunk = max(1, min(math.ceil(chunk / BLOCK), _CHUNK_BYTES // max(1, per_sample * BLOCK)))
    n_blocks = math.ceil(samples / BLOCK)

    counts = [np.zeros(n_t, dtype=np.int64) for _ in jobs]
    zone_any = [0] * len(jobs)
    pair_keys = list(dict.fromkeys(j.key for j in jobs))
    pair_any = {key: 0 for key in pair_keys}
    fleet_any = 0
    det_inside: dict[tuple[int, int], BoolArray] = {}
    for zi, job in enumerate(jobs):
        if job.sides is None:
            continue
        for side_no, sd in enumerate(job.sides):
            if sig[sd.robot] == 0 or sd.c1 <= start_col[sd.robot]:
                qq = q[sd.robot][sd.c0 : sd.c1]
                det_inside[(zi, side_no)] = ((qq > sd.lo + _DET_TOL) & (qq < sd.hi - _DET_TOL))[None, :]

    done = 0
    for first_block in range(0, n_blocks, blocks_per_chunk):
        blocks = range(first_block, min(n_blocks, first_block + blocks_per_chunk))
        sizes = [min(BLOCK, samples - b * BLOCK) for b in blocks]
        n = sum(sizes)
        inside: dict[tuple[int, int], BoolArray] = dict(det_inside)
        for i, cols in cols_of.items():
            w = np.empty((n, cols.size))
            row = 0
            for b, nb in zip(blocks, sizes):
                gen = np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy, spawn_key=(b, i))))
                w[row : row + nb] = gen.standard_normal((nb, cols.size))
                row += nb
            w *= sd_step[i]
            np.cumsum(w, axis=1, out=w)
            for zi, job in enumerate(jobs):
                if job.sides is None:
                    continue
                for side_no, sd in enumerate(job.sides):
                    if sd.robot != i or (zi, side_no) in inside:
                        continue
                    inside[(zi, side_no)] = _noisy_inside(q[i], w, cols, sd)
            del w
        chunk_pair = {key: np.zeros(n, dtype=bool) for key in pair_keys}
        for zi, job in enumerate(jobs):
            if job.sides is None:
                continue
            c = inside[(zi, 0)] & inside[(zi, 1)]
            c0, c1 = job.sides[0].c0, job.sides[0].c1
            if c.shape[0] == 1:
                counts[zi][c0:c1] += c[0].astype(np.int64) * n
                hit: BoolArray = np.full(n, bool(c.any()))
            else:
                counts[zi][c0:c1] += c.sum(axis=0)
                hit = np.asarray(c.any(axis=1), dtype=bool)
            zone_any[zi] += int(hit.sum())
            chunk_pair[job.key] |= hit
        chunk_fleet = np.zeros(n, dtype=bool)
        for key, hit in chunk_pair.items():
            pair_any[key] += int(hit.sum())
            chunk_fleet |= hit
        fleet_any += int(chunk_fleet.sum())
        done += n
        if progress is not None:
            progress(done, samples)

    z_family = float(ndtri(1.0 - 0.025 / tests))
    family_conf = 1.0 - 0.05 / tests
    zone_rows: list[ZoneStats] = []
    for zi, job in enumerate(jobs):
        cnt = counts[zi]
        col = int(np.argmax(cnt))
        k = int(cnt[col])
        t_peak = float(times[col]) if k > 0 else job.analytic[1]
        lo, hi = wilson(k, samples)
        lo_f, _ = wilson(k, samples, family_conf)
        k_at = int(cnt[job.peak_col])
        zone_rows.append(
            ZoneStats(
                a=job.zone.a,
                b=job.zone.b,
                index=job.index,
                zone=job.zone,
                peak_freq=k / samples,
                ci_lo=lo,
                ci_hi=hi,
                ci_lo_family=lo_f,
                t_peak=t_peak,
                analytic_peak=job.analytic[0],
                analytic_t_peak=job.analytic[1],
                freq_at_analytic_peak=k_at / samples,
                ci_at_analytic_peak=wilson(k_at, samples),
                p_any=zone_any[zi] / samples,
                p_any_ci=wilson(zone_any[zi], samples),
                counts=cnt,
            )
        )
    log.debug("simulate: %d samples, %d instants, family z %.2f", samples, n_t, z_family)

    pairs: list[PairStats] = []
    for key in pair_keys:
        rows = [zr for zr, job in zip(zone_rows, jobs) if job.key == key]
        top = max(rows, key=lambda r: (r.peak_freq, r.analytic_peak))
        ana = max(rows, key=lambda r: r.analytic_peak)
        pairs.append(
            PairStats(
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
                p_any=pair_any[key] / samples,
                p_any_ci=wilson(pair_any[key], samples),
                exceeds=top.ci_lo_family > p_eps,
                zones=tuple(rows),
            )
        )
    return SimulationReport(
        pairs=tuple(pairs),
        fleet_p_any=fleet_any / samples,
        fleet_p_any_ci=wilson(fleet_any, samples),
        violation=any(p.exceeds for p in pairs),
        samples=samples,
        dt=step,
        window=(t_first, t_last),
        tests=tests,
        p_eps=p_eps,
        times=times,
    )


def _noisy_inside(q: FloatArray, w: FloatArray, cols: NDArray[np.intp], sd: _Side) -> BoolArray:
    """Which samples of a noisy robot are inside (lo, hi) over columns [c0, c1);
    ``w[:, k]`` is its drift at grid column ``cols[k]``; before ``cols[0]`` (its
    start) it has none."""
    n = w.shape[0]
    x = np.empty((n, sd.c1 - sd.c0))
    split = min(max(int(cols[0]), sd.c0), sd.c1)
    if split > sd.c0:
        x[:, : split - sd.c0] = q[sd.c0 : split]
    if sd.c1 > split:
        k = int(np.searchsorted(cols, split))
        x[:, split - sd.c0 :] = q[split : sd.c1] + w[:, k : k + sd.c1 - split]
    return np.asarray((x > sd.lo) & (x < sd.hi), dtype=bool)
