"""Result objects of the estimation (:mod:`inflarm_opt.estimation`): statuses, one reading,
a batch of readings as arrays, a log. No solver code here."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..core import results as R
from ..core.errors import TaskError, is_real
from ..core.results import Result
from ..core.status import ANSWERED, Status
from ..core.verify import ATOL_EQUILIBRIUM_NM, ATOL_TORQUE_NM
from ..pose.solve import MOTOR_NAMES

SOLVED, NOT_CONVERGED = Status.SOLVED, Status.NOT_CONVERGED
UNOBSERVABLE = Status.UNOBSERVABLE
OUTSIDE_VALIDITY = Status.OUTSIDE_VALIDITY
UNSTABLE = Status.UNSTABLE
AMBIGUOUS = Status.AMBIGUOUS
TORQUE_LIMIT = Status.TORQUE_LIMIT
#: Every status of a reading; solved, outside_validity, ambiguous and torque_limit carry numbers.
ESTIMATE_STATUSES = (SOLVED, OUTSIDE_VALIDITY, AMBIGUOUS, UNOBSERVABLE, UNSTABLE,
                     NOT_CONVERGED, TORQUE_LIMIT)
MAX_CONDITION_NUMBER = 100.0


@dataclass(frozen=True)
class NoiseModel:
    """Sensor noise, 1 sigma: gives each answered reading a load standard deviation."""

    torque_sigma_Nm: float
    angle_sigma_rad: float = 0.0

    def __post_init__(self):  # as a task file's noise: torque sigma > 0, angle sigma >= 0
        for name, low, above in (("torque_sigma_Nm", 0.0, True), ("angle_sigma_rad", 0.0, False)):
            v = getattr(self, name)
            ok = is_real(v) and math.isfinite(v) and (v > low if above else v >= low)
            if not ok:
                raise TaskError(f"must be a finite number {'>' if above else '>='} 0, got {v!r}",
                                key=f"noise.{name}")


@dataclass(frozen=True)
class EstimateBatch:
    """Estimates of N readings as arrays, row i = reading i (units in the names)."""

    status: np.ndarray
    motor_angles_rad: np.ndarray
    motor_torques_Nm: np.ndarray
    pressure_kPa: np.ndarray
    load_N: np.ndarray
    load_std_N: np.ndarray
    spring_angles_rad: np.ndarray
    spring_torques_Nm: np.ndarray
    ee_position_m: np.ndarray
    rigid_ee_position_m: np.ndarray
    link_moments_Nm: np.ndarray
    wrinkling_moments_Nm: np.ndarray
    wrinkling_margin_Nm: np.ndarray
    min_pressure_kPa: np.ndarray
    observable: np.ndarray
    condition_number: np.ndarray
    within_validity: np.ndarray
    torque_residual_Nm: np.ndarray
    equilibrium_residual_Nm: np.ndarray
    stiffness_margin_Nm_per_rad: np.ndarray
    #: Per reading, every stable root within M_w(p) the ambiguity search found (a tuple of
    #: dicts with load_N, spring_angles_rad, ee_position_m, link_moments_Nm); empty when it
    #: was not searched.
    candidates: np.ndarray = None
    #: With the robot's floor: the clearance of the arm's lowest point at the root found, m
    #: (negative: through the floor, not admissible); None without a floor.
    floor_clearance_m: np.ndarray = None
    #: With the robot's motor_torque_limits_Nm: each reading's |measured torque| - limit per
    #: motor, Nm (positive: over its limit, ``torque_limit``); None without limits.
    motor_torque_excess_Nm: np.ndarray = None

    def __len__(self) -> int:
        return len(self.status)

    @property
    def answered(self) -> np.ndarray:
        return np.isin(self.status, ANSWERED)

    def counts(self) -> dict:
        return {s: int(np.sum(self.status == s)) for s in ESTIMATE_STATUSES}

    def take(self, idx) -> EstimateBatch:
        """The readings ``idx`` (a slice or indices) as a batch."""
        return EstimateBatch(**{f.name: None if getattr(self, f.name) is None
                                else getattr(self, f.name)[idx] for f in fields(self)})

    @staticmethod
    def concat(batches) -> EstimateBatch:
        batches = list(batches)
        if len(batches) == 1:
            return batches[0]
        return EstimateBatch(**{f.name: None if getattr(batches[0], f.name) is None
                                else np.concatenate([getattr(b, f.name) for b in batches])
                                for f in fields(EstimateBatch)})

    def row(self, i: int) -> dict:
        out = {f.name: getattr(self, f.name)[i] for f in fields(self)
               if getattr(self, f.name) is not None}
        out["candidates"] = () if self.candidates is None else tuple(self.candidates[i])
        out["status"] = Status(out["status"])
        for k in ("observable", "within_validity"):
            out[k] = bool(out[k])
        return out


def _loads(candidates) -> str:
    return "; ".join(np.array2string(np.asarray(c["load_N"]), precision=2) for c in candidates)


def _message(r: dict, limit: float) -> str:
    s = r["status"]
    if s == UNOBSERVABLE:
        return (f"condition number {r['condition_number']:.3g} > {limit:g}: the motor torques"
                " do not determine the load here (arm nearly stretched or EE near the yaw axis)")
    if s == AMBIGUOUS:
        return (f"{len(r['candidates'])} stable equilibria within M_w(p) explain the same"
                f" reading (loads {_loads(r['candidates'])} N): the reading does not determine the load; the one"
                " reported is the first (in a log, the one continuous with the previous"
                " answered reading)")
    if s == UNSTABLE:
        qk = np.asarray(r["spring_angles_rad"], float)
        bend = "" if not np.all(np.isfinite(qk)) else \
            f"; its springs bend up to {np.degrees(qk[np.argmax(np.abs(qk))]):.1f} deg"
        return ("the only equilibria found that explain the reading are unstable (smallest"
                f" stiffness eigenvalue {r['stiffness_margin_Nm_per_rad']:.3g} Nm/rad{bend}):"
                " the arm could not rest there, so no load is reported")
    if s == NOT_CONVERGED:
        clear = r.get("floor_clearance_m")
        at_root = r["torque_residual_Nm"] <= ATOL_TORQUE_NM and \
            r["equilibrium_residual_Nm"] <= ATOL_EQUILIBRIUM_NM  # an equilibrium, but below
        if clear is not None and clear < 0 and np.isfinite(clear) and at_root:
            return (f"the root found puts the arm {-float(clear):.3f} m through the floor"
                    " (floor_z_m), and no start found one above it: no admissible equilibrium"
                    " explains the reading (check the angle sensors and the floor height)")
        if at_root:  # an equilibrium that folds a link (the floor's is above)
            return ("the only equilibria found that explain the reading fold a link (a spring"
                    " beyond +-90 deg, outside the model), and no start found one within it:"
                    " no admissible equilibrium explains the reading")
        return (f"Newton found no verified root (residuals {r['torque_residual_Nm']:.2g},"
                f" {r['equilibrium_residual_Nm']:.2g} Nm)")
    if s == TORQUE_LIMIT:  # the motor furthest over its limit, and any other root found
        over = np.asarray(r["motor_torque_excess_Nm"], float)
        m = int(np.argmax(over))
        tau = abs(float(r["motor_torques_Nm"][m]))
        roots = "" if len(r["candidates"]) < 2 else \
            (f"; {len(r['candidates'])} stable equilibria within M_w(p) explain it (loads"
             f" {_loads(r['candidates'])} N), the one reported is the first")
        return (f"the {MOTOR_NAMES[m]} motor's measured torque {tau:.3g} Nm exceeds its limit"
                f" {tau - float(over[m]):.3g} Nm (motor_torque_limits_Nm): the numbers are the"
                " model's, but the motors could not hold this load (check the torque sensors"
                f" and the limits){roots}")
    if s == OUTSIDE_VALIDITY:  # the link furthest over its own M_w(p)
        m = np.asarray(r["link_moments_Nm"], float)
        mw = np.broadcast_to(np.asarray(r["wrinkling_moments_Nm"], float), m.shape)
        i = int(np.argmax(m - mw))
        return (f"link {i + 1} moment {m[i]:.2f} Nm exceeds its M_w = {mw[i]:.2f} Nm: the"
                " fabric wrinkles, the PRBM numbers are outside their validity")
    return f"estimated and verified; margin to wrinkling {r['wrinkling_margin_Nm']:.2f} Nm"


@dataclass(frozen=True)
class EstimateResult(Result):
    """One reading's estimate. Only "solved" and "outside_validity" carry numbers (NaN
    otherwise). Angles rad, positions m, forces N, torques and moments Nm, pressures kPa."""

    motor_angles_rad: np.ndarray
    motor_torques_Nm: np.ndarray
    pressure_kPa: float
    load_N: np.ndarray
    load_std_N: np.ndarray
    spring_angles_rad: np.ndarray
    spring_torques_Nm: np.ndarray
    ee_position_m: np.ndarray
    rigid_ee_position_m: np.ndarray
    link_moments_Nm: np.ndarray
    wrinkling_moments_Nm: np.ndarray
    wrinkling_margin_Nm: float
    min_pressure_kPa: float
    observable: bool
    condition_number: float
    within_validity: bool
    torque_residual_Nm: float
    equilibrium_residual_Nm: float
    stiffness_margin_Nm_per_rad: float
    candidates: tuple = ()
    time_s: float | None = None
    true_load_N: np.ndarray | None = None
    solver: R.SolverInfo | None = None
    #: With weight: the weight's share of the measured motor torques at the answer (taken off
    #: before the load is solved for), Nm; None for a weightless arm.
    weight_motor_torques_Nm: np.ndarray | None = None
    #: With weight: the moments the weight alone puts on each link's hinge at the answer, Nm
    #: (as a pose's); None for a weightless arm.
    weight_link_moments_Nm: np.ndarray | None = None
    #: With the robot's floor: the arm's lowest point above it at the root found, m (negative:
    #: through the floor); None without a floor.
    floor_clearance_m: float | None = None
    #: With the robot's motor_torque_limits_Nm: |measured torque| - limit per motor, Nm
    #: (positive: over its limit); None without limits.
    motor_torque_excess_Nm: np.ndarray | None = None
    #: The springs' names, in the order of ``spring_angles_rad`` (link1_out ... for one hinge a
    #: link, link1_h1_out ... for beams), as the CSV's columns; () in a log's readings.
    spring_names: tuple = ()

    @property
    def ee_deflection_m(self) -> float:
        """How far the loaded arm's EE is from where the rigid model puts it."""
        return float(np.linalg.norm(self.ee_position_m - self.rigid_ee_position_m))

    @property
    def load_error_N(self) -> float | None:
        if self.true_load_N is None:
            return None
        return float(np.linalg.norm(self.load_N - np.asarray(self.true_load_N)))

    def to_dict(self) -> dict:
        out = {f.name: R.jsonable(getattr(self, f.name)) for f in fields(self)
               if not (f.name in ("weight_motor_torques_Nm", "weight_link_moments_Nm",
                                  "floor_clearance_m", "motor_torque_excess_Nm")
                       and getattr(self, f.name) is None)
               and not (f.name == "spring_names" and not self.spring_names)}
        out["within_validity"] = self.within_validity if self.status in ANSWERED else None
        out["ee_deflection_m"] = R.jsonable(self.ee_deflection_m)
        out["load_error_N"] = R.jsonable(self.load_error_N)
        out["ok"] = self.ok  # (as every result's to_dict has it)
        return out


