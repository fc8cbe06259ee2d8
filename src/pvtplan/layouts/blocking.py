"""Pairs of robots on fixed paths that no plan can separate, found from their conflict zones.

Layout generators use this to draw a robot again (warehouse) or to skip an
agent (MovingAI). With every robot starting at t = 0 (docs/model.md,
sections 2-4), a pair (a, b) is hopeless when, in one conflict zone:

- **both start inside it**: both exist at t = 0 standing in it (neither waits
  at a station, `at_start: station`; for a
  following zone with a headway band: and their footprints touch there);
- **both park in it**: both ``stay`` at their goals, and the chance that both
  lie in it, with the drift they carry for ever, exceeds ``p_eps`` (with a
  band: the smaller of that and the chance that their gap lies in the band);
- **one never leaves it**: a robot ``present`` at its start inside the zone
  that ``stay`` s at a goal where it lies in the zone with a chance above
  ``p_eps`` is in the way for ever, while the other's path drives through
  the zone (with a band: the other passes that robot both where it starts
  and where it parks);
- **neither can pass the other**: both park, and whichever reaches its point
  of the zone second finds the other parked, or on its way to park, in it
  (the planner's own rule, :func:`pvtplan.coordinate.hopeless.unservable`:
  what ``plan`` would refuse at once is never handed to it).

At t = 0 nobody has drifted: a start is inside by the model's rule for a
noiseless robot, ``a + 1e-6 < p < b - 1e-6``. A parked robot's drift is
``sigma sqrt(L)`` on the ``distance`` clock; on the ``time`` clock it depends
on the plan, so its goal counts as inside by the noiseless rule.
"""

from __future__ import annotations

import math
from typing import Iterable, NamedTuple, Sequence

import shapely

from ..model import ConflictZone, Interval, Robot, Safety, Scenario, ZoneModel

__all__ = ["Blocked", "blocked_pairs"]

_IN = 1e-6


class Blocked(NamedTuple):
    """Robot index ``drop`` should go (be drawn again, or skipped) because of ``other``."""

    drop: int
    other: int
    why: str


def _inside(zone: Interval, p: float) -> bool:
    return zone[0] + _IN < p < zone[1] - _IN


def _passes(zone: Interval, length: float) -> bool:
    """Whether a robot driving [0, length] is inside ``zone`` at some point."""
    return zone[0] + _IN < length and zone[1] - _IN > 0.0


def _band_touches(z: ConflictZone, pa: float, pb: float) -> bool:
    return z.band is None or abs(pb - pa - z.band.offset) < z.band.half


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _parked_drift(r: Robot) -> float:
    return r.sigma * math.sqrt(r.path_length) if r.noise == "distance" else 0.0


def _parked_in(zone: Interval, r: Robot) -> float:
    """The chance that robot r, parked at its goal for ever, lies in ``zone``."""
    s, p = _parked_drift(r), r.path_length
    if s == 0.0:
        return 1.0 if _inside(zone, p) else 0.0
    return _phi((zone[1] - p) / s) - _phi((zone[0] - p) / s)


def _both_parked(a: Robot, b: Robot, z: ConflictZone) -> float:
    """The conflict probability of a and b both parked for ever (docs/model.md, section 4)."""
    product = _parked_in(z.zone_a, a) * _parked_in(z.zone_b, b)
    if z.band is None:
        return product
    gap = b.path_length - a.path_length - z.band.offset
    spread = math.hypot(_parked_drift(a), _parked_drift(b))
    if spread == 0.0:
        in_band = 1.0 if abs(gap) < z.band.half else 0.0
    else:
        in_band = _phi((z.band.half - gap) / spread) - _phi((-z.band.half - gap) / spread)
    return min(product, in_band)


def _band_meets(z: ConflictZone, stand: float, drive: Interval, sign: float) -> bool:
    """Whether one robot, driving ``drive``, comes within the band of the other
    standing at ``stand``: the driver's positions p with |p - stand - sign offset| < half
    (sign +1 when robot a stands, -1 when b does)."""
    if z.band is None:
        return True
    target = stand + sign * z.band.offset
    return drive[0] - z.band.half < target < drive[1] + z.band.half


def _verdict(a: Robot, b: Robot, z: ConflictZone, p_eps: float) -> tuple[str, str] | None:
    """('a' | 'b', why) for the robot of a hopeless pair that should go, or None."""
    la, lb = a.path_length, b.path_length
    za, zb = z.zone_a, z.zone_b
    if ("station" not in (a.at_start, b.at_start) and _inside(za, 0.0) and _inside(zb, 0.0)
            and _band_touches(z, 0.0, 0.0)):
        return "b", f"{a.id} and {b.id} both start inside one conflict zone"
    if a.at_goal == "stay" and b.at_goal == "stay" and _both_parked(a, b, z) > p_eps:
        return "b", f"{a.id} and {b.id} both park in one conflict zone"
    for who, r, other, mine, theirs, lo in (("a", a, b, za, zb, lb), ("b", b, a, zb, za, la)):
        stays = r.at_start == "present" and r.at_goal == "stay"
        if not (stays and _inside(mine, 0.0) and _parked_in(mine, r) > p_eps and _passes(theirs, lo)):
            continue
        drive = (max(theirs[0], 0.0), min(theirs[1], lo))
        sign = 1.0 if who == "a" else -1.0
        if _band_meets(z, 0.0, drive, sign) and _band_meets(z, r.path_length, drive, sign):
            return who, f"{r.id} stands in {other.id}'s way from its start to its goal"
    return None


def blocked_pairs(
    robots: Sequence[Robot], check: Iterable[int], model: ZoneModel = "geometric", p_eps: float = 0.01
) -> list[Blocked]:
    """The hopeless pairs (see the module) among ``robots`` that involve a robot
    of ``check``, as the index to drop and the reason; pairs of two checked
    robots are looked at once. ``p_eps``: the scenario's bound."""
    from ..coordinate.hopeless import unservable
    from ..geometry import conflict_zones, swept_area

    areas = [swept_area(r) for r in robots]
    tree = shapely.STRtree(areas)
    checked = sorted(set(check))
    seen = set(checked)
    out: list[Blocked] = []
    for i in checked:
        for j in sorted(int(x) for x in tree.query(areas[i], predicate="intersects")):
            if j == i or (j in seen and j < i):
                continue
            lo, hi = min(i, j), max(i, j)
            zones = conflict_zones(robots[lo], robots[hi], model)
            for z in zones:
                verdict = _verdict(robots[lo], robots[hi], z, p_eps)
                if verdict is not None:
                    drop = hi if verdict[0] == "b" else lo
                    out.append(Blocked(drop, lo + hi - drop, verdict[1]))
                    break
            else:
                if zones:
                    pair = Scenario((robots[lo], robots[hi]), safety=Safety(p_eps=p_eps, zones=model))
                    found = unservable(pair, {(robots[lo].id, robots[hi].id): zones})
                    if found:
                        out.append(Blocked(hi, lo, f"{robots[lo].id} and {robots[hi].id}: neither can pass the "
                                                   "other once parked"))
    return out
