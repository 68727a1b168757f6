"""Strict readers for task-file sections: every error names the file and the key path."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from ..errors import TaskError

MISSING = object()


def load_yaml(path) -> dict:
    """Read a YAML mapping with the safe loader; TaskError on any problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TaskError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as e:
        raise TaskError(f"cannot read file ({e.__class__.__name__})", source=str(path)) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or "invalid YAML"
        raise TaskError(f"YAML syntax error{where}: {problem}", source=str(path)) from None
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
                raise TaskError(
                    f"unknown key (allowed: {', '.join(sorted(allowed))})", source, self.key(key)
                )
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
        if not math.isfinite(v):
            raise self.error(key, f"must be finite, got {v}", index)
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
        if not p.is_file():
            raise self.error(key, f"file not found: {p}")
        return p
