"""Independent re-check of a plan from its data alone.

:func:`verify_plan` reads nothing but the scenario, the plan's segments and the
conflict zones, and recomputes every requirement the planners are meant to
meet, as docs/model.md defines them:

- kinematics (contiguity, start and goal, the goal speed 0 of a robot that
  stays, speed and acceleration bounds, speed limits and turn speeds along
  the path, the horizon);
- known obstacles: the raw box (the robot, while it exists, passes before or
  after it) and the per-instant probability of being inside it;
- every pair at every zone (sections 2-4): for all t,

      P_ab(t) <= p_eps,   P_ab = P_a P_b   (min(P_a P_b, P(|X_b - X_a - d| < c))
                                            for a zone with a headway band),

  with P_i(t) = P(lo_i < p_i(t) + sigma_i W_i(tau_i(t)) < hi_i) while robot i
  exists (0 when it does not): before its start only if it is ``present``
  (at rest at p = 0, no drift), after its arrival only if it ``stay``s (at
  rest at p = L, its drift frozen), and tau_i its noise clock (``time``:
  clamp(t, t_start, arrival) - t_start; ``distance``: p_i(t));
- every pair's whole-run bound (docs/model.md 7: the chance that it
  conflicts at some time during the run) and the fleet's, their sum; in
  ``safety.mode: whole-run`` the fleet's must be <= p_fleet. Evaluated by
  :mod:`.wholerun`, a brute-force second implementation of the bound that
  shares no code with :mod:`pvtplan.risk`.

It deliberately shares no code with the planner, the covers or ``risk``: the
Gaussian, the existence masks and the clocks are written out again in
:mod:`.analytic`. Positions come from :meth:`pvtplan.model.Trajectory.at`,
the data definition of a plan. Maxima over time are found from events
(segment breakpoints, boundary crossings, starts, arrivals, window ends) by a
bounded search per elementary interval (:func:`.analytic.bounded_peak`), so
the cost depends on the number of segments and events, not on the length of
time: late starts, far-future windows and obstacles closed until further
notice (``t: [t0, .inf]``) cost what prompt ones do.

Tolerances: ``tol`` is absolute for positions (m), speeds (m/s),
accelerations (m/s^2) and times (s), and relative for probabilities
(a probability passes when it is <= p_eps * (1 + tol)). A robot without noise
(no sigma, or before its noise clock has run) counts as inside an interval
(lo, hi) only when lo + tol < q < hi - tol, so trajectories that touch a zone
or an obstacle within round-off pass, and round-off in the data (an arrival
speed of -4e-16 m/s) is read as what it stands for.

Layout: :mod:`.kinematics` (per-robot checks of the segments),
:mod:`.analytic` (the model: tracks, Gaussian inside-probabilities, events
and bounded maxima; :mod:`pvtplan.simulate` uses it for its analytic column
and its grid), :mod:`.report` (the result types); this module runs the checks.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInput
from ..model import ConflictZone, Interval, KnownObstacle, Plan, Scenario
from .analytic import (
    BandLike,
    FloatArray,
    Peak,
    Track,
    Zones,
    analytic_pair_peak,
    bounded_peak,
    crossing_times,
    gaussian_inside,
    pair_curve,
    pair_events,
    robot_events,
    tracks,
    zone_band,
    zones_list,
)
from .kinematics import check_robot
from .report import KINDS, PeakCheck, VerifyReport, Violation, WholeRunCheck, num, nums, probs, when
from .wholerun import ZoneRun, zone_run

__all__ = [
    "KINDS",
    "BandLike",
    "Peak",
    "PeakCheck",
    "Track",
    "VerifyReport",
    "Violation",
    "WholeRunCheck",
    "ZoneRun",
    "Zones",
    "analytic_pair_peak",
    "bounded_peak",
    "crossing_times",
    "gaussian_inside",
    "pair_curve",
    "pair_events",
    "robot_events",
    "tracks",
    "verify_plan",
    "zone_band",
    "zone_run",
    "zones_list",
]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------- entry point


def verify_plan(scenario: Scenario, plan: Plan, zones: Zones | None = None, tol: float = 1e-6) -> VerifyReport:
    """Re-check ``plan`` against ``scenario`` from the plan's data alone.

    scenario: the fleet, its obstacles, safety (p_eps) and horizon.
    plan: the plan to check; an unsolved plan yields one ``status`` violation.
    zones: conflict zones per pair; None asks ``pvtplan.geometry.scenario_zones``.
    tol: absolute tolerance on p, v, a, t; relative on probabilities (default 1e-6).

    Pairs are checked only when the plan is solved and has every robot.
    Returns a :class:`VerifyReport`; it never raises on a bad plan, only on
    bad arguments (``InvalidInput``).
    """
    if not (tol >= 0 and math.isfinite(tol)):
        raise InvalidInput(f"tol must be finite and >= 0, got {tol}")
    found = _Findings()
    missing = _check_membership(scenario, plan, found)
    broken = _check_robots(scenario, plan, tol, found)
    fleet = {rid: tr for rid, tr in tracks(scenario, plan.trajectories).items() if rid not in broken}
    _check_obstacles(scenario, fleet, tol, found)
    fleet_bound: float | None = None
    if plan.solved and not missing and not broken and plan.trajectories:
        _check_zones(scenario, fleet, zones, tol, found)
        fleet_bound = _check_whole_run(scenario, fleet, zones, tol, found)
    log.debug("verify_plan %s: %d violations, checked %s", plan.scenario, len(found.violations), found.checked)
    safety = scenario.safety
    return VerifyReport(tuple(found.violations), found.checked, tuple(found.obstacles), tuple(found.pairs),
                        tuple(found.whole_run), fleet_bound, safety.fleet_budget if safety.whole_run else None)


@dataclass
class _Findings:
    """What the checks have found so far (the report's fields, growing)."""

    violations: list[Violation] = field(default_factory=list)
    checked: dict[str, int] = field(
        default_factory=lambda: {"robots": 0, "segments": 0, "obstacles": 0, "zones": 0, "instants": 0}
    )
    obstacles: list[PeakCheck] = field(default_factory=list)
    pairs: list[PeakCheck] = field(default_factory=list)
    whole_run: list[WholeRunCheck] = field(default_factory=list)


def _check_membership(scenario: Scenario, plan: Plan, found: _Findings) -> list[str]:
    """Status, robots the scenario lacks, robots the plan lacks; returns the
    scenario robots without a trajectory."""
    if not plan.solved:
        reason = f" ({plan.reason})" if plan.reason else ""
        found.violations.append(Violation("status", (), f"plan status is {plan.status!r}{reason}: nothing to execute"))
    ids = set(scenario.ids)
    for rid in plan.trajectories:
        if rid not in ids:
            found.violations.append(
                Violation("unknown_robot", (rid,), f"plan has a trajectory for robot {rid!r}, which is not in the scenario")
            )
    missing = [r.id for r in scenario.robots if r.id not in plan.trajectories]
    if plan.solved:
        for rid in missing:
            found.violations.append(Violation("missing", (rid,), f"robot {rid!r}: the plan has no trajectory for it"))
    return missing


def _check_robots(scenario: Scenario, plan: Plan, tol: float, found: _Findings) -> set[str]:
    """Kinematics of every trajectory; returns the robots whose data cannot be
    evaluated (non-finite), which the probability checks then skip."""
    broken: set[str] = set()
    for robot in scenario.robots:
        traj = plan.trajectories.get(robot.id)
        if traj is None:
            continue
        found.checked["robots"] += 1
        found.checked["segments"] += len(traj.segments)
        robot_found = check_robot(robot, traj, scenario.horizon, tol)
        if any(v.kind == "non_finite" for v in robot_found):
            broken.add(robot.id)
        found.violations.extend(robot_found)
    return broken


# --------------------------------------------------------------------------- known obstacles


def _check_obstacles(scenario: Scenario, fleet: dict[str, Track], tol: float, found: _Findings) -> None:
    p_eps = scenario.safety.p_eps
    for index, ob in enumerate(scenario.obstacles):
        track = fleet.get(ob.robot)
        if track is None:
            continue
        ob_found, check, n_t = _check_obstacle(track, index, ob, p_eps, tol)
        found.violations.extend(ob_found)
        if check is not None:
            found.checked["obstacles"] += 1
            found.checked["instants"] += n_t
            found.obstacles.append(check)


def _existence(track: Track) -> Interval:
    """The closed span of time in which the robot exists (docs/model.md section 2)."""
    r, tr = track.robot, track.traj
    return (
        -math.inf if r.at_start == "present" else tr.t_start,
        math.inf if r.at_goal == "stay" else tr.arrival_time,
    )


def _obstacle_text(index: int, ob: KnownObstacle) -> str:
    (p_lo, p_hi), (t_lo, t_hi) = ob.p, ob.t
    return f"known obstacle {index} (p {num(p_lo)}-{num(p_hi)} m, t {when(t_lo)}-{when(t_hi)} s)"


def _check_obstacle(
    track: Track, index: int, ob: KnownObstacle, p_eps: float, tol: float
) -> tuple[list[Violation], PeakCheck | None, int]:
    """One known obstacle: the raw box (before/after rule, over the part of
    its window in which the robot exists) and the largest probability of
    being inside it; also the number of instants examined."""
    who, rid = f"robot {track.id!r}", (track.id,)
    (p_lo, p_hi), (t_lo, t_hi) = ob.p, ob.t
    if not (t_lo < t_hi and p_lo < p_hi):
        return [], None, 0  # an empty open box holds nothing
    out: list[Violation] = []
    desc = _obstacle_text(index, ob)
    e_lo, e_hi = _existence(track)
    u_lo, u_hi = max(t_lo, e_lo), min(t_hi, e_hi)
    if u_lo < u_hi or (u_lo == u_hi and t_lo < u_lo < t_hi):
        q_lo = float(track.position(_array(u_lo))[0])
        q_hi = float(track.position(_array(u_hi))[0])
        if not (q_lo >= p_hi - tol or q_hi <= p_lo + tol):
            a_txt, b_txt = nums(q_lo, p_hi)
            c_txt, d_txt = nums(q_hi, p_lo)
            out.append(
                Violation(
                    "obstacle", rid,
                    f"{who}: enters {desc}: p={a_txt} m at t={when(u_lo)} s is below p_hi {b_txt} m and "
                    f"p={c_txt} m at t={when(u_hi)} s is above p_lo {d_txt} m",
                    value=q_lo, t=u_lo,
                )
            )
    if not u_lo <= u_hi:
        return out, PeakCheck(rid, index, 0.0, t_lo, p_eps, tol), 0

    def fn(tt: FloatArray) -> FloatArray:
        return track.inside(ob.p, tt, tol)

    peak = bounded_peak(fn, robot_events(track, ob.p), u_lo, u_hi)
    check = PeakCheck(rid, index, peak.value, peak.t, p_eps, tol)
    noisy_there = float(track.drift_sd(_array(peak.t))[0]) > 0
    if peak.value > p_eps * (1.0 + tol) and noisy_there:
        got, bound = probs(peak.value, p_eps)
        out.append(
            Violation(
                "obstacle_risk", rid,
                f"{who}: probability {got} of being inside {desc} at t={when(peak.t)} s"
                f"{_doing(track, peak.t)}, above p_eps {bound}",
                value=peak.value, t=peak.t, limit=p_eps,
            )
        )
    return out, check, peak.evaluations


def _array(t: float) -> FloatArray:
    return np.array([t], dtype=float)


def _doing(track: Track, t: float) -> str:
    what = track.situation(t)
    return f" (it {what})" if what else ""


# --------------------------------------------------------------------------- pairs


def _check_zones(scenario: Scenario, fleet: dict[str, Track], zones: Zones | None, tol: float, found: _Findings) -> None:
    """Every pair's per-instant conflict probability at every zone; above
    p_eps a violation in per-instant mode only (in whole-run mode the pairs
    are held to p_fleet by _check_whole_run instead, docs/model.md 7.5, and
    the peaks are reported)."""
    p_eps = scenario.safety.p_eps
    held = not scenario.safety.whole_run
    for _key, k, z in zones_list(scenario, zones):
        a, b = fleet[z.a], fleet[z.b]
        band = zone_band(z)
        peak = analytic_pair_peak(a, z.zone_a, b, z.zone_b, band, tol)
        found.checked["zones"] += 1
        found.checked["instants"] += peak.evaluations
        found.pairs.append(PeakCheck((z.a, z.b), k, peak.value, peak.t, p_eps, tol))
        if held and peak.value > p_eps * (1.0 + tol):
            found.violations.append(_zone_violation(z, k, a, b, band, peak, p_eps))


def _check_whole_run(scenario: Scenario, fleet: dict[str, Track], zones: Zones | None, tol: float,
                     found: _Findings) -> float:
    """Every pair's whole-run bound (the sum over its zones) and the fleet's
    (the sum over pairs); in whole-run mode a violation when the fleet's
    exceeds p_fleet. Returns the fleet's bound."""
    per_pair: dict[tuple[str, str], list[tuple[ConflictZone, ZoneRun]]] = {}
    for key, _k, z in zones_list(scenario, zones):
        run = zone_run(fleet[z.a], z.zone_a, fleet[z.b], z.zone_b, zone_band(z), tol)
        per_pair.setdefault(key, []).append((z, run))
    for key, rows in per_pair.items():
        a, b = rows[0][0].a, rows[0][0].b
        found.whole_run.append(WholeRunCheck((a, b), min(1.0, sum(r.value for _z, r in rows)),
                                             tuple(r.value for _z, r in rows), tuple(r.first for _z, r in rows)))
    total = min(1.0, sum(w.bound for w in found.whole_run))
    safety = scenario.safety
    if safety.whole_run and total > safety.fleet_budget * (1.0 + tol):
        worst = sorted(found.whole_run, key=lambda w: -w.bound)[:3]
        got, bound = probs(total, safety.fleet_budget)
        named = ", ".join(f"{w.robots[0]!r}-{w.robots[1]!r} {w.bound:.4g}" for w in worst)
        found.violations.append(
            Violation("whole_run_risk", worst[0].robots if worst else (),
                      f"the fleet's whole-run conflict bound {got} is above p_fleet {bound} "
                      f"(largest pairs: {named})", value=total, limit=safety.fleet_budget)
        )
    return total


def _zone_violation(z: ConflictZone, k: int, a: Track, b: Track, band: BandLike | None, peak: Peak, p_eps: float) -> Violation:
    where = (
        f"zone {k} of the pair (on {z.a!r}: {num(z.zone_a[0])}-{num(z.zone_a[1])} m, "
        f"on {z.b!r}: {num(z.zone_b[0])}-{num(z.zone_b[1])} m"
    )
    if band is not None:
        where += f", headway band {num(float(band.offset))} +- {num(float(band.half))} m"
    where += ")"
    doing = [f"{t.id!r} {t.situation(peak.t)}" for t in (a, b) if t.situation(peak.t)]
    context = f" ({'; '.join(doing)})" if doing else ""
    t_arr = _array(peak.t)
    noiseless = float(a.drift_sd(t_arr)[0]) == 0 and float(b.drift_sd(t_arr)[0]) == 0
    if noiseless:
        return Violation(
            "pair_conflict", (z.a, z.b),
            f"robots {z.a!r} and {z.b!r} are both inside {where} at t={when(peak.t)} s{context}",
            value=peak.value, t=peak.t, limit=p_eps,
        )
    got, bound = probs(peak.value, p_eps)
    return Violation(
        "pair_risk", (z.a, z.b),
        f"robots {z.a!r} and {z.b!r}: conflict probability {got} at t={when(peak.t)} s{context} "
        f"in {where}, above p_eps {bound}",
        value=peak.value, t=peak.t, limit=p_eps,
    )

