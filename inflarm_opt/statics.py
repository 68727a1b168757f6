"""Elastostatics of the flexible arm (article eqs. 5-7), on numbers or CasADi symbols.

Sign convention (MODEL.md): f_e is the force the environment applies to the end effector,
mu_e = 0; tau = J^T [f_e; 0] is the load torque at each joint; at equilibrium each spring
holds k q_k = J_k^T gamma_e.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from . import kinematics as kin
from .link import min_pressure_kPa, wrinkling_moment_kPa
from .robot import Robot


def load_torques(J, force_N):
    """Joint torques (..., n) produced by an EE force with zero moment: J[:3]^T f.

    numpy inputs may be batched: J (..., 6, n), force (..., 3).
    """
    if isinstance(J, (ca.SX, ca.MX)) or isinstance(force_N, (ca.SX, ca.MX)):
        return ca.mtimes(J[:3, :].T, force_N)
    J, f = np.asarray(J, float), np.asarray(force_N, float)
    return np.einsum("...ij,...i->...j", J[..., :3, :], f)


def select(v, idx):
    """Entries ``idx`` of the last axis (numpy) or of a CasADi column."""
    if isinstance(v, (ca.SX, ca.MX)):
        return ca.vertcat(*[v[i] for i in idx])
    return np.asarray(v)[..., list(idx)]


def spring_angles(q):
    """The four spring angles of a 7-vector q."""
    return select(q, kin.SPRING_JOINTS)


def motor_angles(q):
    """The three motor angles of a 7-vector q."""
    return select(q, kin.MOTOR_JOINTS)


def spring_torques(robot: Robot, q):
    """Spring torques k q_k (4,), Nm."""
    k = robot.stiffness_vector
    qk = spring_angles(q)
    if isinstance(qk, (ca.SX, ca.MX)):
        return ca.vertcat(*[k[i] * qk[i] for i in range(4)])
    return np.asarray(k) * qk


def equilibrium_residual(robot: Robot, q, force_N):
    """k q_k - J_k(q)^T f_e (4,), Nm: zero when the springs balance the load."""
    J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
    return spring_torques(robot, q) - select(load_torques(J, force_N), kin.SPRING_JOINTS)


def motor_load_torques(robot: Robot, q, force_N):
    """tau_m = J_m^T gamma_e (3,), Nm: the load torques that the motors hold."""
    J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
    return select(load_torques(J, force_N), kin.MOTOR_JOINTS)


def link_moments_squared(robot: Robot, q):
    """Squared bending moment at each link's hinge (..., 2), from the spring torques (smooth)."""
    t = spring_torques(robot, q)
    if isinstance(t, (ca.SX, ca.MX)):
        return ca.vertcat(t[0] ** 2 + t[1] ** 2, t[2] ** 2 + t[3] ** 2)
    return np.stack([t[..., 0] ** 2 + t[..., 1] ** 2, t[..., 2] ** 2 + t[..., 3] ** 2], axis=-1)


def link_moments(robot: Robot, q) -> np.ndarray:
    """Bending moment M = sqrt(tau_a^2 + tau_b^2) at each link's hinge (..., 2), Nm."""
    return np.sqrt(link_moments_squared(robot, np.asarray(q, float)))


def wrinkling_moments(robot: Robot, pressure_kPa):
    """M_w(p) of both links, Nm: (2,) for one pressure in kPa, (2, N) for N pressures."""
    p = np.asarray(pressure_kPa, float)
    return np.array([wrinkling_moment_kPa(p, r, robot.wrinkling_criterion)
                     for r in robot.radii_m])


def required_pressure_kPa(robot: Robot, moments_Nm, safety_factor=1.0):
    """Lowest pressure at which every link's moment (times the safety factor) is below M_w.

    moments_Nm (..., 2) -> kPa (...); a float for one pose.
    """
    m = np.asarray(moments_Nm, float)
    per_link = np.stack([min_pressure_kPa(m[..., i], r, robot.wrinkling_criterion,
                                          safety_factor)
                         for i, r in enumerate(robot.radii_m)], axis=-1)
    out = np.max(per_link, axis=-1)
    return float(out) if out.ndim == 0 else out
