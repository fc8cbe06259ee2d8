"""Random command lines from the real commands and options, with bad and
extreme values: every one must exit 0, 1 or 2 (never 3), print no Python
traceback, leave its input files as they were, and end in bounded time
(issue 12). A small seeded run is in the default suite; a larger one is
marked slow.

The values are chosen so that whatever is accepted is cheap to run (tiny
scenarios, few samples and frames, short time limits): the point is the
handling of what is refused or extreme, not the planner's speed.
"""

from __future__ import annotations

import enum
import faulthandler
import inspect
import math
import os
import random
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import pytest
import typer
from typer.testing import CliRunner

from pvtplan.cli import app
from pvtplan.cli.base import Input, Output, Range

runner = CliRunner()

LANE = "version: 1\nname: lane\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n    at_goal: leave\n"
CROSS = ("version: 1\nname: cross\ndefaults: {sigma: 0.1, at_goal: leave}\nrobots:\n"
         "  - {id: a, path: [[0, 0], [40, 0]]}\n  - {id: b, path: [[20, -20], [20, 20]]}\n")
LATE = LANE.replace("name: lane", "name: late") + "horizon: 10\n"  # 70 m need 24 s: infeasible

#: seconds one case may take before it counts as a hang (the slowest accepted case is a
#: small bench sweep on two processes)
CASE_BOUND_S = 60.0

# (accepted, refused or odd) values of each kind; a case takes an accepted one most of the time, so that
# commands run through to their end often enough and the refused values are met one at a time
FLOATS = (["0.01", "0.5", "0.1", "1e-12", "0.99"],
          ["0", "-1", "2", "nan", "inf", "-inf", "1e-300", "1e308", "1e6", "abc", "", "1e999", "0x10", " 3", "1_0"])
INTS = (["1", "2", "3", "+2"], ["0", "-1", "2.5", "nan", "abc", "", str(2**70), "1e3", "-0"])
LISTS = (["0.1", "0.1,0.2", "1e-9", "0.01,0.5", "0"], ["-1", "nan", "1e-300", "100", "1e3", "", ",", "0.1,,0.2", "x"])
INT_LISTS = (["1", "1,1", "1,2"], ["0", "x", "", ",", "101", "2.5", str(2**70)])
GOOD = 0.8


def mix(rng: random.Random, pools: tuple[list[str], list[str]]) -> str:
    good, bad = pools
    return rng.choice(good if rng.random() < GOOD else bad)


@dataclass
class Files:
    """The inputs every case may name, rebuilt before each case, and the places outputs go."""

    root: Path

    def make(self) -> None:
        if self.root.exists():
            shutil.rmtree(self.root)
        self.root.mkdir()
        (self.root / "lane.yaml").write_text(LANE)
        (self.root / "cross.yaml").write_text(CROSS)
        shutil.copy(PLANS / "lane.json", self.root / "lane.json")
        shutil.copy(PLANS / "cross.json", self.root / "cross.json")
        (self.root / "late.yaml").write_text(LATE)
        shutil.copy(PLANS / "late.json", self.root / "late.json")
        (self.root / "binary.yaml").write_bytes(b"\xff\xfe\x00\x01")
        (self.root / "empty.yaml").write_text("")
        (self.root / "dir").mkdir()
        (self.root / "loop").symlink_to(self.root / "loop")
        (self.root / "link.yaml").symlink_to("lane.yaml")
        (self.root / "existing.png").write_text("not a png")

    def inputs(self, argv: list[str]) -> dict[str, bytes]:
        """The files the command reads: what its arguments name, outputs left out (an output that is a
        symlink to some other file rightly writes that file)."""
        outputs = {i + 1 for i, a in enumerate(argv) if a in ("-o", "--output", "--out", "--speed")}
        named = {os.path.realpath(self.root / a) for i, a in enumerate(argv) if a and i not in outputs}
        return {p.name: p.read_bytes() for p in self.root.iterdir()
                if p.is_file() and not p.is_symlink() and str(p.resolve()) in named}

    def scenario(self, rng: random.Random) -> str:
        return mix(rng, (["lane.yaml", "cross.yaml", "cross.yaml", "link.yaml", "late.yaml"],
                         ["missing.yaml", "dir", "loop", "lane.yaml/x", "n" * 300, "binary.yaml", "empty.yaml",
                          "lane.json", "/dev/null"]))

    def plan(self, rng: random.Random, scenario: str) -> str:
        matching = {"lane.yaml": "lane.json", "link.yaml": "lane.json", "cross.yaml": "cross.json",
                    "late.yaml": "late.json"}.get(scenario)
        return mix(rng, ([matching or "lane.json"], ["cross.json", "lane.json", "missing.json", "dir", "loop",
                                                      "lane.yaml", "binary.yaml", "/dev/null", ""]))

    def output(self, rng: random.Random, suffixes: list[str]) -> str:
        good = rng.choice(["out", "dir/out", "out2"]) + suffixes[0]
        odd = rng.choice(["missing/out", "o" * 300, "sub/out"]) + rng.choice(suffixes)
        return mix(rng, ([good], [odd, "", "dir", "loop", "lane.yaml", "./cross.yaml", "link.yaml", "lane.json",
                                  "lane.yaml/x.json", "existing.png", "/dev/null"]))


