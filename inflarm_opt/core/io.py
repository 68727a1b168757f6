"""Atomic, all-or-nothing output.

Every file is written to a temporary file beside its target and renamed over it. Inside
:func:`transaction`, the renames wait until every output of the command has been rendered: a run
that fails half-way leaves no partial file and never replaces a good one with garbage.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io as _stdio
import json
import os
import re
import shutil
import stat
import sys
import tempfile
from pathlib import Path

from . import signals
from .errors import TaskError
from .results import jsonable

_PENDING: list[list[tuple[Path, Path]]] = []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _figure_formats() -> tuple[str, ...]:
    """The formats matplotlib's Agg canvas writes (its own list; no figure is drawn)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return tuple(sorted(FigureCanvasAgg(Figure()).get_supported_filetypes()))


#: The names of this process's standard descriptors.
_FD_NAMES = {"/dev/stdin": 0, "/dev/stdout": 1, "/dev/stderr": 2}


def _fd_of(path) -> int | None:
    """The descriptor a path names (``/dev/stdout``, ``/dev/fd/3``, ``/proc/self/fd/1``, or a
    link to one), None for any other path: such a name is the stream the shell redirected, to
    be written where the descriptor stands, never replaced (a ``>> log`` through
    ``/dev/stdout`` had been renamed over, the log's old lines lost)."""
    pid = os.getpid()
    own = re.compile(rf"/dev/fd/(\d+)|/proc/(?:self|thread-self|{pid}|{pid}/task/\d+)/fd/(\d+)")

    def named(p):  # the descriptor a path's own spelling names, else None
        if p in _FD_NAMES:
            return _FD_NAMES[p]
        m = own.fullmatch(p)
        return None if m is None else int(m.group(1) or m.group(2))

    try:
        p = os.path.abspath(str(path))
        for _ in range(40):  # the links a name goes through (the kernel's own limit)
            fd = named(p)  # as spelt first (/proc/self resolves to the host's pid in a PID
            if fd is None:  # namespace without its own /proc), then with its folders
                # resolved (a link to /proc/self/fd is /proc/<pid>/fd), not its last part:
                # /proc/self/fd/1 itself is a link to the file the descriptor is
                p = os.path.join(os.path.realpath(os.path.dirname(p)), os.path.basename(p))
                fd = named(p)
            if fd is not None:
                return fd if fd <= MAX_FD else None
            if not os.path.islink(p):
                return None
            p = os.path.normpath(os.path.join(os.path.dirname(p), os.readlink(p)))
    except (OSError, ValueError):
        return None
    return None


#: Larger descriptor numbers name none (the C int they are).
MAX_FD = 2**31 - 1


def _fd_problem(fd: int) -> str | None:
    """Why an output cannot be written to the descriptor ``fd`` (not open, a folder, open for
    reading only), None when it can: said before any work, as for a file name."""
    try:
        st = os.fstat(fd)
        mode = fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_ACCMODE
    except OSError:
        return f"descriptor {fd} is not open"
    if stat.S_ISDIR(st.st_mode):
        return f"descriptor {fd} is a folder, not a file"
    if mode == os.O_RDONLY:
        return f"descriptor {fd} is open for reading only"
    return None


def _open_stream(path, mode: str, **kw):
    """The stream ``path`` opened for writing: a descriptor it names (:func:`_fd_of`) is
    duplicated and written at its own position (appending where the shell appends), after
    Python's own buffered stdout and stderr are flushed; any other stream (a pipe, a device)
    is opened by name."""
    fd = _fd_of(path)
    if fd is None:
        return open(path, mode, **kw)  # noqa: SIM115
    for f in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            f.flush()
    return os.fdopen(os.dup(fd), mode, **kw)


def is_stream(path) -> bool:
    """``-``, a name of one of this process's descriptors (``/dev/stdout``, ``/dev/fd/3``,
    whatever it is redirected to), or an existing target that is not a regular file (a pipe,
    a device): written to directly, never replaced."""
    if str(path) == "-":
        return True
    fd = _fd_of(path)
    if fd is not None:
        try:
            os.fstat(fd)
            return True
        except (OSError, OverflowError):  # not open: the name leads nowhere
            return False
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return False
    return not stat.S_ISREG(st.st_mode) and not stat.S_ISDIR(st.st_mode)


def is_stdout(path) -> bool:
    """``-``, or a name of the file standard output is (``/dev/stdout``, ``/proc/self/fd/1``,
    the file or pipe it is redirected to)."""
    if path is None:
        return False
    if str(path) == "-":
        return True
    try:
        a, b = os.stat(path), os.fstat(sys.stdout.fileno())
    except (OSError, ValueError, AttributeError, _stdio.UnsupportedOperation):
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _is_null(path) -> bool:
    """Whether ``path`` is the null device (outputs there interleave harmlessly)."""
    try:
        a, b = os.stat(path), os.stat(os.devnull)
    except (OSError, ValueError):
        return False
    return stat.S_ISCHR(a.st_mode) and a.st_rdev == b.st_rdev


