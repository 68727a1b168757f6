"""``inflarm payload TASK.yaml``: the largest payload the arm holds on one target."""

from __future__ import annotations

from ..core.cli import (
    EXIT_FAILED,
    EXIT_OK,
    add_task_arguments,
    deg,
    failure_summary,
    nums,
    read_task,
    show,
    stdout_taken,
    write_outputs,
)
from .result import PayloadResult
from .solve import solve_payload


def register(sub):
    p = sub.add_parser("payload", help="the largest payload the arm holds on one target",
                       description="Solve a payload task: the largest load along a direction"
                                   " (default straight down) that the arm holds on the target"
                                   " at a pressure (default the robot's maximum), and the limit"
                                   " that sets it.")
    add_task_arguments(p, ["payload"])
    p.set_defaults(func=run)


def summary(r: PayloadResult, robot=None) -> str:
    """The printed summary; ``robot`` names the springs (each hinge's, for beam links)."""
    kg = f" ({r.payload_kg:.3f} kg)" if r.payload_kg is not None else ""
    slack = ", ".join(f"{k} {v:.3g}" + (" (binds nothing)" if k in r.unbound_limits else "")
                      for k, v in r.slack.items())
    return "\n".join([
        f"status: {r.status} ({r.message})",
        f"target [m]:              {nums(r.target_m, precision=4)}",
        f"maximum payload:         {r.payload_N:.4g} N{kg} along"
        f" {nums(r.direction, precision=3)}, on top of {nums(r.preload_N, precision=2)} N",
        f"limited by:              {r.active_limit}   (relative slacks: {slack})",
        f"pressure:                {r.pressure_kPa:g} kPa (safety factor {r.safety_factor:g})",
        f"motor angles [deg]:      {deg(r.motor_angles_rad)}   (branch '{r.branch}')",
        f"spring angles [deg]:     {deg(r.spring_angles_rad)}"
        + (f"   ({robot.structure.spring_legend})" if robot is not None else ""),
        f"motor load torques [Nm]: {nums(r.motor_torques_Nm)}",
        f"link moments [Nm]:       {nums(r.link_moments_Nm)}   (M_w: "
        f"{nums(r.wrinkling_moments_Nm, precision=2)})",
        f"beyond it:               {_beyond(r.maximal)}",
    ])


def _beyond(maximal) -> str:
    """The summary's line on the checks beyond the payload (``maximal``)."""
    from .solve import BEYOND, BEYOND_LADDER

    factors = ", ".join(f"{x:g}" for x in (BEYOND, *BEYOND_LADDER))
    if maximal is None:
        return "not checked"
    return (f"no answer at {factors}x the payload (sampled factors: a load held only between"
            " them is not seen)") if maximal else \
        f"an answer at one of {factors}x the payload"


def run(args) -> int:
    task = read_task(args, ["payload"])
    s = task.spec
    r = solve_payload(task.robot, s.target_m, s.payload_direction, s.load_N, s.pressure_kPa,
                      s.safety_factor)
    if not stdout_taken(args):
        show(summary(r, task.robot) if r.ok else failure_summary(r))
    write_outputs(args, r, r.ok, [])
    return EXIT_OK if r.ok else EXIT_FAILED
