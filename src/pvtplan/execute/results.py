"""What a closed-loop execution reports: per run and robot, and summarised."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["Collision", "ExecutionReport", "Trace"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Collision:
    """The first instant two robots' footprints overlapped in one run."""

    run: int
    t: float
    a: str
    b: str


@dataclass(frozen=True)
class Trace:
    """Executed motions of some runs, at the simulation's steps.

    times: (steps,) s. s, v: (steps, runs, robots) arc length (m) and speed
    (m/s); x, y, heading: world position (m) and heading (rad); exists:
    whether the robot is on the floor then (absent robots before their start
    and leaving robots after their goal are not).
    """

    ids: tuple[str, ...]
    times: FloatArray
    s: FloatArray
    v: FloatArray
    x: FloatArray
    y: FloatArray
    heading: FloatArray
    exists: NDArray[np.bool_]

    @property
    def runs(self) -> int:
        return int(self.s.shape[1])

    def rows(self) -> list[tuple[int, float, str, float, float, float, float, float]]:
        """(run, t, robot, s, x, y, heading, v) for every step at which the robot exists."""
        out: list[tuple[int, float, str, float, float, float, float, float]] = []
        steps, runs, robots = self.s.shape
        for r in range(runs):
            for k in range(steps):
                t = float(self.times[k])
                for j in range(robots):
                    if self.exists[k, r, j]:
                        out.append((r, t, self.ids[j], float(self.s[k, r, j]), float(self.x[k, r, j]),
                                    float(self.y[k, r, j]), float(self.heading[k, r, j]), float(self.v[k, r, j])))
        return out


def _quantile(x: FloatArray, q: float) -> float | None:
    finite = x[np.isfinite(x)]
    return float(np.quantile(finite, q)) if finite.size else None


