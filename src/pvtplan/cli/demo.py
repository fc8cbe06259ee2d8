"""``pvtplan demo``: the main job, with its progress and results in the terminal."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated


from . import base
from .base import OutputDir, app, console, handle_errors, path_option

DEMO_DIR = "pvtplan-demo"


@app.command("demo")
@handle_errors
def demo_cmd(
    out_dir: Annotated[Path, path_option("-o", "--output", help="Directory for plans, figures and the report."),
                       OutputDir()] = Path(DEMO_DIR),
) -> None:
    """Run the main demo and write a report into ./pvtplan-demo/.

    Plans the paper's 8-robot scenario (examples/fig1.yaml) with both
    methods, verifies and simulates the plans, draws and animates them, runs
    small noise and threshold sweeps, and writes index.html.
    """
    import time

    from rich.markup import escape

    from .. import demo
    from .render import rows_table

    out = console()
    began = time.perf_counter()

    def say(message: str) -> None:
        out.print(f"[dim]{time.perf_counter() - began:6.1f} s[/]  {escape(message)}", soft_wrap=True)

    # what an interrupt keeps: the demo writes its files one by one as it goes
    base.current_run().kept = f"the files written so far are in {out_dir}"
    result = demo.run_demo(out_dir=str(out_dir), say=say)
    if result.rows:
        out.print(rows_table("pvtplan demo", result.rows))
        if any("mc_worst_freq" in row for row in result.rows):
            out.print("[dim]analytic worst p: the largest per-instant conflict probability of any pair, from "
                      "the plan; MC max freq: the largest simulated frequency over all instants, a maximum "
                      "of many noisy estimates and so biased upwards (the report explains)[/]")
    out.print(f"report: {escape(str(result.report))}")