def check_output_path(path, *, figure: bool = False) -> Path:
    """The output path, or a TaskError when it cannot be written: a folder, a missing or
    unwritable parent folder (none is created), an unwritable file, an unknown figure format."""
    text = str(path)
    if "\x00" in text:
        raise TaskError("the path contains a NUL byte", source=text.replace("\x00", "\\0"))
    if not text:
        raise TaskError("an empty output path: give a file name", source="''")
    fd = _fd_of(text)
    if fd is not None and (why := _fd_problem(fd)):
        raise TaskError(why, source=text)
    if is_stream(text):
        return Path(text)
    try:
        return _checked_output(text, figure)
    except OSError as e:  # a name too long for the file system, a loop of links
        raise TaskError(f"cannot write: {e.strerror or e}", source=text) from None


def _checked_output(text: str, figure: bool) -> Path:
    path = Path(text)
    if path.is_dir():
        raise TaskError("is a folder, not a file name", source=text)
    if text.endswith(os.sep) or (os.altsep and text.endswith(os.altsep)) or \
            os.path.basename(text) in (".", ".."):  # Path() drops a trailing "/" and "/."
        raise TaskError("ends with a slash (or /. or /..), which names a folder: give a file"
                        " name", source=text)
    target = Path(os.path.realpath(path))  # write through a link, into its target's folder
    parent = target.parent
    if not parent.exists():
        raise TaskError(f"the folder {parent} does not exist (it is not created)", source=text)
    if not parent.is_dir():
        raise TaskError(f"cannot create it: {parent} is a file", source=text)
    if str(parent) == "/dev" and not target.exists():  # devices live there, not results
        raise TaskError("will not make a new file in /dev (a device there is written as a"
                        " stream)", source=text)
    if not os.access(parent, os.W_OK) or not can_create_in(parent):
        raise TaskError(f"cannot write into {parent}", source=text)
    if target.exists() and not os.access(target, os.W_OK):
        raise TaskError("the file exists and is not writable", source=text)
    if figure:
        fmt = path.suffix.lstrip(".").lower() or "png"
        formats = _figure_formats()
        if fmt not in formats:
            raise TaskError(f"unsupported figure format '{fmt}' (use one of:"
                            f" {', '.join(formats)})", source=text)
    return path


def can_create_in(folder: Path) -> bool:
    """Whether a file can be made in ``folder`` (tried: ``os.access`` says yes to root even
    where nothing can be made, in /proc or /sys)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".inflarm-probe-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    return True


def file_id(path):
    """(device, inode) of an existing file, else None: two names of one file (a hard link)
    share it."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def check_outputs(outputs, inputs=()) -> None:
    """Before any work: every output writable (see :func:`check_output_path`), no two outputs
    the same file, and no output one of the inputs (after resolving links).

    ``outputs``: (option, path, is_figure) triples (path None: not asked for); ``inputs``:
    (what, path) pairs.
    """
    seen, ids = {}, {}
    for what, path in inputs:
        if path is not None and not is_stream(path):
            seen[os.path.realpath(path)] = what
            if (fid := file_id(path)) is not None:
                ids[fid] = what
    on_stdout = None
    for option, path, figure in outputs:
        if path is not None and not str(path):
            raise TaskError("an empty output path: give a file name", key=option)
        if path is not None and is_stdout(path) and not _is_null(path):  # one output on it
            if on_stdout is not None:
                raise TaskError(f"{option} and {on_stdout} would both write to standard"
                                " output (one of them to a file)", source=str(path))
            on_stdout = option
        if path is None:
            continue
        fd = _fd_of(path)
        if fd is not None:  # a descriptor: checked as one, and by the file it may be
            check_output_path(path, figure=figure)  # redirected to (an input, an output)
            if (fid := file_id(path)) is not None and stat.S_ISREG(os.stat(path).st_mode):
                if same := ids.get(fid):
                    raise TaskError(f"{option} would overwrite {same}", source=str(path))
                ids[fid] = f"the {option} output"
            continue
        if is_stream(path):
            continue
        check_output_path(path, figure=figure)
        real = os.path.realpath(path)
        same = seen.get(real) or ids.get(file_id(path))  # the same name, or a hard link
        if same:
            raise TaskError(f"{option} would overwrite {same}", source=str(path))
        seen[real] = f"the {option} output"
        if (fid := file_id(path)) is not None:
            ids[fid] = seen[real]