@dataclass(frozen=True)
class ExecutionReport:
    """The outcome of ``runs`` closed-loop executions of one plan.

    ids: robots in scenario order (column j of every per-robot array).
    plan_makespan: s, the timetable's.
    supervisor: whether the order-preserving supervisor was on.
    faults: the specs of the injected faults.
    dt: s, the simulation step. margins: m, each robot's margin before a zone.
    makespan: (runs,) s; NaN for a run in which some robot never arrived.
    arrival: (runs, robots) s; NaN where the robot never arrived.
    waiting: (runs, robots) s the supervisor held the robot (its speed
        lowered below what the robot would have driven).
    stops: (runs, robots) times the robot came to rest before its goal.
    planned_stops: (robots,) times the plan itself comes to rest before the goal.
    collided: (runs,) whether two footprints overlapped in the run.
    collisions: the first overlap of each (run, pair).
    deadlocked: (runs,) whether the run froze: every robot on the floor and
        not at its goal at rest, held by the supervisor, with no fault to wait out.
    unfinished: (runs,) neither finished nor deadlocked at the horizon.
    wait_times: (bins,) s, and wait_profile: (bins, robots) the fraction of
        runs in which each robot was held, per time bin (for the figure).
    seconds: wall time of the simulation.
    replans: replans made (when replanning every few seconds).
    relaxations: times a cycle of held robots had its margins dropped
        (docs/model.md section 8).
    intruded: (runs,) whether a robot was inside a known obstacle (a closed
        stretch of its path) while it was closed.
    blocked: (runs,) whether the run froze behind a known obstacle that
        never opens (a robot too late to pass a closed area before it closed).
    """

    ids: tuple[str, ...]
    plan_makespan: float
    supervisor: bool
    faults: tuple[str, ...]
    dt: float
    margins: Mapping[str, float]
    makespan: FloatArray
    arrival: FloatArray
    waiting: FloatArray
    stops: NDArray[np.int64]
    planned_stops: NDArray[np.int64]
    collided: NDArray[np.bool_]
    collisions: tuple[Collision, ...]
    deadlocked: NDArray[np.bool_]
    unfinished: NDArray[np.bool_]
    wait_times: FloatArray
    wait_profile: FloatArray
    seconds: float = 0.0
    replans: int = 0
    relaxations: int = 0
    trace: Trace | None = field(default=None, repr=False)
    label: str = ""
    intruded: NDArray[np.bool_] | None = None
    blocked: NDArray[np.bool_] | None = None

    @property
    def runs(self) -> int:
        return int(self.makespan.size)

    @property
    def n_collisions(self) -> int:
        """Runs with at least one footprint overlap."""
        return int(self.collided.sum())

    @property
    def n_deadlocks(self) -> int:
        return int(self.deadlocked.sum())

    @property
    def n_unfinished(self) -> int:
        return int(self.unfinished.sum())

    @property
    def n_intrusions(self) -> int:
        """Runs in which a robot entered a closed stretch of its path."""
        return 0 if self.intruded is None else int(self.intruded.sum())

    @property
    def n_blocked(self) -> int:
        """Runs frozen behind a known obstacle that never opens."""
        return 0 if self.blocked is None else int(self.blocked.sum())

    @property
    def ok(self) -> bool:
        """No collision, no deadlock, and every run that is not blocked by a
        closed area finished."""
        return self.n_collisions == 0 and self.n_deadlocks == 0 and self.n_unfinished == 0

    def makespan_quantile(self, q: float) -> float | None:
        return _quantile(self.makespan, q)

    def summary(self) -> dict[str, Any]:
        """The headline numbers (plain floats, JSON-ready)."""
        med = self.makespan_quantile(0.5)
        p95 = self.makespan_quantile(0.95)
        return {
            "label": self.label,
            "runs": self.runs,
            "supervisor": self.supervisor,
            "faults": list(self.faults),
            "dt_s": self.dt,
            "margins_m": dict(self.margins),
            "plan_makespan_s": self.plan_makespan,
            "makespan_median_s": med,
            "makespan_p95_s": p95,
            "makespan_max_s": _quantile(self.makespan, 1.0),
            "delay_median_s": None if med is None else med - self.plan_makespan,
            "delay_p95_s": None if p95 is None else p95 - self.plan_makespan,
            "collision_runs": self.n_collisions,
            "collision_pairs": len(self.collisions),
            "deadlocks": self.n_deadlocks,
            "closed_area_runs": self.n_intrusions,
            "blocked_runs": self.n_blocked,
            "unfinished": self.n_unfinished,
            "waiting_total_mean_s": float(self.waiting.sum(axis=1).mean()) if self.runs else 0.0,
            "waiting_per_robot_mean_s": {rid: float(w) for rid, w in zip(self.ids, self.waiting.mean(axis=0))},
            "stops_mean": float(self.stops.sum(axis=1).mean()) if self.runs else 0.0,
            "stops_per_robot_mean": {rid: float(s) for rid, s in zip(self.ids, self.stops.mean(axis=0))},
            "planned_stops": int(self.planned_stops.sum()),
            "replans": self.replans,
            "relaxations": self.relaxations,
            "seconds": self.seconds,
        }

    def to_dict(self) -> dict[str, Any]:
        out = self.summary()
        out["collisions"] = [{"run": c.run, "t": c.t, "a": c.a, "b": c.b} for c in self.collisions[:200]]
        out["makespans_s"] = [None if not math.isfinite(m) else float(m) for m in self.makespan]
        return out

    def __repr__(self) -> str:
        med = self.makespan_quantile(0.5)
        return (f"ExecutionReport(runs={self.runs}, supervisor={self.supervisor}, "
                f"plan_makespan={self.plan_makespan:.6g}, median={'nan' if med is None else f'{med:.6g}'}, "
                f"collisions={self.n_collisions}, deadlocks={self.n_deadlocks})")


def combine_labels(reports: Sequence[ExecutionReport]) -> list[str]:
    """A label for each report: its own, else what distinguishes it."""
    return [r.label or ("supervisor" if r.supervisor else "timetable only") for r in reports]
