"""Speed of the single-robot planner (pvtplan.single.plan_motion).

Run by hand from the repository root:

    .venv/bin/python benchmarks/bench_single.py

Prints, in one run:
- obstacle-free planning time per call against ruckig (1 DoF, huge jerk limit);
- median and worst time per call on seeded random instances with 5, 10, 20 and
  50 boxes, shaped like the grid experiments (70 m path, v in [0, 3] m/s,
  a in [-3, 2] m/s^2, boxes of a few metres and seconds over the first ~40 s);
- with speed limits (``--limits``, also part of the default run): CPU time per
  call with 0, 5 and 20 limit pieces on the same 10- and 50-box instances, the
  pieces either random stretches (1.5-35 m long, 0.8-2 m/s) or turn-like ones
  (2 m at 1 m/s, as Robot.turn_speed makes at every corner of a route);
- if tests/reference/milp.py is present, the speed ratio against that MILP
  reference and the largest gap (MILP arrival - planner arrival) seen on a few
  small instances.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pvtplan.errors import Infeasible
from pvtplan.model import Box, Limits, Segment, Trajectory
from pvtplan.single import plan_motion

ROOT = Path(__file__).resolve().parents[1]
LIMITS = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
LENGTH = 70.0


def grid_like_instance(rng: np.random.Generator, n_boxes: int) -> tuple[Box, ...]:
    """Boxes 1.5-4.5 m tall and 1-4 s long, placed over p in [2, 68] and t in
    [0, 40]; none covers the start, so with v_min = 0 (waiting allowed) almost
    every instance is feasible."""
    boxes = []
    for _ in range(n_boxes):
        t_lo = float(rng.uniform(0.0, 40.0))
        p_lo = float(rng.uniform(2.0, 66.0))
        boxes.append(Box(t_lo, t_lo + float(rng.uniform(1.0, 4.0)), p_lo, p_lo + float(rng.uniform(1.5, 4.5))))
    return tuple(boxes)


def per_call(fn: Callable[[], Any], min_time: float = 0.2) -> float:
    """Mean seconds per call of fn, over enough calls to take min_time."""
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        el = time.perf_counter() - t0
        if el >= min_time:
            return el / n
        n *= 2


def bench_free() -> None:
    import ruckig

    cases = [(LENGTH, 0.0, None), (LENGTH, 0.0, (0.0, 0.0)), (12.5, 1.0, (0.5, 0.5)), (3.0, 2.5, (0.0, 0.0))]
    print("obstacle-free, per call (ruckig: 1 DoF, max_jerk 1e6, same target speed):")
    ratios = []
    for length, v0, vg in cases:
        ours = per_call(lambda: plan_motion(length, LIMITS, (), v_start=v0, v_goal=vg))
        traj = plan_motion(length, LIMITS, (), v_start=v0, v_goal=vg)
        otg = ruckig.Ruckig(1, 0.001)
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [0.0]
        inp.target_position = [length]
        inp.target_velocity = [traj.v_arrival]
        inp.target_acceleration = [0.0]
        inp.max_velocity, inp.max_acceleration = [LIMITS.v_max], [LIMITS.a_max]
        inp.min_acceleration = [LIMITS.a_min]
        inp.max_jerk = [1e6]
        out = ruckig.Trajectory(1)

        def rk() -> None:
            otg.calculate(inp, out)

        theirs = per_call(rk)
        otg.calculate(inp, out)
        segs = traj.segments
        floor = per_call(lambda: Trajectory(tuple(Segment(s.t, s.p, s.v, s.a, s.dt) for s in segs)))
        ratios.append(ours / theirs)
        print(
            f"  L={length:5.1f} v0={v0:3.1f} v_goal={str(vg):10s}  pvtplan {ours * 1e6:5.1f} us"
            f" (building its {len(segs)}-segment Trajectory alone: {floor * 1e6:4.1f} us)"
            f"  ruckig {theirs * 1e6:4.1f} us  ratio {ours / theirs:5.1f}"
            f"  (arrival {traj.arrival_time:.4f} vs {out.duration:.4f} s)"
        )
    print(f"  worst ratio {max(ratios):.1f}")


def bench_boxes(counts: tuple[int, ...] = (5, 10, 20, 50), n_inst: int = 40) -> None:
    print(f"random grid-like instances ({n_inst} per size, seeded), per call:")
    for n in counts:
        rng = np.random.default_rng(1000 + n)
        times, feasible = [], 0
        for _ in range(n_inst):
            boxes = grid_like_instance(rng, n)

            def run() -> bool:
                try:
                    plan_motion(LENGTH, LIMITS, boxes)
                    return True
                except Infeasible:
                    return False

            feasible += run()
            times.append(per_call(run, min_time=0.02))
        print(
            f"  {n:3d} boxes: median {statistics.median(times) * 1e3:7.2f} ms"
            f"  worst {max(times) * 1e3:7.2f} ms  feasible {feasible}/{n_inst}"
        )


def limit_pieces(rng: np.random.Generator, k: int, kind: str) -> tuple[tuple[float, float, float], ...]:
    """k disjoint speed-limit pieces on [2, 68]: random stretches, or 2 m turn zones at 1 m/s."""
    if k == 0:
        return ()
    if kind == "random":
        cuts = np.sort(rng.uniform(2.0, 68.0, 2 * k))
        return tuple((float(cuts[2 * i]), float(cuts[2 * i + 1]), float(rng.uniform(0.8, 2.0))) for i in range(k))
    # k zones of 2 m with random gaps between them (Dirichlet shares of the free length)
    gaps = rng.dirichlet(np.ones(k + 1)) * (66.0 - 2.0 * k)
    starts = 2.0 + np.cumsum(gaps[:-1]) + 2.0 * np.arange(k)
    return tuple((float(a), float(a) + 2.0, 1.0) for a in starts)


def per_call_cpu(fn: Callable[[], Any], min_time: float = 0.05) -> float:
    """CPU seconds per call (the container is shared: wall time swings by ~2x)."""
    n = 1
    while True:
        t0 = time.process_time()
        for _ in range(n):
            fn()
        el = time.process_time() - t0
        if el >= min_time:
            return el / n
        n *= 2


def bench_limits(counts: tuple[int, ...] = (10, 50), pieces: tuple[int, ...] = (0, 5, 20), n_inst: int = 20) -> None:
    print(f"with speed limits ({n_inst} instances per size, seeded; CPU time per call):")
    for kind in ("random", "turns"):
        for n in counts:
            rng = np.random.default_rng(2000 + n)
            cases = [grid_like_instance(rng, n) for _ in range(n_inst)]
            rp = np.random.default_rng(3000 + n)
            row = []
            for k in pieces:
                zones = [limit_pieces(rp, k, kind) for _ in range(n_inst)]
                times, feasible = [], 0
                for boxes, z in zip(cases, zones):

                    def run(boxes: tuple[Box, ...] = boxes, z: tuple[tuple[float, float, float], ...] = z) -> bool:
                        try:
                            plan_motion(LENGTH, LIMITS, boxes, speed_limits=z)
                            return True
                        except Infeasible:
                            return False

                    feasible += run()
                    times.append(per_call_cpu(run, min_time=0.02))
                row.append(
                    f"{k:2d} pieces: median {statistics.median(times) * 1e3:6.2f} ms, worst {max(times) * 1e3:7.2f} ms"
                    f" ({feasible}/{n_inst} feasible)"
                )
            print(f"  {kind:6s} {n:3d} boxes | " + " | ".join(row))


def bench_milp(n_inst: int = 6, dt: float = 0.1) -> None:
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from reference.milp import milp_min_arrival
    except ImportError:
        print("MILP reference: tests/reference/milp.py not found, skipped")
        return
    print(f"against the MILP reference (dt={dt} s, refine=True), {n_inst} small instances:")
    rng = np.random.default_rng(7)
    ratios, gaps = [], []
    for k in range(n_inst):
        length = 20.0
        boxes = []
        for _ in range(3):
            t_lo = float(rng.uniform(0.0, 10.0))
            p_lo = float(rng.uniform(2.0, 17.0))
            boxes.append(Box(t_lo, t_lo + float(rng.uniform(1.0, 3.0)), p_lo, p_lo + float(rng.uniform(1.5, 3.0))))
        try:
            ours_traj = plan_motion(length, LIMITS, boxes)
        except Infeasible:
            ours_traj = None
        ours = per_call(lambda: plan_motion(length, LIMITS, boxes) if ours_traj else None, min_time=0.05)
        t0 = time.perf_counter()
        ref = milp_min_arrival(length, LIMITS, boxes, dt=dt, refine=True)
        theirs = time.perf_counter() - t0
        ratios.append(theirs / ours)
        if ours_traj is not None and ref.found and ref.arrival_time is not None:
            gaps.append(ref.arrival_time - ours_traj.arrival_time)
            note = f"planner {ours_traj.arrival_time:.4f} s, MILP {ref.arrival_time:.4f} s"
        else:
            note = f"planner {'none' if ours_traj is None else ours_traj.arrival_time}, MILP {ref.status}"
        print(f"  instance {k}: planner {ours * 1e3:6.2f} ms, MILP {theirs * 1e3:8.1f} ms ({note})")
    print(f"  MILP / planner time: median {statistics.median(ratios):.0f}x")
    if gaps:
        print(
            f"  MILP arrival - planner arrival: largest {max(gaps):.4f} s, smallest {min(gaps):.2e} s"
            " (>= 0: the planner is never later)"
        )


def main() -> None:
    print(f"bench_single  numpy {np.__version__}  python {sys.version.split()[0]}")
    if "--limits" in sys.argv[1:]:
        bench_limits()
        return
    bench_free()
    bench_boxes()
    bench_limits()
    bench_milp()


if __name__ == "__main__":
    main()
