"""``inflarm estimate TASK.yaml``: the end-effector load and the arm's pose from motor readings.

Exit code 0 when the reading (one reading) or at least one reading of the log is "solved";
1 otherwise (the per-reading statuses say why); 2 for bad input.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import textwrap
from dataclasses import fields, replace

import numpy as np

from ..core import io
from ..core.cli import (
    EXIT_FAILED,
    EXIT_OK,
    add_task_arguments,
    deg,
    nums,
    read_task,
    show,
    stdout_taken,
    write_outputs,
)
from ..core.results import jsonable
from ..model.robot import Structure
from .result import EstimateLogResult, reading_result
from .shared import estimate_shared_load
from .solve import (
    ANSWERED,
    VERIFY_MODES,
    EstimateBatch,
    estimate,
    estimate_log_chunks,
)

_XYZ = ("x", "y", "z")


def csv_columns(structure=None) -> tuple:
    """The CSV's columns for a robot structure (default: the article's, 4 springs)."""
    st = structure or Structure()
    return (
        "time_s", "status", *(f"load_{a}_N" for a in _XYZ), *(f"load_std_{a}_N" for a in _XYZ),
        *(f"spring_{s}_rad" for s in st.spring_names),
        *(f"spring_torque_{s}_Nm" for s in st.spring_names),
        *(f"ee_{a}_m" for a in _XYZ), *(f"rigid_ee_{a}_m" for a in _XYZ), "ee_deflection_m",
        *(f"moment_link{i + 1}_Nm" for i in range(st.n_links)), "wrinkling_margin_Nm",
        "min_pressure_kPa", "observable", "condition_number", "within_validity",
        "torque_residual_Nm", "equilibrium_residual_Nm", "stiffness_margin_Nm_per_rad",
        "n_candidates", "candidates")


#: The columns of the article's arm.
CSV_HEADER = csv_columns()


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


#: Readings turned into CSV lines at a time (the lines are generated, never all held at once).
CSV_CHUNK = 10_000


def _cell(text: str) -> str:
    """A CSV cell, quoted when it holds a comma or a quote (as the csv module does)."""
    return '"' + text.replace('"', '""') + '"' if ("," in text or '"' in text) else text


def csv_lines(batch, times_s=None):
    """One CSV line per reading (with its newline), in :data:`CSV_HEADER` order; floats with
    full precision (``repr``), generated chunk by chunk."""
    for start in range(0, len(batch), CSV_CHUNK):
        yield from _csv_chunk(batch, times_s, start, min(start + CSV_CHUNK, len(batch)))


def _csv_chunk(batch, times_s, a, b):
    sl = slice(a, b)
    defl = np.linalg.norm(batch.ee_position_m[sl] - batch.rigid_ee_position_m[sl], axis=1)
    num = np.column_stack([
        batch.load_N[sl], batch.load_std_N[sl], batch.spring_angles_rad[sl],
        batch.spring_torques_Nm[sl], batch.ee_position_m[sl], batch.rigid_ee_position_m[sl],
        defl, batch.link_moments_Nm[sl], batch.wrinkling_margin_Nm[sl],
        batch.min_pressure_kPa[sl]]).tolist()
    obs, valid = batch.observable[sl].tolist(), batch.within_validity[sl].tolist()
    cond, res_t = batch.condition_number[sl].tolist(), batch.torque_residual_Nm[sl].tolist()
    res_e = batch.equilibrium_residual_Nm[sl].tolist()
    stiff = batch.stiffness_margin_Nm_per_rad[sl].tolist()
    answered = batch.answered[sl].tolist()
    for j, row in enumerate(num):
        i = a + j
        t = "" if times_s is None else repr(float(times_s[i]))
        cands = () if batch.candidates is None else batch.candidates[i]
        # an answered reading within validity has one root within M_w(p) (solved, or
        # torque_limit), an ambiguous one lists its roots, any other has none
        n_roots = len(cands) if cands else int(bool(answered[j] and valid[j]))
        yield ",".join([t, str(batch.status[i]), *map(repr, row), str(int(obs[j])),
                        repr(cond[j]), str(int(valid[j])) if answered[j] else "nan",  # (as
                        repr(res_t[j]), repr(res_e[j]),  # the JSON's null: no answer to judge)
                        repr(stiff[j]), str(n_roots), _cell(_candidates_cell(cands))]) + "\n"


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
    if getattr(r, "weight_motor_torques_Nm", None) is not None:
        lines.append(f"  of the torques, the weight's [Nm]: {nums(r.weight_motor_torques_Nm)}"
                     "   (taken off: the load is the external one; of the link moments"
                     f" {nums(r.weight_link_moments_Nm)})")
    lines += [
        f"spring angles [deg]:    {deg(r.spring_angles_rad)}"
        f"   ({robot.structure.spring_legend})",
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


def _pressures(t) -> str:
    if t.pressures is None:
        return f"{t.pressure_range[0]:.1f} to {t.pressure_range[1]:.1f}"
    return nums(sorted(t.pressures), precision=1).strip()


def log_summary(r) -> str:
    s, t, info = r.summary(), r.totals, r.solver
    lines = [
        f"status: {r.status} ({r.message})",
        (f"log: {s['n_readings']} readings, {t.first_time_s:g} to {t.last_time_s:g} s,"
        f" pressure {_pressures(t)} kPa"),
    ]
    if t.n_answered:
        lines += [
            (f"load [N]:               mean {nums(t.mean_load_N)}, largest |f|"
            f" {t.max_load_N:.3f} N"),
            (f"largest link moment:    {s['max_link_moment_Nm']:.3f} Nm; smallest margin to"
            f" wrinkling {s['min_wrinkling_margin_Nm']:.3f} Nm"),
            (f"required pressure:      {s['required_pressure_kPa']:.2f} kPa over the answered"
            " readings"),
            f"EE off the rigid model: up to {s['max_ee_deflection_m'] * 1e3:.1f} mm",
        ]
    if "load_error_rms_N" in s:
        lines.append(f"load error vs truth:    rms {s['load_error_rms_N']:.4f} N, max"
                     f" {s['load_error_max_N']:.4f} N (answered readings)")
    if t.n_answered:
        lines.append(f"check ({r.verification}): torque residual <="
                     f" {t.max_torque_residual_Nm:.1e} Nm, equilibrium residual <="
                     f" {t.max_equilibrium_residual_Nm:.1e} Nm")
    if len(r.estimates) < t.n:
        lines.append(f"kept: the first {len(r.estimates):,} readings (JSON); the summary and"
                     " the CSV cover all")
    rate = t.n / info.solve_time_s if info.solve_time_s > 0 else float("inf")
    lines.append(f"solver: {info.name}, {info.return_status}; build {info.build_time_s:.2f} s,"
                 f" solve {info.solve_time_s:.2f} s ({rate:,.0f} readings/s)")
    return "\n".join(lines)


#: A shared-load fit with a larger chi^2 per degree of freedom gets a warning line.
CHI2_WARNING = 3.0


def shared_summary(r, angle_sigma_rad: float = 0.0) -> str:
    if not math.isfinite(r.chi2_per_dof):  # one reading: three equations, three unknowns
        fit = ("no degree of freedom (one reading fits exactly)" if r.noise_known else
               "no torque noise given and no degree of freedom to estimate it from (one"
               " reading): the sigma is not known (give noise.torque_sigma_Nm)")
    elif r.noise_known:
        fit = f"chi^2 per dof {r.chi2_per_dof:.3f}"
    else:
        fit = (f"no torque noise given: the sigma comes from the residuals"
               f" ({math.sqrt(r.chi2_per_dof):.3g} Nm rms per degree of freedom)")
    lines = [
        f"status: {r.status} ({r.message})",
        f"shared load [N]:        {_load_line(r.load_N, r.load_std_N)}",
        (f"fit: {fit}, condition number {r.condition_number:.3g},"
         f" reduced gradient {r.gradient_norm:.1e}"),
        (f"solver: {r.solver.name} {r.solver.return_status}, {r.solver.iterations} iterations,"
         f" {r.solver.solve_time_s:.2f} s"),
    ]
    if r.load_error_N is not None:
        lines.append(f"load error vs truth:    {r.load_error_N:.4f} N (the largest over the"
                     " readings' true loads)")
    if angle_sigma_rad > 0:
        lines.append("note: the shared fit weighs the torque noise only: the angle noise"
                     " (noise.angle_sigma_deg) is in neither the fit nor its sigma")
    if r.noise_known and r.chi2_per_dof > CHI2_WARNING:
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
    opts = {"max_condition_number": s.max_condition_number}
    if s.shared_load:
        r = estimate_shared_load(robot, s.motor_angles_rad, s.motor_torques_Nm,
                                 s.pressure_kPa, torque_sigma_Nm=s.torque_sigma_Nm,
                                 verify=args.verify, **opts)
        truth = None if s.true_load_N is None else np.broadcast_to(
            np.atleast_2d(np.asarray(s.true_load_N, float)), (len(s.motor_angles_rad), 3))
        r = replace(r, times_s=None if s.times_s is None else np.asarray(s.times_s, float),
                    true_loads_N=truth)
        if truth is not None and r.status in ANSWERED:
            r = replace(r, load_error_N=float(np.max(np.linalg.norm(truth - r.load_N,
                                                                    axis=1))))
        return r
    return estimate(robot, s.motor_angles_rad[0], s.motor_torques_Nm[0], s.pressure_kPa,
                    verify=args.verify, **s.reading_options())


def _entry(batch, i, limit, times, truth) -> str:
    """Reading i of a chunk as it appears in the JSON's readings list (indented)."""
    d = reading_result(batch, i, limit, time_s=float(times[i]),
                       true_load_N=None if truth is None else truth[i]).to_dict()
    return textwrap.indent(json.dumps(jsonable(d), indent=2, allow_nan=False), "    ")


