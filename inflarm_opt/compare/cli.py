"""``inflarm compare TASK.yaml``: the NLP against the article's iterative baseline."""

from __future__ import annotations

import math
import sys

import numpy as np

from .. import baseline as bl
from ..core import io
from ..core.cli import (
    EXIT_FAILED,
    EXIT_OK,
    add_task_arguments,
    deg,
    note_one_hinge_links,
    read_task,
    show,
    stdout_taken,
    write_outputs,
)
from ..core.errors import TaskError
from . import solve as cmp

KINDS = ["pose", "trajectory", "estimate"]
MODE_CHOICES = {"6d": ("6d",), "position": ("position",), "both": ("6d", "position")}


def register(sub):
    p = sub.add_parser(
        "compare", help="the NLP against the article's fixed point / CLIK on one task",
        description="Solve a pose, trajectory or estimate task with the NLP and with the"
                    " article's iterative algorithms (CLIK with an inner fixed point, or the"
                    " load-estimation fixed point) and print both side by side.")
    add_task_arguments(p, KINDS)
    p.add_argument("--plot", metavar="PATH.png",
                   help="pose, trajectory: the CLIK error over time against the NLP's answer;"
                        " estimate: each method's load per reading and their gap")
    d = bl.CLIKOptions()
    p.add_argument("--clik-mode", choices=sorted(MODE_CHOICES), default="both",
                   help="CLIK form: the article's 6-D pseudo-inverse, position-only, or both"
                        " (default both)")
    p.add_argument("--gain", type=float, default=None, metavar="PER_S",
                   help="CLIK gain K, 1/s (default: "
                        + ", ".join(f"{v:g} for {k}" for k, v in bl.DEFAULT_GAIN_PER_S.items())
                        + ")")
    p.add_argument("--dt", type=float, default=d.dt_s, metavar="S",
                   help=f"CLIK Euler time step, s (default {d.dt_s:g})")
    p.add_argument("--tolerance", type=float, default=d.position_tolerance_m, metavar="M",
                   help=f"CLIK position tolerance, m (default {d.position_tolerance_m:g})")
    p.add_argument("--max-steps", type=int, default=d.max_steps, metavar="N",
                   help=f"CLIK steps allowed per target once reached by the reference"
                        f" (default {d.max_steps})")
    p.add_argument("--backend", choices=bl.BACKENDS, default="numpy",
                   help="how the baseline evaluates the model: numpy (default) or the same"
                        " expressions compiled by CasADi")
    p.add_argument("--link-model", metavar="article|N", default=None,
                   help="instead of the baseline: the task solved with its robot and with"
                        " both links as the article's one hinge ('article') or as N hinges"
                        " fitted to eq. 1, side by side (motor angles, minimum pressure,"
                        " where one model's angles put the other model's end effector)")
    p.set_defaults(func=run)


def clik_options(args) -> bl.CLIKOptions:
    """CLIKOptions from the command line; TaskError naming the bad option."""
    try:
        return bl.CLIKOptions(gain_per_s=args.gain, dt_s=args.dt,
                              position_tolerance_m=args.tolerance, max_steps=args.max_steps,
                              fixed_point=bl.FixedPointOptions(backend=args.backend))
    except ValueError as e:  # named by the option, as the parser names its own errors
        text = e.reason if isinstance(e, TaskError) else str(e)
        for field, option in CLIK_OPTION_NAMES.items():
            if text.startswith(field + " "):
                raise TaskError(f"{text[len(field) + 1:]} (see inflarm compare --help)",
                                source="command line", key=option) from None
        raise TaskError(text, source="command line") from None


#: The CLIKOptions fields the command line sets, by their options.
CLIK_OPTION_NAMES = {"gain_per_s": "--gain", "dt_s": "--dt",
                     "position_tolerance_m": "--tolerance", "max_steps": "--max-steps"}


def _fmt(v, spec=".1e") -> str:
    """A number, "-" when the method has no such figure, "n/a" when it gave no answer."""
    if v is None:
        return "-"
    return "n/a" if isinstance(v, float) and not math.isfinite(v) else format(v, spec)


def _angles(m: cmp.MethodSummary) -> str:
    a = np.asarray(m.motor_angles_rad, float)
    what = "samples" if m.ee_error_m is not None else "readings"  # (None: an estimation)
    return deg(a, 8, 3) if a.ndim == 1 else f"({a.shape[0]} {what}, see --json)"