def reading_result(batch: EstimateBatch, i: int, limit=MAX_CONDITION_NUMBER, **extra):
    """Row ``i`` of a batch as an :class:`EstimateResult` (``extra``: time_s, true_load_N,
    solver)."""
    r = batch.row(i)
    return EstimateResult(message=_message(r, limit), **r, **extra)


# ----------------------------------------------------------------------------- logs

#: Distinct pressures a log's totals list (more: only the lowest and the highest).
MAX_PRESSURES_LISTED = 16


class LogTotals:
    """Counts and worst cases over every reading of a log, added chunk by chunk (a log of
    any length in bounded memory); :meth:`summary` is the log's summary."""

    def __init__(self, with_truth: bool = False):
        self.n, self.n_answered = 0, 0
        self.counts = {s: 0 for s in ESTIMATE_STATUSES}
        self.first_time_s = self.last_time_s = math.nan
        self.pressures: set = set()
        self.pressure_range = (math.inf, -math.inf)
        self.load_sum = np.zeros(3)
        nan = math.nan
        self.max_load_N = self.required_pressure_kPa = self.max_link_moment_Nm = nan
        self.min_wrinkling_margin_Nm = self.max_ee_deflection_m = nan
        self.max_torque_residual_Nm = self.max_equilibrium_residual_Nm = nan
        self.largest_condition_number = -math.inf
        self.with_truth = with_truth
        self.err_sq, self.err_max = 0.0, nan

    @staticmethod
    def _worse(old, values, f):
        if not values.size:
            return old
        v = float(f(values))
        return v if math.isnan(old) else float(f([old, v]))

    def add(self, batch: EstimateBatch, times_s=None, true_load_N=None) -> None:
        e = batch
        if not len(e):
            return
        if times_s is not None and len(times_s):
            if math.isnan(self.first_time_s):
                self.first_time_s = float(times_s[0])
            self.last_time_s = float(times_s[-1])
        self.n += len(e)
        for k, v in e.counts().items():
            self.counts[k] += v
        p = np.unique(e.pressure_kPa)
        self.pressure_range = (min(self.pressure_range[0], float(p[0])),
                               max(self.pressure_range[1], float(p[-1])))
        if self.pressures is not None:
            self.pressures.update(float(x) for x in p)
            if len(self.pressures) > MAX_PRESSURES_LISTED:
                self.pressures = None
        a = e.answered
        self.largest_condition_number = max(self.largest_condition_number,
                                            float(np.max(e.condition_number)))
        if not a.any():
            return
        self.n_answered += int(a.sum())
        f = e.load_N[a]
        self.load_sum += f.sum(axis=0)
        w = self._worse
        self.max_load_N = w(self.max_load_N, np.linalg.norm(f, axis=1), np.max)
        self.required_pressure_kPa = w(self.required_pressure_kPa, e.min_pressure_kPa[a], np.max)
        self.min_wrinkling_margin_Nm = w(self.min_wrinkling_margin_Nm,
                                         e.wrinkling_margin_Nm[a], np.min)
        self.max_link_moment_Nm = w(self.max_link_moment_Nm, e.link_moments_Nm[a], np.max)
        self.max_ee_deflection_m = w(self.max_ee_deflection_m, np.linalg.norm(
            e.ee_position_m[a] - e.rigid_ee_position_m[a], axis=1), np.max)
        self.max_torque_residual_Nm = w(self.max_torque_residual_Nm, e.torque_residual_Nm[a],
                                        np.max)
        self.max_equilibrium_residual_Nm = w(self.max_equilibrium_residual_Nm,
                                             e.equilibrium_residual_Nm[a], np.max)
        if true_load_N is not None:
            err = np.linalg.norm(f - np.asarray(true_load_N)[a], axis=1)
            self.err_sq += float(np.sum(err**2))
            self.err_max = w(self.err_max, err, np.max)

    @property
    def mean_load_N(self) -> np.ndarray:
        return self.load_sum / self.n_answered if self.n_answered else np.full(3, math.nan)

    def summary(self) -> dict:
        out = {"n_readings": self.n, "counts": dict(self.counts),
               "required_pressure_kPa": self.required_pressure_kPa,
               "min_wrinkling_margin_Nm": self.min_wrinkling_margin_Nm,
               "max_link_moment_Nm": self.max_link_moment_Nm,
               "max_ee_deflection_m": self.max_ee_deflection_m,
               "largest_condition_number": self.largest_condition_number}
        if self.with_truth:
            out["load_error_rms_N"] = (math.sqrt(self.err_sq / self.n_answered)
                                       if self.n_answered else math.nan)
            out["load_error_max_N"] = self.err_max
        return out