def _temp_beside(path) -> tuple[Path, Path]:
    """A new temporary file beside ``path``'s target (links are written through) with the
    mode of the file it will replace: (temporary, target)."""
    path = Path(os.path.realpath(check_output_path(path)))
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    except OSError as e:
        raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None
    os.close(fd)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    os.chmod(tmp, mode)
    return Path(tmp), path


def _copy_to_stream(tmp: Path, path) -> None:
    """The bytes of ``tmp`` onto standard output (``-``) or the stream ``path``."""
    try:
        with open(tmp, "rb") as src:
            if str(path) == "-":
                sys.stdout.flush()
                try:
                    shutil.copyfileobj(src, sys.stdout.buffer)
                    sys.stdout.buffer.flush()
                except BrokenPipeError:  # a reader that stopped early (| head): as for text
                    if hasattr(sys.stdout, "broken"):  # the command's pipe-safe stdout
                        sys.stdout.broken = True
                        return
                    raise
            else:
                with _named_write_errors(path), _open_stream(path, "wb") as dst:
                    shutil.copyfileobj(src, dst)
    except OSError as e:
        raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None


def _replace(tmp: Path, path: Path) -> None:
    """``tmp`` onto ``path``: renamed over it (atomic), unless ``path`` has other names (hard
    links), which a rename would leave on the old content: then its bytes are written into
    the file itself (every name sees them; that write is not atomic) and ``tmp`` removed."""
    try:
        links = os.stat(path).st_nlink
    except FileNotFoundError:
        links = 1
    if links <= 1:
        os.replace(tmp, path)
        return
    with open(tmp, "rb") as src, open(path, "r+b") as dst:
        dst.truncate(0)
        shutil.copyfileobj(src, dst)
    os.unlink(tmp)


def _land(tmp: Path, path: Path) -> None:
    """Rename ``tmp`` over ``path`` now, or at the end of the enclosing transaction."""
    if _PENDING:
        _PENDING[-1].append((tmp, path))
        return
    try:
        signals.finishing()
        _replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if not isinstance(e, OSError):
            raise
        raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``'s target (links are written through); it
    replaces the target on success (at the end of the enclosing :func:`transaction`, if any),
    keeping the mode of the file it replaces. For ``-`` or a stream target (/dev/stdout, a
    pipe, /dev/null) the temporary file is in the system's temporary folder and its bytes are
    copied to the stream on success: a device is never replaced by a file."""
    if str(path) == "-" or is_stream(path):
        fd, name = tempfile.mkstemp(prefix=".inflarm-stream-")
        os.close(fd)
        try:
            yield Path(name)
            _copy_to_stream(Path(name), path)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(name)
        return
    tmp, path = _temp_beside(path)
    try:
        yield tmp
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _land(tmp, path)


class Spool:
    """An output written while the job runs (a long log's rows), in bounded memory.

    The text goes to a temporary file (beside the target; for ``-`` or a stream target, in
    the system's temporary folder); :meth:`commit` puts it in place (renamed over a regular
    file at the end of the enclosing :func:`transaction`, copied to a stream) and leaving the
    ``with`` block without a commit (a failed run, a signal) removes it: nothing partial is
    ever seen. ``path=None``: an anonymous scratch file, read back with :meth:`chunks`.
    """

    def __init__(self, path=None):
        self.path, self.stream, self.target = path, path is not None and is_stream(path), None
        if path is None or self.stream:
            fd, tmp = tempfile.mkstemp(prefix=".inflarm-", suffix=".part")
            os.close(fd)
            self.tmp = Path(tmp)
        else:
            self.tmp, self.target = _temp_beside(path)
        self.file = open(self.tmp, "w", encoding="utf-8", newline="")  # noqa: SIM115
        self.done = False

    def _fault(self, e: OSError) -> TaskError:
        return TaskError(f"cannot write: {e.strerror or e}",
                         source=str(self.path if self.path is not None else self.tmp))

    def write(self, text: str) -> None:
        try:
            self.file.write(text)
        except OSError as e:  # a full disk: the environment, named with the path
            raise self._fault(e) from None

    def chunks(self, size: int = 1 << 20):
        """The text written so far, block by block."""
        try:
            if not self.file.closed:
                self.file.flush()
        except OSError as e:
            raise self._fault(e) from None
        with open(self.tmp, encoding="utf-8", newline="") as f:
            while block := f.read(size):
                yield block

    def commit(self) -> None:
        try:
            self.file.close()
        except OSError as e:
            raise self._fault(e) from None
        self.done = True
        if self.target is not None:
            _land(self.tmp, self.target)
            return
        try:
            if self.path == "-":
                for block in self.chunks():
                    sys.stdout.write(block)
            else:  # a stream: a full device named as any write error (it was an internal one)
                with _named_write_errors(self.path), \
                        _open_stream(self.path, "w", encoding="utf-8", newline="") as out:
                    for block in self.chunks():
                        out.write(block)
        finally:
            self.discard()

    def discard(self) -> None:
        self.file.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.tmp)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if not self.done or exc[0] is not None:
            self.discard()
        return False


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
    pending = _PENDING.pop()
    try:
        if pending:
            signals.finishing()  # all of them land now, whatever signal comes after this
        for tmp, path in pending:
            _replace(tmp, path)
    except BaseException as e:
        for tmp, _ in pending:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        if isinstance(e, OSError):
            raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None
        raise


def _reader_gone(path) -> bool:
    """Whether a closed pipe on ``path`` is standard output's reader stopping early (``|
    head``), however the path spells it: the command's pipe-safe stdout then goes quiet and the
    run goes on, writing its files (a broken pipe to ``/dev/stdout`` had failed the run)."""
    if hasattr(sys.stdout, "broken") and is_stdout(path):
        sys.stdout.broken = True
        return True
    return False


@contextlib.contextmanager
def _named_write_errors(path):
    """An OSError while writing (a full disk or device, a quota, a closed pipe) as the one-line
    error that names the path; standard output's reader stopping early is no error."""
    try:
        yield
    except BrokenPipeError as e:
        if not _reader_gone(path):
            raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None
    except OSError as e:
        raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None


