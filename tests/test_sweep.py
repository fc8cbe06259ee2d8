"""Sweeps end to end: CSV rows, local vs Dask, resume, and the Fig. 7/8 figure."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

from pvtplan.errors import InvalidInput
from pvtplan.experiments import COLUMNS, TIMING_COLUMNS, Instance, noise_sweep, read_rows, run_sweep
from pvtplan.io import save_figure
from pvtplan.plot import SweepFigure, plot_sweep

DPI = 110  # plot.common.DPI
PANEL_W, PANEL_H = 5.0, 3.8  # plot.sweeps._SWEEP_PANEL_W, _SWEEP_PANEL_H: inches per panel

# n = 2 (4 robots), two noise levels, both methods: 4 instances, about a second each
INSTANCES = noise_sweep(ns=[2], sigmas=[0.1, 0.3], methods=("prior", "pcbs"), time_limit=30.0, mc=200)


def comparable(rows: list[dict[str, Any]]) -> list[dict[str, str]]:
    """Rows as the CSV holds them, minus what measures the machine rather than the plan."""
    return [{k: str(v) for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def png_size(path: Path) -> tuple[int, int]:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        return im.size


def draw(rows: list[dict[str, Any]], swept: str, path: Path, title: str | None = None) -> SweepFigure:
    """The sweep figure, saved to ``path``."""
    drawn = plot_sweep(rows, swept, title=title)
    save_figure(drawn.figure, path)
    return drawn


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]]]:
    path = tmp_path_factory.mktemp("sweep") / "noise.csv"
    rows = run_sweep(INSTANCES, path, jobs=2)
    return path, rows


def test_tiny_sweep_rows(local: tuple[Path, list[dict[str, Any]]]) -> None:
    path, fresh = local
    with path.open(newline="") as fh:
        header = next(csv.reader(fh))
    assert header == list(COLUMNS)
    rows = read_rows(path)
    assert len(rows) == len(fresh) == 4
    # written in instance order, whatever order the workers finished in
    assert [(r["sigma"], r["method"]) for r in rows] == [("0.1", "prior"), ("0.1", "pcbs"),
                                                         ("0.3", "prior"), ("0.3", "pcbs")]
    # run_sweep returns rows as they finished; the CSV holds them in instance order
    order = {(r["sigma"], r["method"]): k for k, r in enumerate(rows)}
    assert comparable(rows) == sorted(comparable(fresh), key=lambda r: order[(r["sigma"], r["method"])])
    for r in rows:
        assert r["status"] == "solved", r
        assert r["n"] == "2" and r["robots"] == "4" and r["p_eps"] == "0.01"
        makespan = float(r["makespan"])
        assert 70 / 3 < makespan < 40, r  # 70 m at <= 3 m/s, plus some waiting
        assert float(r["compute_time_s"]) >= 0
        assert 0 <= float(r["analytic_worst"]) <= 0.01  # the plan keeps its bound
        assert r["mc_samples"] == "200"
        assert 0 <= float(r["mc_worst_freq"]) <= float(r["mc_worst_ci_hi"]) <= 1
    by = {(r["sigma"], r["method"]): float(r["makespan"]) for r in rows}
    for sigma in ("0.1", "0.3"):
        assert by[(sigma, "pcbs")] <= by[(sigma, "prior")] + 1e-6, "P-CBS is optimal, PRIOR is not"
    assert by[("0.1", "pcbs")] <= by[("0.3", "pcbs")] + 1e-6, "more noise never shortens the plan"


def test_tiny_sweep_figure(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    path, fresh = local
    rows = read_rows(path)
    drawn = draw(rows, "sigma", tmp_path / "noise.png")
    assert drawn.panels == 3 and drawn.series == 2  # Monte Carlo columns give panel (c)
    assert drawn.infeasible == drawn.limit == 0
    assert png_size(tmp_path / "noise.png") == (round(3 * PANEL_W * DPI), round(PANEL_H * DPI))

    without_mc = [{k: ("" if k.startswith("mc_") else v) for k, v in r.items()} for r in rows]
    assert draw(without_mc, "sigma", tmp_path / "plain.png").panels == 2
    assert png_size(tmp_path / "plain.png") == (round(2 * PANEL_W * DPI), round(PANEL_H * DPI))

    # strings from the CSV and numbers from a fresh run draw the same figure
    draw(fresh, "sigma", tmp_path / "fresh.png")
    assert (tmp_path / "fresh.png").read_bytes() == (tmp_path / "noise.png").read_bytes()


def test_dask_gives_the_same_rows(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    path, _ = local
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        rows = run_sweep(INSTANCES, tmp_path / "dask.csv", executor="dask", scheduler=client)
    assert len(rows) == 4
    assert comparable(read_rows(tmp_path / "dask.csv")) == comparable(read_rows(path))


class Interrupt(Exception):
    pass


def test_interrupted_then_resumed_equals_uninterrupted(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    path, _ = local
    target = tmp_path / "noise.csv"

    def stop_after_two(done: int, total: int, row: dict[str, Any] | None) -> None:
        if done == 2:
            raise Interrupt  # as Ctrl-C would, between two instances

    with pytest.raises(Interrupt):
        run_sweep(INSTANCES, target, jobs=1, progress=stop_after_two)
    kept = read_rows(target)
    assert len(kept) == 2, "rows are written as they finish"

    calls: list[tuple[int, int, bool]] = []
    rows = run_sweep(INSTANCES, target, jobs=1, resume=True,
                     progress=lambda d, t, r: calls.append((d, t, r is not None)))
    assert calls[0] == (2, 4, False), "the first call reports the rows kept"
    assert sum(computed for _, _, computed in calls) == 2, "only the two missing instances ran"
    assert len(rows) == 4
    assert comparable(read_rows(target)) == comparable(read_rows(path))
    assert comparable(read_rows(target)[:2]) == comparable(kept)


def test_resume_keeps_rows_of_other_instances(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    path, _ = local
    target = tmp_path / "noise.csv"
    target.write_bytes(path.read_bytes())
    subset: list[Instance] = INSTANCES[:1]
    calls: list[int] = []
    rows = run_sweep(subset, target, resume=True, progress=lambda d, t, r: calls.append(d))
    assert calls == [1] and len(rows) == 1
    # the other settings' rows stay in the file: a resumed run with other
    # options adds to it instead of erasing earlier work
    assert comparable(read_rows(target)) == comparable(read_rows(path))
    other = [Instance(i.n, i.sigma, i.p_eps, i.method, i.zones, "tight", i.time_limit, i.mc) for i in subset]
    rows = run_sweep(other, target, resume=True)
    assert len(rows) == 1 and rows[0]["cover"] == "tight"
    assert len(read_rows(target)) == len(INSTANCES) + 1


def unsolved(row: dict[str, str], status: str, **changes: str) -> dict[str, str]:
    out = {**{k: ("" if k.startswith("mc_") else v) for k, v in row.items()},
           "status": status, "makespan": "", "sum_of_arrival_times": "", "analytic_worst": "",
           "reason": f"{status} (test)"}
    out.update(changes)
    return out


def test_unsolved_points_are_marked(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    path, _ = local
    rows = read_rows(path)
    bad = [unsolved(rows[0], "infeasible", n="4", robots="8"),
           unsolved(rows[1], "limit", n="4", robots="8", compute_time_s="30.0"),
           unsolved(rows[3], "infeasible", n="4", robots="8")]
    plain = draw(rows, "sigma", tmp_path / "ok.png")
    drawn = draw(rows + bad, "sigma", tmp_path / "marked.png")
    assert (drawn.infeasible, drawn.limit) == (2, 1)
    assert drawn.series == plain.series + 2  # n = 4 gets its series even without a makespan
    assert png_size(tmp_path / "marked.png") == png_size(tmp_path / "ok.png")
    assert (tmp_path / "marked.png").read_bytes() != (tmp_path / "ok.png").read_bytes()

    # nothing solved at all still draws (every point a marker)
    nothing = draw(bad, "sigma", tmp_path / "none.png")
    assert (nothing.panels, nothing.infeasible, nothing.limit) == (2, 2, 1)
    png_size(tmp_path / "none.png")


def test_threshold_figure_has_log_x_and_the_diagonal(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    path, _ = local
    rows = [{**r, "p_eps": p, "sigma": "0.3"} for r, p in zip(read_rows(path), ("0.001", "0.001", "0.1", "0.1"))]
    drawn = draw(rows, "p_eps", tmp_path / "threshold.png", title="threshold")
    assert drawn.panels == 3 and drawn.series == 2
    png_size(tmp_path / "threshold.png")
    axes = drawn.figure.axes
    assert [ax.get_xscale() for ax in axes] == ["log"] * 3
    assert drawn.figure.get_suptitle() == "threshold"
    diagonal = [ln for ln in axes[2].get_lines() if list(ln.get_xdata()) == list(ln.get_ydata())]
    assert [list(ln.get_xdata()) for ln in diagonal] == [[0.001, 0.1]], "p = p_eps in panel (c)"


def test_plot_sweep_bad_input() -> None:
    with pytest.raises(InvalidInput, match="swept"):
        plot_sweep([{"n": 2, "sigma": 0.1}], "speed")
    with pytest.raises(InvalidInput, match="no sweep rows"):
        plot_sweep([], "sigma")
    with pytest.raises(InvalidInput, match="row 0"):
        plot_sweep([{"n": "two", "sigma": "0.1"}], "sigma")
