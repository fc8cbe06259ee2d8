"""The sampling engine of :func:`pvtplan.simulate.simulate`: the time grid, the
zone jobs, the Brownian draws chunk by chunk and the conflict tally.

Names here are the steps that :func:`pvtplan.simulate.simulate` runs in order:
:func:`time_grid`, :func:`zone_jobs`, :func:`noise_columns`, :func:`sample_chunks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import ConflictZone, Interval, Scenario, Trajectory
from ..tolerances import DET_TOL
from ..verify import BandLike, Peak, Track, pair_events, zone_band

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IndexArray = NDArray[np.intp]
ZoneItems = Sequence[tuple[tuple[str, str], int, ConflictZone]]

#: Samples per random stream; a chunk is a whole number of blocks.
BLOCK = 100

#: Most regular grid instants inside one elementary interval of a zone (so a
#: robot crawling through a zone, or a long wait while the drift grows, costs
#: a bounded number of columns, not one per dt).
MAX_PER_INTERVAL = 1000

_REACH = 8.0  # drift standard deviations beyond which a zone is out of reach
_CHUNK_BYTES = 32 * 2**20  # working-set target of one chunk
#: Fractions of an elementary interval at which instants are added near both
#: ends, where a drift growing from zero changes fastest and robots appear.
_NEAR_ENDS = np.concatenate([10.0 ** -np.arange(1.0, 7.0), 1.0 - 10.0 ** -np.arange(1.0, 7.0)])


@dataclass(frozen=True)
class Fleet:
    """The robots in scenario order (robot k is index k everywhere below)."""

    index: dict[str, int]
    tracks: list[Track]

    @staticmethod
    def of(scenario: Scenario, trajs: Mapping[str, Trajectory]) -> "Fleet":
        robots = scenario.robots
        return Fleet({r.id: k for k, r in enumerate(robots)}, [Track(r, trajs[r.id]) for r in robots])

    @property
    def sigma(self) -> list[float]:
        return [tr.sigma for tr in self.tracks]


@dataclass(frozen=True)
class Grid:
    """The time grid and, per robot, at each instant: whether it exists, its
    planned position, its noise clock and its drift standard deviation."""

    times: FloatArray
    exists: list[BoolArray]
    q: list[FloatArray]
    tau: list[FloatArray]
    s: list[FloatArray]


@dataclass
class _Side:
    """One robot's half of one zone."""

    robot: int
    lo: float
    hi: float


@dataclass
class ZoneJob:
    """One zone: its sides, its band, and the grid columns at which both robots
    exist and are within reach of it (empty: never; no samples drawn for it)."""

    key: tuple[str, str]
    index: int
    zone: ConflictZone
    band: BandLike | None
    sides: tuple[_Side, _Side]
    cols: IndexArray
    analytic: Peak
    peak_col: int


@dataclass(frozen=True)
class Noise:
    """Per noisy robot, the grid columns its Brownian path is drawn at (those
    where some zone needs it and it exists) and the standard deviation of each
    increment: sigma sqrt(tau) to the first, then sigma sqrt(delta tau) between
    consecutive columns (zero while its clock stands still)."""

    cols: dict[int, IndexArray]
    step_sd: dict[int, FloatArray]
    sigma: dict[int, float] = field(default_factory=dict)


@dataclass
class Tally:
    """Conflict counts so far: per zone and grid instant, per zone / pair /
    fleet the number of samples with a conflict at some instant, and (``run``)
    at some time, between the instants too (the bridge correction)."""

    counts: list[NDArray[np.int64]]
    zone_any: list[int]
    pair_any: dict[tuple[str, str], int]
    fleet_any: int = 0
    zone_run: list[int] = field(default_factory=list)
    pair_run: dict[tuple[str, str], int] = field(default_factory=dict)
    fleet_run: int = 0


def _reach(q: FloatArray, s: FloatArray, lo: float, hi: float) -> BoolArray:
    """Where a robot at q with drift s can be inside (lo, hi) with probability above ~1e-15."""
    noisy = s > 0
    near = (q > lo - _REACH * s) & (q < hi + _REACH * s)
    exact = (q > lo + DET_TOL) & (q < hi - DET_TOL)
    return np.asarray(np.where(noisy, near, exact), dtype=bool)


