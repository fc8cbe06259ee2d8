"""Known obstacles under noise (the paper's eq. 4-8 and Sec. 4.3).

A known obstacle is a box (t_lo, t_hi) x (p_lo, p_hi) in a robot's path-time
plane. With drift std s(t), at time t the planned positions q where the
robot is inside the obstacle with probability > p_eps form an open interval
(c - w(t), c + w(t)) around the box centre c; its extension beyond the box,
z(t) = w(t) - (p_hi - p_lo) / 2, grows then shrinks as s(t) grows. Covers
(covers.py) widen the box by a certified largest z over (parts of) the
window, clipped at 0: a cover is never smaller than the obstacle. Before the
robot's start (t < t0) there is no drift and the region is the box itself.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model import Box, Cover, Interval
from ._arrays import Array, quiet
from .bnb import _maximise
from .covers import _WIDTH_ATOL, _WIDTH_RTOL, _check_common
from .gaussian import _half_width, _half_width_upper, drift_std, prob_inside, region_half_width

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
    box: Box, sigma: float, t0: float, p_eps: float, cover: Cover = "safe", pieces: int = 8
) -> list[Box]:
    """Boxes covering the planned positions where a known obstacle is hit with
    probability > p_eps (paper eq. 4-8 and Sec. 4.3).

    box: the obstacle (t_lo, t_hi) x (p_lo, p_hi) in the robot's path-time plane.
    sigma: the robot's noise, m/sqrt(s), >= 0; t0: its start time, s.
    p_eps: probability bound in (0, 1).
    cover: ``paper`` one box widened by the largest extension z over
        PAPER_SAMPLES evenly spaced instants of the window (the paper's
        construction; may miss the true largest z); ``safe`` one box widened by
        a certified upper bound of the largest z; ``tight`` the window cut into
        ``pieces`` equal parts, each widened by its own certified largest z.
    pieces: number of parts for ``tight`` (an unbounded window is not cut).

    z is clipped at 0: a cover is never smaller than the obstacle. sigma = 0
    (or a window over before t0) returns the box unchanged. Returned boxes
    keep the obstacle's kind and source.
    """
    strategy = _check_common(sigma, p_eps, cover, pieces)
    if sigma == 0.0 or box.empty or box.t_hi <= t0:
        return [box]
    return strategy.obstacle(_Obstacle(box, sigma, t0, p_eps), pieces)


@quiet
def obstacle_forbidden(
    box: Box, sigma: float, t0: float, p_eps: float, t_grid: ArrayLike, q_grid: ArrayLike
) -> NDArray[np.bool_]:
    """Brute-force mask [len(t_grid), len(q_grid)] of the exact region
    {(t, q) : t_lo < t < t_hi, P(q, t) > p_eps} of a known obstacle (tests, plots)."""
    tt = np.asarray(t_grid, dtype=float)
    qq = np.asarray(q_grid, dtype=float)
    s = drift_std(sigma, tt, t0)[:, None]
    p = prob_inside(qq[None, :], s, box.p_lo, box.p_hi)
    within = ((tt > box.t_lo) & (tt < box.t_hi))[:, None]
    out: NDArray[np.bool_] = (p > p_eps) & within
    return out
