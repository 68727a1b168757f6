"""``inflarm estimate TASK.yaml``: the end-effector load and the arm's pose from motor readings.

Exit code 0 when the reading (one reading) or at least one reading of the log is "solved";
1 otherwise (the per-reading statuses say why); 2 for bad input.
"""

from __future__ import annotations

import json
from dataclasses import fields

import numpy as np

from ..core import io
from ..core.cli import (
    EXIT_FAILED,
    EXIT_OK,
    add_task_arguments,
    deg,
    nums,
    read_task,
    write_outputs,
)
from .shared import estimate_shared_load
from .solve import VERIFY_MODES, EstimateBatch, NoiseModel, estimate, estimate_log

_XYZ, _SPRINGS = ("x", "y", "z"), ("link1_out", "link1_in", "link2_out", "link2_in")
CSV_HEADER = (
    "time_s", "status", *(f"load_{a}_N" for a in _XYZ), *(f"load_std_{a}_N" for a in _XYZ),
    *(f"spring_{s}_rad" for s in _SPRINGS), *(f"spring_torque_{s}_Nm" for s in _SPRINGS),
    *(f"ee_{a}_m" for a in _XYZ), *(f"rigid_ee_{a}_m" for a in _XYZ), "ee_deflection_m",
    "moment_link1_Nm", "moment_link2_Nm", "wrinkling_margin_Nm", "min_pressure_kPa",
    "observable", "condition_number", "within_validity", "torque_residual_Nm",
    "equilibrium_residual_Nm", "stiffness_margin_Nm_per_rad", "n_candidates", "candidates",
)


def _candidates_cell(cands) -> str:
    """Every stable root within M_w(p) of a reading, as compact JSON (load N, springs rad, EE m)."""
    if not cands:
        return ""
    return json.dumps([{"load_N": [round(float(v), 9) for v in c["load_N"]],
                        "spring_angles_rad": [round(float(v), 9) for v in c["spring_angles_rad"]],
                        "ee_position_m": [round(float(v), 9) for v in c["ee_position_m"]]}
                       for c in cands], separators=(",", ":"))


def register(sub):
    p = sub.add_parser("estimate", help="end-effector load and arm pose from motor readings",
                       description="Estimate the force on the end effector, the links'"
                                   " deflections, the real end-effector position and the margin"
                                   " to wrinkling from the motors' angles and load torques: one"
                                   " reading or a CSV log (solved in batch).")
    add_task_arguments(p, ["estimate"])
    p.add_argument("--csv", metavar="PATH", help="write one row of estimates per reading")
    p.add_argument("--plot", metavar="PATH.png",
                   help="a log: load, link moments with M_w and observability over time;"
                        " one reading: the estimated arm and its link moments")
    p.add_argument("--verify", choices=VERIFY_MODES, default="numpy",
                   help="re-check every answer with statics.py in numpy (default) or with the"
                        " same model functions compiled by CasADi")
    p.add_argument("--no-progress", action="store_true", help="no progress bar for long logs")
    p.add_argument("--all-readings", action="store_true",
                   help="list every reading of a log in the JSON (default: the first 10,000;"
                        " the summary always covers all)")
    p.set_defaults(func=run)


#: Readings turned into CSV rows at a time (the rows are generated, never all held at once).
CSV_CHUNK = 10_000


def csv_rows(batch, times_s=None):
    """One list per reading, in :data:`CSV_HEADER` order (generated chunk by chunk)."""
    for start in range(0, len(batch), CSV_CHUNK):
        yield from _csv_chunk(batch, times_s, start, min(start + CSV_CHUNK, len(batch)))


def _csv_chunk(batch, times_s, a, b):
    sl = slice(a, b)
    defl = np.linalg.norm(batch.ee_position_m[sl] - batch.rigid_ee_position_m[sl], axis=1)
    num = np.column_stack([
        batch.load_N[sl], batch.load_std_N[sl], batch.spring_angles_rad[sl],
        batch.spring_torques_Nm[sl], batch.ee_position_m[sl], batch.rigid_ee_position_m[sl],
        defl, batch.link_moments_Nm[sl], batch.wrinkling_margin_Nm[sl],
        batch.min_pressure_kPa[sl], batch.observable[sl].astype(float),
        batch.condition_number[sl], batch.within_validity[sl].astype(float),
        batch.torque_residual_Nm[sl], batch.equilibrium_residual_Nm[sl]]).tolist()
    for i, row in enumerate(num, start=a):
        t = "" if times_s is None else float(times_s[i])
        cands = () if batch.candidates is None else batch.candidates[i]
        n_roots = len(cands) if cands else int(batch.status[i] == "solved")
        yield [t, str(batch.status[i]), *row[:-5], int(row[-5]), row[-4], int(row[-3]),
               *row[-2:], float(batch.stiffness_margin_Nm_per_rad[i]), n_roots,
               _candidates_cell(cands)]


