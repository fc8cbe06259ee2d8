"""Whole-run risk (docs/model.md 7): the certified bound of risk.wholerun
against independent references.

- the closed forms (Bachelier-Levy for a line, the rising line with a
  Gaussian start) against numerical integration of the first-passage density
  (the inverse Gaussian) and of the start's Gaussian;
- the one-robot factors F^ (first time past the entry) and G^ (last time
  short of the exit) against the exact first passage on the distance clock
  and against Monte Carlo on the time clock (a fine grid with the Brownian
  bridge between its steps, written here from the model);
- zone bounds: never below a Monte Carlo estimate's lower 95% limit, within a
  factor of 3 of it where it is measurable, in agreement with verify's
  independent evaluation, exact without noise;
- presence (parked in a zone, gone at the goal), following zones, the
  partition sum's monotonicity, the follower's boxes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate
from scipy.special import ndtr

from pvtplan import Box, Limits
from pvtplan.errors import InvalidInput
from pvtplan.model import Band, Robot, Trajectory
from pvtplan.risk import RobotModel, entry_bound, exit_bound, follower_box, order_bound, zone_whole_run
from pvtplan.risk import wholerun as wr
from pvtplan.simulate import wilson
from pvtplan.single import plan_motion
from pvtplan.verify.analytic import Track
from pvtplan.verify.wholerun import zone_run

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
ZONE = (33.5, 36.5)
TIME = RobotModel("time", "absent", "leave")
DIST = RobotModel("distance", "absent", "leave")


def first(obstacles: list[Box] | None = None, v0: float = 3.0, t0: float = 0.0) -> Trajectory:
    return plan_motion(70.0, LIM, obstacles or [], v_start=v0, t_start=t0)


#: i cruises through its zone first; j is held back by a box (it brakes and
#: enters later), or waits right before the zone (slow approach)
I = first()
J_LATE = first([Box(0.0, 14.0, 31.0, 39.0)])
J_WAIT = first([Box(0.0, 14.0, 36.0, 39.0)], v0=1.0)


# --------------------------------------------------------------------------- an independent Monte Carlo


def mc_pair(ta: Trajectory, sa: float, ma: RobotModel, za: tuple[float, float], tb: Trajectory, sb: float,
            mb: RobotModel, zb: tuple[float, float], n: int, seed: int, band: tuple[float, float] | None = None,
            dt: float = 0.01) -> tuple[int, int]:
    """Conflicts at some time in one zone, by direct simulation of both robots
    on a fine grid, with the Brownian bridge's crossing probability between
    steps (both robots visit their zones within the step, and the band when
    given, counts as a conflict: an over-count of order dt). Returns (k, n)."""
    rng = np.random.default_rng(seed)
    lo = min(ta.t_start, tb.t_start)
    hi = max(ta.arrival_time, tb.arrival_time) + dt
    t = np.arange(lo, hi, dt)

    def clock(tr: Trajectory, m: RobotModel, p: np.ndarray) -> np.ndarray:
        if m.noise == "time":
            return np.clip(t, tr.t_start, tr.arrival_time) - tr.t_start
        return p

    def exists(tr: Trajectory, m: RobotModel) -> np.ndarray:
        e = np.ones(t.size, dtype=bool)
        if m.at_start == "absent":
            e &= t >= tr.t_start
        if m.at_goal == "leave":
            e &= t <= tr.arrival_time
        return e

    pa, pb = ta.position(t), tb.position(t)
    ca, cb = clock(ta, ma, pa), clock(tb, mb, pb)
    ea, eb = exists(ta, ma), exists(tb, mb)
    wa, wb = np.zeros(n), np.zeros(n)
    hit = np.zeros(n, dtype=bool)
    xa_prev = xb_prev = None

    def visits(x0: np.ndarray, x1: np.ndarray, var: float, z: tuple[float, float]) -> np.ndarray:
        inside = lambda x: (x > z[0]) & (x < z[1])  # noqa: E731
        out = inside(x0) | inside(x1) | ((x0 <= z[0]) & (x1 >= z[1])) | ((x0 >= z[1]) & (x1 <= z[0]))
        if var > 0:
            below = (x0 <= z[0]) & (x1 <= z[0])
            above = (x0 >= z[1]) & (x1 >= z[1])
            p_up = np.exp(-2.0 * (z[0] - x0) * (z[0] - x1) / var)
            p_dn = np.exp(-2.0 * (x0 - z[1]) * (x1 - z[1]) / var)
            u = rng.random(x0.size)
            out |= (below & (u < p_up)) | (above & (u < p_dn))
        return out

    for k in range(t.size):
        if k:
            wa = wa + rng.standard_normal(n) * math.sqrt(max(ca[k] - ca[k - 1], 0.0))
            wb = wb + rng.standard_normal(n) * math.sqrt(max(cb[k] - cb[k - 1], 0.0))
        xa, xb = pa[k] + sa * wa, pb[k] + sb * wb
        if k and ea[k] and eb[k] and ea[k - 1] and eb[k - 1]:
            va = sa * sa * max(ca[k] - ca[k - 1], 0.0)
            vb = sb * sb * max(cb[k] - cb[k - 1], 0.0)
            both = visits(xa_prev, xa, va, za) & visits(xb_prev, xb, vb, zb)
            if band is not None:
                d, c = band
                both &= visits(xb_prev - xa_prev - d, xb - xa - d, va + vb, (-c, c))
            hit |= both
        xa_prev, xb_prev = xa, xb
    return int(hit.sum()), n


# --------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("x,m,T", [(1.0, 0.5, 2.0), (2.0, 2.0, 1.0), (0.5, 0.0, 1.0), (1.0, -0.3, 2.0),
                                   (-0.5, 1.0, 2.0), (3.0, 5.0, 0.5)])
def test_bachelier_levy_against_the_first_passage_density(x: float, m: float, T: float) -> None:
    # W + m theta against the level alpha = x + m T: the first-passage density
    # of a Brownian motion with drift m to alpha (the inverse Gaussian)
    alpha = x + m * T

    def density(s: float) -> float:
        return alpha / math.sqrt(2 * math.pi * s ** 3) * math.exp(-((alpha - m * s) ** 2) / (2 * s))

    exact = integrate.quad(density, 0.0, T, limit=200, epsabs=1e-14)[0]
    assert float(wr._bl(np.array([x]), np.array([m]), np.array([T]))[0]) == pytest.approx(exact, rel=1e-7, abs=1e-13)


@pytest.mark.parametrize("d,m,th", [(1.0, 1.0, 1.0), (0.5, 2.0, 0.5), (2.0, 0.5, 3.0), (-0.5, 1.5, 2.0),
                                    (4.0, 3.0, 1.0)])
def test_rising_line_against_its_gaussian_start(d: float, m: float, th: float) -> None:
    # V(th) = v ~ N(0, th); from below d a fresh Brownian motion crosses the
    # line rising at slope m with probability exp(-2 m (d - v)) (infinite horizon)
    def integrand(v: float) -> float:
        phi = math.exp(-v * v / (2 * th)) / math.sqrt(2 * math.pi * th)
        return phi * (1.0 if v >= d else math.exp(-2.0 * m * (d - v)))

    exact = integrate.quad(integrand, -40.0, d, limit=200)[0] + float(ndtr(-d / math.sqrt(th)))
    assert float(wr._gline(np.array([d]), np.array([m]), np.array([th]))[0]) == pytest.approx(exact, rel=1e-7)


def test_the_partition_sum_only_falls_when_refined_and_grows_with_its_factors() -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        f = np.sort(rng.random(12))
        g = np.sort(rng.random(12))[::-1]
        coarse = wr._abel(f[::2], g[::2])
        assert wr._abel(f, g) <= coarse + 1e-12  # adding points only lowers it
        assert wr._abel(np.minimum(f + 0.05, 1.0), g) >= wr._abel(f, g) - 1e-12
        assert wr._abel(f, np.minimum(g + 0.05, 1.0)) >= wr._abel(f, g) - 1e-12


# --------------------------------------------------------------------------- one robot


def test_entry_is_exact_on_the_distance_clock() -> None:
    # X = p + sigma W(p): past a at clock theta = p iff theta + sigma W(theta)
    # crossed a, a Brownian motion with drift 1/sigma to a level: inverse Gaussian
    sigma = 0.4
    times = np.linspace(5.0, 16.0, 12)
    got = entry_bound(I, sigma, ZONE, times, model=DIST)
    for s, g in zip(times, got):
        q = float(I.position(s))
        mu, alpha = 1.0 / sigma, ZONE[0] / sigma

        def density(th: float) -> float:
            return alpha / math.sqrt(2 * math.pi * th ** 3) * math.exp(-((alpha - mu * th) ** 2) / (2 * th))

        exact = integrate.quad(density, 0.0, q, limit=200, epsabs=1e-14)[0]
        assert g == pytest.approx(exact, rel=1e-6, abs=1e-12)


def mc_first_last(tr: Trajectory, sigma: float, zone: tuple[float, float], times: np.ndarray, n: int,
                  seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Counts of T < s and L > s at ``times`` for the time clock (leaving),
    on a fine grid with the bridge between steps."""
    rng = np.random.default_rng(seed)
    dt = 0.005
    t = np.arange(tr.t_start, tr.arrival_time + dt / 2, dt)
    t[-1] = min(t[-1], tr.arrival_time)
    p = tr.position(t)
    w = np.zeros(n)
    t_first = np.full(n, np.inf)
    t_last = np.full(n, -np.inf)
    x_prev = p[0] + 0.0 * w
    for k in range(1, t.size):
        step = t[k] - t[k - 1]
        w = w + rng.standard_normal(n) * math.sqrt(step)
        x = p[k] + sigma * w
        var = sigma * sigma * step
        u = rng.random(n)
        up = (x > zone[0]) | ((x_prev <= zone[0]) & (u < np.exp(-2 * (zone[0] - x_prev) * (zone[0] - x) / var)))
        t_first = np.where(np.isinf(t_first) & up, t[k - 1], t_first)
        dn = (x < zone[1]) | ((x_prev >= zone[1]) & (u < np.exp(-2 * (x_prev - zone[1]) * (x - zone[1]) / var)))
        t_last = np.where(dn, t[k], t_last)
        x_prev = x
    return (t_first[None, :] < times[:, None]).sum(axis=1), (t_last[None, :] > times[:, None]).sum(axis=1)


