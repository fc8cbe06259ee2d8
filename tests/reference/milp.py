"""A time-discretised MILP reference for the single-robot problem, solved by HiGHS.

The robot's motion is sampled on the grid t_k = t_start + k*h with one constant
acceleration per step, so the grid states follow the double integrator exactly:

    p_{k+1} = p_k + v_k h + a_k h^2 / 2,    v_{k+1} = v_k + a_k h.

Speed is linear within a step, so bounds on v at grid points bound it
everywhere; p is non-decreasing because v >= v_min >= 0. Each box gets one
binary (before / after) and its avoidance rule is checked at grid points chosen
so that the continuous motion is truly collision-free:

    before  p(t_lo) >= p_hi   <=  p_k >= p_hi  at the largest  t_k <= t_lo,
    after   p(t_hi) <= p_lo   <=  p_k <= p_lo  at the smallest t_k >= t_hi.

Arrival uses a monotone binary z_k ("arrived by step k"); once arrived the grid
position is frozen at the goal, which lets one model cover every arrival step
and reads the boxes on the robot's own time span [t_start, arrival]: a box that
only begins after the arrival is irrelevant, and a box that reaches past the
goal (p_hi > length) can only be passed "before" by having arrived by t_lo.

Presence (docs/model.md section 2): with ``at_goal='stay'`` the goal speed is
0 and the robot stands at p = length from its arrival on, so a box whose open
p-range contains the goal must be passed after and the arrival step may not
come before its t_hi; with ``at_start='present'`` a box containing p = 0
before t_start makes the problem infeasible.

Speed limits (p_lo, p_hi, v_max): step k may go faster than v_max only if
its whole position range [p_k, p_{k+1}] misses [p_lo, p_hi]. Two binaries per
step and zone say "ends at or before p_lo" (p_{k+1} <= p_lo) and "starts at or
after p_hi" (p_k >= p_hi); unless one holds, v_k and v_{k+1} <= v_max (a
big-M row with M = v_max - limit). Speed is linear within a step, so its
endpoints bound it: the motion obeys the limit everywhere (and a little
beyond the zone, which only makes the bound more conservative).

Every solution is therefore a truly feasible trajectory, so its arrival is an
UPPER bound on the optimum, and it tends to the optimum as h shrinks (the gap
is O(h): the arrival and the acceleration switches are rounded to the grid).
``refine=True`` then stretches the grid of the best step count so that arrival
can fall between grid points, which usually shrinks the gap a lot.

This module deliberately shares no code with ``pvtplan.single``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Sequence

import highspy
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pvtplan.model import Box, Limits, Segment, Trajectory

BoxLike = Box | Sequence[float]

# Grid times that miss a box time by less than this (in steps) count as equal:
# the position error it allows is ~ v_max * 1e-9 * h, far below any tolerance.
_GRID_SNAP = 1e-9

# Above this many steps, a coarser grid is solved first to shorten the horizon.
_COARSE_STEPS = 150
_VERBOSE = False


@dataclass(frozen=True)
class MilpResult:
    """Outcome of :func:`milp_min_arrival`.

    status: "solved" (a trajectory was found; optimal on its grid unless the
        time limit stopped the search, then "limit" with the best one found),
        "infeasible" (no grid trajectory arrives by t_max — this does NOT prove
        the continuous problem infeasible, the grid model is conservative),
        or "limit" with arrival_time None (time limit, nothing found).
    arrival_time: s, or None when nothing was found.
    steps: number of grid steps before arrival (None when nothing found).
    dt: the step actually used, s (differs from the requested dt after refine).
    times, positions, velocities: grid states up to and including arrival.
    accelerations: one per step (len = steps).
    before: per input box, True = passed before, False = after, None = the box
        never meets the robot's time span or path and got no binary.
    solve_time_s: wall time of all HiGHS calls.
    """

    status: str
    arrival_time: float | None
    steps: int | None
    dt: float
    t_start: float
    times: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    positions: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    velocities: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    accelerations: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    before: tuple[bool | None, ...] = ()
    solve_time_s: float = 0.0

    @property
    def found(self) -> bool:
        return self.arrival_time is not None

    def trajectory(self) -> Trajectory:
        """The grid solution as contiguous constant-acceleration segments.

        States are integrated from the solver's start state and accelerations so
        that the segments are exactly contiguous; the solver's own tolerance
        (~1e-7 per step) can leave the end a little off ``length``.
        """
        if self.steps is None:
            raise ValueError(f"no trajectory: status {self.status}")
        segs = []
        p, v = float(self.positions[0]), float(self.velocities[0])
        for k in range(self.steps):
            a = float(self.accelerations[k])
            segs.append(Segment(self.t_start + k * self.dt, p, v, a, self.dt))
            p, v = segs[-1].p_end, segs[-1].v_end
        return Trajectory(tuple(segs))


def _as_box(b: BoxLike) -> Box:
    return b if isinstance(b, Box) else Box(*(float(x) for x in b))


def _speed_interval(name: str, value: float | Sequence[float]) -> tuple[float, float]:
    if isinstance(value, (int, float)):
        return float(value), float(value)
    lo, hi = (float(x) for x in value)
    if lo > hi:
        raise ValueError(f"{name} must have lo <= hi, got [{lo}, {hi}]")
    return lo, hi


def free_space_min_arrival(
    length: float,
    limits: Limits,
    v_start: float | Sequence[float] = 0.0,
    v_goal: Sequence[float] | None = None,
    t_start: float = 0.0,
) -> float | None:
    """Exact earliest arrival with no boxes (None when no motion exists).

    The fastest motion follows the speed envelope
    v(p) = min(sqrt(v0^2 + 2 a_max p), v_max, sqrt(g_hi^2 - 2 a_min (length - p))):
    accelerate from the largest usable start speed, cruise, brake to the top of
    the goal interval. It is pointwise the earliest at every position, which is
    why it also serves as a lower bound for the MILP's step count.
    """
    lim = limits
    s_lo, s_hi = _speed_interval("v_start", v_start)
    s_lo, s_hi = max(s_lo, lim.v_min), min(s_hi, lim.v_max)
    g_lo, g_hi = (lim.v_min, lim.v_max) if v_goal is None else _speed_interval("v_goal", v_goal)
    g_lo, g_hi = max(g_lo, lim.v_min), min(g_hi, lim.v_max)
    if s_lo > s_hi or g_lo > g_hi:
        return None
    a, b = lim.a_max, -lim.a_min
    # The start speed must still allow braking to g_hi within the path ...
    v0 = min(s_hi, math.sqrt(g_hi * g_hi + 2.0 * b * length))
    if v0 < s_lo - 1e-12:
        return None
    v0 = max(v0, s_lo)
    # ... and the envelope must still reach g_lo at the goal.
    v_end = min(math.sqrt(v0 * v0 + 2.0 * a * length), lim.v_max, g_hi)
    if v_end < g_lo - 1e-12:
        return None
    # Peak of accelerate-then-brake, capped by v_max.
    p_star = (g_hi * g_hi + 2.0 * b * length - v0 * v0) / (2.0 * (a + b))
    p_star = min(max(p_star, 0.0), length)
    v_peak = math.sqrt(max(v0 * v0 + 2.0 * a * p_star, 0.0))
    if v_peak <= lim.v_max:
        v_top, cruise = v_peak, 0.0
        d_acc = p_star
    else:
        v_top = lim.v_max
        d_acc = (v_top * v_top - v0 * v0) / (2.0 * a)
        d_brk = (v_top * v_top - g_hi * g_hi) / (2.0 * b)
        cruise = length - d_acc - d_brk
    v_fin = math.sqrt(max(v_top * v_top - 2.0 * b * (length - d_acc - cruise), 0.0))
    t = (v_top - v0) / a + cruise / lim.v_max + (v_top - v_fin) / b
    return t_start + t


# Infinite box times map to grid indices beyond any horizon.
_FAR = 1 << 40


def _grid_index_floor(t: float, t_start: float, h: float) -> int:
    if math.isinf(t):
        return _FAR if t > 0 else -_FAR
    return math.floor((t - t_start) / h + _GRID_SNAP)


def _grid_index_ceil(t: float, t_start: float, h: float) -> int:
    if math.isinf(t):
        return _FAR if t > 0 else -_FAR
    return math.ceil((t - t_start) / h - _GRID_SNAP)


@dataclass
class _Model:
    """Sparse rows of the MILP, collected as (row, col, value) triplets."""

    n_col: int
    rows_lo: list[float] = field(default_factory=list)
    rows_hi: list[float] = field(default_factory=list)
    ri: list[int] = field(default_factory=list)
    ci: list[int] = field(default_factory=list)
    vals: list[float] = field(default_factory=list)

    def row(self, terms: Sequence[tuple[int, float]], lo: float, hi: float) -> None:
        r = len(self.rows_lo)
        for c, v in terms:
            if v != 0.0:
                self.ri.append(r)
                self.ci.append(c)
                self.vals.append(v)
        self.rows_lo.append(lo)
        self.rows_hi.append(hi)


def _solve_grid(
    length: float,
    lim: Limits,
    boxes: Sequence[Box],
    s_iv: tuple[float, float],
    g_iv: tuple[float, float],
    t_start: float,
    h: float,
    n_steps: int,
    first_possible: int,
    exact_arrival: bool,
    time_limit: float,
    stay: bool = False,
    speed_limits: Sequence[tuple[float, float, float]] = (),
) -> tuple[str, int | None, NDArray[np.float64], tuple[bool | None, ...], float]:
    """Build and solve the MILP on the grid of ``n_steps`` steps of ``h``.

    Arrival is free in [first_possible, n_steps] unless ``exact_arrival``, which
    forces it to step n_steps. Returns status, arrival step, solution vector,
    box choices and solver wall time.
    """
    K = n_steps
    inf = highspy.kHighsInf
    P = 0
    V = P + K + 1
    A = V + K + 1
    Z = A + K
    Y = Z + K + 1
    used: list[tuple[int, Box]] = []
    park = 0  # first step a staying robot may arrive at
    for i, b in enumerate(boxes):
        if b.empty or b.t_hi <= t_start or b.p_hi <= 0.0 or b.p_lo >= length:
            continue
        if stay and b.p_hi > length:
            park = max(park, _grid_index_ceil(b.t_hi, t_start, h))
        elif _grid_index_floor(b.t_lo, t_start, h) >= K:
            continue  # starts no earlier than the last possible arrival
        used.append((i, b))
    if park > K:
        return "infeasible", None, np.zeros(0), (), 0.0
    zones = [(float(a), float(b), float(v)) for a, b, v in speed_limits if v < lim.v_max and b > 0 and a < length]
    W = Y + len(used)  # per zone and step: "ends before the zone", "starts after it"
    n_col = W + 2 * K * len(zones)

    lo = np.zeros(n_col)
    hi = np.zeros(n_col)
    lo[P : P + K + 1], hi[P : P + K + 1] = 0.0, length
    hi[P] = 0.0
    lo[V : V + K + 1], hi[V : V + K + 1] = lim.v_min, lim.v_max
    lo[V], hi[V] = s_iv
    lo[A : A + K], hi[A : A + K] = lim.a_min, lim.a_max
    lo[Z : Z + K + 1], hi[Z : Z + K + 1] = 0.0, 1.0
    lo[Y:], hi[Y:] = 0.0, 1.0
    first = K if exact_arrival else max(first_possible, 1, park)
    if first > K:
        return "infeasible", None, np.zeros(0), (), 0.0
    hi[Z : Z + first] = 0.0
    lo[Z + K] = 1.0

    m = _Model(n_col)
    # Largest |residual| of the position update once frozen at the goal.
    m_p = lim.v_max * h + 0.5 * max(lim.a_max, -lim.a_min) * h * h
    for k in range(K):
        m.row([(V + k + 1, 1.0), (V + k, -1.0), (A + k, -h)], 0.0, 0.0)
        res = [(P + k + 1, 1.0), (P + k, -1.0), (V + k, -h), (A + k, -0.5 * h * h)]
        # Before arrival the update is exact; after it p stays put while the
        # (unused) speed may be positive, so the residual is in [-m_p, 0].
        m.row(res, -inf, 0.0)
        m.row(res + [(Z + k, m_p)], 0.0, inf)
        m.row([(Z + k + 1, 1.0), (Z + k, -1.0)], 0.0, inf)
    g_lo, g_hi = g_iv
    for k in range(1, K + 1):
        m.row([(P + k, 1.0), (Z + k, -length)], 0.0, inf)
        # w_k = z_k - z_{k-1} marks the arrival step, where v must be a goal speed.
        if g_lo > lim.v_min:
            c = g_lo - lim.v_min
            m.row([(V + k, 1.0), (Z + k, -c), (Z + k - 1, c)], lim.v_min, inf)
        if g_hi < lim.v_max:
            c = lim.v_max - g_hi
            m.row([(V + k, 1.0), (Z + k, c), (Z + k - 1, -c)], -inf, lim.v_max)
    for j, (_, b) in enumerate(used):
        y = Y + j  # 1 = before, 0 = after
        kb = _grid_index_floor(b.t_lo, t_start, h)
        jb = _grid_index_ceil(b.t_hi, t_start, h)
        p_hi = min(b.p_hi, length)
        if kb < 0:
            hi[y] = 0.0  # the robot is at p = 0 < p_hi when the box begins
        else:
            m.row([(P + kb, 1.0), (y, -p_hi)], 0.0, inf)
        if stay and b.p_hi > length:
            hi[y] = 0.0  # parked at the goal, inside it: only after
        if jb > K:
            lo[y] = 1.0  # arrived (at p = length > p_lo) before the box ends
        else:
            m.row([(P + jb, 1.0), (y, -(length - b.p_lo))], -inf, b.p_lo)
    for zi, (z_lo, z_hi, z_v) in enumerate(zones):
        big = lim.v_max - z_v
        # no motion reaches z_lo (z_hi) before full acceleration from the top start speed does
        k_lo = _grid_index_floor(t_start + _earliest(z_lo, s_iv[1], lim), t_start, h)
        k_hi = _grid_index_floor(t_start + _earliest(z_hi, s_iv[1], lim), t_start, h)
        base = W + 2 * zi * K
        for k in range(K):
            e = base + 2 * k  # e: step k ends at or before z_lo; e + 1: it starts at or after z_hi
            if k + 1 <= k_lo:
                lo[e] = 1.0
            if k < k_hi:
                hi[e + 1] = 0.0
            # p_{k+1} <= z_lo + (length - z_lo)(1 - e);  p_k >= z_hi (e + 1)
            m.row([(P + k + 1, 1.0), (e, length - z_lo)], -inf, length)
            m.row([(P + k, 1.0), (e + 1, -z_hi)], 0.0, inf)
            if k:
                # positions never decrease: once past z_lo (z_hi), a step stays past it
                m.row([(e, 1.0), (e - 2, -1.0)], -inf, 0.0)
                m.row([(e + 1, 1.0), (e - 1, -1.0)], 0.0, inf)
        # grid point k is free of the limit only if both steps around it miss the
        # zone; with the binaries monotone that is e_k or f_(k-1) (p_k cannot be
        # both <= z_lo and >= z_hi)
        for k in range(K + 1):
            e_k = base + 2 * min(k, K - 1)
            f_prev = base + 2 * max(k - 1, 0) + 1
            terms = [(V + k, 1.0), (e_k, -big), (f_prev, -big)]
            if k == 0:
                terms = [(V, 1.0), (base, -big), (base + 1, -big)]
            elif k == K:
                terms = [(V + K, 1.0), (base + 2 * (K - 1), -big), (base + 2 * (K - 1) + 1, -big)]
            m.row(terms, -inf, z_v)

    lp = highspy.HighsLp()
    lp.num_col_ = n_col
    lp.num_row_ = len(m.rows_lo)
    cost = np.zeros(n_col)
    cost[Z : Z + K + 1] = -1.0  # maximise the steps spent arrived
    lp.col_cost_ = cost
    lp.col_lower_ = lo
    lp.col_upper_ = hi
    lp.row_lower_ = np.array(m.rows_lo)
    lp.row_upper_ = np.array(m.rows_hi)
    mat = sp.csc_matrix((m.vals, (m.ri, m.ci)), shape=(lp.num_row_, n_col))
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = mat.indptr.astype(np.int32)
    lp.a_matrix_.index_ = mat.indices.astype(np.int32)
    lp.a_matrix_.value_ = mat.data.astype(float)
    integrality = [highspy.HighsVarType.kContinuous] * n_col
    for c in list(range(Z, Z + K + 1)) + list(range(Y, n_col)):
        integrality[c] = highspy.HighsVarType.kInteger

    lp.integrality_ = integrality

    solver = highspy.Highs()
    solver.setOptionValue("output_flag", _VERBOSE)
    solver.setOptionValue("time_limit", float(time_limit))
    solver.setOptionValue("mip_rel_gap", 0.0)
    solver.setOptionValue("mip_abs_gap", 0.5)  # objective is integral
    if zones:
        # on these models HiGHS spends seconds in presolve and heuristics and then
        # closes the gap at the root node; without them it takes a fifth of the time
        solver.setOptionValue("presolve", "off")
        solver.setOptionValue("mip_heuristic_effort", 0.0)
        solver.setOptionValue("mip_heuristic_run_feasibility_jump", False)
    solver.passModel(lp)
    t0 = time.perf_counter()
    solver.run()
    wall = time.perf_counter() - t0
    status = solver.getModelStatus()
    has_sol = solver.getInfo().primal_solution_status == 2  # kSolutionStatusFeasible
    if status == highspy.HighsModelStatus.kInfeasible:
        return "infeasible", None, np.zeros(0), (), wall
    if not has_sol:
        kind = "limit" if status == highspy.HighsModelStatus.kTimeLimit else "infeasible"
        return kind, None, np.zeros(0), (), wall
    x = np.asarray(solver.getSolution().col_value, dtype=float)
    z = x[Z : Z + K + 1]
    n = int(np.argmax(z > 0.5))
    before: list[bool | None] = [None] * len(boxes)
    for j, (i, _) in enumerate(used):
        before[i] = bool(x[Y + j] > 0.5)
    kind = "solved" if status == highspy.HighsModelStatus.kOptimal else "limit"
    return kind, n, x, tuple(before), wall


def _earliest(dist: float, v0: float, lim: Limits) -> float:
    """Shortest time to cover ``dist`` m from speed v0 (full acceleration, then v_max)."""
    if dist <= 0.0:
        return 0.0
    d_acc = (lim.v_max**2 - v0 * v0) / (2.0 * lim.a_max)
    if dist <= d_acc:
        return (math.sqrt(v0 * v0 + 2.0 * lim.a_max * dist) - v0) / lim.a_max
    return (lim.v_max - v0) / lim.a_max + (dist - d_acc) / lim.v_max


def _default_horizon(length: float, lim: Limits, boxes: Sequence[Box], t_start: float) -> float:
    # After the last box ends, any state can reach the goal within roughly a
    # stop, a start and a full-speed crossing; double it for safety.
    last = max([b.t_hi for b in boxes if math.isfinite(b.t_hi)] + [t_start])
    free = length / lim.v_max + lim.v_max / lim.a_max + lim.v_max / -lim.a_min
    return max(last, t_start) + 2.0 * free + 1.0


def milp_min_arrival(
    length: float,
    limits: Limits,
    boxes: Sequence[BoxLike] = (),
    v_start: float | Sequence[float] = 0.0,
    v_goal: Sequence[float] | None = None,
    t_start: float = 0.0,
    dt: float = 0.1,
    t_max: float | None = None,
    *,
    refine: bool = False,
    time_limit: float = 30.0,
    at_goal: str = "leave",
    at_start: str = "absent",
    speed_limits: Sequence[Sequence[float]] = (),
) -> MilpResult:
    """Earliest arrival on a time grid of step ``dt`` (an upper bound on the optimum).

    length: path length, m (> 0).
    limits: speed and acceleration bounds.
    boxes: open boxes (t_lo, t_hi, p_lo, p_hi) — ``Box`` or 4-sequences.
    v_start: start speed, m/s, or a [lo, hi] interval.
    v_goal: goal speed interval, or None for any speed in [v_min, v_max].
    t_start: start time, s.
    dt: grid step, s.
    t_max: latest allowed arrival, s (default: after the last box ends, enough
        time to cross the path from any state).
    refine: also search arrivals between the last two grid points by
        stretching the grid (a few extra small MILPs); still an upper bound.
    time_limit: wall-clock limit of each HiGHS call, s.
    at_goal, at_start: presence, as in docs/model.md ("leave" / "absent" by default).
    speed_limits: (p_lo, p_hi, v_max) triples, m, m, m/s.
    """
    if not length > 0:
        raise ValueError(f"length must be > 0, got {length}")
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    lim = limits
    bxs = [_as_box(b) for b in boxes]
    s_iv = _speed_interval("v_start", v_start)
    s_iv = (max(s_iv[0], lim.v_min), min(s_iv[1], lim.v_max))
    g_iv = (lim.v_min, lim.v_max) if v_goal is None else _speed_interval("v_goal", v_goal)
    g_iv = (max(g_iv[0], lim.v_min), min(g_iv[1], lim.v_max))
    stay = at_goal == "stay"
    if stay:
        g_iv = (0.0, 0.0)
    zones = tuple((float(a), float(b), float(v)) for a, b, v in speed_limits)
    t_end = _default_horizon(length, lim, bxs, t_start) if t_max is None else float(t_max)
    K = _grid_index_floor(t_end, t_start, dt)
    t_free = free_space_min_arrival(length, lim, s_iv, g_iv, t_start)
    empty = MilpResult("infeasible", None, None, dt, t_start)
    if s_iv[0] > s_iv[1] or g_iv[0] > g_iv[1] or t_free is None or K < 1:
        return empty
    if at_start == "present" and any(
        not b.empty and b.t_lo < t_start and b.p_lo < 0.0 < b.p_hi for b in bxs
    ):
        return empty  # standing at p = 0 inside a box before the start
    first = max(1, _grid_index_ceil(t_free, t_start, dt))
    if first > K:
        return empty
    if K > _COARSE_STEPS:
        # A solution on the grid of step 2*dt is also one on this grid (each
        # box is read at a grid time at least as favourable), so its arrival
        # caps the horizon; fewer arrival binaries make the fine MILP faster.
        coarse = milp_min_arrival(
            length, lim, bxs, s_iv, g_iv, t_start, 2.0 * dt, t_end, time_limit=time_limit,
            at_goal=at_goal, speed_limits=zones,
        )
        if coarse.steps is not None and coarse.status == "solved":
            K = min(K, 2 * coarse.steps)
    status, n, x, before, wall = _solve_grid(
        length, lim, bxs, s_iv, g_iv, t_start, dt, K, first, False, time_limit, stay, zones
    )
    if n is None:
        return MilpResult(status, None, None, dt, t_start, solve_time_s=wall)
    best = (status, n, dt, x, before, K)
    if refine and n >= 2:
        # Try arrival times T in (t_{n-1}, t_n) on n steps of (T - t_start)/n.
        lo_t, hi_t = t_start + (n - 1) * dt, t_start + n * dt
        lo_t = max(lo_t, t_free)
        # with speed zones each solve takes ~0.3 s (proving a stretched grid
        # infeasible is the slow part); 4 halvings already resolve dt / 16
        for _ in range(4 if zones else 10):
            mid = 0.5 * (lo_t + hi_t)
            h = (mid - t_start) / n
            st, nn, xx, bb, w = _solve_grid(
                length, lim, bxs, s_iv, g_iv, t_start, h, n, n, True, time_limit, stay, zones
            )
            wall += w
            if nn is not None:
                best = (st, nn, h, xx, bb, n)
                hi_t = mid
            else:
                lo_t = mid
    status, n, h, x, before, k_steps = best
    return _pack(status, n, h, x, before, t_start, wall, k_steps)


def _pack(
    status: str,
    n: int,
    h: float,
    x: NDArray[np.float64],
    before: tuple[bool | None, ...],
    t_start: float,
    wall: float,
    K: int,
) -> MilpResult:
    P, V, A = 0, K + 1, 2 * (K + 1)
    return MilpResult(
        status=status,
        arrival_time=t_start + n * h,
        steps=n,
        dt=h,
        t_start=t_start,
        times=t_start + h * np.arange(n + 1),
        positions=x[P : P + n + 1].copy(),
        velocities=x[V : V + n + 1].copy(),
        accelerations=x[A : A + n].copy(),
        before=before,
        solve_time_s=wall,
    )
