"""``inflarm trajectory TASK.yaml``: motor angles along a path and its minimum pressure."""

from __future__ import annotations

import math
import os

import numpy as np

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
from ..model.robot import Structure
from .result import TrajectoryResult
from .solve import solve_trajectory


def csv_columns(structure=None) -> tuple:
    """The CSV's columns for a robot structure (default: the article's, 4 springs)."""
    st = structure or Structure()
    return ("sample", "target_x_m", "target_y_m", "target_z_m",
            "motor_yaw_rad", "motor_shoulder_rad", "motor_elbow_rad",
            "rigid_yaw_rad", "rigid_shoulder_rad", "rigid_elbow_rad",
            *(f"spring_{s}_rad" for s in st.spring_names),
            *(f"moment_link{i + 1}_Nm" for i in range(st.n_links)),
            "motor_torque_yaw_Nm", "motor_torque_shoulder_Nm", "motor_torque_elbow_Nm")


#: The columns of the article's arm.
CSV_HEADER = csv_columns()


def register(sub):
    p = sub.add_parser("trajectory", help="motor angles and minimum pressure along a path",
                       description="Solve a trajectory task in one NLP: the motor angles that"
                                   " keep the end effector on the sampled path under the load,"
                                   " and the lowest pressure that keeps both links below the"
                                   " wrinkling moment at every sample.")
    add_task_arguments(p, ["trajectory"])
    p.add_argument("--csv", metavar="PATH", help="write the joint trajectory, one row per sample")
    p.add_argument("--plot", metavar="PREFIX",
                   help="write PREFIX_arm.png, PREFIX_motors.png and PREFIX_moments.png")
    p.add_argument("--method", choices=("auto", "nlp"), default="auto",
                   help="auto (default): Newton on the square system, compiled, IPOPT only"
                        " where that does not verify; nlp: IPOPT for every answer (the"
                        " reference path)")
    p.set_defaults(func=run)


#: Columns added with the robot's stiffness_uncertainty.
CSV_UNCERTAINTY = ("vertex_error_m", "sigma_error_m")


def csv_header(r: TrajectoryResult, structure=None) -> tuple:
    """The CSV's columns: time_s first when the samples have times, the uncertainty last."""
    return (("time_s",) if r.time_s is not None else ()) + csv_columns(structure) + \
        (CSV_UNCERTAINTY if r.uncertainty is not None else ())


def csv_rows(r: TrajectoryResult):
    u = r.uncertainty
    for i in range(r.n_samples):
        t = [] if r.time_s is None else [float(r.time_s[i])]
        extra = [] if u is None else [float(u.vertex_error_m[i]), float(u.sigma_error_m[i])]
        yield [*t, i, *map(float, r.targets_m[i]), *map(float, r.motor_angles_rad[i]),
               *map(float, r.rigid_motor_angles_rad[i]), *map(float, r.spring_angles_rad[i]),
               *map(float, r.link_moments_Nm[i]), *map(float, r.motor_torques_Nm[i]), *extra]


def _spread(r: TrajectoryResult) -> list[str]:
    u = r.uncertainty
    if u is None:
        return []
    out = [f"stiffness spread:         worst-case EE error {u.worst_case_error_m * 1e3:.2f} mm"
           f" (sample {u.worst_sample}), 1-sigma up to {np.max(u.sigma_error_m) * 1e3:.2f} mm,"
           f" robust minimum pressure {u.robust_min_pressure_kPa:.2f} kPa"
           + ("" if r.operating_pressure_kPa is None else
              f" (of the motor angles at the operating pressure {r.operating_pressure_kPa:g}"
              f" kPa, its k held; nominal {u.nominal_min_pressure_kPa:.2f})")]
    if u.unverified_vertices:
        out.append(f"  warning: {u.unverified_vertices} (vertex, sample) pairs of the box have no"
                   " admissible equilibrium near the answer (the arm may fold, buckle or"
                   " pass through the floor there); the numbers above cover the others")
    return out


