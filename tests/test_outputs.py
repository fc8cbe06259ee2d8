"""Output files: no command replaces its inputs, special files are written in
place, symlinks are followed, and every file-system error is one exit-2 line
naming the path (issue 12, items 1, 2, 15, 17)."""

from __future__ import annotations

import errno
import os
import stat
import threading
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from pvtplan.cli import app
from pvtplan.cli.base import describe_os_error
from pvtplan.errors import InvalidInput
from pvtplan.io import save_plan
from pvtplan.io.files import atomic_write_bytes, check_outputs, output_kind, same_file
from pvtplan.model import Plan, Segment, Trajectory

runner = CliRunner()

ONE_ROBOT = "version: 1\nname: lane\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n    at_goal: leave\n"


def invoke(*args: str | Path) -> Any:
    return runner.invoke(app, [str(a) for a in args])


def one_line_error(result: Any, *parts: str, code: int = 2) -> str:
    assert result.exit_code == code, (result.exit_code, result.output, result.stderr)
    err = result.stderr.strip()
    assert err.startswith("pvtplan: error: ") and "\n" not in err and "Traceback" not in err, err
    for part in parts:
        assert part in err, f"{part!r} not in {err!r}"
    return err


def lane_plan() -> Plan:
    traj = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.5), Segment(1.5, 2.25, 3.0, 0.0, 67.75 / 3.0)))
    return Plan("lane", "pcbs", "solved", {"r1": traj})


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Path]:
    """A scenario and its plan in the current directory (relative spellings work)."""
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(ONE_ROBOT)
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    return {"scenario": scenario, "plan": plan}


# ---------------------------------------------------------------- the atomic write


def test_regular_file_is_replaced_atomically_and_keeps_its_mode(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_bytes(b"old")
    target.chmod(0o640)
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert os.listdir(tmp_path) == ["out.txt"]


def test_symlink_is_followed_and_stays_a_link(tmp_path: Path) -> None:
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real.name)  # relative, resolved from the link's folder
    atomic_write_bytes(link, b"new")
    assert link.is_symlink() and os.readlink(link) == "real.json"
    assert real.read_bytes() == b"new"
    assert sorted(os.listdir(tmp_path)) == ["link.json", "real.json"]


def test_dangling_symlink_creates_its_target(tmp_path: Path) -> None:
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "made.json")
    atomic_write_bytes(link, b"x")
    assert link.is_symlink() and (tmp_path / "made.json").read_bytes() == b"x"