PLANS = Path()  # set by the module fixture


def some(rng: random.Random, options: dict[str, Callable[[], str] | None], p: float = 0.5) -> list[str]:
    """Each option with probability p: ``[flag, value]``, or the bare flag for None."""
    out: list[str] = []
    for flag, value in options.items():
        if rng.random() < p:
            out += [flag] if value is None else [flag, value()]
    return out


def argv_for(rng: random.Random, files: Files) -> list[str]:
    pick = rng.choice
    command = pick(["plan"] * 4 + ["verify"] * 2 + ["simulate"] * 3 + ["plot"] * 3 + ["animate"] * 2 +
                   ["scenario grid"] * 2 + ["bench noise", "bench threshold", "scenario warehouse",
                                            "scenario movingai", "nonsense"])
    s = files.scenario(rng)
    pl = files.plan(rng, s)
    if command == "plan":
        argv = ["plan", s, "--time-limit", mix(rng, (["1", "0.01", "1e-300", "1e6"], ["0", "-1", "nan", "inf", "x"]))]
        argv += some(rng, {"-o": lambda: files.output(rng, [".json", ""]),
                           "--method": lambda: mix(rng, (["independent", "prior", "pcbs"], ["astar", ""])),
                           "--order": lambda: mix(rng, (["r1", "a,b", "b,a"], ["a,a", "zz", ",", ""])),
                           "--node-limit": lambda: mix(rng, INTS), "--cover": lambda: mix(rng, (["paper", "safe"], ["x"])),
                           "--zones": lambda: mix(rng, (["geometric", "paper"], ["round"]))})
    elif command == "verify":
        argv = ["verify", s, pl]
    elif command == "simulate":
        argv = ["simulate", s, pl, "--samples", mix(rng, (["1", "3", "50"], ["0", "-1", "1e3", str(2**70), "x", ""]))]
        argv += some(rng, {"--seed": lambda: mix(rng, (["0", "7", str(2**62)], ["-1", str(2**70), "x"])),
                           "--chunk": lambda: mix(rng, INTS)})
    elif command == "plot":
        argv = ["plot", s, pl]
        argv += some(rng, {"-o": lambda: files.output(rng, [".png", ".pdf", ".svg", ".jpg", ".PNG", ""]),
                           "--speed": lambda: files.output(rng, [".png", ".svg", ".gif"]),
                           "--robot": lambda: mix(rng, (["r1", "a"], ["zz", ""])),
                           pick(["--induced", "--no-induced"]): None}, p=0.6)
    elif command == "animate":
        argv = ["animate", s, pl, "--max-frames", mix(rng, (["1", "2", "3"], ["0", "-3", "99999", "x"]))]
        argv += some(rng, {"-o": lambda: files.output(rng, [".gif", ".mp4", ".avi", ""]),
                           "--fps": lambda: mix(rng, (["10", "0.1", "100"], ["0", "1e-300", "nan", "1e308", "x"])),
                           "--duration": lambda: mix(rng, (["1", "1e-300", "1e5"], ["0", "-1", "inf", "nan"]))})
    elif command == "scenario grid":
        argv = ["scenario", "grid"] + some(rng, {"--n": lambda: mix(rng, (["1", "2"], ["0", "101", "60", "x", ""])),
                                                 "-o": lambda: files.output(rng, [".yaml", ".json", ""])}, p=0.9)
        argv += some(rng, {"--sigma": lambda: mix(rng, FLOATS), "--p-eps": lambda: mix(rng, FLOATS),
                           "--spacing": lambda: mix(rng, (["1.5", "30", "1e4"], ["0", "1e-300", "1e308", "nan"])),
                           "--zones": lambda: mix(rng, (["geometric", "paper"], ["x"])),
                           "--cover": lambda: mix(rng, (["tight"], ["x"]))})
    elif command.startswith("bench"):
        kind = command.split()[1]
        argv = ["bench", kind, "--n", mix(rng, INT_LISTS), "--time-limit", mix(rng, (["0.5", "2", "1e-300"], ["0", "nan"])),
                "--jobs", mix(rng, (["1", "1", "2"], ["0", "300", "x"])), "-o", files.output(rng, ["", "-b"])]
        argv += some(rng, {"--methods": lambda: mix(rng, (["prior", "pcbs", "prior,pcbs"], ["astar", ",", ""])),
                           "--mc": lambda: mix(rng, (["0", "5"], ["-1", "1e3", "x"])), "--resume": None,
                           "--executor": lambda: mix(rng, (["process"], ["dask", "spark"])),
                           "--zones": lambda: mix(rng, (["paper", "geometric"], ["x"]))})
        if rng.random() < 0.1:
            argv += ["--scheduler", pick(["nonsense", "", "tcp://"])]
        if kind == "noise":
            argv += some(rng, {"--sigmas": lambda: mix(rng, LISTS), "--p-eps": lambda: mix(rng, FLOATS)})
            if "--sigmas" not in argv:
                argv += ["--sigmas", "0.1"]  # the default sweeps nine values
        else:
            argv += some(rng, {"--p-eps-values": lambda: mix(rng, LISTS), "--sigma": lambda: mix(rng, FLOATS)})
            if "--p-eps-values" not in argv:
                argv += ["--p-eps-values", "0.01"]
    elif command == "scenario warehouse":
        argv = ["scenario", "warehouse", "-o", files.output(rng, [".yaml"]),
                "--aisles", mix(rng, (["2", "3"], ["0", "101", "x"])), "--cross", mix(rng, (["2", "3"], ["1"])),
                "--robots", mix(rng, (["1", "2"], ["0", "10001", "x"]))]
        argv += some(rng, {"--spacing": lambda: mix(rng, (["8", "20"], ["0", "1e-300", "nan", "1"])),
                           "--lanes": lambda: mix(rng, (["1", "2"], ["3"])),
                           "--seed": lambda: mix(rng, (["0", "5"], ["-1", str(2**70)])),
                           "--sigma": lambda: mix(rng, FLOATS), "--p-eps": lambda: mix(rng, FLOATS), "--park": None})
    elif command == "scenario movingai":
        argv = ["scenario", "movingai", s, pl, "--agents", mix(rng, INTS), "-o", files.output(rng, [".yaml"])]
    else:
        argv = [pick(["nonsense", "--frobnicate", "plan --bogus", "", "bench", "scenario"])]
        argv = " ".join(argv).split() or [""]
    # now and then an unknown option or a missing value
    if rng.random() < 0.05:
        argv.insert(rng.randrange(1, len(argv) + 1), pick(["--bogus", "-x", "--"]))
    if rng.random() < 0.05 and len(argv) > 2:
        argv = argv[:-1]
    return argv


