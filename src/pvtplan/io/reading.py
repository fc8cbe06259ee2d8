"""Reading input files so that they mean what a reader sees, in bounded time and memory.

- **Size first.** A file is read only up to its kind's size limit (one byte
  more tells that it is larger), so a huge file is refused before any parsing.
- **YAML 1.2 core schema.** PyYAML implements YAML 1.1, where ``1:30`` is 90
  (sexagesimal), ``010`` is 8 (octal), ``yes``/``no``/``on``/``off`` are
  booleans and ``2024-01-01`` a date. Here plain scalars resolve by the YAML
  1.2 core schema only: null (``~``, ``null``, empty), booleans
  (``true``/``false``), integers (decimal, ``0o17``, ``0x1f``), floats (``1.5``,
  ``1e-3``, ``.inf``, ``.nan``); everything else is a string, which the schema
  then reports as a type error naming the field. Tags other than the core ones
  (``!!str``, ``!!int``, ...) are refused.
- **Duplicated keys** are an error naming both lines (YAML) or the key (JSON).
- **Bounded composition.** :func:`parse_yaml` builds the data itself from the
  parser's event stream (no recursion), counting every value as aliases expand
  it and refusing more than :data:`MAX_VALUES` (a "billion laughs" file fails
  at once) or nesting deeper than :data:`MAX_DEPTH`; an alias to a node that
  contains it is refused. :func:`check_shape` applies the same bounds to data
  from JSON or from Python.
- **Numbers a float cannot hold** (``1e400``, ``1e-400``, an integer of 400 or
  5,000 digits) are kept as :class:`OutOfRange`, the literal's text, so that
  the schema reports them as out of range instead of reading inf, 0 or
  failing deep inside int().
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any, Callable

import yaml

from ..errors import InvalidInput

#: Bytes. Scenario files are a few kB (the paper's 12-robot grid: 2 kB); the
#: limit keeps the slowest parse (YAML, about 1 s per MB) to seconds.
MAX_SCENARIO_BYTES = 8 * 1024 * 1024
#: Bytes. Plan files carry every segment of every robot; JSON parses at
#: about 50 MB/s.
MAX_PLAN_BYTES = 64 * 1024 * 1024
#: Nesting levels. A scenario is at most 5 deep (robots, robot, path, point,
#: coordinate); plan statistics a few more.
MAX_DEPTH = 64
#: Values (scalars, lists and mappings, counted as aliases expand them).
MAX_VALUES = 1_000_000

_LIB_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser when installed

_NULL = re.compile(r"(?:~|null|Null|NULL|)\Z")
_TRUE = re.compile(r"(?:true|True|TRUE)\Z")
_FALSE = re.compile(r"(?:false|False|FALSE)\Z")
_INT10 = re.compile(r"[-+]?[0-9]+\Z")
_INT8 = re.compile(r"0o[0-7]+\Z")
_INT16 = re.compile(r"0x[0-9a-fA-F]+\Z")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?\Z")
_INF = re.compile(r"[-+]?\.(?:inf|Inf|INF)\Z")
_NAN = re.compile(r"\.(?:nan|NaN|NAN)\Z")

_CORE = "tag:yaml.org,2002:"
_FLOAT_MAX = sys.float_info.max


class OutOfRange(str):
    """A number literal that no float holds (its text): too large (beyond about
    1.8e308 in size) or too small (a non-zero value that would read as 0)."""

    @property
    def too_large(self) -> bool:
        text = self.lstrip("+-")
        if _INT10.match(text) or _INT8.match(text) or _INT16.match(text):
            return True
        return math.isinf(float(self))

    def __repr__(self) -> str:
        digits = len(self)
        return str.__repr__(self) if digits <= 24 else f"{self[:10]}...{self[-4:]} ({digits} characters)"


class ShapeError(Exception):
    """What makes a file's structure unacceptable; ``line`` (1-based) when known."""

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.line = line


