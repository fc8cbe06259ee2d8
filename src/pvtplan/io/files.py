"""Reading and writing files: atomic writes, text and YAML/JSON parsing, figures.

Every file pvtplan writes goes through :func:`atomic_write_text` or
:func:`atomic_write_bytes`: a reader never sees a half-written file, and a
failed write leaves the previous file untouched.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from ..errors import InvalidInput

if TYPE_CHECKING:  # only whoever draws a figure imports matplotlib
    from matplotlib.figure import Figure


def _new_file_mode() -> int:
    # mkstemp creates 0600 files; a plan or figure should get the usual
    # permissions (0666 minus the umask), as open() would give it.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never a part.

    The bytes go to a temporary file in the same directory, are flushed to
    disk, and the temporary file then replaces ``path`` (os.replace). On any
    failure the temporary file is removed and ``path`` is left as it was.
    The parent directory must exist (FileNotFoundError otherwise).
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = _new_file_mode()
    fd, tmp_name = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, mode)
        os.replace(tmp_name, target)
    except BaseException:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Text version of :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode(encoding))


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


def read_text(path: Path) -> str:
    """The UTF-8 text of a file (FileNotFoundError if missing, InvalidInput if not readable as text)."""
    try:
        return path.read_text(encoding="utf-8")
    except IsADirectoryError:
        raise InvalidInput(f"{path}: is a directory, not a file") from None
    except UnicodeDecodeError:
        raise InvalidInput(f"{path}: not a UTF-8 text file") from None


class YamlLoader(yaml.SafeLoader):
    """YAML with YAML 1.2 floats: PyYAML follows YAML 1.1, where ``1e-3`` (no
    dot) is a string, which is exactly how people write p_eps."""


YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*)?(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"""),
    list("-+0123456789."),
)


def parse(path: Path, text: str, error: type[InvalidInput]) -> Any:
    """Parse ``text`` as JSON for .json files, as YAML otherwise; ``error`` (one
    line naming the file and the place) when it does not parse."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise error(f"{path}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    try:
        return yaml.load(text, Loader=YamlLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        raise error(f"{path}: not valid YAML: {problem}{where}") from None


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
