"""Atomic, all-or-nothing output.

Every file is written to a temporary file beside its target and renamed over it. Inside
:func:`transaction`, the renames wait until every output of the command has been rendered: a run
that fails half-way leaves no partial file and never replaces a good one with garbage.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import sys
import tempfile
from pathlib import Path

from .errors import TaskError
from .results import jsonable

_PENDING: list[list[tuple[Path, Path]]] = []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_path(path) -> Path:
    """The output path, or a TaskError when it cannot be a file (a folder, a file as folder)."""
    path = Path(path)
    if path.is_dir():
        raise TaskError("is a folder, not a file name", source=str(path))
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise TaskError(f"cannot create it: {parent} is a file", source=str(path))
            if not os.access(parent, os.W_OK):
                raise TaskError(f"cannot write into {parent}", source=str(path))
            break
    return path


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; it replaces ``path`` on success (at the end of
    the enclosing :func:`transaction`, if any)."""
    path = check_output_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        yield Path(tmp)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if _PENDING:
        _PENDING[-1].append((Path(tmp), path))
    else:
        os.replace(tmp, path)


@contextlib.contextmanager
def transaction():
    """Group writes: all of them land, or none does."""
    _PENDING.append([])
    try:
        yield
    except BaseException:
        for tmp, _ in _PENDING.pop():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    for tmp, path in _PENDING.pop():
        os.replace(tmp, path)


def write_text(path, text: str) -> None:
    """Write ``text`` atomically; ``-`` means stdout."""
    if str(path) == "-":
        sys.stdout.write(text)
        return
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def to_json(obj) -> str:
    return json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n"


def write_json(path, obj) -> None:
    """Serialize ``obj`` (results with ``to_dict``, arrays, dicts) and write it atomically."""
    write_text(path, to_json(obj))


def write_csv(path, header, rows) -> None:
    """Write a header line and rows atomically (numbers with full precision)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([repr(float(v)) if isinstance(v, float) else v for v in row])
    write_text(path, buf.getvalue())


def save_figure(fig, path) -> None:
    """``fig.savefig`` atomically; the format comes from the file's extension."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise TaskError(f"unsupported figure format '{fmt}' (use one of:"
                        f" {', '.join(sorted(supported))})", source=str(path))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=120, bbox_inches="tight")
