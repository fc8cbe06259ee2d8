"""Per-call cost of the risk primitives the coordinator calls.

Run by hand:  .venv/bin/python benchmarks/bench_risk.py [--n 6] [--sigmas 0.1,0.5] [--repeat 15] [--warm] [--pcbs 10]
                  [--floor] [--whole-run 6] [--whole-run-only]

Setting: grid(n, sigma, zones='paper') planned with method 'independent'
(every robot alone), its conflict zones from geometry.scenario_zones; the
paper's robots (absent before their start, gone at their goal, drift on the
time clock), or with --floor the real floor's (present, parked at their
goal, drift on the distance clock: docs/model.md). Every call passes each
robot's risk.RobotModel (and the cover the goal's path length). For
each (pair, zone) one call of pair_peak and pair_conflict (level p_eps), and
induced_region_cover both ways (cover 'safe'); active_windows for each
(robot, zone) at p_eps. Each call is timed alone (perf_counter) after one
warm-up pass. Cold (the default): every call meets its trajectories as new,
as the first call on a freshly planned trajectory does (no OccupancyCache,
and each trajectory's motion evaluator dropped before the call); --warm: all
calls share one risk.OccupancyCache and the evaluators are kept, as in a
P-CBS search where a trajectory is paired with many others. Each call's time
is the fastest of --repeat runs (the machine is shared; this drops other
processes' interference); printed are the median, p95 and max over calls,
ms, and the targets.

--whole-run N (docs/model.md 7): on grid(N) (2N robots) planned by P-CBS in
per-instant mode, each pair's whole-run bound (risk.pair_whole_run over the
pair's zones, cold as above, the fastest of --repeat runs; target about 1 ms
per pair); then, per sigma, the whole-run planning of grid(N) (p_fleet 0.01;
the default adaptive split and the even split) by prior and P-CBS against the
per-instant planning of the same scenario (p_eps 0.01) in the same process,
as a ratio of CPU time (time.process_time: the machine is shared, and wall
time counts the other processes; target ratio at most 2). check_cpu_s is the
CPU time of the plan's last step, verify's independent whole-run evaluation
of the plan kept (coordinate.wholerun.verified_fleet_bound).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import statistics
import time
from typing import Callable

import numpy as np

from pvtplan import risk
from pvtplan.coordinate import plan
from pvtplan.geometry import scenario_zones
from pvtplan.model import Scenario, Trajectory
from pvtplan.scenarios import grid

TARGETS_MS = {
    "pair_peak": 0.4,
    "pair_conflict": 0.4,
    "induced_region_cover": 0.8,
    "active_windows": 0.3,
}


def _scenario(n: int, sigma: float, p_eps: float, floor: bool) -> Scenario:
    sc = grid(n, sigma=sigma, p_eps=p_eps, zones="paper")
    if not floor:
        return sc
    robots = tuple(dataclasses.replace(r, at_start="present", at_goal="stay", noise="distance") for r in sc.robots)
    return dataclasses.replace(sc, robots=robots)


def _calls(n: int, sigma: float, p_eps: float, cache: risk.OccupancyCache | None, floor: bool
           ) -> tuple[list[Trajectory], dict[str, list[Callable[[], object]]]]:
    sc = _scenario(n, sigma, p_eps, floor)
    trs = plan(sc, "independent").trajectories
    zmap = scenario_zones(sc)
    rob = {r.id: r for r in sc.robots}
    mod = {r.id: risk.RobotModel.of(r) for r in sc.robots}
    out: dict[str, list[Callable[[], object]]] = {k: [] for k in TARGETS_MS}
    seen: set[tuple[str, tuple[float, float]]] = set()
    for zones in zmap.values():
        for z in zones:
            ta, tb = trs[z.a], trs[z.b]
            ra, rb = rob[z.a], rob[z.b]
            ma, mb = mod[z.a], mod[z.b]
            out["pair_peak"].append(
                lambda ta=ta, tb=tb, ra=ra, rb=rb, z=z, ma=ma, mb=mb: risk.pair_peak(
                    ta, ra.sigma, z.zone_a, tb, rb.sigma, z.zone_b, model_i=ma, model_j=mb, cache=cache
                )
            )
            out["pair_conflict"].append(
                lambda ta=ta, tb=tb, ra=ra, rb=rb, z=z, ma=ma, mb=mb: risk.pair_conflict(
                    ta, ra.sigma, z.zone_a, tb, rb.sigma, z.zone_b, p_eps, model_i=ma, model_j=mb, cache=cache
                )
            )
            for (me, mz), (ot, oz, otr) in (((rb, z.zone_b), (ra, z.zone_a, ta)), ((ra, z.zone_a), (rb, z.zone_b, tb))):
                out["induced_region_cover"].append(
                    lambda otr=otr, ot=ot, oz=oz, me=me, mz=mz: risk.induced_region_cover(
                        otr, ot.sigma, oz, mz, me.sigma, me.t_start, p_eps, cover="safe", model_i=mod[ot.id],
                        model_j=mod[me.id], length_j=me.path_length, cache=cache
                    )
                )
                if (ot.id, oz) not in seen:
                    seen.add((ot.id, oz))
                    out["active_windows"].append(
                        lambda otr=otr, ot=ot, oz=oz: risk.active_windows(otr, ot.sigma, oz, p_eps,
                                                                          model=mod[ot.id], cache=cache)
                    )
    return list(trs.values()), out


def _forget_motions(trs: list[Trajectory]) -> None:
    """Drop each trajectory's lazily built evaluator (Trajectory.motion), so
    the next call builds it as on a new trajectory."""
    for tr in trs:
        tr.__dict__.pop("_motion", None)


def _pcbs(n: int, sigmas: list[float], p_eps: float, floor: bool) -> None:
    """Whole P-CBS plans of grid(n), as the coordinator calls risk."""
    print(f"# P-CBS on grid({n}) = {2 * n} robots, zones=paper, p_eps={p_eps}, {'floor' if floor else 'paper'} robots")
    print(f"{'sigma':>5} {'time_s':>7} {'conflicts_s':>11} {'constraints_s':>13} {'nodes':>6} {'makespan':>9}")
    for sigma in sigmas:
        sc = _scenario(n, sigma, p_eps, floor)
        t = time.perf_counter()
        pl = plan(sc, "pcbs", time_limit=120)
        dt = time.perf_counter() - t
        mk = f"{pl.makespan:9.3f}" if pl.makespan is not None else f"{'-':>9}"
        print(f"{sigma:>5} {dt:>7.2f} {pl.stats.get('time_conflicts_s', 0.0):>11.2f} "
              f"{pl.stats.get('time_constraints_s', 0.0):>13.2f} {pl.stats.get('nodes_expanded', '-')!s:>6} {mk}",
              flush=True)


#: Whole-run targets: ms per pair bound, and whole-run over per-instant planning CPU time.
WHOLE_RUN_PAIR_MS = 1.0
WHOLE_RUN_RATIO = 2.0


def _whole_run(n: int, sigmas: list[float], repeat: int) -> bool:
    """Per-pair whole-run bound cost and whole-run / per-instant planning CPU time (module docstring)."""
    ok_all = True
    print(f"# whole-run bound per pair: grid({n}) = {2 * n} robots, zones=paper, planned by pcbs (p_eps 0.01), cold")
    print(f"{'sigma':>5} {'pairs':>6} {'median_ms':>10} {'p95_ms':>8} {'max_ms':>8} {'target_ms':>10} {'ok':>3}")
    for sigma in sigmas:
        sc = _scenario(n, sigma, 0.01, False)
        pl = plan(sc, "pcbs", time_limit=120)
        if not pl.solved:
            print(f"{sigma:>5} pcbs did not solve grid({n}): {pl.status}")
            ok_all = False
            continue
        trs = pl.trajectories
        rob = {r.id: r for r in sc.robots}
        mod = {r.id: risk.RobotModel.of(r) for r in sc.robots}
        calls = [
            (lambda a=a, b=b, zl=zl: risk.pair_whole_run(trs[a], rob[a].sigma, trs[b], rob[b].sigma, zl,
                                                         model_a=mod[a], model_b=mod[b]))
            for (a, b), zl in scenario_zones(sc).items() if zl
        ]
        for f in calls:
            f()
        best = [math.inf] * len(calls)
        for _ in range(repeat):
            for k, f in enumerate(calls):
                _forget_motions(list(trs.values()))
                t = time.perf_counter()
                f()
                best[k] = min(best[k], time.perf_counter() - t)
        times = sorted(best)
        med = statistics.median(times) * 1e3
        p95 = times[min(len(times) - 1, int(0.95 * len(times)))] * 1e3
        ok = med <= WHOLE_RUN_PAIR_MS
        ok_all &= ok
        print(f"{sigma:>5} {len(times):>6} {med:>10.3f} {p95:>8.3f} {times[-1] * 1e3:>8.3f} {WHOLE_RUN_PAIR_MS:>10.2f} "
              f"{'yes' if ok else 'NO':>3}", flush=True)
    print(f"# whole-run planning (p_fleet 0.01) against per-instant planning (p_eps 0.01), grid({n}) = {2 * n} robots, "
          "CPU s (time.process_time), same process")
    print(f"{'sigma':>5} {'method':>6} {'split':>8} {'inst_cpu_s':>10} {'inst_mk':>8} {'run_cpu_s':>9} {'run_mk':>8} "
          f"{'rounds':>6} {'check_cpu_s':>11} {'ratio':>6} {'target':>6} {'ok':>3}")
    for sigma in sigmas:
        base = _scenario(n, sigma, 0.01, False)
        for method in ("prior", "pcbs"):
            t = time.process_time()
            inst = plan(base, method, time_limit=120)
            t_inst = time.process_time() - t
            for split in ("adaptive", "even"):
                sc = dataclasses.replace(base, safety=dataclasses.replace(base.safety, mode="whole-run", p_fleet=0.01,
                                                                            split=split))
                t = time.process_time()
                run = plan(sc, method, time_limit=120)
                t_run = time.process_time() - t
                ratio = t_run / t_inst if t_inst > 0 else math.inf
                solved = inst.solved and run.solved
                ok = solved and ratio <= WHOLE_RUN_RATIO
                ok_all &= ok
                mk_i = f"{inst.makespan:8.2f}" if inst.makespan is not None else f"{inst.status:>8}"
                mk_r = f"{run.makespan:8.2f}" if run.makespan is not None else f"{run.status:>8}"
                print(f"{sigma:>5} {method:>6} {split:>8} {t_inst:>10.3f} {mk_i} {t_run:>9.3f} {mk_r} "
                      f"{len(run.stats.get('whole_run_rounds', [])):>6} {run.stats.get('whole_run_check_cpu_s', 0.0):>11.3f} {ratio:>6.1f} {WHOLE_RUN_RATIO:>6.1f} "
                      f"{'yes' if ok else 'NO':>3}", flush=True)
    return ok_all


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=6)
    ap.add_argument("--sigmas", default="0.1,0.5")
    ap.add_argument("--p-eps", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=15, help="timed passes over all calls (each call: the fastest)")
    ap.add_argument("--warm", action="store_true", help="all calls share one OccupancyCache")
    ap.add_argument("--pcbs", type=int, default=0, metavar="N",
                    help="also time whole P-CBS plans of grid(N) (N=10: 20 robots)")
    ap.add_argument("--floor", action="store_true",
                    help="the real floor's robots (present, stay, distance clock) instead of the paper's")
    ap.add_argument("--whole-run", type=int, default=0, metavar="N",
                    help="also the whole-run bound per pair and whole-run planning against per-instant on grid(N)")
    ap.add_argument("--whole-run-only", action="store_true", help="only the --whole-run part")
    args = ap.parse_args()
    sigmas = [float(x) for x in args.sigmas.split(",")]
    if args.whole_run_only:
        return 0 if _whole_run(args.whole_run or 6, sigmas, args.repeat) else 1
    print(f"# bench_risk  python {platform.python_version()}  {time.strftime('%Y-%m-%d')}  "
          f"grid({args.n}) zones=paper p_eps={args.p_eps} cover=safe  {'warm' if args.warm else 'cold'}"
          f"  {'floor' if args.floor else 'paper'} robots")
    print(f"{'sigma':>5} {'function':>22} {'calls':>6} {'median_ms':>10} {'p95_ms':>8} {'max_ms':>8} "
          f"{'target_ms':>10} {'ok':>3}")
    ok_all = True
    cache = risk.OccupancyCache() if args.warm else None
    groups: list[tuple[float, str, list[Trajectory], list[Callable[[], object]]]] = []
    for sigma in sigmas:
        trs, calls = _calls(args.n, sigma, args.p_eps, cache, args.floor)
        groups.extend((sigma, name, trs, fns) for name, fns in calls.items() if fns)
    for _, _, trs, fns in groups:  # warm-up (imports, first-call overheads)
        for f in fns:
            f()
    # Passes are outermost, over every group, so each call's fastest run is
    # drawn from the whole run (the machine's speed drifts over seconds).
    best = [[math.inf] * len(fns) for _, _, _, fns in groups]
    calib = math.inf
    x = np.random.default_rng(0).random(100)
    for _ in range(args.repeat):
        t = time.perf_counter()
        for _ in range(2000):
            np.maximum(x, x)
        calib = min(calib, (time.perf_counter() - t) / 2000)
        for g, (_, _, trs, fns) in enumerate(groups):
            for k, f in enumerate(fns):
                if not args.warm:
                    _forget_motions(trs)
                t = time.perf_counter()
                f()
                best[g][k] = min(best[g][k], time.perf_counter() - t)
    for g, (sigma, name, _, _) in enumerate(groups):
        times = sorted(best[g])
        med = statistics.median(times) * 1e3
        p95 = times[min(len(times) - 1, int(0.95 * len(times)))] * 1e3
        target = TARGETS_MS[name]
        ok = med <= target and p95 <= 3.0 * med
        ok_all &= ok
        print(f"{sigma:>5} {name:>22} {len(times):>6} {med:>10.3f} {p95:>8.3f} {times[-1] * 1e3:>8.3f} "
              f"{target:>10.2f} {'yes' if ok else 'NO':>3}", flush=True)
    print(f"# one small numpy call (np.maximum, 100 floats) took {calib * 1e6:.2f} us at best")
    print("# targets: median <= target_ms and p95 <= 3 x median")
    if args.pcbs:
        _pcbs(args.pcbs, sigmas, args.p_eps, args.floor)
    if args.whole_run:
        ok_all &= _whole_run(args.whole_run, sigmas, args.repeat)
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(main())