def test_entry_and_exit_bounds_hold_against_monte_carlo_on_the_time_clock() -> None:
    n = 6000
    for tr, sigma in ((I, 0.5), (J_WAIT, 0.5), (J_LATE, 0.3)):
        times = np.linspace(tr.t_start + 1.0, tr.arrival_time - 1.0, 9)
        k_f, k_g = mc_first_last(tr, sigma, ZONE, times, n, seed=3)
        f = entry_bound(tr, sigma, ZONE, times, model=TIME)
        g = exit_bound(tr, sigma, ZONE, times, model=TIME)
        lo_f, _ = wilson(k_f, n, 0.999)
        lo_g, _ = wilson(k_g, n, 0.999)
        assert np.all(f >= lo_f - 1e-12), (f, k_f / n)
        assert np.all(g >= lo_g - 1e-12), (g, k_g / n)
        assert np.all(np.diff(f) >= -1e-15) and np.all(np.diff(g) <= 1e-15)
        # and not far above: twice the chance at the instant is the most F^ can exceed it by
        q = tr.position(times)
        s = sigma * np.sqrt(times - tr.t_start)
        assert np.all(f <= np.minimum(2.0 * ndtr((q - ZONE[0]) / s), 1.0) + 1e-12)


# --------------------------------------------------------------------------- zones