def write_binary(path, write) -> None:
    """``write(f)`` into ``path`` opened for binary writing, atomically (as
    :func:`atomic_path`); a write error names the path."""
    with _named_write_errors(path), atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)


def write_text(path, text: str) -> None:
    """Write ``text`` atomically; ``-`` means stdout, and a stream target (``/dev/stdout``, a
    pipe) is written to directly."""
    if str(path) == "-":
        sys.stdout.write(text)
        return
    if is_stream(path):
        with _named_write_errors(path), _open_stream(path, "w", encoding="utf-8") as f:
            f.write(text)
        return
    with atomic_path(path) as tmp:
        try:
            tmp.write_text(text, encoding="utf-8")
        except OSError as e:  # a full disk, a quota: the environment, named with the path
            raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None


def to_json(obj) -> str:
    return json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n"


def write_json(path, obj) -> None:
    """Serialize ``obj`` (results with ``to_dict``, arrays, dicts) and write it atomically;
    an object with ``json_chunks()`` is written piece by piece (a log's every reading)."""
    if hasattr(obj, "json_chunks"):
        write_text_chunks(path, obj.json_chunks())
        return
    write_text(path, to_json(obj))


def write_text_chunks(path, chunks) -> None:
    """Write the strings of ``chunks`` one after the other, atomically (as :func:`write_text`),
    never holding them all."""
    if str(path) == "-":
        for c in chunks:
            sys.stdout.write(c)
        return
    if is_stream(path):
        with _named_write_errors(path), _open_stream(path, "w", encoding="utf-8") as f:
            for c in chunks:
                f.write(c)
        return
    with atomic_path(path) as tmp:
        try:
            with open(tmp, "w", encoding="utf-8") as f:
                for c in chunks:
                    f.write(c)
        except OSError as e:
            raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None


def _csv_lines(f, header, rows):
    w = csv.writer(f, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([repr(float(v)) if isinstance(v, float) else v for v in row])


def write_csv(path, header, rows) -> None:
    """Write a header line and rows atomically (numbers with full precision), streamed: the
    rows (an iterable) go to the temporary file one by one, never all in memory."""
    if str(path) == "-":
        _csv_lines(sys.stdout, header, rows)
        return
    if is_stream(path):
        with _named_write_errors(path), _open_stream(path, "w", encoding="utf-8", newline="") as f:
            _csv_lines(f, header, rows)
        return
    with atomic_path(path) as tmp:
        try:
            with open(tmp, "w", encoding="utf-8", newline="") as f:
                _csv_lines(f, header, rows)
        except OSError as e:
            raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None


def save_figure(fig, path) -> None:
    """``fig.savefig`` atomically; the format comes from the file's extension."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise TaskError(f"unsupported figure format '{fmt}' (use one of:"
                        f" {', '.join(sorted(supported))})", source=str(path))
    with atomic_path(path) as tmp:
        try:
            fig.savefig(tmp, format=fmt, dpi=120, bbox_inches="tight")
        except OSError as e:
            raise TaskError(f"cannot write: {e.strerror or e}", source=str(path)) from None