def test_fifo_is_written_in_place(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []

    def read() -> None:
        with open(fifo, "rb") as fh:
            got.append(fh.read())

    reader = threading.Thread(target=read)
    reader.start()
    try:
        # the reader may not have opened yet: a FIFO without a reader is an error, so retry briefly
        for _ in range(200):
            try:
                atomic_write_bytes(fifo, b"through the pipe")
                break
            except OSError as exc:
                assert exc.errno == errno.ENXIO, exc
                threading.Event().wait(0.01)
    finally:
        reader.join(timeout=10)
    assert got == [b"through the pipe"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode), "still a FIFO, not replaced by a regular file"


def test_fifo_without_reader_is_an_error_not_a_wait(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="no process is reading") as info:
        atomic_write_bytes(fifo, b"x")
    assert info.value.filename == str(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_character_device_is_written_in_place(tmp_path: Path) -> None:
    # through a symlink, so that a bug would replace the link, never /dev/null itself
    link = tmp_path / "null"
    link.symlink_to("/dev/null")
    before = os.stat("/dev/null")
    atomic_write_bytes(link, b"discarded")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and (after.st_ino, after.st_rdev) == (before.st_ino, before.st_rdev)
    assert link.is_symlink() and os.listdir(tmp_path) == ["null"]


@pytest.mark.parametrize("case", ["missing-dir", "through-file", "loop", "long-name", "directory", "empty"])
def test_errors_name_the_target_not_a_temporary_file(tmp_path: Path, case: str) -> None:
    (tmp_path / "file").write_text("x")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    target = {
        "missing-dir": tmp_path / "nonexistent" / "x.json",
        "through-file": tmp_path / "file" / "x.json",
        "loop": tmp_path / "loop",
        "long-name": tmp_path / ("n" * 300 + ".json"),
        "directory": tmp_path,
        "empty": "",
    }[case]
    with pytest.raises(OSError) as info:
        atomic_write_bytes(target, b"x")
    assert info.value.filename == str(target) if case != "empty" else info.value.filename == ""
    assert ".tmp" not in describe_os_error(info.value)
    assert sorted(os.listdir(tmp_path)) == ["file", "loop"], "no temporary file is left behind"


def test_a_name_near_the_limit_still_gets_its_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / ("n" * 250 + ".json")  # 255 bytes: legal, but not with a prefix and suffix around it
    atomic_write_bytes(target, b"x")
    assert target.read_bytes() == b"x"


def test_output_kind(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    assert output_kind(tmp_path / "f") == "file"
    assert output_kind(tmp_path / "new") == "new"
    assert output_kind("/dev/null") == "special"
    with pytest.raises(IsADirectoryError):
        output_kind(tmp_path)


# ---------------------------------------------------------------- same file, however spelled


def test_same_file_sees_through_spellings(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    a = tmp_path / "a.yaml"
    a.write_text("x")
    os.symlink("a.yaml", tmp_path / "sym.yaml")
    os.link(a, tmp_path / "hard.yaml")
    (tmp_path / "sub").mkdir()
    for spelling in ("a.yaml", str(a), "./a.yaml", "sub/../a.yaml", "sym.yaml", "hard.yaml"):
        assert same_file(spelling, a), spelling
    (tmp_path / "b.yaml").write_text("x")
    assert not same_file("b.yaml", a)
    assert not same_file("missing.yaml", a)


def test_check_outputs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "x.yaml"
    scenario.write_text("keep")
    with pytest.raises(InvalidInput, match="-o x.yaml would overwrite the scenario file"):
        check_outputs({"-o": "x.yaml"}, {"scenario file": scenario})
    with pytest.raises(InvalidInput, match="--speed and -o name the same file"):
        check_outputs({"-o": "f.png", "--speed": "./f.png"}, {})
    check_outputs({"-o": "y.yaml"}, {"scenario file": scenario})
    # a device replaces nothing: it may be named twice, even as an input
    check_outputs({"-o": "/dev/null", "--speed": "/dev/null"}, {"plan file": "/dev/null"})
    assert scenario.read_text() == "keep"


# ---------------------------------------------------------------- no command overwrites its inputs


def spellings(target: Path, tmp_path: Path) -> list[str]:
    """Ways to name ``target`` other than its own text: relative, absolute, dotted, symlink, hard link."""
    os.symlink(target.name, tmp_path / f"sym-{target.name}")
    os.link(target, tmp_path / f"hard-{target.name}")
    return [target.name, str(target), f"./{target.name}", f"../{tmp_path.name}/{target.name}",
            f"sym-{target.name}", f"hard-{target.name}"]


# every command and output option, with the inputs it reads
COMMANDS: list[tuple[str, list[str], str]] = [
    ("plan", ["plan", "{scenario}"], "-o"),
    ("plot", ["plot", "{scenario}", "{plan}"], "-o"),
    ("plot-speed", ["plot", "{scenario}", "{plan}", "-o", "fig.png"], "--speed"),
    ("animate", ["animate", "{scenario}", "{plan}", "--max-frames", "2"], "-o"),
]


CASES = [(name, args, option, victim) for name, args, option in COMMANDS for victim in ("scenario", "plan")
         if victim == "scenario" or "{plan}" in args]


@pytest.mark.parametrize("name, args, option, victim", CASES, ids=[f"{c[0]}-{c[3]}" for c in CASES])
def test_no_command_overwrites_an_input(files: dict[str, Path], tmp_path: Path, name: str, args: list[str],
                                        option: str, victim: str) -> None:
    before = {k: p.read_bytes() for k, p in files.items()}
    for spelling in spellings(files[victim], tmp_path):
        argv = [a.format(**{k: str(p) for k, p in files.items()}) for a in args]
        result = invoke(*argv, option, spelling)
        one_line_error(result, f"would overwrite the {victim} file")
        assert {k: p.read_bytes() for k, p in files.items()} == before, (spelling, result.stderr)
    assert not (tmp_path / "fig.png").exists(), "refused before anything was drawn"


def test_default_target_that_is_an_input_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # plot's default figure is the plan's name with .png: here that is the scenario
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.png").write_text(ONE_ROBOT)
    save_plan(lane_plan(), tmp_path / "p.json")
    one_line_error(invoke("plot", "p.png", "p.json"), "-o", "would overwrite the scenario file p.png")
    assert (tmp_path / "p.png").read_text() == ONE_ROBOT


def test_two_outputs_may_not_be_one_file(files: dict[str, Path], tmp_path: Path) -> None:
    one_line_error(invoke("plot", files["scenario"], files["plan"], "-o", "f.png", "--speed", str(tmp_path / "f.png")),
                   "name the same file")
    assert not (tmp_path / "f.png").exists()


def test_plot_to_dev_null_writes_through(files: dict[str, Path]) -> None:
    link = Path("null.png")
    link.symlink_to("/dev/null")
    result = invoke("plot", files["scenario"], files["plan"], "-o", link)
    assert result.exit_code == 0, result.output + result.stderr
    assert link.is_symlink() and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_grid_to_a_symlink_writes_its_target(tmp_path: Path) -> None:
    real = tmp_path / "real.yaml"
    real.write_text("old")
    link = tmp_path / "link.yaml"
    link.symlink_to(real)
    result = invoke("scenario", "grid", "--n", "1", "-o", link)
    assert result.exit_code == 0, result.output + result.stderr
    assert link.is_symlink() and "version: 1" in real.read_text()


# ---------------------------------------------------------------- file-system errors: one line, exit 2


def fs_cases(tmp_path: Path) -> dict[str, tuple[str, str]]:
    """name -> (path, the reason the message must give)."""
    (tmp_path / "file.yaml").write_text(ONE_ROBOT)
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    return {
        "missing": (str(tmp_path / "missing.yaml"), "no such file or directory"),
        "through-file": (str(tmp_path / "file.yaml" / "x"), "a part of the path is a file"),
        "loop": (str(tmp_path / "loop"), "too many levels of symbolic links"),
        "long-name": (str(tmp_path / ("n" * 300)), "file name too long"),
        "directory": (str(tmp_path), "is a directory"),
    }


@pytest.mark.parametrize("case", ["missing", "through-file", "loop", "long-name", "directory"])
def test_bad_input_paths(tmp_path: Path, case: str) -> None:
    path, reason = fs_cases(tmp_path)[case]
    one_line_error(invoke("plan", path, "-o", tmp_path / "out.json"), path, reason)
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    one_line_error(invoke("verify", tmp_path / "file.yaml", path), path, reason)


@pytest.mark.parametrize("case", ["missing-dir", "through-file", "loop", "long-name", "directory"])
def test_bad_output_paths(tmp_path: Path, case: str) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(ONE_ROBOT)
    (tmp_path / "file").write_text("x")
    (tmp_path / "loop.json").symlink_to(tmp_path / "loop.json")
    path, reason = {
        "missing-dir": (str(tmp_path / "nonexistent" / "x.json"), "no such file or directory"),
        "through-file": (str(tmp_path / "file" / "x.json"), "a part of the path is a file"),
        "loop": (str(tmp_path / "loop.json"), "too many levels of symbolic links"),
        "long-name": (str(tmp_path / ("n" * 300 + ".json")), "file name too long"),
        "directory": (str(tmp_path), "is a directory"),
    }[case]
    err = one_line_error(invoke("plan", scenario, "-o", path), reason)
    assert f"error: {path}: " in err and ".tmp" not in err, err
    grid = one_line_error(invoke("scenario", "grid", "--n", "1", "-o", path), reason)
    assert f"error: {path}: " in grid


@pytest.mark.parametrize("argv", [["plan", "", "-o", "x.json"], ["plan", "{scenario}", "-o", ""],
                                  ["scenario", "grid", "--n", "1", "-o", ""], ["bench", "noise", "-o", ""]])
def test_empty_paths_are_refused(files: dict[str, Path], argv: list[str]) -> None:
    result = invoke(*[a.format(scenario=files["scenario"]) for a in argv])
    assert result.exit_code == 2, result.output
    assert "must not be empty" in result.stderr and "Traceback" not in result.stderr
    assert not Path("x.json").exists()


def test_bench_output_that_is_a_file(tmp_path: Path) -> None:
    existing = tmp_path / "results"
    existing.write_text("precious")
    one_line_error(invoke("bench", "noise", "--n", "1", "--sigmas", "0.1", "-o", existing), str(existing),
                   "exists and is not a directory")
    assert existing.read_text() == "precious"


def test_describe_os_error() -> None:
    assert describe_os_error(FileNotFoundError(errno.ENOENT, "No such file or directory", "a.yaml")) == \
        "a.yaml: no such file or directory"
    assert describe_os_error(OSError(errno.EXDEV, "Invalid cross-device link", "a", None, "b")) == \
        "a -> b: invalid cross-device link"
    assert describe_os_error(OSError("disk full")) == "disk full"
