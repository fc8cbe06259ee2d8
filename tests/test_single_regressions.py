"""Regressions of plan_motion under speed limits, found on 100-robot warehouse fleets.

benchmarks/hunt_single.py plans ``pvtplan.layouts.warehouse`` fleets and keeps
every single-robot call that went wrong; the instances here are such calls,
shrunk (boxes dropped and rounded while the failure stayed) and written out.
Each had one root cause in :mod:`pvtplan.single.limited`:

- the lowest motion of a propagation (brake from the start speed to u, then
  accelerate along min(line, G)) took a line through a breakpoint of G that
  would need u^2 < 0 as a member of its family: clipped to u = 0, that
  candidate had a wrong time, the bracket for u was wrong, and the profile
  lasted longer than the time between its corners (the trajectory's
  segments did not join: t jumped back by up to 0.7 s);
- the kink of the lowest curve between two states (braking from v0 meets
  accelerating into w) had v0^2 and w^2 swapped, so the rebuild's T_max and
  its lowest curve were wrong whenever v0 != w, and a reachable speed found
  no piece ("please report this instance").

Every fleet instance is cross-checked against the independent MILP of
tests/reference/milp.py (its arrival is an upper bound on the optimum, within
about one grid step of it): the planner must arrive no later, and the MILP no
more than its step later; the trajectory must pass ``pvtplan.verify``'s
per-robot check and the independent checker (boxes included). The parts at
fault are also swept directly on random ceilings, against closed forms in
the time domain that share no code with the phase plane.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvtplan.model import Box, Limits, Robot, SpeedLimit, Trajectory
from pvtplan.single import plan_motion
from pvtplan.single.limited import Limited
from pvtplan.single.profiles import Dyn
from pvtplan.verify.kinematics import check_robot
from reference.feasibility import violations
from reference.milp import milp_min_arrival

#: the warehouse robots' limits (pvtplan.model.Limits())
LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)

Quad = tuple[float, float, float, float]


def _plan_and_cross_check(length: float, boxes: list[Quad], zones: tuple[tuple[float, float, float], ...],
                          t_max: float, dt: float = 0.1) -> Trajectory:
    """plan_motion from rest to any goal speed, checked as the module says."""
    obstacles = [Box(*b) for b in boxes]
    traj = plan_motion(length, LIM, obstacles, speed_limits=zones)
    robot = Robot("r", path=((0.0, 0.0), (length, 0.0)), limits=LIM,
                  speed_limits=tuple(SpeedLimit(*z) for z in zones), turn_speed=None, at_goal="leave", at_start="absent")
    assert not check_robot(robot, traj, None, 1e-6)
    assert not violations(traj, length, LIM, boxes, speed_limits=zones)
    ref = milp_min_arrival(length, LIM, boxes, dt=dt, t_max=t_max, refine=True, speed_limits=zones)
    assert ref.found and ref.arrival_time is not None
    assert traj.arrival_time <= ref.arrival_time + 1e-9
    assert ref.arrival_time - traj.arrival_time <= dt + 1e-9
    return traj


def test_lowest_motion_candidate_needing_negative_u_squared() -> None:
    # 2-lane warehouse, seed 1, PBS: a robot that waits for one neighbour at
    # p = 1.5 m, then passes behind two others; the lowest motion from
    # (9.4 s, 2.9 m) to (14.5 s, 11.8 m) lasted 0.36 s too long, and the
    # trajectory jumped back in time there, "arriving" at 16.57 s, before the
    # true optimum (16.87 s; the MILP: 16.9 s)
    _plan_and_cross_check(
        18.0,
        [(8.9, 9.4, 2.9, 12.0), (13.4, 14.3, 10.3, 17.3), (14.3, 14.5, 11.8, 17.3), (0.0, 7.7, 1.5, 5.3)],
        ((3.75, 5.75, 1.0),),
        t_max=18.0,
    )


def test_rebuild_kink_of_lowest_curve() -> None:
    # 2-lane warehouse, seed 0, PBS (a 64 m path, its far speed limit moved
    # in): the rebuild needed 2.37 m/s at (5.14 s, 6.73 m), inside the
    # interval reached from (4.5 s, 5.6 m), took a start speed of 1.93 m/s
    # there by the wrong T_max, and found no piece (RuntimeError)
    _plan_and_cross_check(
        25.0,
        [(4.7, 8.33, 16.2, 22.5), (4.5, 5.1, -2.0, 5.6), (5.14, 5.9, -2.0, 6.73)],
        ((23.0, 24.0, 1.0),),
        t_max=14.0,
    )


# --------------------------------------------------------------------------
# the parts at fault, on random ceilings


def _random_profiles(rng: np.random.Generator) -> tuple[Limits, Limited]:
    """Random limits and 2-5 random speed limits on a 30 m path."""
    v_max, a_max, b = (float(rng.choice(c)) for c in ([1.5, 2.0, 3.0], [0.7, 1.0, 2.0], [1.0, 2.5, 3.0]))
    lim = Limits(0.0, v_max, -b, a_max)
    pieces: list[tuple[float, float, float]] = []
    x = float(rng.uniform(1.0, 6.0))
    while x < 27.0 or len(pieces) < 2:
        w = float(rng.uniform(0.5, 4.0))
        pieces.append((x, min(x + w, 29.0), float(rng.uniform(0.3, v_max))))
        x += w + float(rng.uniform(0.5, 8.0))
        if x >= 28.0:
            break
    return lim, Limited(Dyn.of(lim), tuple(pieces), 30.0)


def _run(v0: float, accs: list[float], durs: list[float]) -> tuple[float, float, list[tuple[float, float, float, float]]]:
    """Distance and end speed of constant-acceleration phases, and the phases (p, v, a, d)."""
    p, v, phases = 0.0, v0, []
    for a, d in zip(accs, durs):
        phases.append((p, v, a, d))
        p += (v + 0.5 * a * d) * d
        v += a * d
    return p, v, phases


def _below_ceiling(prof: Limited, p0: float, phases: list[tuple[float, float, float, float]]) -> bool:
    ph = np.array(phases).reshape(-1, 4)
    s = np.linspace(0.0, 1.0, 9)[None, :] * np.maximum(ph[:, 3:4], 0.0)
    pp, vv = p0 + ph[:, 0:1] + (ph[:, 1:2] + 0.5 * ph[:, 2:3] * s) * s, ph[:, 1:2] + ph[:, 2:3] * s
    return bool((vv <= np.sqrt(prof.G.value(pp)) + 1e-6).all() and (vv >= -1e-6).all())


@pytest.mark.parametrize("seed", range(8))
def test_extreme_profiles_last_exactly_the_time_between_corners(seed: int) -> None:
    """Both extremes of every reachable propagation take exactly dT, cover dP,
    end at their stated speed and stay under the ceiling."""
    rng = np.random.default_rng(seed)
    for _ in range(4):
        lim, prof = _random_profiles(rng)
        n = 100
        p_c = float(rng.uniform(0.0, 28.0))
        dP = rng.uniform(0.0, min(30.0 - p_c, 12.0), n)
        dT = rng.uniform(0.05, 15.0, n)
        k = np.sort(rng.uniform(0.0, prof.v_cap(p_c), (n, 2)), axis=1)
        point = rng.random(n) < 0.3
        k[point, 1] = k[point, 0]
        ok, slowest, fastest = prof.extremes(k[:, 0], k[:, 1], p_c, dT, dP)
        assert ok.sum() > n // 10
        for e, accs in ((slowest, prof.acc_slowest), (fastest, prof.acc_fastest)):
            durs = e.durations[ok]
            assert np.isfinite(durs).all()
            # all phases of all rows at once: start of each phase, then the ends
            v = e.start[ok].copy()
            p = np.zeros_like(v)
            starts = []
            for j, a in enumerate(accs):
                starts.append((p.copy(), v.copy()))
                d = durs[:, j]
                p, v = p + (v + 0.5 * a * d) * d, v + a * d
            bad = ~np.isclose(durs.sum(axis=1), dT[ok], rtol=1e-9, atol=1e-9)
            bad |= ~np.isclose(p, dP[ok], rtol=0.0, atol=1e-6) | ~np.isclose(v, e.end[ok], rtol=0.0, atol=1e-6)
            bad |= (e.start[ok] < k[ok, 0] - 1e-9) | (e.start[ok] > k[ok, 1] + 1e-9)
            for r in range(durs.shape[0]):
                phases = [(float(starts[j][0][r]), float(starts[j][1][r]), float(a), float(durs[r, j]))
                          for j, a in enumerate(accs)]
                bad[r] |= not _below_ceiling(prof, p_c, phases)
            i = np.nonzero(ok)[0][bad]
            assert not i.size, (f"{lim}, {prof.G.lo}, p_c={p_c}: speeds {k[i[0]]}, dT={dT[i[0]]}, dP={dP[i[0]]}: "
                                f"{durs[bad][0].sum()} s, {p[bad][0]} m")


def _t_max_time_domain(v0: float, w: float, D: float, A: float, B: float) -> float:
    """The longest motion from v0 to w over D that never stops: brake to vm for
    (v0 - vm) / B, accelerate to w for (w - vm) / A; the distance falls as vm
    rises, so bisect on vm (inf when even vm = 0 fits, and the robot can wait)."""
    def dist(vm: float) -> float:
        return (v0 - vm) * (v0 + vm) / (2.0 * B) + (w - vm) * (w + vm) / (2.0 * A)

    if dist(0.0) <= D:
        return math.inf
    lo, hi = 0.0, min(v0, w)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dist(mid) > D else (lo, mid)
    vm = 0.5 * (lo + hi)
    return (v0 - vm) / B + (w - vm) / A


@pytest.mark.parametrize("seed", range(8))
def test_rebuild_pieces_cover_every_duration_between_the_extremes(seed: int) -> None:
    """curve_bounds' T_max is the time-domain one, and piece() joins (p0, v0) to
    (p1, w) in any T in [T_min, T_max] with phases that take T and end there."""
    rng = np.random.default_rng(100 + seed)
    checked = 0
    for _ in range(5):
        lim, prof = _random_profiles(rng)
        A, B = lim.a_max, -lim.a_min
        for _ in range(25):
            p0 = float(rng.uniform(0.0, 29.0))
            p1 = min(30.0, p0 + float(rng.exponential(2.0)))
            v0, w = float(rng.uniform(0.0, prof.v_cap(p0))), float(rng.uniform(0.0, prof.v_cap(p1)))
            t_min, t_max, joinable = prof.curve_bounds(p0, v0, p1, w)
            if not joinable:
                continue
            checked += 1
            where = f"{lim}, {prof.G.lo}, ({p0}, {v0}) -> ({p1}, {w})"
            expect = _t_max_time_domain(v0, w, p1 - p0, A, B)
            assert t_max == pytest.approx(expect, rel=1e-9) if math.isfinite(expect) else t_max == math.inf, where
            top = expect if math.isfinite(expect) else t_min + 5.0
            for T in (t_min, top, float(rng.uniform(t_min, top))):
                built = prof.piece(p0, v0, p1, w, T)
                assert built is not None, f"{where}, T={T} in [{t_min}, {expect}]"
                accs, durs = built
                assert all(math.isfinite(d) and d >= 0.0 for d in durs), where
                assert sum(durs) == pytest.approx(T, rel=1e-7, abs=1e-9), where
                dist, v_end, phases = _run(v0, accs, durs)
                assert dist == pytest.approx(p1 - p0, abs=1e-6), where
                assert v_end == pytest.approx(w, abs=1e-6), where
                assert _below_ceiling(prof, p0, phases), where
    assert checked > 30


@pytest.mark.parametrize("seed", range(6))
def test_propagations_from_rest_over_a_few_ulps_are_finite(seed: int) -> None:
    """From rest to a corner a few ulps further on (stacked boxes of a robot that
    stands still differ by rounding) both extremes are finite and take dT; a
    phase between two rests once took 2 dp / 0 = inf (dt = inf after a stop)."""
    rng = np.random.default_rng(200 + seed)
    for _ in range(6):
        _, prof = _random_profiles(rng)
        n = 120
        corners = np.concatenate([prof.G.gp[prof.G.gp < 29.0], rng.uniform(0.0, 29.0, 4)])
        p_c = float(rng.choice(corners))
        dP = rng.integers(0, 5, n) * math.ulp(p_c)
        dT = rng.uniform(0.01, 5.0, n)
        lo = np.where(rng.random(n) < 0.7, 0.0, rng.uniform(0.0, prof.v_cap(p_c), n))
        ok, slowest, fastest = prof.extremes(lo, lo.copy(), p_c, dT, dP)
        for e in (slowest, fastest):
            durs = e.durations[ok]
            assert np.isfinite(durs).all(), f"{prof.G.lo}, p_c={p_c}: {durs[~np.isfinite(durs).all(axis=1)][0]}"
            assert np.allclose(durs.sum(axis=1), dT[ok], rtol=1e-9, atol=1e-9)
        done, _, dur, _ = prof.goal(p_c, np.zeros(n), np.zeros(n), 0.0, 0.0, p_c + float(dP.max()))
        assert np.isfinite(dur[done]).all()
        for k in range(1, 5):
            built = prof.piece(p_c, 0.0, p_c + k * math.ulp(p_c), 0.0, 1.0)
            assert built is not None and all(math.isfinite(d) for d in built[1]) and sum(built[1]) == pytest.approx(1.0)
