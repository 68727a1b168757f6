"""Result objects: what a solve returns, with a JSON-ready view. No solver code here."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

SOLVED = "solved"
UNREACHABLE = "unreachable"
PRESSURE_EXCEEDED = "pressure_exceeded"
JOINT_LIMITS = "joint_limits"
NOT_CONVERGED = "not_converged"
#: Every status a solve can return; only SOLVED is an answer.
STATUSES = (SOLVED, UNREACHABLE, PRESSURE_EXCEEDED, JOINT_LIMITS, NOT_CONVERGED)


def jsonable(value):
    """numpy arrays and scalars to lists and floats; NaN and inf to None."""
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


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
        from .errors import InfeasibleTask, SolverFailure

        if self.ok:
            return self
        cls = SolverFailure if self.status == NOT_CONVERGED else InfeasibleTask
        raise cls(self.message, status=self.status, result=self)
