"""Compiled square solves: Newton unrolled in SX, generated as C, built once per machine.

The square systems of this model (a pose: 3 position equations and one equilibrium per spring
in the joint angles; a reading: the motor torques and the equilibrium in the load and the
springs) are solved by a fixed number of damped Newton steps written out symbolically
(:func:`newton_steps`), so that one CasADi Function holds the guess and the whole solve.

:func:`compiled` turns such a Function into C with CasADi's code generator, compiles it with
the system C compiler into a cache folder and loads it with ``casadi.external``:

* the cache folder is ``$INFLARM_CACHE_DIR``, else ``$XDG_CACHE_HOME/inflarm-opt``, else
  ``~/.cache/inflarm-opt``; a build is keyed by the generated C (the Function's structure: the
  robot's numbers are inputs, so one build serves every robot of a structure), the CasADi
  version, the compiler and its flags;
* ``$INFLARM_COMPILE`` chooses when: ``background`` (the default) starts the build in a
  thread and answers with CasADi's in-process evaluation until the library is ready (a short
  job never waits on a first compile; the next call, or the next run, uses the library);
  ``wait`` builds before answering (benchmarks, batch jobs, ``inflarm export``); ``off``
  never compiles;
* one build per library and machine: a lock file ``.lock-KEY`` in the cache, made
  exclusively and holding the build's pid (a lock whose process is gone, or older than
  :data:`STALE_BUILD_S`, is taken over); a run that finds another's build answers in-process
  until the library lands (``wait``: waits for it);
* no compiler (``$CC``, else ``gcc``, else ``cc``) or a failed build: CasADi's in-process
  evaluation, with a one-line notice on stderr (once per process), never an error;
* the cache does not grow without end: a library's modification time is its last use (a
  load touches it, at most hourly), and when a build starts the libraries unused for
  :data:`EVICT_UNUSED_S` are removed, then, while the libraries pass
  :data:`CACHE_LIMIT_BYTES`, the least recently used (never one used within
  :data:`EVICT_KEEP_RECENT_S`, nor one this process has loaded). Every source version of the
  package has keys of its own, so the old ones go this way. Only the cache's own files are
  ever removed (libraries named ``NAME-<20 hex digits>.so``, build folders
  ``.build-<8 characters>``): a cache folder shared with other files keeps them;
* a library's SHA-256 sits next to it (``KEY.sha256``, written by the build, or by the
  first load where the build machine had no ``sha256sum``): a library whose bytes changed
  since (a damaged disk, a file copied over it) is removed and built again with a notice,
  never loaded (flipped code would crash the process on every run).

:func:`path_of` says which path a Function runs on ("compiled C" or "in-process"); results
report it in their solver info.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import re
import shlex
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import casadi as ca

#: Flags of the build: -O1 compiles the unrolled Newton steps 2-3x faster than -O2 and runs
#: them as fast (measured on the pose system: 8 steps, 15,760 instructions).
CFLAGS = ("-O1", "-shared", "-fPIC")
#: Flags for a C source longer than :data:`LARGE_SOURCE_CHARS`: gcc's optimizer takes minutes
#: and gigabytes on one huge generated function. A 3-hinge beam arm's payload check (4.1 MB
#: of C) took 144 s and 2.1 GB at -O1, 10.6 s and 0.8 GB at -O0; its -O0 code runs 2.6x
#: slower (187 against 71 us a call), still 5x faster than CasADi's in-process evaluation.
#: A 6-hinge pose Newton (1.6 MB): 30 s at -O1, 3.7 s at -O0. The default arm's sources are
#: all below 0.2 MB.
LARGE_CFLAGS = ("-O0", "-shared", "-fPIC")
LARGE_SOURCE_CHARS = 1_000_000
#: The flags' rule, in every library's key.
_FLAGS_RULE = (f"{' '.join(CFLAGS)}; above {LARGE_SOURCE_CHARS} characters"
               f" {' '.join(LARGE_CFLAGS)}")


def cflags(src: str) -> tuple[str, ...]:
    """The compiler flags for the C source ``src`` (:data:`CFLAGS`, or :data:`LARGE_CFLAGS`
    for a source longer than :data:`LARGE_SOURCE_CHARS`)."""
    return LARGE_CFLAGS if len(src) > LARGE_SOURCE_CHARS else CFLAGS

#: What INFLARM_COMPILE may say.
MODES = ("background", "wait", "off")

_LOCK = threading.Lock()
_BUILT: dict[str, ca.Function] = {}  # key -> loaded external
_BUILDING: dict[str, threading.Thread] = {}
_NOTICED: set[str] = set()
_COMPILED_NAMES: set[int] = set()  # id() of the externals we loaded
_UNLOADABLE: set[str] = set()  # keys whose library would not load (this process)


#: Step lengths a Newton step tries, longest first (a backtracking line search: the longest
#: that lowers |g|^2 by the Armijo fraction is taken, else the shortest).
STEP_LENGTHS = (1.0, 0.5, 0.25, 0.125, 0.0625)
ARMIJO = 1e-4
#: A Newton step is skipped once max |g| is at or below this: a converged column costs one
#: comparison per remaining step (the callers' goals are 1e-12 and above).
CONVERGED = 1e-13


def newton_steps(name: str, residual: ca.Function, steps: int, guess: ca.Function | None = None,
                 check_start: bool = True, anchor_radius: float | None = None):
    """A Function ``(x0, p) -> (x, r)`` of up to ``steps`` Newton steps on ``residual(x, p) =
    0``, ``r`` the largest |residual| at ``x``; with ``guess`` (a Function ``p -> x0``) the
    Function is ``p -> (x, r)``, the guess inside it; a ``guess`` of two inputs
    ``(x0, p) -> start`` completes or corrects the given start (the Function stays
    ``(x0, p) -> (x, r)``).

    Each step is damped like CasADi's own Newton rootfinder: of the lengths
    :data:`STEP_LENGTHS` the longest that lowers |g|^2 by the Armijo fraction (undamped Newton
    diverges from the undeflected arm on soft springs under a large load). The steps are
    written out as an MX Function of conditional calls into SX pieces (the Newton direction
    with the full step's trial, and one trial step of a shorter length): a shorter length is
    only evaluated when the longer ones were refused, and the steps after convergence
    (max |g| <= :data:`CONVERGED`) are skipped, so a warm start that converges in two steps costs two, and the generated C is small
    (compiles in under a second). A singular Jacobian gives non-finite numbers (the caller's
    checks refuse them; a non-finite column takes no further steps). ``check_start`` False:
    the first step runs without the start's residual being asked (one residual evaluation
    less, for a guess that is rarely a root already: the exported estimation). With
    ``anchor_radius`` the Function takes a third input, a known root ``a``
    (``(x0, p, a) -> (x, r)``), and stops stepping once max |x - a| <= ``anchor_radius``: a
    root search's start on its way to a root already known costs no more steps (an
    infinite ``a`` never stops one)."""
    nx, npar = residual.size1_in(0), residual.size1_in(1)
    xs, ps, ds = ca.SX.sym("x", nx), ca.SX.sym("p", npar), ca.SX.sym("d", nx)
    g = residual(xs, ps)
    d = ca.solve(ca.jacobian(g, xs), g)
    g1 = residual(xs - d, ps)
    # the Newton direction and the full step's trial in one piece (the usual case)
    full = ca.Function(f"{name}_full", [xs, ps],
                       [d, ca.sumsqr(g), xs - d, ca.sumsqr(g1), ca.norm_inf(g1)], {"cse": True})
    a = ca.SX.sym("a")
    ga = residual(xs - a * ds, ps)
    trial = ca.Function(f"{name}_trial", [xs, ds, ps, a],
                        [xs - a * ds, ca.sumsqr(ga), ca.norm_inf(ga)], {"cse": True})

    def mx(*sizes):
        return [ca.MX.sym(f"i{k}", n) for k, n in enumerate(sizes)]

    def pick(k, level, x, d, p, n0, xa, na, ra):
        """(xa, ra) when length k lowers |g|^2 enough, else ``level`` (the shorter ones)."""
        syms = mx(nx, nx, npar, 1, nx, 1)
        take = ca.Function(f"{name}_take", syms, syms[-2:])
        switch = ca.Function.if_else(f"{name}_length{k}", take, level)
        return switch(na < (1 - ARMIJO * STEP_LENGTHS[k]) * n0, x, d, p, n0, xa, ra)

    # the backtracking, shortest length first: level k tries STEP_LENGTHS[k] and, refused,
    # calls level k + 1; every level has the signature (x, d, p, n0, x_in, r_in)
    level = None
    for k in reversed(range(1, len(STEP_LENGTHS))):
        x, d, p, n0, xi, ri = mx(nx, nx, npar, 1, nx, 1)
        xa, na, ra = trial(x, d, p, STEP_LENGTHS[k])
        out = [xa, ra] if level is None else pick(k, level, x, d, p, n0, xa, na, ra)
        level = ca.Function(f"{name}_search{k}", [x, d, p, n0, xi, ri], out)
    x, p, r = mx(nx, npar, 1)
    d, n0, x1, n1, r1 = full(x, p)
    step = ca.Function(f"{name}_step", [x, p, r], pick(0, level, x, d, p, n0, x1, n1, r1))
    keep = ca.Function(f"{name}_keep", [x, p, r], [x, r])
    maybe = ca.Function.if_else(f"{name}_maybe", step, keep)
    x0, p = mx(nx, npar)
    own = guess is not None and guess.n_in() == 1  # the guess replaces x0 as an input
    start = x0 if guess is None else guess(p) if own else guess(x0, p)
    x, r = start, ca.norm_inf(residual(start, p)) if check_start else ca.MX(math.inf)
    known = None if anchor_radius is None else ca.MX.sym("anchor", nx)
    for _ in range(int(steps)):
        go = r > CONVERGED
        if known is not None:
            go = ca.logic_and(go, ca.norm_inf(x - known) > float(anchor_radius))
        x, r = maybe(go, x, p, r)
    inputs = ([p] if own else [x0, p]) + ([] if known is None else [known])
    return ca.Function(name, inputs, [x, r])


def mode() -> str:
    """``$INFLARM_COMPILE`` (one of :data:`MODES`); unset, ``background``; another value,
    ``background`` with a notice."""
    raw = os.environ.get("INFLARM_COMPILE", "background")
    m = raw.strip().lower() or "background"
    if m not in MODES:
        _notice("mode", f"INFLARM_COMPILE={raw!r} is not one of {', '.join(MODES)};"
                        " compiling in the background")
        return "background"
    return m


def cache_dir() -> Path:
    """Where compiled libraries are kept (see the module docstring)."""
    env = os.environ.get("INFLARM_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "inflarm-opt"


def compiler() -> str | None:
    """The C compiler to use, or None: ``$CC``, else gcc, else cc, found on PATH."""
    for cc in (os.environ.get("CC"), "gcc", "cc"):
        if cc and shutil.which(cc):
            return shutil.which(cc)
    return None


@functools.lru_cache(maxsize=8)
def _compiler_id(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else cc
    except (OSError, subprocess.SubprocessError):
        return cc


def _notice(kind: str, text: str) -> None:
    if kind not in _NOTICED:
        _NOTICED.add(kind)
        print(f"inflarm: note: {text}", file=sys.stderr)


def _source(fn: ca.Function) -> str:
    cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    cg.add(fn)
    return cg.dump()


def _key(fn: ca.Function, cc: str) -> tuple[str, str]:
    src = _source(fn)
    h = hashlib.sha256("\n".join([src, ca.__version__, _compiler_id(cc), _FLAGS_RULE])
                       .encode()).hexdigest()[:20]
    return f"{fn.name()}-{h}", src


#: A build folder older than this (s) is debris of a build that was killed: removed.
STALE_BUILD_S = 3600
#: The names of the cache's own files: a library (KEY.so), its digest, a build folder
#: (:func:`tempfile.mkdtemp`'s 8 characters). Nothing else in the folder is touched.
OWN_LIBRARY = re.compile(r"[A-Za-z0-9_]+-[0-9a-f]{20}\.so")
OWN_BUILD = re.compile(r"\.build-[a-z0-9_]{8}")


def _sweep(folder: Path) -> None:
    now = time.time()
    for d in folder.glob(".build-*"):
        with contextlib.suppress(OSError):
            if OWN_BUILD.fullmatch(d.name) and d.is_dir() and \
                    now - d.stat().st_mtime > STALE_BUILD_S:
                shutil.rmtree(d, ignore_errors=True)


def _digest_path(so: Path) -> Path:
    return so.with_suffix(".sha256")


def _digest(so: Path) -> str:
    h = hashlib.sha256()
    with open(so, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _unchanged(so: Path) -> bool:
    """Whether the library's bytes are those its digest file records (a library without one
    gets one now: its first load vouches for it)."""
    digest = _digest(so)
    mark = _digest_path(so)
    try:
        want = mark.read_text()[:64]
    except FileNotFoundError:
        with contextlib.suppress(OSError):  # a cache this user cannot write: unchecked
            tmp = mark.with_name(f".{mark.name}.{os.getpid()}")
            tmp.write_text(digest + "\n")
            os.replace(tmp, mark)
        return True
    except OSError:
        return True
    return want == digest


def _remove(so: Path) -> None:
    """A library and its digest (OSError when the library cannot be removed)."""
    so.unlink()
    with contextlib.suppress(OSError):
        _digest_path(so).unlink()


#: A library not loaded by any run for this long (s) is removed when a build starts.
EVICT_UNUSED_S = 30 * 86400
#: Past this total size of libraries (bytes), the least recently used are removed when a
#: build starts (the article's arm's set is about 17 MB; a beam arm's payload check alone 4 MB).
CACHE_LIMIT_BYTES = 512 * 2**20
#: ... but never one used within this long (s): another run may be loading it now.
EVICT_KEEP_RECENT_S = 3600
#: A load marks its library used (its modification time) when the mark is older than this (s).
TOUCH_AFTER_S = 3600


def _touch(so: Path) -> None:
    """Mark a library used now (its mtime: :func:`_evict` removes the unused ones first)."""
    with contextlib.suppress(OSError):  # a cache this user cannot write: left as it is
        if time.time() - so.stat().st_mtime > TOUCH_AFTER_S:
            os.utime(so)


def _evict(folder: Path, keep: str) -> list[Path]:
    """Remove the libraries unused for :data:`EVICT_UNUSED_S`, then the least recently used
    while the rest pass :data:`CACHE_LIMIT_BYTES` (never ``keep``'s, one this process has
    loaded, or one used within :data:`EVICT_KEEP_RECENT_S`; those count towards the limit).
    Returns the paths removed."""
    now = time.time()
    mine = set(_BUILT.copy()) | {keep}  # (no _LOCK: a background build calls this holding it)
    libs, total = [], 0
    for so in folder.glob("*.so"):
        if not OWN_LIBRARY.fullmatch(so.name):
            continue
        with contextlib.suppress(OSError):
            st = so.stat()
            total += st.st_size
            if so.stem not in mine:
                libs.append((st.st_mtime, st.st_size, so))
    libs.sort(key=lambda t: t[0])  # least recently used first
    removed = []
    for mtime, size, so in libs:
        age = now - mtime
        if age <= EVICT_UNUSED_S and (total <= CACHE_LIMIT_BYTES or age <= EVICT_KEEP_RECENT_S):
            continue
        with contextlib.suppress(OSError):
            _remove(so)
            removed.append(so)
            total -= size
    return removed


def _lock(folder: Path, key: str) -> Path:
    return folder / f".lock-{key}"


def _stale(lock: Path) -> bool:
    """Whether a build lock was left by a build that is gone: its process (the pid inside)
    has ended, or, after :data:`LOCK_GRACE_S`, the lock holds no pid (a run killed between
    making it and writing it) or a pid whose command line does not name the library (a pid
    reused by another process, after a reboot or from another PID namespace sharing the cache:
    the build's shell names its key in its command), or it is older than
    :data:`STALE_BUILD_S`."""
    try:
        age = time.time() - lock.stat().st_mtime
        text = lock.read_text().strip()
    except OSError:
        return True  # removed meanwhile: free
    if age > STALE_BUILD_S:
        return True
    if not text.isdigit():
        return age > LOCK_GRACE_S
    try:
        os.kill(int(text), 0)
    except ProcessLookupError:
        return True
    except OSError:
        pass
    if age > LOCK_GRACE_S:
        key = lock.name[len(".lock-"):]
        try:
            cmd = Path(f"/proc/{int(text)}/cmdline").read_bytes()
        except OSError:
            return False  # no /proc (another OS), or the process just ended: wait
        return key.encode() not in cmd
    return False


#: A build lock younger than this (s) is trusted whatever it holds: the run that made it may
#: not have written its pid yet, or not yet started the build that names the library.
LOCK_GRACE_S = 10.0


def _claim(folder: Path, key: str) -> bool:
    """Whether this process may build ``key``: no other live build of it on this machine
    (a lock file made exclusively in the cache; one left by a dead build is taken over), so
    that several runs, or a map's workers, started together build each library once."""
    lock = _lock(folder, key)
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            try:  # this process's pid until the build's own replaces it: never an empty lock
                os.write(fd, f"{os.getpid()}\n".encode())
            finally:
                os.close(fd)
            return True
        except FileExistsError:
            if not _stale(lock):
                return False
            with contextlib.suppress(OSError):
                lock.unlink()
        except OSError:
            return True  # no lock possible here: build anyway (the build says if it fails)
    return False


#: :func:`_spawn`'s answer when another process is building the same library.
BUSY = "busy"


#: Where the build script's own tools (rm, mv, cat, sha256sum) are, after the user's PATH: a
#: PATH without them (an absolute CC) had left every build half done.
SYSTEM_PATH = ("/usr/bin", "/bin")


def _build_env() -> dict:
    path = os.environ.get("PATH", "")
    extra = [d for d in SYSTEM_PATH if d not in path.split(os.pathsep)]
    return {**os.environ, "PATH": os.pathsep.join([p for p in [path] if p] + extra)}


def _spawn(key: str, src: str, cc: str, folder: Path):
    """Start compiling ``src`` into ``folder/key.so``; the compiler process, or None when it
    could not start (a notice says why).

    The compiler runs in its own session, writes into a private build folder and renames the
    library into place when done, so a build outlives the short run that started it (the next
    run finds the library) and a half-written library is never seen. It is started before
    this returns: a run that exits at once has still launched it.
    """
    target = folder / f"{key}.so"
    lock = _lock(folder, key)
    tmp = proc = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not _claim(folder, key):
            return BUSY
        _sweep(folder)
        _evict(folder, key)
        tmp = Path(tempfile.mkdtemp(dir=folder, prefix=".build-"))
        c, so = tmp / f"{key}.c", tmp / f"{key}.so"
        c.write_text(src)
        cmd = " ".join(shlex.quote(a) for a in [cc, *cflags(src), str(c), "-o", str(so),
                                                 "-lm"])
        q = shlex.quote
        mark, tmark = _digest_path(target), tmp / "digest"
        # the digest lands before the library (a stale one goes: the first load writes it)
        script = (f"{cmd} 2> {q(str(tmp / 'errors'))} && rm -f {q(str(mark))} &&"
                  f" {{ {{ sha256sum {q(str(so))} > {q(str(tmark))} && mv -f {q(str(tmark))}"
                  f" {q(str(mark))}; }} 2>/dev/null || true; }} && mv -f {q(str(so))}"
                  f" {q(str(target))}; status=$?; [ $status -ne 0 ] &&"
                  f" cat {shlex.quote(str(tmp / 'errors'))} >&2; rm -rf {shlex.quote(str(tmp))}"
                  f" {shlex.quote(str(lock))}; exit $status")
        proc = subprocess.Popen(["/bin/sh", "-c", script], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                start_new_session=True, env=_build_env())
        with contextlib.suppress(OSError):  # the build's process: a lock it outlives is stale
            if lock.exists():
                lock.write_text(f"{proc.pid}\n")
        return proc
    except BaseException as e:  # the lock is this process's: released (a signal too), and
        # the build folder with what was written of the source (a full disk had left a
        # partial .c behind for an hour), unless the build runs (it removes its own)
        if proc is None:
            with contextlib.suppress(OSError):
                lock.unlink()
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
        if not isinstance(e, (OSError, subprocess.SubprocessError)):
            raise
        why = getattr(e, "strerror", None) or e
        _notice("build", f"compiling {key} in {folder} failed ({why}); using CasADi's"
                         " in-process evaluation")
        return None


def _finish(proc, key: str, folder: Path) -> Path | None:
    """Wait for a build of :func:`_spawn`; the library, or None (with a notice)."""
    target = folder / f"{key}.so"
    if proc is BUSY:  # another process builds it: wait for its library (or its end)
        t0 = time.time()
        while not target.exists() and not _stale(_lock(folder, key)) and \
                time.time() - t0 < BUILD_WAIT_S:
            time.sleep(0.1)
        return target if target.exists() else None
    if proc is None:
        return None
    try:
        _, err = proc.communicate(timeout=600)
    except (OSError, subprocess.SubprocessError) as e:
        _notice("build", f"compiling {key} failed ({e}); using CasADi's in-process evaluation")
        return None
    if proc.returncode != 0 or not target.exists():
        why = " ".join((err or "").split())[:200] or \
            f"the compiler exited with status {proc.returncode}"  # (one line)
        _notice("build", f"compiling {key} failed ({why}); using CasADi's in-process"
                         " evaluation")
        return None
    return target


def _build(key: str, src: str, cc: str, folder: Path) -> Path | None:
    """Compile now: :func:`_spawn`, then :func:`_finish`."""
    target = folder / f"{key}.so"
    if target.exists():
        return target
    proc = _spawn(key, src, cc, folder)
    built = _finish(proc, key, folder)
    if built is None and proc is BUSY:  # the other build ended without a library: once here
        proc = _spawn(key, src, cc, folder)
        built = None if proc is BUSY else _finish(proc, key, folder)
        if proc is BUSY:
            _notice("build", f"another process is still building {key}; using CasADi's"
                             " in-process evaluation")
    return built


#: At most this long (s) a run waits for another process's build of a library it needs.
BUILD_WAIT_S = 600


def _intact(so: Path) -> bool:
    """Whether an ELF library is whole: its section headers (written last) end within the
    file. A library cut short (a full disk, a partial copy) would map pages past its end, and
    the process dies of SIGBUS when the loader touches them; other formats are left to the
    loader."""
    try:
        with open(so, "rb") as f:
            head = f.read(64)
            size = os.fstat(f.fileno()).st_size
    except OSError:
        return False
    if head[:4] != b"\x7fELF":
        return True
    if len(head) < 64 or head[4] not in (1, 2) or head[5] not in (1, 2):
        return False
    end = "<" if head[5] == 1 else ">"
    if head[4] == 2:  # 64-bit: e_shoff at 0x28, e_shentsize and e_shnum at 0x3a
        shoff, (shentsize, shnum) = (struct.unpack_from(end + "Q", head, 0x28)[0],
                                     struct.unpack_from(end + "HH", head, 0x3A))
    else:
        shoff, (shentsize, shnum) = (struct.unpack_from(end + "I", head, 0x20)[0],
                                     struct.unpack_from(end + "HH", head, 0x2E))
    return shoff == 0 or shoff + shentsize * shnum <= size  # (none: left to the loader)


def _load(key: str, name: str, so: Path) -> ca.Function | None:
    """The library's Function, or None with a notice when it cannot be loaded (a damaged,
    truncated or foreign file in the cache, or one whose bytes changed since its digest was
    taken: removed, so that the next run builds it again)."""
    if key in _UNLOADABLE:
        return None
    try:
        if not _intact(so):
            raise RuntimeError("truncated")
        try:
            if not _unchanged(so):
                raise RuntimeError("changed")
        except OSError:
            raise RuntimeError("unreadable") from None
        ext = ca.external(name, str(so))
    except RuntimeError:  # CasADi's message names the last of the paths it tried: not kept
        if not so.exists():  # removed meanwhile (another run's eviction): built again
            return None
        try:
            _remove(so)
            done = "removed"
        except OSError:  # not ours to remove: not tried again in this process
            _UNLOADABLE.add(key)
            done = "left"
        _notice("load", f"cannot load {so} (damaged, or built for another machine); {done},"
                        " using CasADi's in-process evaluation")
        return None
    with _LOCK:
        _BUILT[key] = ext
        _COMPILED_NAMES.add(id(ext))
    _touch(so)
    return ext


@functools.lru_cache(maxsize=1)
def _package_digest() -> str:
    """A digest of the package's source: a recipe's key changes whenever the code that builds
    its Function could have."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def _recipe_key(name: str, recipe, cc: str) -> str:
    h = hashlib.sha256("\n".join([repr(recipe), _package_digest(), ca.__version__,
                                   _compiler_id(cc), _FLAGS_RULE]).encode()).hexdigest()
    return f"{name}-{h[:20]}"


class Compiled:
    """A Function that runs as compiled C once its library is built, in-process until then.

    Give it the Function (its key is a digest of the generated C), or a ``factory`` that
    builds it with its ``name`` and a ``recipe`` (a repr-stable description, e.g. the name
    and the structure: the key is a digest of it and of the package's source), so that a run
    that finds the library never builds the SX graph at all.

    ``function`` is the best one available now; :meth:`wait` blocks until the build (if any)
    has finished. Call it like a ``casadi.Function`` (``compiled(x0, p)``), or pass
    ``function`` to :func:`~inflarm_opt.core.nlp.evaluate_batch`.
    """

    def __init__(self, fn: ca.Function | None = None, how: str | None = None, *, factory=None,
                 name: str | None = None, recipe=None):
        self._fn, self._factory = fn, factory
        self.name = fn.name() if fn is not None else name
        self.key = None
        self._ext = None
        how = how or mode()
        cc = compiler() if how != "off" else None
        if how == "off":
            return
        if cc is None:
            _notice("compiler", "no C compiler found (gcc or $CC); solving with CasADi's"
                                " in-process evaluation")
            return
        if fn is not None:
            self.key, src = _key(fn, cc)
        else:
            self.key, src = _recipe_key(self.name, recipe, cc), None
        folder = cache_dir()
        so = folder / f"{self.key}.so"
        with _LOCK:
            if self.key in _BUILT:
                self._ext = _BUILT[self.key]
                return
        if so.exists():
            self._ext = _load(self.key, self.name, so)
            if self._ext is not None:
                return
        src = src if src is not None else _source(self.source_function)
        if how == "wait":
            built = _build(self.key, src, cc, folder)
            if built is not None:
                self._ext = _load(self.key, self.name, built)
            return
        with _LOCK:
            thread = _BUILDING.get(self.key)
            if thread is None:  # the compiler starts now; a thread only waits for it
                proc = _spawn(self.key, src, cc, folder)
                thread = threading.Thread(target=_finish, args=(proc, self.key, folder),
                                          daemon=True, name=f"inflarm-cc-{self.key}")
                _BUILDING[self.key] = thread
                thread.start()
        self._thread = thread

    @property
    def source_function(self) -> ca.Function:
        """The SX Function (built on first use when made from a factory)."""
        if self._fn is None:
            self._fn = self._factory()
        return self._fn

    @property
    def function(self) -> ca.Function:
        if self._ext is None and self.key is not None:
            with _LOCK:
                ext = _BUILT.get(self.key)
            if ext is None:
                so = cache_dir() / f"{self.key}.so"
                thread = _BUILDING.get(self.key)
                if so.exists() and (thread is None or not thread.is_alive()):
                    ext = _load(self.key, self.name, so)
            self._ext = ext
        return self._ext if self._ext is not None else self.source_function

    def wait(self) -> Compiled:
        """Block until a background build has finished (then :attr:`function` is compiled)."""
        thread = _BUILDING.get(self.key) if self.key is not None else None
        if thread is not None:
            thread.join()
        return self

    @property
    def path(self) -> str:
        """"compiled C" or "in-process" (CasADi's own evaluation)."""
        return path_of(self.function)

    def __call__(self, *args):
        return self.function(*args)


def compiled(fn: ca.Function | None = None, how: str | None = None, *, factory=None,
             name: str | None = None, recipe=None) -> Compiled:
    """``fn`` (or ``factory`` with its ``name`` and ``recipe``) as a :class:`Compiled`
    (``how``: one of :data:`MODES`, default ``$INFLARM_COMPILE``)."""
    return Compiled(fn, how, factory=factory, name=name, recipe=recipe)


def path_of(fn) -> str:
    """"compiled C" for a Function loaded from a built library, else "in-process"."""
    fn = fn.function if isinstance(fn, Compiled) else fn
    return "compiled C" if id(fn) in _COMPILED_NAMES else "in-process"


__all__ = ["CFLAGS", "CONVERGED", "Compiled", "LARGE_CFLAGS", "LARGE_SOURCE_CHARS", "MODES",
           "cache_dir", "cflags", "compiled", "compiler", "mode", "newton_steps", "path_of"]
