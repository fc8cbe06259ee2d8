"""Self-checks of the MILP reference, independent of the planner under test.

The reference is only useful if it is right: its solutions must pass the
feasibility checker, it must never beat a known optimum (closed-form free
motion, hand-computed edge cases), and it must converge to it.
"""

from __future__ import annotations

from typing import Any

import pytest

from reference.cases import case_kwargs, load_edge_cases
from reference.feasibility import violations
from reference.instances import random_instance
from reference.milp import free_space_min_arrival, milp_min_arrival

CASES = load_edge_cases()
DT = 0.1


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_milp_agrees_with_hand_answer(case: dict[str, Any]) -> None:
    args = (case["length"], case["limits"], case["boxes"])
    ref = milp_min_arrival(*args, dt=DT, t_max=case["horizon"], refine=True, **case_kwargs(case))
    if case["expected"] == "infeasible":
        assert not ref.found, f"MILP finds a motion arriving at {ref.arrival_time}"
        return
    assert ref.found and ref.arrival_time is not None, ref.status
    bad = violations(ref.trajectory(), *args, tol=1e-5, **case_kwargs(case))
    assert not bad, "\n".join(bad)
    # An upper bound, within about a grid step per box plus one for the arrival.
    assert case["expected"] - 1e-6 <= ref.arrival_time <= case["expected"] + DT * (len(case["boxes"]) + 1)


@pytest.mark.parametrize("seed", range(15))
def test_milp_free_space_bounds_closed_form(seed: int) -> None:
    inst = random_instance(40_000 + seed, n_boxes=(0, 0))
    exact = free_space_min_arrival(inst.length, inst.limits, **inst.kwargs())
    coarse = milp_min_arrival(inst.length, inst.limits, dt=0.1, **inst.kwargs())
    if exact is None:
        assert not coarse.found
        return
    assert coarse.found and coarse.arrival_time is not None
    fine = milp_min_arrival(inst.length, inst.limits, dt=0.05, refine=True, **inst.kwargs())
    assert fine.arrival_time is not None
    assert exact - 1e-6 <= fine.arrival_time <= coarse.arrival_time + 1e-6
    assert coarse.arrival_time <= exact + 0.1 + 1e-6  # free motion: only the arrival is rounded
    assert fine.arrival_time <= exact + 0.01


@pytest.mark.parametrize("seed", range(15))
def test_milp_solutions_pass_the_checker(seed: int) -> None:
    inst = random_instance(50_000 + seed)
    ref = milp_min_arrival(inst.length, inst.limits, inst.boxes, dt=0.1, refine=True, **inst.kwargs())
    if ref.found:
        traj = ref.trajectory()
        bad = violations(traj, inst.length, inst.limits, inst.boxes, tol=1e-5, **inst.kwargs())
        assert not bad, f"{inst}:\n" + "\n".join(bad)
        assert traj.arrival_time == pytest.approx(ref.arrival_time)


def test_milp_respects_t_max() -> None:
    inst = random_instance(3)

    def solve(t_max: float | None) -> float | None:
        return milp_min_arrival(
            inst.length, inst.limits, inst.boxes, dt=0.1, t_max=t_max, **inst.kwargs()
        ).arrival_time

    best = solve(None)
    assert best is not None
    assert solve(best) == pytest.approx(best)
    assert solve(best - 0.1 - 1e-9) is None