def _interval_reach(q0: FloatArray, q1: FloatArray, s1: FloatArray, lo: float, hi: float) -> BoolArray:
    """Whether a robot moving monotonically from q0 to q1 with drift at most s1
    can come within reach of (lo, hi) during an interval."""
    qa, qb = np.minimum(q0, q1), np.maximum(q0, q1)
    noisy = (qb + _REACH * s1 > lo) & (qa - _REACH * s1 < hi)
    exact = (qb > lo + DET_TOL) & (qa < hi - DET_TOL)
    return np.asarray(np.where(s1 > 0, noisy, exact), dtype=bool)


def _zone_instants(a: Track, zone_a: Interval, b: Track, zone_b: Interval, band: BandLike | None, step: float) -> FloatArray:
    """Candidate instants for one zone: its events, one instant in each
    constant tail, and inside every elementary interval in which both robots
    exist and can reach their zone a regular step of at most ``step`` (at most
    :data:`MAX_PER_INTERVAL` instants, at least the midpoint; one midpoint when
    nothing moves and no clock runs there), plus a few near its ends."""
    ev = pair_events(a, zone_a, b, zone_b, band)
    if ev.size == 0:
        return np.zeros(0)
    tails = [ev[0] - max(1.0, abs(float(ev[0]))), ev[-1] + max(1.0, abs(float(ev[-1])))]
    out: list[FloatArray] = [ev, np.array([t for t in tails if math.isfinite(t)])]
    if ev.size < 2:
        return np.concatenate(out)
    u, w = ev[:-1], ev[1:]
    mid = 0.5 * u + 0.5 * w
    live = np.ones(u.shape, dtype=bool)
    still = np.ones(u.shape, dtype=bool)
    for tr, (lo, hi) in ((a, zone_a), (b, zone_b)):
        q0, q1 = tr.position(u), tr.position(w)
        t0, t1 = tr.clock(u), tr.clock(w)
        s1 = tr.sigma * np.sqrt(t1)
        live &= tr.exists(mid) & _interval_reach(q0, q1, s1, lo, hi)
        still &= (q0 == q1) & (t0 == t1)
    for k in np.flatnonzero(live):
        uk, wk = float(u[k]), float(w[k])
        if still[k]:
            out.append(np.array([mid[k]]))
            continue
        n = int(min(max(2.0, math.ceil((wk - uk) / step)), MAX_PER_INTERVAL))
        frac = np.concatenate([np.arange(1, n) / n, _NEAR_ENDS])
        out.append(uk + frac * (wk - uk))
    return np.concatenate(out)


def time_grid(fleet: Fleet, step: float, zone_list: ZoneItems, analytic: Sequence[Peak]) -> Grid:
    """The instants at which the samples are observed: per zone its candidate
    instants (:func:`_zone_instants`) and its analytic peak instant, so the
    frequency there estimates the analytic peak without bias. Nothing is
    placed where no zone can be reached, so long waits, late starts and idle
    tails cost nothing."""
    parts: list[FloatArray] = [np.zeros(0)]
    for (_key, _k, z), peak in zip(zone_list, analytic):
        a, b = fleet.tracks[fleet.index[z.a]], fleet.tracks[fleet.index[z.b]]
        parts.append(_zone_instants(a, z.zone_a, b, z.zone_b, zone_band(z), step))
        parts.append(np.array([peak.t]))
    times = np.concatenate(parts)
    times = np.asarray(np.unique(times[np.isfinite(times)]), dtype=float)
    exists, q, tau, s = [], [], [], []
    for tr in fleet.tracks:
        exists.append(tr.exists(times))
        qq = tr.position(times)
        cl = tr.clock(times)
        q.append(qq)
        tau.append(cl)
        s.append(np.asarray(tr.sigma * np.sqrt(cl), dtype=float))
    return Grid(times, exists, q, tau, s)


def zone_jobs(fleet: Fleet, grid: Grid, zone_list: ZoneItems, analytic: Sequence[Peak]) -> list[ZoneJob]:
    """Per zone, the columns at which both robots exist and can be inside it
    (and, with a band, can be within its gap); a zone without any gets no samples."""
    jobs: list[ZoneJob] = []
    for (key, k, z), peak in zip(zone_list, analytic):
        ia, ib = fleet.index[z.a], fleet.index[z.b]
        band = zone_band(z)
        both = grid.exists[ia] & grid.exists[ib]
        both &= _reach(grid.q[ia], grid.s[ia], *z.zone_a) & _reach(grid.q[ib], grid.s[ib], *z.zone_b)
        if band is not None:
            gap = grid.q[ib] - grid.q[ia] - float(band.offset)
            c = float(band.half)
            both &= _reach(gap, np.hypot(grid.s[ia], grid.s[ib]), -c, c)
        sides = (_Side(ia, z.zone_a[0], z.zone_a[1]), _Side(ib, z.zone_b[0], z.zone_b[1]))
        peak_col = int(np.searchsorted(grid.times, peak.t))
        jobs.append(ZoneJob(key, k, z, band, sides, np.flatnonzero(both), peak, min(peak_col, grid.times.size - 1)))
    return jobs