def _load_line(load, std):
    line = f"{nums(load, precision=3)}   (|f| = {np.linalg.norm(load):.3f} N)"
    if np.all(np.isfinite(std)):
        line += f"   +/- {nums(std, precision=3)} (1 sigma)"
    return line


def summary(r, robot) -> str:
    """A single reading."""
    lines = [
        f"status: {r.status} ({r.message})",
        f"motor angles [deg]:     {deg(r.motor_angles_rad)}   (yaw, shoulder, elbow)",
        f"motor torques [Nm]:     {nums(r.motor_torques_Nm)}   at {r.pressure_kPa:g} kPa",
        f"load [N]:               {_load_line(r.load_N, r.load_std_N)}",
    ]
    if r.true_load_N is not None:
        lines.append(f"true load [N]:          {nums(r.true_load_N)}   (error"
                     f" {r.load_error_N:.2e} N)")
    lines += [
        f"spring angles [deg]:    {deg(r.spring_angles_rad)}   (link 1 out/in, link 2 out/in)",
        f"spring torques [Nm]:    {nums(r.spring_torques_Nm)}",
        f"EE position [m]:        {nums(r.ee_position_m, precision=4)}   (flexible arm)",
        (f"rigid-model EE [m]:     {nums(r.rigid_ee_position_m, precision=4)}   (off by"
        f" {r.ee_deflection_m * 1e3:.1f} mm)"),
        (f"link moments [Nm]:      {nums(r.link_moments_Nm)}   (M_w: "
        f"{nums(r.wrinkling_moments_Nm, precision=2)}; margin {r.wrinkling_margin_Nm:.2f} Nm)"),
        f"minimum pressure:       {r.min_pressure_kPa:.2f} kPa",
        f"observability:          condition number {r.condition_number:.3g}",
        (f"check: torque residual {r.torque_residual_Nm:.1e} Nm, equilibrium residual"
        f" {r.equilibrium_residual_Nm:.1e} Nm"),
    ]
    return "\n".join(lines)


def log_summary(r) -> str:
    s, e, info = r.summary(), r.estimates, r.solver
    a = e.answered
    lines = [
        f"status: {r.status} ({r.message})",
        (f"log: {s['n_readings']} readings, {r.times_s[0]:g} to {r.times_s[-1]:g} s,"
        f" pressure {nums(np.unique(e.pressure_kPa), precision=1).strip()} kPa"),
    ]
    if a.any():
        f = e.load_N[a]
        lines += [
            (f"load [N]:               mean {nums(f.mean(0))}, largest |f|"
            f" {np.linalg.norm(f, axis=1).max():.3f} N"),
            (f"largest link moment:    {s['max_link_moment_Nm']:.3f} Nm; smallest margin to"
            f" wrinkling {s['min_wrinkling_margin_Nm']:.3f} Nm"),
            (f"required pressure:      {s['required_pressure_kPa']:.2f} kPa over the answered"
            " readings"),
            f"EE off the rigid model: up to {s['max_ee_deflection_m'] * 1e3:.1f} mm",
        ]
    if "load_error_rms_N" in s:
        lines.append(f"load error vs truth:    rms {s['load_error_rms_N']:.4f} N, max"
                     f" {s['load_error_max_N']:.4f} N (answered readings)")
    res = e.torque_residual_Nm[a], e.equilibrium_residual_Nm[a]
    if a.any():
        lines.append(f"check ({r.verification}): torque residual <= {res[0].max():.1e} Nm,"
                     f" equilibrium residual <= {res[1].max():.1e} Nm")
    rate = len(e) / info.solve_time_s if info.solve_time_s > 0 else float("inf")
    lines.append(f"solver: {info.name}, {info.return_status}; build {info.build_time_s:.2f} s,"
                 f" solve {info.solve_time_s:.2f} s ({rate:,.0f} readings/s)")
    return "\n".join(lines)


