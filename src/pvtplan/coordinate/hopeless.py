"""Pairs of robots that no plan can serve, found before any search.

Some pairs are in conflict whatever their motions (docs/model.md, sections
2-4); searching for them only burns the time limit and ends with a reason
that names neither the pair nor the place. In one conflict zone of a pair
``(a, b)``:

- **both stand in it at once before either can move**: a robot is surely at
  ``p = 0`` over ``(-inf, t_start]`` when ``present``, at the instant
  ``t_start`` when ``absent``; when those spans meet and both starts lie
  strictly inside their zone intervals (the noiseless rule: nobody has drifted
  yet), both are in the zone with probability 1 (for a following zone: and
  their gap ``0 - 0`` lies in the headway band). Two robots facing each other,
  each starting inside the other's head-on stretch, are the typical case;
- **both park in it for ever**: both ``stay``, and their chances of lying in
  the zone at their goals, with the drift they carry from then on, multiply
  to more than ``p_eps`` (with a band: the smaller of that and the gap's
  chance of lying in the band). Only when that drift does not depend on the
  plan: the ``distance`` clock (``sigma sqrt(L)``) or no noise.

Anything else may depend on the plan, and is the search's to find. The
layout generators' :mod:`pvtplan.layouts.blocking` applies stricter, not
certain rules (it assumes everyone starts at once) to draw robots again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from ..model import ConflictZone, Interval, Robot, Scenario
from ..tolerances import DET_TOL, REL_TOL

__all__ = ["Unservable", "unservable"]


@dataclass(frozen=True)
class Unservable:
    """Robots ``a`` and ``b`` conflict in ``zone`` whatever the plan; ``why`` says how."""

    a: str
    b: str
    zone: ConflictZone
    why: str

    def message(self) -> str:
        z = self.zone
        za, zb = z.zone_of(self.a), z.zone_of(self.b)
        kind = (f"the headway band (footprints touching closer than {z.band.half:.6g} m) of their shared stretch"
                if z.band is not None else "their conflict zone")
        return (f"robots {self.a!r} and {self.b!r} cannot be served: {self.why} {kind} "
                f"[{za[0]:.6g}, {za[1]:.6g}] m on {self.a!r}'s path and [{zb[0]:.6g}, {zb[1]:.6g}] m on "
                f"{self.b!r}'s (near ({z.where[0] + 0.0:.6g}, {z.where[1] + 0.0:.6g})), whatever the plan")


def _inside(zone: Interval, p: float) -> bool:
    return zone[0] + DET_TOL < p < zone[1] - DET_TOL


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _in_band(z: ConflictZone, a: Robot, pa: float, pb: float, spread: float) -> float:
    """The chance that b's gap to a lies in the zone's band (1 without a band)."""
    if z.band is None:
        return 1.0
    gap = pb - pa - z.band.offset if a.id == z.a else pa - pb - z.band.offset
    if spread == 0.0:
        return 1.0 if abs(gap) < z.band.half else 0.0
    return _phi((z.band.half - gap) / spread) - _phi((-z.band.half - gap) / spread)


def _sure_at_start(r: Robot) -> tuple[float, float]:
    """The times at which ``r`` surely stands at p = 0 (it cannot have moved)."""
    return (-math.inf if r.at_start == "present" else r.t_start, r.t_start)


def _parked_drift(r: Robot) -> float | None:
    """The drift a parked robot carries for ever, when the plan does not decide it."""
    if r.sigma == 0.0:
        return 0.0
    if r.noise == "distance":
        return r.sigma * math.sqrt(r.path_length)
    return None


def _parked_in(zone: Interval, r: Robot, s: float) -> float:
    p = r.path_length
    if s == 0.0:
        return 1.0 if _inside(zone, p) else 0.0
    return _phi((zone[1] - p) / s) - _phi((zone[0] - p) / s)


def _verdict(a: Robot, b: Robot, z: ConflictZone, p_eps: float) -> str | None:
    za, zb = z.zone_of(a.id), z.zone_of(b.id)
    (a_lo, a_hi), (b_lo, b_hi) = _sure_at_start(a), _sure_at_start(b)
    if (max(a_lo, b_lo) <= min(a_hi, b_hi) and _inside(za, 0.0) and _inside(zb, 0.0)
            and (z.band is None or abs(z.band.offset) < z.band.half - DET_TOL)):
        when = min(a_hi, b_hi)
        return f"both stand at their starts (p = 0) at t = {when:.6g} s, before either can move, inside"
    if a.at_goal == "stay" and b.at_goal == "stay":
        sa, sb = _parked_drift(a), _parked_drift(b)
        if sa is not None and sb is not None:
            product = _parked_in(za, a, sa) * _parked_in(zb, b, sb)
            p = min(product, _in_band(z, a, a.path_length, b.path_length, math.hypot(sa, sb)))
            if p > p_eps * (1.0 + REL_TOL):
                return (f"both park at their goals for ever with a conflict probability of {p:.6g} "
                        f"(p_eps = {p_eps:g}) in")
    return None


def unservable(scenario: Scenario, zones: Mapping[tuple[str, str], Sequence[ConflictZone]]) -> list[Unservable]:
    """Every pair of ``scenario`` (with its conflict ``zones``) that no plan can
    serve, with the first such zone of each pair, in the scenario's order."""
    robots = {r.id: r for r in scenario.robots}
    place = {rid: k for k, rid in enumerate(scenario.ids)}
    out: list[Unservable] = []
    for pair in sorted(zones, key=lambda ab: (place[ab[0]], place[ab[1]])):
        for z in zones[pair]:
            a, b = robots[z.a], robots[z.b]
            why = _verdict(a, b, z, scenario.safety.p_eps)
            if why is not None:
                out.append(Unservable(z.a, z.b, z, why))
                break
    return out
