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
    """Joint torques (n,) produced by an EE force with zero moment: J[:3]^T f."""
    if isinstance(J, (ca.SX, ca.MX)) or isinstance(force_N, (ca.SX, ca.MX)):
        return ca.mtimes(J[:3, :].T, force_N)
    return np.asarray(J)[:3, :].T @ np.asarray(force_N, float)


def _select(v, idx):
    if isinstance(v, (ca.SX, ca.MX)):
        return ca.vertcat(*[v[i] for i in idx])
    return np.asarray(v)[list(idx)]


def spring_angles(q):
    """The four spring angles of a 7-vector q."""
    return _select(q, kin.SPRING_JOINTS)


def motor_angles(q):
    """The three motor angles of a 7-vector q."""
    return _select(q, kin.MOTOR_JOINTS)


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
    return spring_torques(robot, q) - _select(load_torques(J, force_N), kin.SPRING_JOINTS)


def motor_load_torques(robot: Robot, q, force_N):
    """tau_m = J_m^T gamma_e (3,), Nm: the load torques that the motors hold."""
    J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
    return _select(load_torques(J, force_N), kin.MOTOR_JOINTS)


def link_moments_squared(robot: Robot, q):
    """Squared bending moment at each link's hinge (2,), from the spring torques (smooth)."""
    t = spring_torques(robot, q)
    m1, m2 = t[0] ** 2 + t[1] ** 2, t[2] ** 2 + t[3] ** 2
    return ca.vertcat(m1, m2) if isinstance(t, (ca.SX, ca.MX)) else np.array([m1, m2])


def link_moments(robot: Robot, q) -> np.ndarray:
    """Bending moment M = sqrt(tau_a^2 + tau_b^2) at each link's hinge (2,), Nm (numeric)."""
    return np.sqrt(link_moments_squared(robot, np.asarray(q, float)))


def wrinkling_moments(robot: Robot, pressure_kPa):
    """M_w(p) of both links (2,), Nm."""
    return np.array(
        [wrinkling_moment_kPa(pressure_kPa, r, robot.wrinkling_criterion) for r in robot.radii_m]
    )


def required_pressure_kPa(robot: Robot, moments_Nm, safety_factor: float = 1.0) -> float:
    """Lowest pressure at which every link's moment (times the safety factor) is below M_w."""
    return max(
        min_pressure_kPa(m, r, robot.wrinkling_criterion, safety_factor)
        for m, r in zip(np.asarray(moments_Nm, float), robot.radii_m)
    )