#: A shared-load fit with a larger chi^2 per degree of freedom gets a warning line.
CHI2_WARNING = 3.0


def shared_summary(r) -> str:
    lines = [
        f"status: {r.status} ({r.message})",
        f"shared load [N]:        {_load_line(r.load_N, r.load_std_N)}",
        (f"fit: chi^2 per dof {r.chi2_per_dof:.3f}, condition number {r.condition_number:.3g},"
         f" reduced gradient {r.gradient_norm:.1e}"),
        (f"solver: {r.solver.name} {r.solver.return_status}, {r.solver.iterations} iterations,"
         f" {r.solver.solve_time_s:.2f} s"),
    ]
    if r.chi2_per_dof > CHI2_WARNING:
        lines.append(f"warning: chi^2 per dof {r.chi2_per_dof:.3g} > {CHI2_WARNING:g}: the"
                     " readings do not fit one load within the torque sigma (the load varies,"
                     " or noise.torque_sigma_Nm is too small)")
    return "\n".join(lines)


def _one_row(r) -> EstimateBatch:
    """A single reading's result as a batch of one (for the CSV)."""
    cands = np.empty(1, dtype=object)
    cands[0] = list(r.candidates)
    return EstimateBatch(**{f.name: np.asarray([getattr(r, f.name)])
                            for f in fields(EstimateBatch) if f.name != "candidates"},
                         candidates=cands)


def _solve(task, args):
    s, robot = task.spec, task.robot
    noise = None if s.torque_sigma_Nm is None else NoiseModel(s.torque_sigma_Nm,
                                                                s.angle_sigma_rad)
    opts = {"max_condition_number": s.max_condition_number}
    search = {"ambiguity_seeds": s.ambiguity_seeds}
    if s.shared_load:
        sigma = 1.0 if s.torque_sigma_Nm is None else s.torque_sigma_Nm
        return estimate_shared_load(robot, s.motor_angles_rad, s.motor_torques_Nm,
                                    s.pressure_kPa, torque_sigma_Nm=sigma, **opts)
    if not s.is_log:
        return estimate(robot, s.motor_angles_rad[0], s.motor_torques_Nm[0], s.pressure_kPa,
                        noise=noise, true_load_N=s.true_load_N, **opts, **search)
    return estimate_log(robot, s.times_s, s.motor_angles_rad, s.motor_torques_Nm,
                        s.pressure_kPa, progress=not args.no_progress, noise=noise,
                        verify=args.verify, true_load_N=s.true_load_N, **opts, **search)


def run(args) -> int:
    task = read_task(args, ["estimate"])
    s = task.spec
    r = _solve(task, args)
    shared = s.shared_load
    batch = r.estimates if (shared or s.is_log) else None
    if args.json != "-":
        print(shared_summary(r) if shared else log_summary(r) if s.is_log
              else summary(r, task.robot))

    def csv():
        rows = csv_rows(batch, s.times_s) if batch is not None else csv_rows(_one_row(r))
        io.write_csv(args.csv, CSV_HEADER, rows)

    def plot():
        import matplotlib.pyplot as plt

        from . import plot as P
        if batch is None:
            fig = P.plot_estimate(r, task.robot)
        else:
            fig = P.plot_estimate_log(s.times_s if s.is_log else np.arange(len(batch)), batch,
                                      task.robot, true_load_N=s.true_load_N if s.is_log else None,
                                      shared_load_N=r.load_N if shared else None,
                                      max_condition_number=s.max_condition_number)
        io.save_figure(fig, args.plot)
        plt.close(fig)

    writers = ([csv] if args.csv else []) + ([plot] if args.plot else [])
    shown = r
    if getattr(args, "all_readings", False) and hasattr(r, "MAX_JSON_READINGS"):
        class _All:  # the log with every reading in its JSON
            def to_dict(self):
                return r.to_dict(all_readings=True)
        shown = _All()
    write_outputs(args, shown, r.ok, writers)
    return EXIT_OK if r.ok else EXIT_FAILED