class _AllReadings:
    """A log's JSON with every reading, spliced from a scratch spool (bounded memory)."""

    def __init__(self, result, spool):
        self.result, self.spool = result, spool

    @property
    def status(self):
        return self.result.status

    @property
    def message(self):
        return self.result.message

    def json_chunks(self):
        head = {**self.result.head_dict(), "readings_listed": self.result.n_readings,
                "readings": []}
        text = io.to_json(head)
        tail = "[]\n}\n"
        assert text.endswith(tail)
        yield text[:-len(tail)] + "[\n"
        yield from self.spool.chunks()
        yield "\n  ]\n}\n"


def _run_log(args, task) -> int:
    """A log, read from its file and solved chunk by chunk: the CSV rows (and with
    --all-readings the JSON entries) go to temporary files as they come; memory stays
    bounded whatever the log's length."""
    s = task.spec
    limit = s.max_condition_number
    with contextlib.ExitStack() as stack:
        csv_out = stack.enter_context(io.Spool(args.csv)) if args.csv else None
        every = args.json is not None and args.all_readings
        json_rows = stack.enter_context(io.Spool()) if every else None
        if csv_out is not None:
            csv_out.write(",".join(csv_columns(task.robot.structure)) + "\n")
        first = [True]

        def on_chunk(times, batch, truth):
            if csv_out is not None:
                for start in range(0, len(batch), CSV_CHUNK):
                    csv_out.write("".join(_csv_chunk(batch, times, start,
                                                     min(start + CSV_CHUNK, len(batch)))))
            if json_rows is not None:
                for i in range(len(batch)):
                    json_rows.write(("" if first[0] else ",\n")
                                    + _entry(batch, i, limit, times, truth))
                    first[0] = False

        r = estimate_log_chunks(task.robot, s.readings.chunks(), s.pressure_kPa,
                                n_readings=s.n_readings, on_chunk=on_chunk,
                                keep=EstimateLogResult.MAX_JSON_READINGS,
                                progress=not args.no_progress, max_condition_number=limit,
                                noise=s.noise, verify=args.verify,
                                ambiguity_seeds=s.ambiguity_seeds,
                                with_truth=s.truth_csv is not None)
        if not stdout_taken(args):
            show(log_summary(r))

        def plot():
            import matplotlib.pyplot as plt

            from . import plot as P
            sm = r.sample
            t, batch, truth = (r.times_s, r.estimates, r.true_load_N) if sm is None else \
                (sm.times_s, sm.estimates, sm.true_load_N)
            note = None if sm is None else (
                f"one in {sm.stride:,}; the whole log: {r.message}")
            fig = P.plot_estimate_log(t, batch, task.robot, true_load_N=truth,
                                      max_condition_number=limit, note=note)
            io.save_figure(fig, args.plot)
            plt.close(fig)

        writers = ([csv_out.commit] if csv_out is not None else []) + \
            ([plot] if args.plot else [])
        write_outputs(args, _AllReadings(r, json_rows) if every else r, r.ok, writers)
    return EXIT_OK if r.ok else EXIT_FAILED


def run(args) -> int:
    task = read_task(args, ["estimate"])
    s = task.spec
    if s.is_log and not s.shared_load:
        return _run_log(args, task)
    r = _solve(task, args)
    shared = s.shared_load
    batch = r.estimates if shared else None
    if not stdout_taken(args):
        show(shared_summary(r, s.angle_sigma_rad) if shared else summary(r, task.robot))

    def csv():
        lines = csv_lines(batch, s.times_s) if batch is not None else csv_lines(_one_row(r))
        io.write_text_chunks(args.csv, itertools.chain([",".join(csv_columns(task.robot.structure)) + "\n"],
                                                   lines))

    def plot():
        import matplotlib.pyplot as plt

        from . import plot as P
        if batch is None:
            fig = P.plot_estimate(r, task.robot)
        else:
            fig = P.plot_estimate_log(s.times_s, batch, task.robot, shared_load_N=r.load_N,
                                      true_load_N=r.true_loads_N,
                                      max_condition_number=s.max_condition_number)
        io.save_figure(fig, args.plot)
        plt.close(fig)

    writers = ([csv] if args.csv else []) + ([plot] if args.plot else [])
    write_outputs(args, r, r.ok, writers)
    return EXIT_OK if r.ok else EXIT_FAILED
