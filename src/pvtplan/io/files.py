"""Reading and writing files: atomic writes, text and YAML/JSON parsing, figures.

Every file pvtplan writes goes through :func:`atomic_write_text` or
:func:`atomic_write_bytes`: a reader never sees a half-written file, and a
failed write leaves the previous file untouched.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import yaml

from ..errors import InvalidInput
from .reading import MAX_SCENARIO_BYTES, parse_file, read_input

if TYPE_CHECKING:  # only whoever draws a figure imports matplotlib
    from matplotlib.figure import Figure


def _new_file_mode() -> int:
    # mkstemp creates 0600 files; a plan or figure should get the usual
    # permissions (0666 minus the umask), as open() would give it.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _named(exc: OSError, path: str) -> OSError:
    """``exc`` naming ``path``: the user's target, never a temporary file beside it."""
    return OSError(exc.errno, exc.strerror or str(exc), path)


def _write_special(path: str, mode: int, data: bytes) -> None:
    """Write to a FIFO or a character device in place: renaming a regular file
    over it would replace the device (as root, /dev/null) instead of writing to it."""
    flags = os.O_WRONLY | getattr(os, "O_CLOEXEC", 0)
    if stat.S_ISFIFO(mode):
        # opening a FIFO for writing waits for a reader, for ever if none comes
        flags |= os.O_NONBLOCK
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if exc.errno == errno.ENXIO and stat.S_ISFIFO(mode):
            raise OSError(errno.ENXIO, "a FIFO that no process is reading", path) from None
        raise _named(exc, path) from None
    try:
        os.set_blocking(fd, True)  # a reader that is slow is waited for, as any pipe
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    except OSError as exc:
        raise _named(exc, path) from None
    finally:
        os.close(fd)


def output_kind(path: str | os.PathLike[str]) -> str:
    """How :func:`atomic_write_bytes` would write ``path``: ``new`` (nothing there yet,
    or a dangling symlink, whose target is created), ``file`` (a regular file, through
    any symlinks), ``special`` (a FIFO or a character device, written in place).

    Raises the OSError that names ``path`` for what cannot be written: a directory,
    a block device or socket, a symlink loop, a path through a file, a name too long.
    """
    target = os.fspath(path)
    if not target:
        raise OSError(errno.ENOENT, "empty file name", target)
    try:
        st = os.stat(target)  # follows symlinks: the link's target is what gets written
    except FileNotFoundError:
        return "new"
    except OSError as exc:
        raise _named(exc, target) from None
    if stat.S_ISREG(st.st_mode):
        return "file"
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory", target)
    if stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode):
        return "special"
    raise OSError(errno.EINVAL, "not a regular file, a FIFO or a character device", target)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never a part.

    A regular file (new or existing) is written atomically: the bytes go to a
    temporary file in the target's directory, are flushed to disk, and the
    temporary file then replaces the target (os.replace), keeping its
    permissions. A symlink is followed: its resolved target is written that
    way and the link stays a link. A FIFO or a character device (``-o
    /dev/null``, ``-o /dev/stdout``) is written in place, since renaming over
    it would replace the device; a FIFO without a reader is an error rather
    than a wait. Directories, block devices and sockets are refused.

    On any failure the temporary file is removed, the target is left as it
    was, and the OSError names ``path`` (not the temporary file). The parent
    directory must exist (FileNotFoundError otherwise).
    """
    target = os.fspath(path)
    kind = output_kind(target)
    if kind == "special":
        _write_special(target, os.stat(target).st_mode, data)
        return
    mode = os.stat(target).st_mode & 0o7777 if kind == "file" else _new_file_mode()
    real = os.path.realpath(target)
    directory, name = os.path.split(real)
    try:
        # a short prefix: a target whose name is near the 255-byte limit still gets a temporary file
        fd, tmp_name = tempfile.mkstemp(dir=directory or ".", prefix=f".{name[:48]}.", suffix=".tmp")
    except OSError as exc:
        raise _named(exc, target) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, mode)
        os.replace(tmp_name, real)
    except BaseException as exc:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise _named(exc, target) from None
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Text version of :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode(encoding))


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether ``a`` and ``b`` are one existing file: through symlinks, hard links,
    relative or absolute spellings (st_dev and st_ino); False when either is missing."""
    try:
        sa, sb = os.stat(a), os.stat(b)
    except (OSError, ValueError):
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def check_outputs(outputs: Mapping[str, str | os.PathLike[str]],
                  inputs: Mapping[str, str | os.PathLike[str]]) -> None:
    """Refuse outputs that would replace an input or one another, before anything is computed.

    outputs: label -> file to write, e.g. ``{"-o": "fig.png", "--speed": "v.png"}``.
    inputs: label -> file read, e.g. ``{"scenario file": "s.yaml", "plan file": "p.json"}``.
    An output that is a FIFO or a character device is written in place and
    replaces nothing, so it may be anything. Raises InvalidInput naming both
    files, or the OSError of :func:`output_kind` for an output that cannot be
    written at all (a directory, a symlink loop, a path through a file).
    """
    seen: dict[str, str] = {}
    for label, out in outputs.items():
        if output_kind(out) == "special":
            continue
        for what, src in inputs.items():
            if same_file(out, src):
                raise InvalidInput(f"{label} {os.fspath(out)} would overwrite the {what} {os.fspath(src)}")
        real = os.path.realpath(out)
        if real in seen:
            raise InvalidInput(f"{label} and {seen[real]} name the same file {os.fspath(out)}")
        seen[real] = label


#: Figure file formats, named by the file's suffix.
FIGURE_FORMATS = ("png", "pdf", "svg")


def figure_format(path: str | os.PathLike[str]) -> str:
    """The format a figure file's suffix names (``png``, ``pdf`` or ``svg``); InvalidInput otherwise."""
    suffix = Path(path).suffix
    if suffix.lower().lstrip(".") not in FIGURE_FORMATS:
        named = f"suffix {suffix!r}" if suffix else "no suffix"
        raise InvalidInput(f"{os.fspath(path)}: a figure file must end in .png, .pdf or .svg, got {named}")
    return suffix.lower().lstrip(".")


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Write a matplotlib figure atomically in the format its suffix names, at the figure's dpi."""
    from io import BytesIO

    fmt = figure_format(path)
    buf = BytesIO()
    fig.savefig(buf, format=fmt, dpi="figure")
    atomic_write_bytes(path, buf.getvalue())


def read_text(path: Path, max_bytes: int = MAX_SCENARIO_BYTES) -> str:
    """The UTF-8 text of a file of at most ``max_bytes`` (FileNotFoundError if
    missing, InvalidInput if a directory, not UTF-8 or larger); see io/reading.py."""
    return read_input(path, max_bytes)


def parse(path: Path, text: str, error: type[InvalidInput]) -> Any:
    """Parse ``text`` as JSON for .json files, as YAML (1.2 core schema, bounded) otherwise;
    ``error`` (one line naming the file and the place) when it does not parse. See io/reading.py."""
    return parse_file(path, text, error)


class _FlowListDumper(yaml.SafeDumper):
    """Block style for mappings, flow style for short lists of scalars ([x, y])."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(not isinstance(x, (list, dict)) for x in data) or all(
        isinstance(x, list) and all(not isinstance(y, (list, dict)) for y in x) for x in data
    )
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def dump_yaml(data: Any) -> str:
    """YAML text of plain data: block mappings, [x, y] lists on one line, keys in order."""
    return yaml.dump(data, Dumper=_FlowListDumper, sort_keys=False, width=100)
