"""Pairs of robots on fixed paths that no plan can separate, found from their conflict zones.

Layout generators use this to draw a robot again (warehouse) or to skip an
agent (MovingAI). With every robot starting at t = 0 (docs/model.md,
sections 2-4), a pair (a, b) is hopeless when, in one conflict zone:

- **both start inside it**: both exist at t = 0 standing in it (for a
  following zone with a headway band: and their footprints touch there);
- **both park inside it**: both ``stay`` at goals inside it, for ever;
- **one never leaves it**: a robot ``present`` at its start and ``stay`` ing
  at its goal with both inside the zone is in it for ever (a zone is an
  interval of its path), while the other's path drives through it (with a
  band: the other passes that robot both where it starts and where it parks).

Positions count as inside by the model's rule for a noiseless robot,
``a + 1e-6 < p < b - 1e-6``: at t = 0 nobody has drifted yet.
"""

from __future__ import annotations

from typing import Iterable, NamedTuple, Sequence

import shapely

from ..model import ConflictZone, Interval, Robot, ZoneModel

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


def _band_meets(z: ConflictZone, stand: float, drive: Interval, sign: float) -> bool:
    """Whether one robot, driving ``drive``, comes within the band of the other
    standing at ``stand``: the driver's positions p with |p - stand - sign offset| < half
    (sign +1 when robot a stands, -1 when b does)."""
    if z.band is None:
        return True
    target = stand + sign * z.band.offset
    return drive[0] - z.band.half < target < drive[1] + z.band.half


def _verdict(a: Robot, b: Robot, z: ConflictZone) -> tuple[str, str] | None:
    """('a' | 'b', why) for the robot of a hopeless pair that should go, or None."""
    la, lb = a.path_length, b.path_length
    za, zb = z.zone_a, z.zone_b
    if _inside(za, 0.0) and _inside(zb, 0.0) and _band_touches(z, 0.0, 0.0):
        return "b", f"{a.id} and {b.id} both start inside one conflict zone"
    parks_a, parks_b = a.at_goal == "stay", b.at_goal == "stay"
    if parks_a and parks_b and _inside(za, la) and _inside(zb, lb) and _band_touches(z, la, lb):
        return "b", f"{a.id} and {b.id} both park inside one conflict zone"
    for who, r, other, mine, theirs, lo in (("a", a, b, za, zb, lb), ("b", b, a, zb, za, la)):
        stays = r.at_start == "present" and r.at_goal == "stay"
        if not (stays and _inside(mine, 0.0) and _inside(mine, r.path_length) and _passes(theirs, lo)):
            continue
        drive = (max(theirs[0], 0.0), min(theirs[1], lo))
        sign = 1.0 if who == "a" else -1.0
        if _band_meets(z, 0.0, drive, sign) and _band_meets(z, r.path_length, drive, sign):
            return who, f"{r.id} stands in {other.id}'s way from its start to its goal"
    return None


def blocked_pairs(robots: Sequence[Robot], check: Iterable[int], model: ZoneModel = "geometric") -> list[Blocked]:
    """The hopeless pairs (see the module) among ``robots`` that involve a robot
    of ``check``, as the index to drop and the reason; pairs of two checked
    robots are looked at once."""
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
            for z in conflict_zones(robots[lo], robots[hi], model):
                verdict = _verdict(robots[lo], robots[hi], z)
                if verdict is not None:
                    drop = hi if verdict[0] == "b" else lo
                    out.append(Blocked(drop, lo + hi - drop, verdict[1]))
                    break
    return out