@dataclass
class Outcome:
    argv: list[str]
    code: int
    seconds: float
    problem: str  # "" when the case behaves


def run_case(argv: list[str], files: Files) -> Outcome:
    files.make()
    before = files.inputs(argv)
    cwd = os.getcwd()
    os.chdir(files.root)
    # a hang kills the test run with every thread's stack: loud, and the case is in the log
    faulthandler.dump_traceback_later(CASE_BOUND_S * 2, exit=True)
    began = time.monotonic()
    try:
        result = runner.invoke(app, argv)
    finally:
        faulthandler.cancel_dump_traceback_later()
        os.chdir(cwd)
    took = time.monotonic() - began
    err = result.stderr
    problems = []
    if result.exit_code not in (0, 1, 2):
        problems.append(f"exit {result.exit_code}")
    if "Traceback" in err or 'File "' in err:
        problems.append("a traceback on stderr")
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        problems.append(f"raised {type(result.exception).__name__}: {result.exception}")
    if took > CASE_BOUND_S:
        problems.append(f"took {took:.0f} s")
    changed = [name for name, data in before.items()
               if not (files.root / name).exists() or (files.root / name).read_bytes() != data]
    if changed:
        problems.append(f"changed the input(s) {changed}")
    return Outcome(argv, result.exit_code, took, "; ".join(problems) + (f"\n{err[-2000:]}" if problems else ""))


