"""Gaussian drift model and box covers of the regions it forbids.

Implements the paper's Sections 3.2 and 4.1-4.3 (eq. 3-15) on the model of
docs/model.md (sections 2-4), which is the specification. The modules follow
the maths:

- presence: RobotModel, what risk needs of a robot besides its plan and
  sigma: its presence before its start and after its arrival, and its noise
  clock; PAPER is the paper's robot and the default everywhere;
- gaussian: P(q, s), the chance of being inside a path interval (eq. 3);
  half-widths of {q : P > r}; closed-form bounds of P over (position, s)
  rectangles; the second-order (log-curvature) bound, for both clocks;
- occupancy: one robot's P(t) for an interval of its path along its plan
  (Occupancy), its windows and active windows {t : P(t) > level}, certified
  maxima;
- bnb: branch and bound on intervals (certified maxima, level sets),
  generic in the function it searches;
- pairs: pair peaks and conflicts, max_t P_i(t) P_j(t) (eq. 9-11), through
  one object per zone term;
- superlevel: {q : P(q) > r} for a robot whose drift depends on q alone
  (the distance clock);
- obstacles: known obstacles widened by the noise (eq. 4-8);
- induced: the region one robot's plan forbids to another (eq. 12-15);
- covers: the ``paper``, ``safe`` and ``tight`` covers of both kinds of
  region, as strategy classes;
- wholerun: certified upper bounds of the chance that a pair (and the
  fleet) conflicts at some time during the run (docs/model.md 7), and the
  box in a follower's plane that keeps that bound below a share.

Noise and presence. The executed position of a robot is its planned position
plus ``sigma * W(tau(t))``, W a standard Brownian motion and tau its noise
clock: ``time``, the elapsed time since its start ``trajectory.t_start``
(frozen at its arrival), or ``distance``, its planned distance travelled. So
at time t it is Gaussian with standard deviation ``s(t) = sigma *
sqrt(tau(t))``. Before its start a ``present`` robot stands at p = 0 without
drift (an ``absent`` one does not exist); after its arrival a robot that
stays (``stay``) stands at p = L with its drift frozen (one that leaves does
not exist). The chance that it lies in the path interval [a, b] while planned at
q is

    P(q, t) = Phi((b - q) / s) - Phi((a - q) / s)

while it exists (0 when it does not), and when s = 0 it is exactly the
indicator of the open interval a < q < b, so sigma = 0 gives the
deterministic answers exactly. One exception, for pair checks only
(pair_peak, pair_conflict, exceed_window): a robot without drift has its
zone taken tolerances.DET_TOL = 1e-6 m narrower on each side, so that
trajectories touching a box corner, as optimal ones do, are not turned into
conflicts by round-off.

Reliability. Maxima over time and the set of times where a probability
exceeds a level are found by branch and bound on time intervals, never by
fixed-step sampling. Over a time interval a monotone trajectory's planned
position lies between its values at the ends and s between its values at
the ends (both clocks are non-decreasing), and over such a (position, s)
rectangle the largest and smallest P have closed forms. Intervals whose
upper bound cannot beat the best value found are discarded, the rest are
split, so no peak can be stepped over. Outside [t_start, arrival] every
robot is at rest with a constant P, so those ranges are values, not
searches; only the region a time-clock robot must avoid keeps a range to
+inf (its drift grows while it waits), searched with intervals that reach
to +inf, whose bounds use s -> inf and are split geometrically. All
estimates (Newton roots, sample maxima) only place cuts or pick a window's
level: every discarded interval is discarded by a certified bound.

Guarantees and tolerances.

- Box covers (``safe``, ``tight``) are conservative: every half-width used
  in a box is a certified upper bound of the true supremum, at most 1e-4
  relative (+1e-6 m) above it; every root of a window is bracketed to
  ~1e-13 relative and taken on its outer side. Half-widths come from
  Newton's method on the concave log P started above the root, so they
  never fall short either. ``paper`` is the paper's construction and not
  always a cover (it is one for a robot on the distance clock).
- pair_peak returns an attained value; the true supremum is at most
  p + max(atol, rtol * p) (defaults 1e-12, 1e-5).
- pair_conflict(level) returns None only when the supremum is certified
  <= level (intervals narrower than 1e-12 relative, reached only when the
  supremum touches the level, are judged by their samples).
- A window crossing is accepted once an undecided interval no wider than
  1e-5 (relative to the elapsed time) has ends of different sign; a crossing
  that enters and leaves again inside such an interval would be missed,
  which needs P_i to wiggle across p_eps within that width.

Caching. Every function builds what it needs afresh unless it is given an
OccupancyCache (``cache=``): a coordinator's domain owns one, so that a
trajectory paired with many others is set up once and its windows per level
are kept. Timings are in benchmarks/README.md (bench_risk).

Trajectories must be non-decreasing in position (robots never reverse,
DESIGN.md section 1); the functions raise InvalidInput otherwise.
"""

from __future__ import annotations

from ..tolerances import DET_TOL
from .covers import COVER_STRATEGIES, CoverStrategy, PaperCover, SafeCover, TightCover
from .gaussian import drift_std, prob_inside, region_half_width
from .induced import exact_forbidden, induced_region_cover
from .obstacles import PAPER_SAMPLES, obstacle_cover, obstacle_forbidden
from .occupancy import Occupancy, OccupancyCache
from .pairs import Peak, active_windows, exceed_window, pair_conflict, pair_peak, zone_probability
from .presence import PAPER, RobotModel
from .superlevel import superlevel_hull
from .wholerun import (BoxCertificate, FleetRisk, PairRisk, ZoneRisk, entry_bound, exit_bound, fleet_whole_run,
                       follower_box, order_bound, pair_whole_run, zone_whole_run)

__all__ = [
    "BoxCertificate",
    "COVER_STRATEGIES",
    "CoverStrategy",
    "DET_TOL",
    "FleetRisk",
    "Occupancy",
    "OccupancyCache",
    "PAPER",
    "PAPER_SAMPLES",
    "PairRisk",
    "PaperCover",
    "Peak",
    "RobotModel",
    "SafeCover",
    "TightCover",
    "ZoneRisk",
    "active_windows",
    "drift_std",
    "entry_bound",
    "exact_forbidden",
    "exceed_window",
    "exit_bound",
    "fleet_whole_run",
    "follower_box",
    "induced_region_cover",
    "obstacle_cover",
    "obstacle_forbidden",
    "order_bound",
    "pair_conflict",
    "pair_peak",
    "pair_whole_run",
    "prob_inside",
    "region_half_width",
    "superlevel_hull",
    "zone_probability",
    "zone_whole_run",
]
