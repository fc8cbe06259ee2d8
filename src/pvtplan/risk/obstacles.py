"""Known obstacles under noise (the paper's eq. 4-8 and Sec. 4.3).

A known obstacle is a box (t_lo, t_hi) x (p_lo, p_hi) in a robot's path-time
plane; the region to cover is where the robot, planned at q at time t, is
inside the obstacle's positions with probability > p_eps. Covers are never
smaller than the obstacle. How it looks depends on the robot's noise clock
(docs/model.md, section 3):

- ``time``: with drift std s(t) = sigma sqrt(t - t0), at time t the region is
  an open interval (c - w(t), c + w(t)) around the box centre c; its
  extension beyond the box, z(t) = w(t) - (p_hi - p_lo) / 2, grows then
  shrinks as s(t) grows. Covers (covers.py) widen the box by a certified
  largest z over (parts of) the window, clipped at 0. Before the robot's
  start (t < t0) there is no drift and the region is the box itself. A
  robot that stays is parked at its goal L with a frozen drift between that
  of its earliest arrival and s(t): a thin parking box around L (as in
  induced.py) over the times at which some such drift makes the obstacle
  likelier than p_eps.
- ``distance``: s = sigma sqrt(max(q, 0)) depends on q alone, so the region
  is the window times one fixed set of positions: one box, its position
  range the hull of that set (superlevel.py) and of the obstacle.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

import math

from ..errors import InvalidInput
from ..model import Box, Cover, Interval
from ._arrays import Array, quiet
from .bnb import _maximise
from .covers import _PARK_HALF, _WIDTH_ATOL, _WIDTH_RTOL, _check_common
from .gaussian import _half_width, _half_width_upper, _s_range, drift_std, prob_inside, region_half_width
from .presence import PAPER, RobotModel
from .superlevel import superlevel_hull

__all__ = ["PAPER_SAMPLES", "obstacle_cover", "obstacle_forbidden"]

#: Samples of the window used by the ``paper`` cover of a known obstacle.
PAPER_SAMPLES = 32


class _Obstacle:
    """A known obstacle's region for one robot (covers.ObstacleRegion)."""

    def __init__(self, box: Box, sigma: float, t0: float, p_eps: float) -> None:
        self.box, self.sigma, self.t0, self.p_eps = box, sigma, t0, p_eps
        self.t_lo, self.t_hi = box.t_lo, box.t_hi
        self.t_drift = max(box.t_lo, t0)
        self.length = box.p_hi - box.p_lo

    def extensions(self, parts: list[Interval]) -> Array:
        """Certified largest z over each part: a branch and bound over time on
        the half-width, whose bound over an s range is closed form."""
        sigma, t0, p_eps, length = self.sigma, self.t0, self.p_eps, self.length
        lo = np.array([p[0] for p in parts])
        hi = np.array([p[1] for p in parts])
        group = np.arange(len(parts), dtype=np.int64)

        def feat(t: Array) -> Array:
            return drift_std(sigma, t, t0)[None, :]

        def value(x: Array) -> Array:
            return _half_width(x[0], np.full(x.shape[1], p_eps), length)

        def upper(x_lo: Array, x_hi: Array) -> Array:
            return _half_width_upper(x_lo[0], x_hi[0], np.full(x_lo.shape[1], p_eps), length)

        res = _maximise(feat, value, upper, lo, hi, group, len(parts), atol=_WIDTH_ATOL, rtol=_WIDTH_RTOL, t_ref=t0)
        zs: Array = np.maximum(res.bound - 0.5 * length, 0.0)
        return zs

    def sampled_extension(self) -> float:
        ts = np.linspace(self.t_drift, self.t_hi, PAPER_SAMPLES)
        z = float(np.max(region_half_width(drift_std(self.sigma, ts, self.t0), self.p_eps, self.length)))
        return max(z - 0.5 * self.length, 0.0)

    def widen(self, t_lo: float, t_hi: float, z: float) -> Box:
        box = self.box
        return Box(t_lo, t_hi, box.p_lo - z, box.p_hi + z, kind=box.kind, source=box.source)


