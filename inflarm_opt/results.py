"""Result objects: what a solve returns, with a JSON-ready view. No solver code here."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .verify import Verification

SOLVED = "solved"
UNREACHABLE = "unreachable"
PRESSURE_EXCEEDED = "pressure_exceeded"
JOINT_LIMITS = "joint_limits"
NOT_CONVERGED = "not_converged"
UNSTABLE = "unstable_equilibrium"
#: Every status a solve can return; only SOLVED is an answer.
STATUSES = (SOLVED, UNREACHABLE, PRESSURE_EXCEEDED, JOINT_LIMITS, UNSTABLE, NOT_CONVERGED)


def jsonable(value):
    """numpy arrays and scalars to lists and floats; NaN and inf to None."""
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if hasattr(value, "to_dict"):
        return jsonable(value.to_dict())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _raise_for_status(result):
    """``result`` when solved; else InfeasibleTask (a limit) or SolverFailure (the solver)."""
    from .errors import InfeasibleTask, SolverFailure

    if result.ok:
        return result
    cls = SolverFailure if result.status == NOT_CONVERGED else InfeasibleTask
    raise cls(result.message, status=result.status, result=result)


@dataclass(frozen=True)
class SolverInfo:
    """What the solver reported: name, its own return status, iterations, seconds."""

    name: str
    return_status: str
    iterations: int
    solve_time_s: float
    build_time_s: float = 0.0
    solves: int = 1

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class Alternative:
    """Another inverse-kinematics branch that reaches the target."""

    branch: str
    motor_angles_rad: np.ndarray
    min_pressure_kPa: float

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class PoseResult:
    """Answer to one pose task. Only ``status == "solved"`` is a verified answer.

    Angles in rad, positions in m, torques and moments in Nm, pressures in kPa. On failure the
    arrays hold the solver's last iterate (or NaN) and ``message`` says why.
    """

    status: str
    message: str
    target_m: np.ndarray
    load_N: np.ndarray
    safety_factor: float
    motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    ee_position_m: np.ndarray
    spring_torques_Nm: np.ndarray
    motor_torques_Nm: np.ndarray
    link_moments_Nm: np.ndarray
    wrinkling_moments_Nm: np.ndarray
    min_pressure_kPa: float
    pressure_kPa: float
    recommended_pressure_kPa: float | None
    rigid_motor_angles_rad: np.ndarray
    rigid_ee_position_under_load_m: np.ndarray
    rigid_joint_angles_under_load_rad: np.ndarray
    branch: str
    alternatives: tuple[Alternative, ...]
    verification: object
    solver: SolverInfo
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == SOLVED

    @property
    def rigid_error_m(self) -> float:
        """How far the uncompensated (rigid-IK) motor angles put the EE from the target."""
        return float(np.linalg.norm(self.rigid_ee_position_under_load_m - self.target_m))

    def to_dict(self) -> dict:
        out = {f.name: jsonable(getattr(self, f.name)) for f in fields(self) if f.name != "extra"}
        out["rigid_error_m"] = jsonable(self.rigid_error_m)
        out.update(jsonable(self.extra))
        return out

    def raise_for_status(self) -> PoseResult:
        """Return self when solved, else raise InfeasibleTask or SolverFailure."""
        return _raise_for_status(self)


@dataclass(frozen=True)
class TrajectoryVerification:
    """Per-sample :class:`~inflarm_opt.verify.Verification` results and their worst values."""

    samples: tuple[Verification, ...]

    @property
    def ok(self) -> bool:
        return all(v.ok for v in self.samples)

    @property
    def failed_samples(self) -> list[int]:
        return [i for i, v in enumerate(self.samples) if not v.ok]

    def worst(self, attr: str) -> float:
        return max(getattr(v, attr) for v in self.samples)

    def to_dict(self) -> dict:
        return {
            "ok": self.ok, "samples_checked": len(self.samples),
            "failed_samples": self.failed_samples,
            "max_position_error_m": jsonable(self.worst("position_error_m")),
            "max_equilibrium_residual_Nm": jsonable(self.worst("equilibrium_residual_Nm")),
            "max_wrinkling_excess_Nm": jsonable(self.worst("wrinkling_excess_Nm")),
        }


#: (JSON key, TrajectoryResult attribute) of the per-sample entries.
_PER_SAMPLE = (("target_m", "targets_m"), ("load_N", "loads_N"),
               ("motor_angles_rad", "motor_angles_rad"),
               ("rigid_motor_angles_rad", "rigid_motor_angles_rad"),
               ("spring_angles_rad", "spring_angles_rad"), ("ee_position_m", "ee_position_m"),
               ("link_moments_Nm", "link_moments_Nm"), ("motor_torques_Nm", "motor_torques_Nm"))


@dataclass(frozen=True)
class TrajectoryResult:
    """Answer to a trajectory task. Only ``status == "solved"`` is a verified answer.

    Per-sample arrays have N rows: angles in rad, positions in m, moments and torques in Nm.
    ``min_pressure_kPa`` is the continuous requirement s * M_peak / (c r^3) of the sample and
    link that set it (``peak_sample``, 0-based; ``peak_link``, 1 or 2); ``pressure_kPa`` the
    NLP's shared pressure (the requirement, or the lower end of the robot's range).
    """

    status: str
    message: str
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
    peak_sample: int
    peak_link: int
    max_motor_step_rad: float
    verification: TrajectoryVerification | None
    solver: SolverInfo
    timing_s: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == SOLVED

    @property
    def n_samples(self) -> int:
        return len(self.targets_m)

    def sample_dict(self, i: int) -> dict:
        """The JSON entry of sample ``i`` (0-based)."""
        out = {"index": i}
        out.update({key: jsonable(getattr(self, attr)[i]) for key, attr in _PER_SAMPLE})
        out["verified"] = bool(self.verification is not None and self.verification.samples[i].ok)
        return out

    def to_dict(self) -> dict:
        scalars = ("status", "message", "safety_factor", "min_pressure_kPa", "pressure_kPa",
                   "recommended_pressure_kPa", "peak_moment_Nm", "peak_sample", "peak_link",
                   "max_motor_step_rad", "verification", "solver", "timing_s")
        out = {name: jsonable(getattr(self, name)) for name in scalars}
        out["n_samples"] = self.n_samples
        out["samples"] = [self.sample_dict(i) for i in range(self.n_samples)]
        return out

    def raise_for_status(self) -> TrajectoryResult:
        """Return self when solved, else raise InfeasibleTask or SolverFailure."""
        return _raise_for_status(self)