@dataclass(frozen=True)
class LogSample:
    """Every ``stride``-th reading of a log (times, estimates, truth): what a figure of a
    log too long to keep shows."""

    stride: int
    times_s: np.ndarray
    estimates: EstimateBatch
    true_load_N: np.ndarray | None = None


@dataclass(frozen=True)
class EstimateLogResult(Result):
    """Estimates along a log. ``status`` is "solved" when at least one reading is solved, else
    the most frequent reading status; each reading has its own (see :attr:`readings`).

    ``estimates`` holds every reading, or for a log solved from its file in chunks
    (:func:`inflarm_opt.estimation.solve.estimate_log_file`) the first ``keep``; ``totals``
    covers every reading either way, and ``sample`` (a :class:`LogSample`) is what a figure
    of a long log shows."""

    times_s: np.ndarray
    estimates: EstimateBatch
    max_condition_number: float
    verification: str
    solver: R.SolverInfo
    true_load_N: np.ndarray | None = None
    totals: LogTotals | None = None
    sample: LogSample | None = None

    def __post_init__(self):
        if self.totals is None:
            t = LogTotals(self.true_load_N is not None)
            t.add(self.estimates, self.times_s, self.true_load_N)
            object.__setattr__(self, "totals", t)

    @property
    def n_readings(self) -> int:
        """Readings in the log (``len(estimates)`` when all are kept)."""
        return self.totals.n

    def reading(self, i: int) -> EstimateResult:
        if not 0 <= i < len(self.estimates):
            raise IndexError(f"reading {i} is not kept: {len(self.estimates)} of the log's"
                             f" {self.n_readings} readings are")
        truth = None if self.true_load_N is None else self.true_load_N[i]
        return reading_result(self.estimates, i, self.max_condition_number,
                              time_s=float(self.times_s[i]), true_load_N=truth)

    @property
    def readings(self) -> list[EstimateResult]:
        """The kept readings (all of them, unless the log was solved from its file)."""
        return [self.reading(i) for i in range(len(self.estimates))]

    def summary(self) -> dict:
        """Counts per status and the worst case over the answered readings (of every reading,
        kept or not)."""
        return self.totals.summary()

    #: Per-reading entries in the JSON of a log, at most (the summary covers every reading;
    #: ``to_dict(all_readings=True)`` or ``inflarm estimate --all-readings`` lists them all).
    MAX_JSON_READINGS = 10_000

    def head_dict(self) -> dict:
        """Everything of :meth:`to_dict` but the readings."""
        return {"status": self.status, "message": self.message, "ok": self.ok, **self.summary(),
                "max_condition_number": self.max_condition_number,
                "verification": self.verification, "solver": self.solver}

    def to_dict(self, all_readings: bool = False) -> dict:
        n = len(self.estimates)
        shown = n if all_readings else min(n, self.MAX_JSON_READINGS)
        return R.jsonable({**self.head_dict(), "readings_listed": shown,
                           "readings": [self.reading(i).to_dict() for i in range(shown)]})