@pytest.fixture(scope="module")
def plans(tmp_path_factory: pytest.TempPathFactory) -> Path:
    global PLANS
    PLANS = tmp_path_factory.mktemp("plans")
    for name, text, code in (("lane", LANE, 0), ("cross", CROSS, 0), ("late", LATE, 1)):
        (PLANS / f"{name}.yaml").write_text(text)
        result = runner.invoke(app, ["plan", str(PLANS / f"{name}.yaml"), "-o", str(PLANS / f"{name}.json")])
        assert result.exit_code == code, result.output + result.stderr
    return PLANS


def fuzz(seed: int, cases: int, root: Path) -> list[Outcome]:
    rng = random.Random(seed)
    files = Files(root)
    return [run_case(argv_for(rng, files), files) for _ in range(cases)]


def check(outcomes: list[Outcome]) -> None:
    bad = [o for o in outcomes if o.problem]
    codes = {c: sum(o.code == c for o in outcomes) for c in sorted({o.code for o in outcomes})}
    summary = f"{len(outcomes)} cases, {len(outcomes) - len(bad)} behave; exit codes {codes}"
    assert not bad, summary + "\n" + "\n\n".join(f"pvtplan {' '.join(map(repr, o.argv))}: {o.problem}"
                                                 for o in bad[:10])
    # the pools must reach every outcome, or the fuzz tests less than it seems
    assert {0, 1, 2} <= set(codes), summary


def test_cli_fuzz(plans: Path, tmp_path: Path) -> None:
    check(fuzz(seed=12, cases=50, root=tmp_path / "case"))


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10))
def test_cli_fuzz_large(plans: Path, tmp_path: Path, seed: int) -> None:
    check(fuzz(seed=1000 + seed, cases=150, root=tmp_path / "case"))


def test_the_generator_covers_every_command(plans: Path, tmp_path: Path) -> None:
    rng = random.Random(0)
    files = Files(tmp_path / "case")
    seen = {" ".join(argv_for(rng, files)[:2]) for _ in range(400)}
    for command in ("plan", "verify", "simulate", "plot", "animate", "scenario grid", "bench noise",
                    "bench threshold", "scenario warehouse", "scenario movingai"):
        assert any(s.startswith(command) for s in seen), command


# ---------------------------------------------------------------- every command, generically: one bad value at a time


def _registered() -> list[tuple[str, Callable[..., Any]]]:
    from test_cli_rules import commands

    return [(n, cb) for n, cb in commands() if n != "demo"]