def noise_columns(fleet: Fleet, grid: Grid, jobs: Sequence[ZoneJob]) -> Noise:
    """Each noisy robot's Brownian motion W(tau) is drawn only at the columns
    some zone needs: a first N(0, sigma^2 tau) draw, then independent
    increments N(0, sigma^2 delta tau) between needed columns -- exact in law
    at those instants, nothing drawn while the robot does not exist, and
    always the same count per sample."""
    needed: dict[int, list[IndexArray]] = {}
    for job in jobs:
        if job.cols.size == 0:
            continue
        for sd in job.sides:
            if fleet.tracks[sd.robot].sigma > 0:
                needed.setdefault(sd.robot, []).append(job.cols)
    cols_of = {i: np.asarray(np.unique(np.concatenate(parts)), dtype=np.intp) for i, parts in needed.items()}
    step_sd: dict[int, FloatArray] = {}
    for i, c in cols_of.items():
        tau = grid.tau[i][c]
        # tau is non-decreasing in time; clip round-off so no variance is negative
        inc = np.maximum(np.diff(np.concatenate([[0.0], tau])), 0.0)
        step_sd[i] = np.asarray(fleet.tracks[i].sigma * np.sqrt(inc), dtype=float)
    return Noise(cols_of, step_sd, {i: fleet.tracks[i].sigma for i in range(len(fleet.tracks))})


def tested_cells(jobs: Sequence[ZoneJob]) -> int:
    """m, the number of (zone, instant) cells sampled: the Bonferroni divisor."""
    return max(1, sum(int(j.cols.size) for j in jobs))


def _blocks_per_chunk(chunk: int, noise: Noise, jobs: Sequence[ZoneJob]) -> int:
    """Whole blocks per chunk: ``chunk`` rounded up, lowered to keep the working set near _CHUNK_BYTES."""
    # increments per noisy column; per zone its instants' tests, and for the
    # zone at hand its executed positions and the tests of the steps between
    per_sample = (8 * sum(c.size for c in noise.cols.values()) + sum(int(j.cols.size) for j in jobs)
                  + 48 * max((int(j.cols.size) for j in jobs), default=0))
    return max(1, min(math.ceil(chunk / BLOCK), _CHUNK_BYTES // max(1, per_sample * BLOCK)))


def sample_chunks(
    fleet: Fleet,
    grid: Grid,
    jobs: Sequence[ZoneJob],
    noise: Noise,
    samples: int,
    chunk: int,
    entropy: int | Sequence[int],
    progress: Callable[[int, int], None] | None,
) -> Tally:
    """Draw the samples chunk by chunk and count their conflicts."""
    pair_keys = list(dict.fromkeys(j.key for j in jobs))
    tally = Tally([np.zeros(grid.times.size, dtype=np.int64) for _ in jobs], [0] * len(jobs), {k: 0 for k in pair_keys},
                  zone_run=[0] * len(jobs), pair_run={k: 0 for k in pair_keys})
    blocks_per_chunk = _blocks_per_chunk(chunk, noise, jobs)
    n_blocks = math.ceil(samples / BLOCK)
    done = 0
    for first_block in range(0, n_blocks, blocks_per_chunk):
        blocks = range(first_block, min(n_blocks, first_block + blocks_per_chunk))
        sizes = [min(BLOCK, samples - b * BLOCK) for b in blocks]
        drift = _draw(noise, blocks, sizes, entropy)
        hits: list[BoolArray] = []
        runs: list[BoolArray] = []
        for zi, job in enumerate(jobs):
            hit, xs, inside = _instants(grid, job, noise, drift)
            hits.append(hit)
            runs.append(_between(grid, job, zi, noise, xs, inside, hit, blocks, sizes, entropy))
        _tally_chunk(tally, jobs, hits, sum(sizes), runs)
        done += sum(sizes)
        if progress is not None:
            progress(done, samples)
    return tally


def _draw(noise: Noise, blocks: range, sizes: Sequence[int], entropy: int | Sequence[int]) -> dict[int, FloatArray]:
    """Per noisy robot, its drift at its columns for one chunk (samples x columns):
    block b of robot i from its own stream, always the same count of draws."""
    n = sum(sizes)
    out: dict[int, FloatArray] = {}
    for i, cols in noise.cols.items():
        w = np.empty((n, cols.size))
        row = 0
        for b, nb in zip(blocks, sizes):
            gen = np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy, spawn_key=(b, i))))
            w[row : row + nb] = gen.standard_normal((nb, cols.size))
            row += nb
        w *= noise.step_sd[i]
        np.cumsum(w, axis=1, out=w)
        out[i] = w
    return out


