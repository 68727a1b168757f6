"""Strict readers for task-file sections: every error names the file and the key path."""

from __future__ import annotations

import contextlib
import math
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .errors import MAX_MAGNITUDE, TaskError, _cap, _short, path_text

MISSING = object()
#: Largest task or robot file, bytes: a task file is a few hundred bytes; the cap keeps a
#: crafted file from exhausting the machine before it is refused.
MAX_YAML_BYTES = 1 << 20
#: Largest CSV (bench data, motor log), bytes: a 5-million-row log is about 600 MB.
MAX_CSV_BYTES = 2 << 30
#: Largest list in a task file (a path's waypoints, tested pressures, per-sample loads).
MAX_LIST = 10_000
#: Most commas and lines in a task or robot file, counted before it is parsed: PyYAML's parser
#: took 46 s and 400 MB on a 1 MiB file of 524,160 list entries before the list limit could
#: refuse it. A path of MAX_LIST waypoints and as many per-sample loads has 60,000 (3.6 s).
MAX_YAML_SEPARATORS = 100_000
#: YAML 1.2 core schema scalars (PyYAML implements YAML 1.1, where 010 is octal 8, 1:30 is
#: base 60, 1_0 is 10, yes/no/on/off are booleans and 5e-4 is a string).
_INT_12 = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)
_BOOL_12 = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_NUMBER_12 = re.compile(f"{_FLOAT_12.pattern}|{_INT_12.pattern}", re.X)  # what !!float takes
#: CSV numbers: plain ASCII decimal or scientific notation.
_CSV_NUMBER = re.compile(r"^[-+]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
                         r"|nan|NaN|NAN|inf|Inf|INF|infinity|Infinity)$", re.ASCII)

_KINDS_OF_FILE = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
                  (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                  (stat.S_ISSOCK, "a socket"))


#: Bytes read from input files since the process started (a fault test counts them: a refused
#: file must cost at most its limit, never the whole device).
_BYTES_READ = [0]


def bytes_read() -> int:
    """Bytes read from task, robot and CSV files so far in this process."""
    return _BYTES_READ[0]


def _check_regular(path, kind: str, max_bytes: int) -> str:
    """``path`` as a string when it is a regular file of at most ``max_bytes``; TaskError
    otherwise. Devices, FIFOs and sockets are refused before they are opened (they could
    block or never end)."""
    source = str(path)
    if "\x00" in source:
        raise TaskError("the path contains a NUL byte", source=source.replace("\x00", "\\0"))
    try:
        st = os.stat(source)
    except FileNotFoundError:
        raise TaskError("file not found", source=source) from None
    except OSError as e:
        raise TaskError(f"cannot read file ({e.strerror or e.__class__.__name__})",
                        source=source) from None
    for test, what in _KINDS_OF_FILE:
        if test(st.st_mode):
            raise TaskError(f"is {what}, not a regular {kind} file", source=source)
    if st.st_size > max_bytes:
        raise TaskError(f"is {st.st_size:,} bytes; a {kind} file may have at most"
                        f" {max_bytes:,} bytes", source=source)
    return source


def _too_big(source, kind, max_bytes) -> TaskError:
    return TaskError(f"has more than {max_bytes:,} bytes (the limit for a {kind} file)",
                     source=source)


#: While :func:`recording_reads` is on: the files :func:`read_text_file` read, in order.
_READS: list | None = None


@contextlib.contextmanager
def recording_reads():
    """The files :func:`read_text_file` reads inside the block (a list, filled as they are
    read): a task's robot file and the robot files it names in turn are inputs that no
    output may overwrite."""
    global _READS
    outer, _READS = _READS, []
    try:
        yield _READS
    finally:
        inner, _READS = _READS, outer
        if outer is not None:
            outer.extend(inner)


