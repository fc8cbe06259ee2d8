"""The main job, end to end on a reduced sweep."""

from __future__ import annotations

import csv
from pathlib import Path

from PIL import Image

from pvtplan.demo import find_examples, run_demo
from pvtplan.io import load_plan, load_scenario
from pvtplan.verify import verify_plan


def test_demo_writes_a_complete_report(tmp_path: Path) -> None:
    said: list[str] = []
    res = run_demo(tmp_path / "out", mc_samples=500, sweep_ns=(2,), sweep_sigmas=(0.1, 0.4),
                   sweep_p_eps=(0.01,), jobs=1, say=said.append)
    out = tmp_path / "out"
    page = res.report.read_text()
    assert res.report == out / "index.html"
    for name in ("fig1-prior.png", "fig1-pcbs.png", "fig1-pcbs.gif", "sweep-noise.png", "sweep-threshold.png"):
        assert (out / name).stat().st_size > 1000
        assert name in page
    with Image.open(out / "fig1-pcbs.gif") as gif:
        assert gif.n_frames > 10
    # every example is planned and its plan re-verifies from the file
    examples = sorted(find_examples().glob("*.yaml"))
    assert {r["scenario"] for r in res.rows} == {p.stem for p in examples}
    for r in res.rows:
        assert r["status"] == "solved", r
        assert r["verify"] == "ok", r
    sc = load_scenario(find_examples() / "fig1.yaml")
    assert verify_plan(sc, load_plan(out / "fig1-pcbs.plan.json")).ok
    # pcbs is no worse than prior on the paper's scenario
    mk = {r["method"]: r["makespan_s"] for r in res.rows if r["scenario"] == "fig1"}
    assert mk["pcbs"] <= mk["prior"] + 1e-9
    rows = list(csv.DictReader((out / "sweep-noise.csv").open()))
    assert len(rows) == 4 and {r["method"] for r in rows} == {"prior", "pcbs"}
    assert all(r["mc_samples"] == "1000" for r in rows if r["status"] == "solved")
    rows = list(csv.DictReader((out / "sweep-threshold.csv").open()))
    assert len(rows) == 2 and {r["p_eps"] for r in rows} == {"0.01"}
    assert len(res.sweep_rows) == 6
    assert any("sweep" in s for s in said)