def _executed(grid: Grid, noise: Noise, drift: Mapping[int, FloatArray], robot: int, cols: IndexArray) -> FloatArray:
    """The executed positions of one robot at some columns: samples x columns,
    or one row when it has no noise."""
    q = grid.q[robot][cols]
    if robot not in drift:
        return np.asarray(q[None, :], dtype=float)
    k = np.searchsorted(noise.cols[robot], cols)
    return np.asarray(q[None, :] + drift[robot][:, k], dtype=float)


def _conflicts(grid: Grid, job: ZoneJob, noise: Noise, drift: Mapping[int, FloatArray]) -> BoolArray:
    """Samples (or one row when both are noiseless) x the zone's columns: both
    robots inside their zone intervals, and with a band, their gap within it.
    A robot whose drift is zero at an instant counts as inside only strictly,
    by DET_TOL, as in :mod:`pvtplan.verify`."""
    return _instants(grid, job, noise, drift)[0]


def _instants(grid: Grid, job: ZoneJob, noise: Noise, drift: Mapping[int, FloatArray]
              ) -> tuple[BoolArray, list[FloatArray], list[BoolArray]]:
    """_conflicts' hits, and per side the executed positions and inside tests."""
    cols = job.cols
    inside: list[BoolArray] = []
    xs: list[FloatArray] = []
    for sd in job.sides:
        x = _executed(grid, noise, drift, sd.robot, cols)
        margin = np.where(grid.s[sd.robot][cols] > 0, 0.0, DET_TOL)
        inside.append(np.asarray((x > sd.lo + margin) & (x < sd.hi - margin), dtype=bool))
        xs.append(x)
    hit = inside[0] & inside[1]
    if job.band is not None:
        ia, ib = job.sides[0].robot, job.sides[1].robot
        margin = np.where((grid.s[ia][cols] > 0) | (grid.s[ib][cols] > 0), 0.0, DET_TOL)
        gap = xs[1] - xs[0] - float(job.band.offset)
        hit &= np.abs(gap) < float(job.band.half) - margin
    return np.asarray(hit, dtype=bool), xs, inside


def _tally_chunk(tally: Tally, jobs: Sequence[ZoneJob], hits: Sequence[BoolArray], n: int,
                 runs: Sequence[BoolArray] | None = None) -> None:
    """Add one chunk's conflicts to the tally (``runs``: per zone, the samples
    with a conflict at some time, instants or between them)."""
    if runs is not None:
        chunk_run = {key: np.zeros(n, dtype=bool) for key in tally.pair_run}
        for zi, (job, r) in enumerate(zip(jobs, runs)):
            tally.zone_run[zi] += int(r.sum())
            chunk_run[job.key] |= r
        fleet_run = np.zeros(n, dtype=bool)
        for key, r in chunk_run.items():
            tally.pair_run[key] += int(r.sum())
            fleet_run |= r
        tally.fleet_run += int(fleet_run.sum())
    chunk_pair = {key: np.zeros(n, dtype=bool) for key in tally.pair_any}
    for zi, (job, c) in enumerate(zip(jobs, hits)):
        if job.cols.size == 0:
            continue
        if c.shape[0] == 1:  # both noiseless: one row stands for every sample
            tally.counts[zi][job.cols] += c[0].astype(np.int64) * n
            hit: BoolArray = np.full(n, bool(c.any()))
        else:
            tally.counts[zi][job.cols] += c.sum(axis=0)
            hit = np.asarray(c.any(axis=1), dtype=bool)
        tally.zone_any[zi] += int(hit.sum())
        chunk_pair[job.key] |= hit
    chunk_fleet = np.zeros(n, dtype=bool)
    for key, hit in chunk_pair.items():
        tally.pair_any[key] += int(hit.sum())
        chunk_fleet |= hit
    tally.fleet_any += int(chunk_fleet.sum())


