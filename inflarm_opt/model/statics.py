"""Elastostatics of the flexible arm, written once for every job and the baseline.

On numbers (numpy, batched over leading axes) and on CasADi symbols alike; ``arm`` is a
:class:`~inflarm_opt.model.robot.Robot` or :class:`~inflarm_opt.model.params.ArmParams`, so the
robot's numbers may themselves be symbols (a built function's parameters).

Sign convention (docs/model.md): f_e is the force the environment applies to the end
effector, with zero moment; tau = J^T [f_e; 0] is the load torque at each joint; at equilibrium
each spring holds k q_k = J_k^T f_e, and the motors hold tau_m = J_m^T f_e.

Everything physical lives here: the spring torques and the article's fixed-point step, the load
from motor torques, the equilibrium and motor-torque residuals, the link moments, the wrinkling
moment and the minimum pressure, the springs' stiffness under load and the stability margin.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from . import kinematics as kin
from .link import min_pressure_kPa, wrinkling_moment_kPa
from .ops import is_casadi, ops_for
from .params import as_params


def select(v, idx):
    """Entries ``idx`` of the last axis (numpy) or of a CasADi column."""
    return ops_for(v).select(v, idx)


def spring_angles(q, structure=None):
    """The spring angles of joint vectors q (..., n_joints)."""
    return select(q, (structure or kin.Structure()).spring_joints)


def motor_angles(q, structure=None):
    """The motor angles of joint vectors q (..., n_joints)."""
    return select(q, (structure or kin.Structure()).motor_joints)


def load_torques(J, force_N):
    """Joint torques (..., n) produced by an EE force with zero moment: J[:3]^T f."""
    if is_casadi(J, force_N):
        return ca.mtimes(J[:3, :].T, force_N)
    J, f = np.asarray(J, float), np.asarray(force_N, float)
    return np.einsum("...ij,...i->...j", J[..., :3, :], f)


def jacobian(arm, q):
    """Geometric Jacobian (..., 6, n_joints) of the flexible arm at q."""
    return kin.geometric_jacobian(q, kin.flexible_dh(arm))


def ee_position(arm, q):
    """End-effector position (..., 3) of the flexible arm at q, m."""
    return kin.forward_kinematics(q, kin.flexible_dh(arm))


def spring_torques(arm, q):
    """Spring torques k q_k (..., n_springs), Nm."""
    P = as_params(arm)
    qk = select(q, P.structure.spring_joints)
    if is_casadi(qk, P.k):
        return P.k * qk
    return np.asarray(P.k) * qk


def equilibrium_residual(arm, q, force_N, J=None):
    """k q_k - J_k(q)^T f_e (..., n_springs), Nm: zero when the springs balance the load."""
    P = as_params(arm)
    J = jacobian(P, q) if J is None else J
    return spring_torques(P, q) - select(load_torques(J, force_N), P.structure.spring_joints)


def motor_load_torques(arm, q, force_N, J=None):
    """tau_m = J_m^T f_e (..., n_motors), Nm: the load torques that the motors hold."""
    P = as_params(arm)
    J = jacobian(P, q) if J is None else J
    return select(load_torques(J, force_N), P.structure.motor_joints)


def motor_torque_residual(arm, q, force_N, motor_torques_Nm, J=None):
    """J_m(q)^T f_e - tau_m (..., n_motors), Nm: zero when the load explains the readings."""
    return motor_load_torques(arm, q, force_N, J) - motor_torques_Nm


def spring_step(arm, q, force_N, J=None):
    """The article's fixed-point step: new spring angles J_k(q)^T f_e / k (..., n_springs).

    Iterating q_k <- spring_step(q) is the article's spring loop (Fig. 5); its fixed points are
    the roots of :func:`equilibrium_residual`.
    """
    P = as_params(arm)
    J = jacobian(P, q) if J is None else J
    t = select(load_torques(J, force_N), P.structure.spring_joints)
    return t / P.k if is_casadi(t, P.k) else t / np.asarray(P.k)


def load_from_motor_torques(arm, q, motor_torques_Nm, J=None, ridge_m2=0.0):
    """The EE load f_e (..., 3) that explains the motors' load torques at q.

    Solves tau_m = J_m(q)^T f_e (3 equations, mu_e = 0) in the least-squares sense with an
    optional ridge: (A^T A + ridge I) f = A^T tau_m with A = J_m^T (3 x n_motors). With
    ``ridge_m2 = 0`` and three motors this is the exact 3x3 solve of the article's loop.
    """
    P = as_params(arm)
    J = jacobian(P, q) if J is None else J
    ops = ops_for(J, motor_torques_Nm)
    A = ops.transpose(ops.cols(ops.rows(J, range(3)), P.structure.motor_joints))  # tau = A f
    At = ops.transpose(A)
    if not is_casadi(J, motor_torques_Nm):
        N = At @ A + ridge_m2 * np.eye(3)
        return ops.solve(N, ops.matvec(At, np.asarray(motor_torques_Nm, float)))
    return ca.solve(ca.mtimes(At, A) + ridge_m2 * ca.SX.eye(3), ca.mtimes(At, motor_torques_Nm))


def link_moments_squared(arm, q):
    """Squared bending moment at each hinge (..., n_hinges), from its two springs (smooth)."""
    P = as_params(arm)
    t = spring_torques(P, q)
    pairs = P.structure.hinge_springs()
    if is_casadi(t):
        return ca.vertcat(*[t[a] ** 2 + t[b] ** 2 for a, b in pairs])
    a, b = np.array(pairs).T
    return t[..., a] ** 2 + t[..., b] ** 2


def hinge_moments(arm, q):
    """Bending moment M = sqrt(tau_a^2 + tau_b^2) at each hinge (..., n_hinges), Nm."""
    return np.sqrt(link_moments_squared(arm, np.asarray(q, float)))


def link_moments(arm, q) -> np.ndarray:
    """Largest hinge bending moment of each link (..., n_links), Nm (numpy)."""
    P = as_params(arm)
    m = hinge_moments(P, q)
    st = P.structure
    if st.n_hinges == st.n_links:  # one hinge per link: its moment
        return m
    return np.stack([m[..., list(st.hinges_of_link(i))].max(axis=-1)
                     for i in range(st.n_links)], axis=-1)


def wrinkling_moment(arm, pressure_kPa, link=None):
    """M_w(p) = c p r^3 of each link, Nm: (n_links,) for one pressure, (n_links, N) for N.

    With ``link`` given, that link's M_w only (numbers or symbols, the pressure in kPa).
    """
    P = as_params(arm)
    c = P.wrinkling_coefficient
    if link is not None:
        return wrinkling_moment_kPa(pressure_kPa, P.radius[link], c)
    p = np.asarray(pressure_kPa, float)
    return np.array([wrinkling_moment_kPa(p, P.radius[i], c) for i in range(P.structure.n_links)])


def wrinkling_moments(arm, pressure_kPa):
    """M_w(p) of both links, Nm: (n_links,) for one pressure in kPa, (n_links, N) for N."""
    return wrinkling_moment(arm, pressure_kPa)


def wrinkling_constraint(arm, q, pressure_kPa, safety_factor):
    """((s M_h)^2 - M_w(p)^2) / M_w(1 kPa)^2 per hinge (n_hinges,), <= 0 when valid (CasADi).

    The squared, scaled form keeps the NLPs smooth (no square root at M = 0) and of order one.
    """
    P = as_params(arm)
    m2 = link_moments_squared(P, q)
    out = []
    for h, link in enumerate(_hinge_link(P.structure)):
        mw, unit = wrinkling_moment(P, pressure_kPa, link), wrinkling_moment(P, 1.0, link)
        out.append((safety_factor**2 * m2[h] - mw**2) / unit**2)
    return ca.vertcat(*out)


def _hinge_link(structure):
    return tuple(lk for lk, n in enumerate(structure.hinges_per_link) for _ in range(n))


def required_pressure_kPa(arm, moments_Nm, safety_factor=1.0):
    """Lowest pressure at which every link's moment (times the safety factor) is below M_w.

    moments_Nm (..., n_links) -> kPa (...); a float for one pose.
    """
    out = np.max(required_pressure_per_link_kPa(arm, moments_Nm, safety_factor), axis=-1)
    return float(out) if out.ndim == 0 else out


def required_pressure_per_link_kPa(arm, moments_Nm, safety_factor=1.0):
    """Per link, the lowest pressure with safety_factor * M <= M_w(p), kPa (..., n_links)."""
    P = as_params(arm)
    m = np.asarray(moments_Nm, float)
    return min_pressure_kPa(m, np.asarray(P.radius, float), P.wrinkling_coefficient,
                            safety_factor)  # the links side by side on the last axis


def stiffness_matrix(arm, q, force_N):
    """H = d(k q_k - J_k^T f_e)/dq_k (..., n_springs, n_springs), Nm/rad.

    H is the Hessian of the potential 1/2 sum k q_k^2 - f . p_e over the spring angles. On
    numbers it is the closed form of a revolute chain, from one pass over the frames: for
    joints i <= j, d^2 p_e / dq_i dq_j = z_i x (z_j x (p_e - p_j)) (z, p: the joints' axes and
    origins), so H_ij = k_i delta_ij - f . (z_i x (z_j x (p_e - p_j))); independent of
    CasADi's derivatives. For a CasADi symbol q it is CasADi's exact Jacobian.
    """
    P = as_params(arm)
    st = P.structure
    if is_casadi(q):
        r = equilibrium_residual(P, q, force_N)
        return ca.jacobian(r, q)[:, list(st.spring_joints)]
    Q = np.asarray(q, float)
    f = np.asarray(force_N, float)
    T = kin.frame_array(Q, kin.flexible_dh(P))
    Ts = T[..., list(st.spring_joints), :, :]
    z = Ts[..., :3, 2]  # (..., n, 3) the springs' axes
    r = T[..., -1:, :3, 3] - Ts[..., :3, 3]  # p_e - p_j
    # f . (z_i x (z_j x r_j)) = (f . z_j)(z_i . r_j) - (f . r_j)(z_i . z_j), i the earlier
    if f.ndim == 1:
        fz, fr = z @ f, r @ f  # (..., n)
    else:
        fz, fr = (z @ f[..., :, None])[..., 0], (r @ f[..., :, None])[..., 0]
    zr, zz = z @ np.swapaxes(r, -1, -2), z @ np.swapaxes(z, -1, -2)  # [i, j]
    S = fz[..., None, :] * zr - fr[..., None, :] * zz
    later, eye = _upper(st.n_springs)  # i <= j: i is the earlier joint
    return np.asarray(P.k) * eye - np.where(later, S, np.swapaxes(S, -1, -2))


@functools.lru_cache(maxsize=8)
def _upper(n: int):
    return np.triu(np.ones((n, n), bool)), np.eye(n)


def stability_margin(arm, q, force_N) -> np.ndarray:
    """Smallest eigenvalue (...) of the symmetrized stiffness matrix under load, Nm/rad.

    The equilibrium is stable (what the arm settles into) only when it is positive.
    """
    H = stiffness_matrix(arm, q, force_N)
    return np.linalg.eigvalsh(0.5 * (H + np.swapaxes(H, -1, -2)))[..., 0]
