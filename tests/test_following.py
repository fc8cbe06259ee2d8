"""Robots that follow each other on shared lanes (issue 8, item 2; docs/model.md, section 4).

The band maths against independent brute force (its own Gaussian, its own
model of presence and noise clocks), then whole scenarios: convoys, a
follower far behind, a leader at rest ahead of a moving follower, a merge
with queueing, each planned by both methods, verified and simulated.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from pvtplan.model import Band, Box, Limits, Segment, Trajectory
from pvtplan.risk.bands import band_cover, band_forbidden, band_peak, gap_probability
from pvtplan.risk.occupancy import Occupancy
from pvtplan.risk.presence import RobotModel
from pvtplan.single import plan_motion

from risk.risk_cases import random_traj, traj

MODELS = [RobotModel(n, s, g) for n in ("time", "distance") for s in ("present", "absent") for g in ("stay", "leave")]


# --------------------------------------------------------------------------
# An independent reference of the model (docs/model.md, sections 2-4)


def ref_state(tr: Trajectory, sigma: float, model: RobotModel, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planned position, drift std and existence at times t, from the segments."""
    t = np.asarray(t, dtype=float)
    q = np.zeros(t.shape)
    for seg in tr.segments:
        tau = np.clip(t - seg.t, 0.0, seg.dt)
        inside = t >= seg.t
        q = np.where(inside, seg.p + seg.v * tau + 0.5 * seg.a * tau * tau, q)
    t0, t1 = tr.t_start, tr.arrival_time
    if model.noise == "time":
        s = sigma * np.sqrt(np.clip(t, t0, t1) - t0)
    else:
        s = sigma * np.sqrt(np.maximum(q, 0.0))
    exists = np.ones(t.shape, dtype=bool)
    if model.at_start == "absent":
        exists &= t >= t0
    if model.at_goal == "leave":
        exists &= t <= t1
    return q, s, exists


def ref_inside(q: np.ndarray, s: np.ndarray, lo: float, hi: float) -> np.ndarray:
    noisy = s > 0
    ss = np.where(noisy, s, 1.0)
    p = norm.cdf((hi - q) / ss) - norm.cdf((lo - q) / ss)
    return np.where(noisy, p, ((q > lo) & (q < hi)).astype(float))


def ref_gap(qi: np.ndarray, si: np.ndarray, qj: np.ndarray, sj: np.ndarray, d: float, c: float) -> np.ndarray:
    s = np.hypot(si, sj)
    m = qj - qi - d
    return ref_inside(m, s, -c, c)


def random_pair(rng: np.random.Generator) -> tuple[Trajectory, Trajectory, Band, tuple[float, float], tuple[float, float]]:
    """Two trajectories on one lane (j starting some metres behind i), a band and the zones."""
    ti, tj = random_traj(rng), random_traj(rng)
    d = float(rng.uniform(-6.0, 6.0))  # on the lane p_j = p_i + d
    c = float(rng.uniform(0.5, 3.0))
    zone_i = (float(rng.uniform(-3.0, 2.0)), float(ti.path_length + rng.uniform(-2.0, 3.0)))
    zone_j = (float(rng.uniform(-3.0, 2.0)), float(tj.path_length + rng.uniform(-2.0, 3.0)))
    if zone_i[1] <= zone_i[0] + 0.5:
        zone_i = (zone_i[0], zone_i[0] + 5.0)
    if zone_j[1] <= zone_j[0] + 0.5:
        zone_j = (zone_j[0], zone_j[0] + 5.0)
    return ti, tj, Band(d, c), zone_i, zone_j


# --------------------------------------------------------------------------
# The gap probability and the band's peak


