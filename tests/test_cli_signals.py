"""Signals and time limits end every command promptly, say what was kept, and
leave no process behind (issue 12, items 7, 8, 9, 18).

The commands run in real subprocesses, in their own session, so that a
signal to the group is what Ctrl-C in a terminal sends. Slow steps are
replaced by patched functions (a sleep, a busy loop) inside the subprocess:
what is tested is the command's handling of the signal, not how long the
planner takes on some scenario.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from pvtplan.cli import app
from pvtplan.experiments import read_rows

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="reads /proc and uses process groups")

runner = CliRunner()

ONE_ROBOT = "version: 1\nname: lane\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n    at_goal: leave\n"
CROSS = ("version: 1\nname: cross\ndefaults: {sigma: 0.1}\nrobots:\n"
         "  - {id: a, path: [[0, 0], [40, 0]]}\n  - {id: b, path: [[20, -20], [20, 20]]}\n")


def children(pid: int) -> list[int]:
    """The direct children of ``pid``, from /proc (no psutil)."""
    out: list[int] = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                out += [int(x) for x in fh.read().split()]
    except FileNotFoundError:
        pass
    return out


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie has exited; it only waits for its parent to reap it
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def wait_for(condition: Any, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def start(patch: str, argv: list[str], cwd: Path) -> subprocess.Popen[str]:
    """``pvtplan argv`` in a new session, after running ``patch`` (Python) in the same process."""
    code = "import sys, time, pathlib\n" + textwrap.dedent(patch) + (
        f"\nsys.argv = ['pvtplan', *{argv!r}]\nfrom pvtplan.cli import main\nmain()\n")
    return subprocess.Popen([sys.executable, "-c", code], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def stop(proc: subprocess.Popen[str], sig: int, group: bool) -> tuple[int, str, float]:
    """Send ``sig`` (to the group, as a terminal's Ctrl-C does, or to the process alone); the exit
    code, stderr and the seconds the process took to end."""
    began = time.monotonic()
    if group:
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise AssertionError("the command did not end within 30 s of the signal") from None
    return proc.returncode, err, time.monotonic() - began


def assert_no_traceback(err: str) -> None:
    assert "Traceback" not in err and 'File "' not in err, err


# ---------------------------------------------------------------- plan and simulate

SLOW = """
import pvtplan.{module} as target
def slow(*args, **kwargs):
    pathlib.Path("started").touch()
    time.sleep(120)
target.{name} = slow
"""


@pytest.mark.parametrize("sig, group, code", [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143)],
                         ids=["ctrl-c", "sigterm"])
@pytest.mark.parametrize("command", ["plan", "simulate"])
def test_plan_and_simulate_stop_on_a_signal(tmp_path: Path, command: str, sig: int, group: bool, code: int) -> None:
    (tmp_path / "s.yaml").write_text(CROSS)
    if command == "plan":
        patch, argv = SLOW.format(module="coordinate", name="plan"), ["plan", "s.yaml", "-o", "out.json"]
    else:
        assert runner.invoke(app, ["plan", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "p.json")]).exit_code == 0
        patch, argv = SLOW.format(module="simulate", name="simulate"), ["simulate", "s.yaml", "p.json"]
    proc = start(patch, argv, tmp_path)
    wait_for(lambda: (tmp_path / "started").exists() or proc.poll() is not None, 60, "the slow step")
    rc, err, took = stop(proc, sig, group)
    assert rc == code, err
    assert took < 2.0
    assert err.strip().splitlines()[-1] == "pvtplan: interrupted; nothing written", err
    assert_no_traceback(err)
    assert not (tmp_path / "out.json").exists()


# an anytime search (LNS) has reported a valid plan, then the user stops it
BEST_SO_FAR = """
import pvtplan.coordinate as target
from pvtplan.coordinate.search import Progress
real = target.plan
def slow(scenario, method, **kw):
    target.plan = real  # whole-run mode plans its rounds through coordinate.plan
    got = real(scenario, "pcbs")
    kw["progress"](Progress("lns", "improving", 3.0, 5, None, (got.makespan, got.sum_of_arrival_times), 0,
                            dict(got.trajectories)))
    pathlib.Path("started").touch()
    time.sleep(120)
target.plan = slow
"""


@pytest.mark.parametrize("sig, group, code", [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143)],
                         ids=["ctrl-c", "sigterm"])
@pytest.mark.parametrize("mode", ["per-instant", "whole-run"])
def test_a_stopped_plan_keeps_the_best_valid_plan_found(tmp_path: Path, sig: int, group: bool, code: int,
                                                        mode: str) -> None:
    (tmp_path / "s.yaml").write_text(CROSS)
    argv = ["plan", "s.yaml", "-o", "out.json", "--mode", mode] + (["--p-fleet", "0.05"] if mode == "whole-run" else [])
    proc = start(BEST_SO_FAR, argv, tmp_path)
    wait_for(lambda: (tmp_path / "started").exists() or proc.poll() is not None, 60, "the slow step")
    rc, err, took = stop(proc, sig, group)
    assert rc == code, err
    assert took < 2.0
    assert_no_traceback(err)
    last = err.strip().splitlines()[-1]
    if mode == "whole-run":  # a round is held to p_fleet only at its end: nothing is kept
        assert last == "pvtplan: interrupted; nothing written", err
        assert not (tmp_path / "out.json").exists()
        return
    assert last.startswith("pvtplan: interrupted; wrote the best valid plan found so far to out.json"), err
    from pvtplan.io import load_plan

    kept = load_plan(tmp_path / "out.json")
    assert kept.solved and kept.stats["interrupted"] and kept.stats["optimal"] is False
    assert kept.stats["stopped"] == f"interrupted ({signal.Signals(sig).name})"
    checked = runner.invoke(app, ["verify", str(tmp_path / "s.yaml"), str(tmp_path / "out.json")])
    assert checked.exit_code == 0, checked.output


# ---------------------------------------------------------------- bench: stop at once, keep the rows, no orphans

# instances with sigma 0.1 run for real; the others would take two minutes
BENCH_PATCH = """
import pvtplan.experiments as ex
real = ex.run_instance
def run_instance(inst):
    if inst.sigma > 0.15:
        time.sleep(120)
    return real(inst)
ex.run_instance = run_instance
"""
BENCH_ARGV = ["bench", "noise", "--n", "1", "--sigmas", "0.1,0.5,0.6,0.7", "--methods", "prior,pcbs",
              "--jobs", "2", "-o", "out"]


@pytest.mark.parametrize("sig, group, code", [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143),
                                              (signal.SIGHUP, False, 129)], ids=["ctrl-c", "sigterm", "sighup"])
def test_bench_jobs_stops_at_once_keeps_rows_and_leaves_no_worker(tmp_path: Path, sig: int, group: bool,
                                                                  code: int) -> None:
    proc = start(BENCH_PATCH, BENCH_ARGV, tmp_path)
    csv_path = tmp_path / "out" / "noise.csv"
    # both sigma = 0.1 rows finish, then both workers sit in a slow instance
    wait_for(lambda: proc.poll() is not None or (csv_path.exists() and len(read_rows(csv_path)) == 2), 90,
             "the two fast rows")
    wait_for(lambda: len(children(proc.pid)) >= 2, 30, "two workers")
    workers = children(proc.pid)
    rc, err, took = stop(proc, sig, group)
    assert rc == code, err
    assert took < 2.0, f"took {took:.1f} s to stop"
    assert "interrupted; 2 finished rows in" in err and "--resume" in err, err
    assert_no_traceback(err)
    rows = read_rows(csv_path)
    assert [(r["sigma"], r["method"], r["status"]) for r in rows] == [("0.1", "prior", "solved"),
                                                                      ("0.1", "pcbs", "solved")]
    wait_for(lambda: not any(alive(w) for w in workers), 2, "the workers to end")


def test_bench_workers_die_with_a_killed_parent(tmp_path: Path) -> None:
    proc = start(BENCH_PATCH, BENCH_ARGV, tmp_path)
    wait_for(lambda: proc.poll() is not None or len(children(proc.pid)) >= 2, 60, "two workers")
    workers = children(proc.pid)
    assert workers
    os.kill(proc.pid, signal.SIGKILL)  # no handler runs: only the workers' death signal helps
    proc.communicate(timeout=30)
    wait_for(lambda: not any(alive(w) for w in workers), 5, "the orphaned workers to end")


# ---------------------------------------------------------------- the time limit covers the whole command


def test_time_limit_covers_reading_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.io

    def busy(path: Any) -> Any:  # pure Python, as parsing a huge YAML file is
        end = time.monotonic() + 60
        while time.monotonic() < end:
            sum(range(1000))
        raise AssertionError("not stopped")

    (tmp_path / "s.yaml").write_text(ONE_ROBOT)
    monkeypatch.setattr(pvtplan.io, "load_scenario", busy)
    began = time.monotonic()
    result = runner.invoke(app, ["plan", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "p.json"),
                                 "--time-limit", "1"])
    took = time.monotonic() - began
    assert result.exit_code == 1, result.output + result.stderr
    assert result.stderr.strip() == (f"pvtplan: error: the time limit of 1 s ran out while reading "
                                     f"{tmp_path / 's.yaml'}; nothing written")
    assert took < 2.5
    assert not (tmp_path / "p.json").exists()
    # nothing of the command is left armed in this process
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    assert signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, signal.SIG_IGN, None)
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_time_limit_counts_from_the_start(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Time spent reading is taken from the planner's share: it gets the deadline, not a fresh limit."""
    import pvtplan.coordinate
    import pvtplan.io

    real_load, real_plan = pvtplan.io.load_scenario, pvtplan.coordinate.plan
    seen: dict[str, Any] = {}

    def slow_load(path: Any) -> Any:
        time.sleep(0.6)
        return real_load(path)

    def spy_plan(*args: Any, **kwargs: Any) -> Any:
        seen.update(kwargs, called=time.perf_counter())
        return real_plan(*args, **kwargs)

    (tmp_path / "s.yaml").write_text(ONE_ROBOT)
    monkeypatch.setattr(pvtplan.io, "load_scenario", slow_load)
    monkeypatch.setattr(pvtplan.coordinate, "plan", spy_plan)
    result = runner.invoke(app, ["plan", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "p.json"),
                                 "--time-limit", "5"])
    assert result.exit_code == 0, result.output + result.stderr
    assert seen["time_limit"] == 5
    left = seen["deadline"] - seen["called"]
    assert 3.0 < left < 4.45, f"the planner got {left:.2f} s of the 5"


