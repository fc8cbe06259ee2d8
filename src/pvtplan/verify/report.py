"""What :func:`pvtplan.verify.verify_plan` reports, and how its messages write numbers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..model import Interval

#: Every ``Violation.kind`` that :func:`verify_plan` reports.
KINDS: tuple[str, ...] = (
    "status",  # the plan is not solved: nothing to execute
    "missing",  # a scenario robot has no trajectory
    "unknown_robot",  # a trajectory names no scenario robot
    "non_finite",  # a segment holds NaN or infinity
    "duration",  # a segment has negative duration
    "discontinuity",  # consecutive segments do not join in t, p or v
    "start",  # first segment not at (t_start, 0) or start speed outside v_start
    "goal",  # last segment not at path_length or arrival speed outside v_goal
    "speed",  # speed outside [v_min, v_max]
    "accel",  # acceleration outside [a_min, a_max]
    "horizon",  # arrival after the scenario horizon
    "obstacle",  # the planned trajectory enters a known obstacle's raw box
    "obstacle_risk",  # per-instant probability of being inside a known obstacle > p_eps
    "pair_conflict",  # two noiseless robots are inside their zones at once
    "pair_risk",  # per-instant pair conflict probability > p_eps
)

@dataclass(frozen=True)
class Violation:
    """One failed requirement.

    kind: one of :data:`KINDS`.
    robots: the robot(s) concerned (two for pair kinds, none for ``status``).
    message: a sentence naming the robot(s), the value, the bound and the time.
    value: the offending value (speed, probability, gap, ...), when there is one.
    t: the time at which it happens, s, when there is one.
    limit: the bound it breaks, when there is one.
    """

    kind: str
    robots: tuple[str, ...]
    message: str
    value: float | None = None
    t: float | None = None
    limit: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "robots": list(self.robots),
            "message": self.message,
            "value": self.value,
            "t": self.t,
            "limit": self.limit,
        }


@dataclass(frozen=True)
class PeakCheck:
    """The largest per-instant probability found for one obstacle or one zone.

    For an obstacle, ``robots`` is one id and ``index`` the obstacle's index in
    ``scenario.obstacles``; for a zone, two ids and the zone's index in its
    pair's list.
    """

    robots: tuple[str, ...]
    index: int
    peak: float
    t_peak: float
    p_eps: float

    @property
    def ok(self) -> bool:
        return self.peak <= self.p_eps

    def to_dict(self) -> dict[str, Any]:
        return {
            "robots": list(self.robots),
            "index": self.index,
            "peak": self.peak,
            "t_peak": self.t_peak,
            "p_eps": self.p_eps,
        }


@dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify_plan` found.

    violations: every failed requirement (empty when the plan is sound).
    checked: how many robots, segments, obstacles, zones and time instants were examined.
    obstacles: per known obstacle, the largest probability of being inside it.
    pairs: per conflict zone, the largest per-instant conflict probability.
    """

    violations: tuple[Violation, ...]
    checked: dict[str, int] = field(default_factory=dict)
    obstacles: tuple[PeakCheck, ...] = ()
    pairs: tuple[PeakCheck, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def kinds(self) -> set[str]:
        return {v.kind for v in self.violations}

    def of_kind(self, kind: str) -> list[Violation]:
        return [v for v in self.violations if v.kind == kind]

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "violations": [v.to_dict() for v in self.violations],
            "checked": dict(self.checked),
            "obstacles": [c.to_dict() for c in self.obstacles],
            "pairs": [c.to_dict() for c in self.pairs],
        }

    def __repr__(self) -> str:
        parts = [f"ok={self.ok}", f"violations={len(self.violations)}"]
        if self.violations:
            parts.append(f"kinds={sorted(self.kinds)}")
        parts += [f"{k}={v}" for k, v in self.checked.items() if k != "instants"]
        return f"VerifyReport({', '.join(parts)})"


# --------------------------------------------------------------------------- message helpers


def num(x: float) -> str:
    """Short decimal for messages: 3.0 -> '3.0', 3.40000001 -> '3.4'."""
    if x != 0 and abs(x) < 1e-3:
        return f"{x:.3g}"
    return str(round(float(x), 4))


def prob(x: float) -> str:
    """A probability for messages, 4 significant digits."""
    return f"{x:.4g}"


def interval_text(iv: Interval) -> str:
    """[lo, hi] with :func:`num`'s short decimals."""
    return f"[{num(iv[0])}, {num(iv[1])}]"
