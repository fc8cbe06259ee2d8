"""Injected faults: what goes wrong on a real floor, beyond the noise model.

Three kinds, each written as one short spec (the CLI's ``--delay``):

``stop:ROBOT:AT:FOR``
    ROBOT stops dead at time AT (s) for FOR seconds: it brakes at its
    strongest (``a_min``) and stands until AT + FOR (a breakdown, a person in
    the way). ``*`` for ROBOT picks one robot per run at random; ``*`` for AT
    a time uniform over that robot's planned motion.
``slow:ROBOT:AT:FOR:FRACTION``
    From AT for FOR seconds ROBOT cannot exceed FRACTION (in (0, 1]) of its
    ``v_max`` (a degraded mode, a slippery patch). ``*`` as above.
``random:RATE:DURATION``
    Every robot, while it is on its way, stops at random instants (a Poisson
    process of RATE stops per second) for DURATION seconds each (a number,
    or ``LO-HI`` for a duration uniform in that range).

:func:`parse_fault` reads one spec; bad specs are InvalidInput naming the
part that is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InvalidInput

__all__ = ["Fault", "RandomStops", "Slowdown", "Stop", "parse_fault", "parse_faults"]

#: Any robot / any time, in a spec.
ANY = "*"


@dataclass(frozen=True)
class Stop:
    """``robot`` (None: one at random per run) stops dead at ``at`` (None: a time
    uniform over its planned motion) for ``duration`` s."""

    robot: str | None
    at: float | None
    duration: float

    @property
    def spec(self) -> str:
        return f"stop:{self.robot or ANY}:{ANY if self.at is None else f'{self.at:g}'}:{self.duration:g}"


@dataclass(frozen=True)
class Slowdown:
    """``robot`` cannot exceed ``fraction`` of its v_max from ``at`` for ``duration`` s
    (None: at random, as for :class:`Stop`)."""

    robot: str | None
    at: float | None
    duration: float
    fraction: float

    @property
    def spec(self) -> str:
        at = ANY if self.at is None else f"{self.at:g}"
        return f"slow:{self.robot or ANY}:{at}:{self.duration:g}:{self.fraction:g}"


@dataclass(frozen=True)
class RandomStops:
    """Every robot on its way stops ``rate`` times per second on average, each
    stop lasting a duration uniform in [``lo``, ``hi``] s."""

    rate: float
    lo: float
    hi: float

    @property
    def spec(self) -> str:
        dur = f"{self.lo:g}" if self.lo == self.hi else f"{self.lo:g}-{self.hi:g}"
        return f"random:{self.rate:g}:{dur}"


Fault = Stop | Slowdown | RandomStops


def _number(spec: str, name: str, text: str, *, low: float = 0.0, strict: bool = False,
            high: float = math.inf) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InvalidInput(f"delay {spec!r}: {name} must be a number, got {text!r}") from None
    ok = math.isfinite(x) and (x > low if strict else x >= low) and x <= high
    if not ok:
        rel = ">" if strict else ">="
        bound = f"{rel} {low:g}" + ("" if high == math.inf else f" and <= {high:g}")
        raise InvalidInput(f"delay {spec!r}: {name} must be {bound}, got {text}")
    return x


def _robot(spec: str, text: str, ids: tuple[str, ...] | None) -> str | None:
    if text == ANY:
        return None
    if not text:
        raise InvalidInput(f"delay {spec!r}: the robot is missing (an id, or * for one at random)")
    if ids is not None and text not in ids:
        raise InvalidInput(f"delay {spec!r}: unknown robot {text!r} (robots: {', '.join(ids)})")
    return text


def _at(spec: str, text: str) -> float | None:
    return None if text == ANY else _number(spec, "AT", text, low=-math.inf)


def parse_fault(spec: str, ids: tuple[str, ...] | None = None) -> Fault:
    """One fault from its spec (see the module docstring); ``ids``, when given,
    are the robots a spec may name."""
    parts = [p.strip() for p in spec.strip().split(":")]
    kind = parts[0].lower()
    if kind == "stop":
        if len(parts) != 4:
            raise InvalidInput(f"delay {spec!r}: expected stop:ROBOT:AT:FOR, e.g. stop:h1:5:10 or stop:*:*:10")
        return Stop(_robot(spec, parts[1], ids), _at(spec, parts[2]),
                    _number(spec, "FOR", parts[3], strict=True))
    if kind == "slow":
        if len(parts) != 5:
            raise InvalidInput(f"delay {spec!r}: expected slow:ROBOT:AT:FOR:FRACTION, e.g. slow:v2:3:8:0.5")
        return Slowdown(_robot(spec, parts[1], ids), _at(spec, parts[2]),
                        _number(spec, "FOR", parts[3], strict=True),
                        _number(spec, "FRACTION", parts[4], strict=True, high=1.0))
    if kind == "random":
        if len(parts) != 3:
            raise InvalidInput(f"delay {spec!r}: expected random:RATE:DURATION, e.g. random:0.02:3 or random:0.02:2-5")
        rate = _number(spec, "RATE", parts[1], strict=True)
        lo_s, sep, hi_s = parts[2].partition("-")
        lo = _number(spec, "DURATION", lo_s, strict=True)
        hi = _number(spec, "DURATION", hi_s, strict=True) if sep else lo
        if hi < lo:
            raise InvalidInput(f"delay {spec!r}: DURATION range must have LO <= HI, got {parts[2]}")
        return RandomStops(rate, lo, hi)
    raise InvalidInput(f"delay {spec!r}: unknown kind {parts[0]!r}; expected stop, slow or random")


def parse_faults(specs: list[str] | tuple[str, ...], ids: tuple[str, ...] | None = None) -> tuple[Fault, ...]:
    return tuple(parse_fault(s, ids) for s in specs)