CASES: list[tuple[str, Trajectory, float, Trajectory, float, RobotModel]] = [
    ("late, time, 0.5", I, 0.5, J_LATE, 0.5, TIME),
    ("late, time, 0.8", I, 0.8, J_LATE, 0.8, TIME),
    ("waits at the zone, time, 0.3", I, 0.3, J_WAIT, 0.3, TIME),
    ("late, distance, 0.5", I, 0.5, J_LATE, 0.5, DIST),
    ("waits, distance, 0.8", I, 0.8, J_WAIT, 0.8, DIST),
]


@pytest.mark.parametrize("name,ta,sa,tb,sb,model", CASES, ids=[c[0] for c in CASES])
def test_zone_bound_is_never_below_monte_carlo_and_within_three_times_it(
        name: str, ta: Trajectory, sa: float, tb: Trajectory, sb: float, model: RobotModel) -> None:
    n = 8000
    k, _ = mc_pair(ta, sa, model, ZONE, tb, sb, model, ZONE, n, seed=11)
    bound = zone_whole_run(ta, sa, ZONE, tb, sb, ZONE, model_a=model, model_b=model).bound
    lo, hi = wilson(k, n, 0.95)
    assert bound >= lo, (bound, k / n)
    if k >= 30:  # measurable: the bound is within a factor of 3 of the frequency
        assert bound <= 3.0 * hi, (bound, k / n)


