"""Trajectories, zones, robot models, reference probabilities and box checks
shared by the tests of pvtplan.risk.

The reference probabilities (ref_prob, ref_pair) follow docs/model.md
sections 2-3 directly (Trajectory.at for the planned position, the clock by
its formula, scipy's normal CDF) and use nothing of pvtplan.risk, so that
the tests compare risk against an independent evaluation.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.special import ndtr

from pvtplan import risk
from pvtplan.model import Box, Segment, Trajectory
from pvtplan.risk import PAPER, RobotModel

#: Every combination of noise clock, presence at the start and at the goal.
MODELS = tuple(RobotModel(n, s, g) for n, s, g in itertools.product(("time", "distance"), ("present", "absent"),
                                                                       ("stay", "leave")))


def random_model(rng: np.random.Generator) -> RobotModel:
    return MODELS[int(rng.integers(len(MODELS)))]


def ref_std(tr: Trajectory, sigma: float, ts: np.ndarray, model: RobotModel = PAPER) -> np.ndarray:
    """Drift std by the model's definition: sigma sqrt(tau(t))."""
    ts = np.asarray(ts, dtype=float)
    if model.noise == "time":
        tau = np.clip(ts, tr.t_start, tr.arrival_time) - tr.t_start
    else:
        tau = np.maximum(tr.position(ts), 0.0)
    return sigma * np.sqrt(tau)


def ref_prob(tr: Trajectory, sigma: float, zone: tuple[float, float], ts: np.ndarray,
             model: RobotModel = PAPER, det_tol: float = 0.0) -> np.ndarray:
    """P(t) by the model's definition: Gaussian mass of the zone around the
    planned position while the robot exists, 0 otherwise; without drift the
    indicator of the zone narrowed by det_tol."""
    ts = np.asarray(ts, dtype=float)
    q = tr.position(ts)
    s = ref_std(tr, sigma, ts, model)
    a, b = zone
    with np.errstate(all="ignore"):
        p = ndtr((b - q) / s) - ndtr((a - q) / s)
    p = np.where(s > 0.0, np.maximum(p, 0.0), ((a + det_tol < q) & (q < b - det_tol)).astype(float))
    exists = np.ones(ts.shape, dtype=bool)
    if model.at_start == "absent":
        exists &= ts >= tr.t_start
    if model.at_goal == "leave":
        exists &= ts <= tr.arrival_time
    return np.where(exists, p, 0.0)


def ref_grid(*trs: Trajectory, tail: float = 60.0) -> np.ndarray:
    """Dense times over the trajectories' span, a margin before and after, and
    every start and arrival with instants just beside it."""
    t_lo = min(tr.t_start for tr in trs) - 5.0
    t_hi = max(tr.arrival_time for tr in trs) + tail
    marks = [t for tr in trs for t in (tr.t_start, tr.arrival_time)]
    near = np.concatenate([m + np.array([-1e-9, 0.0, 1e-9]) for m in marks])
    return np.sort(np.concatenate((np.linspace(t_lo, t_hi, 40001), near, [t_hi + 1e4])))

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



def random_pair(rng: np.random.Generator
                ) -> tuple[Trajectory, float, tuple[float, float], Trajectory, float, tuple[float, float]]:
    tr_i, tr_j = random_traj(rng), random_traj(rng)
    li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
    ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
    aj = float(rng.uniform(-1.0, tr_j.path_length + 1.0))
    si = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.15, 0.85]))
    sj = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.15, 0.85]))
    return tr_i, si, (ai, ai + li), tr_j, sj, (aj, aj + lj)


def dense_product(tr_i: Trajectory, si: float, zi: tuple[float, float], tr_j: Trajectory, sj: float,
                  zj: tuple[float, float], mi: RobotModel = PAPER, mj: RobotModel = PAPER) -> float:
    """The largest pair probability on a dense grid, by the reference (with the
    pair-check tolerance)."""
    ts = ref_grid(tr_i, tr_j)
    dense = (ref_prob(tr_i, si, zi, ts, mi, det_tol=risk.DET_TOL)
             * ref_prob(tr_j, sj, zj, ts, mj, det_tol=risk.DET_TOL))
    return float(dense.max())

