"""Independent checks of every answer, in plain numpy on the model layer, for every job.

Nothing is called solved before it passes these: they re-evaluate forward kinematics, the
Jacobian and the spring torques with numpy (:mod:`inflarm_opt.model.statics`), not with the
CasADi graph the solver used. One :class:`Verification` per answer (a pose, a trajectory sample,
an estimation reading, a simulated equilibrium); checks that do not apply to a job are None.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..model import statics
from ..model.ops import index_array
from ..model.robot import SPRING_LIMIT_RAD

ATOL_POSITION_M = 1e-9
ATOL_EQUILIBRIUM_NM = 1e-9
ATOL_TORQUE_NM = 1e-9
ATOL_MOMENT_NM = 1e-9
ATOL_BOUND = 1e-9


@dataclass(frozen=True)
class Verification:
    """Residuals of one answer; ``ok`` when all are within tolerance.

    Attributes
    ----------
    position_error_m : |p_e - target|, m (None: no target in this job).
    equilibrium_residual_Nm : max |k q_k - J_k^T f_e|, Nm.
    wrinkling_excess_Nm : max(s M - M_w(p)) over the links, Nm (None: not a bound here).
    pressure_in_range, within_motor_limits : bound checks.
    stiffness_margin_Nm_per_rad : smallest eigenvalue of the springs' stiffness under load
        (NaN: not checked); the equilibrium is stable when it is positive.
    max_spring_angle_rad : largest |q_k|; must be within +-90 deg (NaN: not checked).
    torque_residual_Nm : max |J_m^T f_e - tau_m| (None: no measured torques in this job).
    torque_excess_Nm : max over the motors of |J_m^T f_e| - limit, Nm (None: the robot has no
        ``motor_torque_limits_Nm``); the motors hold the load when it is <= 0.
    floor_clearance_m : the lowest joint origin, mass point or end effector above the robot's
        ``floor_z_m``, m (None: no floor); the arm clears the floor when it is >= 0.
    """

    position_error_m: float | None
    equilibrium_residual_Nm: float
    wrinkling_excess_Nm: float | None
    pressure_in_range: bool
    within_motor_limits: bool
    stiffness_margin_Nm_per_rad: float = math.nan
    max_spring_angle_rad: float = math.nan
    torque_residual_Nm: float | None = None
    torque_excess_Nm: float | None = None
    floor_clearance_m: float | None = None

    def failures(self) -> list[str]:
        """One line per failed check."""
        return self._failures(True, True)

    def _failures(self, pressure: bool, stability: bool, torque: bool = True,
                  floor: bool = True) -> list[str]:
        """:meth:`failures`; the pressure range, the stability, the motor-torque limit and the
        floor checks only when asked."""
        out = []
        if floor and self.floor_clearance_m is not None and \
                not self.floor_clearance_m >= -ATOL_BOUND:
            out.append(f"the arm passes {-self.floor_clearance_m:.3g} m through the floor")
        if torque and self.torque_excess_Nm is not None and \
                not self.torque_excess_Nm <= ATOL_TORQUE_NM:
            out.append(f"a motor's load torque exceeds its limit by {self.torque_excess_Nm:.3g}"
                       " Nm")
        if self.position_error_m is not None and not self.position_error_m <= ATOL_POSITION_M:
            out.append(f"position error {self.position_error_m:.3g} m > {ATOL_POSITION_M:g} m")
        if not self.equilibrium_residual_Nm <= ATOL_EQUILIBRIUM_NM:
            out.append(f"equilibrium residual {self.equilibrium_residual_Nm:.3g} Nm"
                       f" > {ATOL_EQUILIBRIUM_NM:g} Nm")
        if self.torque_residual_Nm is not None and not self.torque_residual_Nm <= ATOL_TORQUE_NM:
            out.append(f"motor torque residual {self.torque_residual_Nm:.3g} Nm"
                       f" > {ATOL_TORQUE_NM:g} Nm")
        if self.wrinkling_excess_Nm is not None and not self.wrinkling_excess_Nm <= ATOL_MOMENT_NM:
            out.append(f"link moment exceeds M_w/safety factor by {self.wrinkling_excess_Nm:.3g} Nm")
        if pressure and not self.pressure_in_range:
            out.append("pressure outside the robot's range")
        if not self.within_motor_limits:
            out.append("motor angle outside its limits")
        if self.max_spring_angle_rad > SPRING_LIMIT_RAD + ATOL_BOUND:
            out.append(f"a spring is bent {math.degrees(self.max_spring_angle_rad):.1f} deg,"
                       " beyond +-90 deg (a folded link)")
        if stability and not self.stable:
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
        the answer is an equilibrium, only an unstable one."""
        return not self._failures(False, False)

    def ok_but_pressure(self) -> bool:
        """Every check passes except, possibly, the pressure range."""
        return not self._failures(False, True)

    def ok_but_torque(self) -> bool:
        """Every check passes except, possibly, the motors' torque limits (and the pressure's
        upper bound)."""
        return not self._failures(False, True, False)

    def ok_but_floor(self) -> bool:
        """Every check passes except, possibly, the floor (and the pressure's upper bound)."""
        return not self._failures(False, True, True, False)

    def to_dict(self) -> dict:
        return {**asdict(self), "ok": self.ok}