def write_long_paths(path: Path, robots: int, points: int) -> None:
    """A JSON scenario (quick to read) of parallel wavy lanes and one crossing lane: heavy geometry."""
    import json

    lanes = [{"id": f"r{i}", "path": [[70.0 * k / (points - 1), 2.0 + 5.0 * i + 0.2 * ((k // 50) % 2)]
                                      for k in range(points)]} for i in range(robots)]
    lanes.append({"id": "x", "path": [[35.0, 0.0], [35.0, 80.0]]})
    path.write_text(json.dumps({"version": 1, "name": "long", "robots": lanes}))


def test_time_limit_stops_the_zone_geometry(tmp_path: Path) -> None:
    """Many long paths: before issue 12 the zones alone took minutes, whatever --time-limit said."""
    from pvtplan.io import load_plan

    write_long_paths(tmp_path / "long.json", robots=24, points=5_000)
    began = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "pvtplan", "plan", "long.json", "-o", "p.json", "--time-limit", "3"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    took = time.monotonic() - began
    assert_no_traceback(proc.stderr)
    assert took < 3 + 2 + 4, f"took {took:.1f} s"  # the limit, the grace, starting and reading
    assert proc.returncode == 1, proc.stdout + proc.stderr
    if (tmp_path / "p.json").exists():  # stopped by the planner's own deadline: a limit plan
        plan = load_plan(tmp_path / "p.json")
        assert plan.status == "limit" and "time limit" in plan.reason, plan.reason
    else:  # stopped by the command's watchdog
        assert "time limit of 3 s ran out" in proc.stderr, proc.stderr


# ---------------------------------------------------------------- a signal that lands in a finalizer


def test_a_time_limit_swallowed_by_a_finalizer_fires_again() -> None:
    """Python ignores an exception raised in a weakref callback or __del__ (found by the fuzz test:
    the watchdog's exception landed in a WeakKeyDictionary callback and the command ran on)."""
    import types

    from pvtplan.cli.base import TimeLimitReached, Watchdog, _unraisable

    with Watchdog() as watchdog:
        watchdog.arm(time.perf_counter() + 600, "the time limit ran out")
        began = time.monotonic()
        with pytest.raises(TimeLimitReached):
            _unraisable(types.SimpleNamespace(exc_value=TimeLimitReached("x"), object=None))
            while time.monotonic() - began < 5:
                pass
        assert time.monotonic() - began < 1.0


def test_other_ignored_exceptions_are_one_warning_line(capsys: pytest.CaptureFixture[str]) -> None:
    import types

    from pvtplan.cli.base import _unraisable

    _unraisable(types.SimpleNamespace(exc_value=ValueError("bad"), object="<finalizer>"))
    assert capsys.readouterr().err == "pvtplan: warning: ignored ValueError in '<finalizer>': bad\n"
