"""The single-robot planner can expand, at a corner, only the entries whose
speed interval no other entry there contains (pvtplan.single.planner.PRUNE_NESTED,
off by default until the speed-limited rebuild's rounding fault is fixed).
The earliest arrival must be the one of the planner without it, on random
boxes (staircases like a following zone's, crossings, presence, speed
limits) and on a warehouse fleet's real constraints; every motion must stay
clear of its boxes by the domain's own before/after rule."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pvtplan.single.planner as planner
from pvtplan import Box, Limits
from pvtplan.coordinate.domain import RiskDomain, enters
from pvtplan.coordinate.prioritized import prioritized
from pvtplan.coordinate.search import SearchOptions
from pvtplan.errors import Infeasible
from pvtplan.geometry import scenario_zones
from pvtplan.single import plan_motion

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)


def both(monkeypatch: pytest.MonkeyPatch, *args: Any, **kwargs: Any) -> tuple[Any, Any, int]:
    """(motion without pruning, motion with it, entries pruned); None for no motion."""
    dropped = [0]
    widest = planner.Planner._widest

    def counting(self: planner.Planner, items: list[planner.Entry]) -> list[planner.Entry]:
        kept = widest(self, items)
        dropped[0] += len(items) - len(kept)
        return kept

    out = []
    for prune in (False, True):
        with monkeypatch.context() as m:
            m.setattr(planner, "PRUNE_NESTED", prune)
            m.setattr(planner.Planner, "_widest", counting)
            try:
                out.append(plan_motion(*args, **kwargs))
            except Infeasible:
                out.append(None)
    return out[0], out[1], dropped[0]


def staircase(rng: np.random.Generator, t0: float, p0: float, speed: float, steps: int, half: float) -> list[Box]:
    """Overlapping steps along a leader's travel, as a following zone's cover is built."""
    out, dt = [], 0.5
    for k in range(steps):
        a, b = p0 + speed * k * dt, p0 + speed * (k + 1) * dt
        out.append(Box(t0 + k * dt, t0 + (k + 1) * dt, a - half, b + half))
    return out


def random_boxes(rng: np.random.Generator, length: float) -> list[Box]:
    boxes: list[Box] = []
    for _ in range(int(rng.integers(1, 4))):
        boxes += staircase(rng, float(rng.uniform(0.0, 20.0)), float(rng.uniform(-5.0, length)),
                           float(rng.uniform(1.0, 3.0)), int(rng.integers(3, 12)), float(rng.uniform(1.0, 3.0)))
    for _ in range(int(rng.integers(2, 12))):
        t_lo, p_lo = float(rng.uniform(0.0, 30.0)), float(rng.uniform(-1.0, length))
        boxes.append(Box(t_lo, t_lo + float(rng.uniform(0.3, 4.0)), p_lo, p_lo + float(rng.uniform(0.5, 5.0))))
    return boxes


@pytest.mark.parametrize("seed", range(60))
def test_the_same_earliest_arrival_as_without_pruning(monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    length = float(rng.uniform(15.0, 60.0))
    boxes = random_boxes(rng, length)
    kwargs: dict[str, Any] = {"at_start": ("absent", "station", "absent")[seed % 3],
                              "at_goal": "stay" if seed % 4 == 0 else "leave"}
    if seed % 2:
        lo = float(rng.uniform(0.0, length - 3.0))
        kwargs["speed_limits"] = [(lo, lo + 2.0, float(rng.uniform(0.5, 2.0)))]
    exact, pruned, _ = both(monkeypatch, length, LIM, boxes, **kwargs)
    assert (exact is None) == (pruned is None)
    if exact is None:
        return
    assert pruned.arrival_time == pytest.approx(exact.arrival_time, abs=1e-9)
    seen = boxes if kwargs["at_start"] != "station" else [
        Box(b.t_lo, b.t_hi, max(b.p_lo, 0.0), b.p_hi) for b in boxes if b.p_hi > 0.0]
    assert not enters(pruned, seen, at_start="absent", at_goal=kwargs["at_goal"])


def test_a_warehouse_fleets_constraints_same_arrivals_and_entries_pruned(monkeypatch: pytest.MonkeyPatch) -> None:
    from pvtplan.layouts import warehouse

    sc = warehouse(robots=30, seed=3)
    domain = RiskDomain(sc, scenario_zones(sc))
    got = prioritized(domain, SearchOptions())
    assert got.status == "solved"
    dropped = 0
    for rid in domain.ids:
        constraints = [b for o in domain.neighbours[rid] for b in domain.constraint(rid, o, got.trajectories[o])]
        robot = sc.robot(rid)
        from pvtplan.coordinate.domain import planner_kwargs

        exact, pruned, n = both(monkeypatch, robot.path_length, robot.limits, constraints, **planner_kwargs(robot))
        dropped += n
        assert (exact is None) == (pruned is None), rid
        if exact is not None:
            assert pruned.arrival_time == pytest.approx(exact.arrival_time, abs=1e-9), rid
            assert not domain.cuts(rid, constraints, pruned), rid
    assert dropped > 0  # the fleet's staircases do leave nested intervals to prune


def _stored_call() -> tuple[tuple[Any, ...], dict[str, Any]]:
    data = json.loads((Path(__file__).parent / "data" / "backward_wait.json").read_text())
    args = (data["length"], Limits(*data["limits"]), [Box(*b) for b in data["boxes"]])
    kwargs = {"v_start": tuple(data["v_start"]), "t_start": data["t_start"], "at_goal": data["at_goal"],
              "at_start": data["at_start"], "speed_limits": [tuple(x) for x in data["speed_limits"]]}
    return args, kwargs


def backwards(traj: Any) -> list[int]:
    return [k for k, g in enumerate(traj.segments) if min(g.v, g.v + g.a * g.dt) < -1e-12]


def test_the_stored_call_without_pruning_never_runs_backwards(monkeypatch: pytest.MonkeyPatch) -> None:
    args, kwargs = _stored_call()
    exact, pruned, dropped = both(monkeypatch, *args, **kwargs)
    assert exact is not None and pruned is not None and dropped > 0
    assert not backwards(exact)
    assert pruned.arrival_time == pytest.approx(exact.arrival_time, abs=1e-9)
    assert not backwards(plan_motion(*args, **kwargs))  # the default: pruning off


@pytest.mark.xfail(strict=True, reason="the speed-limited rebuild's rounding fault that keeps PRUNE_NESTED off: "
                   "passes once the rebuild clamps its phases (then turn the pruning on)")
def test_the_stored_call_with_pruning_never_runs_backwards(monkeypatch: pytest.MonkeyPatch) -> None:
    args, kwargs = _stored_call()
    _, pruned, _ = both(monkeypatch, *args, **kwargs)
    assert not backwards(pruned)
