"""Strict readers for task-file sections: every error names the file and the key path."""

from __future__ import annotations

import math
import re
from pathlib import Path

import yaml

from .errors import TaskError

MISSING = object()
#: Numbers beyond this magnitude are refused: no quantity of this arm is near it, and the
#: maths would overflow (r^3, the DH products) before it could say why.
MAX_MAGNITUDE = 1e12
#: YAML 1.2 floats: PyYAML (YAML 1.1) reads 5e-4 or 1e3 as strings.
_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)


class _Loader(yaml.SafeLoader):
    """Safe loader with YAML 1.2 floats that refuses duplicate keys."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, (str, int, float, bool)):
                continue  # unhashable keys are refused by the base class
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in
                                   yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def load_yaml(path) -> dict:
    """Read a YAML mapping with the safe loader; TaskError on any problem."""
    path = Path(path)
    if path.is_dir():
        raise TaskError("is a folder, not a file", source=str(path))
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise TaskError("file not found", source=str(path)) from None
    except UnicodeDecodeError:
        raise TaskError("not a UTF-8 text file", source=str(path)) from None
    except OSError as e:
        raise TaskError(f"cannot read file ({e.strerror or e.__class__.__name__})",
                        source=str(path)) from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or "invalid YAML"
        raise TaskError(f"YAML syntax error{where}: {problem}", source=str(path)) from None
    except RecursionError:
        raise TaskError("YAML nested too deeply", source=str(path)) from None
    if not isinstance(data, dict):
        raise TaskError("the file must hold a YAML mapping (key: value lines)", source=str(path))
    return data


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class Section:
    """One mapping of a task file, with its source and key path, read strictly.

    Parameters
    ----------
    data : object
        What YAML gave for this section (must be a mapping).
    source : str
        The file it came from.
    path : str
        Its key path ("" for the top level, "task", "robot.links[0]").
    allowed, required : iterables of str
        Allowed keys (others are errors) and the keys that must be present.
    """

    def __init__(self, data, source, path, allowed, required=()):
        self.source, self.path = source, path
        if not isinstance(data, dict):
            raise TaskError("must be a mapping of keys to values", source, path or None)
        self.data = data
        for key in data:
            if key not in allowed:
                shown = key if isinstance(key, str) and key.isprintable() else repr(key)
                raise TaskError(
                    f"unknown key (allowed: {', '.join(sorted(allowed))})", source,
                    self.key(shown))
        for key in required:
            if key not in data:
                raise TaskError("missing required key", source, self.key(key))

    def key(self, key, index=None) -> str:
        k = f"{self.path}.{key}" if self.path else str(key)
        return k if index is None else f"{k}[{index}]"

    def error(self, key, message, index=None) -> TaskError:
        return TaskError(message, self.source, self.key(key, index))

    def has(self, key) -> bool:
        return key in self.data

    def _check_number(self, v, key, index, positive, minimum, maximum, integer):
        if not _is_number(v):
            raise self.error(key, f"must be a number, got {type(v).__name__} {v!r}", index)
        try:
            f = float(v)
        except OverflowError:
            f = math.inf
        if not math.isfinite(f):
            raise self.error(key, f"must be finite, got {v if math.isnan(f) else 'inf'}", index)
        if abs(f) > MAX_MAGNITUDE:
            raise self.error(key, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got {f:g}",
                             index)
        if integer and (float(v) != int(v)):
            raise self.error(key, f"must be a whole number, got {v}", index)
        if positive and not v > 0:
            raise self.error(key, f"must be positive, got {v}", index)
        if minimum is not None and v < minimum:
            raise self.error(key, f"must be at least {minimum}, got {v}", index)
        if maximum is not None and v > maximum:
            raise self.error(key, f"must be at most {maximum}, got {v}", index)
        return int(v) if integer else float(v)

    def number(self, key, default=MISSING, *, positive=False, minimum=None, maximum=None,
               integer=False):
        """A finite number (bools and strings are rejected)."""
        if key not in self.data:
            if default is MISSING:
                raise self.error(key, "missing required key")
            return default
        return self._check_number(self.data[key], key, None, positive, minimum, maximum, integer)

    def vector(self, key, length=None, default=MISSING, *, positive=False, minimum=None,
               min_length=1):
        """A list of finite numbers, of exactly ``length`` entries when given."""
        if key not in self.data:
            if default is MISSING:
                raise self.error(key, "missing required key")
            return default
        v = self.data[key]
        if not isinstance(v, list):
            n = f"{length} numbers" if length else "a list of numbers"
            raise self.error(key, f"must be a list of {n}, got {type(v).__name__}")
        if length is not None and len(v) != length:
            raise self.error(key, f"must have {length} entries, got {len(v)}")
        if len(v) < min_length:
            raise self.error(key, f"must have at least {min_length} entries, got {len(v)}")
        return tuple(self._check_number(x, key, i, positive, minimum, None, False)
                     for i, x in enumerate(v))

    def rows(self, key, width, min_rows=1):
        """A list of rows of ``width`` finite numbers (errors name ``key[i][j]``)."""
        rows = self.data[key]
        if not isinstance(rows, list) or len(rows) < min_rows:
            raise self.error(key, f"must be a list of at least {min_rows} rows of {width}"
                                  " numbers")
        out = []
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != width:
                raise self.error(key, f"must be a list of {width} numbers, got {row!r}", i)
            out.append([self._check_number(v, key, f"{i}][{j}", False, None, None, False)
                        for j, v in enumerate(row)])
        return out

    def string(self, key, choices=None, default=MISSING) -> str:
        if key not in self.data:
            if default is MISSING:
                raise self.error(key, "missing required key")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise self.error(key, f"must be a string, got {type(v).__name__}")
        if choices is not None and v not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}, got {v!r}")
        return v

    def section(self, key, allowed, required=()) -> Section:
        return Section(self.data[key], self.source, self.key(key), allowed, required)

    def sections(self, key, allowed, required=(), length=None) -> list[Section]:
        v = self.data[key]
        if not isinstance(v, list) or (length is not None and len(v) != length):
            n = f"{length} " if length else ""
            raise self.error(key, f"must be a list of {n}mappings")
        return [Section(item, self.source, self.key(key, i), allowed, required)
                for i, item in enumerate(v)]

    def file(self, key) -> Path:
        """A path relative to the task file's folder, which must exist."""
        rel = self.string(key)
        p = (Path(self.source).parent / rel) if not Path(rel).is_absolute() else Path(rel)
        if p.is_dir():
            raise self.error(key, f"is a folder, not a file: {p}")
        if not p.is_file():
            raise self.error(key, f"file not found: {p}")
        return p


