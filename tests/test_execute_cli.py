"""pvtplan execute / replan / export, and the export library under them."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pvtplan.cli import app
from pvtplan.coordinate import plan
from pvtplan.execute import dependency_graph, export_samples
from pvtplan.geometry import points_at
from pvtplan.io import load_plan, load_scenario, save_plan, save_scenario
from pvtplan.model import Plan, Robot, Scenario
from pvtplan.scenarios import grid
from pvtplan.single import plan_motion

runner = CliRunner()
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("exec")
    sc = grid(2, sigma=0.1, zones="paper", name="g2")
    save_scenario(sc, d / "g2.yaml")
    pl = plan(sc, "pcbs")
    assert pl.solved
    save_plan(pl, d / "g2.plan.json")
    return d / "g2.yaml", d / "g2.plan.json"


def test_execute_reports_both_modes_and_writes_its_files(files: tuple[Path, Path], tmp_path: Path) -> None:
    sc_file, pl_file = files
    out = runner.invoke(app, ["execute", str(sc_file), str(pl_file), "--samples", "40", "--delay", "stop:*:*:10",
                              "--trace", str(tmp_path / "t.csv"), "--trace-runs", "3",
                              "--figure", str(tmp_path / "f.png"), "--report", str(tmp_path / "r.json")])
    assert out.exit_code == 0, out.output + out.stderr
    assert "timetable" in out.output and "supervisor" in out.output
    rows = list(csv.reader((tmp_path / "t.csv").open()))
    assert rows[0] == ["run", "t", "robot", "s", "x", "y", "heading", "v"]
    assert {r[0] for r in rows[1:]} == {"0", "1", "2"}
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG
    rep = json.loads((tmp_path / "r.json").read_text())
    modes = {r["label"]: r for r in rep["reports"]}
    assert modes["supervisor"]["collision_runs"] == 0 and modes["supervisor"]["deadlocks"] == 0
    assert len(modes["supervisor"]["makespans_s"]) == 40


def test_execute_refuses_a_bad_delay_in_one_line(files: tuple[Path, Path], tmp_path: Path) -> None:
    sc_file, pl_file = files
    out = runner.invoke(app, ["execute", str(sc_file), str(pl_file), "--delay", "stop:nobody:1:2"])
    assert out.exit_code == 2
    assert out.stderr.strip().startswith("pvtplan: error: delay 'stop:nobody:1:2': unknown robot 'nobody'")
    assert "\n" not in out.stderr.strip()


def test_execute_of_an_unsolved_plan_exits_1(files: tuple[Path, Path], tmp_path: Path) -> None:
    sc_file, _ = files
    save_plan(Plan("g2", "pcbs", "infeasible", {}, reason="no way"), tmp_path / "bad.plan.json")
    out = runner.invoke(app, ["execute", str(sc_file), str(tmp_path / "bad.plan.json")])
    assert out.exit_code == 1 and "nothing to execute" in out.stderr


def _states(pl: Plan, t: float) -> dict[str, dict[str, float]]:
    out = {}
    for rid, tr in pl.trajectories.items():
        p, v, _ = tr.at(t)
        out[rid] = {"s": float(p), "v": float(v)}
    return out


def test_replan_writes_a_plan_and_its_scenario_that_verify_accepts(files: tuple[Path, Path], tmp_path: Path) -> None:
    sc_file, pl_file = files
    pl = load_plan(pl_file)
    states = _states(pl, 6.0)
    states["h1"] = {"s": max(states["h1"]["s"] - 5.0, 0.0), "v": 0.0}
    (tmp_path / "st.json").write_text(json.dumps({"robots": states}))
    out = runner.invoke(app, ["replan", str(sc_file), str(pl_file), "--at", "6", "--states", str(tmp_path / "st.json"),
                              "-o", str(tmp_path / "new.plan.json")])
    assert out.exit_code == 0, out.output + out.stderr
    assert (tmp_path / "new.scenario.yaml").exists()
    assert "pvtplan verify" in out.output
    ver = runner.invoke(app, ["verify", str(tmp_path / "new.scenario.yaml"), str(tmp_path / "new.plan.json")])
    assert ver.exit_code == 0, ver.output + ver.stderr


@pytest.mark.parametrize("state, message", [
    ({"ghost": {"s": 1, "v": 0}}, "unknown robot 'ghost'"),
    ({"h1": {"s": 1e3, "v": 0}}, "robot 'h1': s must lie on the path"),
    ({"h1": {"s": 1, "v": -1}}, "robot 'h1': v must lie in"),
])
def test_replan_bad_states_exit_2_naming_robot_and_field(files: tuple[Path, Path], tmp_path: Path,
                                                          state: dict, message: str) -> None:
    sc_file, pl_file = files
    (tmp_path / "st.json").write_text(json.dumps({"robots": state}))
    out = runner.invoke(app, ["replan", str(sc_file), str(pl_file), "--at", "3", "--states", str(tmp_path / "st.json"),
                              "-o", str(tmp_path / "n.plan.json")])
    assert out.exit_code == 2, out.output + out.stderr
    err = out.stderr.strip()
    assert err.startswith("pvtplan: error: ") and message in err and "\n" not in err, err
    assert not (tmp_path / "n.plan.json").exists()


def test_export_csv_jsonl_and_deps(files: tuple[Path, Path], tmp_path: Path) -> None:
    sc_file, pl_file = files
    sc, pl = load_scenario(sc_file), load_plan(pl_file)
    out = runner.invoke(app, ["export", str(sc_file), str(pl_file), "--rate", "20", "-o", str(tmp_path / "s.csv"),
                              "--deps", str(tmp_path / "d.json")])
    assert out.exit_code == 0, out.output + out.stderr
    rows = list(csv.DictReader((tmp_path / "s.csv").open()))
    assert list(rows[0]) == ["t", "robot", "s", "x", "y", "heading", "v", "a"]
    for row in rows[:: max(1, len(rows) // 50)]:
        tr = pl.trajectories[row["robot"]]
        p, v, _a = tr.at(float(row["t"]))
        assert float(row["s"]) == pytest.approx(float(p), abs=1e-5)
        assert float(row["v"]) == pytest.approx(float(v), abs=1e-5)
        x, y = points_at(sc.robot(row["robot"]).path, float(row["s"]))
        assert (float(row["x"]), float(row["y"])) == pytest.approx((x, y), abs=1e-5)
    times = sorted({float(r["t"]) for r in rows})
    assert np.allclose(np.diff(times), 0.05)
    deps = json.loads((tmp_path / "d.json").read_text())
    g = dependency_graph(sc, pl)
    assert deps["format"] == "pvtplan.deps/1" and deps["scenario"] == "g2"
    assert sum(len(v) for v in deps["robots"].values()) == len(g.dependencies)
    for d in g.dependencies:
        assert any(x["zone"] == d.zone and x["wait_for"] == d.leader for x in deps["robots"][d.follower])
    out = runner.invoke(app, ["export", str(sc_file), str(pl_file), "--rate", "5", "-o", str(tmp_path / "s.jsonl")])
    assert out.exit_code == 0
    lines = [json.loads(x) for x in (tmp_path / "s.jsonl").read_text().splitlines()]
    assert set(lines[0]) == {"t", "robot", "s", "x", "y", "heading", "v", "a"}


@pytest.mark.parametrize("argv, message", [
    (["--rate", "10", "-o", "x.txt"], "export files end in .csv or .jsonl"),
    (["--rate", "0", "-o", "x.csv"], "--rate"),
    (["--rate", "5000", "-o", "x.csv"], "--rate"),
])
def test_export_refuses_bad_options(files: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                    argv: list[str], message: str) -> None:
    sc_file, pl_file = files
    monkeypatch.chdir(tmp_path)
    out = runner.invoke(app, ["export", str(sc_file), str(pl_file), *argv])
    assert out.exit_code == 2 and message in out.stderr
    assert not list(tmp_path.iterdir())


def test_samples_follow_presence_on_the_floor() -> None:
    absent = Robot("a", ((0.0, 0.0), (20.0, 0.0)), at_start="absent", at_goal="leave", t_start=2.0)
    parked = Robot("p", ((0.0, 5.0), (10.0, 5.0), (10.0, 15.0)))
    sc = Scenario((absent, parked), name="presence")
    pl = Plan("presence", "x", "solved", {
        "a": plan_motion(20.0, absent.limits, t_start=2.0),
        "p": plan_motion(20.0, parked.limits, v_goal=(0.0, 0.0)),
    })
    smp = export_samples(sc, pl, 10.0)
    ta = pl.trajectories["a"]
    a_rows = smp.exists[:, 0]
    assert not a_rows[smp.times < 2.0 - 1e-9].any() and a_rows[(smp.times >= 2.0) & (smp.times <= ta.arrival_time)].all()
    assert not a_rows[smp.times > ta.arrival_time + 1e-9].any()
    assert smp.exists[:, 1].all()  # present from the start, parked at its goal to the end
    # on the second leg the parked robot heads north
    north = smp.s[:, 1] > 10.5
    assert np.allclose(smp.heading[north, 1], math.pi / 2)
    assert np.allclose(smp.x[north, 1], 10.0)


def test_execution_figures_draw_into_given_axes_or_new_figures(files: tuple[Path, Path]) -> None:
    from pvtplan.execute import execute_plan, parse_fault
    from pvtplan.plot.common import new_figure
    from pvtplan.plot.execution import plot_execution, plot_makespans, plot_waiting

    sc, pl = load_scenario(files[0]), load_plan(files[1])
    reps = [execute_plan(sc, pl, runs=20, faults=[parse_fault("stop:*:*:5")], supervisor=s, seed=0) for s in (False, True)]
    fig = new_figure(6, 6)
    ax1, ax2 = fig.subplots(2, 1)
    assert plot_makespans(reps, ax1) is fig and plot_waiting(reps[1], ax2) is fig
    assert len(ax1.get_lines()) >= 3  # two curves and the plan's line
    curves = [ln for ln in ax1.get_lines() if len(ln.get_xdata()) > 2]
    assert len(curves) == 2  # told apart by width and dash even where they coincide
    assert curves[0].get_linewidth() > curves[1].get_linewidth()
    assert curves[0].get_linestyle() != curves[1].get_linestyle()
    both = plot_execution(reps)
    assert len(both.axes) >= 2 and both is not fig
    alone = plot_execution(reps[:1])  # no supervisor: the makespans only
    assert len(alone.axes) == 1


def test_the_demo_step_writes_its_figure_and_numbers(tmp_path: Path) -> None:
    from pvtplan.demo import FIGURES, execute_main, find_examples

    sc = load_scenario(find_examples() / "fig1.yaml")
    pl = plan(sc, "pcbs")
    assert pl.solved
    save_plan(pl, tmp_path / "fig1-pcbs.plan.json")
    execute_main(sc, tmp_path, lambda _m: None, runs=60)
    assert (tmp_path / "fig1-execute.png").read_bytes()[:8] == PNG
    timetable, supervised = json.loads((tmp_path / "fig1-execute.json").read_text())
    assert not timetable["supervisor"] and supervised["supervisor"]
    assert supervised["collision_runs"] == 0 and supervised["deadlocks"] == 0
    assert "fig1-execute.png" in {name for name, _ in FIGURES}  # so the report shows it
