"""What :func:`pvtplan.verify.verify_plan` reports, and how its messages write numbers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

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
    "speed",  # speed outside [v_min, v_max], or above a speed limit or turn speed on its stretch
    "accel",  # acceleration outside [a_min, a_max]
    "horizon",  # arrival after the scenario horizon
    "obstacle",  # the planned trajectory enters a known obstacle's raw box
    "obstacle_risk",  # per-instant probability of being inside a known obstacle > p_eps
    "pair_conflict",  # two noiseless robots are inside their zones at once
    "pair_risk",  # per-instant pair conflict probability > p_eps
    "whole_run_risk",  # whole-run mode: the fleet's whole-run bound > p_fleet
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
    tol: float = 0.0  # relative: the check passes at peak <= p_eps (1 + tol), as verify's does

    @property
    def ok(self) -> bool:
        return self.peak <= self.p_eps * (1.0 + self.tol)

    def to_dict(self) -> dict[str, Any]:
        return {
            "robots": list(self.robots),
            "index": self.index,
            "peak": self.peak,
            "t_peak": self.t_peak,
            "p_eps": self.p_eps,
        }


@dataclass(frozen=True)
class WholeRunCheck:
    """The whole-run bound of one pair (docs/model.md 7), as verify evaluates it.

    robots: the pair; bound: min(1, the sum over its zones); zones: each
    zone's bound, in the pair's list order; first: per zone, the robot the
    bound takes to pass first (None where neither order helps).
    """

    robots: tuple[str, str]
    bound: float
    zones: tuple[float, ...]
    first: tuple[str | None, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"robots": list(self.robots), "bound": self.bound, "zones": list(self.zones),
                "first": list(self.first)}


@dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify_plan` found.

    violations: every failed requirement (empty when the plan is sound).
    checked: how many robots, segments, obstacles, zones and time instants were examined.
    obstacles: per known obstacle, the largest probability of being inside it.
    pairs: per conflict zone, the largest per-instant conflict probability.
    whole_run: per pair, its whole-run bound (docs/model.md 7).
    fleet_whole_run: the fleet's whole-run bound, min(1, the pairs' sum)
        (None when the pairs were not checked).
    p_fleet: the scenario's whole-run budget in whole-run mode, else None.
    """

    violations: tuple[Violation, ...]
    checked: dict[str, int] = field(default_factory=dict)
    obstacles: tuple[PeakCheck, ...] = ()
    pairs: tuple[PeakCheck, ...] = ()
    whole_run: tuple[WholeRunCheck, ...] = ()
    fleet_whole_run: float | None = None
    p_fleet: float | None = None

    @property
    def worst_whole_run(self) -> WholeRunCheck | None:
        """The pair with the largest whole-run bound."""
        return max(self.whole_run, key=lambda w: w.bound) if self.whole_run else None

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
            "whole_run": [w.to_dict() for w in self.whole_run],
            "fleet_whole_run": self.fleet_whole_run,
            "p_fleet": self.p_fleet,
        }

    def __repr__(self) -> str:
        parts = [f"ok={self.ok}", f"violations={len(self.violations)}"]
        if self.violations:
            parts.append(f"kinds={sorted(self.kinds)}")
        parts += [f"{k}={v}" for k, v in self.checked.items() if k != "instants"]
        return f"VerifyReport({', '.join(parts)})"


# --------------------------------------------------------------------------- message helpers


def num(x: float, digits: int = 4) -> str:
    """Short decimal for messages: 3.0 -> '3.0', 3.40000001 -> '3.4'."""
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x != 0 and abs(x) < 1e-3:
        return f"{x:.{max(3, digits - 1)}g}"
    if abs(x) >= 1e15:
        return f"{x:.{digits + 1}g}"
    return str(round(x, digits))


def prob(x: float, digits: int = 4) -> str:
    """A probability for messages, 4 significant digits."""
    return f"{x:.{digits}g}"


def when(t: float, digits: int = 2) -> str:
    """A time for messages, s: two decimals (more when asked)."""
    t = float(t)
    if not math.isfinite(t) or abs(t) >= 1e15:
        return num(t, max(digits, 4))
    return f"{t:.{digits}f}"


def apart(fmt: Callable[[float, int], str], x: float, ref: float, digits: int) -> tuple[str, str]:
    """``x`` and ``ref`` written by ``fmt`` with as many more digits as it takes
    for them to read differently when they differ (so that "speed 3.0 m/s above
    v_max 3.0" cannot happen: it reads "3.0000012 ... 3.0")."""
    for d in range(digits, 18):
        sx, sr = fmt(x, d), fmt(ref, d)
        if sx != sr or x == ref:
            return sx, sr
    return repr(float(x)), repr(float(ref))


def nums(x: float, ref: float) -> tuple[str, str]:
    """:func:`num` of both, told apart (see :func:`apart`)."""
    return apart(num, x, ref, 4)


def probs(x: float, ref: float) -> tuple[str, str]:
    """:func:`prob` of both, told apart."""
    return apart(prob, x, ref, 4)


def whens(t: float, ref: float) -> tuple[str, str]:
    """:func:`when` of both, told apart."""
    return apart(when, t, ref, 2)


def interval_text(iv: Interval, x: float | None = None) -> str:
    """[lo, hi] with :func:`num`'s short decimals; with ``x``, the end nearer to
    it has the digits that tell it from x."""
    if x is None:
        return f"[{num(iv[0])}, {num(iv[1])}]"
    lo = nums(x, iv[0])[1]
    hi = nums(x, iv[1])[1]
    return f"[{lo}, {hi}]"