def read_text_file(path, kind: str, max_bytes: int) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes``; TaskError otherwise.

    The size is checked before the file is read, and at most ``max_bytes + 1`` bytes are read
    (a file that grows while it is read is refused too).
    """
    source = _check_regular(path, kind, max_bytes)
    try:
        with open(source, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise TaskError(f"cannot read file ({e.strerror or e.__class__.__name__})",
                        source=source) from None
    _BYTES_READ[0] += len(data)
    if _READS is not None:
        _READS.append(source)
    if len(data) > max_bytes:
        raise _too_big(source, kind, max_bytes)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise TaskError("not a UTF-8 text file", source=source) from None


def _core_scalar(loader, node, pattern, what):
    """The text of a scalar that must be a YAML 1.2 core ``what``: an explicit tag
    (``!!float 1:30``) would otherwise bring back YAML 1.1's base-60 and underscored numbers,
    read as 90 and 172."""
    text = loader.construct_scalar(node)
    if not pattern.match(text):
        raise yaml.constructor.ConstructorError(
            None, None, f"{_short(text)} is not a YAML 1.2 {what}", node.start_mark)
    return text


def _construct_float_12(loader, node):
    text = _core_scalar(loader, node, _NUMBER_12, "number")
    if text.startswith(("0o", "0x")):
        try:
            return float(_construct_int_12(loader, node))
        except OverflowError:  # (!!float 0xfff...: past the largest float)
            raise yaml.constructor.ConstructorError(
                None, None, "a number beyond the largest float (about 1.8e308)",
                node.start_mark) from None
    if text.lstrip("+-").lower() in (".inf", ".nan"):  # YAML's spelling of Python's inf, nan
        text = text.replace(".", "", 1)
    return float(text)


def _construct_bool_12(loader, node):
    return _core_scalar(loader, node, _BOOL_12, "boolean").lower() == "true"


#: A whole number of more digits than this (any base) is refused while the file is read: no
#: value here comes near (the largest float has 309), and Python cannot print an int of more
#: than 4,300 decimal digits (a 4,000-digit hex number had been an internal error).
MAX_INT_DIGITS = 1000


def _construct_int_12(loader, node):
    text = _core_scalar(loader, node, _INT_12, "whole number")
    digits = len(text.lstrip("+-").removeprefix("0o").removeprefix("0x"))
    if digits > MAX_INT_DIGITS:
        raise yaml.constructor.ConstructorError(
            None, None, f"a whole number of {digits:,} digits (far beyond any value here)",
            node.start_mark)
    try:
        if text.startswith("0o"):
            return int(text[2:], 8)
        if text.startswith("0x"):
            return int(text[2:], 16)
        return int(text, 10)
    except ValueError:  # past Python's limit on the digits of an int
        raise yaml.constructor.ConstructorError(
            None, None, f"a whole number of {len(text):,} digits (far beyond any value here)",
            node.start_mark) from None


class _Loader(yaml.SafeLoader):
    """Safe loader with the YAML 1.2 core schema that refuses duplicate keys and aliases."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, "YAML aliases (*name) are not allowed in task files",
                event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, (str, int, float, bool)):
                continue  # unhashable keys are refused by the base class
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {_short(key)}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


#: YAML 1.1 resolvers that the 1.2 core schema has not: its int, float and bool (replaced
#: below), and its timestamps (2024-01-01 is a string, a file name), the merge key << and the
#: value key = (plain keys, so an unknown one is named as such).
_YAML11 = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:bool",
           "tag:yaml.org,2002:timestamp", "tag:yaml.org,2002:merge", "tag:yaml.org,2002:value")
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag not in _YAML11]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", _BOOL_12, list("tTfF"))
_Loader.add_implicit_resolver("tag:yaml.org,2002:int", _INT_12, list("-+0123456789"))
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
_Loader.add_constructor("tag:yaml.org,2002:int", _construct_int_12)
_Loader.add_constructor("tag:yaml.org,2002:float", _construct_float_12)
_Loader.add_constructor("tag:yaml.org,2002:bool", _construct_bool_12)