@quiet
def obstacle_cover(
    box: Box, sigma: float, t0: float, p_eps: float, cover: Cover = "safe", pieces: int = 8, *,
    model: RobotModel = PAPER, length: float | None = None, arrive: float | None = None,
) -> list[Box]:
    """Boxes covering the planned positions where a known obstacle is hit with
    probability > p_eps (paper eq. 4-8 and Sec. 4.3).

    box: the obstacle (t_lo, t_hi) x (p_lo, p_hi) in the robot's path-time plane.
    sigma: the robot's noise, >= 0 (its noise clock's units); t0: its start time, s.
    p_eps: probability bound in (0, 1).
    cover: ``paper`` one box widened by the largest extension z over
        PAPER_SAMPLES evenly spaced instants of the window (the paper's
        construction; may miss the true largest z); ``safe`` one box widened by
        a certified upper bound of the largest z; ``tight`` the window cut into
        ``pieces`` equal parts, each widened by its own certified largest z.
        On the distance clock all three give the one exact box.
    pieces: number of parts for ``tight`` (an unbounded window is not cut).
    model: the robot's presence and noise clock (default: the paper's robot).
    length: the robot's path length, m: needed when it stays at its goal on
        the time clock (its parking box).
    arrive: the earliest time the robot can arrive, s (its obstacle-free
        arrival; default t0): it cannot be parked before, nor with less drift
        than it would have then.

    z is clipped at 0: a cover is never smaller than the obstacle. sigma = 0
    (or, on the time clock, a window over before t0) returns the box
    unchanged. Returned boxes keep the obstacle's kind and source.
    """
    strategy = _check_common(sigma, p_eps, cover, pieces)
    if not isinstance(model, RobotModel):
        raise InvalidInput(f"model must be a RobotModel, got {type(model).__name__}")
    if sigma == 0.0 or box.empty:
        return [box]
    if model.noise == "distance":
        span = superlevel_hull(sigma, (box.p_lo, box.p_hi), p_eps)
        lo, hi = (box.p_lo, box.p_hi) if span is None else (min(span[0], box.p_lo), max(span[1], box.p_hi))
        return [Box(box.t_lo, box.t_hi, lo, hi, kind=box.kind, source=box.source)]
    if box.t_hi <= t0:
        return [box]
    boxes = strategy.obstacle(_Obstacle(box, sigma, t0, p_eps), pieces)
    if model.stays:
        if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0.0):
            raise InvalidInput(f"length must be the robot's path length (> 0) for a robot that stays on the "
                               f"time clock, got {length!r}")
        t_arr = t0 if arrive is None else float(arrive)
        if not (math.isfinite(t_arr) and t_arr >= t0):
            raise InvalidInput(f"arrive must be a finite time >= t0 = {t0!r}, got {arrive!r}")
        boxes.extend(_parking_box(box, sigma, t0, p_eps, float(length), t_arr))
    return boxes


def _parking_box(box: Box, sigma: float, t0: float, p_eps: float, length: float, arrive: float) -> list[Box]:
    """A thin box around the goal L over the times t >= arrive in the
    obstacle's window at which a robot parked at L with a drift in [s(arrive),
    s(t)] can be inside the obstacle with probability > p_eps."""
    half = 0.5 * (box.p_hi - box.p_lo)
    drifts = _s_range(abs(length - 0.5 * (box.p_lo + box.p_hi)), half, p_eps)
    if drifts is None or not sigma * math.sqrt(arrive - t0) < drifts[1]:
        return []
    s_a = drifts[0] / sigma
    start = max(box.t_lo, arrive, t0 + s_a * s_a)
    if not start < box.t_hi:
        return []
    return [Box(start, box.t_hi, length - _PARK_HALF, length + _PARK_HALF, kind=box.kind, source=box.source)]


@quiet
def obstacle_forbidden(
    box: Box, sigma: float, t0: float, p_eps: float, t_grid: ArrayLike, q_grid: ArrayLike, *,
    model: RobotModel = PAPER,
) -> NDArray[np.bool_]:
    """Brute-force mask [len(t_grid), len(q_grid)] of the exact region
    {(t, q) : t_lo < t < t_hi, P(q, t) > p_eps} of a known obstacle (tests,
    plots), with the drift at (t, q) of the robot's noise clock (on the time
    clock as for a robot that has not arrived)."""
    tt = np.asarray(t_grid, dtype=float)
    qq = np.asarray(q_grid, dtype=float)
    if model.noise == "distance":
        s = (sigma * np.sqrt(np.maximum(qq, 0.0)))[None, :]
    else:
        s = drift_std(sigma, tt, t0)[:, None]
    p = prob_inside(qq[None, :], s, box.p_lo, box.p_hi)
    within = ((tt > box.t_lo) & (tt < box.t_hi))[:, None]
    out: NDArray[np.bool_] = (p > p_eps) & within
    return out
