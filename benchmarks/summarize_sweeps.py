"""Summaries of the committed sweep CSVs, as quoted in docs/reproduction.md.

Regenerate the CSVs (about 3.5 minutes on 2 cores):

    for c in safe paper; do for k in noise threshold; do
      .venv/bin/pvtplan bench $k --mc 20000 --cover $c -o results/$c-cover; done; done

then run:  .venv/bin/python benchmarks/summarize_sweeps.py [results]
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

from pvtplan.experiments import read_rows
from pvtplan.simulate import wilson


def _f(x: str) -> float:
    return float(x) if x else float("nan")


def summarize(path: Path) -> None:
    rows = read_rows(path)
    swept = "sigma" if path.stem == "noise" else "p_eps"
    solved = [r for r in rows if r["status"] == "solved"]
    print(f"## {path.parent.name}/{path.name}: {len(rows)} instances, {len(solved)} solved")
    for r in rows:
        if r["status"] != "solved":
            print(f"   unsolved: n={r['n']} {swept}={r[swept]} {r['method']}: {r['status']}")
    over = [r for r in solved if _f(r["analytic_worst"]) > _f(r["p_eps"]) * (1 + 1e-6)]
    worst = max(solved, key=lambda r: _f(r["analytic_worst"]) / _f(r["p_eps"]))
    print(f"   analytic per-instant peak above p_eps: {len(over)} of {len(solved)}; "
          f"largest peak / p_eps = {_f(worst['analytic_worst']) / _f(worst['p_eps']):.4f} "
          f"(n={worst['n']} {swept}={worst[swept]} {worst['method']})")
    for r in over:
        print(f"      n={r['n']} {swept}={r[swept]} {r['method']}: {_f(r['analytic_worst']):.4g} "
              f"(p_eps {r['p_eps']})")
    with_mc = [r for r in solved if r["mc_at_analytic_peak"]]
    if with_mc:
        inside = sum(_f(r["mc_at_analytic_peak_ci_lo"]) <= _f(r["analytic_worst"])
                     <= _f(r["mc_at_analytic_peak_ci_hi"]) for r in with_mc)
        viol = sum(r["mc_violation"] == "true" for r in with_mc)
        fleet = max(with_mc, key=lambda r: _f(r["mc_fleet_p_any"]))
        print(f"   Monte Carlo ({with_mc[0]['mc_samples']} samples): analytic peak inside the 95% interval "
              f"of the frequency at that instant in {inside} of {len(with_mc)}; violations flagged: {viol}; "
              f"largest fleet P(any conflict during the run) = {_f(fleet['mc_fleet_p_any']):.3g} "
              f"(n={fleet['n']} {swept}={fleet[swept]} {fleet['method']})")
        bounded = [r for r in with_mc if r.get("whole_run_bound")]
        if bounded:  # the certified whole-run bound beside the simulated frequency (CSVs from 2026-12-16 on)
            below = sum(_f(r["whole_run_bound"]) + 1e-12 < _f(r["mc_fleet_p_any"]) for r in bounded)
            below_ci = sum(_f(r["whole_run_bound"]) + 1e-12 < wilson(round(_f(r["mc_fleet_p_any"]) * int(r["mc_samples"])),
                                                                    int(r["mc_samples"]))[0] for r in bounded)
            ratios = [_f(r["whole_run_bound"]) / _f(r["mc_fleet_p_any"]) for r in bounded
                      if _f(r["mc_fleet_p_any"]) * _f(r["mc_samples"]) >= 30]
            span = f"{min(ratios):.2f}-{max(ratios):.2f}" if ratios else "-"
            print(f"   certified whole-run bound: below the simulated fleet frequency in {below} of {len(bounded)} "
                  f"(below its 95% interval in {below_ci}); bound / simulated {span} where >= 30 runs conflicted")
    by: dict[tuple[str, str], dict[str, dict[str, str]]] = defaultdict(dict)
    for r in rows:
        by[(r["n"], r[swept])][r["method"]] = r
    both = [(k, m) for k, m in by.items() if all(m.get(x, {}).get("status") == "solved" for x in ("prior", "pcbs"))]
    better = sum(_f(m["pcbs"]["makespan"]) < _f(m["prior"]["makespan"]) - 1e-9 for _, m in both)
    equal = sum(abs(_f(m["pcbs"]["makespan"]) - _f(m["prior"]["makespan"])) <= 1e-9 for _, m in both)
    slower = sum(_f(m["pcbs"]["compute_time_s"]) > _f(m["prior"]["compute_time_s"]) for _, m in both)
    print(f"   both solved: {len(both)}; pcbs makespan lower in {better}, equal in {equal}, "
          f"higher in {len(both) - better - equal}; pcbs slower in {slower}")
    print(f"   makespan (s) by n and {swept}:")
    ns = sorted({r["n"] for r in rows}, key=int)
    xs = sorted({r[swept] for r in rows}, key=float)
    print("      " + f"{'n':>2} {'method':>6} " + " ".join(f"{x:>7}" for x in xs))
    for n in ns:
        for method in ("prior", "pcbs"):
            cells = []
            for x in xs:
                r = by[(n, x)].get(method)
                cells.append(f"{_f(r['makespan']):7.2f}" if r and r["status"] == "solved"
                             else f"{(r or {}).get('status', '-')[:7]:>7}")
            print("      " + f"{n:>2} {method:>6} " + " ".join(cells))
    print()


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results")
    for path in sorted(root.glob("*/*.csv")):
        summarize(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
