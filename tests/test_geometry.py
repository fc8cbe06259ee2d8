"""Tests of geometry.py: polylines, swept areas and conflict zones.

Hand-computed cases first, then a seeded brute-force sweep of the key safety
property: two robots whose footprints overlap are both inside the zones of
one piece.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely

from pvtplan.errors import InvalidInput
from pvtplan.geometry import (
    arc_lengths,
    centreline_crossings,
    conflict_zones,
    footprint,
    path_length,
    point_at,
    points_at,
    scenario_zones,
    swept_area,
    tangent_at,
)
from pvtplan.model import Robot, Scenario
from pvtplan.scenarios import crossing, grid

TOL = 1e-9


def crossing_half_width(theta: float, l_a: float, w_a: float, w_b: float) -> float:
    """Zone half-width on a's path for straight lanes crossing at theta.

    The two bands overlap in a parallelogram bounded by a's edges v = +-w_a/2
    and b's edges -u sin(theta) + v cos(theta) = +-w_b/2 (a's frame); its
    corner furthest along a is u = (w_a/2 |cos(theta)| + w_b/2) / sin(theta),
    and a's footprint reaches it from l_a/2 further.
    """
    return (w_b / 2) / math.sin(theta) + (w_a / 2) / abs(math.tan(theta)) + l_a / 2


def angled(theta_deg: float, la: float = 2.0, wa: float = 1.0, lb: float = 2.0, wb: float = 1.0) -> tuple[Robot, Robot]:
    """a along y = 0 from x = 0 to 70 (crossing at s_a = 30); b through (30, 0) at
    theta, crossing at s_b = 40."""
    t = math.radians(theta_deg)
    d = (math.cos(t), math.sin(t))
    b_path = ((30 - 40 * d[0], -40 * d[1]), (30 + 30 * d[0], 30 * d[1]))
    return (
        Robot("a", ((0, 0), (70, 0)), length=la, width=wa),
        Robot("b", b_path, length=lb, width=wb),
    )


# --------------------------------------------------------------------------
# Polylines


def test_polyline_arc_length() -> None:
    path = ((0, 0), (3, 4), (3, 4), (3, 10))
    assert path_length(path) == pytest.approx(11.0)
    assert list(arc_lengths(path)) == pytest.approx([0.0, 5.0, 11.0])
    assert point_at(path, 2.5) == pytest.approx((1.5, 2.0))
    assert point_at(path, 8.0) == pytest.approx((3.0, 7.0))
    assert tangent_at(path, 2.5) == pytest.approx((0.6, 0.8))
    assert tangent_at(path, 5.0) == pytest.approx((0.0, 1.0))  # a vertex takes the outgoing segment
    assert tangent_at(path, 11.0) == pytest.approx((0.0, 1.0))
    # Outside [0, L] the end segments extend straight.
    assert point_at(path, -5.0) == pytest.approx((-3.0, -4.0))
    assert point_at(path, 12.0) == pytest.approx((3.0, 11.0))
    pts = points_at(path, [[0.0, 5.0], [11.0, 2.5]])
    assert pts.shape == (2, 2, 2)
    assert pts[1, 1] == pytest.approx([1.5, 2.0])


def test_degenerate_path_rejected() -> None:
    with pytest.raises(InvalidInput):
        path_length(((1, 1), (1, 1)))


def test_footprint_and_swept_area_of_a_straight_path() -> None:
    r = Robot("r", ((0, 0), (10, 0)), length=2.0, width=1.0)
    f = footprint(r, 3.0)
    assert f.bounds == pytest.approx((2.0, -0.5, 4.0, 0.5))
    area = swept_area(r)
    assert area.bounds == pytest.approx((-1.0, -0.5, 11.0, 0.5))
    assert area.area == pytest.approx(12.0)


def test_swept_area_contains_turning_footprints() -> None:
    r = Robot("r", ((0, 0), (10, 0), (10, 10)), length=2.0, width=1.0)
    area = swept_area(r)
    for heading in np.linspace(0.0, math.pi / 2, 19):
        assert area.contains(footprint(r, 10.0, heading=float(heading)))
    for p in np.linspace(0.0, 20.0, 41):
        assert area.buffer(1e-9).contains(footprint(r, float(p)))


# --------------------------------------------------------------------------
# Hand-computed zones


def test_perpendicular_zone_is_1_5_around_the_crossing() -> None:
    a, b = angled(90.0)
    (z,) = conflict_zones(a, b)
    assert (z.a, z.b) == ("a", "b")
    assert z.zone_a == pytest.approx((28.5, 31.5), abs=TOL)
    assert z.zone_b == pytest.approx((38.5, 41.5), abs=TOL)
    assert z.where == pytest.approx((30.0, 0.0), abs=1e-6)


@pytest.mark.parametrize("theta_deg", [90.0, 60.0, 45.0, 20.0, 135.0, 160.0])
def test_angled_zone_matches_parallelogram_formula(theta_deg: float) -> None:
    theta = math.radians(theta_deg)
    a, b = angled(theta_deg)
    (z,) = conflict_zones(a, b)
    h = crossing_half_width(theta, 2.0, 1.0, 1.0)
    assert z.zone_a == pytest.approx((30 - h, 30 + h), abs=TOL)
    assert z.zone_b == pytest.approx((40 - h, 40 + h), abs=TOL)


def test_formula_values_at_45_and_20_degrees() -> None:
    # 45 deg: 0.5 * sqrt(2) + 0.5 + 1; 20 deg: 0.5/sin 20 + 0.5/tan 20 + 1.
    assert crossing_half_width(math.radians(45), 2, 1, 1) == pytest.approx(2.2071067811865475)
    assert crossing_half_width(math.radians(20), 2, 1, 1) == pytest.approx(3.8356409098088546)
    (z,) = conflict_zones(*angled(45.0))
    assert z.zone_a[1] - 30 == pytest.approx(2.2071067811865475, abs=TOL)
    (z,) = conflict_zones(*angled(20.0))
    assert z.zone_a[1] - 30 == pytest.approx(3.8356409098088546, abs=TOL)


@pytest.mark.parametrize("theta_deg", [90.0, 20.0])
def test_unequal_robots(theta_deg: float) -> None:
    theta = math.radians(theta_deg)
    a, b = angled(theta_deg, la=2.0, wa=1.0, lb=3.0, wb=0.6)
    (z,) = conflict_zones(a, b)
    ha = crossing_half_width(theta, 2.0, 1.0, 0.6)
    hb = crossing_half_width(theta, 3.0, 0.6, 1.0)
    assert z.zone_a == pytest.approx((30 - ha, 30 + ha), abs=TOL)
    assert z.zone_b == pytest.approx((40 - hb, 40 + hb), abs=TOL)
    if theta_deg == 90.0:
        assert ha == pytest.approx(1.3) and hb == pytest.approx(2.0)


def test_zone_order_is_a_then_b() -> None:
    a, b = angled(90.0)
    (z,) = conflict_zones(b, a)
    assert (z.a, z.b) == ("b", "a")
    assert z.zone_a == pytest.approx((38.5, 41.5), abs=TOL)
    assert z.zone_of("a") == pytest.approx((28.5, 31.5), abs=TOL)


def test_paper_model_half_width_2_5() -> None:
    for theta_deg in (90.0, 45.0, 20.0):
        (z,) = conflict_zones(*angled(theta_deg), model="paper")
        assert z.zone_a == pytest.approx((27.5, 32.5), abs=TOL)
        assert z.zone_b == pytest.approx((37.5, 42.5), abs=TOL)
        assert z.where == pytest.approx((30.0, 0.0), abs=1e-9)
    # own length + the other's width / 2
    (z,) = conflict_zones(*angled(90.0, lb=3.0, wb=0.6), model="paper")
    assert z.zone_a == pytest.approx((30 - 2.3, 30 + 2.3), abs=TOL)
    assert z.zone_b == pytest.approx((40 - 3.5, 40 + 3.5), abs=TOL)


def test_shared_stretch_gives_one_long_zone() -> None:
    a = Robot("a", ((0, 0), (70, 0)))
    b = Robot("b", ((20, 0), (50, 0)))
    for model in ("geometric", "paper"):  # no transversal crossing: paper falls back
        (z,) = conflict_zones(a, b, model=model)
        # the overlap is b's whole sweep, x in [19, 51]; +- length/2 on each side
        assert z.zone_a == pytest.approx((18.0, 52.0), abs=TOL)
        assert z.zone_b == pytest.approx((-2.0, 32.0), abs=TOL)


def test_merging_lanes_one_zone_covering_the_shared_part() -> None:
    a = Robot("a", ((0, 0), (70, 0)))
    b = Robot("b", ((0, 20), (30, 0), (70, 0)))
    geo = conflict_zones(a, b)
    assert len(geo) == 1
    za, zb = geo[0].zone_a, geo[0].zone_b
    assert za[0] < 30 - 1.5 and za[1] == pytest.approx(72.0)
    lb = math.hypot(30, 20)
    assert zb[0] < lb - 1.5 and zb[1] == pytest.approx(lb + 40 + 2.0)
    # the merge point is a crossing, but the piece holds a shared stretch
    assert conflict_zones(a, b, model="paper") == geo


def test_two_crossings_give_two_zones() -> None:
    a = Robot("a", ((0, 0), (40, 0)))
    b = Robot("b", ((10, -10), (20, 10), (30, -10)))
    zones = conflict_zones(a, b)
    assert len(zones) == 2
    theta = math.atan2(20, 10)
    h = crossing_half_width(theta, 2.0, 1.0, 1.0)
    s_b = math.hypot(5, 10)
    assert zones[0].zone_a == pytest.approx((15 - h, 15 + h), abs=TOL)
    assert zones[0].zone_b == pytest.approx((s_b - h, s_b + h), abs=TOL)
    assert zones[1].zone_a == pytest.approx((25 - h, 25 + h), abs=TOL)
    assert zones[1].zone_b == pytest.approx((3 * s_b - h, 3 * s_b + h), abs=TOL)
    paper = conflict_zones(a, b, model="paper")
    assert [zp.zone_a[k] for zp in paper for k in (0, 1)] == pytest.approx([12.5, 17.5, 22.5, 27.5], abs=TOL)
    assert [c.s_a for c in centreline_crossings(a.path, b.path)] == pytest.approx([15.0, 25.0])


def test_far_parallel_lanes_have_no_zone() -> None:
    a = Robot("a", ((0, 0), (70, 0)))
    b = Robot("b", ((0, 5), (70, 5)))
    assert conflict_zones(a, b) == []
    assert conflict_zones(a, b, model="paper") == []


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 77.0])
def test_lanes_touching_at_width_distance_do_not_conflict(angle_deg: float) -> None:
    t = math.radians(angle_deg)
    d, n = np.array([math.cos(t), math.sin(t)]), np.array([-math.sin(t), math.cos(t)])
    a = Robot("a", (tuple(3 * n), tuple(3 * n + 70 * d)))
    b = Robot("b", (tuple(3 * n + 1.0 * n), tuple(3 * n + 1.0 * n + 70 * d)))
    assert conflict_zones(a, b) == []
    # a hair closer and they do
    c = Robot("c", (tuple(3 * n + 0.999 * n), tuple(3 * n + 0.999 * n + 70 * d)))
    (z,) = conflict_zones(a, c)
    assert z.zone_a == pytest.approx((-2.0, 72.0), abs=1e-6)


def test_zones_are_not_clipped_at_the_path_ends() -> None:
    a = Robot("a", ((0, 0), (70, 0)))
    near_start = Robot("b", ((0.5, 10), (0.5, -10)))
    (z,) = conflict_zones(a, near_start)
    assert z.zone_a == pytest.approx((-1.0, 2.0), abs=TOL)
    # b crosses a's end cap (a's sweep ends at x = 71): zone runs to L + length
    past_goal = Robot("b", ((70.8, 10), (70.8, -10)))
    (z,) = conflict_zones(a, past_goal)
    assert z.zone_a == pytest.approx((69.3, 72.0), abs=TOL)
    assert conflict_zones(a, Robot("b", ((71.6, 10), (71.6, -10)))) == []


def test_corner_disc_is_conservative_and_recorded() -> None:
    # a turns left at (10, 0); b passes just outside the corner, touched
    # only while a turns there (disc radius hypot(1, 0.5) ~ 1.118)
    a = Robot("a", ((0, 0), (10, 0), (10, 10)))
    b = Robot("b", ((20, -10), (0, 10)))  # the line x + y = 10, through the corner
    (z,) = conflict_zones(a, b)
    assert z.zone_a[0] <= 10.0 <= z.zone_a[1]
    c = Robot("c", ((10.95, -10), (10.95, 10)))  # x = 10.95: inside the disc only beyond a's sides
    zones = conflict_zones(a, c)
    assert len(zones) == 1
    assert zones[0].zone_a[0] <= 10.0 <= zones[0].zone_a[1]


def test_unknown_model_rejected() -> None:
    a, b = angled(90.0)
    with pytest.raises(InvalidInput, match="zone model"):
        conflict_zones(a, b, model="exact")


# --------------------------------------------------------------------------
# Brute force: conservativeness on random polylines


def _random_robot(rng: np.random.Generator, rid: str) -> Robot:
    n = int(rng.integers(2, 5))
    pts = rng.uniform(0.0, 16.0, size=(n, 2))
    return Robot(
        rid,
        tuple((float(x), float(y)) for x, y in pts),
        length=float(rng.uniform(0.4, 3.0)),
        width=float(rng.uniform(0.2, 2.0)),
    )


def _poses(robot: Robot, p: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Centres and headings, computed independently of geometry.py.

    Positions that land on an interior vertex take a random heading between
    the incoming and outgoing ones (a robot turning in place there).
    """
    pts = np.asarray(robot.path)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    k = np.clip(np.searchsorted(cum, p, side="right") - 1, 0, len(seg) - 1)
    d = (pts[k + 1] - pts[k]) / seg[k][:, None]
    centres = pts[k] + (p - cum[k])[:, None] * d
    heading = np.arctan2(d[:, 1], d[:, 0])
    at_vertex = np.isin(p, cum[1:-1])
    if np.any(at_vertex):
        kin = k[at_vertex] - 1
        din = pts[kin + 1] - pts[kin]
        h_in = np.arctan2(din[:, 1], din[:, 0])
        turn = (heading[at_vertex] - h_in + np.pi) % (2 * np.pi) - np.pi
        heading[at_vertex] = h_in + rng.uniform(0.0, 1.0, size=len(kin)) * turn
    return centres, heading


