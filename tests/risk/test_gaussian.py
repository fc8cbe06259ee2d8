"""pvtplan.risk.gaussian: the drift model, P(q, s), half-widths and the second-order bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from risk_cases import random_traj
from scipy.stats import norm

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.risk import RobotModel
from pvtplan.risk.gaussian import _log_curvature_lower, _s_range
from pvtplan.risk.occupancy import Occupancy


def test_drift_std_values_and_sigma_zero() -> None:
    np.testing.assert_allclose(risk.drift_std(0.5, [1.0, 5.0, 0.0, -3.0], 1.0), [0.0, 1.0, 0.0, 0.0])
    assert np.all(risk.drift_std(0.0, [1.0, math.inf, -math.inf], 0.0) == 0.0)
    with pytest.raises(InvalidInput):
        risk.drift_std(-0.1, 1.0, 0.0)


def test_prob_inside_matches_scipy_norm() -> None:
    rng = np.random.default_rng(1)
    n = 20000
    q = rng.uniform(-30.0, 30.0, n)
    s = 10 ** rng.uniform(-2.0, 1.0, n)
    a = rng.uniform(-10.0, 10.0, n)
    b = a + rng.uniform(0.01, 5.0, n)
    got = risk.prob_inside(q, s, a, b)
    # Reference in the tail that keeps relative accuracy.
    right = a > q
    ref = np.where(
        right,
        norm.sf((a - q) / s) - norm.sf((b - q) / s),
        norm.cdf((b - q) / s) - norm.cdf((a - q) / s),
    )
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-300)
    assert np.all((got >= 0.0) & (got <= 1.0))
    # Far tail keeps relative accuracy (a naive cdf difference would give 0).
    assert risk.prob_inside(0.0, 1.0, 20.0, 21.0) == pytest.approx(norm.sf(20.0) - norm.sf(21.0), rel=1e-10)
    assert risk.prob_inside(0.0, 1.0, 20.0, 21.0) > 0.0


def test_prob_inside_is_the_open_indicator_when_s_is_zero() -> None:
    q = np.array([0.0, 1.0, 1.5, 2.0, 3.0])
    np.testing.assert_array_equal(risk.prob_inside(q, 0.0, 1.0, 2.0), [0.0, 0.0, 1.0, 0.0, 0.0])


def test_region_half_width_solves_the_level_and_never_falls_short() -> None:
    rng = np.random.default_rng(2)
    for _ in range(400):
        length = float(rng.uniform(0.5, 5.0))
        s = float(10 ** rng.uniform(-2.0, 1.5))
        r = float(10 ** rng.uniform(-8.0, -0.01))
        h = float(risk.region_half_width(s, r, length))
        centre = float(risk.prob_inside(0.0, s, -length / 2, length / 2))
        if centre <= r:
            assert h == 0.0
            continue
        assert h > 0.0
        # Beyond h the probability is <= r; a little inside it is > r.
        assert risk.prob_inside(h * (1 + 1e-10) + 1e-12, s, -length / 2, length / 2) <= r
        assert risk.prob_inside(h * (1 - 1e-7), s, -length / 2, length / 2) > r
    assert risk.region_half_width(0.0, 0.3, 2.0) == 1.0
    assert risk.region_half_width(0.0, 1.0, 2.0) == 0.0


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
@pytest.mark.parametrize("noise", ["time", "distance"])
def test_log_curvature_bound_holds(noise: str) -> None:
    # (log P)'' along the trajectory never falls below the interval bound
    # (checked by central differences inside each interval),
    # on both noise clocks.
    rng = np.random.default_rng(15)
    model = RobotModel(noise, "absent", "leave")  # type: ignore[arg-type]
    checked = 0
    for _ in range(150):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.uniform(0.05, 0.9))
        term = Occupancy(tr, sigma, zone, model=model)
        seg = tr.segments[int(rng.integers(len(tr.segments)))]
        if seg.dt < 0.05 or seg.t_end <= term.t0 + 0.05:
            continue
        t_lo = max(seg.t, term.t0 + 0.02)
        t1 = float(rng.uniform(t_lo, seg.t_end - 0.01))
        t2 = float(min(seg.t_end, t1 + rng.uniform(1e-3, 1.0)))
        xl = np.array(term.kinematics(np.array([t1])))
        xh = np.array(term.kinematics(np.array([t2])))
        clock = term.clock_over(np.array([t1]), np.array([t2]), xl, xh)
        bound = float(_log_curvature_lower(np.array([zone[0]]), np.array([zone[1]]), xl, xh, clock)[0])
        if not math.isfinite(bound):
            continue
        h = 1e-4 * (t2 - t1)
        ts = np.linspace(t1 + h, t2 - h, 41)
        # risk's own P (tail-accurate, checked against the reference in test_occupancy)
        ts3 = np.concatenate((ts - h, ts, ts + h))
        lp = np.log(np.maximum(risk.zone_probability(tr, sigma, zone, ts3, model=model), 1e-300))
        lm, l0, lpl = lp[:41], lp[41:82], lp[82:]
        ok = (lm > -600.0) & (lpl > -600.0)
        second = (lpl - 2.0 * l0 + lm) / (h * h)
        scale = 1e-6 * (1.0 + np.abs(l0)) / (h * h)  # rounding of the differences
        assert np.all(second[ok] >= bound - scale[ok] - 1e-6 * abs(bound)), (bound, second.min())
        checked += int(ok.sum())
    assert checked > 2000


def test_s_range_holds_exactly_the_drifts_above_the_level() -> None:
    # against a dense scan of P(d, s) over s: outside (s_a, s_b) every P <= r,
    # and the ends are within a scan step of where P crosses r; None exactly
    # when no s gets above r
    rng = np.random.default_rng(33)
    seen = {"inside": 0, "outside": 0, "none": 0}
    ss = np.geomspace(1e-6, 1e4, 40001)
    for _ in range(300):
        half = float(rng.uniform(0.2, 3.0))
        d = float(rng.choice([rng.uniform(0.0, half), rng.uniform(half, 6.0 * half)]))
        r = float(10 ** rng.uniform(-5.0, -0.05))
        got = _s_range(d, half, r)
        ps = norm.cdf((half - d) / ss) - norm.cdf((-half - d) / ss)
        above = ss[ps > r * (1 + 1e-9)]
        if got is None:
            seen["none"] += 1
            assert above.size == 0
            continue
        seen["inside" if d < half else "outside"] += 1
        s_a, s_b = got
        assert s_a < s_b
        assert np.all(ps[(ss < s_a) | (ss > s_b)] <= r * (1 + 1e-9))
        if above.size:
            step = 1.0 + 1e-3  # the scan's ratio between neighbours, about
            assert s_a <= above[0] and s_b >= above[-1]
            assert above[0] <= max(s_a * step * 1.01, 2e-6)
            assert above[-1] >= s_b / (step * 1.01) or s_b > ss[-1]
    assert min(seen.values()) >= 20
