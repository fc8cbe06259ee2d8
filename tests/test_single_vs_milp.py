"""Cross-check of the single-robot planner against an independent MILP reference.

The MILP (tests/reference/milp.py) is conservative: each of its solutions is a
truly feasible motion, so its arrival is an upper bound on the optimum that
tends to it as the grid step shrinks. Hence, for an exact planner:

- every returned trajectory passes our own feasibility checker;
- it arrives no later than the MILP;
- it never reports infeasible when the MILP found a motion (with or without a
  horizon);
- the MILP's excess over it is small and shrinks with the step.
"""

from __future__ import annotations

import pytest

from pvtplan.errors import Infeasible
from pvtplan.model import Box, Limits, Trajectory
from pvtplan.single import plan_motion
from reference.feasibility import violations
from reference.instances import Instance, random_instance
from reference.milp import MilpResult, free_space_min_arrival, milp_min_arrival

REL = 1e-6
FEAS_TOL = 1e-7
N_DEFAULT = 30
N_SLOW = 300


def plan(inst: Instance, horizon: float | None = None) -> Trajectory | None:
    """plan_motion's trajectory, or None when it raises Infeasible."""
    try:
        return plan_motion(inst.length, inst.limits, inst.boxes, horizon=horizon, **inst.kwargs())
    except Infeasible:
        return None


def milp(inst: Instance, dt: float, refine: bool = True, t_max: float | None = None) -> MilpResult:
    return milp_min_arrival(
        inst.length, inst.limits, inst.boxes, dt=dt, t_max=t_max, refine=refine, **inst.kwargs()
    )


def assert_feasible(inst: Instance, traj: Trajectory, tol: float = FEAS_TOL) -> None:
    bad = violations(traj, inst.length, inst.limits, inst.boxes, tol=tol, **inst.kwargs())
    assert not bad, f"infeasible trajectory for {inst}:\n  " + "\n  ".join(bad)


def no_later(t: float, bound: float) -> bool:
    return t <= bound + REL * max(1.0, abs(bound))


def cross_check(inst: Instance, dt: float) -> tuple[Trajectory | None, MilpResult]:
    traj = plan(inst)
    ref = milp(inst, dt)
    if ref.found:
        assert_feasible(inst, ref.trajectory(), tol=1e-5)  # the reference itself
        assert traj is not None, f"plan_motion says infeasible, MILP arrives at {ref.arrival_time}: {inst}"
    if traj is not None:
        assert_feasible(inst, traj)
        if ref.found:
            assert ref.arrival_time is not None
            assert no_later(traj.arrival_time, ref.arrival_time), (
                f"plan_motion arrives at {traj.arrival_time}, later than the MILP's "
                f"feasible {ref.arrival_time} (dt={ref.dt}): {inst}"
            )
    return traj, ref


@pytest.mark.parametrize("seed", range(N_DEFAULT))
def test_random_instance_feasible_and_no_worse_than_milp(seed: int) -> None:
    cross_check(random_instance(seed), dt=0.1)


@pytest.mark.parametrize("seed", range(200))
def test_free_space_matches_closed_form(seed: int) -> None:
    inst = random_instance(10_000 + seed, n_boxes=(0, 0))
    expected = free_space_min_arrival(inst.length, inst.limits, **inst.kwargs())
    traj = plan(inst)
    if expected is None:
        assert traj is None, f"no motion exists, plan_motion arrives at {traj.arrival_time}: {inst}"
        return
    assert traj is not None, f"plan_motion says infeasible, free motion arrives at {expected}: {inst}"
    assert_feasible(inst, traj)
    assert traj.arrival_time == pytest.approx(expected, rel=REL, abs=1e-9), str(inst)