def _base_argv(name: str, callback: Callable[..., Any]) -> tuple[list[str], dict[str, tuple[str, Range, bool]]]:
    """A command line with every required parameter given an acceptable value, and the
    command's ranges: parameter -> (flag, range, integer)."""
    from test_cli_rules import bare

    from pvtplan.cli.base import _flag

    argv = name.split()
    ranges: dict[str, tuple[str, Range, bool]] = {}
    for pname, p in inspect.signature(callback, eval_str=True).parameters.items():
        kind, meta = bare(p.annotation)
        info = next((m for m in meta if isinstance(m, (typer.models.OptionInfo, typer.models.ArgumentInfo))), None)
        limit = next((m for m in meta if isinstance(m, Range)), None)
        flag = _flag(pname, info)
        if limit is not None:
            ranges[pname] = (flag, limit, kind is int)
        if p.default is not inspect.Parameter.empty:
            continue
        if isinstance(info, typer.models.ArgumentInfo):
            what = next((m.what for m in meta if isinstance(m, Input)), "")
            argv.append("lane.json" if what == "plan file" else "lane.yaml")
            continue
        if limit is not None:
            value = limit.lo if not limit.lo_open else limit.lo + min(1.0, (limit.hi - limit.lo) / 2)
            argv += [flag, str(int(math.ceil(value))) if kind is int else repr(float(value))]
        elif any(isinstance(m, Output) for m in meta):
            argv += [_flag(pname, info, short=True), "out.json"]
        elif kind is Path:
            argv += [flag, "lane.yaml"]
        elif isinstance(kind, type) and issubclass(kind, enum.Enum):
            argv += [flag, next(iter(kind)).value]
        else:
            argv += [flag, "1"]
    return argv, ranges


REGISTERED = _registered()


@pytest.mark.parametrize("name, callback", REGISTERED, ids=[n for n, _ in REGISTERED])
def test_every_command_refuses_each_bad_number(plans: Path, tmp_path: Path, name: str,
                                               callback: Callable[..., Any]) -> None:
    """Whatever the command (those of other issues too): a value outside a declared range is
    refused with exit 2 naming the flag and the range, before anything is read or written."""
    files = Files(tmp_path / "case")
    base, ranges = _base_argv(name, callback)
    cases = 0
    for pname, (flag, limit, integer) in ranges.items():
        below = limit.lo - 1 if integer else (limit.lo - 1 if limit.lo != 0 else -1e-3)
        above = limit.hi + 1 if integer else limit.hi * 2 + 1
        values = [str(int(below)), str(int(above))] if integer else [repr(below), repr(above), "nan", "inf"]
        for value in values:
            argv = [a for a in base]
            if flag in argv:  # a required option: replace its value
                argv[argv.index(flag) + 1] = value
            else:
                argv += [flag, value]
            outcome = run_case(argv, files)
            cases += 1
            assert not outcome.problem, (argv, outcome.problem)
            assert outcome.code == 2, (argv, outcome.code)
            assert os.listdir(files.root / "dir") == [], "nothing written"
    assert cases or not ranges


@pytest.mark.parametrize("name, callback", REGISTERED, ids=[n for n, _ in REGISTERED])
def test_every_command_refuses_each_bad_input_path(plans: Path, tmp_path: Path, name: str,
                                                   callback: Callable[..., Any]) -> None:
    files = Files(tmp_path / "case")
    base, _ = _base_argv(name, callback)
    positions = [i for i, a in enumerate(base) if a in ("lane.yaml", "lane.json")]
    for i in positions:
        for bad in ("missing.yaml", "dir", "loop", "lane.yaml/x", "n" * 300, "binary.yaml"):
            argv = base[:i] + [bad] + base[i + 1:]
            outcome = run_case(argv, files)
            assert not outcome.problem, (argv, outcome.problem)
            assert outcome.code == 2, (argv, outcome.code)
