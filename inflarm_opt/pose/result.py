"""The pose job's result: motor angles, deflections, moments and the minimum pressure."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..core.results import Result, SolverInfo, jsonable


@dataclass(frozen=True)
class Alternative:
    """Another inverse-kinematics branch that reaches the target."""

    branch: str
    motor_angles_rad: np.ndarray
    min_pressure_kPa: float

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class PoseResult(Result):
    """Answer to one pose task. Only ``status == "solved"`` is a verified answer.

    Angles in rad, positions in m, torques and moments in Nm, pressures in kPa. On failure the
    arrays hold the solver's last iterate (or NaN) and ``message`` says why.
    """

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
    def rigid_error_m(self) -> float:
        """How far the uncompensated (rigid-IK) motor angles put the EE from the target."""
        return float(np.linalg.norm(self.rigid_ee_position_under_load_m - self.target_m))

    def to_dict(self) -> dict:
        out = {f.name: jsonable(getattr(self, f.name)) for f in fields(self) if f.name != "extra"}
        out["rigid_error_m"] = jsonable(self.rigid_error_m)
        out.update(jsonable(self.extra))
        return out