def load_yaml(path) -> dict:
    """Read a YAML mapping with the safe loader; TaskError on any problem."""
    if not isinstance(path, (str, os.PathLike)):
        raise TaskError(f"must be a file's path (a str or a Path), got {type(path).__name__}",
                        key="path")
    path = Path(path)
    text = read_text_file(path, "YAML", MAX_YAML_BYTES)
    seps = text.count(",") + text.count("\n")
    if seps > MAX_YAML_SEPARATORS:
        raise TaskError(f"{seps:,} commas and lines, more than a task or robot file holds (at"
                        f" most {MAX_YAML_SEPARATORS:,}; lists have at most {MAX_LIST:,}"
                        " entries): refused before it is parsed", source=str(path))
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or "invalid YAML"
        if isinstance(e, yaml.reader.ReaderError) and isinstance(e.position, int):
            # a character YAML does not take (a control character): where, and which
            at = min(max(e.position, 0), len(text))
            line = text.count("\n", 0, at) + 1
            where = f" at line {line}, column {at - (text.rfind(chr(10), 0, at) + 1) + 1}"
            problem = f"the character #x{e.character:04x} ({e.reason})" \
                if isinstance(e.character, int) else e.reason or problem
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
                shown = _cap(key, 80) if isinstance(key, str) and key.isprintable() else \
                    _short(key)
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
            raise self.error(key, f"must be a number, got {type(v).__name__} {_short(v)}", index)
        if isinstance(v, int) and abs(v) > MAX_MAGNITUDE:  # a whole number: finite, however long
            raise self.error(key, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got"
                                  f" {_short(v)}", index)
        f = float(v)
        if not math.isfinite(f):
            raise self.error(key, f"must be finite, got {v if math.isnan(f) else 'inf'}", index)
        if abs(f) > MAX_MAGNITUDE:
            raise self.error(key, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got"
                                  f" {float(f)!r}", index)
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
            n = f"{length} numbers" if length else "numbers"
            raise self.error(key, f"must be a list of {n}, got {type(v).__name__}")
        if length is not None and len(v) != length:
            raise self.error(key, f"must have {length} entries, got {len(v):,}")
        if len(v) > MAX_LIST:
            raise self.error(key, f"has {len(v):,} entries; a list may have at most"
                                  f" {MAX_LIST:,}")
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
        if len(rows) > MAX_LIST:
            raise self.error(key, f"has {len(rows):,} rows; a list may have at most"
                                  f" {MAX_LIST:,}")
        out = []
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != width:
                raise self.error(key, f"must be a list of {width} numbers, got {_short(row)}", i)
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
            raise self.error(key, f"must be one of {', '.join(choices)}, got {_short(v)}")
        return v

    def flag(self, key, default: bool = False) -> bool:
        """A true/false key."""
        v = self.data.get(key, default)
        if not isinstance(v, bool):
            raise self.error(key, f"must be true or false, got {_short(v)}")
        return v

    def section(self, key, allowed, required=()) -> Section:
        return Section(self.data[key], self.source, self.key(key), allowed, required)

    def sections(self, key, allowed, required=(), length=None) -> list[Section]:
        v = self.data[key]
        if not isinstance(v, list) or (length is not None and len(v) != length):
            n = f"{length} " if length else ""
            raise self.error(key, f"must be a list of {n}mappings")
        if len(v) > MAX_LIST:
            raise self.error(key, f"has {len(v):,} entries; a list may have at most"
                                  f" {MAX_LIST:,}")
        return [Section(item, self.source, self.key(key, i), allowed, required)
                for i, item in enumerate(v)]

    def file(self, key) -> Path:
        """A path relative to the task file's folder, which must exist."""
        rel = self.string(key)
        p = (Path(self.source).parent / rel) if not Path(rel).is_absolute() else Path(rel)
        name = path_text(p)
        try:
            mode = os.stat(p).st_mode
        except (FileNotFoundError, NotADirectoryError):
            raise self.error(key, f"file not found: {name}") from None
        except (OSError, ValueError) as e:
            raise self.error(key, f"cannot read {name}: {getattr(e, 'strerror', None) or e}") \
                from None
        if stat.S_ISDIR(mode):
            raise self.error(key, f"is a folder, not a file: {name}")
        for test, what in _KINDS_OF_FILE:
            if test(mode):
                raise self.error(key, f"is {what}, not a regular file: {name}")
        return p


def _csv_number(text: str, source: str, line: int, column: str) -> float:
    if not _CSV_NUMBER.match(text):
        raise TaskError(f"column {column}: not a plain decimal number: {_short(text)}", source,
                        f"line {line}")
    v = float(text)
    if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
        raise TaskError(f"column {column}: must be finite and at most {MAX_MAGNITUDE:g} in"
                        f" magnitude, got {_cap(text.strip(), 80)}", source, f"line {line}")
    return v


#: A CSV line longer than this is refused (its row is read a line at a time: a 600 MB line
#: had taken 1.8 GB), and a data row longer than MAX_CSV_ROW_BYTES (a chunk's rows are held
#: together: 300 rows padded to 1 MiB each had taken 949 MB; a chunk is now at most 64 MiB).
MAX_CSV_LINE_BYTES = 1 << 20
MAX_CSV_ROW_BYTES = 1 << 10
#: Data rows per chunk of :func:`iter_csv`.
CSV_CHUNK_ROWS = 65_536
_CELL = (rb"[ \t]*[-+]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
         rb"|nan|NaN|NAN|inf|Inf|INF|infinity|Infinity)[ \t]*")


@dataclass(frozen=True)
class CsvChunk:
    """Consecutive data rows of a numeric CSV: ``values`` (rows, columns) and the 1-based
    line number of each row (as an editor counts)."""

    header: tuple
    lines: np.ndarray
    values: np.ndarray


def _row_error(text: bytes, header, source, n) -> TaskError:
    """The precise message for a data line the fast pattern refused."""
    try:
        line = text.decode("utf-8")
    except UnicodeDecodeError:
        return TaskError("not UTF-8 text", source, f"line {n}")
    cells = [c.strip(" \t") for c in line.split(",")]
    if len(cells) != len(header):
        return TaskError(f"row has {len(cells)} value(s), expected {len(header)}"
                         f" ({','.join(header)})", source, f"line {n}")
    for c, name in zip(cells, header):
        _csv_number(c, source, n, name)
    return TaskError("not a row of plain decimal numbers", source, f"line {n}")