HEADER = (f"{'method':<14} {'status':<18} {'motor angles [deg]':<27} {'EE err [m]':>10}"
          f" {'load err [N]':>12} {'eq.res [Nm]':>11} {'p_min [kPa]':>11} {'wall [ms]':>10}"
          f" {'iters':>7} {'inner':>7} {'Jacobians':>9}")


def _row(m: cmp.MethodSummary) -> str:
    return (f"{m.method:<14} {m.status:<18} {_angles(m):<27} {_fmt(m.ee_error_m):>10}"
            f" {_fmt(m.load_error_N):>12} {_fmt(m.equilibrium_residual_Nm):>11}"
            f" {_fmt(m.min_pressure_kPa, '.3f'):>11} {m.wall_time_s * 1e3:>10.1f}"
            f" {_fmt(m.iterations, 'd'):>7} {_fmt(m.inner_iterations, 'd'):>7}"
            f" {_fmt(m.jacobian_evaluations, 'd'):>9}")


GAP_UNITS = {"motor_angles_rad": ("motor angles", "rad"), "load_N": ("loads", "N"),
             "spring_angles_rad": ("spring angles", "rad")}


def _gaps(gaps: dict) -> str:
    parts = [f"{GAP_UNITS[k][0]} {_fmt(v)} {GAP_UNITS[k][1]}" for k, v in gaps.items()
             if k in GAP_UNITS]
    text = ", ".join(parts) + " apart"
    if "readings_compared" in gaps:
        text += f" (over the {gaps['readings_compared']} readings both answered)"
    return text


def _ratio(m, nlp) -> str:
    return f"{m.wall_time_s / nlp.wall_time_s:.1f}x" if nlp.wall_time_s > 0 else "n/a x"


def table(c: cmp.Comparison) -> str:
    """The comparison as a fixed-width table, one line per method, then agreement and notes."""
    lines = [f"compare ({c.kind} task): NLP against the article's iterative baseline", HEADER]
    lines += [_row(m) for m in c.methods]
    for m in c.methods[1:]:
        lines.append(f"{m.method} vs NLP: {_gaps(c.agreement.get(m.method, {}))};"
                     f" {_ratio(m, c.nlp)} the NLP's wall time")
    lines += [f"  {m.method}: {m.message}" for m in c.methods]
    lines.append("iters: the NLP's iterations, Newton's or IPOPT's (inner: its solves, the"
                 " search's starts included) / CLIK Euler steps (inner: fixed-point passes) /"
                 " fixed-point passes; wall times exclude solver builds")
    return "\n".join(lines)


def _note_nominal(task, link_models: bool = False) -> None:
    """A note on stderr where the task asks for what a comparison does not do."""
    spread = task.robot.stiffness_uncertainty is not None
    robust = bool(getattr(task.spec, "robust", False))
    if spread or robust:
        what = "robust: true and the robot's stiffness_uncertainty are" if robust else \
            "the robot's stiffness_uncertainty is"
        how = "both link models at the nominal k" if link_models else \
            "both methods at the nominal k (the baseline has no spread)"
        print(f"inflarm: note: {what} not used: compare solves {how}; 'inflarm solve' gives"
              " the spread and the robust answer", file=sys.stderr)


def _run_kind(task, args) -> cmp.Comparison:
    return cmp.compare(task, clik_options=clik_options(args), modes=MODE_CHOICES[args.clik_mode])


def _run_link_models(args, task) -> int:
    from . import link_models as lm

    hinges = lm.parse_link_model(args.link_model)
    try:
        note_one_hinge_links(lm.with_link_model(task.robot, hinges))  # the converted robot's
    except TaskError as e:
        if e.source is not None:
            raise
        raise TaskError(e.reason, args.task, e.key) from None  # named with the task file
    c = lm.compare_link_models(task, hinges)
    if not stdout_taken(args):
        show(lm.table(c))
    write_outputs(args, c, c.ok, [])
    return EXIT_OK if c.ok else EXIT_FAILED


def run(args) -> int:
    if args.link_model is not None:
        from .link_models import parse_link_model

        parse_link_model(args.link_model)  # a bad value fails before the task is read
        if args.plot:
            raise TaskError("--plot draws the baseline's CLIK: not with --link-model",
                            source="command line")
        task = read_task(args, KINDS)
        _note_nominal(task, link_models=True)
        return _run_link_models(args, task)
    task = read_task(args, KINDS)
    _note_nominal(task)
    c = _run_kind(task, args)
    if not stdout_taken(args):
        show(table(c))

    def plot():
        from .plot import plot_compare

        io.save_figure(plot_compare(c), args.plot)

    write_outputs(args, c, c.ok, [plot] if args.plot else [])
    return EXIT_OK if c.ok else EXIT_FAILED