def _csv_number(text: str, source: str, line: int, column: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise TaskError(f"column {column}: not a number: {text!r}", source,
                        f"line {line}") from None
    if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
        raise TaskError(f"column {column}: must be finite and at most {MAX_MAGNITUDE:g} in"
                        f" magnitude, got {text}", source, f"line {line}")
    return v


def read_csv(path, headers) -> tuple[tuple[str, ...], list[int], list[list[float]]]:
    """A numeric CSV under one of the accepted ``headers`` (tuples of column names).

    Lines that are blank or start with '#' (after spaces) are skipped; a UTF-8 byte-order mark
    is allowed. Returns (header, line numbers, rows).

    Raises
    ------
    TaskError
        Naming the file and the line (1-based, as an editor counts) of the first problem:
        unreadable file, bad header, short or long rows, non-numeric or non-finite cells.
    """
    source = str(path)
    if Path(path).is_dir():
        raise TaskError("is a folder, not a CSV file", source)
    try:
        lines = Path(path).read_text(encoding="utf-8-sig").splitlines()
    except FileNotFoundError:
        raise TaskError("file not found", source) from None
    except UnicodeDecodeError:
        raise TaskError("not a UTF-8 text file", source) from None
    except OSError as e:
        raise TaskError(f"cannot read file ({e.strerror or e.__class__.__name__})",
                        source) from None
    header, numbers, rows = None, [], []
    for n, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text or text.startswith("#"):
            continue
        cells = [c.strip() for c in text.split(",")]
        if header is None:
            if tuple(cells) not in headers:
                raise TaskError(f"bad header {text!r}; expected "
                                + " or ".join(",".join(h) for h in headers), source, f"line {n}")
            header = tuple(cells)
            continue
        if len(cells) != len(header):
            raise TaskError(f"row has {len(cells)} value(s), expected {len(header)}"
                            f" ({','.join(header)})", source, f"line {n}")
        rows.append([_csv_number(c, source, n, name) for c, name in zip(cells, header)])
        numbers.append(n)
    if header is None:
        raise TaskError("no header line: expected " + " or ".join(",".join(h) for h in headers),
                        source)
    if not rows:
        raise TaskError("no data rows after the header", source)
    return header, numbers, rows
