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

- **both park, and neither can pass the other**: both ``stay``, on the
  ``distance`` clock (or without noise), so a robot's drift is a function
  of its planned position alone (``sigma sqrt(p)``). Take a point ``r_a``
  on a's path and ``r_b`` on b's. Whichever robot reaches its point second,
  say a at instant ``t``, finds b somewhere between ``r_b`` and its goal
  (it has passed its point; it never goes back, and parked it stays): the
  conflict probability at ``t`` is at least a's chance at ``r_a`` times the
  least chance of b anywhere in ``[r_b, L_b]`` (with a band: the smaller of
  that and the least gap probability). When that bound, and the one with
  the roles swapped, both exceed ``p_eps`` for some pair of points, every
  plan has a conflict. The least chances are bounded below piece by piece
  (interval bounds of ``Phi``), so the rule never refuses a servable pair;
  it may miss some (a grid of points).

Anything else may depend on the plan, and is the search's to find. The
layout generators' :mod:`pvtplan.layouts.blocking` applies stricter, not
certain rules (it assumes everyone starts at once) to draw robots again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.special import ndtr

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
                f"[{za[0]:.6g}, {za[1]:.6g}] m on the path of {self.a!r} and [{zb[0]:.6g}, {zb[1]:.6g}] m on "
                f"that of {self.b!r} (near ({z.where[0] + 0.0:.6g}, {z.where[1] + 0.0:.6g})), whatever the plan")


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
    """The times at which ``r`` surely stands at p = 0 (it cannot have moved);
    none for a robot at its station (it waits off its path)."""
    if r.at_start == "station":
        return (math.inf, -math.inf)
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


#: Pieces of a path over which :func:`_passing` bounds a robot's chances, and
#: every how many piece ends it takes a point ``r`` (the grid of the rule).
_PIECES, _EVERY = 256, 4


def _ratio(num: np.ndarray, s: np.ndarray, low: bool) -> np.ndarray:
    """num / s, with s = 0 read on the safe side as the noiseless rule reads
    it (inside only by more than DET_TOL): for a lower bound (``low``) +inf
    only when num > DET_TOL, for an upper one -inf only when num < -DET_TOL."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = num / s
    zero = s <= 0.0
    if low:
        return np.where(zero, np.where(num > DET_TOL, np.inf, -np.inf), out)
    return np.where(zero, np.where(num < -DET_TOL, -np.inf, np.inf), out)


def _interval_chance(lo: float, hi: float, mean_lo: np.ndarray, mean_hi: np.ndarray, s_lo: np.ndarray,
                     s_hi: np.ndarray) -> np.ndarray:
    """A lower bound of P(lo < N(m, s^2) < hi) over every m in [mean_lo,
    mean_hi] and s in [s_lo, s_hi] (arrays, one entry a piece; exact for a
    piece of one point)."""
    up = hi - mean_hi  # Phi((hi - m) / s) is least at the largest m, over s by the sign
    first = _ratio(up, np.where(up >= 0.0, s_hi, s_lo), low=True)
    down = lo - mean_lo  # Phi((lo - m) / s) is largest at the smallest m
    second = _ratio(down, np.where(down <= 0.0, s_hi, s_lo), low=False)
    chance: np.ndarray = np.maximum(ndtr(first) - ndtr(second), 0.0)
    return chance


def _pieces(r: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``r``'s path cut into :data:`_PIECES` pieces and its goal as a last
    piece of one point: the pieces' ends and the drifts there."""
    nodes = np.linspace(0.0, r.path_length, _PIECES + 1)
    lo = np.append(nodes[:-1], r.path_length)
    hi = np.append(nodes[1:], r.path_length)
    return lo, hi, r.sigma * np.sqrt(lo), r.sigma * np.sqrt(hi)


def _passing(a: Robot, b: Robot, z: ConflictZone, p_eps: float) -> tuple[float, float, float] | None:
    """(r_a, r_b, bound) for the rule "neither can pass the other" (see the
    module), or None. Both robots ``stay`` with a drift of ``sigma sqrt(p)``."""
    robots = (a, b)
    zones = (z.zone_of(a.id), z.zone_of(b.id))
    cut = [_pieces(r) for r in robots]
    # the points: every _EVERY-th piece's start (the last is the goal)
    points = [c[0][::_EVERY] for c in cut]
    s_points = [c[2][::_EVERY] for c in cut]
    at = [_interval_chance(zn[0], zn[1], pt, pt, sp, sp) for zn, pt, sp in zip(zones, points, s_points)]
    least = [_interval_chance(zn[0], zn[1], *c) for zn, c in zip(zones, cut)]
    bounds = []
    for x, y in ((0, 1), (1, 0)):
        # x second, at its point i; y on piece k: the product, or with a band the smaller of it and the gap's chance
        risk = at[x][:, None] * least[y][None, :]
        if z.band is not None:
            q_lo, q_hi, d_lo, d_hi = cut[y]
            r_x = points[x][:, None]
            if robots[y].id == z.b:  # gap = p_b - p_a - offset
                gap_lo, gap_hi = q_lo[None, :] - r_x, q_hi[None, :] - r_x
            else:
                gap_lo, gap_hi = r_x - q_hi[None, :], r_x - q_lo[None, :]
            gap = _interval_chance(-z.band.half, z.band.half, gap_lo - z.band.offset, gap_hi - z.band.offset,
                                   np.hypot(s_points[x][:, None], d_lo[None, :]),
                                   np.hypot(s_points[x][:, None], d_hi[None, :]))
            risk = np.minimum(risk, gap)
        # y anywhere from its point j to its goal: the least over the pieces from j's on
        tail = np.minimum.accumulate(risk[:, ::-1], axis=1)[:, ::-1]
        bounds.append(tail[:, ::_EVERY])  # [x's point, y's point]
    both = np.minimum(bounds[0], bounds[1].T)  # [a's point, b's point]
    i, j = np.unravel_index(int(np.argmax(both)), both.shape)
    if both[i, j] > p_eps * (1.0 + REL_TOL):
        return float(points[0][i]), float(points[1][j]), float(both[i, j])
    return None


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
            parked_a, parked_b = _parked_in(za, a, sa), _parked_in(zb, b, sb)
            p = min(parked_a * parked_b, _in_band(z, a, a.path_length, b.path_length, math.hypot(sa, sb)))
            if p > p_eps * (1.0 + REL_TOL):
                return (f"both park at their goals for ever with a conflict probability of {p:.6g} "
                        f"(p_eps = {p_eps:g}) in")
            # the next rule's bound is at most each one's chance parked; and it
            # needs drifts that the positions alone decide
            level = p_eps * (1.0 + REL_TOL)
            passing = (_passing(a, b, z, p_eps) if min(parked_a, parked_b) > level
                       and all(r.noise == "distance" or r.sigma == 0.0 for r in (a, b)) else None)
            if passing is not None:
                ra, rb, bound = passing
                return (f"both park at their goals for ever and neither can pass the other: whichever of them is "
                        f"second at its point ({a.id!r} at {ra:.6g} m, {b.id!r} at {rb:.6g} m) finds the other "
                        f"between its point and its goal, with a conflict probability of at least {bound:.6g} "
                        f"(p_eps = {p_eps:g}), in")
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
