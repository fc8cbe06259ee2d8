"""Argument checks of :func:`pvtplan.single.plan_motion`: types, domains, the
supported numeric range, presence and speed limits.

The planner compares positions, speeds and times with absolute tolerances
(:mod:`pvtplan.tolerances`: 1e-9 m and m/s, 1e-12 s), so it is exact only
where those are small against the problem's own scales and where float64
still resolves them at the problem's times. :data:`RANGE` is that domain
(docs/formats.md, "Numeric range"); inputs outside it are refused by name
rather than planned wrongly. (With an acceleration of 1e3 m/s^2 at t = 1e6 s,
one ulp of time, 1.2e-10 s, is already a speed error of 1.2e-7 m/s.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Literal, NamedTuple, Sequence

from ..errors import InvalidInput
from ..model import Box, Limits, SpeedLimit, as_interval
from ..tolerances import POS_TOL

AtGoal = Literal["stay", "leave"]
AtStart = Literal["present", "absent", "station"]


@dataclass(frozen=True)
class Range:
    """The supported numeric range (SI units); see docs/formats.md."""

    speed: tuple[float, float] = (1e-3, 1e2)  # v_max, every speed limit, v_max - v_min: m/s
    accel: tuple[float, float] = (1e-3, 1e2)  # a_max and -a_min: m/s^2
    length: tuple[float, float] = (1e-6, 1e5)  # path length: m
    time: float = 1e6  # |t_start|, |finite box times| (after clipping to t_start), length / v_max: s
    speed_zero: float = 1e-12  # m/s: a bound of v_start or v_goal below this is taken as 0


RANGE = Range()
_LEN_LO, _LEN_HI = RANGE.length
_S_LO, _S_HI = RANGE.speed
_A_LO, _A_HI = RANGE.accel
_T_MAX = RANGE.time


class Spec(NamedTuple):
    """plan_motion's arguments after checking: speed intervals clipped to the
    limits, the goal speed forced to 0 for a robot that stays. (A named tuple:
    a frozen dataclass costs a microsecond to build, a tenth of a free plan.)"""

    length: float
    vs: tuple[float, float]
    vg: tuple[float, float]
    t_start: float
    horizon: float | None
    at_goal: AtGoal
    at_start: AtStart
    speed_limits: tuple[tuple[float, float, float], ...]


def _in(name: str, value: float, lo: float, hi: float, unit: str) -> None:
    if not lo <= value <= hi:
        raise InvalidInput(
            f"{name} must lie in [{lo:g}, {hi:g}] {unit} (the planner's supported range, "
            f"docs/formats.md), got {value!r}"
        )


def check_limits(limits: Limits) -> None:
    """Limits inside the supported range (Limits itself checks signs and order)."""
    if not isinstance(limits, Limits):
        raise InvalidInput(f"limits must be a Limits, got {type(limits).__name__}")
    s_lo, s_hi = RANGE.speed
    a_lo, a_hi = RANGE.accel
    _in("v_max", limits.v_max, s_lo, s_hi, "m/s")
    _in("v_max - v_min", limits.v_max - limits.v_min, s_lo, s_hi, "m/s")
    _in("a_max", limits.a_max, a_lo, a_hi, "m/s^2")
    _in("-a_min", -limits.a_min, a_lo, a_hi, "m/s^2")


def check_speed_limits(
    speed_limits: Iterable[SpeedLimit | Sequence[float]], limits: Limits, length: float
) -> tuple[tuple[float, float, float], ...]:
    """Pieces (p_lo, p_hi, v_max), sorted and disjoint (touching allowed), cut to
    [0, length]; pieces at or above limits.v_max are dropped (they limit nothing)."""
    out: list[tuple[float, float, float]] = []
    for k, sl in enumerate(speed_limits):
        name = f"speed_limits[{k}]"
        if isinstance(sl, SpeedLimit):
            p_lo, p_hi, v = sl.p_lo, sl.p_hi, sl.v_max
        else:
            try:
                p_lo, p_hi, v = (float(x) for x in sl)
            except (TypeError, ValueError):
                raise InvalidInput(f"{name} must be a SpeedLimit or (p_lo, p_hi, v_max), got {sl!r}") from None
        if not all(math.isfinite(x) for x in (p_lo, p_hi, v)):
            raise InvalidInput(f"{name} must be finite, got ({p_lo}, {p_hi}, {v})")
        if not p_lo < p_hi:
            raise InvalidInput(f"{name} must have p_lo < p_hi, got [{p_lo}, {p_hi}]")
        if not limits.v_min < v <= limits.v_max:
            raise InvalidInput(
                f"{name}.v_max must lie in (v_min, v_max] = ({limits.v_min}, {limits.v_max}], got {v}"
            )
        _in(f"{name}.v_max", v, RANGE.speed[0], RANGE.speed[1], "m/s")
        if out and p_lo < out[-1][1]:
            raise InvalidInput(
                f"{name} [{p_lo}, {p_hi}] must start at or after the end of the piece before it "
                f"({out[-1][1]}): pieces must be sorted and disjoint"
            )
        out.append((p_lo, p_hi, v))
    cut = [(max(a, 0.0), min(b, length), v) for a, b, v in out]
    kept = tuple(c for c in cut if c[1] > c[0] and c[2] < limits.v_max)
    if kept and limits.v_min > 0.0:
        raise InvalidInput(
            f"speed_limits need v_min 0 (with speed limits the planner is exact only when the robot "
            f"may wait), got v_min {limits.v_min}"
        )
    return kept


def _snap(iv: tuple[float, float]) -> tuple[float, float]:
    """Speed bounds below RANGE.speed_zero as 0: no float64 sum of speeds near
    1 m/s lands inside (1e-308, 1e-173), and such a bound means "at rest"."""
    z = RANGE.speed_zero
    lo, hi = iv
    return (0.0 if abs(lo) < z else lo, 0.0 if abs(hi) < z else hi)


def check_args(
    length: float,
    limits: Limits,
    v_start: float | Sequence[float],
    v_goal: float | Sequence[float] | None,
    t_start: float,
    horizon: float | None,
    at_goal: str = "leave",
    at_start: str = "absent",
    speed_limits: Iterable[SpeedLimit | Sequence[float]] = (),
) -> Spec:
    if not (
        isinstance(limits, Limits)
        and _S_LO <= limits.v_max - limits.v_min
        and limits.v_max <= _S_HI
        and _A_LO <= limits.a_max <= _A_HI
        and _A_LO <= -limits.a_min <= _A_HI
    ):
        check_limits(limits)
    length = float(length)
    t_start = float(t_start)
    # one comparison chain on the common path: this runs on every plan, and a
    # free plan costs a few microseconds
    if not (
        _LEN_LO <= length <= _LEN_HI and length <= limits.v_max * _T_MAX and -_T_MAX <= t_start <= _T_MAX
    ):
        if not (length > 0 and length < math.inf):
            raise InvalidInput(f"length must be finite and > 0, got {length}")
        _in("length", length, _LEN_LO, _LEN_HI, "m")
        _in("length / v_max", length / limits.v_max, 0.0, _T_MAX, "s")
        if not math.isfinite(t_start):
            raise InvalidInput(f"t_start must be finite, got {t_start}")
        _in("t_start", t_start, -_T_MAX, _T_MAX, "s")
    if horizon is not None:
        horizon = float(horizon)
        if math.isnan(horizon):
            raise InvalidInput("horizon must not be NaN")
    if at_goal != "leave" and at_goal != "stay":
        raise InvalidInput(f"at_goal must be 'stay' or 'leave', got {at_goal!r}")
    if at_start not in ("absent", "present", "station"):
        raise InvalidInput(f"at_start must be 'present', 'absent' or 'station', got {at_start!r}")
    v_min, v_max = limits.v_min, limits.v_max
    tol = POS_TOL * max(1.0, v_max)
    lo, hi = _snap(as_interval("v_start", v_start))
    if lo < v_min - tol or hi > v_max + tol:
        raise InvalidInput(f"v_start must lie in [v_min, v_max] = [{v_min}, {v_max}], got {v_start!r}")
    vs = (max(lo, v_min), min(hi, v_max))
    if at_goal == "stay":
        if v_min > 0.0:
            raise InvalidInput(
                f"at_goal 'stay' needs v_min 0 (the robot brakes to rest at its goal), got v_min {v_min}"
            )
        if v_goal is not None:
            glo, ghi = as_interval("v_goal", v_goal)
            if not glo <= 0.0 <= ghi:
                raise InvalidInput(
                    f"at_goal 'stay' parks the robot at rest, so v_goal must contain 0, got {v_goal!r}"
                )
        vg = (0.0, 0.0)
    elif v_goal is None:
        vg = (v_min, v_max)
    else:
        glo, ghi = _snap(as_interval("v_goal", v_goal))
        if ghi < v_min - tol or glo > v_max + tol:
            raise InvalidInput(f"v_goal {v_goal!r} does not meet [v_min, v_max] = [{v_min}, {v_max}]")
        glo, ghi = max(glo, v_min), min(ghi, v_max)
        vg = (min(glo, ghi), max(glo, ghi))
    pieces = check_speed_limits(speed_limits, limits, length) if speed_limits else ()
    return Spec(length, vs, vg, t_start, horizon, at_goal, at_start, pieces)  # type: ignore[arg-type]


def check_box_times(k: int, b: Box, t_start: float) -> None:
    """Finite box times, once clipped to t_start, inside the supported range."""
    for name, t in (("t_lo", max(b.t_lo, t_start)), ("t_hi", b.t_hi)):
        if math.isfinite(t) and abs(t) > RANGE.time:
            raise InvalidInput(
                f"obstacles[{k}].{name} must lie in [-{RANGE.time:g}, {RANGE.time:g}] s (the planner's "
                f"supported range, docs/formats.md), got {t!r}"
            )