def summary(r: TrajectoryResult, task) -> str:
    v, s = r.verification, r.solver
    load = r.loads_N[0] if np.all(r.loads_N == r.loads_N[0]) else None
    gap = np.abs(r.motor_angles_rad - r.rigid_motor_angles_rad)
    rigid = np.all(np.isfinite(r.rigid_motor_angles_rad), axis=1)  # the rigid arm reaches
    comp = gap[rigid].max(axis=0) if rigid.any() else np.full(3, np.nan)
    note = "" if rigid.all() else f"; {int((~rigid).sum())} sample(s) the rigid arm cannot reach"
    t = r.timing_s
    weight = []
    if r.weight_link_moments_Nm is not None:
        weight = [f"weight's share, max:      {nums(np.abs(r.weight_motor_torques_Nm).max(axis=0))}"
                  f" Nm at the motors, {nums(r.weight_link_moments_Nm.max(axis=0))} Nm of the"
                  " link moments"]
    timing = []
    if r.time_s is not None:
        speed = task.length_m / r.duration_s if r.duration_s else 0.0
        step = f", {np.diff(r.time_s).max():g} s between samples" if r.n_samples > 1 else ""
        timing = [f"time:                     {r.duration_s:.4g} s at {speed:.4g} m/s along the"
                  f" path (asked for {task.speed_m_per_s:g} m/s{step})"]
    return "\n".join([
        f"status: {r.status} ({r.message})",
        (f"path: {len(task.waypoints_m)} points, {task.length_m:.4f} m, {r.n_samples} samples,"
         f" from {nums(r.targets_m[0], precision=3)} to {nums(r.targets_m[-1], precision=3)} m"),
        *timing,
        f"load [N]:                 {nums(load, precision=2) if load is not None else 'per sample'}",
        (f"peak moment:              {r.peak_moment_Nm:.3f} Nm on link {r.peak_link} at sample"
         f" {r.peak_sample} (target {nums(r.targets_m[r.peak_sample], precision=3)} m)"),
        (f"minimum pressure:         {r.min_pressure_kPa:.2f} kPa (safety factor"
         f" {r.safety_factor:g})"),
        f"recommended pressure:     {fmt_pressure(r.recommended_pressure_kPa)}",
        *weight, *_spread(r),
        f"motor angles, first [deg]:{deg(r.motor_angles_rad[0])}   (yaw, shoulder, elbow)",
        f"motor angles, last [deg]: {deg(r.motor_angles_rad[-1])}",
        f"compensation, max [deg]:  {deg(comp)}   (compensated - rigid IK{note})",
        f"largest motor step:       {np.degrees(r.max_motor_step_rad):.3f} deg between samples",
        (f"check: {r.n_samples} samples, position error <= {v.worst('position_error_m'):.1e} m,"
         f" equilibrium residual <= {v.worst('equilibrium_residual_Nm'):.1e} Nm"),
        (f"solver: {s.name} {s.return_status}, {s.iterations} iterations,"
         f" {s.solve_time_s * 1e3:.1f} ms (build {t.get('build', 0) * 1e3:.0f} ms, guess"
         f" {t.get('guess', 0) * 1e3:.1f} ms, verify {t.get('verify', 0) * 1e3:.1f} ms)"),
    ])


#: The figures ``--plot`` writes, by the name each adds to the prefix.
FIGURES = ("arm", "motors", "moments")


def plot_paths(plot: str) -> list[str]:
    """``--plot traj.png`` (or ``traj``): traj_arm.png, traj_motors.png, traj_moments.png; a
    figure format's suffix (any matplotlib writes: .pdf, .svg, .eps...) is kept as the format,
    any other text is a prefix (``run.v2`` -> run.v2_arm.png); ``-`` is refused (three figures
    are files)."""
    from ..core.errors import TaskError
    from ..core.io import _figure_formats

    if plot == "-" or os.path.basename(plot) in ("", ".", ".."):
        raise TaskError("--plot takes a file name prefix (three figures are written)",
                        source=plot)
    root, ext = os.path.splitext(plot)
    if ext.lstrip(".").lower() not in _figure_formats():
        root, ext = plot, ".png"
    return [f"{root}_{name}{ext}" for name in FIGURES]


def run(args) -> int:
    task = read_task(args, ["trajectory"],
                     plots=plot_paths(args.plot) if args.plot is not None else [])
    s = task.spec
    limit = None if s.max_motor_step_deg is None else math.radians(s.max_motor_step_deg)
    r = solve_trajectory(task.robot, s.targets_m, s.loads_N, s.safety_factor,
                         max_motor_step_rad=limit, method=args.method, time_s=s.times_s)
    if not stdout_taken(args):
        show(summary(r, s) if r.ok else failure_summary(r))

    def csv():
        io.write_csv(args.csv, csv_header(r, task.robot.structure), csv_rows(r))

    def plots():
        import matplotlib.pyplot as plt

        from . import plot as P
        figs = (P.plot_trajectory_arm(r, task.robot), P.plot_motor_angles(r),
                P.plot_link_moments(r, task.robot))
        for fig, path in zip(figs, plot_paths(args.plot)):
            io.save_figure(fig, path)
            plt.close(fig)

    writers = ([csv] if args.csv else []) + ([plots] if args.plot else [])
    write_outputs(args, r, r.ok, writers)
    return EXIT_OK if r.ok else EXIT_FAILED
