"""Plain data of pvtplan: limits, boxes, trajectories, robots, scenarios, plans.

Everything here is a frozen dataclass; nothing here plans, prints or reads files.
Units: metres, seconds, m/s, m/s^2; sigma in m/sqrt(s).
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidInput
from .motion import Motion

if TYPE_CHECKING:  # roadmap builds on this module
    from .roadmap import Roadmap

Interval = tuple[float, float]
Point = tuple[float, float]
Cover = Literal["paper", "safe", "tight"]
ZoneModel = Literal["geometric", "paper"]
Status = Literal["solved", "infeasible", "limit"]

COVERS: tuple[str, ...] = ("paper", "safe", "tight")
ZONE_MODELS: tuple[str, ...] = ("geometric", "paper")
SafetyMode = Literal["per-instant", "whole-run"]
BudgetSplit = Literal["even", "adaptive"]
SAFETY_MODES: tuple[str, ...] = ("per-instant", "whole-run")
BUDGET_SPLITS: tuple[str, ...] = ("even", "adaptive")
#: The fleet's whole-run budget when ``mode: whole-run`` leaves ``p_fleet`` out.
P_FLEET = 0.01

AtStart = Literal["present", "absent", "station"]
AtGoal = Literal["stay", "leave"]
NoiseClock = Literal["time", "distance"]
AT_START: tuple[str, ...] = ("present", "absent", "station")
AT_GOAL: tuple[str, ...] = ("stay", "leave")
NOISE_CLOCKS: tuple[str, ...] = ("time", "distance")

#: Defaults of the turn speed rule (docs/model.md, section 5).
TURN_SPEED = 1.0
TURN_ANGLE = 30.0


_SHOWN = reprlib.Repr()
_SHOWN.maxlevel, _SHOWN.maxstring, _SHOWN.maxother, _SHOWN.maxlong = 3, 60, 60, 40
_SHOWN.maxlist = _SHOWN.maxtuple = _SHOWN.maxdict = 6


def shown(value: object, limit: int = 80) -> str:
    """``repr(value)`` cut to about ``limit`` characters: a message quotes what
    an input says, never all of it (a 5 MB string, a 5,000-digit number, a
    list nested 1,000 deep)."""
    text = _SHOWN.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _finite(name: str, value: float) -> float:
    try:
        value = float(value)
    except OverflowError:  # an int beyond the float range
        raise InvalidInput(f"{name} is out of range (beyond +-1.8e308), got {shown(value)}") from None
    if not math.isfinite(value):
        raise InvalidInput(f"{name} must be finite, got {value}")
    return value


def interior_point(lo: float, hi: float) -> float:
    """A finite point of [lo, hi] whose ends may be infinite: the middle of a
    bounded interval, 1 inside a half-bounded one's finite end, 0 on the line."""
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    if math.isfinite(lo):
        return lo + 1.0
    if math.isfinite(hi):
        return hi - 1.0
    return 0.0


def _as_given(v: Interval) -> str:
    """An interval as a scenario gives it: one number for (x, x), else [lo, hi]."""
    return f"{v[0]:g}" if v[0] == v[1] else f"[{v[0]:g}, {v[1]:g}]"


def as_interval(name: str, value: float | Sequence[float]) -> Interval:
    """A number ``v`` becomes ``(v, v)``; a pair must satisfy lo <= hi.
    Anything else (not a number, not a pair of numbers) is InvalidInput."""
    if isinstance(value, (int, float)):
        v = _finite(name, value)
        return (v, v)
    items: list[float] | None = None
    if not isinstance(value, (str, bytes)):  # the string "12" would read as (1, 2)
        try:
            items = [float(x) for x in value]
        except (TypeError, ValueError):
            pass
        except OverflowError:
            raise InvalidInput(f"{name} is out of range (beyond +-1.8e308), got {shown(value)}") from None
    if items is None or len(items) != 2:
        raise InvalidInput(f"{name} must be a number or a [lo, hi] pair, got {shown(value)}")
    lo, hi = _finite(name, items[0]), _finite(name, items[1])
    if lo > hi:
        raise InvalidInput(f"{name} must have lo <= hi, got [{lo}, {hi}]")
    return (lo, hi)


