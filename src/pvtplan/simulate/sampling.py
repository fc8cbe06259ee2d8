"""The sampling engine of :func:`pvtplan.simulate.simulate`: the time grid, the
zone jobs, the Brownian draws chunk by chunk and the conflict tally.

Names here are the steps that :func:`pvtplan.simulate.simulate` runs in order:
:func:`time_grid`, :func:`zone_jobs`, :func:`noise_columns`, :func:`sample_chunks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import ConflictZone, Interval, Scenario, Trajectory
from ..tolerances import DET_TOL
from ..verify import drift_sigma, event_times, fine_grid

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
ZoneItems = Sequence[tuple[tuple[str, str], int, ConflictZone]]

#: Samples per random stream; a chunk is a whole number of blocks.
BLOCK = 100

_REACH = 8.0  # drift standard deviations beyond which a zone is out of reach
_CHUNK_BYTES = 32 * 2**20  # working-set target of one chunk


@dataclass(frozen=True)
class Fleet:
    """The robots in scenario order (robot k is index k everywhere below)."""

    index: dict[str, int]
    sigma: list[float]
    traj: list[Trajectory]

    @staticmethod
    def of(scenario: Scenario, trajs: Mapping[str, Trajectory]) -> "Fleet":
        robots = scenario.robots
        return Fleet({r.id: k for k, r in enumerate(robots)}, [r.sigma for r in robots], [trajs[r.id] for r in robots])


@dataclass(frozen=True)
class Grid:
    """The time grid, and per robot its planned positions and drift standard
    deviations there, and the first column at or after its start."""

    times: FloatArray
    q: list[FloatArray]
    s: list[FloatArray]
    start_col: list[int]


@dataclass
class _Side:
    """One robot's half of one zone, restricted to the zone's reachable columns."""

    robot: int
    lo: float
    hi: float
    c0: int
    c1: int


@dataclass
class ZoneJob:
    key: tuple[str, str]
    index: int
    zone: ConflictZone
    sides: tuple[_Side, _Side] | None  # None: out of reach during the whole window
    analytic: tuple[float, float]
    peak_col: int


@dataclass(frozen=True)
class Noise:
    """Per noisy robot, the grid columns its Brownian path is drawn at and the
    standard deviation of each increment (from its start to the first, then
    between consecutive columns)."""

    cols: dict[int, NDArray[np.intp]]
    step_sd: dict[int, FloatArray]


@dataclass
class Tally:
    """Conflict counts so far: per zone and grid instant, per zone / pair /
    fleet the number of samples with a conflict at some instant."""

    counts: list[NDArray[np.int64]]
    zone_any: list[int]
    pair_any: dict[tuple[str, str], int]
    fleet_any: int = 0


def _reach(q: FloatArray, s: FloatArray, lo: float, hi: float) -> BoolArray:
    noisy = s > 0
    near = (q > lo - _REACH * s) & (q < hi + _REACH * s)
    exact = (q > lo + DET_TOL) & (q < hi - DET_TOL)
    return np.asarray(np.where(noisy, near, exact), dtype=bool)


def time_grid(
    fleet: Fleet,
    window: Interval,
    step: float,
    zone_list: ZoneItems,
    analytic: Sequence[tuple[float, float]],
) -> Grid:
    """The regular grid over the window merged with the starts, the analytic
    peak instants and every zone crossing (see the module docstring)."""
    tr, sig = fleet.traj, fleet.sigma
    extra: list[FloatArray] = [np.array([t.t_start for t in tr], dtype=float)]
    for (_key, _k, z), peak in zip(zone_list, analytic):
        ia, ib = fleet.index[z.a], fleet.index[z.b]
        extra.append(np.array([peak[1]]))
        extra.append(event_times([(tr[ia], z.zone_a), (tr[ib], z.zone_b)]))
    times = fine_grid(window[0], window[1], step, np.concatenate(extra))
    return Grid(
        times,
        [t.position(times) for t in tr],
        [drift_sigma(sig[i], tr[i].t_start, times) for i in range(len(tr))],
        [int(np.searchsorted(times, t.t_start)) for t in tr],
    )


def zone_jobs(
    fleet: Fleet,
    grid: Grid,
    zone_list: ZoneItems,
    analytic: Sequence[tuple[float, float]],
) -> list[ZoneJob]:
    """Per zone, the columns where both robots can be inside it (a zone whose
    robots are never both within reach gets no columns and no samples)."""
    jobs: list[ZoneJob] = []
    for (key, k, z), peak in zip(zone_list, analytic):
        ia, ib = fleet.index[z.a], fleet.index[z.b]
        both = _reach(grid.q[ia], grid.s[ia], *z.zone_a) & _reach(grid.q[ib], grid.s[ib], *z.zone_b)
        cols = np.flatnonzero(both)
        sides = None
        if cols.size:
            c0, c1 = int(cols[0]), int(cols[-1]) + 1
            sides = (_Side(ia, z.zone_a[0], z.zone_a[1], c0, c1), _Side(ib, z.zone_b[0], z.zone_b[1], c0, c1))
        jobs.append(ZoneJob(key, k, z, sides, peak, int(np.searchsorted(grid.times, peak[1]))))
    return jobs


def noise_columns(fleet: Fleet, grid: Grid, jobs: Sequence[ZoneJob]) -> Noise:
    """Each noisy robot's Brownian path is drawn only at the columns some zone
    needs (from its start on): a first N(0, t - t0) draw, then independent
    increments between needed columns -- exact in law at those instants, and
    always the same count per sample."""
    needed: dict[int, list[NDArray[np.intp]]] = {}
    for job in jobs:
        if job.sides is None:
            continue
        for sd in job.sides:
            first = max(sd.c0, grid.start_col[sd.robot])
            if fleet.sigma[sd.robot] > 0 and sd.c1 > first:
                needed.setdefault(sd.robot, []).append(np.arange(first, sd.c1))
    cols_of = {i: np.unique(np.concatenate(parts)) for i, parts in needed.items()}
    tr, sig, times = fleet.traj, fleet.sigma, grid.times
    step_sd = {i: np.sqrt(np.diff(np.concatenate([[tr[i].t_start], times[c]]))) * sig[i] for i, c in cols_of.items()}
    return Noise(cols_of, step_sd)


def tested_cells(jobs: Sequence[ZoneJob]) -> int:
    """m, the number of (zone, instant) cells sampled: the Bonferroni divisor."""
    return max(1, sum(j.sides[0].c1 - j.sides[0].c0 for j in jobs if j.sides is not None))


def _blocks_per_chunk(chunk: int, noise: Noise, jobs: Sequence[ZoneJob]) -> int:
    """Whole blocks per chunk: ``chunk`` rounded up, lowered to keep the working set near _CHUNK_BYTES."""
    per_sample = 8 * (3 * max([c.size for c in noise.cols.values()], default=1)) + sum(
        2 * (j.sides[0].c1 - j.sides[0].c0) for j in jobs if j.sides is not None
    )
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
    tally = Tally([np.zeros(grid.times.size, dtype=np.int64) for _ in jobs], [0] * len(jobs), {k: 0 for k in pair_keys})
    noiseless = _noiseless_inside(fleet, grid, jobs)
    blocks_per_chunk = _blocks_per_chunk(chunk, noise, jobs)
    n_blocks = math.ceil(samples / BLOCK)
    done = 0
    for first_block in range(0, n_blocks, blocks_per_chunk):
        blocks = range(first_block, min(n_blocks, first_block + blocks_per_chunk))
        sizes = [min(BLOCK, samples - b * BLOCK) for b in blocks]
        inside = _noisy_sides(grid, jobs, noise, blocks, sizes, entropy, noiseless)
        _tally_chunk(tally, jobs, inside, sum(sizes))
        done += sum(sizes)
        if progress is not None:
            progress(done, samples)
    return tally


def _noiseless_inside(fleet: Fleet, grid: Grid, jobs: Sequence[ZoneJob]) -> dict[tuple[int, int], BoolArray]:
    """(zone, side) -> inside over the zone's columns, one row for every sample,
    for the sides whose robot has no noise there (the same in every chunk)."""
    out: dict[tuple[int, int], BoolArray] = {}
    for zi, job in enumerate(jobs):
        if job.sides is None:
            continue
        for side_no, sd in enumerate(job.sides):
            if fleet.sigma[sd.robot] == 0 or sd.c1 <= grid.start_col[sd.robot]:
                qq = grid.q[sd.robot][sd.c0 : sd.c1]
                out[(zi, side_no)] = ((qq > sd.lo + DET_TOL) & (qq < sd.hi - DET_TOL))[None, :]
    return out


def _noisy_sides(
    grid: Grid,
    jobs: Sequence[ZoneJob],
    noise: Noise,
    blocks: range,
    sizes: Sequence[int],
    entropy: int | Sequence[int],
    noiseless: Mapping[tuple[int, int], BoolArray],
) -> dict[tuple[int, int], BoolArray]:
    """(zone, side) -> inside, samples x zone columns, for one chunk: each noisy
    robot's drift drawn block by block from its own stream, then every side of
    that robot read off it."""
    n = sum(sizes)
    inside: dict[tuple[int, int], BoolArray] = dict(noiseless)
    for i, cols in noise.cols.items():
        w = np.empty((n, cols.size))
        row = 0
        for b, nb in zip(blocks, sizes):
            gen = np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy, spawn_key=(b, i))))
            w[row : row + nb] = gen.standard_normal((nb, cols.size))
            row += nb
        w *= noise.step_sd[i]
        np.cumsum(w, axis=1, out=w)
        for zi, job in enumerate(jobs):
            if job.sides is None:
                continue
            for side_no, sd in enumerate(job.sides):
                if sd.robot != i or (zi, side_no) in inside:
                    continue
                inside[(zi, side_no)] = _noisy_inside(grid.q[i], w, cols, sd)
        del w
    return inside


def _tally_chunk(tally: Tally, jobs: Sequence[ZoneJob], inside: Mapping[tuple[int, int], BoolArray], n: int) -> None:
    """Add one chunk's conflicts (both sides inside at once) to the tally."""
    chunk_pair = {key: np.zeros(n, dtype=bool) for key in tally.pair_any}
    for zi, job in enumerate(jobs):
        if job.sides is None:
            continue
        c = inside[(zi, 0)] & inside[(zi, 1)]
        c0, c1 = job.sides[0].c0, job.sides[0].c1
        if c.shape[0] == 1:  # both noiseless: one row stands for every sample
            tally.counts[zi][c0:c1] += c[0].astype(np.int64) * n
            hit: BoolArray = np.full(n, bool(c.any()))
        else:
            tally.counts[zi][c0:c1] += c.sum(axis=0)
            hit = np.asarray(c.any(axis=1), dtype=bool)
        tally.zone_any[zi] += int(hit.sum())
        chunk_pair[job.key] |= hit
    chunk_fleet = np.zeros(n, dtype=bool)
    for key, hit in chunk_pair.items():
        tally.pair_any[key] += int(hit.sum())
        chunk_fleet |= hit
    tally.fleet_any += int(chunk_fleet.sum())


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
