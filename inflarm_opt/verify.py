"""Independent checks of solver answers, in plain numpy on the model layer.

Nothing is called solved before it passes these: they re-evaluate forward kinematics, the
Jacobian and the spring torques with numpy, not with the CasADi graph the solver used.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import kinematics as kin
from . import statics
from .robot import Robot

ATOL_POSITION_M = 1e-9
ATOL_EQUILIBRIUM_NM = 1e-9
ATOL_MOMENT_NM = 1e-9
ATOL_BOUND = 1e-9


@dataclass(frozen=True)
class Verification:
    """Residuals of one answer; ``ok`` when all are within tolerance."""

    position_error_m: float
    equilibrium_residual_Nm: float
    wrinkling_excess_Nm: float
    pressure_in_range: bool
    within_motor_limits: bool

    def failures(self) -> list[str]:
        out = []
        if not self.position_error_m <= ATOL_POSITION_M:
            out.append(f"position error {self.position_error_m:.3g} m > {ATOL_POSITION_M:g} m")
        if not self.equilibrium_residual_Nm <= ATOL_EQUILIBRIUM_NM:
            out.append(
                f"equilibrium residual {self.equilibrium_residual_Nm:.3g} Nm"
                f" > {ATOL_EQUILIBRIUM_NM:g} Nm"
            )
        if not self.wrinkling_excess_Nm <= ATOL_MOMENT_NM:
            out.append(f"link moment exceeds M_w/safety factor by {self.wrinkling_excess_Nm:.3g} Nm")
        if not self.pressure_in_range:
            out.append("pressure outside the robot's range")
        if not self.within_motor_limits:
            out.append("motor angle outside its limits")
        return out

    @property
    def ok(self) -> bool:
        return not self.failures()

    def to_dict(self) -> dict:
        return {**asdict(self), "ok": self.ok}


def verify_pose(robot: Robot, q, pressure_kPa, target_m, load_N, safety_factor=1.0,
                check_pressure_range=True) -> Verification:
    """Check a 7-joint answer against the model: reach, equilibrium, wrinkling, bounds."""
    q = np.asarray(q, float)
    table = kin.flexible_dh(robot)
    pos_err = float(np.linalg.norm(kin.forward_kinematics(q, table) - np.asarray(target_m, float)))
    eq = float(np.max(np.abs(statics.equilibrium_residual(robot, q, np.asarray(load_N, float)))))
    moments = statics.link_moments(robot, q)
    excess = float(np.max(safety_factor * moments - statics.wrinkling_moments(robot, pressure_kPa)))
    lo, hi = robot.pressure_range_kPa
    in_range = (lo - ATOL_BOUND <= pressure_kPa <= hi + ATOL_BOUND) or not check_pressure_range
    limits_ok = True
    if robot.motor_limits_rad is not None:
        qm = statics.motor_angles(q)
        limits_ok = all(a - ATOL_BOUND <= v <= b + ATOL_BOUND
                        for v, (a, b) in zip(qm, robot.motor_limits_rad))
    return Verification(pos_err, eq, excess, bool(in_range), bool(limits_ok))