@dataclass(frozen=True)
class Limits:
    """Velocity and acceleration bounds along the path.

    v_min: lowest speed, m/s, >= 0 (robots never reverse; 0 lets them wait).
    v_max: highest speed, m/s, > v_min.
    a_min: strongest braking, m/s^2, < 0.
    a_max: strongest acceleration, m/s^2, > 0.
    """

    v_min: float = 0.0
    v_max: float = 3.0
    a_min: float = -3.0
    a_max: float = 2.0

    def __post_init__(self) -> None:
        for name in ("v_min", "v_max", "a_min", "a_max"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.v_min < 0:
            raise InvalidInput(f"v_min must be >= 0, got {self.v_min}")
        if not self.v_max > self.v_min:
            raise InvalidInput(f"v_max must be > v_min ({self.v_min}), got {self.v_max}")
        if not self.a_min < 0:
            raise InvalidInput(f"a_min must be < 0, got {self.a_min}")
        if not self.a_max > 0:
            raise InvalidInput(f"a_max must be > 0, got {self.a_max}")


@dataclass(frozen=True)
class Box:
    """An open box (t_lo, t_hi) x (p_lo, p_hi) in one robot's path-time plane.

    A trajectory avoids it by passing before (p(t_lo) >= p_hi) or after
    (p(t_hi) <= p_lo); touching its boundary is allowed.
    ``kind`` and ``source`` say where it came from (for plots and reports).
    """

    t_lo: float
    t_hi: float
    p_lo: float
    p_hi: float
    kind: str = "obstacle"
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("t_lo", "t_hi", "p_lo", "p_hi"):
            value = float(getattr(self, name))
            if math.isnan(value):
                raise InvalidInput(f"box {name} must not be NaN")
            object.__setattr__(self, name, value)
        if self.t_lo > self.t_hi:
            raise InvalidInput(f"box t_lo must be <= t_hi, got ({self.t_lo}, {self.t_hi})")
        if self.p_lo > self.p_hi:
            raise InvalidInput(f"box p_lo must be <= p_hi, got ({self.p_lo}, {self.p_hi})")

    @property
    def empty(self) -> bool:
        return self.t_lo >= self.t_hi or self.p_lo >= self.p_hi


class Segment(NamedTuple):
    """A piece of constant acceleration: from time t at position p with speed v,
    accelerate at a for dt seconds. (A named tuple: planners make millions.)"""

    t: float
    p: float
    v: float
    a: float
    dt: float

    @property
    def t_end(self) -> float:
        return self.t + self.dt

    @property
    def p_end(self) -> float:
        return self.p + self.v * self.dt + 0.5 * self.a * self.dt * self.dt

    @property
    def v_end(self) -> float:
        return self.v + self.a * self.dt


@dataclass(frozen=True)
class Trajectory:
    """Position along the path over time, as contiguous constant-acceleration segments.

    Outside [t_start, arrival_time] the planned position is clamped: p = 0
    before the start and p = L after the arrival, at rest. Whether the robot
    is there at those times (``Robot.at_start``, ``Robot.at_goal``) is the
    robot's, not the trajectory's: see docs/model.md, section 2.
    """

    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        if not self.segments:
            raise InvalidInput("a trajectory needs at least one segment")
        if not isinstance(self.segments, tuple):
            object.__setattr__(self, "segments", tuple(self.segments))

    @property
    def motion(self) -> Motion:
        """The evaluator behind at(), shared with the risk model."""
        # built on first evaluation only: planners make many trajectories that
        # are never evaluated, and building arrays costs more than planning a
        # free motion
        cached: Motion | None = self.__dict__.get("_motion")
        if cached is None:
            cached = Motion(self.segments)
            object.__setattr__(self, "_motion", cached)
        return cached

    @property
    def t_start(self) -> float:
        return self.segments[0].t

    @property
    def arrival_time(self) -> float:
        return self.segments[-1].t_end

    @property
    def duration(self) -> float:
        return self.arrival_time - self.t_start

    @property
    def path_length(self) -> float:
        return self.segments[-1].p_end

    @property
    def v_start(self) -> float:
        return self.segments[0].v

    @property
    def v_arrival(self) -> float:
        return self.segments[-1].v_end

    def at(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Position, velocity and acceleration at time(s) t (vectorised).

        Before the start and after the arrival as the class says (also at
        t = +-inf: never NaN).
        """
        tt = np.asarray(t, dtype=float)
        return self.motion.kinematics(tt)

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        return self.at(t)[0]

    def to_dict(self) -> dict[str, Any]:
        return {
            "t_start": self.t_start,
            "arrival_time": self.arrival_time,
            "path_length": self.path_length,
            "segments": [
                {"t": s.t, "p": s.p, "v": s.v, "a": s.a, "dt": s.dt} for s in self.segments
            ],
        }

    def __repr__(self) -> str:
        # one line: the segments are in .segments, and a plan holds dozens of them
        return (
            f"Trajectory(t_start={self.t_start:.6g}, arrival_time={self.arrival_time:.6g}, "
            f"path_length={self.path_length:.6g}, segments={len(self.segments)})"
        )


@dataclass(frozen=True)
class SpeedLimit:
    """A speed limit on the path stretch [p_lo, p_hi] (arc length, m): v <= v_max there."""

    p_lo: float
    p_hi: float
    v_max: float

    def __post_init__(self) -> None:
        for name in ("p_lo", "p_hi", "v_max"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if not self.p_lo < self.p_hi:
            raise InvalidInput(f"speed limit p must have lo < hi, got [{self.p_lo}, {self.p_hi}]")
        if not self.v_max > 0:
            raise InvalidInput(f"speed limit v_max must be > 0, got {self.v_max}")


@dataclass(frozen=True)
class Robot:
    """One robot and its fixed path.

    id: unique name.
    path: polyline in metres, start to goal (at least 2 points, positive length).
    length: footprint along the path, m (default 2).
    width: footprint across the path, m (default 1).
    limits: speed and acceleration bounds.
    v_start: start speed, m/s, or an interval when the entry speed is free.
    v_goal: goal speed interval, or None for any speed in [v_min, v_max].
    sigma: motion noise: the tracking error is sigma W(tau), W a Brownian
        motion on the noise clock tau (m/sqrt(s) for ``time``, sqrt(m) for
        ``distance``).
    t_start: start time, s.
    at_start: ``present`` (default: it stands at p = 0 before t_start),
        ``absent`` (it does not exist before t_start) or ``station`` (it waits
        off its path, at a station beside p = 0, from t_start until it
        departs, at rest, at a time the planner chooses; it exists from its
        departure on; needs v_start 0).
    at_goal: ``stay`` (default: it brakes to rest at its goal and stands there
        forever; its goal speed is 0) or ``leave`` (it is gone after arriving).
    noise: the noise clock tau: ``distance`` (default: the distance travelled)
        or ``time`` (the elapsed time since t_start, frozen once parked).
    speed_limits: speed limits along the path, disjoint stretches.
    turn_speed: speed limit over one footprint length around every vertex
        that turns by more than ``turn_angle`` degrees, m/s; None for none.
    turn_angle: degrees (see turn_speed).

    See docs/model.md for what these mean for planning and checking.
    """

    id: str
    path: tuple[Point, ...]
    length: float = 2.0
    width: float = 1.0
    limits: Limits = field(default_factory=Limits)
    v_start: Interval = (0.0, 0.0)
    v_goal: Interval | None = None
    sigma: float = 0.0
    t_start: float = 0.0
    at_start: AtStart = "present"
    at_goal: AtGoal = "stay"
    noise: NoiseClock = "distance"
    speed_limits: tuple[SpeedLimit, ...] = ()
    turn_speed: float | None = TURN_SPEED
    turn_angle: float = TURN_ANGLE

    def __post_init__(self) -> None:
        who = f"robot {shown(self.id)}"
        try:
            pts = tuple((float(x), float(y)) for x, y in self.path)
        except (TypeError, ValueError, OverflowError):
            raise InvalidInput(f"{who}: path must be a sequence of finite (x, y) points, got {shown(self.path)}") from None
        object.__setattr__(self, "path", pts)
        if len(pts) < 2:
            raise InvalidInput(f"{who}: path needs at least 2 points, got {len(pts)}")
        if any(not (math.isfinite(x) and math.isfinite(y)) for x, y in pts):
            raise InvalidInput(f"{who}: path points must be finite")
        length = self.path_length
        if not math.isfinite(length):
            raise InvalidInput(f"{who}: path length overflows (points too far apart), got {length}")
        if length <= 0:
            raise InvalidInput(f"{who}: path must have positive length")
        object.__setattr__(self, "v_start", as_interval(f"{who}: v_start", self.v_start))
        if self.v_goal is not None:
            object.__setattr__(self, "v_goal", as_interval(f"{who}: v_goal", self.v_goal))
        for name in ("length", "width"):
            if not _finite(f"{who}: {name}", getattr(self, name)) > 0:
                raise InvalidInput(f"{who}: {name} must be > 0, got {getattr(self, name)}")
        if not _finite(f"{who}: sigma", self.sigma) >= 0:
            raise InvalidInput(f"{who}: sigma must be >= 0, got {self.sigma}")
        _finite(f"{who}: t_start", self.t_start)
        lim = self.limits
        lo, hi = self.v_start
        if lo < lim.v_min or hi > lim.v_max:
            raise InvalidInput(
                f"{who}: v_start must lie in [v_min, v_max] = [{lim.v_min}, {lim.v_max}], got {_as_given(self.v_start)}"
            )
        if self.v_goal is not None:
            glo, ghi = self.v_goal
            if ghi < lim.v_min or glo > lim.v_max:
                raise InvalidInput(
                    f"{who}: v_goal {_as_given(self.v_goal)} does not meet [v_min, v_max] = [{lim.v_min}, {lim.v_max}]"
                )
        self._check_presence(who)
        self._check_speed_limits(who)

    def _check_presence(self, who: str) -> None:
        for name, allowed in (("at_start", AT_START), ("at_goal", AT_GOAL), ("noise", NOISE_CLOCKS)):
            if getattr(self, name) not in allowed:
                raise InvalidInput(f"{who}: {name} must be one of {allowed}, got {shown(getattr(self, name))}")
        if self.at_start == "station" and self.v_start != (0.0, 0.0):
            raise InvalidInput(f"{who}: at_start 'station' needs v_start 0 (it departs from rest at its station), "
                               f"got {_as_given(self.v_start)}")
        if self.at_goal == "stay":
            if self.limits.v_min > 0:
                raise InvalidInput(
                    f"{who}: at_goal 'stay' needs v_min 0 (the robot brakes to rest at its goal), "
                    f"got v_min {self.limits.v_min}; use at_goal 'leave'"
                )
            if self.v_goal is not None and not (self.v_goal[0] <= 0.0 <= self.v_goal[1]):
                raise InvalidInput(
                    f"{who}: v_goal must be 0 with at_goal 'stay' (the robot parks at rest), got {list(self.v_goal)}; "
                    "use at_goal 'leave' for a robot that drives off"
                )

    def _check_speed_limits(self, who: str) -> None:
        limits = tuple(self.speed_limits)
        object.__setattr__(self, "speed_limits", limits)
        length = self.path_length
        for k, sl in enumerate(limits):
            if not isinstance(sl, SpeedLimit):
                raise InvalidInput(f"{who}: speed_limits[{k}] must be a SpeedLimit, got {type(sl).__name__}")
            if not (sl.p_hi > 0.0 and sl.p_lo < length):
                raise InvalidInput(
                    f"{who}: speed_limits[{k}].p [{sl.p_lo:g}, {sl.p_hi:g}] lies outside the path [0, {length:g}] m"
                )
            if not self.limits.v_min < sl.v_max <= self.limits.v_max:
                raise InvalidInput(
                    f"{who}: speed_limits[{k}].v_max must lie in (v_min, v_max] = "
                    f"({self.limits.v_min}, {self.limits.v_max}], got {sl.v_max}"
                )
        ordered = sorted(range(len(limits)), key=lambda k: limits[k].p_lo)
        for k0, k1 in zip(ordered, ordered[1:]):
            if limits[k1].p_lo < limits[k0].p_hi:
                raise InvalidInput(
                    f"{who}: speed_limits[{k0}] [{limits[k0].p_lo}, {limits[k0].p_hi}] and "
                    f"speed_limits[{k1}] [{limits[k1].p_lo}, {limits[k1].p_hi}] overlap"
                )
        if self.turn_speed is not None:
            ts = _finite(f"{who}: turn_speed", self.turn_speed)
            if not ts > self.limits.v_min:
                raise InvalidInput(f"{who}: turn_speed must be > v_min ({self.limits.v_min}), got {ts}")
        ang = _finite(f"{who}: turn_angle", self.turn_angle)
        if not 0.0 <= ang < 180.0:
            raise InvalidInput(f"{who}: turn_angle must be in [0, 180) degrees, got {ang}")

    @property
    def goal_speed(self) -> Interval | None:
        """The goal speed the planner must meet: 0 for a robot that stays, else v_goal."""
        return (0.0, 0.0) if self.at_goal == "stay" else self.v_goal

    @property
    def effective_speed_limits(self) -> tuple[SpeedLimit, ...]:
        """The speed limits the robot obeys: its own ``speed_limits`` and the turn
        speed over one footprint length centred on every vertex that turns by more
        than ``turn_angle``, cut to [0, L], the lowest where they overlap, as
        sorted disjoint stretches strictly below v_max (adjacent stretches with
        the same limit joined)."""
        cached: tuple[SpeedLimit, ...] | None = self.__dict__.get("_effective_limits")
        if cached is None:
            cached = _combine_limits(self._limit_pieces(), self.path_length, self.limits.v_max)
            object.__setattr__(self, "_effective_limits", cached)
        return cached

    def _limit_pieces(self) -> list[SpeedLimit]:
        pieces = list(self.speed_limits)
        if self.turn_speed is None or self.turn_speed >= self.limits.v_max:
            return pieces
        pts = np.asarray(self.path, dtype=float)
        steps = np.diff(pts, axis=0)
        lengths = np.hypot(steps[:, 0], steps[:, 1])
        keep = lengths > 0.0
        steps, lengths = steps[keep], lengths[keep]
        cum = np.concatenate(([0.0], np.cumsum(lengths)))
        half = 0.5 * self.length
        for k in range(1, len(steps)):
            d0, d1 = steps[k - 1] / lengths[k - 1], steps[k] / lengths[k]
            turn = math.degrees(math.atan2(abs(d0[0] * d1[1] - d0[1] * d1[0]), float(d0 @ d1)))
            if turn > self.turn_angle:
                s = float(cum[k])
                pieces.append(SpeedLimit(max(s - half, 0.0), min(s + half, float(cum[-1])), self.turn_speed))
        return pieces

    @property
    def path_length(self) -> float:
        pts = np.asarray(self.path)
        with np.errstate(over="ignore"):  # points 1e308 apart: inf, refused by __post_init__
            return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))

    @property
    def start(self) -> Point:
        return self.path[0]

    @property
    def goal(self) -> Point:
        return self.path[-1]

    @property
    def start_goal_distance(self) -> float:
        (x0, y0), (x1, y1) = self.start, self.goal
        return math.hypot(x1 - x0, y1 - y0)


def _combine_limits(pieces: Sequence[SpeedLimit], length: float, v_max: float) -> tuple[SpeedLimit, ...]:
    """Lowest limit over every stretch of [0, length] that some piece covers,
    as sorted disjoint stretches below v_max, equal neighbours joined."""
    cuts = sorted({0.0, length, *(min(max(x, 0.0), length) for sl in pieces for x in (sl.p_lo, sl.p_hi))})
    out: list[SpeedLimit] = []
    for lo, hi in zip(cuts, cuts[1:]):
        if not hi > lo:
            continue
        mid = 0.5 * (lo + hi)
        v = min((sl.v_max for sl in pieces if sl.p_lo <= mid <= sl.p_hi), default=v_max)
        if v >= v_max:
            continue
        if out and out[-1].p_hi == lo and out[-1].v_max == v:
            out[-1] = SpeedLimit(out[-1].p_lo, hi, v)
        else:
            out.append(SpeedLimit(lo, hi, v))
    return tuple(out)


def _window(name: str, value: Sequence[float]) -> Interval:
    """A time window [t0, t1], t0 finite, t1 finite or +inf ("until further notice")."""
    try:
        lo, hi = (float(x) for x in value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(f"{name} must be a [t0, t1] pair of numbers, got {shown(value)}") from None
    if not math.isfinite(lo):
        raise InvalidInput(f"{name} must start at a finite time, got {lo}")
    if math.isnan(hi) or hi == -math.inf:
        raise InvalidInput(f"{name} must end at a time or at .inf, got {hi}")
    if lo > hi:
        raise InvalidInput(f"{name} must have lo <= hi, got [{lo}, {hi}]")
    return (lo, hi)


@dataclass(frozen=True)
class KnownObstacle:
    """A known moving obstacle in one robot's path-time plane:
    it occupies path positions p = (lo, hi) during times t = (lo, hi).

    ``t[1]`` may be +inf: closed from ``t[0]`` until further notice.
    world: the index in ``Scenario.world_obstacles`` of the floor polygon
    this box stands for on the robot's path, or None for a box given on the
    path itself.
    """

    robot: str
    p: Interval
    t: Interval
    world: int | None = None

    def __post_init__(self) -> None:
        what = f"obstacle of robot {shown(self.robot)}"
        try:
            lo, hi = self.p
        except (TypeError, ValueError):
            raise InvalidInput(f"{what}: p must be a [lo, hi] pair of numbers, got {shown(self.p)}") from None
        lo, hi = _finite(f"{what}: p", lo), _finite(f"{what}: p", hi)
        if lo > hi:
            raise InvalidInput(f"{what}: p must have lo <= hi, got [{lo}, {hi}]")
        object.__setattr__(self, "p", (lo, hi))
        object.__setattr__(self, "t", _window(f"{what}: t", self.t))
        if self.world is not None and (isinstance(self.world, bool) or not isinstance(self.world, int)
                                       or self.world < 0):
            raise InvalidInput(f"{what}: world must be an index >= 0 or None, got {shown(self.world)}")

    def box(self) -> Box:
        return Box(self.t[0], self.t[1], self.p[0], self.p[1], kind="obstacle", source=self.robot)


@dataclass(frozen=True)
class WorldObstacle:
    """An area of the floor, closed during ``t`` (``t[1]`` may be +inf: until further notice).

    polygon: its outline in the floor's frame, m, at least 3 points (the last
    point need not repeat the first). A scenario turns it into one
    :class:`KnownObstacle` per robot whose footprint can touch it
    (``pvtplan.geometry.polygon_interval``); those carry ``world`` = this
    obstacle's index in ``Scenario.world_obstacles``.
    """

    polygon: tuple[Point, ...]
    t: Interval

    def __post_init__(self) -> None:
        try:
            pts = tuple((float(x), float(y)) for x, y in self.polygon)
        except (TypeError, ValueError, OverflowError):
            raise InvalidInput(f"polygon must be a sequence of (x, y) points, got {shown(self.polygon)}") from None
        if len(pts) > 1 and pts[0] == pts[-1]:
            pts = pts[:-1]  # a closed ring: the repeated point adds nothing
        if len(pts) < 3:
            raise InvalidInput(f"polygon needs at least 3 points, got {len(pts)}")
        if any(not (math.isfinite(x) and math.isfinite(y)) for x, y in pts):
            raise InvalidInput("polygon points must be finite")
        object.__setattr__(self, "polygon", pts)
        object.__setattr__(self, "t", _window("t", self.t))


@dataclass(frozen=True)
class Safety:
    """p_eps: bound on the per-instant conflict probability, in (0, 1).
    cover: how probabilistic regions become boxes (paper | safe | tight).
    zones: how conflict zones come from geometry (geometric | paper).
    mode: what the plan bounds (docs/model.md 7): ``per-instant`` (the
        paper's eq. 11, every pair at every instant below p_eps; default) or
        ``whole-run`` (the chance that some pair conflicts at some time
        during the run below p_fleet).
    p_fleet: the whole-run budget, in (0, 1); only with ``whole-run``
        (default there 0.01).
    split: how the budget is shared among the pairs that interact: ``even``
        shares, or ``adaptive`` (default: re-planned with slack moved to the
        pairs that need it; whole-run only).
    Known obstacles keep the per-instant bound p_eps in both modes."""

    p_eps: float = 0.01
    cover: Cover = "safe"
    zones: ZoneModel = "geometric"
    mode: SafetyMode = "per-instant"
    p_fleet: float | None = None
    split: BudgetSplit = "adaptive"

    def __post_init__(self) -> None:
        if not (0.0 < float(self.p_eps) < 1.0):
            raise InvalidInput(f"safety.p_eps must be in (0, 1), got {self.p_eps}")
        if self.cover not in COVERS:
            raise InvalidInput(f"safety.cover must be one of {COVERS}, got {self.cover!r}")
        if self.zones not in ZONE_MODELS:
            raise InvalidInput(f"safety.zones must be one of {ZONE_MODELS}, got {self.zones!r}")
        if self.mode not in SAFETY_MODES:
            raise InvalidInput(f"safety.mode must be one of {SAFETY_MODES}, got {shown(self.mode)}")
        if self.split not in BUDGET_SPLITS:
            raise InvalidInput(f"safety.split must be one of {BUDGET_SPLITS}, got {shown(self.split)}")
        if self.p_fleet is not None:
            if self.mode != "whole-run":
                raise InvalidInput("safety.p_fleet applies to mode whole-run only (mode is per-instant); "
                                   "set safety.mode: whole-run or drop p_fleet")
            if isinstance(self.p_fleet, bool) or not (0.0 < float(self.p_fleet) < 1.0):
                raise InvalidInput(f"safety.p_fleet must be in (0, 1), got {shown(self.p_fleet)}")
            object.__setattr__(self, "p_fleet", float(self.p_fleet))

    @property
    def whole_run(self) -> bool:
        return self.mode == "whole-run"

    @property
    def fleet_budget(self) -> float:
        """The whole-run budget: p_fleet, or its default P_FLEET."""
        return P_FLEET if self.p_fleet is None else self.p_fleet


@dataclass(frozen=True)
class Scenario:
    """A fleet, its known obstacles, its safety settings and an optional horizon (s).

    obstacles: boxes in the robots' path-time planes, those given on a path
    and, after them, those that stand for ``world_obstacles`` (their
    ``world`` says which).
    world_obstacles: areas of the floor closed for a time, as the file gives
    them (kept for figures, animations and for writing the scenario back).

    roadmap: the roadmap the robots' paths were routed on, when they were
    (kept for figures and for writing the scenario back), else None.
    """

    robots: tuple[Robot, ...]
    obstacles: tuple[KnownObstacle, ...] = ()
    safety: Safety = field(default_factory=Safety)
    horizon: float | None = None
    name: str = "scenario"
    roadmap: Roadmap | None = None
    world_obstacles: tuple[WorldObstacle, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "robots", tuple(self.robots))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "world_obstacles", tuple(self.world_obstacles))
        if not self.robots:
            raise InvalidInput("a scenario needs at least one robot")
        seen: set[str] = set()
        for r in self.robots:
            if r.id in seen:
                raise InvalidInput(f"duplicate robot id {r.id!r}")
            seen.add(r.id)
        for k, ob in enumerate(self.obstacles):
            if ob.robot not in seen:
                raise InvalidInput(f"obstacles[{k}]: names unknown robot {shown(ob.robot)}")
            if ob.world is not None and ob.world >= len(self.world_obstacles):
                raise InvalidInput(
                    f"obstacles[{k}]: world {ob.world} names no world obstacle "
                    f"(the scenario has {len(self.world_obstacles)})"
                )
        if self.horizon is not None and not (_finite("horizon", self.horizon) > 0):
            raise InvalidInput(f"horizon must be > 0, got {self.horizon}")

    def robot(self, rid: str) -> Robot:
        for r in self.robots:
            if r.id == rid:
                return r
        raise KeyError(rid)

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(r.id for r in self.robots)

    def obstacles_of(self, rid: str) -> tuple[KnownObstacle, ...]:
        return tuple(o for o in self.obstacles if o.robot == rid)

    def __repr__(self) -> str:
        sf = self.safety
        horizon = "None" if self.horizon is None else f"{self.horizon:.6g}"
        return (
            f"Scenario(name={self.name!r}, robots={len(self.robots)}, obstacles={len(self.obstacles)}, "
            f"p_eps={sf.p_eps:g}, cover={sf.cover!r}, zones={sf.zones!r}, horizon={horizon})"
        )


@dataclass(frozen=True)
class Plan:
    """The result of planning a scenario.

    status: solved | infeasible | limit; reason says why when not solved.
    trajectories: robot id -> Trajectory (empty unless solved).
    stats: search statistics (nodes expanded, low-level calls, conflicts, phase times).
    """

    scenario: str
    method: str
    status: Status
    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    reason: str = ""
    compute_time_s: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    @property
    def makespan(self) -> float | None:
        if not self.trajectories:
            return None
        return max(tr.arrival_time for tr in self.trajectories.values())

    @property
    def sum_of_arrival_times(self) -> float | None:
        if not self.trajectories:
            return None
        return float(sum(tr.arrival_time for tr in self.trajectories.values()))

    def __repr__(self) -> str:
        head = f"Plan(scenario={self.scenario!r}, method={self.method!r}, status={self.status!r}, "
        head += f"robots={len(self.trajectories)}"
        makespan = self.makespan
        if makespan is not None:
            head += f", makespan={makespan:.6g}"
        if self.reason:
            reason = self.reason if len(self.reason) <= 60 else self.reason[:57] + "..."
            head += f", reason={reason!r}"
        return head + ")"


@dataclass(frozen=True)
class Band:
    """A following zone's headway band (docs/model.md, section 4): in the zone's
    piece of overlap the footprints of robots a and b can touch only when
    |p_b - p_a - offset| < half.

    offset: m; on the shared stretch the two centre lines coincide at
        p_b = p_a + offset (the paths are driven in the same direction there).
    half: m, > 0; (length_a + length_b) / 2 on a straight shared stretch,
        wider near a merge or a diverge.
    """

    offset: float
    half: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _finite("band offset", self.offset))
        if not _finite("band half", self.half) > 0:
            raise InvalidInput(f"band half must be > 0, got {self.half}")


@dataclass(frozen=True)
class ConflictZone:
    """Where robots a and b can touch: a is in conflict with b only while a's
    position lies in zone_a and b's lies in zone_b (closed intervals of arc
    length on each path). ``where`` is a representative point (m), for plots.
    ``band``: for a following zone (a shared stretch driven in the same
    direction) the headway band, else None (crossings, head-on stretches)."""

    a: str
    b: str
    zone_a: Interval
    zone_b: Interval
    where: Point = (0.0, 0.0)
    band: Band | None = None

    def band_for(self, rid: str) -> Band | None:
        """The band seen from robot ``rid``: the footprints can touch only when
        |p_rid - p_other - offset| < half (the zone's band, its offset negated
        for robot a); None for a zone without one."""
        if rid not in (self.a, self.b):
            raise KeyError(rid)
        if self.band is None or rid == self.b:
            return self.band
        return Band(-self.band.offset, self.band.half)

    def zone_of(self, rid: str) -> Interval:
        if rid == self.a:
            return self.zone_a
        if rid == self.b:
            return self.zone_b
        raise KeyError(rid)

    def other(self, rid: str) -> str:
        if rid == self.a:
            return self.b
        if rid == self.b:
            return self.a
        raise KeyError(rid)
