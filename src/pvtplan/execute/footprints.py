"""World poses of many robots at once, and an exact, vectorised rectangle-overlap test.

:class:`Paths` holds every robot's polyline in one table so that the world
position and heading of all robots in all runs (an array of shape
``runs x robots`` of arc lengths) come from one ``searchsorted``: each robot's
vertex arc lengths are shifted by ``k * STRIDE`` so that the robots' tables do
not interleave. Outside ``[0, L]`` the end segments extend straight, as in
:mod:`pvtplan.geometry`; at a vertex the heading is that of the segment leaving
it (also as there).

:func:`overlap` is the separating-axis test of two oriented rectangles: they
overlap (with positive area) exactly when none of the four edge directions
separates their projections. Touching rectangles do not overlap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from ..model import Robot

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: m. Robot k's arc lengths are stored as ``s + k * STRIDE``; far longer than any
#: path plus the stretch beyond it that a noisy position can reach.
STRIDE = 1.0e7

#: m. Projections closer than this to touching count as touching, not overlapping.
TOUCH_TOL = 1e-9


@dataclass(frozen=True)
class Paths:
    """Every robot's polyline, as one table (robot k is column k everywhere).

    starts: (n_vertices,) shifted arc length of each vertex that starts a
        segment, robots one after the other.
    first, last: (robots,) index into ``starts`` of each robot's first and
        last segment.
    origin, direction: (n_vertices, 2) start point and unit direction of each segment.
    heading: (n_vertices,) direction of each segment, radians.
    """

    starts: FloatArray
    first: NDArray[np.intp]
    last: NDArray[np.intp]
    origin: FloatArray
    direction: FloatArray
    heading: FloatArray

    @staticmethod
    def of(robots: Sequence[Robot]) -> "Paths":
        starts: list[float] = []
        first: list[int] = []
        last: list[int] = []
        origin: list[FloatArray] = []
        direction: list[FloatArray] = []
        for k, r in enumerate(robots):
            pts = np.asarray(r.path, dtype=float)
            steps = np.diff(pts, axis=0)
            lengths = np.hypot(steps[:, 0], steps[:, 1])
            keep = lengths > 0.0
            pts0, steps, lengths = pts[:-1][keep], steps[keep], lengths[keep]
            cum = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
            first.append(len(starts))
            starts.extend((cum + k * STRIDE).tolist())
            last.append(len(starts) - 1)
            origin.extend(pts0)
            direction.extend(steps / lengths[:, None])
        d = np.asarray(direction, dtype=float)
        return Paths(
            np.asarray(starts, dtype=float),
            np.asarray(first, dtype=np.intp),
            np.asarray(last, dtype=np.intp),
            np.asarray(origin, dtype=float),
            d,
            np.arctan2(d[:, 1], d[:, 0]),
        )

    def segment(self, s: FloatArray) -> NDArray[np.intp]:
        """Segment index of arc lengths ``s`` (shape ``(..., robots)``)."""
        k = np.arange(self.first.size)
        shifted = s + k * STRIDE
        idx = np.searchsorted(self.starts, shifted, side="right") - 1
        out: NDArray[np.intp] = np.clip(idx, self.first, self.last)
        return out

    def poses(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World points (shape ``s.shape + (2,)``) and unit tangents (same shape)
        of arc lengths ``s`` (shape ``(..., robots)``)."""
        seg = self.segment(s)
        k = np.arange(self.first.size)
        along = s + k * STRIDE - self.starts[seg]
        d = self.direction[seg]
        points: FloatArray = self.origin[seg] + along[..., None] * d
        return points, d


def overlap(
    ca: FloatArray, ua: FloatArray, la: FloatArray | float, wa: FloatArray | float,
    cb: FloatArray, ub: FloatArray, lb: FloatArray | float, wb: FloatArray | float,
) -> BoolArray:
    """Whether rectangle A (centre ``ca``, unit axis ``ua``, half-length ``la``
    along it, half-width ``wa`` across) and rectangle B overlap with positive
    area. Centres and axes have shape ``(..., 2)``; half-extents broadcast
    against ``(...)``."""
    dx = cb[..., 0] - ca[..., 0]
    dy = cb[..., 1] - ca[..., 1]
    ax, ay = ua[..., 0], ua[..., 1]
    bx, by = ub[..., 0], ub[..., 1]
    c = np.abs(ax * bx + ay * by)  # |cos| of the angle between the axes
    s = np.abs(ax * by - ay * bx)  # |sin|
    tol = TOUCH_TOL
    # A's axes: along (ax, ay) and across (-ay, ax); then B's
    sep = np.abs(dx * ax + dy * ay) >= la + lb * c + wb * s - tol
    sep |= np.abs(-dx * ay + dy * ax) >= wa + lb * s + wb * c - tol
    sep |= np.abs(dx * bx + dy * by) >= lb + la * c + wa * s - tol
    sep |= np.abs(-dx * by + dy * bx) >= wb + la * s + wa * c - tol
    return ~sep
