"""Trajectories, zones and box checks shared by the tests of pvtplan.risk."""

from __future__ import annotations

import numpy as np

from pvtplan import risk
from pvtplan.model import Box, Segment, Trajectory

#: Slack (relative) at box edges for rounding of brute-force probabilities.
SLACK = 1e-9


def traj(t0: float, v0: float, pieces: list[tuple[float, float]]) -> Trajectory:
    """A trajectory from p = 0 at t0 with speed v0 through (acceleration, duration) pieces."""
    segs = []
    t, p, v = t0, 0.0, v0
    for a, dt in pieces:
        seg = Segment(t, p, v, a, dt)
        segs.append(seg)
        t, p, v = seg.t_end, seg.p_end, max(seg.v_end, 0.0)
    return Trajectory(tuple(segs))


def random_traj(rng: np.random.Generator) -> Trajectory:
    """A few constant-acceleration pieces, never reversing, sometimes waiting or stopping."""
    t0 = float(rng.uniform(0.0, 3.0))
    v0 = float(rng.choice([0.0, rng.uniform(0.0, 2.5)]))
    v = v0
    pieces: list[tuple[float, float]] = []
    for _ in range(int(rng.integers(1, 5))):
        if rng.random() < 0.15:
            if v > 0.0:
                pieces.append((-v / 0.5, 0.5))  # brake to a stop, then wait
                v = 0.0
            pieces.append((0.0, float(rng.uniform(0.5, 4.0))))
            continue
        a = float(rng.uniform(-2.0, 2.0))
        dt = float(rng.uniform(0.3, 3.0))
        if a < 0.0 and v + a * dt < 0.0:
            if v > 0.0:
                dt = -v / a
            else:
                a = -a
        pieces.append((a, dt))
        v = max(v + a * dt, 0.0)
    return traj(t0, v0, pieces)



def inside_mask(tr: Trajectory, zone: tuple[float, float], ts: np.ndarray) -> np.ndarray:
    p = tr.position(ts)
    return (zone[0] < p) & (p < zone[1])



def inside_any(boxes: list[Box], t: np.ndarray, q: np.ndarray) -> np.ndarray:
    hit = np.zeros(t.shape, dtype=bool)
    for b in boxes:
        st = SLACK * (1.0 + abs(t))
        sq = SLACK * (1.0 + abs(q))
        hit |= (t > b.t_lo - st) & (t < b.t_hi + st) & (q > b.p_lo - sq) & (q < b.p_hi + sq)
    return hit


def area(boxes: list[Box]) -> float:
    return float(sum((b.t_hi - b.t_lo) * (b.p_hi - b.p_lo) for b in boxes))



def random_pair(rng: np.random.Generator) -> tuple[Trajectory, float, tuple[float, float], Trajectory, float, tuple[float, float]]:
    tr_i, tr_j = random_traj(rng), random_traj(rng)
    li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
    ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
    aj = float(rng.uniform(-1.0, tr_j.path_length + 1.0))
    si = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.15, 0.85]))
    sj = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.15, 0.85]))
    return tr_i, si, (ai, ai + li), tr_j, sj, (aj, aj + lj)


def dense_product(tr_i: Trajectory, si: float, zi: tuple[float, float], tr_j: Trajectory, sj: float,
                   zj: tuple[float, float]) -> float:
    t_end = max(tr_i.arrival_time, tr_j.arrival_time)
    ts = np.concatenate((np.linspace(-5.0, t_end + 20.0, 60001), np.geomspace(t_end + 20.0, 1e6, 4000)))
    dense = risk.zone_probability(tr_i, si, zi, ts) * risk.zone_probability(tr_j, sj, zj, ts)
    return float(dense.max())

