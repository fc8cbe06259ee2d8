"""Paths, footprints, swept areas and conflict zones.

A path is a polyline ``((x0, y0), (x1, y1), ...)`` in metres, parametrised by
arc length ``s``. A robot's *footprint* at position ``p`` is a rectangle,
``length`` along the path by ``width`` across, centred on the path point at
``p`` and turned along the tangent there. Positions outside ``[0, L]`` lie on
the straight extensions of the end segments (the robot coming in before its
start, or running on past its goal).

The *swept area* of a robot is the union of its footprints for ``p`` in
``[0, L]``. It is built conservatively (it contains the true swept set):

- each segment contributes the rectangle swept by the footprint sliding along
  it, i.e. the segment lengthened by ``length/2`` at both ends and widened by
  ``width/2`` on both sides (at the path's ends this is exactly the
  ``length/2`` overhang before the start and past the goal);
- each interior vertex contributes a disc of radius
  ``R = hypot(length/2, width/2)`` around it, drawn as a *circumscribed*
  polygon so that it contains the true disc. The footprint's heading jumps at
  a corner; whatever way the robot turns there (in place, at any heading in
  between), its footprint stays inside that disc.

*Conflict zones*: each connected piece of ``swept(a) & swept(b)`` with
positive area gives one :class:`~pvtplan.model.ConflictZone`, whose
``zone_a`` is an interval containing every position ``p`` at which a's
footprint meets the piece (and likewise ``zone_b``). Two robots whose
footprints overlap must both be in the zones of one piece, so the zone boxes
are a conservative model of contact. For one straight segment the interval is
exact: project the piece's part inside the segment's swept rectangle onto the
segment axis, ``[min - length/2, max + length/2]``. A polyline takes the hull
of those per-segment intervals (each clipped to its segment's range of ``p``)
plus the vertex positions whose corner disc meets the piece.

Zones are *not* clipped to ``[0, L]``: a zone starting below 0 means the robot
starts with its footprint already in (or next to) the piece. They are limited
to ``[-length, L + length]``, the positions at which a footprint on the
extended end segments can still reach the swept area's end caps; positions
further out are not part of the geometric model.

*Headway bands*: a piece that holds a stretch of the two centre lines
driven in the same direction (a shared lane, a merge, a diverge) is a
*following zone*: its ConflictZone carries a :class:`~pvtplan.model.Band`
``(offset d, half c)``, d such that p_b = p_a + d on the shared stretch, and
c a certified upper bound of |p_b - p_a - d| over every pair of positions at
which the footprints (the swept model's segment rectangles and corner
discs) overlap within the piece; so in that piece the robots can touch only
when |p_b - p_a - d| < c. On a straight stretch c = (length_a + length_b)/2;
an approach at an angle, or a shared corner, widens it. It is computed
exactly per pair of segment rectangles (the contact positions form a convex
polygon in the (p_a, p_b) plane) and by the disc's reach for corners (see
_band_half). Head-on stretches, crossings, and pieces whose shared stretches
disagree on d get no band (whole-piece exclusion), nor does a band that
would not narrow the zone.

Pieces thinner than :data:`THICKNESS_TOL` (``2 * area / perimeter``) are
treated as touching, not overlapping: robots at exactly ``(w_a + w_b)/2``
apart side by side never conflict.

The ``"paper"`` zone model (the paper's Section 4.1, as used in its
experiments) replaces the geometric interval of a piece by
``p_v +- (own length + other's width / 2)`` around each point ``v`` where the
two centre lines cross inside it (2.5 m for 2 m x 1 m robots, against the
geometric 1.5 m at 90 degrees). Pieces with no crossing point, or where the
centre lines share a collinear stretch (merging or following lanes, end to
end joins), keep their geometric zone. The paper model is *not* conservative
at shallow angles: below about 37 degrees (for 2 x 1 robots) its interval is
shorter than the geometric one.

This module knows nothing of planners or probability.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString, Polygon
from shapely.geometry import Point as ShapelyPoint
from shapely.validation import explain_validity

from .errors import InvalidInput, PvtplanError
from .model import ZONE_MODELS, Band, ConflictZone, Interval, Point, Robot, Scenario

__all__ = [
    "MIN_ZONE_HALF",
    "THICKNESS_TOL",
    "Crossing",
    "arc_lengths",
    "centreline_crossings",
    "conflict_zones",
    "floor_polygon",
    "footprint",
    "path_length",
    "point_at",
    "points_at",
    "polygon_interval",
    "scenario_zones",
    "swept_area",
    "tangent_at",
    "turns",
]

THICKNESS_TOL = 1e-9
"""Pieces of overlap thinner than this (m, as 2 * area / perimeter) count as touching."""

MIN_ZONE_HALF = 1e-3
"""m. A zone (or a floor polygon's interval) is at least twice this wide: one
met at a single position (a corner's turning disc) is widened around it."""

_DISC_SIDES = 32
_CONTACT_TOL = 1e-7  # m: how near a centre-line contact must be to a piece to belong to it
_PARALLEL_TOL = 1e-12  # |sin(angle)| below which two segments count as parallel

Path = Sequence[Point] | Sequence[Sequence[float]]


# --------------------------------------------------------------------------
# Polylines


@dataclass(frozen=True)
class _Line:
    """A polyline without zero-length segments, with its arc-length table."""

    pts: NDArray[np.float64]  # (n, 2) vertices
    cum: NDArray[np.float64]  # (n,) arc length at each vertex, cum[0] = 0
    dirs: NDArray[np.float64]  # (n - 1, 2) unit direction of each segment

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    @property
    def n_seg(self) -> int:
        return len(self.dirs)

    def segment_index(self, s: NDArray[np.float64]) -> NDArray[np.intp]:
        # A vertex belongs to the segment that leaves it; outside [0, L] the
        # end segments extend straight.
        k = np.searchsorted(self.cum, s, side="right") - 1
        return np.clip(k, 0, self.n_seg - 1)


def _key(path: Path) -> tuple[Point, ...]:
    return tuple((float(x), float(y)) for x, y in path)


@lru_cache(maxsize=4096)
def _line(path: tuple[Point, ...]) -> _Line:
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise InvalidInput(f"path must have at least 2 finite points, got {list(path)!r}")
    steps = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate(([True], steps > 0.0))
    pts = pts[keep]
    if len(pts) < 2:
        raise InvalidInput(f"path must have positive length, got {list(path)!r}")
    d = np.diff(pts, axis=0)
    seg = np.hypot(*d.T)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    return _Line(pts=pts, cum=cum, dirs=d / seg[:, None])


def path_length(path: Path) -> float:
    """Total arc length of a polyline, m."""
    return _line(_key(path)).length


def arc_lengths(path: Path) -> NDArray[np.float64]:
    """Arc length at each vertex (zero-length steps dropped), starting at 0."""
    return _line(_key(path)).cum.copy()


def points_at(path: Path, s: ArrayLike) -> NDArray[np.float64]:
    """Points at arc lengths ``s`` (any shape), as an array of shape ``s.shape + (2,)``.

    Outside ``[0, L]`` the end segments are extended straight.
    """
    line = _line(_key(path))
    ss = np.asarray(s, dtype=float)
    k = line.segment_index(ss)
    out: NDArray[np.float64] = line.pts[k] + (ss - line.cum[k])[..., None] * line.dirs[k]
    return out


def point_at(path: Path, s: float) -> Point:
    """The point at arc length ``s`` (extended straight outside ``[0, L]``)."""
    x, y = points_at(path, float(s))
    return (float(x), float(y))


def tangent_at(path: Path, s: float) -> Point:
    """Unit tangent at arc length ``s``; at a vertex, that of the segment leaving it
    (of the last segment at and beyond the goal)."""
    line = _line(_key(path))
    k = int(line.segment_index(np.asarray(float(s))))
    return (float(line.dirs[k, 0]), float(line.dirs[k, 1]))


# --------------------------------------------------------------------------
# Footprints and swept areas


def _rect(origin: NDArray[np.float64], d: NDArray[np.float64], u0: float, u1: float, hw: float) -> Any:
    """Rectangle of points origin + u d + v n with u in [u0, u1], |v| <= hw."""
    n = np.array([-d[1], d[0]])
    a, b = origin + u0 * d, origin + u1 * d
    return Polygon([a - hw * n, b - hw * n, b + hw * n, a + hw * n])


def _disc(centre: NDArray[np.float64], radius: float) -> Any:
    # Vertices at radius / cos(pi/N) put every edge tangent to the circle, so
    # the polygon contains the disc (shapely's buffer would be inscribed).
    r = radius / math.cos(math.pi / _DISC_SIDES)
    ang = np.linspace(0.0, 2.0 * math.pi, _DISC_SIDES, endpoint=False)
    return Polygon(np.column_stack((centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang))))


def footprint(robot: Robot, p: float, heading: float | None = None) -> Any:
    """The robot's footprint at path position ``p`` as a shapely Polygon.

    heading: orientation in radians; left out, the path tangent at ``p``
    (see :func:`tangent_at`). Giving it models a robot turning at a corner.
    """
    c = np.asarray(point_at(robot.path, p))
    if heading is None:
        d = np.asarray(tangent_at(robot.path, p))
    else:
        d = np.array([math.cos(heading), math.sin(heading)])
    return _rect(c, d, -robot.length / 2, robot.length / 2, robot.width / 2)


@dataclass(frozen=True)
class _Part:
    """One convex piece of the region a robot's footprints can reach.

    A segment part is the rectangle reached from positions p in [p_lo, p_hi]
    on one segment (origin = segment start, at arc length s0); a corner part
    is the disc reached at the vertex position p_lo = p_hi = s0.
    """

    poly: Any
    corner: bool
    origin: NDArray[np.float64]
    direction: NDArray[np.float64]
    s0: float
    p_lo: float
    p_hi: float


@dataclass(frozen=True)
class _Sweep:
    line: _Line
    length: float
    width: float
    area: Any  # the swept polygon for p in [0, L]
    parts: tuple[_Part, ...]  # cover footprints for p in [-length, L + length]
    tree: Any  # STRtree over parts

    @property
    def p_range(self) -> Interval:
        return (-self.length, self.line.length + self.length)


@lru_cache(maxsize=1024)
def _sweep(path: tuple[Point, ...], length: float, width: float) -> _Sweep:
    line = _line(path)
    hl, hw = length / 2, width / 2
    L = line.length
    last = line.n_seg - 1
    swept: list[Any] = []
    parts: list[_Part] = []
    for k in range(line.n_seg):
        o, d, s0, s1 = line.pts[k], line.dirs[k], float(line.cum[k]), float(line.cum[k + 1])
        swept.append(_rect(o, d, -hl, s1 - s0 + hl, hw))
        p_lo = -length if k == 0 else s0
        p_hi = L + length if k == last else s1
        poly = _rect(o, d, p_lo - s0 - hl, p_hi - s0 + hl, hw)
        parts.append(_Part(poly, False, o, d, s0, p_lo, p_hi))
    radius = math.hypot(hl, hw)
    for k in range(1, line.n_seg):
        disc = _disc(line.pts[k], radius)
        swept.append(disc)
        s = float(line.cum[k])
        parts.append(_Part(disc, True, line.pts[k], line.dirs[k], s, s, s))
    area = shapely.union_all(swept)
    tree = shapely.STRtree([part.poly for part in parts])
    return _Sweep(line, length, width, area, tuple(parts), tree)


def _sweep_of(robot: Robot) -> _Sweep:
    return _sweep(robot.path, float(robot.length), float(robot.width))


def swept_area(robot: Robot) -> Any:
    """The (conservative) area swept by the robot's footprint for p in [0, L], a shapely Polygon."""
    return _sweep_of(robot).area


# --------------------------------------------------------------------------
# Zones


def _pieces(overlap: Any) -> list[Any]:
    """Polygons of an overlap that are thicker than THICKNESS_TOL."""
    out = []
    for g in shapely.get_parts(overlap):
        if g.geom_type != "Polygon" or g.area <= 0.0:
            continue
        if 2.0 * g.area / g.length > THICKNESS_TOL:
            out.append(g)
    return out


def _zone_on(sw: _Sweep, piece: Any) -> Interval:
    """Hull of the positions at which the footprint meets ``piece``."""
    lo, hi = math.inf, -math.inf
    hl = sw.length / 2
    for idx in sw.tree.query(piece, predicate="intersects"):
        part = sw.parts[int(idx)]
        if part.corner:
            lo, hi = min(lo, part.s0), max(hi, part.s0)
            continue
        inside = part.poly.intersection(piece)
        if inside.is_empty:
            continue
        u = (shapely.get_coordinates(inside) - part.origin) @ part.direction + part.s0
        a = max(float(u.min()) - hl, part.p_lo)
        b = min(float(u.max()) + hl, part.p_hi)
        if a <= b:
            lo, hi = min(lo, a), max(hi, b)
    if lo > hi:
        # Cannot happen for a piece of the swept area; stay conservative anyway.
        return sw.p_range
    if hi - lo < 2.0 * MIN_ZONE_HALF:
        # a piece that only a corner's turning disc reaches (lanes closer than
        # the corner's reach, a path that turns back) is met at one position,
        # the vertex: widen it, since a zero-width interval holds nobody (pair
        # checks count a noiseless robot inside only DET_TOL from the ends)
        mid = 0.5 * (lo + hi)
        lo, hi = mid - MIN_ZONE_HALF, mid + MIN_ZONE_HALF
    return (lo, hi)


@dataclass(frozen=True)
class Crossing:
    """A point where two centre lines meet transversally: arc lengths s_a, s_b and the point."""

    s_a: float
    s_b: float
    where: Point


def _contacts(la: _Line, lb: _Line) -> tuple[list[Crossing], list[Any]]:
    """Transversal crossings of two centre lines, and their collinear contacts
    (shared stretches or end-to-end joins, as LineStrings or Points)."""
    crossings: list[Crossing] = []
    collinear: list[Any] = []
    tol = 1e-9  # m: crossings at segment ends (T-junctions, shared vertices) count
    for i in range(la.n_seg):
        pa, da, len_a = la.pts[i], la.dirs[i], float(la.cum[i + 1] - la.cum[i])
        for j in range(lb.n_seg):
            pb, db, len_b = lb.pts[j], lb.dirs[j], float(lb.cum[j + 1] - lb.cum[j])
            cross = float(da[0] * db[1] - da[1] * db[0])
            r = pb - pa
            if abs(cross) <= _PARALLEL_TOL:
                if abs(float(da[0] * r[1] - da[1] * r[0])) > 1e-9:
                    continue  # parallel, not on one line
                u0 = float(r @ da)
                u1 = u0 + len_b * float(db @ da)
                lo, hi = max(0.0, min(u0, u1)), min(len_a, max(u0, u1))
                if lo <= hi + 1e-9:
                    ends = [pa + lo * da, pa + hi * da]
                    collinear.append(LineString(ends) if hi > lo else ShapelyPoint(ends[0]))
                continue
            t = float(r[0] * db[1] - r[1] * db[0]) / cross  # along a, in metres
            u = float(r[0] * da[1] - r[1] * da[0]) / cross  # along b, in metres
            if -tol <= t <= len_a + tol and -tol <= u <= len_b + tol:
                t, u = min(max(t, 0.0), len_a), min(max(u, 0.0), len_b)
                x = pa + t * da
                c = Crossing(float(la.cum[i]) + t, float(lb.cum[j]) + u, (float(x[0]), float(x[1])))
                if not any(abs(c.s_a - e.s_a) < 1e-9 and abs(c.s_b - e.s_b) < 1e-9 for e in crossings):
                    crossings.append(c)
    return crossings, collinear


def centreline_crossings(path_a: Path, path_b: Path) -> list[Crossing]:
    """Points where the two polylines cross or touch at an angle (collinear contacts excluded),
    sorted by arc length on ``path_a``."""
    found, _ = _contacts(_line(_key(path_a)), _line(_key(path_b)))
    return sorted(found, key=lambda c: (c.s_a, c.s_b))


def _clip(iv: Interval, rng: Interval) -> Interval:
    return (max(iv[0], rng[0]), min(iv[1], rng[1]))


def _representative(piece: Any) -> Point:
    c = piece.centroid
    if not piece.contains(c):
        c = piece.representative_point()
    return (float(c.x), float(c.y))


# --------------------------------------------------------------------------
# Headway bands of following zones

#: m added to every band half-width: above the round-off of the clipped vertices.
_BAND_MARGIN = 1e-9


@dataclass(frozen=True)
class _Stretch:
    """A collinear stretch of positive length shared by two centre lines.

    same: driven in the same direction by both; then p_b = p_a + offset on it.
    """

    line: Any
    same: bool
    offset: float


def _shared_stretches(la: _Line, lb: _Line) -> list[_Stretch]:
    """Every collinear overlap of positive length of a segment of a with one of b
    (the same test as _contacts; end-to-end joins, single points, are no stretch)."""
    out: list[_Stretch] = []
    for i in range(la.n_seg):
        pa, da, len_a = la.pts[i], la.dirs[i], float(la.cum[i + 1] - la.cum[i])
        for j in range(lb.n_seg):
            pb, db, len_b = lb.pts[j], lb.dirs[j], float(lb.cum[j + 1] - lb.cum[j])
            if abs(float(da[0] * db[1] - da[1] * db[0])) > _PARALLEL_TOL:
                continue
            r = pb - pa
            if abs(float(da[0] * r[1] - da[1] * r[0])) > 1e-9:
                continue
            u0 = float(r @ da)
            u1 = u0 + len_b * float(db @ da)
            lo, hi = max(0.0, min(u0, u1)), min(len_a, max(u0, u1))
            if hi - lo <= 1e-9:
                continue
            same = float(da @ db) > 0.0
            # a shared point x has s_a = cum_a[i] + (x - pa).da and s_b = cum_b[j] + (x - pb).da
            offset = float(lb.cum[j] - la.cum[i] + (pa - pb) @ da) if same else math.nan
            out.append(_Stretch(LineString([pa + lo * da, pa + hi * da]), same, offset))
    return out


def _clip_half_plane(pts: list[tuple[float, float]], a: float, b: float, c: float) -> list[tuple[float, float]]:
    """The convex polygon ``pts`` (vertices in order) cut to a s + b t <= c."""
    out: list[tuple[float, float]] = []
    n = len(pts)
    for k in range(n):
        p, q = pts[k], pts[(k + 1) % n]
        fp = a * p[0] + b * p[1] - c
        fq = a * q[0] + b * q[1] - c
        if fp <= 0.0:
            out.append(p)
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            r = fp / (fp - fq)
            out.append((p[0] + r * (q[0] - p[0]), p[1] + r * (q[1] - p[1])))
    return out


def _range_on(part: _Part, zone: Interval) -> Interval:
    return (max(part.p_lo, zone[0]), min(part.p_hi, zone[1]))


def _rect_pair_gap(pa: _Part, sa: _Sweep, ra: Interval, pb: _Part, sb: _Sweep, rb: Interval, d: float) -> float:
    """sup |t - s - d| over the positions s in ra, t in rb at which a's footprint on
    segment part pa and b's on pb overlap (-inf when they never do).

    The footprints are rectangles whose centres move along straight lines, so by
    the separating axis theorem they overlap exactly when their projections
    overlap on each of the four axes (the two directions and normals):
    |e.(c_b(t) - c_a(s))| <= r_a(e) + r_b(e), r(e) = hl |e.d| + hw |e.n|. Each
    is a slab in the (s, t) plane, so the contact set is a convex polygon
    (the box ra x rb cut by eight half-planes) and |t - s - d|, convex, peaks
    at one of its vertices."""
    na = np.array([-pa.direction[1], pa.direction[0]])
    nb = np.array([-pb.direction[1], pb.direction[0]])
    hla, hwa, hlb, hwb = sa.length / 2, sa.width / 2, sb.length / 2, sb.width / 2
    poly = [(ra[0], rb[0]), (ra[1], rb[0]), (ra[1], rb[1]), (ra[0], rb[1])]
    for e in (pa.direction, na, pb.direction, nb):
        # e.(c_b(t) - c_a(s)) = k0 + kt t - ks s
        ea, eb = float(e @ pa.direction), float(e @ pb.direction)
        reach = (hla * abs(ea) + hwa * abs(float(e @ na))) + (hlb * abs(eb) + hwb * abs(float(e @ nb)))
        k0 = float(e @ (pb.origin - pa.origin)) - pb.s0 * eb + pa.s0 * ea
        poly = _clip_half_plane(poly, -ea, eb, reach - k0)
        if poly:
            poly = _clip_half_plane(poly, ea, -eb, reach + k0)
        if not poly:
            return -math.inf
    return max(abs(t - s - d) for s, t in poly)


def _disc_rect_range(centre: NDArray[np.float64], radius: float, part: _Part, sw: _Sweep, rng: Interval) -> Interval:
    """The positions in rng at which the footprint on segment part ``part`` can meet
    the disc (empty when lo > hi): the rectangle meets the disc only if the
    disc's centre is within hl + radius of the footprint's centre along the
    segment and within hw + radius across it."""
    n = np.array([-part.direction[1], part.direction[0]])
    rel = centre - part.origin
    if abs(float(rel @ n)) > sw.width / 2 + radius:
        return (math.inf, -math.inf)
    mid = part.s0 + float(rel @ part.direction)
    reach = sw.length / 2 + radius
    return (max(rng[0], mid - reach), min(rng[1], mid + reach))


def _part_pair_gap(pa: _Part, sa: _Sweep, ra: Interval, pb: _Part, sb: _Sweep, rb: Interval, d: float) -> float:
    """sup |t - s - d| over the contacts of a's footprints in part pa (positions
    ra) with b's in part pb (positions rb); -inf when there is none."""
    if not pa.corner and not pb.corner:
        return _rect_pair_gap(pa, sa, ra, pb, sb, rb, d)
    if pa.corner and pb.corner:
        r_sum = _corner_radius(sa) + _corner_radius(sb)
        if float(np.hypot(*(pa.origin - pb.origin))) > r_sum:
            return -math.inf
        return abs(pb.s0 - pa.s0 - d)
    if pa.corner:
        lo, hi = _disc_rect_range(pa.origin, _corner_radius(sa), pb, sb, rb)
        return max(abs(lo - pa.s0 - d), abs(hi - pa.s0 - d)) if lo <= hi else -math.inf
    lo, hi = _disc_rect_range(pb.origin, _corner_radius(sb), pa, sa, ra)
    return max(abs(pb.s0 - lo - d), abs(pb.s0 - hi - d)) if lo <= hi else -math.inf


def _corner_radius(sw: _Sweep) -> float:
    """Radius of the circumscribed corner polygon of the swept model (a disc containing it)."""
    return math.hypot(sw.length / 2, sw.width / 2) / math.cos(math.pi / _DISC_SIDES)


def _band_half(sa: _Sweep, sb: _Sweep, piece: Any, zone_a: Interval, zone_b: Interval, d: float) -> float:
    """A certified upper bound c of |p_b - p_a - d| over every pair of positions
    at which the footprints overlap within ``piece`` (-inf when none can).

    Proof. Let (s, t) be such a pair and x a point of the overlap in the piece.
    a's footprint at s lies in a part of a's swept model whose positions hold s
    (the rectangle of a segment whose range holds s, or the disc of a corner at
    s = its vertex, where the robot may turn), likewise b's at t; x lies in both
    parts and in the piece, and s, t lie in the zones (which hold every
    position whose footprint meets the piece). So the pair is a contact of some
    pair of parts meeting each other within the piece, with s and t in the
    zones, and _part_pair_gap bounds |t - s - d| over all of those: exactly
    for two rectangles (a convex polygon of contacts), and for a disc by the
    disc's reach along and across the other's segment, a superset. The max
    over part pairs, plus _BAND_MARGIN for round-off, is the bound.
    """
    parts_a = [sa.parts[int(k)] for k in sa.tree.query(piece, predicate="intersects")]
    parts_b = [sb.parts[int(k)] for k in sb.tree.query(piece, predicate="intersects")]
    best = -math.inf
    for pa in parts_a:
        ra = _range_on(pa, zone_a)
        if ra[0] > ra[1]:
            continue
        for pb in parts_b:
            rb = _range_on(pb, zone_b)
            if rb[0] > rb[1] or not pa.poly.intersection(pb.poly).intersects(piece):
                continue
            best = max(best, _part_pair_gap(pa, sa, ra, pb, sb, rb, d))
    return best + _BAND_MARGIN if math.isfinite(best) else best


def _band(sa: _Sweep, sb: _Sweep, piece: Any, zone_a: Interval, zone_b: Interval,
          stretches: Sequence[_Stretch]) -> Band | None:
    """The headway band of a piece holding a shared stretch driven the same way by
    both robots (None otherwise: crossings, head-on stretches, stretches at
    different offsets, or a band that would not narrow the zone)."""
    near = [st for st in stretches if piece.distance(st.line) <= _CONTACT_TOL]
    if not near or not all(st.same for st in near):
        return None
    d = near[0].offset
    if any(abs(st.offset - d) > 1e-9 * (1.0 + abs(d)) for st in near):
        return None
    c = _band_half(sa, sb, piece, zone_a, zone_b, d)
    span = max(zone_b[1] - zone_a[0] - d, d + zone_a[1] - zone_b[0])
    if not (0.0 < c < span):
        return None
    return Band(d, c)


def _pair_zones(
    ia: str, sa: _Sweep, ib: str, sb: _Sweep, model: str
) -> list[ConflictZone]:
    if not sa.area.intersects(sb.area):
        return []
    pieces = _pieces(sa.area.intersection(sb.area))
    if not pieces:
        return []
    crossings: list[Crossing] = []
    collinear: list[Any] = []
    if model == "paper":
        crossings, collinear = _contacts(sa.line, sb.line)
    stretches = _shared_stretches(sa.line, sb.line)
    zones: list[ConflictZone] = []
    for piece in pieces:
        if model == "paper":
            near = [c for c in crossings if piece.distance(ShapelyPoint(c.where)) <= _CONTACT_TOL]
            shared = any(piece.distance(g) <= _CONTACT_TOL for g in collinear)
            if near and not shared:
                ha = sa.length + sb.width / 2
                hb = sb.length + sa.width / 2
                for c in near:
                    zones.append(
                        ConflictZone(
                            ia,
                            ib,
                            _clip((c.s_a - ha, c.s_a + ha), sa.p_range),
                            _clip((c.s_b - hb, c.s_b + hb), sb.p_range),
                            c.where,
                        )
                    )
                continue
        za, zb = _zone_on(sa, piece), _zone_on(sb, piece)
        band = _band(sa, sb, piece, za, zb, stretches) if stretches else None
        zones.append(ConflictZone(ia, ib, za, zb, _representative(piece), band))
    zones.sort(key=lambda z: (z.zone_a, z.zone_b))
    return zones


def _check_model(model: str) -> None:
    if model not in ZONE_MODELS:
        raise InvalidInput(f"zone model must be one of {ZONE_MODELS}, got {model!r}")


def conflict_zones(
    ra: Robot, rb: Robot, model: str = "geometric"
) -> list[ConflictZone]:
    """Conflict zones of robots ``ra`` and ``rb`` (``a = ra.id``), sorted along a's path.

    model: ``"geometric"`` (one zone per connected piece of the swept-area
    overlap, conservative) or ``"paper"`` (``p_v +- (length + other width/2)``
    around each centre-line crossing; geometric where there is none).
    An empty list means the robots can never touch.
    """
    _check_model(model)
    return _pair_zones(ra.id, _sweep_of(ra), rb.id, _sweep_of(rb), model)


class ZonesDeadline(PvtplanError):
    """:func:`scenario_zones` passed its deadline; the message says how far it got."""


def scenario_zones(
    scenario: Scenario, model: str | None = None, *, deadline: float | None = None
) -> dict[tuple[str, str], list[ConflictZone]]:
    """Conflict zones of every pair ``(a, b)`` with a before b in scenario order.

    model: as in :func:`conflict_zones`; left out, ``scenario.safety.zones``.
    deadline: a ``time.perf_counter()`` value; past it, between two robots'
        swept areas or two pairs, :class:`ZonesDeadline` is raised (None: no limit).
    Every pair is a key; pairs that can never touch map to an empty list.
    Swept areas are cached and pairs are prefiltered with an STRtree.
    """

    def check(done: str) -> None:
        if deadline is not None and time.perf_counter() > deadline:
            raise ZonesDeadline(f"time limit reached while computing conflict zones ({done})")

    chosen = scenario.safety.zones if model is None else model
    _check_model(chosen)
    robots = scenario.robots
    sweeps = []
    for k, r in enumerate(robots):
        check(f"swept areas of {k} of {len(robots)} robots")
        sweeps.append(_sweep_of(r))
    out: dict[tuple[str, str], list[ConflictZone]] = {
        (robots[i].id, robots[j].id): [] for i in range(len(robots)) for j in range(i + 1, len(robots))
    }
    tree = shapely.STRtree([s.area for s in sweeps])
    left, right = tree.query([s.area for s in sweeps], predicate="intersects")
    touching = sorted({(int(a), int(b)) for a, b in zip(left, right) if a < b})
    for k, (i, j) in enumerate(touching):
        check(f"{k} of {len(touching)} pairs whose swept areas touch")
        zones = _pair_zones(robots[i].id, sweeps[i], robots[j].id, sweeps[j], chosen)
        out[(robots[i].id, robots[j].id)] = zones
    return out


# --------------------------------------------------------------------------
# Turns and floor polygons


def turns(path: Path) -> list[tuple[float, float]]:
    """Every interior vertex of a polyline as (arc length, heading change in
    degrees, 0 to 180); zero-length segments are skipped, so a repeated point
    is no vertex and the turn is measured between the segments around it."""
    line = _line(_key(path))
    out: list[tuple[float, float]] = []
    for k in range(1, line.n_seg):
        d0, d1 = line.dirs[k - 1], line.dirs[k]
        cross = float(d0[0] * d1[1] - d0[1] * d1[0])
        out.append((float(line.cum[k]), math.degrees(math.atan2(abs(cross), float(d0 @ d1)))))
    return out


def _validity_text(why: str) -> str:
    """shapely's 'Self-intersection[15 0]' as 'self-intersection at (15, 0)'."""
    import re

    m = re.fullmatch(r"\s*([^\[]+?)\s*\[\s*(\S+)\s+(\S+)\s*\]\s*", why)
    if m is None:
        return why
    name, x, y = m.groups()
    try:
        return f"{name[0].lower() + name[1:]} at ({float(x):g}, {float(y):g})"
    except ValueError:
        return why


def floor_polygon(points: Sequence[Sequence[float]]) -> Any:
    """The shapely Polygon of a world obstacle's outline (m, the floor's frame).

    InvalidInput saying why when it is not a simple polygon with an area:
    fewer than 3 points, self-intersecting (shapely's explain_validity names
    the place), or all points on one line.
    """
    pts = [(float(x), float(y)) for x, y in points]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]
    if len(pts) < 3:
        raise InvalidInput(f"polygon needs at least 3 points, got {len(pts)}")
    if not shapely.MultiPoint(pts).convex_hull.area > 0.0:
        raise InvalidInput("polygon has no area (its points lie on one line)")
    poly = Polygon(pts)
    if not poly.is_valid:
        raise InvalidInput(f"polygon is not a simple polygon: {_validity_text(explain_validity(poly))}")
    return poly


def polygon_interval(robot: Robot, polygon: Any) -> Interval | None:
    """The path interval at which the robot's footprint can meet a floor polygon,
    or None when it never can.

    polygon: a shapely Polygon or its points (see :func:`floor_polygon`).
    Built like the conflict zones, and as conservative: the polygon is cut to
    the robot's swept area, and the answer is the hull of the positions at
    which the footprint meets any piece of that overlap thicker than
    :data:`THICKNESS_TOL` (a footprint that only touches the polygon's edge
    does not count). Like a zone, it is not clipped to [0, L]: it starts below
    0 when the footprint at the start already meets the polygon, so that a
    robot standing there is inside the box, not on its edge.
    """
    poly = polygon if isinstance(polygon, Polygon) else floor_polygon(polygon)
    sw = _sweep_of(robot)
    if not sw.area.intersects(poly):
        return None
    lo, hi = math.inf, -math.inf
    for piece in _pieces(sw.area.intersection(poly)):
        a, b = _zone_on(sw, piece)
        lo, hi = min(lo, a), max(hi, b)
    return (lo, hi) if lo <= hi else None