def test_gap_probability_matches_the_reference() -> None:
    rng = np.random.default_rng(1)
    for trial in range(60):
        ti, tj, band, zi, zj = random_pair(rng)
        mi, mj = MODELS[trial % 8], MODELS[(trial // 8) % 8]
        si, sj = float(rng.choice([0.0, 0.1, 0.3])), float(rng.choice([0.0, 0.2]))
        oi, oj = Occupancy(ti, si, zi, model=mi), Occupancy(tj, sj, zj, model=mj)
        ts = np.linspace(-3.0, max(ti.arrival_time, tj.arrival_time) + 5.0, 2001)
        qi, s_i, ei = ref_state(ti, si, mi, ts)
        qj, s_j, ej = ref_state(tj, sj, mj, ts)
        want = np.where(ei & ej, ref_gap(qi, s_i, qj, s_j, band.offset, band.half), 0.0)
        got = gap_probability(oi, oj, band, ts)
        # away from the band's edge where a noiseless gap is an indicator
        edge = (np.hypot(s_i, s_j) == 0) & (np.abs(np.abs(qj - qi - band.offset) - band.half) < 1e-9)
        assert np.allclose(got[~edge], want[~edge], rtol=1e-9, atol=1e-12), trial


def _ref_min(ti: Trajectory, si: float, mi: RobotModel, zi: tuple[float, float], tj: Trajectory, sj: float,
             mj: RobotModel, zj: tuple[float, float], band: Band, ts: np.ndarray) -> np.ndarray:
    qi, s_i, ei = ref_state(ti, si, mi, ts)
    qj, s_j, ej = ref_state(tj, sj, mj, ts)
    prod = ref_inside(qi, s_i, *zi) * ref_inside(qj, s_j, *zj)
    return np.where(ei & ej, np.minimum(prod, ref_gap(qi, s_i, qj, s_j, band.offset, band.half)), 0.0)


def test_band_peak_against_a_dense_grid() -> None:
    """The peak is attained where it says, and no grid instant beats it beyond the tolerance."""
    rng = np.random.default_rng(2)
    found = 0
    for trial in range(80):
        ti, tj, band, zi, zj = random_pair(rng)
        mi, mj = MODELS[trial % 8], MODELS[(3 * trial + 1) % 8]
        si, sj = 0.15, float(rng.choice([0.0, 0.1]))
        oi = Occupancy(ti, si, zi, model=mi, det_tol=0.0)
        oj = Occupancy(tj, sj, zj, model=mj, det_tol=0.0)
        peak = band_peak(oi, oj, band, det_tol=0.0)
        assert peak is not None
        t_pk, p_pk = peak
        top = max(ti.arrival_time, tj.arrival_time)
        ts = np.concatenate((np.linspace(-5.0, top + 5.0, 20001), [t_pk], top + np.geomspace(1e-3, 1e4, 200)))
        ref = _ref_min(ti, si, mi, zi, tj, sj, mj, zj, band, ts)
        assert float(ref[-201]) == pytest.approx(p_pk, rel=1e-7, abs=1e-12), trial  # attained at t_pk
        assert float(ref.max()) <= p_pk + max(1e-12, 1e-5 * p_pk) + 1e-12, (trial, float(ref.max()), p_pk)
        found += p_pk > 1e-3
        # the level query agrees with the peak
        for level in (0.5 * p_pk, 2.0 * p_pk):
            if 1e-9 < level < 1.0:
                hit = band_peak(oi, oj, band, level=level, det_tol=0.0)
                assert (hit is not None) == (p_pk > level * (1 + 1e-5)) or abs(p_pk - level) < 1e-5 * level
                if hit is not None:
                    assert hit[1] > level
    assert found > 20


def test_noiseless_band_is_exact_and_touching_is_no_conflict() -> None:
    lim = Limits(0.0, 2.0, -1.5, 1.0)
    lead = plan_motion(54.0, lim)
    model = RobotModel("distance", "present", "leave")
    zone = (-2.0, 56.0)
    band = Band(3.0, 2.0)
    oi = Occupancy(lead, 0.0, zone, model=model, det_tol=1e-6)

    def shifted(dt: float) -> Occupancy:
        tr = Trajectory(tuple(Segment(s.t + dt, s.p, s.v, s.a, s.dt) for s in lead.segments))
        return Occupancy(tr, 0.0, zone, model=model, det_tol=1e-6)

    # j starts 3 m behind on the lane (p_j = p_i + 3 there): the same motion
    # 1 s later keeps a gap of 3 m or more; 0.5 s earlier it closes to exactly
    # 2 m = c while both cruise (touching: no conflict); 1 s earlier, 1 m
    assert band_peak(oi, shifted(1.0), band, level=0.01) is None
    assert band_peak(oi, shifted(-0.5), band, level=0.01) is None
    hit = band_peak(oi, shifted(-1.0), band, level=0.01)
    assert hit is not None and hit[1] == 1.0
    # exactly at the band's edge (gap 2 m behind on the lane, both standing): touching, no conflict
    stand_i = Trajectory((Segment(0.0, 0.0, 0.0, 0.0, 5.0),))
    stand_j = Trajectory((Segment(0.0, 0.0, 0.0, 0.0, 5.0),))
    edge = Band(-2.0, 2.0)
    o_i = Occupancy(stand_i, 0.0, (-5.0, 5.0), model=model, det_tol=1e-6)
    o_j = Occupancy(stand_j, 0.0, (-5.0, 5.0), model=model, det_tol=1e-6)
    assert band_peak(o_i, o_j, edge, level=0.01) is None
    assert band_peak(o_i, o_j, Band(-1.9, 2.0), level=0.01) is not None


# --------------------------------------------------------------------------
# The staircase cover


def _product_cover(ti: Trajectory, si: float, mi: RobotModel, zi: tuple[float, float], zj: tuple[float, float],
                   sj: float, mj: RobotModel, t0_j: float, length_j: float, p_eps: float) -> list[Box]:
    from pvtplan.risk import induced_region_cover

    return induced_region_cover(ti, si, zi, zj, sj, t0_j, p_eps, model_i=mi, model_j=mj, length_j=length_j,
                                source="i")


def _in_boxes(boxes: list[Box], t: np.ndarray, q: np.ndarray) -> np.ndarray:
    hit = np.zeros(t.shape, dtype=bool)
    for b in boxes:
        st = 1e-9 * (1.0 + np.abs(t))
        hit |= (t >= b.t_lo - st) & (t <= b.t_hi + st) & (q >= b.p_lo - 1e-9) & (q <= b.p_hi + 1e-9)
    return hit


@pytest.mark.parametrize("step", [0.5, 1.0, 0.25])
def test_band_cover_contains_the_exact_region(step: float) -> None:
    rng = np.random.default_rng(int(4 * step))
    p_eps = 0.01
    covered_points = 0
    for trial in range(24):
        ti, tj, band, zi, zj = random_pair(rng)
        mi, mj = MODELS[trial % 8], MODELS[(5 * trial + 2) % 8]
        si, sj = float(rng.choice([0.0, 0.1, 0.3])), float(rng.choice([0.0, 0.1, 0.3]))
        t0_j, length_j = float(rng.uniform(0.0, 3.0)), float(rng.uniform(20.0, 40.0))
        oi = Occupancy(ti, si, zi, model=mi)
        prod = _product_cover(ti, si, mi, zi, zj, sj, mj, t0_j, length_j, p_eps)
        boxes = band_cover(oi, band, prod, sj, mj, t0_j, length_j, p_eps, step=step)
        # every box lies within a product box
        for b in boxes:
            assert any(b.t_lo >= p.t_lo and b.t_hi <= p.t_hi and b.p_lo >= p.p_lo and b.p_hi <= p.p_hi for p in prod)
        top = max(ti.arrival_time, t0_j) + 10.0
        ts = np.linspace(-3.0, top, 500)
        qs = np.linspace(0.0, length_j, 300)
        qi, s_i, ei = ref_state(ti, si, mi, ts)
        tt, qq = np.meshgrid(ts, qs, indexing="ij")
        # j's clock at (t, q) for a robot that has not parked there
        if sj == 0:
            s_j = np.zeros(tt.shape)
        elif mj.noise == "distance":
            s_j = sj * np.sqrt(qq)
        else:
            s_j = sj * np.sqrt(np.maximum(tt - t0_j, 0.0))
        p_i = np.where(ei, ref_inside(qi, s_i, *zi), 0.0)[:, None]
        prod_mask = p_i * ref_inside(qq, s_j, *zj) > p_eps
        gap = ref_gap(qi[:, None], s_i[:, None], qq, s_j, band.offset, band.half)
        # where j can be: after its start, or standing at p = 0 before it if present
        reach = (tt >= t0_j) | ((qq == 0.0) & (mj.at_start == "present"))
        exact = prod_mask & (gap > p_eps) & ei[:, None] & reach
        covered_points += int(exact.sum())
        missed = exact & ~_in_boxes(boxes, tt, qq)
        assert not missed.any(), (trial, tt[missed][:3], qq[missed][:3])
        if mj.noise == "time" and mj.at_goal == "stay" and sj > 0:
            # parked at its goal since some arrival T, j's clock is frozen at T - t0_j
            for frac in (0.0, 0.3, 0.7):
                s_park = sj * np.sqrt(np.maximum(frac * (ts - t0_j), 0.0))
                at_goal = (ref_inside(np.full(ts.shape, length_j), s_park, *zj) * p_i[:, 0] > p_eps)
                at_goal &= ref_gap(qi, s_i, np.full(ts.shape, length_j), s_park, band.offset, band.half) > p_eps
                at_goal &= ei & (ts >= t0_j)
                assert _in_boxes(boxes, ts, np.full(ts.shape, length_j))[at_goal].all(), trial
        # the module's own mask agrees with the reference (j not parked)
        mask = band_forbidden(oi, band, sj, mj, t0_j, length_j, p_eps, ts, qs)
        assert np.array_equal(mask, (gap > p_eps) & ei[:, None])
    assert covered_points > 5_000


def test_staircase_box_count_and_tightness() -> None:
    """On a lane, a step per c/2 of the leader's travel: about 2 L / c boxes,
    each no taller than the step plus twice the band's largest half-width."""
    lim = Limits(0.0, 2.0, -1.5, 1.0)
    model = RobotModel("distance", "present", "leave")
    lead = plan_motion(54.0, lim)
    zi, zj = (-2.0, 53.0), (1.0, 56.0)
    band = Band(3.0, 2.0)
    oi = Occupancy(lead, 0.1, zi, model=model)
    prod = _product_cover(lead, 0.1, model, zi, zj, 0.1, model, 0.0, 54.0, 0.01)
    for step, n_max in ((0.5, 60), (1.0, 31), (0.25, 115)):
        boxes = band_cover(oi, band, prod, 0.1, model, 0.0, 54.0, 0.01, step=step)
        assert len(boxes) <= n_max
        # the band at the end: S = sqrt(2) 0.1 sqrt(54), h solves P(|N(h, S^2)| < 2) = 0.01
        s_end = math.sqrt(2.0) * 0.1 * math.sqrt(56.0)
        h_end = 2.0 + s_end * norm.ppf(0.99)  # an upper bound of the half-width
        for b in boxes:
            assert b.p_hi - b.p_lo <= step * 2.0 + 2.0 * h_end + 1e-9
        # consecutive steps overlap in position: no motion slips between them
        steps = sorted(boxes, key=lambda b: b.t_lo)
        for b1, b2 in zip(steps, steps[1:]):
            assert b1.t_hi == b2.t_lo and b2.p_lo < b1.p_hi and b2.p_hi >= b1.p_hi
        follower = plan_motion(54.0, lim, obstacles=boxes)
        assert follower.arrival_time > lead.arrival_time


# --------------------------------------------------------------------------
# Whole scenarios: planned by both methods, verified, simulated

from pathlib import Path  # noqa: E402

from pvtplan.coordinate import RiskDomain, plan  # noqa: E402
from pvtplan.geometry import scenario_zones  # noqa: E402
from pvtplan.io import load_scenario  # noqa: E402
from pvtplan.model import Plan, Robot, Scenario  # noqa: E402
from pvtplan.simulate import simulate  # noqa: E402
from pvtplan.verify import verify_plan  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LANE_LIMITS = Limits(v_min=0.0, v_max=2.0, a_min=-1.5, a_max=1.0)


def lane_robot(rid: str, x0: float, length: float = 54.0, **kw: object) -> Robot:
    args: dict[str, object] = {"limits": LANE_LIMITS, "sigma": 0.1, "at_goal": "leave"}
    args.update(kw)
    return Robot(rid, ((x0, 0.0), (x0 + length, 0.0)), **args)  # type: ignore[arg-type]


def without_bands(sc: Scenario) -> RiskDomain:
    """The exclusion model of before: every shared stretch one zone, no band."""
    import dataclasses

    zones = {k: [dataclasses.replace(z, band=None) for z in v] for k, v in scenario_zones(sc).items()}
    return RiskDomain(sc, zones)


def checked(sc: Scenario, p: Plan, samples: int = 2000) -> None:
    """A solved plan passes verify, and the Monte Carlo frequencies agree with
    verify's bound (the analytic value bounds the contact probability from
    above) and show no violation."""
    assert p.solved, p.reason
    rep = verify_plan(sc, p)
    assert rep.ok, rep.violations
    p_eps = sc.safety.p_eps
    assert all(c.peak <= p_eps * (1 + 1e-6) for c in rep.pairs)
    mc = simulate(sc, p, samples=samples, seed=1, dt=0.1)
    assert not mc.violation
    for row in mc.pairs:
        for z in row.zones:
            # frequencies at the analytic peak: the bound is not beaten beyond sampling
            # error. At 99.9%, not 95%: the bound is tight (convoy.yaml's c3-c4 zone:
            # analytic 5.3e-4, 50,000 runs 5.8e-4 [4.0e-4, 8.3e-4]), and with a dozen
            # zones per plan a 95% interval alone misses now and then (4 of 2000 there)
            hits = round(z.freq_at_analytic_peak * samples)
            assert wilson_lower(hits, samples, 3.29) <= z.analytic_peak + 1e-12, z


def wilson_lower(k: int, n: int, z: float) -> float:
    """Lower end of the Wilson score interval of k successes in n trials (z: the normal quantile)."""
    f = k / n
    centre = f + z * z / (2 * n)
    spread = z * math.sqrt(f * (1 - f) / n + z * z / (4 * n * n))
    return max(0.0, (centre - spread) / (1 + z * z / n))


def delay_needed(leader: Trajectory, d: float, c: float, sigma: float, p_eps: float) -> float:
    """Reference headway in time: the smallest delay tau such that a copy of the
    leader's motion started tau later (same path length, 'leave', distance
    clock) keeps the gap probability <= p_eps at every instant (bisection on
    a dense grid, with the reference Gaussian)."""
    ts = np.linspace(leader.t_start, leader.arrival_time, 4001)
    q_i = leader.position(ts)
    s_i = sigma * np.sqrt(np.maximum(q_i, 0.0))

    def worst(tau: float) -> float:
        q_j = leader.position(ts - tau)
        s_j = sigma * np.sqrt(np.maximum(q_j, 0.0))
        return float(ref_gap(q_i, s_i, q_j, s_j, d, c).max())

    lo, hi = 0.0, 10.0
    assert worst(hi) <= p_eps
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if worst(mid) <= p_eps else (mid, hi)
    return hi


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_the_issues_convoy_of_three_follows_at_its_headway(method: str) -> None:
    # a ahead of b ahead of c, 3 m apart (1 m between footprints); ids in
    # lane order, so prioritized planning's default order (ties by id) is the lane's
    sc = Scenario((lane_robot("a", 6.0), lane_robot("b", 3.0), lane_robot("c", 0.0)))
    p = plan(sc, method, time_limit=60)
    checked(sc, p)
    free = plan_motion(54.0, LANE_LIMITS).arrival_time
    tau = delay_needed(plan_motion(54.0, LANE_LIMITS), 3.0, 2.0, 0.1, 0.01)
    reference = free + 2.0 * tau  # each follower a delayed copy of the one ahead
    assert p.makespan is not None
    assert free < p.makespan <= 1.1 * reference, (p.makespan, reference)
    # the order on the lane holds: nobody passes through anybody
    arrivals = [p.trajectories[r].arrival_time for r in ("a", "b", "c")]
    assert arrivals == sorted(arrivals)
    # under the exclusion model of before each waits until the one ahead has left the lane
    old = plan(sc, method, domain=without_bands(sc), time_limit=30)
    assert not old.solved or (old.makespan is not None and old.makespan > p.makespan + 2 * 20.0)


def test_tight_cover_follows_closer() -> None:
    sc = Scenario((lane_robot("a", 6.0), lane_robot("b", 3.0), lane_robot("c", 0.0)))
    safe = plan(sc, "pcbs", time_limit=60)
    tight = plan(sc, "pcbs", cover="tight", time_limit=60)
    checked(sc, tight, samples=1000)
    assert safe.makespan is not None and tight.makespan is not None
    assert tight.makespan < safe.makespan - 0.2  # finer steps lose less headway


def test_a_follower_20_m_behind_does_not_wait_for_the_whole_stretch() -> None:
    sc = Scenario((lane_robot("lead", 20.0, 60.0), lane_robot("follow", 0.0, 60.0)))
    free = plan_motion(60.0, LANE_LIMITS).arrival_time
    for method in ("prior", "pcbs"):
        p = plan(sc, method, order=("lead", "follow") if method == "prior" else None, time_limit=60)
        checked(sc, p)
        assert p.makespan == pytest.approx(free, abs=1e-6)  # 20 m is more than the headway it needs
    # under exclusion the follower waits until the leader has left the shared 40 m
    old = plan(sc, "pcbs", domain=without_bands(sc), time_limit=60)
    assert old.solved and old.makespan is not None and old.makespan > free + 10.0


def test_a_leader_at_rest_ahead_of_a_follower_at_speed() -> None:
    # the follower enters the lane at 2 m/s 6 m behind a leader that starts from rest
    lead = lane_robot("lead", 6.0, 60.0)
    follow = lane_robot("follow", 0.0, 60.0, v_start=2.0, at_start="absent")
    sc = Scenario((lead, follow))
    for method in ("prior", "pcbs"):
        p = plan(sc, method, order=("lead", "follow") if method == "prior" else None, time_limit=60)
        checked(sc, p)
        assert p.trajectories["lead"].arrival_time == pytest.approx(plan_motion(60.0, LANE_LIMITS).arrival_time)
        # the follower brakes behind it
        assert p.trajectories["follow"].arrival_time > plan_motion(60.0, LANE_LIMITS, v_start=2.0).arrival_time


def test_wrong_priority_order_fails_for_that_robot_and_pcbs_finds_the_order() -> None:
    sc = Scenario((lane_robot("lead", 3.0), lane_robot("follow", 0.0)))
    wrong = plan(sc, "prior", order=("follow", "lead"))
    assert wrong.status == "infeasible" and "robot 'lead'" in wrong.reason
    right = plan(sc, "prior", order=("lead", "follow"))
    checked(sc, right, samples=1000)
    cbs = plan(sc, "pcbs")
    assert cbs.solved and cbs.makespan == pytest.approx(right.makespan)


def test_a_pair_starting_inside_its_band_cannot_be_served() -> None:
    # 1 m apart with 2 m footprints: in contact before anyone moves
    sc = Scenario((lane_robot("lead", 1.0), lane_robot("follow", 0.0)))
    for method in ("prior", "pcbs"):
        p = plan(sc, method)
        assert p.status == "infeasible"
        assert "'lead' and 'follow'" in p.reason and "headway band" in p.reason and "cannot be served" in p.reason
    # one that appears only once the other has left its start is fine
    later = Scenario((lane_robot("lead", 1.0), lane_robot("follow", 0.0, t_start=3.0, at_start="absent")))
    checked(later, plan(later, "pcbs"), samples=1000)


def test_head_on_on_a_shared_stretch_stays_whole_stretch_exclusion() -> None:
    east = Robot("east", ((0.0, 0.0), (40.0, 0.0)), limits=LANE_LIMITS, sigma=0.1, at_start="absent",
                 at_goal="leave")
    west = Robot("west", ((50.0, 0.0), (10.0, 0.0)), limits=LANE_LIMITS, sigma=0.1, at_start="absent",
                 at_goal="leave", t_start=0.0)
    sc = Scenario((east, west))
    (z,) = scenario_zones(sc)[("east", "west")]
    assert z.band is None
    p = plan(sc, "pcbs")
    checked(sc, p, samples=1000)
    # one of them waits until the other has left the shared stretch (x in [10, 40] plus the footprints)
    te, tw = p.trajectories["east"], p.trajectories["west"]
    first, second = (te, tw) if te.arrival_time < tw.arrival_time else (tw, te)
    assert second.arrival_time > first.arrival_time + 10.0


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_convoy_of_five_example(method: str) -> None:
    sc = load_scenario(EXAMPLES / "convoy.yaml")
    p = plan(sc, method, time_limit=60)
    checked(sc, p)
    arrivals = [p.trajectories[r].arrival_time for r in sc.ids]
    assert arrivals == sorted(arrivals)
    free = plan_motion(60.0, sc.robots[0].limits).arrival_time
    assert p.makespan is not None and p.makespan < free + 4 * 2.0  # under 2 s per follower


def test_merge_queue_example() -> None:
    sc = load_scenario(EXAMPLES / "merge_queue.yaml")
    # each lane's order is fixed by the band; who merges first is the planner's choice
    for method, order in (("prior", ("m1", "m2", "q1", "q2")), ("pcbs", None)):
        p = plan(sc, method, order=order, time_limit=60)
        checked(sc, p)
    # prioritized planning in an order against a lane's fails for that robot
    wrong = plan(sc, "prior", order=("m1", "m2", "q2", "q1"))
    assert wrong.status == "infeasible" and "robot 'q1'" in wrong.reason
    # the ramp's robots queue: the second waits for the first to merge
    p = plan(sc, "pcbs", time_limit=60)
    q1, q2 = p.trajectories["q1"], p.trajectories["q2"]
    alone = {r.id: plan_motion(r.path_length, r.limits, **_kw(r)).arrival_time for r in sc.robots}
    assert q1.arrival_time > alone["q1"] + 1.0 and q2.arrival_time > alone["q2"] + 1.0


def _kw(r: Robot) -> dict[str, object]:
    from pvtplan.coordinate.domain import planner_kwargs

    return planner_kwargs(r)


def test_domain_band_peaks_agree_with_verify() -> None:
    """Two independent computations of min(P_a P_b, G) on planned pairs: the
    domain's branch and bound (risk.bands) and verify's event search."""
    sc = load_scenario(EXAMPLES / "merge_queue.yaml")
    p = plan(sc, "pcbs", time_limit=60)
    assert p.solved
    rep = verify_plan(sc, p)
    zones = scenario_zones(sc)
    dom = RiskDomain(sc, zones)
    checks = {(c.robots, c.index): c.peak for c in rep.pairs}
    n_band = 0
    for (a, b), zs in zones.items():
        for k, z in enumerate(zs):
            peak = dom._peak(id(z), z, p.trajectories[z.a], p.trajectories[z.b])[1]
            ver = checks[((a, b), k)]
            assert ver <= peak * (1 + 1e-5) + 1e-12 and peak <= ver * (1 + 1e-3) + 1e-9, (a, b, peak, ver)
            n_band += z.band is not None
    assert n_band >= 5


def test_the_followers_plane_shows_the_band_and_its_staircase() -> None:
    from pvtplan.regions import plan_regions

    sc = Scenario((lane_robot("a", 6.0), lane_robot("b", 3.0), lane_robot("c", 0.0)))
    p = plan(sc, "pcbs", time_limit=60)
    ts = np.linspace(0.0, 32.0, 200)
    regions = plan_regions(sc, p, t_grid=ts, q_points=150)
    reg = regions["b"]
    assert reg.exact is not None
    (from_a,) = [r for r in reg.exact if r.source == "a"]
    boxes = [b for b in reg.induced if b.source == "a"]
    tt, qq = np.meshgrid(reg.t_grid, reg.q_grid, indexing="ij")
    # a band along a's motion (3 m ahead on b's path), not the whole lane
    centre = p.trajectories["a"].position(reg.t_grid)[:, None] + 3.0
    assert from_a.mask.any()
    assert not (from_a.mask & (np.abs(qq - centre) > 8.0)).any()
    assert (from_a.mask & (np.abs(qq - centre) < 1.0)).sum() > 0.9 * (np.abs(qq - centre) < 1.0).sum()
    # covered by its staircase, a box per metre of a's travel or so
    assert _in_boxes(boxes, tt, qq)[from_a.mask].all()
    assert 40 <= len(boxes) <= 80