def _rows(a, n, width):
    a = np.asarray(a, float)
    if a.shape == (n, width):
        return a
    if n == 1 and a.shape == (width,):  # one answer: a view (broadcast_to costs 6 us)
        return a[None]
    return np.broadcast_to(a, (n, width))


def _max_abs(r):
    r = np.abs(r)
    return np.where(np.isfinite(r).all(axis=-1), r.max(axis=-1), np.inf)


def verify_equilibria(robot, Q, loads_N, *, targets_m=None, pressure_kPa=None,
                      safety_factor=1.0, check_pressure_range=True, motor_torques_Nm=None,
                      check_motor_limits=True, jacobian=None, moments=None,
                      out=None) -> list[Verification]:
    """Check N answers at once (numpy, batched): one Verification per row.

    Parameters
    ----------
    robot : Robot
    Q : (N, n_joints) joint angles, rad.
    loads_N : (N, 3) or (3,) EE loads, N.
    targets_m : (N, 3) or (3,), optional; checks the EE position.
    pressure_kPa : float or (N,), optional; checks the wrinkling bound and the range.
    safety_factor : float >= 1, the wrinkling bound's factor.
    check_pressure_range : bool; False accepts pressures beyond the robot's range.
    motor_torques_Nm : (N, n_motors), optional; checks J_m^T f_e against the readings.
    check_motor_limits : bool; check the robot's motor limits.
    jacobian : (N, 6, n_joints), optional; the Jacobians at Q when the caller has them.
    moments : (N, n_links), optional; the link moments at Q (statics.link_moments) when the
        caller has them.
    out : dict, optional; receives the model's numbers the checks computed
        (:func:`equilibrium_checks`).

    Returns
    -------
    list of N Verification
    """
    return verifications(equilibrium_checks(
        robot, Q, loads_N, targets_m=targets_m, pressure_kPa=pressure_kPa,
        safety_factor=safety_factor, check_pressure_range=check_pressure_range,
        motor_torques_Nm=motor_torques_Nm, check_motor_limits=check_motor_limits,
        jacobian=jacobian, moments=moments, out=out))


