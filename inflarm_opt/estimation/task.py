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
roots, default 12; 0: off), ``max_condition_number`` (observability limit, default 100),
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
from ..core.fields import Section, iter_csv
from . import solve
from .solve import AMBIGUITY_SEEDS, MAX_CONDITION_NUMBER

LOG_COLUMNS = ("time_s", "yaw_deg", "shoulder_deg", "elbow_deg",
                "yaw_torque_Nm", "shoulder_torque_Nm", "elbow_torque_Nm")
TRUTH_COLUMNS = ("time_s", "load_x_N", "load_y_N", "load_z_N")
#: Truth and log rows belong together when their times agree to this, s.
TIME_MATCH_S = 1e-6
#: A log of at most this many readings is kept in memory when the task is read; a longer one
#: is checked then and read again chunk by chunk when it is solved (bounded memory).
IN_MEMORY_READINGS = 100_000


@dataclass(frozen=True, eq=False)
class Readings:
    """The readings of a task: times (None for one reading), motor angles (N, 3) rad, motor
    torques (N, 3) Nm and the true load (N, 3) N or None, held in memory or (a long log)
    read again from ``log_csv`` and ``truth_csv`` in chunks of at most
    :data:`solve.LOG_CHUNK`."""

    n: int
    arrays: tuple | None = None
    log_csv: Path | None = None
    truth_csv: Path | None = None
    first_time_s: float | None = None
    last_time_s: float | None = None

    def chunks(self, size: int | None = None):
        """(times_s, motor_angles_rad, motor_torques_Nm, true_load_N or None) per chunk of
        ``size`` readings (default :data:`solve.LOG_CHUNK`)."""
        size = size or solve.LOG_CHUNK
        if self.arrays is not None:
            t, qm, tau, truth = self.arrays
            for a in range(0, self.n, size):
                sl = slice(a, a + size)
                yield (None if t is None else t[sl], qm[sl], tau[sl],
                       None if truth is None else truth[sl])
            return
        for t, qm, tau, truth in _scan(self.log_csv, self.truth_csv, size):
            yield t, qm, tau, truth

    def all(self) -> tuple:
        """Every reading in memory (a long log is read whole: 80 bytes per reading)."""
        if self.arrays is not None:
            return self.arrays
        parts = list(self.chunks())
        cat = [None if parts[0][k] is None else np.concatenate([p[k] for p in parts])
               for k in range(4)]
        return tuple(cat)


def _scan(log_csv, truth_csv, size):
    """The log (and its truth) in chunks, checked: times never go back, truth rows match."""
    from itertools import zip_longest

    logs = iter_csv(log_csv, (LOG_COLUMNS,), size)
    truths = iter_csv(truth_csv, (TRUTH_COLUMNS,), size) if truth_csv is not None else ()
    last, n_log, n_truth, bad_time = None, 0, 0, None
    for log, truth in zip_longest(logs, truths):
        if log is not None:
            v = log.values
            t = v[:, 0]
            prev = np.concatenate([[t[0] if last is None else last], t[:-1]])
            back = np.flatnonzero(t < prev)
            if back.size:
                i = back[0]
                raise TaskError(f"time_s goes back ({float(t[i]):g} after {float(prev[i]):g})",
                                str(log_csv), f"line {log.lines[i]}")
            last, n_log = float(t[-1]), n_log + len(t)
        if truth_csv is None:
            yield t, np.radians(v[:, 1:4]), v[:, 4:7], None
            continue
        if truth is not None:
            n_truth += len(truth.values)
        if log is None or truth is None or len(truth.values) != len(t):
            continue  # a count mismatch: named once both files are read
        off = np.abs(truth.values[:, 0] - t) > TIME_MATCH_S
        if off.any() and bad_time is None:
            i = int(np.flatnonzero(off)[0])
            bad_time = (truth.lines[i], truth.values[i, 0], n_log - len(t) + i, t[i])
        if bad_time is None:
            yield t, np.radians(v[:, 1:4]), v[:, 4:7], truth.values[:, 1:]
    if truth_csv is not None and n_truth != n_log:
        raise TaskError(f"{n_truth} rows whose times do not match the log's {n_log} readings",
                        str(truth_csv))
    if bad_time is not None:
        line, tt, i, tl = bad_time
        raise TaskError(f"time_s {float(tt):g} does not match the log's reading {i} at"
                        f" {float(tl):g} s", str(truth_csv), f"line {line}")


def read_log(log_csv, truth_csv=None, keep: int | None = None) -> Readings:
    """Check a whole log (and its truth) chunk by chunk; keep it in memory when it has at
    most ``keep`` readings (default :data:`IN_MEMORY_READINGS`).

    Raises
    ------
    TaskError
        Naming the file and the line (1-based, as an editor counts) of the first problem.
    """
    keep = IN_MEMORY_READINGS if keep is None else keep
    parts, n, first, last = [], 0, None, None
    for chunk in _scan(log_csv, truth_csv, solve.LOG_CHUNK):
        n += len(chunk[0])
        first = float(chunk[0][0]) if first is None else first
        last = float(chunk[0][-1])
        if parts is not None:
            parts.append(chunk)
            if n > keep:
                parts = None
    arrays = None
    if parts is not None:
        arrays = tuple(None if parts[0][k] is None else np.concatenate([p[k] for p in parts])
                       for k in range(4))
    return Readings(n, arrays, Path(log_csv), None if truth_csv is None else Path(truth_csv),
                    first, last)


