"""Independent checks of solver answers, in plain numpy on the model layer.

Nothing is called solved before it passes these: they re-evaluate forward kinematics, the
Jacobian and the spring torques with numpy, not with the CasADi graph the solver used.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from . import kinematics as kin
from . import statics
from .robot import Robot

ATOL_POSITION_M = 1e-9
ATOL_EQUILIBRIUM_NM = 1e-9
ATOL_MOMENT_NM = 1e-9
ATOL_BOUND = 1e-9
FD_STEP_RAD = 1e-6


@dataclass(frozen=True)
class Verification:
    """Residuals of one answer; ``ok`` when all are within tolerance."""

    position_error_m: float
    equilibrium_residual_Nm: float
    wrinkling_excess_Nm: float
    pressure_in_range: bool
    within_motor_limits: bool
    stiffness_margin_Nm_per_rad: float = math.nan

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
        if not self.stable:
            out.append(f"unstable equilibrium (smallest eigenvalue of the springs' stiffness"
                       f" under load {self.stiffness_margin_Nm_per_rad:.3g} Nm/rad)")
        return out

    @property
    def stable(self) -> bool:
        """The springs' equilibrium is a minimum of the potential (NaN: not checked)."""
        return not self.stiffness_margin_Nm_per_rad <= 0

    @property
    def ok(self) -> bool:
        return not self.failures()

    def ok_but_stability(self) -> bool:
        """Every check passes except stability (and, possibly, the pressure's upper bound):
        the answer is an equilibrium on the target, only an unstable one."""
        return replace(self, stiffness_margin_Nm_per_rad=math.nan, pressure_in_range=True).ok

    def to_dict(self) -> dict:
        return {**asdict(self), "ok": self.ok}


def verify_poses(robot: Robot, Q, pressure_kPa, targets_m, loads_N, safety_factor=1.0,
                 check_pressure_range=True) -> list[Verification]:
    """Check N answers at once (numpy, batched): one Verification per row.

    Parameters
    ----------
    Q : (N, 7) joint angles, rad.
    pressure_kPa : float or (N,) pressures.
    targets_m, loads_N : (N, 3) (or (3,), shared by every row).
    """
    Q = np.atleast_2d(np.asarray(Q, float))
    n = Q.shape[0]
    targets = np.broadcast_to(np.asarray(targets_m, float), (n, 3))
    loads = np.broadcast_to(np.asarray(loads_N, float), (n, 3))
    p = np.broadcast_to(np.asarray(pressure_kPa, float), (n,))
    table = kin.flexible_dh(robot)
    # one pose takes the model's unbatched fast path; the results are reshaped to (n, ...)
    Qe, fe = (Q[0], loads[0]) if n == 1 else (Q, loads)
    ee = np.reshape(kin.forward_kinematics(Qe, table), (n, 3))
    pos_err = np.linalg.norm(ee - targets, axis=-1)
    res = np.reshape(statics.equilibrium_residual(robot, Qe, fe), (n, 4))
    eq = np.max(np.abs(res), axis=-1)
    mw = statics.wrinkling_moments(robot, p).T
    excess = np.max(safety_factor * statics.link_moments(robot, Q) - mw, axis=-1)
    lo, hi = robot.pressure_range_kPa
    in_range = ((lo - ATOL_BOUND <= p) & (p <= hi + ATOL_BOUND)) | (not check_pressure_range)
    limits_ok = np.ones(n, bool)
    if robot.motor_limits_rad is not None:
        qm = statics.motor_angles(Q)
        for j, (a, b) in enumerate(robot.motor_limits_rad):
            limits_ok &= (a - ATOL_BOUND <= qm[:, j]) & (qm[:, j] <= b + ATOL_BOUND)
    margin = stiffness_margin(robot, Q, loads)
    return [Verification(float(pos_err[i]), float(eq[i]), float(excess[i]), bool(in_range[i]),
                         bool(limits_ok[i]), float(margin[i])) for i in range(n)]


def stiffness_margin(robot: Robot, Q, loads_N, step_rad=FD_STEP_RAD) -> np.ndarray:
    """Smallest eigenvalue (N,) of H = d(k q_k - J_k^T f)/dq_k, Nm/rad, by central differences.

    H is the Hessian of the potential 1/2 sum k q_k^2 - f . p_e over the spring angles: the
    equilibrium is stable (what the arm would settle into) only when H is positive definite.
    """
    Q = np.atleast_2d(np.asarray(Q, float))
    n = Q.shape[0]
    loads = np.broadcast_to(np.asarray(loads_N, float), (n, 3))
    D = np.zeros((2, 4, 1, 7))  # (+/-, spring, 1, joint): all 8 perturbations in one call
    for j, col in enumerate(kin.SPRING_JOINTS):
        D[0, j, 0, col], D[1, j, 0, col] = step_rad, -step_rad
    r = statics.equilibrium_residual(robot, Q[None, None] + D, loads[None, None])
    H = np.moveaxis((r[0] - r[1]) / (2 * step_rad), 0, -1)  # (n, 4 residuals, 4 springs)
    return np.linalg.eigvalsh(0.5 * (H + np.swapaxes(H, -1, -2)))[..., 0]


def verify_pose(robot: Robot, q, pressure_kPa, target_m, load_N, safety_factor=1.0,
                check_pressure_range=True) -> Verification:
    """Check a 7-joint answer against the model: reach, equilibrium, wrinkling, bounds."""
    return verify_poses(robot, np.asarray(q, float)[None, :], pressure_kPa, target_m, load_N,
                        safety_factor, check_pressure_range)[0]
