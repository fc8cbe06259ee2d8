"""The main job: plan the paper's 8-robot scenario both ways, check the plans,
draw them, run a small sweep, and write a report (``index.html``).

Nothing here prints; progress goes through a callback so the CLI can show it.
"""

from __future__ import annotations

import html
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .model import Plan


log = logging.getLogger(__name__)

Say = Callable[[str], None]


def find_examples(start: Path | None = None) -> Path:
    """``examples/`` under the working directory, else beside the source tree."""
    candidates = []
    if start is not None:
        candidates.append(start)
    candidates.append(Path.cwd() / "examples")
    candidates.append(Path(__file__).resolve().parents[2] / "examples")
    for c in candidates:
        if (c / "fig1.yaml").exists():
            return c
    raise FileNotFoundError("no examples/ folder with fig1.yaml found (looked in: "
                            + ", ".join(str(c) for c in candidates) + ")")


@dataclass
class DemoResult:
    out_dir: Path
    report: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    sweep_rows: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0


def _fmt(x: Any, nd: int = 3) -> str:
    if isinstance(x, float):
        return f"{x:.{nd}g}" if abs(x) < 1e-2 and x != 0 else f"{x:.{nd}f}"
    return str(x)


def _table(rows: Sequence[dict[str, Any]], cols: Sequence[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c, '')))}</td>" for c in cols) + "</tr>"
        for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def run_demo(
    out_dir: str | Path = "pvtplan-demo",
    examples: str | Path | None = None,
    *,
    mc_samples: int = 4000,
    sweep_ns: Sequence[int] = (2, 4),
    sweep_sigmas: Sequence[float] = (0.1, 0.3, 0.5),
    sweep_p_eps: Sequence[float] = (1e-3, 1e-2, 1e-1),
    jobs: int = 2,
    say: Say | None = None,
) -> DemoResult:
    """Run the whole demo into ``out_dir``; returns where the report is."""
    from . import plot
    from .coordinate import plan
    from .experiments import noise_sweep, run_sweep, threshold_sweep
    from .io import atomic_write_text, load_scenario, save_plan
    from .simulate import simulate
    from .verify import verify_plan

    t_begin = time.perf_counter()
    note: Say = say or (lambda _msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ex_dir = find_examples(Path(examples) if examples else None)
    result = DemoResult(out, out / "index.html")

    fig1 = load_scenario(ex_dir / "fig1.yaml")
    plans: dict[str, Plan] = {}
    for method in ("prior", "pcbs"):
        note(f"fig1: planning {len(fig1.robots)} robots with {method}")
        p = plans[method] = plan(fig1, method)
        save_plan(p, out / f"fig1-{method}.plan.json")
        row: dict[str, Any] = {
            "scenario": "fig1", "method": method, "status": p.status,
            "makespan_s": p.makespan, "sum_of_arrivals_s": p.sum_of_arrival_times,
            "compute_s": p.compute_time_s, "nodes": p.stats.get("nodes_expanded", "-"),
        }
        if p.solved:
            rep = verify_plan(fig1, p)
            row["verify"] = "ok" if rep.ok else f"{len(rep.violations)} violations"
            note(f"fig1/{method}: Monte Carlo, {mc_samples} samples")
            mc = simulate(fig1, p, samples=mc_samples, seed=0)
            atomic_write_text(out / f"fig1-{method}.mc.json", json.dumps(mc.to_dict(), indent=2))
            worst = max(mc.pairs, key=lambda r: r.peak_freq, default=None)
            row["mc_worst_freq"] = worst.peak_freq if worst else 0.0
            row["mc_worst_ci_hi"] = worst.ci_hi if worst else 0.0
            row["analytic_worst"] = max((r.analytic_peak for r in mc.pairs), default=0.0)
            row["mc_fleet_p_any"] = mc.fleet_p_any
            note(f"fig1/{method}: path-time figure")
            plot.plot_plan(fig1, p, out / f"fig1-{method}.png", regions=plot.induced_regions(fig1, p), raw=True)
        result.rows.append(row)
    if plans["pcbs"].solved:
        note("fig1/pcbs: animation")
        plot.animate_plan(fig1, plans["pcbs"], out / "fig1-pcbs.gif")

    others = sorted(p for p in ex_dir.glob("*.yaml") if p.name != "fig1.yaml")
    for path in others:
        sc = load_scenario(path)
        note(f"{path.stem}: planning {len(sc.robots)} robot(s) with pcbs")
        p = plan(sc, "pcbs")
        save_plan(p, out / f"{path.stem}-pcbs.plan.json")
        row = {"scenario": path.stem, "method": "pcbs", "status": p.status,
               "makespan_s": p.makespan, "sum_of_arrivals_s": p.sum_of_arrival_times,
               "compute_s": p.compute_time_s, "nodes": p.stats.get("nodes_expanded", "-")}
        if p.solved:
            rep = verify_plan(sc, p)
            row["verify"] = "ok" if rep.ok else f"{len(rep.violations)} violations"
            plot.plot_plan(sc, p, out / f"{path.stem}-pcbs.png", regions=plot.induced_regions(sc, p), raw=True)
        result.rows.append(row)

    mc_sweep = max(1000, mc_samples // 2)
    sweeps = [
        ("noise", "sigma", noise_sweep(ns=sweep_ns, sigmas=sweep_sigmas, mc=mc_sweep, time_limit=30.0),
         f"sigma in {list(sweep_sigmas)}", "makespan and compute time against sigma (p_eps = 0.01)"),
        ("threshold", "p_eps", threshold_sweep(ns=sweep_ns, p_epss=sweep_p_eps, mc=mc_sweep, time_limit=30.0),
         f"p_eps in {list(sweep_p_eps)}", "makespan and compute time against p_eps (sigma = 0.3)"),
    ]
    for kind, swept, inst, what, title in sweeps:
        note(f"sweep {kind}: n in {list(sweep_ns)}, {what}, both methods, {jobs} jobs")

        def progress(done: int, total: int, row: dict[str, Any] | None, kind: str = kind) -> None:
            if row is not None:
                note(f"sweep {kind}: {done}/{total} instances")

        rows = run_sweep(inst, out / f"sweep-{kind}.csv", jobs=jobs, progress=progress)
        result.sweep_rows.extend(rows)
        plot.plot_sweep(rows, swept, out / f"sweep-{kind}.png", title=title)

    result.seconds = time.perf_counter() - t_begin
    cols = ["scenario", "method", "status", "makespan_s", "sum_of_arrivals_s", "compute_s", "nodes",
            "verify", "analytic_worst", "mc_worst_freq", "mc_worst_ci_hi", "mc_fleet_p_any"]
    sweep_cols = ["n", "robots", "sigma", "p_eps", "method", "status", "makespan", "compute_time_s",
                  "nodes", "analytic_worst", "mc_at_analytic_peak", "mc_p_any", "mc_fleet_p_any"]
    imgs = []
    for name, cap in [("fig1-prior.png", "fig1, prioritized: each robot's path-time plane"),
                      ("fig1-pcbs.png", "fig1, P-CBS: each robot's path-time plane"),
                      ("fig1-pcbs.gif", "fig1, P-CBS: the robots crossing (band: +-2 sigma)"),
                      ("sweep-noise.png", "small noise sweep (paper Fig. 7 layout)"),
                      ("sweep-threshold.png", "small threshold sweep (paper Fig. 8 layout)")]:
        if (out / name).exists():
            imgs.append(f"<figure><img src='{name}' alt='{html.escape(cap)}'><figcaption>"
                        f"{html.escape(cap)}</figcaption></figure>")
    for path in others:
        name = f"{path.stem}-pcbs.png"
        if (out / name).exists():
            imgs.append(f"<figure><img src='{name}' alt='{path.stem}'><figcaption>{path.stem}, P-CBS"
                        "</figcaption></figure>")
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>pvtplan demo</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse;margin:1em 0;font-size:90%}}td,th{{border:1px solid #ccc;padding:3px 7px;text-align:right}}
img{{max-width:100%;border:1px solid #eee}}figure{{margin:1.5em 0}}</style></head><body>
<h1>pvtplan demo</h1>
<p>The paper's 8-robot crossing (<code>examples/fig1.yaml</code>: sigma = 0.1, p_eps = 0.01) planned by
prioritized planning and P-CBS, each plan re-checked by <code>verify</code> (analytic pairwise bound) and by a
Monte Carlo run of {mc_samples} executions; then the other examples and a small sweep.
Made in {result.seconds:.0f} s.</p>
<h2>Plans</h2>{_table(result.rows, cols)}
<p><i>analytic_worst</i>: the largest per-instant conflict probability of any pair, computed from the plan;
<i>mc_worst_freq</i> / <i>mc_worst_ci_hi</i>: the largest per-instant conflict frequency seen in the
simulation and the upper end of its 95% interval; <i>mc_fleet_p_any</i>: how often any pair conflicted at
any time during the whole motion (a different, larger quantity than the per-instant bound).</p>
<h2>Sweep</h2>{_table(result.sweep_rows, sweep_cols)}
<p><i>analytic_worst</i> must not exceed <i>p_eps</i>; <i>mc_at_analytic_peak</i> is the simulated
frequency at the instant of that peak (it should agree within sampling error); <i>mc_fleet_p_any</i> is the
whole-run probability that any pair conflicts, which the per-instant bound does not limit.
Raw rows: <a href="sweep-noise.csv">sweep-noise.csv</a>, <a href="sweep-threshold.csv">sweep-threshold.csv</a>.
Full sweeps: <code>pvtplan bench noise</code> and <code>pvtplan bench threshold</code>.</p>
<h2>Figures</h2>{''.join(imgs)}
</body></html>
"""
    atomic_write_text(result.report, page)
    return result