@pytest.mark.parametrize("name,ta,sa,tb,sb,model", CASES, ids=[c[0] for c in CASES])
def test_zone_bound_agrees_with_verify_s_independent_evaluation(
        name: str, ta: Trajectory, sa: float, tb: Trajectory, sb: float, model: RobotModel) -> None:
    ra = Robot("a", ((0.0, 0.0), (70.0, 0.0)), limits=LIM, sigma=sa, noise=model.noise, at_start=model.at_start,
               at_goal=model.at_goal)
    rb = Robot("b", ((0.0, 0.0), (70.0, 0.0)), limits=LIM, sigma=sb, noise=model.noise, at_start=model.at_start,
               at_goal=model.at_goal)
    risk = zone_whole_run(ta, sa, ZONE, tb, sb, ZONE, model_a=model, model_b=model)
    verify = zone_run(Track(ra, ta), ZONE, Track(rb, tb), ZONE)
    assert risk.first == "a" and verify.first == "a"
    # two certified bounds of one quantity, computed apart: coarse and fast, dense and slow
    assert 0.5 * verify.value <= risk.bound <= 2.0 * verify.value


def test_without_noise_the_bound_is_exact() -> None:
    # j enters after i has left: 0; j in its zone while i is: 1; touching at a corner: 0
    assert zone_whole_run(I, 0.0, ZONE, J_LATE, 0.0, ZONE).bound == 0.0
    assert zone_whole_run(I, 0.0, ZONE, I, 0.0, ZONE).bound == 1.0
    t_exit = I.motion.first_reach(ZONE[1], False)
    touch = first([Box(0.0, t_exit, ZONE[0], ZONE[1] + 5.0)])
    assert float(touch.position(t_exit)) == pytest.approx(ZONE[0], abs=1e-7)
    assert zone_whole_run(I, 0.0, ZONE, touch, 0.0, ZONE).bound == 0.0
    # either order: the bound never needs to be told who goes first
    assert zone_whole_run(J_LATE, 0.3, ZONE, I, 0.3, ZONE).bound == pytest.approx(
        zone_whole_run(I, 0.3, ZONE, J_LATE, 0.3, ZONE).bound, rel=1e-12)


def test_overlapping_occupancies_have_no_order() -> None:
    # 0.2 s apart in one zone: neither order helps (near 1); at once without noise: 1, no order
    assert zone_whole_run(I, 0.3, ZONE, first(t0=0.2), 0.3, ZONE).bound > 0.9
    risk = zone_whole_run(I, 0.0, ZONE, first(t0=0.2), 0.0, ZONE)
    assert risk.bound == 1.0 and risk.first is None


def test_a_robot_parked_in_its_zone_counts_for_ever() -> None:
    # i parks inside its zone (goal 35 m, zone 33.5-36.5): whoever comes later,
    # however late, meets it unless i ended short of a_i or past b_i
    stay = RobotModel("distance", "absent", "stay")
    park = plan_motion(35.0, LIM, [], v_start=3.0, v_goal=0.0, at_goal="stay")
    late = first([Box(0.0, 200.0, 30.0, 40.0)])
    sigma = 0.2
    s_end = sigma * math.sqrt(35.0)
    inside_for_ever = float(ndtr((ZONE[1] - 35.0) / s_end))  # G's constant after the arrival
    bound = order_bound(park, sigma, ZONE, late, sigma, ZONE, model_first=stay, model_second=DIST)
    assert bound >= inside_for_ever * (1.0 - 1e-9)
    # and a leaving robot with the same plan is gone: j's late arrival is safe
    gone = order_bound(park, sigma, ZONE, late, sigma, ZONE, model_first=DIST, model_second=DIST)
    assert gone < 1e-6 < bound


def test_a_present_robot_standing_in_its_zone_before_it_starts() -> None:
    present = RobotModel("time", "present", "leave")
    j = first(t0=30.0)
    # j's zone covers its start: it stands in it while i passes
    risk = zone_whole_run(I, 0.2, ZONE, j, 0.2, (-1.0, 1.0), model_a=TIME, model_b=present)
    assert risk.bound == pytest.approx(1.0)


