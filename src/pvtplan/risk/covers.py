"""Covers: how a forbidden region becomes boxes the planner avoids (DESIGN.md section 3).

Both kinds of region are, at each time t, an open interval of planned
positions around a centre, over a time window: a known obstacle widened by
the noise (obstacles.py, the paper's eq. 4-8) and the region one robot's plan
forbids to another (induced.py, eq. 12-15). A region supplies the maths (its
windows, certified largest half-widths over time ranges); a cover only
chooses the boxes:

- ``paper``: the paper's construction as its text gives it, for reproducing
  its figures; not always a cover of the region (tests show a case);
- ``safe`` (default): one box per connected piece of the window, as wide as
  the certified largest half-width over the piece: a true cover;
- ``tight``: each piece cut into ``pieces`` equal parts, each with its own
  certified largest half-width: still a true cover, less conservative.

Each cover is a strategy class in COVER_STRATEGIES, keyed by the model's
Cover literal; a new cover is one class here.

Tolerances. Every half-width in a ``safe`` or ``tight`` box is a certified
upper bound of the true largest half-width over the box's time range, at most
max(_WIDTH_ATOL, _WIDTH_RTOL * h) above it (the largest sampled half-width
widened by the tolerance, certified by the bound of every discarded
interval). A box never contains an empty part of the region.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar, Mapping, Protocol

import numpy as np

from ..errors import InvalidInput
from ..model import Box, Cover, Interval
from ._arrays import Array

__all__ = ["COVER_STRATEGIES", "CoverStrategy", "PaperCover", "SafeCover", "TightCover"]

#: Tolerances of the searches for the largest half-width of a region: the
#: width used in a box is a certified upper bound, at most this far above the
#: true largest half-width (m, relative).
_WIDTH_ATOL = 1e-6
_WIDTH_RTOL = 1e-4
#: Half-height of a parking box around a staying robot's goal, m (induced.py,
#: obstacles.py): far above the planner's touching tolerances
#: (tolerances.CUT_TOL), far below anything physical, so that it only keeps
#: the robot from standing at its goal then.
_PARK_HALF = 1e-4


class InducedRegion(Protocol):
    """The region robot i's plan forbids to robot j (induced.py)."""

    #: the connected pieces of i's active window {P_i > p_eps}, in order
    windows: list[Interval]

    def boxes(self, parts: list[Interval]) -> list[Box]:
        """One box per part (within the windows), as wide as the certified
        largest half-width over it; empty parts dropped, equal neighbours joined."""
        ...

    def peak_box(self) -> list[Box]:
        """The paper's eq. 13-15: the windows' hull, as wide as the region at
        the instant where P_i peaks."""
        ...


class ObstacleRegion(Protocol):
    """A known obstacle's region (obstacles.py): the box widened by z(t) >= 0."""

    t_lo: float  #: the obstacle's time window (t_lo, t_hi)
    t_hi: float
    t_drift: float  #: from here on the robot has drift (max(t_lo, t0))

    def extensions(self, parts: list[Interval]) -> Array:
        """Certified largest z over each part (each within [t_lo, t_hi])."""
        ...

    def sampled_extension(self) -> float:
        """The largest z over PAPER_SAMPLES instants of [t_drift, t_hi] (finite t_hi)."""
        ...

    def widen(self, t_lo: float, t_hi: float, z: float) -> Box:
        """The obstacle over (t_lo, t_hi), widened by z on each side."""
        ...


class CoverStrategy(ABC):
    """How a cover turns a region into boxes."""

    name: ClassVar[Cover]

    @abstractmethod
    def induced(self, region: InducedRegion, pieces: int) -> list[Box]:
        """Boxes covering an induced region (its windows are not empty)."""

    @abstractmethod
    def obstacle(self, region: ObstacleRegion, pieces: int) -> list[Box]:
        """Boxes covering a known obstacle's region (the robot has drift in it)."""