@pytest.mark.parametrize("seed", range(12))
def test_horizon_is_respected_both_ways(seed: int) -> None:
    inst = random_instance(20_000 + seed, allow_t_start=False)
    traj = plan(inst)
    if traj is None:
        return
    t_opt = traj.arrival_time
    # A horizon just short of the optimum leaves nothing, for both methods.
    short = t_opt - max(0.05, 0.01 * t_opt)
    if short > 0:
        assert plan(inst, horizon=short) is None, f"arrival before {t_opt} after all? {inst}"
        ref_short = milp(inst, 0.1, refine=False, t_max=short)
        assert not ref_short.found, (
            f"MILP arrives at {ref_short.arrival_time} < horizon {short}, but plan_motion's "
            f"optimum is {t_opt}: {inst}"
        )
    ref = milp(inst, 0.1)
    if ref.found:
        assert ref.arrival_time is not None
        within = plan(inst, horizon=ref.arrival_time)
        assert within is not None, (
            f"plan_motion infeasible with horizon {ref.arrival_time}, which the MILP meets: {inst}"
        )
        assert_feasible(inst, within)
        assert no_later(within.arrival_time, ref.arrival_time)


def _corner_case() -> Instance:
    # After (2,8)x(1,10): the optimum 14 - sqrt(2) passes (8, 1) at sqrt(2) m/s.
    return Instance(10.0, Limits(0.0, 2.0, -1.0, 1.0), (Box(2.0, 8.0, 1.0, 10.0),), seed=-1)


def _two_box_case() -> Instance:
    lim = Limits(0.0, 2.3, -1.7, 1.1)
    return Instance(17.3, lim, (Box(3.1, 7.3, 4.9, 8.2), Box(6.1, 9.7, 10.3, 13.9)),
                    v_goal=(0.0, 0.6), seed=-2)


@pytest.mark.parametrize("make", [_corner_case, _two_box_case, lambda: random_instance(3)])
def test_milp_gap_shrinks_with_step(make: object) -> None:
    inst = make()  # type: ignore[operator]
    traj = plan(inst)
    assert traj is not None
    assert_feasible(inst, traj)
    t_opt = traj.arrival_time
    gaps = []
    for dt in (0.2, 0.1, 0.05, 0.025):
        ref = milp(inst, dt, refine=False)
        assert ref.found and ref.arrival_time is not None
        gaps.append(ref.arrival_time - t_opt)
        # O(dt): each grid rounding (box times, switches, arrival) costs < dt.
        assert -REL * t_opt <= gaps[-1] <= (len(inst.boxes) + 2) * dt, (dt, gaps, str(inst))
    # Halving the step nests the grids, so the MILP never gets worse. (It need
    # not get better: an optimum just below a common grid time, like the
    # corner case's 12.5858 < 12.6, stays rounded up to it.)
    assert all(b <= a + 1e-6 for a, b in zip(gaps, gaps[1:])), gaps


def _gap_limit(inst: Instance, t_opt: float, dt: float) -> float:
    return max(0.03 * t_opt, 2.0 * dt * (len(inst.boxes) + 1))


@pytest.mark.parametrize("seed", range(10))
def test_fine_milp_is_close_to_planner(seed: int) -> None:
    """The lower side: plan_motion is not much better than the fine MILP.

    A planner that beats a fine grid by a lot is suspicious (it may exploit a
    rule the checker reads differently). A near-critical instance may need a
    finer grid, so a large gap is re-checked at half the step before failing.
    """
    inst = random_instance(30_000 + seed)
    traj = plan(inst)
    if traj is None:
        return
    t_opt = traj.arrival_time
    dt = 0.05
    ref = milp(inst, dt)
    if not ref.found or ref.arrival_time is None:
        ref = milp(inst, dt / 2)
        dt /= 2
    assert ref.found and ref.arrival_time is not None, f"MILP finds nothing at dt={dt}, plan_motion {t_opt}: {inst}"
    gap = ref.arrival_time - t_opt
    if gap > _gap_limit(inst, t_opt, dt):
        finer = milp(inst, dt / 2)
        assert finer.arrival_time is not None
        gap2 = finer.arrival_time - t_opt
        assert gap2 <= _gap_limit(inst, t_opt, dt / 2) or gap2 <= 0.6 * gap, (
            f"MILP stays {gap2:.4f} s above plan_motion ({t_opt}) at dt={dt / 2}: {inst}"
        )


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(N_SLOW))
def test_random_sweep_slow(seed: int) -> None:
    cross_check(random_instance(100_000 + seed, n_boxes=(1, 6)), dt=0.05)
