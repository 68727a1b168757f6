"""Result objects of the estimation (:mod:`inflarm_opt.estimation`): statuses, one reading,
a batch of readings as arrays, a log. No solver code here."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..core import results as R
from ..core.results import Result
from ..core.status import ANSWERED, Status

SOLVED, NOT_CONVERGED = Status.SOLVED, Status.NOT_CONVERGED
UNOBSERVABLE = Status.UNOBSERVABLE
OUTSIDE_VALIDITY = Status.OUTSIDE_VALIDITY
UNSTABLE = Status.UNSTABLE
AMBIGUOUS = Status.AMBIGUOUS
#: Every status of a reading; solved, outside_validity and ambiguous carry numbers.
ESTIMATE_STATUSES = (SOLVED, OUTSIDE_VALIDITY, AMBIGUOUS, UNOBSERVABLE, UNSTABLE,
                     NOT_CONVERGED)
MAX_CONDITION_NUMBER = 100.0


@dataclass(frozen=True)
class NoiseModel:
    """Sensor noise, 1 sigma: gives each answered reading a load standard deviation."""

    torque_sigma_Nm: float
    angle_sigma_rad: float = 0.0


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

    def __len__(self) -> int:
        return len(self.status)

    @property
    def answered(self) -> np.ndarray:
        return np.isin(self.status, ANSWERED)

    def counts(self) -> dict:
        return {s: int(np.sum(self.status == s)) for s in ESTIMATE_STATUSES}

    def row(self, i: int) -> dict:
        out = {f.name: getattr(self, f.name)[i] for f in fields(self)
               if getattr(self, f.name) is not None}
        out["candidates"] = () if self.candidates is None else tuple(self.candidates[i])
        out["status"] = Status(out["status"])
        for k in ("observable", "within_validity"):
            out[k] = bool(out[k])
        return out


def _message(r: dict, limit: float) -> str:
    s = r["status"]
    if s == UNOBSERVABLE:
        return (f"condition number {r['condition_number']:.3g} > {limit:g}: the motor torques"
                " do not determine the load here (arm nearly stretched or EE near the yaw axis)")
    if s == AMBIGUOUS:
        loads = "; ".join(np.array2string(np.asarray(c["load_N"]), precision=2)
                          for c in r["candidates"])
        return (f"{len(r['candidates'])} stable equilibria within M_w(p) explain the same"
                f" reading (loads {loads} N): the reading does not determine the load; the one"
                " reported is the first (in a log, the one continuous with the previous"
                " answered reading)")
    if s == UNSTABLE:
        return ("the only equilibria found that explain the reading are unstable (smallest"
                f" stiffness eigenvalue {r['stiffness_margin_Nm_per_rad']:.3g} Nm/rad): the arm"
                " could not rest there, so no load is reported")
    if s == NOT_CONVERGED:
        return (f"Newton found no verified root (residuals {r['torque_residual_Nm']:.2g},"
                f" {r['equilibrium_residual_Nm']:.2g} Nm)")
    m, mw = float(np.max(r["link_moments_Nm"])), r["wrinkling_moments_Nm"]
    if s == OUTSIDE_VALIDITY:
        return (f"link moment {m:.2f} Nm exceeds M_w = {float(np.min(mw)):.2f} Nm: the fabric"
                " wrinkles, the PRBM numbers are outside their validity")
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
        out = {f.name: R.jsonable(getattr(self, f.name)) for f in fields(self)}
        out["within_validity"] = self.within_validity if self.status in ANSWERED else None
        out["ee_deflection_m"] = R.jsonable(self.ee_deflection_m)
        out["load_error_N"] = R.jsonable(self.load_error_N)
        return out


def reading_result(batch: EstimateBatch, i: int, limit=MAX_CONDITION_NUMBER, **extra):
    """Row ``i`` of a batch as an :class:`EstimateResult` (``extra``: time_s, true_load_N,
    solver)."""
    r = batch.row(i)
    return EstimateResult(message=_message(r, limit), **r, **extra)


# ----------------------------------------------------------------------------- logs

@dataclass(frozen=True)
class EstimateLogResult(Result):
    """Estimates along a log. ``status`` is "solved" when at least one reading is solved, else
    the most frequent reading status; each reading has its own (see :attr:`readings`)."""

    times_s: np.ndarray
    estimates: EstimateBatch
    max_condition_number: float
    verification: str
    solver: R.SolverInfo
    true_load_N: np.ndarray | None = None

    def reading(self, i: int) -> EstimateResult:
        truth = None if self.true_load_N is None else self.true_load_N[i]
        return reading_result(self.estimates, i, self.max_condition_number,
                              time_s=float(self.times_s[i]), true_load_N=truth)

    @property
    def readings(self) -> list[EstimateResult]:
        return [self.reading(i) for i in range(len(self.estimates))]

    def summary(self) -> dict:
        """Counts per status and the worst case over the answered readings."""
        e = self.estimates
        a = e.answered
        worst = (lambda v, f: float(f(v[a])) if a.any() else math.nan)
        out = {"n_readings": len(e), "counts": e.counts(),
               "required_pressure_kPa": worst(e.min_pressure_kPa, np.max),
               "min_wrinkling_margin_Nm": worst(e.wrinkling_margin_Nm, np.min),
               "max_link_moment_Nm": worst(np.max(e.link_moments_Nm, axis=1), np.max),
               "max_ee_deflection_m": worst(np.linalg.norm(
                   e.ee_position_m - e.rigid_ee_position_m, axis=1), np.max),
               "largest_condition_number": float(np.max(e.condition_number))}
        if self.true_load_N is not None:
            err = np.linalg.norm(e.load_N - self.true_load_N, axis=1)
            out["load_error_rms_N"] = worst(err, lambda v: np.sqrt(np.mean(v**2)))
            out["load_error_max_N"] = worst(err, np.max)
        return out

    #: Per-reading entries in the JSON of a log, at most (the summary covers every reading;
    #: ``to_dict(all_readings=True)`` or ``inflarm estimate --all-readings`` lists them all).
    MAX_JSON_READINGS = 10_000

    def to_dict(self, all_readings: bool = False) -> dict:
        n = len(self.estimates)
        shown = n if all_readings else min(n, self.MAX_JSON_READINGS)
        return R.jsonable({"status": self.status, "message": self.message, **self.summary(),
                           "max_condition_number": self.max_condition_number,
                           "verification": self.verification, "solver": self.solver,
                           "readings_listed": shown,
                           "readings": [self.reading(i).to_dict() for i in range(shown)]})