def equilibrium_checks(robot, Q, loads_N, *, targets_m=None, pressure_kPa=None,
                       safety_factor=1.0, check_pressure_range=True, motor_torques_Nm=None,
                       check_motor_limits=True, jacobian=None, moments=None,
                       out=None) -> dict:
    """:func:`verify_equilibria`'s numbers as arrays (N,), keyed by the
    :class:`Verification` field names (None: not checked), for batches too large for one
    object per answer (an estimation log). ``out``, a dict, receives the model's numbers
    the checks computed on the way: "joint_torques" (N, n_joints), "ee" (N, 3) with
    targets, "moments" and "wrinkling" (N, n_links) with a pressure."""
    st = robot.structure
    Q = np.atleast_2d(np.asarray(Q, float))
    n = Q.shape[0]
    loads = _rows(loads_N, n, 3)
    finite = np.isfinite(Q).all(axis=-1) & np.isfinite(loads).all(axis=-1)
    every = bool(finite.all())
    Qc = Q if every else np.where(finite[:, None], Q, 0.0)
    # every model function sees the same (n, n_joints) array: one frames pass, cached
    J = statics.jacobian(robot, Qc) if jacobian is None else jacobian
    if J.shape != (n, 6, st.n_joints):
        J = np.reshape(J, (n, 6, st.n_joints))
    tj = statics.joint_load_torques(robot, Qc, loads, J)
    eq = _max_abs(statics.equilibrium_residual(robot, Qc, loads, J, joint_torques=tj))
    out = {} if out is None else out
    out["joint_torques"] = tj
    pos = None
    if targets_m is not None:
        ee = out["ee"] = statics.ee_position(robot, Qc)
        pos = np.sqrt(((ee - _rows(targets_m, n, 3)) ** 2).sum(axis=-1))
    torque = None
    if motor_torques_Nm is not None:
        tau = _rows(motor_torques_Nm, n, st.n_motors)
        torque = _max_abs(statics.motor_torque_residual(robot, Qc, loads, tau, J))
    excess, in_range = None, np.ones(n, bool)
    if pressure_kPa is not None:
        p = np.asarray(pressure_kPa, float)
        p = p if p.shape == (n,) else p.reshape(1) if n == 1 and p.ndim == 0 else \
            np.broadcast_to(p, (n,))
        mw = out["wrinkling"] = statics.wrinkling_moments(robot, p).T
        m = out["moments"] = statics.link_moments(robot, Qc) if moments is None or not every \
            else np.reshape(moments, (n, st.n_links))
        excess = (safety_factor * m - mw).max(axis=-1)
        lo, hi = robot.pressure_range_kPa
        in_range = ((lo - ATOL_BOUND <= p) & (p <= hi + ATOL_BOUND)) | (not check_pressure_range)
    limits_ok = np.ones(n, bool)
    if check_motor_limits and robot.motor_limits_rad is not None:
        qm = Qc.take(index_array(st.motor_joints), axis=-1)
        for j, (a, b) in enumerate(robot.motor_limits_rad):
            limits_ok &= (a - ATOL_BOUND <= qm[:, j]) & (qm[:, j] <= b + ATOL_BOUND)
    margin = statics.stability_margin(robot, Qc, loads, J)
    bent = np.abs(Qc.take(index_array(st.spring_joints), axis=-1)).max(axis=-1)
    torque_excess = None
    if robot.motor_torque_limits_Nm is not None:
        held = np.abs(statics.motor_load_torques(robot, Qc, loads, J))
        torque_excess = np.max(held - np.asarray(robot.motor_torque_limits_Nm), axis=-1)
        if not every:
            torque_excess = np.where(finite, torque_excess, np.inf)
    clearance = None
    if robot.floor_z_m is not None:
        clearance = np.min(statics.floor_heights(robot, Qc), axis=-1) - robot.floor_z_m
        if not every:
            clearance = np.where(finite, clearance, -np.inf)
    if not every:  # a non-finite answer fails the residual and range checks; its stability
        eq, bent = np.where(finite, eq, np.inf), np.where(finite, bent, np.inf)  # is unknown
        margin, in_range = np.where(finite, margin, np.nan), in_range & finite
    return {"position_error_m": pos, "equilibrium_residual_Nm": eq,
            "wrinkling_excess_Nm": excess, "pressure_in_range": in_range,
            "within_motor_limits": limits_ok, "stiffness_margin_Nm_per_rad": margin,
            "max_spring_angle_rad": bent, "torque_residual_Nm": torque,
            "torque_excess_Nm": torque_excess, "floor_clearance_m": clearance}


