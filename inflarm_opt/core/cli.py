"""What the subcommands share: robot override, output options, exit codes, formatting."""

from __future__ import annotations

import re
import sys

import numpy as np

from . import io, signals
from .fields import recording_reads
from .tasks import load_robot_file, load_task

EXIT_OK = 0
EXIT_FAILED = 1  # the task is impossible or the solver failed: a status, not a crash
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3  # a bug, reported in one line


def add_task_arguments(p, kinds):
    p.add_argument("task", help=f"YAML task file ({' / '.join(kinds)})")
    p.add_argument("--robot", metavar="ROBOT.yaml",
                   help="robot file (a 'robot:' block) replacing the task's own")
    p.add_argument("--json", metavar="PATH", help="write the result as JSON ('-' for stdout)")


def read_task(args, kinds, plots=None, outputs=()):
    """The task of ``args`` (with ``--robot``), after checking every output path (--json,
    --csv, the figures and ``outputs``, (option, path, is_figure) triples) against each other
    and against the inputs: the task file, the robot files it and ``--robot`` name (in turn),
    the task's CSVs (exit 2 before any work). ``plots``: the figure paths ``--plot`` writes
    (default: the path itself)."""
    with recording_reads() as reads:
        robot = load_robot_file(args.robot) if getattr(args, "robot", None) else None
        task = load_task(args.task, robot_override=robot, kinds=kinds)
    inputs = [(f"the robot file {p}", p) for p in reads]
    inputs += [("the task file", args.task), ("the --robot file", getattr(args, "robot", None))]
    inputs += [(f"the task's {k}", v) for k, v in vars(task.spec).items()
               if k.endswith("_csv") and v is not None]
    plot = getattr(args, "plot", None)
    figures = plots if plots is not None else ([plot] if plot is not None else [])
    io.check_outputs([("--json", getattr(args, "json", None), False),
                      ("--csv", getattr(args, "csv", None), False)]
                     + [("--plot", f, True) for f in figures] + list(outputs), inputs)
    note_one_hinge_links(task.robot)
    return task


#: The options that name an output in the task commands (characterize's ``--robot`` is one
#: too: it says so).
OUTPUT_OPTIONS = ("json", "csv", "plot", "npz")


def stdout_taken(args, options=OUTPUT_OPTIONS) -> bool:
    """Whether one of the outputs ``options`` goes to standard output (``-``, /dev/stdout, a
    pipe it is): the summary then stays off it, so the stream holds that output alone."""
    return any(io.is_stdout(getattr(args, k, None)) for k in options)


def note_one_hinge_links(robot) -> None:
    """A beam link of one hinge checks wrinkling at that hinge (l / 2), where a tip load bends
    it half as much as at its root: a one-line note (its minimum pressure is low)."""
    one = [i + 1 for i, lk in enumerate(robot.links)
           if lk.link_model is not None and lk.link_model.hinges == 1]
    if one:
        which = f"link {one[0]} has" if len(one) == 1 else "links 1 and 2 have"
        print(f"inflarm: note: {which} a one-hinge beam model: wrinkling is checked at the"
              " hinge (l / 2), not at the root, so the minimum pressure comes out about 30 %"
              " low; use hinges: 3", file=sys.stderr)


def write_outputs(args, result, ok: bool, writers) -> None:
    """Write --json and the other outputs, all or none (one :func:`io.transaction`).

    On an answer every output is written; on a failed run (exit 1) only ``--json``, which then
    holds the diagnosis (the status, the message and the numbers that explain it), and the
    other outputs stay untouched. JSON to stdout (``--json -``) is printed either way.
    """
    signals.check()  # a signal during the solve (swallowed by a solver) writes nothing
    path = getattr(args, "json", None)
    if path == "-":
        io.write_json("-", result)
    if not ok:
        if path and path != "-":  # the diagnosis, kept
            with io.transaction():
                io.write_json(path, result)
        if not io.is_stdout(path) and stdout_taken(args):  # the summary stayed off stdout
            # for an output that is not written: the diagnosis goes to stderr, so exit 1 never
            print(clean(_failure_note(result)), file=sys.stderr)  # comes with nothing said
        return
    with io.transaction():
        if getattr(args, "json", None) and args.json != "-":
            io.write_json(args.json, result)
        for write in writers:
            write()


#: A negative zero as a summary prints it: -0, -0.00, -0.0e+00 (not -0.001, -0.5, -10).
_NEGATIVE_ZERO = re.compile(r"(?<![\w.])-(0(?:\.0+)?(?:[eE][+-]?0+)?)(?![\w.])")


def clean(text: str) -> str:
    """``text`` without negative zeros (the minus becomes a space, so columns stay aligned)."""
    return _NEGATIVE_ZERO.sub(r" \1", text)


def show(text: str) -> None:
    """Print a summary, without negative zeros."""
    print(clean(text))


def failure_summary(result) -> str:
    """Two lines for a result that is not solved: its status and the reason with its number."""
    return f"status: {result.status}\n{result.message}"


def _failure_note(result) -> str:
    """The diagnosis of a failed run whose summary had to stay off stdout (exit 1)."""
    get = result.get if isinstance(result, dict) else lambda k: getattr(result, k, None)
    status, message = get("status"), get("message")
    head = "inflarm: nothing written to stdout (the run failed)"
    if status is None:
        return head + (f": {message}" if message else "")
    return f"{head}: status: {status}: {message}" if message else f"{head}: status: {status}"


def _num(x, width, precision) -> str:
    return f"{round(float(x), precision) + 0.0:{width}.{precision}f}"  # no "-0.000"


def deg(v, width=8, precision=3) -> str:
    return " ".join(_num(x, width, precision) for x in np.degrees(np.asarray(v, float)))


def nums(v, width=8, precision=3) -> str:
    return " ".join(_num(x, width, precision) for x in np.asarray(v, float))


def fmt_pressure(p) -> str:
    return "none of the tested pressures" if p is None else f"{p:g} kPa"