class PaperCover(CoverStrategy):
    """The paper's rectangles. Induced (eq. 13-15): from the first to the last
    root of P_i = p_eps, half-width at the single instant where P_i peaks,
    with s_j at that instant. Obstacle (its published code): one box widened
    by the largest z over PAPER_SAMPLES evenly spaced instants of the window
    (may miss the true largest z; an unbounded window is covered as safe)."""

    name = "paper"

    def induced(self, region: InducedRegion, pieces: int) -> list[Box]:
        return region.peak_box()

    def obstacle(self, region: ObstacleRegion, pieces: int) -> list[Box]:
        if not math.isfinite(region.t_hi):
            return SafeCover().obstacle(region, pieces)
        return [region.widen(region.t_lo, region.t_hi, region.sampled_extension())]


class SafeCover(CoverStrategy):
    """One box per connected piece of the window, certified widest."""

    name = "safe"

    def induced(self, region: InducedRegion, pieces: int) -> list[Box]:
        return region.boxes(region.windows)

    def obstacle(self, region: ObstacleRegion, pieces: int) -> list[Box]:
        z = region.extensions([(region.t_drift, region.t_hi)])
        return [region.widen(region.t_lo, region.t_hi, float(z[0]))]


class TightCover(CoverStrategy):
    """Each piece of the window cut into ``pieces`` equal parts, each
    certified widest on its own (an unbounded piece is not cut)."""

    name = "tight"

    def induced(self, region: InducedRegion, pieces: int) -> list[Box]:
        return region.boxes([p for w in region.windows for p in _equal_pieces(w[0], w[1], pieces)])

    def obstacle(self, region: ObstacleRegion, pieces: int) -> list[Box]:
        parts = _equal_pieces(region.t_drift, region.t_hi, pieces)
        if region.t_drift > region.t_lo:
            # before the robot starts there is no drift: the obstacle itself
            parts = [(region.t_lo, region.t_drift)] + parts
        zs = region.extensions(parts)
        return _join_equal([region.widen(p[0], p[1], float(z)) for p, z in zip(parts, zs)])


COVER_STRATEGIES: Mapping[Cover, CoverStrategy] = {s.name: s for s in (PaperCover(), SafeCover(), TightCover())}


def _check_common(sigma: float, p_eps: float, cover: Cover, pieces: int, who: str = "") -> CoverStrategy:
    """Check the arguments every cover takes; the cover's strategy."""
    if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"{who}sigma must be a finite number >= 0, got {sigma!r}")
    if not (isinstance(p_eps, (int, float)) and 0.0 < p_eps < 1.0):
        raise InvalidInput(f"p_eps must be in (0, 1), got {p_eps!r}")
    if not (isinstance(cover, str) and cover in COVER_STRATEGIES):
        raise InvalidInput(f"cover must be one of {tuple(COVER_STRATEGIES)}, got {cover!r}")
    if not (isinstance(pieces, int) and pieces >= 1):
        raise InvalidInput(f"pieces must be an integer >= 1, got {pieces!r}")
    return COVER_STRATEGIES[cover]


def _equal_pieces(lo: float, hi: float, pieces: int) -> list[Interval]:
    if pieces == 1 or not math.isfinite(hi) or not math.isfinite(lo):
        return [(lo, hi)]
    edges = np.linspace(lo, hi, pieces + 1)
    return [(float(edges[k]), float(edges[k + 1])) for k in range(pieces)]


def _join_equal(boxes: list[Box]) -> list[Box]:
    """Join neighbouring boxes (in time) with the same position range."""
    out: list[Box] = []
    for bx in boxes:
        if out and out[-1].t_hi == bx.t_lo and (out[-1].p_lo, out[-1].p_hi) == (bx.p_lo, bx.p_hi):
            prev = out.pop()
            bx = Box(prev.t_lo, bx.t_hi, bx.p_lo, bx.p_hi, kind=bx.kind, source=bx.source)
        out.append(bx)
    return out
