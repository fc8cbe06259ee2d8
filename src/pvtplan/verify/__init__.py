"""Independent re-check of a plan from its data alone.

:func:`verify_plan` reads nothing but the scenario, the plan's segments and the
conflict zones, and recomputes every requirement the planners are meant to
meet: kinematics (contiguity, start and goal, speed and acceleration bounds,
horizon), known obstacles (the raw box and the per-instant probability of
being inside it), and the per-instant conflict probability of every pair at
every zone (DESIGN.md section 3, the paper's eq. 9-11):

    P_a(t) * P_b(t) <= p_eps for all t,   P_i(t) = P(l_i < q_i(t) + sigma_i W_i(t - t0_i) < h_i),

with t0_i the robot's start and q_i extended before its start and after its
arrival as :class:`~pvtplan.model.Trajectory` does (the same "all t" that the
planners guard).

It deliberately shares no code with the planner, the covers or ``risk``: the
Gaussian is a private helper here, and maxima over time are found on a fine
grid (``grid_dt``) that also holds every segment breakpoint and every instant
at which the planned position crosses a zone or obstacle boundary (so a
deterministic overlap, however short, is sampled), then refined by a bounded
scalar maximiser around the largest grid maxima.

Tolerances: ``tol`` is absolute for positions (m), speeds (m/s),
accelerations (m/s^2) and times (s), and relative for probabilities
(a probability passes when it is <= p_eps * (1 + tol)). A robot without noise
counts as inside an interval (lo, hi) only when lo + tol < q < hi - tol, so
trajectories that touch a zone or an obstacle within round-off pass.

Layout: :mod:`.kinematics` (per-robot checks of the segments),
:mod:`.analytic` (Gaussian inside-probabilities, event instants, grids and
maxima; :mod:`pvtplan.simulate` uses it for its analytic column),
:mod:`.report` (the result types); this module runs the checks.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from ..errors import InvalidInput
from ..model import ConflictZone, Interval, Plan, Robot, Scenario, Trajectory
from .analytic import (
    FloatArray,
    Zones,
    analytic_pair_peak,
    crossing_times,
    curve_peak,
    drift_sigma,
    event_times,
    fine_grid,
    gaussian_inside,
    inside_probability,
    pair_curve,
    plan_window,
    zones_list,
)
from .kinematics import check_robot
from .report import KINDS, PeakCheck, VerifyReport, Violation, num, prob

__all__ = [
    "KINDS",
    "PeakCheck",
    "VerifyReport",
    "Violation",
    "Zones",
    "analytic_pair_peak",
    "crossing_times",
    "curve_peak",
    "drift_sigma",
    "event_times",
    "fine_grid",
    "gaussian_inside",
    "inside_probability",
    "pair_curve",
    "plan_window",
    "verify_plan",
    "zones_list",
]

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------- entry point


def verify_plan(
    scenario: Scenario,
    plan: Plan,
    zones: Zones | None = None,
    tol: float = 1e-6,
    grid_dt: float = 0.005,
) -> VerifyReport:
    """Re-check ``plan`` against ``scenario`` from the plan's data alone.

    scenario: the fleet, its obstacles, safety (p_eps) and horizon.
    plan: the plan to check; an unsolved plan yields one ``status`` violation.
    zones: conflict zones per pair; None asks ``pvtplan.geometry.scenario_zones``.
    tol: absolute tolerance on p, v, a, t; relative on probabilities (default 1e-6).
    grid_dt: step of the fine time grid for probability maxima, s (default 0.005).

    Pairs are checked only when the plan is solved and has every robot.
    Returns a :class:`VerifyReport`; it never raises on a bad plan, only on
    bad arguments (``InvalidInput``).
    """
    if not (tol >= 0 and math.isfinite(tol)):
        raise InvalidInput(f"tol must be finite and >= 0, got {tol}")
    if not (grid_dt > 0 and math.isfinite(grid_dt)):
        raise InvalidInput(f"grid_dt must be finite and > 0, got {grid_dt}")
    found = _Findings()
    missing = _check_membership(scenario, plan, found)
    broken = _check_robots(scenario, plan, tol, found)
    _check_obstacles(scenario, plan, broken, tol, grid_dt, found)
    if plan.solved and not missing and not broken and plan.trajectories:
        _check_zones(scenario, plan, zones, tol, grid_dt, found)
    log.debug("verify_plan %s: %d violations, checked %s", plan.scenario, len(found.violations), found.checked)
    return VerifyReport(tuple(found.violations), found.checked, tuple(found.obstacles), tuple(found.pairs))


@dataclass
class _Findings:
    """What the checks have found so far (the report's fields, growing)."""

    violations: list[Violation] = field(default_factory=list)
    checked: dict[str, int] = field(
        default_factory=lambda: {"robots": 0, "segments": 0, "obstacles": 0, "zones": 0, "instants": 0}
    )
    obstacles: list[PeakCheck] = field(default_factory=list)
    pairs: list[PeakCheck] = field(default_factory=list)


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


def _check_obstacles(
    scenario: Scenario, plan: Plan, broken: set[str], tol: float, grid_dt: float, found: _Findings
) -> None:
    p_eps = scenario.safety.p_eps
    for index, ob in enumerate(scenario.obstacles):
        traj = plan.trajectories.get(ob.robot)
        if traj is None or ob.robot in broken:
            continue
        ob_found, check, n_t = _check_obstacle(
            scenario.robot(ob.robot), traj, index, ob.p, ob.t, p_eps, tol, grid_dt
        )
        found.violations.extend(ob_found)
        if check is not None:
            found.checked["obstacles"] += 1
            found.checked["instants"] += n_t
            found.obstacles.append(check)


def _check_obstacle(
    robot: Robot, traj: Trajectory, index: int, p: Interval, t: Interval, p_eps: float, tol: float, grid_dt: float
) -> tuple[list[Violation], PeakCheck | None, int]:
    """One known obstacle: the raw box (before/after rule) and the largest
    probability of being inside it; also the number of instants examined."""
    who = f"robot {robot.id!r}"
    rid = (robot.id,)
    (p_lo, p_hi), (t_lo, t_hi) = p, t
    if not (t_lo < t_hi and p_lo < p_hi):
        return [], None, 0  # an empty open box holds nothing
    out: list[Violation] = []
    desc = f"known obstacle {index} (p {num(p_lo)}-{num(p_hi)} m, t {t_lo:.2f}-{t_hi:.2f} s)"
    q_lo = float(traj.position(t_lo))
    q_hi = float(traj.position(t_hi))
    if not (q_lo >= p_hi - tol or q_hi <= p_lo + tol):
        out.append(
            Violation(
                "obstacle", rid,
                f"{who}: enters {desc}: p(t_lo)={num(q_lo)} m is below p_hi and "
                f"p(t_hi)={num(q_hi)} m is above p_lo",
                value=q_lo, t=t_lo,
            )
        )

    def fn(tt: FloatArray) -> FloatArray:
        return inside_probability(traj, robot.sigma, p, tt, tol)

    times = fine_grid(t_lo, t_hi, grid_dt, event_times([(traj, p)], t_lo, t_hi))
    peak, t_peak = curve_peak(fn, times)
    check = PeakCheck(rid, index, peak, t_peak, p_eps)
    if peak > p_eps * (1.0 + tol) and robot.sigma > 0:
        out.append(
            Violation(
                "obstacle_risk", rid,
                f"{who}: probability {prob(peak)} of being inside {desc} at t={t_peak:.2f} s, "
                f"above p_eps {prob(p_eps)}",
                value=peak, t=t_peak, limit=p_eps,
            )
        )
    return out, check, int(times.size)


def _check_zones(
    scenario: Scenario, plan: Plan, zones: Zones | None, tol: float, grid_dt: float, found: _Findings
) -> None:
    """Every pair's per-instant conflict probability at every zone."""
    p_eps = scenario.safety.p_eps
    for _key, k, z in zones_list(scenario, zones):
        ra, rb = scenario.robot(z.a), scenario.robot(z.b)
        ta, tb = plan.trajectories[z.a], plan.trajectories[z.b]
        fn, times = pair_curve(ta, ra.sigma, z.zone_a, tb, rb.sigma, z.zone_b, grid_dt, tol)
        peak, t_peak = curve_peak(fn, times)
        found.checked["zones"] += 1
        found.checked["instants"] += int(times.size)
        found.pairs.append(PeakCheck((z.a, z.b), k, peak, t_peak, p_eps))
        if peak > p_eps * (1.0 + tol):
            found.violations.append(_zone_violation(z, k, ra.sigma == 0 and rb.sigma == 0, peak, t_peak, p_eps))


def _zone_violation(z: ConflictZone, k: int, noiseless: bool, peak: float, t_peak: float, p_eps: float) -> Violation:
    where = (
        f"zone {k} of the pair (on {z.a!r}: {num(z.zone_a[0])}-{num(z.zone_a[1])} m, "
        f"on {z.b!r}: {num(z.zone_b[0])}-{num(z.zone_b[1])} m)"
    )
    if noiseless:
        return Violation(
            "pair_conflict", (z.a, z.b),
            f"robots {z.a!r} and {z.b!r} are both inside {where} at t={t_peak:.2f} s",
            value=peak, t=t_peak, limit=p_eps,
        )
    return Violation(
        "pair_risk", (z.a, z.b),
        f"robots {z.a!r} and {z.b!r}: conflict probability {prob(peak)} at t={t_peak:.2f} s "
        f"in {where}, above p_eps {prob(p_eps)}",
        value=peak, t=t_peak, limit=p_eps,
    )