def read_input(path: Path, max_bytes: int) -> str:
    """The UTF-8 text of a file of at most ``max_bytes`` bytes.

    FileNotFoundError when missing; InvalidInput when it is a directory, not
    UTF-8, or larger than ``max_bytes`` (found by reading one byte more, so
    pipes and special files are bounded too).
    """
    try:
        with path.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except IsADirectoryError:
        raise InvalidInput(f"{path}: is a directory, not a file") from None
    if len(data) > max_bytes:
        raise InvalidInput(
            f"{path}: the file is larger than the supported {max_bytes / 2**20:g} MiB (docs/formats.md, input limits)"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InvalidInput(f"{path}: not a UTF-8 text file") from None


# --------------------------------------------------------------------------
# Numbers


def _integer(text: str) -> int | OutOfRange:
    sign = -1 if text.startswith("-") else 1
    body = text.lstrip("+-")
    if _INT8.match(body):
        digits, base = body[2:], 8
    elif _INT16.match(body):
        digits, base = body[2:], 16
    else:
        digits, base = body, 10
    # 1.8e308 has 309 decimal digits; beyond 400 no conversion is needed (and
    # int() refuses more than 4,300 decimal digits)
    if len(digits.lstrip("0")) > 400:
        return OutOfRange(text)
    value = sign * int(digits, base)
    return OutOfRange(text) if abs(value) > _FLOAT_MAX else value


def _float(text: str) -> float | OutOfRange:
    value = float(text)
    if math.isinf(value) or (value == 0.0 and any(c in "123456789" for c in text.split("e")[0].split("E")[0])):
        return OutOfRange(text)
    return value


def _core_scalar(text: str) -> Any:
    """A plain YAML scalar resolved by the YAML 1.2 core schema."""
    if _NULL.match(text):
        return None
    if _TRUE.match(text):
        return True
    if _FALSE.match(text):
        return False
    if _INT10.match(text) or _INT8.match(text) or _INT16.match(text):
        return _integer(text)
    if _FLOAT.match(text):
        return _float(text)
    if _INF.match(text):
        return -math.inf if text.startswith("-") else math.inf
    if _NAN.match(text):
        return math.nan
    return text


def _tagged_scalar(tag: str, text: str, line: int) -> Any:
    if tag == _CORE + "str":
        return text
    resolved = _core_scalar(text)
    kind = {type(None): "null", bool: "bool", int: "int", float: "float", OutOfRange: "float"}.get(type(resolved))
    want = tag.removeprefix(_CORE)
    if want == "float" and kind == "int":
        return float(resolved) if not isinstance(resolved, OutOfRange) else resolved
    if want in ("null", "bool", "int", "float") and kind == want:
        return resolved
    if want in ("null", "bool", "int", "float"):
        raise ShapeError(f"{text[:40]!r} is not a valid !!{want}", line)
    raise ShapeError(f"unsupported tag {tag!r} (only the YAML core tags !!str, !!int, !!float, !!bool, !!null)", line)


# --------------------------------------------------------------------------
# YAML


class _Frame:
    __slots__ = ("value", "anchor", "size", "key", "key_line", "lines", "has_key")

    def __init__(self, value: list[Any] | dict[Any, Any], anchor: str | None) -> None:
        self.value = value
        self.anchor = anchor
        self.size = 1
        self.key: Any = None
        self.key_line = 0
        self.has_key = False
        self.lines: dict[Any, int] = {}


def _string_key(key: Any, line: int) -> str:
    if isinstance(key, (list, dict)):
        raise ShapeError("a mapping key must be a plain value, not a list or a mapping", line)
    if not isinstance(key, str):
        raise ShapeError(f"field names must be strings, got {_key_text(key)}", line)
    return key


def _yaml_events(text: str) -> Any:
    return yaml.parse(text, Loader=_LIB_LOADER)


def parse_yaml(text: str, max_depth: int = MAX_DEPTH, max_values: int = MAX_VALUES) -> Any:
    """The data of one YAML document, composed under the rules in the module docstring.

    Mapping keys must be strings (field names; ``1: x`` or ``null: x`` is
    refused). Raises yaml.YAMLError for syntax errors and ShapeError (with a
    line) for what the rules refuse. An empty document is None.
    """
    stack: list[_Frame] = []
    anchors: dict[str, tuple[Any, int]] = {}  # anchor -> (value, expanded size)
    open_anchors: set[str] = set()
    total = 0
    documents = 0
    root: Any = None

    def add(value: Any, size: int, line: int) -> None:
        nonlocal root
        if not stack:
            root = value
            return
        top = stack[-1]
        top.size += size
        if isinstance(top.value, list):
            top.value.append(value)
        elif not top.has_key:
            top.key, top.key_line, top.has_key = _string_key(value, line), line, True
        else:
            key = top.key
            if key in top.lines:
                raise ShapeError(f"duplicate key {_key_text(key)} (lines {top.lines[key]} and {top.key_line})")
            top.lines[key] = top.key_line
            top.value[key] = value
            top.has_key = False

    for event in _yaml_events(text):
        line = event.start_mark.line + 1 if event.start_mark is not None else 0
        if isinstance(event, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise ShapeError("more than one YAML document (a scenario is one mapping)", line)
            continue
        if isinstance(event, yaml.AliasEvent):
            name = event.anchor
            if name in open_anchors:
                raise ShapeError(f"alias *{name} refers to a node that contains it", line)
            if name not in anchors:
                raise ShapeError(f"alias *{name} names no anchor", line)
            value, size = anchors[name]
            total += size
            if total > max_values:
                raise ShapeError(_too_many(max_values, aliases=True), line)
            add(value, size, line)
            continue
        if isinstance(event, yaml.ScalarEvent):
            total += 1
            if total > max_values:
                raise ShapeError(_too_many(max_values), line)
            tag = event.tag
            if tag is None and event.implicit[0]:
                value = _core_scalar(event.value)
            elif tag is None or tag == "!":
                value = event.value
            else:
                value = _tagged_scalar(tag, event.value, line)
            if event.anchor is not None:
                anchors[event.anchor] = (value, 1)
            add(value, 1, line)
            continue
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            is_seq = isinstance(event, yaml.SequenceStartEvent)
            want = _CORE + ("seq" if is_seq else "map")
            if event.tag not in (None, "!", want):
                raise ShapeError(f"unsupported tag {event.tag!r} (only the YAML core tags)", line)
            total += 1
            if total > max_values:
                raise ShapeError(_too_many(max_values), line)
            if len(stack) >= max_depth:
                raise ShapeError(f"nested more than {max_depth} levels deep", line)
            frame = _Frame([] if is_seq else {}, event.anchor)
            if event.anchor is not None:
                open_anchors.add(event.anchor)
            stack.append(frame)
            continue
        if isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            frame = stack.pop()
            if frame.anchor is not None:
                open_anchors.discard(frame.anchor)
                anchors[frame.anchor] = (frame.value, frame.size)
            add(frame.value, frame.size, line)
            continue
    return root


def _key_text(key: Any) -> str:
    text = repr(key)
    return text if len(text) <= 40 else text[:37] + "..."


def _too_many(limit: int, aliases: bool = False) -> str:
    why = " as its aliases expand" if aliases else ""
    return f"more than the supported {limit:,} values{why} (docs/formats.md, input limits)"


# --------------------------------------------------------------------------
# JSON


def _json_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ShapeError(f"duplicate key {_key_text(key)} in one object")
        out[key] = value
    return out


def _json_int(text: str) -> int | OutOfRange:
    return _integer(text)


def _json_float(text: str) -> float | OutOfRange:
    return _float(text)


def parse_json(text: str, max_depth: int = MAX_DEPTH, max_values: int | None = MAX_VALUES) -> Any:
    """JSON data with duplicate keys refused, out-of-range numbers kept as OutOfRange,
    and the bounds of :func:`check_shape` (``max_values`` None: no walk; the
    caller checks the parts that may nest). Raises json.JSONDecodeError or ShapeError."""
    try:
        data = json.loads(text, object_pairs_hook=_json_pairs, parse_int=_json_int, parse_float=_json_float)
    except RecursionError:
        # the C decoder's own guard, about 1,000 levels
        raise ShapeError(f"nested more than {max_depth} levels deep") from None
    if max_values is not None:
        check_shape(data, max_depth, max_values)
    return data


def check_shape(data: Any, max_depth: int = MAX_DEPTH, max_values: int = MAX_VALUES,
                string_keys: bool = True) -> None:
    """ShapeError when ``data`` nests deeper than ``max_depth``, holds more than
    ``max_values`` values (shared objects counted each time they appear; a
    cycle nests without end) or, with ``string_keys``, has a mapping key that is
    not a string. Iterative: any depth is refused without recursion."""
    count = 0
    todo: list[tuple[Any, int]] = [(data, 0)]
    while todo:
        value, depth = todo.pop()
        count += 1
        if count > max_values:
            raise ShapeError(_too_many(max_values))
        if isinstance(value, dict):
            children: Any = value.values()
            if string_keys:
                for key in value:
                    if not isinstance(key, str):
                        raise ShapeError(f"field names must be strings, got {_key_text(key)}")
        elif isinstance(value, (list, tuple)):
            children = value
        else:
            continue
        if depth >= max_depth:
            raise ShapeError(f"nested more than {max_depth} levels deep")
        todo.extend((child, depth + 1) for child in children)


def parse_file(path: Path, text: str, error: Callable[[str], InvalidInput]) -> Any:
    """Parse ``text`` as JSON for .json files, as YAML otherwise; ``error(message)``
    (one line naming the file and the line) when it does not parse or breaks a rule."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            return parse_json(text)
        except json.JSONDecodeError as exc:
            raise error(f"{path}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
        except ShapeError as exc:
            raise error(f"{path}: {exc.message}") from None
    try:
        return parse_yaml(text)
    except ShapeError as exc:
        where = f"line {exc.line}: " if exc.line else ""
        raise error(f"{path}: {where}{exc.message}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        raise error(f"{path}: not valid YAML: {problem}{where}") from None
