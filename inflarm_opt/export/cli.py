"""``inflarm export ROBOT_OR_TASK.yaml --out DIR``: C code of the estimation and the pose
solve for a controller (see :mod:`inflarm_opt.export.generate`)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from ..core import io, signals
from ..core.cli import EXIT_FAILED, EXIT_OK, note_one_hinge_links
from ..core.errors import TaskError
from ..core.fields import recording_reads
from ..core.tasks import robot_of
from .c_sources import BUILD_PRODUCTS


def register(sub):
    p = sub.add_parser("export", help="C code of the estimation and the pose solve",
                       description="Write C sources, a header with the robot's numbers as a"
                                   " struct, a Makefile and a test program with golden data"
                                   " for the estimation and the pose solve of the robot of a"
                                   " robot file or a task file. The code builds with a C"
                                   " compiler alone (no CasADi, no Python).")
    p.add_argument("source", metavar="ROBOT_OR_TASK.yaml",
                   help="a robot file (robot: block) or a task file (its robot)")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="folder to write into (created if missing; its parent must exist)")
    p.add_argument("--readings", type=int, default=400, metavar="N",
                   help="random golden estimation readings to write (default 400; two stretched-arm"
                        " readings are added)")
    p.add_argument("--build", action="store_true",
                   help="then run `make test` there with the system C compiler")
    p.set_defaults(func=run)


def _out_dir(text) -> Path:
    if "\x00" in text:
        raise TaskError("the path contains a NUL byte", source=text.replace("\x00", "\\0"))
    if not text.strip():
        raise TaskError("is empty: name the folder to write into", key="--out")
    try:
        return _checked_dir(text)
    except OSError as e:  # a name too long for the file system, a loop of links
        raise TaskError(f"cannot write there: {e.strerror or e}", source=text) from None


def _checked_dir(text: str) -> Path:
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise TaskError("is a file, not a folder", source=text)
    if not out.parent.exists():
        raise TaskError(f"the folder {out.parent} does not exist (it is not created)",
                        source=text)
    if not out.parent.is_dir():
        raise TaskError(f"{out.parent} is a file, not a folder", source=text)
    if out.is_symlink() and not out.exists():
        raise TaskError("is a link to nothing (its target does not exist)", source=text)
    where = out if out.exists() else out.parent  # tried by making a file there: root may
    if not (os.access(where, os.W_OK) and io.can_create_in(where)):  # write but in /proc
        raise TaskError(f"cannot write into {where}", source=text)
    return out


def _refuse_overwriting_inputs(out: Path, inputs, build: bool) -> None:
    """Before any work: no file the export writes into ``out`` (nor, with ``--build``, one its
    Makefile builds) is one of the inputs (the same name after links, or a hard link)."""
    from .generate import BUILT_FILES, EXPORTED_FILES

    mine = {os.path.realpath(p): p for p in inputs}
    mine.update({fid: p for p in inputs if (fid := io.file_id(p)) is not None})
    for name in EXPORTED_FILES + (BUILT_FILES if build else ()):
        target = out / name
        hit = mine.get(os.path.realpath(target)) or mine.get(io.file_id(target))
        if hit:
            raise TaskError(f"the export's {name} would overwrite the input {hit}",
                            source=str(out))


def run(args) -> int:
    from .generate import export

    out = _out_dir(args.out)
    if not 10 <= args.readings <= 10_000:
        raise TaskError(f"must be between 10 and 10,000, got {args.readings}", key="--readings")
    with recording_reads() as reads:  # the source and the robot files it names in turn
        robot = robot_of(args.source)
    _refuse_overwriting_inputs(out, [args.source, *map(str, reads)], args.build)
    note_one_hinge_links(robot)
    if robot.stiffness_varies and robot.operating_pressure_kPa is not None:
        print(f"inflarm: note: the robot's k depends on the pressure: the exported struct holds"
              f" k at its operating pressure, {robot.operating_pressure_kPa:g} kPa, for every"
              " call (set robot.k for another)", file=sys.stderr)
    if robot.stiffness_uncertainty is not None:
        print("inflarm: note: the robot's stiffness_uncertainty is not exported: the C solves"
              " at the nominal k and gives no spread", file=sys.stderr)
    try:
        files = export(robot, out, golden_readings=args.readings)
    except TaskError as e:  # the robot's number it needs: named in the file it came from
        if e.source is not None or not e.key:
            raise
        raise TaskError(e.reason, str(reads[-1]) if reads else args.source,
                        f"robot.{e.key}") from None  # the file whose robot: block it is
    print(f"wrote {len(files)} files to {out}: " + ", ".join(f.name for f in files))
    golden = out / "golden_pose.csv"
    if golden.exists() and len(golden.read_text().splitlines()) < 2:
        print("inflarm: note: golden_pose.csv holds no pose: under no golden load does this"
              " robot hold a pose of the golden path (solved, over the pressure range or the"
              " torque limits), so `make test` checks the estimation alone", file=sys.stderr)
    if not args.build:
        print(f"build and check: make -C {out} test")
        return EXIT_OK
    try:  # the build can be stopped: it says what stays
        signals.resume()
    except signals.Interrupted as e:
        e.written = f"the {len(files)} generated files in {out} are complete; not built"
        raise
    if shutil.which("make") is None or shutil.which(os.environ.get("CC", "cc")) is None:
        print("no make or C compiler found: not built")
        return EXIT_FAILED
    stdout, stderr, code = _make_test(out, files)
    lines = [ln for ln in stdout.splitlines() if not ln.startswith(("make", "cc ", "ar "))]
    print("\n".join(lines[-6:]))
    if code != 0:
        print(stderr.strip()[-2000:])
    return EXIT_OK if code == 0 else EXIT_FAILED


def _make_test(out: Path, files) -> tuple[str, str, int]:
    """``make -C out test`` in its own process group. Stopped (a signal, an error), the whole
    group is killed (the compiler too, not only make) and the build's products are removed
    (:data:`~inflarm_opt.export.c_sources.BUILD_PRODUCTS`, a half-written object the killed
    compiler was rewriting too, which make would otherwise take as up to date, and any file
    that appeared during the build, as ``ar``'s temporary one): the sources stay, complete,
    and the message says so; nothing else in the folder is touched (every other file had
    been removed, a user's notes and task file too)."""
    before = {f.name for f in out.iterdir()}
    proc = subprocess.Popen(["make", "-C", str(out), "test"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = proc.communicate()
    except BaseException as e:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        keep = {Path(f).name for f in files}  # the generated sources
        for f in out.iterdir():
            made = f.name in BUILD_PRODUCTS or f.name not in before
            if made and f.name not in keep and f.is_file() and not f.is_symlink():
                with contextlib.suppress(OSError):
                    f.unlink()
        if isinstance(e, signals.Interrupted):
            e.written = (f"the {len(files)} generated files in {out} are complete; the build"
                         " was stopped and its files removed")
        raise
    return stdout, stderr, proc.returncode
