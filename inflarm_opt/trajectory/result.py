"""The trajectory job's result: per-sample angles, moments and one shared pressure."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from ..core.results import Result, SolverInfo, jsonable
from ..core.verify import Verification, passed, verifications


@dataclass(frozen=True)
class TrajectoryVerification:
    """Every sample's checks (:func:`~inflarm_opt.core.verify.equilibrium_checks`, arrays) and
    their worst values; ``samples`` gives one :class:`~inflarm_opt.core.verify.Verification`
    per sample (built on first use)."""

    checks: dict

    @functools.cached_property
    def samples(self) -> tuple[Verification, ...]:
        return tuple(verifications(self.checks))

    @functools.cached_property
    def passed(self) -> np.ndarray:
        """(N,) bool: the samples that pass every check."""
        return passed(self.checks)

    @property
    def ok(self) -> bool:
        return bool(self.passed.all())

    @property
    def failed_samples(self) -> list[int]:
        return np.flatnonzero(~self.passed).tolist()

    def ok_but_pressure(self) -> bool:
        """Every sample passes every check except, possibly, the pressure range."""
        return bool(passed(self.checks, pressure=False).all())

    def ok_but_torque(self) -> bool:
        """Every sample passes every check except, possibly, the motors' torque limits and
        the pressure range."""
        return bool(passed(self.checks, pressure=False, torque=False).all())

    def worst(self, attr: str) -> float:
        return float(np.max(self.checks[attr]))

    def to_dict(self) -> dict:
        return {
            "ok": self.ok, "samples_checked": len(self.checks["equilibrium_residual_Nm"]),
            "failed_samples": self.failed_samples,
            "max_position_error_m": jsonable(self.worst("position_error_m")),
            "max_equilibrium_residual_Nm": jsonable(self.worst("equilibrium_residual_Nm")),
            "max_wrinkling_excess_Nm": jsonable(self.worst("wrinkling_excess_Nm")),
            # with the robot's floor: the lowest point's height above it over the path, m (as
            # a pose's verification has it; null without a floor)
            "min_floor_clearance_m": jsonable(self.min_floor_clearance_m),
        }

    @property
    def min_floor_clearance_m(self) -> float | None:
        """The lowest clearance above the robot's floor over every sample, m (None: no floor;
        NaN, null in the JSON, when a sample has none to give)."""
        c = self.checks.get("floor_clearance_m")
        if c is None:
            return None
        c = np.asarray(c, float)
        return float(np.min(c)) if c.size else None


#: (JSON key, TrajectoryResult attribute) of the per-sample entries.
_PER_SAMPLE = (("target_m", "targets_m"), ("load_N", "loads_N"),
               ("motor_angles_rad", "motor_angles_rad"),
               ("rigid_motor_angles_rad", "rigid_motor_angles_rad"),
               ("spring_angles_rad", "spring_angles_rad"), ("ee_position_m", "ee_position_m"),
               ("link_moments_Nm", "link_moments_Nm"), ("motor_torques_Nm", "motor_torques_Nm"))


@dataclass(frozen=True)
class TrajectoryResult(Result):
    """Answer to a trajectory task. Only ``status == "solved"`` is a verified answer.

    Per-sample arrays have N rows: angles in rad, positions in m, moments and torques in Nm.
    ``min_pressure_kPa`` is the continuous requirement s * M_peak / (c r^3) of the sample and
    link that set it (``peak_sample``, 0-based; ``peak_link``, 1 or 2); ``pressure_kPa`` the
    NLP's shared pressure (the requirement, or the lower end of the robot's range).
    """

    targets_m: np.ndarray
    loads_N: np.ndarray
    safety_factor: float
    motor_angles_rad: np.ndarray
    rigid_motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    ee_position_m: np.ndarray
    link_moments_Nm: np.ndarray
    motor_torques_Nm: np.ndarray
    min_pressure_kPa: float
    pressure_kPa: float
    recommended_pressure_kPa: float | None
    peak_moment_Nm: float
    peak_sample: int | None  # None: no path was solved (nor its peak)
    peak_link: int | None
    max_motor_step_rad: float
    verification: TrajectoryVerification | None
    solver: SolverInfo
    timing_s: dict = field(default_factory=dict)
    #: (N, 3) and (N, n_links): the weight's share of the motor torques and link moments
    #: (robots with weight; None without)
    weight_motor_torques_Nm: np.ndarray | None = None
    weight_link_moments_Nm: np.ndarray | None = None
    #: With a stiffness table (k(p)): the pressure the motor angles are for, kPa, and the
    #: minimum pressure's own path: motor angles (N, 3), spring angles (N, n_springs) and its
    #: checks at k(p_min) and p_min; None for a constant k.
    operating_pressure_kPa: float | None = None
    min_pressure_motor_angles_rad: np.ndarray | None = None
    min_pressure_spring_angles_rad: np.ndarray | None = None
    min_pressure_verification: TrajectoryVerification | None = None
    #: With the robot's ``stiffness_uncertainty``: the spread's effect per sample
    #: (:class:`~inflarm_opt.uncertainty.analysis.PathUncertainty`); None without.
    uncertainty: object = None
    #: (N,) each sample's time from the start, s (a task with a speed); None without.
    time_s: np.ndarray | None = None
    #: The springs' names, in the order of ``spring_angles_rad`` (link1_out ... for one hinge a
    #: link, link1_h1_out ... for beams), as the CSV's columns.
    spring_names: tuple = ()

    @property
    def duration_s(self) -> float | None:
        """The move's duration, s (None without times)."""
        return None if self.time_s is None else float(self.time_s[-1] - self.time_s[0])

    @property
    def n_samples(self) -> int:
        return len(self.targets_m)

    def sample_dict(self, i: int) -> dict:
        """The JSON entry of sample ``i`` (0-based)."""
        out = {"index": i}
        if self.time_s is not None:
            out["time_s"] = float(self.time_s[i])
        out.update({key: jsonable(getattr(self, attr)[i]) for key, attr in _PER_SAMPLE})
        for key in ("weight_motor_torques_Nm", "weight_link_moments_Nm",
                    "min_pressure_motor_angles_rad", "min_pressure_spring_angles_rad"):
            if getattr(self, key) is not None:
                out[key] = jsonable(getattr(self, key)[i])
        out["verified"] = bool(self.verification is not None and self.verification.passed[i])
        if self.min_pressure_verification is not None:
            out["min_pressure_verified"] = bool(self.min_pressure_verification.passed[i])
        return out

    def to_dict(self) -> dict:
        scalars = ("status", "message", "safety_factor", "min_pressure_kPa", "pressure_kPa",
                   "recommended_pressure_kPa", "peak_moment_Nm", "peak_sample", "peak_link",
                   "max_motor_step_rad", "verification", "solver", "timing_s")
        out = {name: jsonable(getattr(self, name)) for name in scalars}
        if self.operating_pressure_kPa is not None:
            out["operating_pressure_kPa"] = self.operating_pressure_kPa
        if self.min_pressure_verification is not None:
            out["min_pressure_verification"] = jsonable(self.min_pressure_verification)
        if self.uncertainty is not None:
            out["uncertainty"] = jsonable(self.uncertainty)
        if self.time_s is not None:
            out["duration_s"] = self.duration_s
        out["n_samples"] = self.n_samples
        if self.spring_names:
            out["spring_names"] = list(self.spring_names)
        out["samples"] = [self.sample_dict(i) for i in range(self.n_samples)]
        out["ok"] = self.ok  # (as every result's to_dict has it)
        return out