@dataclass(frozen=True)
class EstimateTask:
    """A parsed estimate task: one reading, or a log (``times_s`` not None) whose readings
    are in memory or, for a long log, read from ``log_csv`` chunk by chunk
    (:meth:`Readings.chunks`)."""

    pressure_kPa: float
    readings: Readings
    max_condition_number: float = MAX_CONDITION_NUMBER
    torque_sigma_Nm: float | None = None
    angle_sigma_rad: float = 0.0
    shared_load: bool = False
    log_csv: Path | None = None
    truth_csv: Path | None = None
    ambiguity_seeds: int = AMBIGUITY_SEEDS

    @property
    def is_log(self) -> bool:
        return self.log_csv is not None

    @property
    def n_readings(self) -> int:
        return self.readings.n

    # the whole arrays (a long log is read whole on first use)
    @property
    def times_s(self) -> np.ndarray | None:
        return self.readings.all()[0]

    @property
    def motor_angles_rad(self) -> np.ndarray:
        return self.readings.all()[1]

    @property
    def motor_torques_Nm(self) -> np.ndarray:
        return self.readings.all()[2]

    @property
    def true_load_N(self) -> np.ndarray | None:
        t = self.readings.all()[3]
        return t[0] if t is not None and not self.is_log else t

    @property
    def noise(self):
        """The sensor noise model (:class:`~inflarm_opt.estimation.solve.NoiseModel`), or None
        without ``torque_sigma_Nm``."""
        return None if self.torque_sigma_Nm is None else solve.NoiseModel(
            self.torque_sigma_Nm, self.angle_sigma_rad)

    def reading_options(self) -> dict:
        """The task's settings as :func:`~inflarm_opt.estimation.solve.estimate` takes them
        for its one reading: every job that solves it (estimate, compare) uses these."""
        return {"max_condition_number": self.max_condition_number, "noise": self.noise,
                "true_load_N": self.true_load_N, "ambiguity_seeds": self.ambiguity_seeds}

    def check_robot(self, robot) -> tuple[str, str] | None:
        """(key, reason) when the task does not fit the robot, else None."""
        why = robot.pressure_misfit(self.pressure_kPa)
        return None if why is None else ("pressure_kPa", why)


def _noise(sec: Section):
    if not sec.has("noise"):
        return None, 0.0
    sub = sec.section("noise", {"torque_sigma_Nm", "angle_sigma_deg"}, {"torque_sigma_Nm"})
    return (sub.number("torque_sigma_Nm", positive=True),
            math.radians(sub.number("angle_sigma_deg", 0.0, minimum=0.0)))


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
        arrays = (None, np.radians([sec.vector("motor_angles_deg", 3)]),
                  np.array([sec.vector("motor_torques_Nm", 3)]),
                  None if truth is None else np.array([truth]))
        return {"readings": Readings(1, arrays)}
    if sec.has("true_load_N"):
        raise sec.error("true_load_N", "only for one reading; a log takes truth_csv")
    path = sec.file("log_csv")
    truth = sec.file("truth_csv") if sec.has("truth_csv") else None
    try:
        readings = read_log(path, truth)
    except TaskError as e:
        if truth is not None and e.source == str(truth) and e.key is None:
            raise sec.error("truth_csv", e.reason) from None
        raise
    return {"readings": readings, "log_csv": path, "truth_csv": truth}


def parse_estimate(sec: Section) -> EstimateTask:
    torque_sigma, angle_sigma = _noise(sec)
    if sec.flag("shared_load") and not sec.has("log_csv"):
        raise sec.error("shared_load", "needs a log_csv of readings: one reading alone has"
                                       " no least-squares form")
    return EstimateTask(
        pressure_kPa=sec.number("pressure_kPa", positive=True),
        max_condition_number=sec.number("max_condition_number", MAX_CONDITION_NUMBER,
                                        minimum=1.0),
        torque_sigma_Nm=torque_sigma, angle_sigma_rad=angle_sigma,
        shared_load=sec.flag("shared_load"),
        ambiguity_seeds=int(sec.number("ambiguity_seeds", AMBIGUITY_SEEDS, minimum=0,
                                       maximum=1000, integer=True)),
        **_reading_or_log(sec))


ESTIMATE_KEYS = {"kind", "motor_angles_deg", "motor_torques_Nm", "pressure_kPa", "log_csv",
                 "true_load_N", "truth_csv", "max_condition_number", "noise", "shared_load",
                 "ambiguity_seeds"}
ESTIMATE_REQUIRED = {"kind", "pressure_kPa"}

#: Registration read by :mod:`inflarm_opt.core.tasks`: (kind, allowed keys, required keys, parser).
KIND = ("estimate", ESTIMATE_KEYS, ESTIMATE_REQUIRED, parse_estimate)