def _values(rows: list, numbers: list, header, source) -> np.ndarray:
    flat = np.fromiter(map(float, b",".join(rows).split(b",")), float,
                       count=len(rows) * len(header))
    values = flat.reshape(len(rows), len(header))
    bad = ~(np.abs(values) <= MAX_MAGNITUDE)  # also NaN
    if bad.any():
        i, j = np.argwhere(bad)[0]
        _csv_number(rows[i].decode().split(",")[j].strip(" \t"), source, numbers[i], header[j])
    return values


def iter_csv(path, headers, chunk_rows: int = CSV_CHUNK_ROWS):
    """The data rows of a numeric CSV under one of the accepted ``headers`` (tuples of
    column names), :class:`CsvChunk` by chunk of at most ``chunk_rows`` rows: a log of any
    length is read in bounded memory.

    Lines end at \\n (and \\r\\n) only: \\v, \\f or U+2028 inside a line are its content, so
    line numbers stay the ones an editor shows. Lines that are blank or start with '#' (after
    spaces) are skipped; a UTF-8 byte-order mark is allowed. Cells are plain ASCII decimal or
    scientific numbers, finite and at most :data:`MAX_MAGNITUDE` in magnitude.

    Raises
    ------
    TaskError
        Naming the file and the line of the first problem (the chunks before it have been
        yielded): unreadable file, bad header, short or long rows, non-numeric or non-finite
        cells, no header, no data rows.
    """
    source = _check_regular(path, "CSV", MAX_CSV_BYTES)
    header, row_rx, rows, numbers, total, any_rows = None, None, [], [], 0, False
    try:
        f = open(source, "rb")  # noqa: SIM115 (closed below; a generator)
    except OSError as e:
        raise TaskError(f"cannot read file ({e.strerror or e.__class__.__name__})",
                        source=source) from None
    with f:
        for n, raw in enumerate(iter(lambda: f.readline(MAX_CSV_LINE_BYTES + 3), b""), start=1):
            # binary lines end at b"\n" only; a line is read at most its limit at a time
            if len(raw.rstrip(b"\r\n")) > MAX_CSV_LINE_BYTES:
                raise TaskError(f"longer than {MAX_CSV_LINE_BYTES:,} bytes, far more than any"
                                " row, header or comment here: refused unread", source,
                                f"line {n}")
            total += len(raw)
            _BYTES_READ[0] += len(raw)
            if total > MAX_CSV_BYTES:
                raise _too_big(source, "CSV", MAX_CSV_BYTES)
            if n == 1 and raw.startswith(b"\xef\xbb\xbf"):
                raw = raw[3:]
            text = raw.rstrip(b"\n")
            if text.endswith(b"\r"):
                text = text[:-1]
            text = text.strip(b" \t")
            if not text or text.startswith(b"#"):
                continue
            if header is not None and len(text) > MAX_CSV_ROW_BYTES:
                raise TaskError(f"a row of {len(text):,} bytes, more than {MAX_CSV_ROW_BYTES:,}:"
                                " a row of numbers is far shorter", source, f"line {n}")
            if header is not None and row_rx.match(text):
                rows.append(text)
                numbers.append(n)
                if len(rows) == chunk_rows:
                    yield CsvChunk(header, np.array(numbers), _values(rows, numbers, header,
                                                                      source))
                    any_rows, rows, numbers = True, [], []
                continue
            if header is not None:
                raise _row_error(text, header, source, n)
            try:
                cells = tuple(c.strip(" \t") for c in text.decode("utf-8").split(","))
            except UnicodeDecodeError:
                raise TaskError("not UTF-8 text", source, f"line {n}") from None
            if cells not in headers:
                raise TaskError(f"bad header {_short(text.decode())}; expected "
                                + " or ".join(",".join(h) for h in headers), source, f"line {n}")
            header = cells
            row_rx = re.compile(_CELL + b"(?:," + _CELL + b")" + f"{{{len(header) - 1}}}".encode()
                                + rb"\Z")
    if header is None:
        raise TaskError("no header line: expected " + " or ".join(",".join(h) for h in headers),
                        source)
    if rows:
        yield CsvChunk(header, np.array(numbers), _values(rows, numbers, header, source))
    elif not any_rows:
        raise TaskError("no data rows after the header", source)


def read_csv(path, headers) -> tuple[tuple[str, ...], list[int], list[list[float]]]:
    """A whole numeric CSV (see :func:`iter_csv` for the rules): (header, line numbers,
    rows).

    Raises
    ------
    TaskError
        Naming the file and the line (1-based, as an editor counts) of the first problem.
    """
    header, numbers, rows = None, [], []
    for chunk in iter_csv(path, headers):
        header = chunk.header
        numbers.extend(chunk.lines.tolist())
        rows.extend(chunk.values.tolist())
    return header, numbers, rows
