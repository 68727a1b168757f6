"""``kind: estimate``: one motor reading, or a log of readings in a CSV file.

One reading::

    task:
      kind: estimate
      motor_angles_deg: [30, 30, 60]      # yaw, shoulder, elbow
      motor_torques_Nm: [1.2, -8.0, -3.1] # the load torques the motors hold
      pressure_kPa: 50
      true_load_N: [0, 10, -15]           # optional (synthetic readings): report the error

A log (``log_csv`` relative to the task file; ``pressure_kPa`` applies to every reading)::

    task:
      kind: estimate
      log_csv: estimate_log.csv
      pressure_kPa: 50
      truth_csv: estimate_log_truth.csv   # optional: time_s and the true load per reading

Optional for both: ``ambiguity_seeds`` (starts per reading of the search for other stable
roots, default 8; 0: off), ``max_condition_number`` (observability limit, default 100),
``noise: {torque_sigma_Nm, angle_sigma_deg}`` (gives each estimate a standard deviation),
``shared_load: true`` (one load for all readings, by least squares).

CSV files: lines starting with ``#`` are comments; the first other line is the header, exactly
:data:`LOG_COLUMNS` (or :data:`TRUTH_COLUMNS`); then one reading per line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import TaskError
from ..core.fields import Section, read_csv
from .solve import AMBIGUITY_SEEDS, MAX_CONDITION_NUMBER

LOG_COLUMNS = ("time_s", "yaw_deg", "shoulder_deg", "elbow_deg",
               "yaw_torque_Nm", "shoulder_torque_Nm", "elbow_torque_Nm")
TRUTH_COLUMNS = ("time_s", "load_x_N", "load_y_N", "load_z_N")
#: Truth and log rows belong together when their times agree to this, s.
TIME_MATCH_S = 1e-6


@dataclass(frozen=True)
class EstimateTask:
    """A parsed estimate task; a single reading is a log of one row with ``times_s=None``."""

    pressure_kPa: float
    motor_angles_rad: np.ndarray
    motor_torques_Nm: np.ndarray
    times_s: np.ndarray | None = None
    true_load_N: np.ndarray | None = None
    max_condition_number: float = MAX_CONDITION_NUMBER
    torque_sigma_Nm: float | None = None
    angle_sigma_rad: float = 0.0
    shared_load: bool = False
    log_csv: Path | None = None
    ambiguity_seeds: int = AMBIGUITY_SEEDS

    @property
    def is_log(self) -> bool:
        return self.times_s is not None

    def check_robot(self, robot) -> tuple[str, str] | None:
        """(key, reason) when the task does not fit the robot, else None."""
        lo, hi = robot.pressure_range_kPa
        if not lo <= self.pressure_kPa <= hi:
            return "pressure_kPa", (f"{self.pressure_kPa:g} kPa is outside the robot's pressure"
                                    f" range [{lo:g}, {hi:g}] kPa")
        return None


def read_csv_table(path, columns) -> np.ndarray:
    """Rows of numbers under an exact header; '#' lines and blank lines are skipped.

    Raises
    ------
    TaskError
        Naming the file and the line (1-based, as an editor counts) of the first problem.
    """
    _, numbers, rows = read_csv(path, (tuple(columns),))
    for i in range(1, len(rows)):
        if rows[i][0] < rows[i - 1][0]:
            raise TaskError(f"time_s goes back ({rows[i][0]} after {rows[i - 1][0]})", str(path),
                            f"line {numbers[i]}")
    return np.array(rows)


def _flag(sec: Section, key, default=False) -> bool:
    v = sec.data.get(key, default)
    if not isinstance(v, bool):
        raise sec.error(key, f"must be true or false, got {v!r}")
    return v


def _noise(sec: Section):
    if not sec.has("noise"):
        return None, 0.0
    sub = sec.section("noise", {"torque_sigma_Nm", "angle_sigma_deg"}, {"torque_sigma_Nm"})
    return (sub.number("torque_sigma_Nm", positive=True),
            math.radians(sub.number("angle_sigma_deg", 0.0, minimum=0.0)))


def _truth(sec: Section, times):
    if not sec.has("truth_csv"):
        return None
    path = sec.file("truth_csv")
    table = read_csv_table(path, TRUTH_COLUMNS)
    if table.shape[0] != times.size or np.max(np.abs(table[:, 0] - times)) > TIME_MATCH_S:
        raise sec.error("truth_csv", f"{table.shape[0]} rows whose times do not match the"
                        f" log's {times.size} readings")
    return table[:, 1:]


def _reading_or_log(sec: Section) -> dict:
    single = sec.has("motor_angles_deg") or sec.has("motor_torques_Nm")
    if single == sec.has("log_csv"):
        raise sec.error("log_csv", "give either log_csv or motor_angles_deg and"
                        " motor_torques_Nm (one reading), not both or neither")
    if single:
        for key in ("log_csv", "truth_csv"):
            if sec.has(key):
                raise sec.error(key, "only for a log (log_csv)")
        truth = sec.vector("true_load_N", 3, None)
        return {"motor_angles_rad": np.radians([sec.vector("motor_angles_deg", 3)]),
                "motor_torques_Nm": np.array([sec.vector("motor_torques_Nm", 3)]),
                "true_load_N": None if truth is None else np.array(truth)}
    if sec.has("true_load_N"):
        raise sec.error("true_load_N", "only for one reading; a log takes truth_csv")
    path = sec.file("log_csv")
    table = read_csv_table(path, LOG_COLUMNS)
    return {"motor_angles_rad": np.radians(table[:, 1:4]), "motor_torques_Nm": table[:, 4:7],
            "times_s": table[:, 0], "true_load_N": _truth(sec, table[:, 0]), "log_csv": path}


def parse_estimate(sec: Section) -> EstimateTask:
    torque_sigma, angle_sigma = _noise(sec)
    if _flag(sec, "shared_load") and not sec.has("log_csv"):
        raise sec.error("shared_load", "needs a log_csv of readings: one reading alone has"
                                       " no least-squares form")
    return EstimateTask(
        pressure_kPa=sec.number("pressure_kPa", positive=True),
        max_condition_number=sec.number("max_condition_number", MAX_CONDITION_NUMBER,
                                        minimum=1.0),
        torque_sigma_Nm=torque_sigma, angle_sigma_rad=angle_sigma,
        shared_load=_flag(sec, "shared_load"),
        ambiguity_seeds=int(sec.number("ambiguity_seeds", AMBIGUITY_SEEDS, minimum=0,
                                       maximum=1000, integer=True)),
        **_reading_or_log(sec))


ESTIMATE_KEYS = {"kind", "motor_angles_deg", "motor_torques_Nm", "pressure_kPa", "log_csv",
                 "true_load_N", "truth_csv", "max_condition_number", "noise", "shared_load",
                 "ambiguity_seeds"}
ESTIMATE_REQUIRED = {"kind", "pressure_kPa"}

#: Registration read by :mod:`inflarm_opt.core.tasks`: (kind, allowed keys, required keys, parser).
KIND = ("estimate", ESTIMATE_KEYS, ESTIMATE_REQUIRED, parse_estimate)