def test_following_zone_by_the_gap_against_monte_carlo() -> None:
    # b follows a on the same lane 1.5 s behind (4.5 m, the band is +-2 m)
    ta = first()
    tb = first(t0=1.5)
    zone, band = (10.0, 60.0), Band(0.0, 2.0)
    n = 6000
    for model, sigma in ((TIME, 0.3), (DIST, 0.3)):
        risk = zone_whole_run(ta, sigma, zone, tb, sigma, zone, band, model_a=model, model_b=model)
        assert risk.kind == "band"
        k, _ = mc_pair(ta, sigma, model, zone, tb, sigma, model, zone, n, seed=5, band=(0.0, 2.0), dt=0.02)
        lo, hi = wilson(k, n, 0.95)
        assert lo <= risk.bound <= 3.0 * hi, (risk.bound, k / n)


def test_bad_times_are_refused() -> None:
    with pytest.raises(InvalidInput, match="sorted"):
        entry_bound(I, 0.3, ZONE, [3.0, 1.0])


# --------------------------------------------------------------------------- the follower's boxes


@pytest.mark.parametrize("sigma,share", [(0.0, 0.01), (0.1, 0.01), (0.5, 0.0025), (0.8, 1e-4)])
def test_the_follower_box_is_certified_on_both_sides(sigma: float, share: float) -> None:
    cert = follower_box(I, sigma, ZONE, ZONE, sigma, 0.0, 70.0, 3.0, share, model_i=TIME, model_j=TIME)
    assert cert.boxes and cert.after <= share and cert.before <= share
    # contiguous, rising p_lo, one p_hi: no motion can pass some after and others before
    for b0, b1 in zip(cert.boxes, cert.boxes[1:]):
        assert b0.t_hi == pytest.approx(b1.t_lo) and b0.p_lo <= b1.p_lo and b0.p_hi == b1.p_hi
    after = first(list(cert.boxes))
    assert cert.bound_for(after) == pytest.approx(cert.after)
    real = zone_whole_run(I, sigma, ZONE, after, sigma, ZONE).bound
    assert real <= cert.after * (1.0 + 1e-9) + 1e-15
    # a follower that ignores the boxes enters one
    assert cert.bound_for(first()) is None


def test_a_follower_planned_against_the_boxes_stays_within_its_share_by_monte_carlo() -> None:
    share, sigma, n = 0.01, 0.5, 8000
    cert = follower_box(I, sigma, ZONE, ZONE, sigma, 0.0, 70.0, 3.0, share, model_i=TIME, model_j=TIME)
    j = first(list(cert.boxes))
    k, _ = mc_pair(I, sigma, TIME, ZONE, j, sigma, TIME, ZONE, n, seed=9)
    lo, _hi = wilson(k, n, 0.95)
    assert lo <= share


def test_follower_box_refuses_bad_arguments() -> None:
    with pytest.raises(InvalidInput, match="share"):
        follower_box(I, 0.3, ZONE, ZONE, 0.3, 0.0, 70.0, 3.0, 1.5)
    with pytest.raises(InvalidInput, match="v_max_j"):
        follower_box(I, 0.3, ZONE, ZONE, 0.3, 0.0, 70.0, 0.0, 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))
def test_random_pairs_never_fall_below_monte_carlo(seed: int) -> None:
    # random start times, speeds and boxes for the second robot; both clocks
    rng = np.random.default_rng(seed)
    sigma = float(rng.uniform(0.1, 0.9))
    model = TIME if seed % 2 else DIST
    ta = first(v0=float(rng.uniform(0.5, 3.0)), t0=float(rng.uniform(0.0, 2.0)))
    t_box = float(rng.uniform(8.0, 18.0))
    tb = first([Box(0.0, t_box, float(rng.uniform(20.0, 33.0)), 39.0)], v0=float(rng.uniform(0.5, 3.0)))
    n = 10000
    k, _ = mc_pair(ta, sigma, model, ZONE, tb, sigma, model, ZONE, n, seed=seed)
    bound = zone_whole_run(ta, sigma, ZONE, tb, sigma, ZONE, model_a=model, model_b=model).bound
    lo, hi = wilson(k, n, 0.95)
    assert bound >= lo
    if k >= 30:
        assert bound <= 3.0 * hi