def passed(checks: dict, pressure: bool = True, stability: bool = True,
           torque: bool = True, floor: bool = True) -> np.ndarray:
    """(N,) bool: which answers of :func:`equilibrium_checks` pass, the same rules as
    :meth:`Verification.failures` (``pressure`` / ``stability`` / ``torque`` False: those
    checks are ignored, as :meth:`Verification.ok_but_pressure` / ``ok_but_stability`` /
    ``ok_but_torque``)."""
    ok = checks["equilibrium_residual_Nm"] <= ATOL_EQUILIBRIUM_NM
    keys = [("position_error_m", ATOL_POSITION_M), ("torque_residual_Nm", ATOL_TORQUE_NM),
            ("wrinkling_excess_Nm", ATOL_MOMENT_NM)]
    if torque:
        keys.append(("torque_excess_Nm", ATOL_TORQUE_NM))
    for key, tol in keys:
        if checks.get(key) is not None:
            ok &= checks[key] <= tol
    if pressure:
        ok &= checks["pressure_in_range"]
    ok &= checks["within_motor_limits"]
    ok &= ~(checks["max_spring_angle_rad"] > SPRING_LIMIT_RAD + ATOL_BOUND)
    if stability:
        ok &= ~(checks["stiffness_margin_Nm_per_rad"] <= 0)
    if floor and checks.get("floor_clearance_m") is not None:
        ok &= checks["floor_clearance_m"] >= -ATOL_BOUND
    return ok


def verifications(checks: dict) -> list[Verification]:
    """One :class:`Verification` per answer of :func:`equilibrium_checks`."""
    c = checks
    n = len(c["equilibrium_residual_Nm"])
    none = [None] * n
    cols = [none if c.get(k) is None else c[k].tolist() for k in
            ("position_error_m", "wrinkling_excess_Nm", "torque_residual_Nm",
             "torque_excess_Nm", "floor_clearance_m")]
    return [Verification(pos, eq, ex, inr, lim, mar, bent, tq, tx, fl) for pos, eq, ex, inr,
            lim, mar, bent, tq, tx, fl in zip(cols[0], c["equilibrium_residual_Nm"].tolist(),
                                              cols[1], c["pressure_in_range"].tolist(),
                                              c["within_motor_limits"].tolist(),
                                              c["stiffness_margin_Nm_per_rad"].tolist(),
                                              c["max_spring_angle_rad"].tolist(), cols[2],
                                              cols[3], cols[4])]


def pose_checks(robot, Q, pressure_kPa, targets_m, loads_N, safety_factor=1.0,
                check_pressure_range=True) -> dict:
    """:func:`verify_poses` as arrays (:func:`equilibrium_checks`)."""
    return equilibrium_checks(robot, Q, loads_N, targets_m=targets_m, pressure_kPa=pressure_kPa,
                              safety_factor=safety_factor,
                              check_pressure_range=check_pressure_range)


def verify_poses(robot, Q, pressure_kPa, targets_m, loads_N, safety_factor=1.0,
                 check_pressure_range=True, *, jacobian=None, moments=None,
                 out=None) -> list[Verification]:
    """Inverse-statics answers (pose, trajectory samples): every check, batched (``jacobian``,
    ``moments`` and ``out``: as :func:`verify_equilibria`'s)."""
    return verify_equilibria(robot, Q, loads_N, targets_m=targets_m, pressure_kPa=pressure_kPa,
                             safety_factor=safety_factor,
                             check_pressure_range=check_pressure_range, jacobian=jacobian,
                             moments=moments, out=out)


def verify_pose(robot, q, pressure_kPa, target_m, load_N, safety_factor=1.0,
                check_pressure_range=True, *, jacobian=None, moments=None,
                out=None) -> Verification:
    """Check one answer against the model: reach, equilibrium, stability, wrinkling, bounds."""
    return verify_poses(robot, np.asarray(q, float)[None, :], pressure_kPa, target_m, load_N,
                        safety_factor, check_pressure_range, jacobian=jacobian,
                        moments=moments, out=out)[0]


def stiffness_margin(robot, Q, loads_N) -> np.ndarray:
    """Smallest stiffness eigenvalue (N,) of answers Q (N, n_joints); see
    :func:`inflarm_opt.model.statics.stability_margin`."""
    Q = np.atleast_2d(np.asarray(Q, float))
    return statics.stability_margin(robot, Q, _rows(loads_N, Q.shape[0], 3))
