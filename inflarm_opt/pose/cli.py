"""``inflarm solve TASK.yaml``: one pose."""

from __future__ import annotations

from ..core import io
from ..core.cli import (
    EXIT_FAILED,
    EXIT_OK,
    add_task_arguments,
    deg,
    failure_summary,
    fmt_pressure,
    nums,
    read_task,
    show,
    stdout_taken,
    write_outputs,
)
from ..model.robot import Robot
from .result import PoseResult
from .solve import solve_pose


def _coupled_note(r, u) -> str:
    """With k(p): which answer the spread's pressures are of (the operating one, at k(p_op),
    not the minimum pressure's own angles: a falling table had shown a robust 33.70 under the
    minimum 34.84 kPa without saying so)."""
    if r.operating_pressure_kPa is None:
        return ""
    return (f"; of the motor angles at the operating pressure {r.operating_pressure_kPa:g} kPa,"
            f" its k held (the minimum pressure {r.min_pressure_kPa:.2f} kPa is that of the"
            " minimum pressure's own angles)")

def register(sub):
    p = sub.add_parser("solve", help="motor angles and minimum pressure for one pose",
                       description="Solve a pose task: the motor angles that put the end"
                                   " effector on target under the load, and the minimum safe"
                                   " inflation pressure.")
    add_task_arguments(p, ["pose"])
    p.add_argument("--plot", metavar="PATH.png",
                   help="draw the rigid and compensated arms side by side")
    p.add_argument("--method", choices=("auto", "nlp"), default="auto",
                   help="auto (default): Newton on the square system, compiled, IPOPT only"
                        " where that does not verify; nlp: IPOPT for every answer (the"
                        " reference path)")
    p.set_defaults(func=run)


def summary(r: PoseResult, robot=None) -> str:
    v = r.verification
    lines = [
        f"status: {r.status} ({r.message})",
        f"target [m]:                  {nums(r.target_m, precision=4)}",
        f"load [N]:                    {nums(r.load_N, precision=2)}",
        f"motor angles [deg]:          {deg(r.motor_angles_rad)}   (yaw, shoulder, elbow)",
        f"rigid-arm motor angles [deg]:{deg(r.rigid_motor_angles_rad)}",
        f"  rigid angles under load miss the target by {r.rigid_error_m * 1e3:.2f} mm",
        f"spring angles [deg]:         {deg(r.spring_angles_rad)}"
        f"   ({(robot or Robot()).structure.spring_legend})",
        f"spring torques [Nm]:         {nums(r.spring_torques_Nm)}",
        f"motor load torques [Nm]:     {nums(r.motor_torques_Nm)}",
        f"link moments [Nm]:           {nums(r.link_moments_Nm)}   (M_w at {r.pressure_kPa:.2f}"
        f" kPa: {nums(r.wrinkling_moments_Nm, precision=2)})",
        f"minimum pressure:            {r.min_pressure_kPa:.2f} kPa"
        f" (safety factor {r.safety_factor:g})",
        f"recommended pressure:        {fmt_pressure(r.recommended_pressure_kPa)}",
        f"check: position error {v.position_error_m:.1e} m, equilibrium residual"
        f" {v.equilibrium_residual_Nm:.1e} Nm",
        f"solver: {r.solver.name} {r.solver.return_status}, {r.solver.iterations} iterations,"
        f" {r.solver.solves} solves in {r.solver.solve_time_s * 1e3:.1f} ms",
    ]
    if r.operating_pressure_kPa is not None:
        lines[3] += f"   (for the operating pressure {r.operating_pressure_kPa:g} kPa)"
        lines.insert(4, f"  at the minimum pressure:    {deg(r.min_pressure_motor_angles_rad)}"
                        f"   ({r.min_pressure_kPa:.2f} kPa, at its own k)")
    if r.weight_motor_torques_Nm is not None:
        at = 10 if r.operating_pressure_kPa is not None else 9
        lines[at:at] = [f"  of which the weight's [Nm]: {nums(r.weight_motor_torques_Nm)}"
                        "   (motors;"
                      f" link moments {nums(r.weight_link_moments_Nm)})"]
    u = r.uncertainty
    if u is not None:
        lines += [
            f"stiffness spread: k in [{nums(u.k_low_Nm_per_rad, precision=2).strip()}] to"
            f" [{nums(u.k_high_Nm_per_rad, precision=2).strip()}] Nm/rad, sigma"
            f" {nums(u.sigma_Nm_per_rad, precision=2).strip()} (motor angles fixed)",
            f"  worst-case EE error:       {u.worst_case_error_m * 1e3:.2f} mm (at k ="
            f" {nums(u.worst_case_k_Nm_per_rad, precision=2).strip()})",
            f"  1-sigma EE error:          {u.sigma_error_m * 1e3:.2f} mm (linearized)",
            f"  robust minimum pressure:   {u.robust_min_pressure_kPa:.2f} kPa (nominal"
            f" {u.nominal_min_pressure_kPa:.2f})" + _coupled_note(r, u)]
        if u.unverified_vertices:
            lines.append(f"  warning: {u.unverified_vertices} of {len(u.vertex_ee_m)} vertices"
                         " of the box have no admissible equilibrium near the answer (the arm"
                         " may fold, buckle or pass through the floor there); the numbers above"
                         " cover the others")
    rc = r.robust
    if rc is not None:
        lines += [
            f"robust compensation:         {deg(rc.motor_angles_rad)} deg over"
            f" {rc.scenarios} vertices ({rc.solver_status})",
            f"  worst-case EE error:       {rc.worst_case_error_m * 1e3:.2f} mm (nominal"
            f" answer's {rc.nominal_worst_case_error_m * 1e3:.2f} mm); at the nominal k"
            f" {rc.nominal_k_ee_error_m * 1e3:.2f} mm"]
    for a in r.alternatives:
        lines.append(f"  other branch '{a.branch}': {deg(a.motor_angles_rad)} deg,"
                     f" {a.min_pressure_kPa:.2f} kPa")
    return "\n".join(lines)


def run(args) -> int:
    task = read_task(args, ["pose"])
    s = task.spec
    r = solve_pose(task.robot, s.target_m, s.load_N, s.safety_factor, method=args.method,
                   robust=s.robust)
    if not stdout_taken(args):
        show(summary(r, task.robot) if r.ok else failure_summary(r))

    def plot():
        from .plot import plot_pose
        io.save_figure(plot_pose(r, task.robot), args.plot)

    write_outputs(args, r, r.ok, [plot] if args.plot else [])
    return EXIT_OK if r.ok else EXIT_FAILED
