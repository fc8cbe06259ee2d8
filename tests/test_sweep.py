"""Sweeps end to end: CSV rows, local vs Dask, resume, and the Fig. 7/8 figure."""

from __future__ import annotations

import csv
import dataclasses
import logging
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

import pvtplan
from pvtplan.errors import InvalidInput
from pvtplan.experiments import (COLUMNS, TIMING_COLUMNS, Instance, finished_rows, noise_sweep, read_rows,
                                 run_sweep)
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


# ---------------------------------------------------------------- resume trusts only whole rows of the same settings


def test_resume_refuses_a_csv_without_the_key_columns(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    path, _ = local
    target = tmp_path / "noise.csv"
    rows = read_rows(path)
    header = [c for c in COLUMNS if c != "n"]
    target.write_text(",".join(header) + "\n" + "".join(",".join(r[c] for c in header) + "\n" for r in rows))
    before = target.read_bytes()
    with pytest.raises(InvalidInput, match=r"cannot resume: the header lacks the column n \("):
        run_sweep(INSTANCES, target, resume=True)
    assert target.read_bytes() == before, "a refused resume leaves the file alone"


def test_resume_drops_truncated_and_malformed_rows(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path,
                                                   caplog: pytest.LogCaptureFixture) -> None:
    path, _ = local
    full = path.read_text()
    lines = full.splitlines(keepends=True)
    target = tmp_path / "noise.csv"
    # row 2 edited into nonsense, the last row cut in the middle of its line
    bad = lines[2].replace(",solved,", ",solvd,")
    target.write_text(lines[0] + lines[1] + bad + lines[3] + lines[4][: len(lines[4]) // 2])
    assert finished_rows(target) == read_rows(path)[0:1] + read_rows(path)[2:3]
    assert "dropped 2 malformed, truncated or repeated rows" in caplog.text

    ran: list[dict[str, Any]] = []
    rows = run_sweep(INSTANCES, target, resume=True, progress=lambda d, t, r: ran.append(r) if r else None)
    assert [(r["sigma"], r["method"]) for r in ran] == [("0.1", "pcbs"), ("0.3", "pcbs")], "the dropped rows ran again"
    assert len(rows) == 4
    assert comparable(read_rows(target)) == comparable(read_rows(path))


def test_truncated_last_field_is_not_a_finished_row(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    """A row cut after its last comma still has every field: only the missing line end shows the cut."""
    path, _ = local
    text = path.read_text()
    target = tmp_path / "noise.csv"
    target.write_text(text[:-1])  # the last row loses only its newline (its reason is empty)
    assert finished_rows(target) == read_rows(path)[:-1]
    target.write_text(text)
    assert finished_rows(target) == read_rows(path)
    target.write_text(text + text.splitlines(keepends=True)[1])  # a repeated row
    assert finished_rows(target) == read_rows(path)


@pytest.mark.parametrize("change", [{"mc": 0}, {"time_limit": 5.0}, {"seed": 1}])
def test_resume_matches_every_setting(local: tuple[Path, list[dict[str, Any]]], tmp_path: Path,
                                      change: dict[str, Any]) -> None:
    path, _ = local
    target = tmp_path / "noise.csv"
    target.write_bytes(path.read_bytes())
    other = [dataclasses.replace(i, **change) for i in INSTANCES[:1]]
    ran: list[int] = []
    rows = run_sweep(other, target, resume=True, progress=lambda d, t, r: ran.append(d) if r else None)
    assert ran == [1], "a row of other settings is not this instance's row"
    key = next(iter(change))
    column = {"time_limit": "time_limit_s"}.get(key, key)
    assert rows[0][column] in (change[key], f"{change[key]:g}")
    assert len(read_rows(target)) == len(INSTANCES) + 1, "the other settings' rows are kept"


@pytest.mark.parametrize("content", [b"\xff\xfe\x00binary", b"n,sigma\n\"unterminated\n"])
def test_resume_of_a_file_that_is_not_a_sweep(tmp_path: Path, content: bytes) -> None:
    target = tmp_path / "noise.csv"
    target.write_bytes(content)
    with pytest.raises(InvalidInput, match="cannot resume"):
        run_sweep(INSTANCES[:1], target, resume=True)
    assert target.read_bytes() == content


# ---------------------------------------------------------------- stopping keeps every finished row


def test_an_exception_in_a_parallel_sweep_keeps_the_finished_rows(tmp_path: Path) -> None:
    instances = noise_sweep(ns=[1], sigmas=[0.1, 0.2, 0.3], methods=("prior", "pcbs"), time_limit=30.0)
    target = tmp_path / "noise.csv"

    def stop_after_three(done: int, total: int, row: dict[str, Any] | None) -> None:
        if done == 3:
            raise Interrupt

    began = time.monotonic()
    with pytest.raises(Interrupt):
        run_sweep(instances, target, jobs=2, progress=stop_after_three)
    assert time.monotonic() - began < 60
    kept = read_rows(target)
    assert len(kept) >= 3, "every row that finished is in the file, collected or not"
    assert all(r["status"] == "solved" for r in kept)


# ---------------------------------------------------------------- dask: versions and waiting


def test_dask_refuses_a_worker_of_another_version(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        client.run(lambda: setattr(__import__("pvtplan"), "__version__", "0.0.0-other"))
        with pytest.raises(InvalidInput, match=r"dask worker .* runs pvtplan 0.0.0-other, this client pvtplan "):
            run_sweep(INSTANCES[:1], tmp_path / "dask.csv", executor="dask", scheduler=client)
    assert read_rows(tmp_path / "dask.csv") == []


def test_dask_task_checks_the_version_where_it_runs() -> None:
    """A worker that joins after the first check still refuses to run for another client version."""
    from pvtplan.experiments import _WORKER_ERROR, _checked_task

    answer = _checked_task("9.9.9")(INSTANCES[0])
    assert answer == {_WORKER_ERROR: f"a dask worker runs pvtplan {pvtplan.__version__}, this client pvtplan 9.9.9"}


def test_dask_without_workers_says_it_waits(tmp_path: Path, caplog: pytest.LogCaptureFixture,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    distributed = pytest.importorskip("distributed")
    import pvtplan.experiments as experiments

    monkeypatch.setattr(experiments, "_WAIT_REPORT_S", 0.5)
    with distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        result: list[Any] = []
        runner = threading.Thread(target=lambda: result.append(
            run_sweep(INSTANCES[:1], tmp_path / "dask.csv", executor="dask", scheduler=client)))
        with caplog.at_level(logging.WARNING, logger="pvtplan.experiments"):
            runner.start()
            deadline = time.monotonic() + 30
            while "no dask worker is connected" not in caplog.text and time.monotonic() < deadline:
                time.sleep(0.1)
            assert "waiting for one" in caplog.text, "the sweep says it waits"
            assert runner.is_alive() and not result
            cluster.scale(1)  # a worker comes: the sweep goes on
            runner.join(timeout=120)
    assert not runner.is_alive()
    assert [r["status"] for r in result[0]] == ["solved"]