def _footprints(robot: Robot, p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    c, h = _poses(robot, p, rng)
    d = np.column_stack((np.cos(h), np.sin(h)))
    n = np.column_stack((-d[:, 1], d[:, 0]))
    hl, hw = robot.length / 2, robot.width / 2
    corners = np.stack(
        [c - hl * d - hw * n, c + hl * d - hw * n, c + hl * d + hw * n, c - hl * d + hw * n], axis=1
    )
    return shapely.polygons(corners)


def _samples(robot: Robot, zones: list[tuple[float, float]], m: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform positions, the vertices, and positions just inside/outside zone ends."""
    L = robot.path_length
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(np.asarray(robot.path), axis=0).T))))
    edges = [e + s for lo, hi in zones for e in (lo, hi) for s in (-1e-3, 1e-3)]
    extra = np.array([x for x in edges if 0.0 <= x <= L] + list(cum[1:-1]) * 5)
    uniform = rng.uniform(0.0, L, size=m)
    return np.concatenate((uniform, np.repeat(extra, 8) if len(extra) else extra))


def test_zones_are_conservative_on_random_polylines() -> None:
    rng = np.random.default_rng(20240611)
    contacts = 0
    for trial in range(150):
        ra, rb = _random_robot(rng, "a"), _random_robot(rng, "b")
        zones = conflict_zones(ra, rb)
        pa = _samples(ra, [z.zone_a for z in zones], 300, rng)
        pb = _samples(rb, [z.zone_b for z in zones], 300, rng)
        ia = rng.integers(0, len(pa), size=6000)
        ib = rng.integers(0, len(pb), size=6000)
        xa, xb = pa[ia], pb[ib]
        fa, fb = _footprints(ra, xa, rng), _footprints(rb, xb, rng)
        overlap = shapely.area(shapely.intersection(fa, fb)) > 1e-9
        contacts += int(overlap.sum())
        covered = np.zeros(len(xa), dtype=bool)
        for z in zones:
            covered |= (
                (z.zone_a[0] - TOL <= xa) & (xa <= z.zone_a[1] + TOL)
                & (z.zone_b[0] - TOL <= xb) & (xb <= z.zone_b[1] + TOL)
            )
        bad = np.flatnonzero(overlap & ~covered)
        assert bad.size == 0, (trial, ra, rb, zones, xa[bad[:3]], xb[bad[:3]])
    assert contacts > 10_000  # the sweep must actually exercise contacts


def test_zone_ends_are_tight_on_straight_paths() -> None:
    # Just outside a geometric zone of straight lanes the footprint misses
    # the piece: the zones are exact there, not merely conservative.
    rng = np.random.default_rng(7)
    for _ in range(50):
        theta = float(rng.uniform(0.2, math.pi - 0.2))
        la, wa, lb, wb = (float(x) for x in rng.uniform(0.3, 3.0, size=4))
        a = Robot("a", ((0, 0), (70, 0)), length=la, width=wa)
        d = np.array([math.cos(theta), math.sin(theta)])
        b = Robot("b", (tuple(np.array([30.0, 0]) - 30 * d), tuple(np.array([30.0, 0]) + 30 * d)), length=lb, width=wb)
        (z,) = conflict_zones(a, b)
        piece = swept_area(a).intersection(swept_area(b))
        for p in z.zone_a:
            assert footprint(a, p).distance(piece) < 1e-7
        assert footprint(a, z.zone_a[0] - 1e-3).distance(piece) > 0
        assert footprint(a, z.zone_a[1] + 1e-3).distance(piece) > 0


# --------------------------------------------------------------------------
# Scenarios


def test_scenario_zones_pairs_and_default_model() -> None:
    sc = grid(2)
    zones = scenario_zones(sc)
    assert list(zones) == [
        ("h1", "h2"), ("h1", "v1"), ("h1", "v2"), ("h2", "v1"), ("h2", "v2"), ("v1", "v2")
    ]
    assert zones[("h1", "h2")] == [] and zones[("v1", "v2")] == []
    (z,) = zones[("h1", "v2")]
    y1, x2 = 70 / 3, 140 / 3
    assert z.zone_a == pytest.approx((x2 - 1.5, x2 + 1.5), abs=TOL)  # h1 meets v2 at x = x2
    assert z.zone_b == pytest.approx((70 - y1 - 1.5, 70 - y1 + 1.5), abs=TOL)
    paper = scenario_zones(grid(2, zones="paper"))
    (zp,) = paper[("h1", "v2")]
    assert zp.zone_a == pytest.approx((x2 - 2.5, x2 + 2.5), abs=TOL)
    assert scenario_zones(grid(2, zones="paper"), model="geometric") == zones


def test_scenario_zones_match_pairwise() -> None:
    rng = np.random.default_rng(3)
    robots = tuple(_random_robot(rng, f"r{k}") for k in range(8))
    sc = Scenario(robots=robots)
    zones = scenario_zones(sc)
    for i, ra in enumerate(robots):
        for rb in robots[i + 1 :]:
            assert zones[(ra.id, rb.id)] == conflict_zones(ra, rb)


def test_crossing_generator_zone() -> None:
    sc = crossing(45.0)
    (z,) = scenario_zones(sc)[("a", "b")]
    h = crossing_half_width(math.radians(45), 2, 1, 1)
    assert z.zone_a == pytest.approx((35 - h, 35 + h), abs=TOL)


def test_twenty_robots_well_under_a_second() -> None:
    sc = grid(10, spacing=[6.0 * k + 3 for k in range(10)])  # fresh geometry: no cache hits
    t0 = time.perf_counter()
    zones = scenario_zones(sc)
    elapsed = time.perf_counter() - t0
    assert len(zones) == 190
    assert sum(len(v) for v in zones.values()) == 100
    assert elapsed < 0.5, elapsed


# --------------------------------------------------------------------------
# Headway bands of following zones (docs/model.md, section 4)


def _contact_pairs(ra: Robot, rb: Robot, pa: np.ndarray, pb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Boolean (len(pa), len(pb)): footprints overlapping by more than a sliver
    (shapely on the footprints of the tests' own pose model, turning at vertices)."""
    ia, ib = np.meshgrid(np.arange(len(pa)), np.arange(len(pb)), indexing="ij")
    fa = _footprints(ra, pa[ia.ravel()], rng)
    fb = _footprints(rb, pb[ib.ravel()], rng)
    return (shapely.area(shapely.intersection(fa, fb)) > 1e-9).reshape(ia.shape)


@pytest.mark.parametrize("la, lb", [(2.0, 2.0), (2.0, 3.0), (0.7, 1.6)])
def test_straight_lane_band_is_half_the_summed_lengths(la: float, lb: float) -> None:
    a = Robot("a", ((6, 0), (60, 0)), length=la)
    b = Robot("b", ((3, 0), (57, 0)), length=lb)
    (z,) = conflict_zones(a, b)
    assert z.band is not None
    assert z.band.offset == pytest.approx(3.0, abs=1e-12)  # s_b = s_a + 3 on the lane
    assert z.band.half == pytest.approx((la + lb) / 2, abs=1e-8)
    assert z.band.half >= (la + lb) / 2  # never below: it is a bound
    # seen from a, the offset is negated
    band_a = z.band_for("a")
    assert band_a is not None and band_a.offset == pytest.approx(-3.0) and band_a.half == z.band.half
    assert z.band_for("b") == z.band
    # the paper's zone model keeps the geometric zone, band included, on a shared stretch
    assert conflict_zones(a, b, model="paper") == [z]


def test_head_on_stretch_has_no_band() -> None:
    a = Robot("a", ((0, 0), (60, 0)))
    b = Robot("b", ((50, 0), (10, 0)))
    (z,) = conflict_zones(a, b)
    assert z.band is None


def test_crossings_have_no_band() -> None:
    for theta in (90.0, 45.0, 20.0):
        (z,) = conflict_zones(*angled(theta))
        assert z.band is None


def _merge(theta_deg: float) -> tuple[Robot, Robot]:
    """b joins a's lane at (30, 0) from an approach at theta, both then drive to x = 70."""
    t = math.radians(theta_deg)
    a = Robot("a", ((0, 0), (70, 0)))
    b = Robot("b", ((30 - 30 * math.cos(t), 30 * math.sin(t)), (30, 0), (70, 0)), length=2.5, width=1.2)
    return a, b


@pytest.mark.parametrize("theta_deg", [90.0, 45.0, 20.0])
def test_merge_band_contains_every_contact_pair(theta_deg: float) -> None:
    a, b = _merge(theta_deg)
    (z,) = conflict_zones(a, b)
    assert z.band is not None
    d, c = z.band.offset, z.band.half
    assert d == pytest.approx(0.0, abs=1e-9)  # both reach (30, 0) after 30 m
    rng = np.random.default_rng(int(theta_deg))
    # the merge and a stretch of the shared lane, densely, plus b's vertex (where it turns)
    pa = np.concatenate((np.arange(z.zone_a[0], 42.0, 0.04), [30.0] * 20))
    pb = np.concatenate((np.arange(z.zone_b[0], 42.0, 0.04), [30.0] * 20))
    touch = _contact_pairs(a, b, pa, pb, rng)
    gap = pb[None, :] - pa[:, None] - d
    assert touch.sum() > 5000
    assert np.all(np.abs(gap[touch]) < c + TOL), float(np.abs(gap[touch]).max())
    # the bound is not far from the worst contact (the corner disc makes it wider)
    assert c <= float(np.abs(gap[touch]).max()) + 0.6
    # and it is wider than on a straight lane near a merge at an angle
    assert c > (a.length + b.length) / 2


def test_band_of_a_shared_corner() -> None:
    # both turn left at (30, 0): along the corner the gap in arc length that
    # keeps them apart is longer than on a straight stretch
    a = Robot("a", ((0, 0), (30, 0), (30, 30)))
    b = Robot("b", ((-5, 0), (30, 0), (30, 20)))
    (z,) = conflict_zones(a, b)
    assert z.band is not None and z.band.offset == pytest.approx(5.0)
    # a at 28.5 (its front at x = 29.5) touches b at 36.5, turned up (its rear at y = 0.5)
    assert z.band.half == pytest.approx(3.0, abs=1e-8)
    rng = np.random.default_rng(5)
    pa = np.concatenate((np.arange(20.0, 40.0, 0.05), [30.0] * 10))
    pb = np.concatenate((np.arange(25.0, 45.0, 0.05), [35.0] * 10))
    touch = _contact_pairs(a, b, pa, pb, rng)
    gap = pb[None, :] - pa[:, None] - z.band.offset
    assert touch.any() and np.all(np.abs(gap[touch]) < z.band.half + TOL)


def _sharing_robot(rng: np.random.Generator, base: Robot, rid: str) -> Robot:
    """A robot that shares a random stretch of ``base``'s path in the same
    direction, joining and leaving it at random angles (or at its ends)."""
    L = base.path_length
    s0, s1 = sorted(rng.uniform(0.0, L, size=2))
    inner = [tuple(float(x) for x in points_at(base.path, s)) for s in (s0, s1)]
    cum = arc_lengths(base.path)
    inner[1:1] = [tuple(float(x) for x in base.path[k]) for k in range(len(cum)) if s0 < cum[k] < s1]
    pts: list[tuple[float, float]] = []
    if rng.uniform() < 0.7:
        pts.append(tuple(float(x) for x in np.array(inner[0]) + rng.uniform(-8.0, 8.0, size=2)))
    pts += inner
    if rng.uniform() < 0.7:
        pts.append(tuple(float(x) for x in np.array(inner[-1]) + rng.uniform(-8.0, 8.0, size=2)))
    return Robot(rid, tuple(pts), length=float(rng.uniform(0.5, 3.0)), width=float(rng.uniform(0.3, 1.5)))


def test_bands_are_conservative_on_random_shared_stretches() -> None:
    """Every overlap of the footprints lies in some zone whose band (if any) it satisfies."""
    rng = np.random.default_rng(20240901)
    banded = 0
    contacts = 0
    for trial in range(60):
        ra = _random_robot(rng, "a")
        rb = _sharing_robot(rng, ra, "b")
        zones = conflict_zones(ra, rb)
        banded += sum(z.band is not None for z in zones)
        pa = _samples(ra, [z.zone_a for z in zones], 300, rng)
        pb = _samples(rb, [z.zone_b for z in zones], 300, rng)
        ia = rng.integers(0, len(pa), size=6000)
        ib = rng.integers(0, len(pb), size=6000)
        xa, xb = pa[ia], pb[ib]
        # pairs near the shared stretch, where the band matters: b's positions offset along a's
        near = rng.uniform(size=xa.size) < 0.5
        if zones and zones[0].band is not None:
            xb[near] = np.clip(xa[near] + zones[0].band.offset + rng.uniform(-4, 4, size=int(near.sum())),
                               0.0, rb.path_length)
        fa, fb = _footprints(ra, xa, rng), _footprints(rb, xb, rng)
        overlap = shapely.area(shapely.intersection(fa, fb)) > 1e-9
        contacts += int(overlap.sum())
        covered = np.zeros(len(xa), dtype=bool)
        for z in zones:
            inside = ((z.zone_a[0] - TOL <= xa) & (xa <= z.zone_a[1] + TOL)
                      & (z.zone_b[0] - TOL <= xb) & (xb <= z.zone_b[1] + TOL))
            if z.band is not None:
                inside &= np.abs(xb - xa - z.band.offset) < z.band.half + TOL
            covered |= inside
        bad = np.flatnonzero(overlap & ~covered)
        assert bad.size == 0, (trial, ra, rb, zones, xa[bad[:3]], xb[bad[:3]])
    assert banded >= 40  # most trials make a following zone
    assert contacts > 20_000


# --------------------------------------------------------------------------
# floor polygons (world-frame obstacles) and turns


def _square(x0: float, x1: float, y0: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def test_polygon_interval_on_a_straight_lane() -> None:
    from pvtplan.geometry import polygon_interval

    lane = Robot("r", ((0.0, 0.0), (30.0, 0.0)))  # 2 m x 1 m
    assert polygon_interval(lane, _square(10, 12, -1, 1)) == pytest.approx((9.0, 13.0), abs=TOL)
    assert polygon_interval(lane, _square(10, 12, 0.4, 3)) == pytest.approx((9.0, 13.0), abs=TOL)  # reaches in 0.1 m
    assert polygon_interval(lane, _square(10, 12, 0.5, 3)) is None  # touches the footprint's side: no contact
    assert polygon_interval(lane, _square(10, 12, 0.6, 3)) is None
    start = polygon_interval(lane, _square(-5, 0.5, -1, 1))
    assert start is not None and start[0] < 0.0 < 1.5 == pytest.approx(start[1])  # a robot standing at p = 0 is inside
    goal = polygon_interval(lane, _square(29.5, 40, -1, 1))
    assert goal is not None and goal[0] == pytest.approx(28.5) and goal[1] > 30.0


def test_polygon_interval_is_conservative_against_brute_force() -> None:
    from pvtplan.geometry import floor_polygon, polygon_interval

    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(60):
        pts = np.cumsum(rng.uniform(-6, 6, size=(int(rng.integers(2, 5)), 2)), axis=0)
        robot = Robot("r", tuple(map(tuple, pts)), length=float(rng.uniform(0.5, 3)), width=float(rng.uniform(0.3, 2)))
        centre = pts[int(rng.integers(len(pts)))] + rng.uniform(-3, 3, size=2)
        ang = np.sort(rng.uniform(0, 2 * math.pi, size=int(rng.integers(3, 7))))
        rad = rng.uniform(0.5, 4, size=len(ang))
        try:
            poly = floor_polygon([(float(centre[0] + r * math.cos(a)), float(centre[1] + r * math.sin(a)))
                                  for a, r in zip(ang, rad)])
        except InvalidInput:
            continue
        interval = polygon_interval(robot, poly)
        for p in np.linspace(0.0, robot.path_length, 400):
            touch = footprint(robot, float(p)).intersection(poly).area > 1e-9
            if touch:
                checked += 1
                assert interval is not None and interval[0] - TOL <= p <= interval[1] + TOL, (p, interval)
    assert checked > 500  # the sample does exercise contacts


def test_polygon_interval_at_a_corner_covers_the_turn() -> None:
    from pvtplan.geometry import polygon_interval

    corner = Robot("c", ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)))
    got = polygon_interval(corner, _square(10.6, 12, -2, -0.6))  # outside both straight sweeps, inside the turning disc
    assert got is not None and got[0] <= 10.0 <= got[1]


@pytest.mark.parametrize(
    "points, message",
    [
        ([(0, 0), (1, 0)], "at least 3 points, got 2"),
        ([(0, 0), (1, 0), (0, 0)], "at least 3 points, got 2"),
        ([(0, 0), (2, 2), (2, 0), (0, 2)], r"not a simple polygon: self-intersection at \(1, 1\)"),
        ([(0, 0), (1, 1), (3, 3)], "no area"),
    ],
)
def test_floor_polygon_refuses_bad_outlines(points: list[tuple[float, float]], message: str) -> None:
    from pvtplan.geometry import floor_polygon, polygon_interval

    with pytest.raises(InvalidInput, match=message):
        floor_polygon(points)
    with pytest.raises(InvalidInput, match=message):
        polygon_interval(Robot("r", ((0.0, 0.0), (9.0, 0.0))), points)


def test_turns() -> None:
    from pvtplan.geometry import turns

    assert turns(((0, 0), (10, 0))) == []
    got = turns(((0, 0), (10, 0), (10, 0), (10, 5), (0, 5), (3, 9)))
    assert [s for s, _ in got] == pytest.approx([10.0, 15.0, 25.0])
    assert [a for _, a in got] == pytest.approx([90.0, 90.0, 180.0 - math.degrees(math.atan2(4, 3))])  # west, then (3, 4)
    assert turns(((0, 0), (10, 0), (0, 0)))[0][1] == pytest.approx(180.0)
    assert turns(((0, 0), (5, 0), (10, 0)))[0][1] == pytest.approx(0.0)


def test_a_piece_met_only_at_a_corner_gives_a_real_interval() -> None:
    # two lanes 1.5 m apart (0.5 m between the footprints' sides); b turns off at (20.75, 0.75), where
    # only its turning disc reaches a's lane: the exact set is the vertex alone, a zero-width zone
    from pvtplan.geometry import MIN_ZONE_HALF, polygon_interval
    from pvtplan.tolerances import DET_TOL

    a = Robot("a", ((0.0, -0.75), (40.0, -0.75)))
    b = Robot("b", ((40.0, 0.75), (20.75, 0.75), (20.75, 20.0)))
    (zone,) = conflict_zones(a, b)
    lo, hi = zone.zone_b
    assert lo + DET_TOL < 19.25 < hi - DET_TOL and hi - lo == pytest.approx(2 * MIN_ZONE_HALF)
    assert zone.zone_a[1] - zone.zone_a[0] > 2.0
    got = polygon_interval(b, _square(20.0, 21.5, -0.4, -0.3))  # below b's lane, inside the disc only
    assert got is not None and got[0] < 19.25 < got[1]