# --------------------------------------------------------------------------- between the instants


def _bridge_hits(x0: FloatArray, x1: FloatArray, var: FloatArray, level: float, u: FloatArray,
                 above: bool) -> BoolArray:
    """Whether a Brownian bridge from x0 to x1 (variance ``var`` over the step,
    the planned motion linear in the clock) crosses ``level`` when both ends
    are on the same side: P = exp(-2 (level - x0)(level - x1) / var), drawn
    with the uniform u (its quantile of the bridge's maximum, or minimum)."""
    with np.errstate(all="ignore"):
        d0, d1 = (level - x0, level - x1) if above else (x0 - level, x1 - level)
        p = np.where(var > 0.0, np.exp(-2.0 * d0 * d1 / np.where(var > 0.0, var, 1.0)), 0.0)
    return np.asarray(u < p, dtype=bool)


def _inside_span(x0: FloatArray, x1: FloatArray, var: FloatArray, lo: float, hi: float, in0: BoolArray,
                 in1: BoolArray, u_max: FloatArray, u_min: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The fraction of a step during which a process is inside (lo, hi), as an
    interval [s, e] (empty: s > e), from its values at both ends: inside at
    both ends, the whole step; entering or leaving, from or to the time the
    straight line between the ends crosses the zone end; passing through, the
    line's crossings of both ends; outside at both ends on one side, the whole
    step when its bridge reaches over the zone end (drawn), else empty."""
    with np.errstate(all="ignore"):
        dx = x1 - x0
        f_lo = np.clip((lo - x0) / dx, 0.0, 1.0)
        f_hi = np.clip((hi - x0) / dx, 0.0, 1.0)
    below0, below1 = x0 <= lo, x1 <= lo
    above0, above1 = x0 >= hi, x1 >= hi
    start = np.full(x0.shape, 2.0)
    end = np.full(x0.shape, -1.0)
    both = in0 & in1
    start = np.where(both, 0.0, start)
    end = np.where(both, 1.0, end)
    leave = in0 & ~in1
    start = np.where(leave, 0.0, start)
    end = np.where(leave, np.where(above1, f_hi, f_lo), end)
    enter = ~in0 & in1
    start = np.where(enter, np.where(below0, f_lo, f_hi), start)
    end = np.where(enter, 1.0, end)
    up = ~in0 & ~in1 & below0 & above1
    down = ~in0 & ~in1 & above0 & below1
    start = np.where(up, f_lo, np.where(down, f_hi, start))
    end = np.where(up, f_hi, np.where(down, f_lo, end))
    # outside at both ends on one side: an excursion over the zone end
    rise = ~in0 & ~in1 & below0 & below1 & _bridge_hits(x0, x1, var, lo, u_max, True)
    fall = ~in0 & ~in1 & above0 & above1 & _bridge_hits(x0, x1, var, hi, u_min, False)
    exc = rise | fall
    start = np.where(exc, 0.0, start)
    end = np.where(exc, 1.0, end)
    return start, end


#: exp(-2 d0 d1 / var) below exp(-_FAR) (~1e-17) counts as no excursion: an
#: excursion needs an end within sqrt(_FAR / 2) drift deviations of the zone.
_FAR = 40.0
_NEAR = math.sqrt(0.5 * _FAR)


def _between(grid: Grid, job: ZoneJob, zi: int, noise: Noise, xs: Sequence[FloatArray], inside: Sequence[BoolArray],
             hit: BoolArray, blocks: range, sizes: Sequence[int], entropy: int | Sequence[int]) -> BoolArray:
    """Per sample, a conflict in the zone at some time: at an instant, or
    between two consecutive instants of the grid (both tested for this zone),
    where each process's time inside the zone is taken from the straight line
    between its values at the ends, and an excursion from outside from its
    Brownian bridge (see _inside_span): a conflict when those times overlap.
    Exact in the limit of short steps; for steps whose planned motion is far
    from linear in the clock (curved by a |acc| dt^2 / 8 comparable to the
    drift over the step) the line is an approximation (the grid's regular
    step keeps that small).

    Only the steps where each process has an end within _NEAR of its step's
    drift deviations of its zone (nothing else can reach it) in samples
    without a conflict at an instant are examined; their bridges' uniforms
    come from one stream per block and zone, ``SeedSequence(entropy,
    spawn_key=(b, 2**20 + zone, 1))``, drawn for those steps in row order, so
    counts do not depend on ``chunk`` and the instants' draws are untouched."""
    n = sum(sizes)
    cols = job.cols
    any_instant = np.asarray(hit.any(axis=1) if hit.shape[0] > 1 else np.full(n, bool(hit.any())), dtype=bool)
    step = np.flatnonzero(cols[1:] == cols[:-1] + 1)
    if step.size == 0:
        return any_instant.copy()
    c0, c1 = cols[step], cols[step] + 1
    sds: list[FloatArray] = []
    near = np.ones((n, step.size), dtype=bool)
    for side, sd in enumerate(job.sides):
        r = sd.robot
        sigma = noise_sigma(noise, r)
        var = sigma * sigma * np.maximum(grid.tau[r][c1] - grid.tau[r][c0], 0.0)
        # per column, the reach of the steps on either side of it
        reach = np.zeros(cols.size)
        dev = _NEAR * np.sqrt(var) + DET_TOL
        np.maximum.at(reach, step, dev)
        np.maximum.at(reach, step + 1, dev)
        x = xs[side]
        close = (x > sd.lo - reach) & (x < sd.hi + reach) | inside[side]
        near &= np.broadcast_to(close[:, step] | close[:, step + 1], (n, step.size))
        sds.append(var)
    near &= ~any_instant[:, None]
    rows, ks = np.nonzero(near)
    out = any_instant.copy()
    if rows.size == 0:
        return out
    # the bridges' uniforms: per block, for its steps in row order (max, min per side)
    uni = np.empty((rows.size, 2 * len(job.sides)))
    first = blocks[0]
    block_of = rows // BLOCK
    for b_off in np.unique(block_of):
        sel = block_of == b_off
        gen = np.random.Generator(np.random.PCG64(np.random.SeedSequence(
            entropy, spawn_key=(first + int(b_off), 2**20 + zi, 1))))
        uni[sel] = gen.random((int(sel.sum()), uni.shape[1]))
    starts: list[FloatArray] = []
    ends: list[FloatArray] = []
    pos: list[tuple[FloatArray, FloatArray]] = []
    for side, sd in enumerate(job.sides):
        r = sd.robot
        x = xs[side]
        rr = rows if x.shape[0] > 1 else np.zeros(rows.size, dtype=np.intp)
        x0, x1 = x[rr, step[ks]], x[rr, step[ks] + 1]
        ins = inside[side]
        in0, in1 = ins[rr, step[ks]], ins[rr, step[ks] + 1]
        st, en = _inside_span(x0, x1, sds[side][ks], sd.lo, sd.hi, in0, in1, uni[:, 2 * side], uni[:, 2 * side + 1])
        starts.append(st)
        ends.append(en)
        pos.append((x0, x1))
    if job.band is not None:
        ia, ib = job.sides[0].robot, job.sides[1].robot
        d, c = float(job.band.offset), float(job.band.half)
        g0, g1 = pos[1][0] - pos[0][0] - d, pos[1][1] - pos[0][1] - d
        m0 = np.where((grid.s[ia][c0[ks]] > 0) | (grid.s[ib][c0[ks]] > 0), 0.0, DET_TOL)
        m1 = np.where((grid.s[ia][c1[ks]] > 0) | (grid.s[ib][c1[ks]] > 0), 0.0, DET_TOL)
        # the gap's bridge: its own quantiles, from both robots' (a sum of
        # independent uniforms modulo 1 is uniform)
        ug_max = np.mod(uni[:, 1] + uni[:, 2], 1.0)
        ug_min = np.mod(uni[:, 0] + uni[:, 3], 1.0)
        gs, ge = _inside_span(g0, g1, sds[0][ks] + sds[1][ks], -c, c, np.abs(g0) < c - m0, np.abs(g1) < c - m1,
                              ug_max, ug_min)
        starts.append(gs)
        ends.append(ge)
    overlap = np.max(np.vstack(starts), axis=0) < np.min(np.vstack(ends), axis=0)
    out[rows[overlap]] = True
    return out


def noise_sigma(noise: Noise, robot: int) -> float:
    """sigma of a robot, from its increments' scale (0 when it has none)."""
    return noise.sigma.get(robot, 0.0)
