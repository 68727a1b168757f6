"""The ``inflarm`` command: a thin layer over the Python API.

Exit codes: 0 solved, 1 the task is impossible or the solver failed (a status with the number
that explains it), 2 bad input (one line naming the file and the key), 3 an internal error (a bug:
one line; set INFLARM_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import signal
import sys
import warnings

import numpy as np

from . import __version__
from .core import signals
from .core.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL
from .core.errors import SolverFailure, TaskError

#: The job commands, in the order ``inflarm --help`` lists them: each job folder's ``cli``
#: module defines ``register(subparsers)``, which sets ``func(args) -> int``. A new job adds
#: its folder and one line here.
COMMANDS = (
    "inflarm_opt.pose.cli",
    "inflarm_opt.payload.cli",
    "inflarm_opt.capability.cli",
    "inflarm_opt.trajectory.cli",
    "inflarm_opt.estimation.cli",
    "inflarm_opt.compare.cli",
    "inflarm_opt.characterization.cli",
    "inflarm_opt.export.cli",
    "inflarm_opt.urdf.cli",
)


def _command_modules():
    return [importlib.import_module(name) for name in COMMANDS]


#: A word of a command-line error longer than this (an argument echoed back) is cut.
MAX_ECHO = 80


def _cut_words(message: str) -> str:
    """``message`` with every run of more than :data:`MAX_ECHO` non-blank characters cut (a
    5,000-character argument had been echoed whole)."""
    return re.sub(rf"\S{{{MAX_ECHO + 1},}}", lambda m: m.group(0)[:MAX_ECHO - 3] + "...",
                  message)


def _from_command_line(e: TaskError) -> bool:
    """An error about an option (its key an option's name, or its source the command line)."""
    return e.source == "command line" or (e.source is None and bool(e.key)
                                          and str(e.key).startswith("--"))


class _OneLineParser(argparse.ArgumentParser):
    """Command-line errors as one line, as every other bad input (argparse prints its usage
    block first), the arguments they echo cut (:func:`_cut_words`); the subcommands' parsers
    are of this class too."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT,
                  f"{self.prog}: error: {_cut_words(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _OneLineParser(
        prog="inflarm",
        description="Inverse statics of a two-link inflatable arm, as nonlinear programs.")
    p.add_argument("--version", action="version", version=f"inflarm-opt {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in _command_modules():
        mod.register(sub)
    p.commands = sub.choices  # {name: the command's parser}: its errors name its --help
    return p


#: The longest exception text an internal error's one line quotes.
INTERNAL_MESSAGE_CHARS = 300


class _PipeSafe:
    """stdout that a closed pipe (``| head``) silences instead of stopping the run: the job
    goes on, writes its files and exits with its own code; what it prints after the pipe
    closed goes nowhere."""

    def __init__(self, stream):
        self._stream, self.broken = stream, False

    def write(self, text):
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self.broken = True
        return len(text)

    def flush(self):
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self.broken = True

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _silence_fd(stream) -> None:
    """Point a broken stdout's descriptor at /dev/null, so that the interpreter's last flush
    does not complain."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, stream.fileno())
        os.close(null)


def main(argv=None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures go to files; no screen needed
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # the command's own parser says so, naming `inflarm COMMAND --help`
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    out = sys.stdout
    sys.stdout = safe = _PipeSafe(out)
    try:
        return _run(args)
    finally:
        sys.stdout = out
        if safe.broken:
            _silence_fd(out)
        if argv is None:  # the command itself: its run is over and its exit code stands (a
            # signal while the interpreter shuts down would end it as killed by the signal)
            for s in (signal.SIGINT, signal.SIGTERM):
                signal.signal(s, signal.SIG_IGN)


def _run(args) -> int:
    try:
        with signals.honoured(), np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            code = args.func(args)
            signals.check()  # a signal a solver swallowed still stops the run
            return code
    except signals.Interrupted as e:
        print(f"inflarm: interrupted ({e}): {e.written or 'nothing written'}", file=sys.stderr)
        return e.exit_code
    except TaskError as e:
        text = str(e)
        if _from_command_line(e):  # as the parser's own errors
            text = _cut_words(text)
            if "--help)" not in text:
                text += f" (see inflarm {args.command} --help)"
        print(f"inflarm: error: {text}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SolverFailure as e:
        print(f"inflarm: {e.status}: {e}", file=sys.stderr)
        path = getattr(args, "json", None)
        if path:  # exit 1 keeps the diagnosis, as a result's failure does
            from .core import io

            try:
                io.write_json(path, {"status": str(e.status), "message": str(e), "ok": False})
            except TaskError as w:
                print(f"inflarm: error: {w}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("inflarm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # a closed pipe that _PipeSafe did not see (a child's write)
        return EXIT_FAILED
    except Exception as e:  # last resort: a bug must not print a traceback at users
        if os.environ.get("INFLARM_DEBUG"):
            raise
        what = " ".join(str(e).split())
        what = what if len(what) <= INTERNAL_MESSAGE_CHARS else \
            what[:INTERNAL_MESSAGE_CHARS] + "..."  # a crafted value cannot make a huge line
        print(f"inflarm: internal error: {type(e).__name__}: {what} (INFLARM_DEBUG=1 shows the"
              " traceback; please report it)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
