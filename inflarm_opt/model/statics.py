"""Elastostatics of the flexible arm, written once for every job and the baseline.

On numbers (numpy, batched over leading axes) and on CasADi symbols alike; ``arm`` is a
:class:`~inflarm_opt.model.robot.Robot` or :class:`~inflarm_opt.model.params.ArmParams`, so the
robot's numbers may themselves be symbols (a built function's parameters).

Sign convention (docs/model.md): f_e is the force the environment applies to the end
effector, with zero moment; tau = J^T [f_e; 0] is the load torque at each joint; at equilibrium
each spring holds k q_k = J_k^T f_e, and the motors hold tau_m = J_m^T f_e. With weight (a
robot with gravity and masses), each point mass m_i adds its weight m_i g the same way:
tau = J^T f_e + tau_g with tau_g = sum_i J_p,i(q)^T (m_i g) (:func:`weight_torques`).

Everything physical lives here: the spring torques and the article's fixed-point step, the load
from motor torques, the equilibrium and motor-torque residuals, the link moments, the wrinkling
moment and the minimum pressure, the springs' stiffness under load and the stability margin.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..core.errors import TaskError
from . import kinematics as kin
from .link import min_pressure_kPa, wrinkling_moment_kPa
from .ops import index_array, is_casadi, ops_for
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


def mass_points(arm) -> list[tuple[int, float, object]]:
    """The arm's point masses as (joint j, fraction lam, mass kg): a point rigidly attached
    after joint j at (1 - lam) o_j + lam o_{j+1} (o_j: the origin of the frame before joint
    j, o_{j+1} the one after it, so lam = 0.5 is the midpoint of row j's segment).

    Each link's mass is spread uniformly: every rigid segment (joint to hinge, hinge to tip)
    carries the share of its length at its midpoint; the motor between two links (the elbow)
    sits at that joint's origin; the tool at the end effector.
    """
    P = as_params(arm)
    st = P.structure
    out = []
    for link in range(st.n_links):
        for j, seg in zip(st.segment_joints(link), P.segments(link)):
            out.append((j, 0.5, P.link_mass[link] * seg / P.length[link]))
        if link >= 1:
            out.append((st.motor_joints[link + 1], 0.0, P.motor_mass[link - 1]))
    out.append((st.n_joints - 1, 1.0, P.ee_mass[0]))
    return out


def mass_positions(arm, q):
    """Positions of :func:`mass_points` (numpy (..., n_points, 3); CasADi: a list of
    columns), m."""
    P = as_params(arm)
    pts = mass_points(P)
    table = kin.flexible_dh(P)
    if is_casadi(q) or P.casadi:
        T = kin.frames(q, table)
        o = [T[j][:3, 3] for j in range(len(T))]
        return [(1 - lam) * o[j] + lam * o[j + 1] for j, lam, _ in pts]
    o = kin.frame_array(q, table)[..., :3, 3]
    idx = np.array([j for j, _, _ in pts])
    lam = np.array([lam for _, lam, _ in pts])[:, None]
    return (1 - lam) * o[..., idx, :] + lam * o[..., idx + 1, :]


def _weight_levers(P, T):
    """Per joint j: sum over the point masses after it of m_i (p_i - o_j) (..., n, 3), from
    numpy frames T (..., n + 1, 4, 4)."""
    pts = mass_points(P)
    n = P.structure.n_joints
    o = T[..., :3, 3]
    idx = np.array([j for j, _, _ in pts])
    lam = np.array([lam for _, lam, _ in pts])[:, None]
    m = np.array([float(mm) for _, _, mm in pts])
    p = (1 - lam) * o[..., idx, :] + lam * o[..., idx + 1, :]  # (..., n_points, 3)
    A = (idx[None, :] >= np.arange(n)[:, None]) * m  # joint j moves the points after it
    return np.einsum("jp,...pc->...jc", A, p) - A.sum(axis=1)[:, None] * o[..., :-1, :]


def weight_torques(arm, q):
    """tau_g = sum_i J_p,i(q)^T (m_i g) (..., n_joints), Nm: the weight's load torque at every
    joint, in the load's sign convention (what the springs and motors hold against).

    Closed form per joint j: z_j . (sum_{i after j} m_i (p_i - o_j) x g). Exactly zero for
    a weightless arm (numbers: not evaluated).
    """
    P = as_params(arm)
    n = P.structure.n_joints
    if P.weightless and (is_casadi(q) or P.casadi):
        return (type(q) if isinstance(q, (ca.SX, ca.MX)) else ca.SX).zeros(n)
    if not (is_casadi(q) or P.casadi):
        q = np.asarray(q, float)
        if P.weightless:
            return np.zeros(q.shape[:-1] + (n,))
        T = kin.frame_array(q, kin.flexible_dh(P))
        lever = _weight_levers(P, T)
        g = np.asarray(P.gravity, float)
        return np.einsum("...jc,...jc->...j", T[..., :-1, :3, 2], np.cross(lever, g))
    T = kin.frames(q, kin.flexible_dh(P))
    pos = mass_positions(P, q)
    pts = mass_points(P)
    g = P.gravity
    out = []
    for j in range(n):
        oj, zj = T[j][:3, 3], T[j][:3, 2]
        lever = 0
        for (a, _, m), p in zip(pts, pos):
            if a >= j:
                lever = lever + m * (p - oj)
        out.append(ca.dot(zj, ca.cross(lever, g)) if not isinstance(lever, int) else 0)
    return ca.vertcat(*out)


def floor_heights(arm, q):
    """Heights z (m) of the points that must stay above a floor: every joint origin after the
    shoulder's, the end effector and every point mass (numpy (..., K); CasADi: a column)."""
    P = as_params(arm)
    table = kin.flexible_dh(P)
    if is_casadi(q) or P.casadi:
        T = kin.frames(q, table)
        return ca.vertcat(*[T[j][2, 3] for j in range(2, len(T))],
                          *[p[2] for p in mass_positions(P, q)])
    return floor_positions(P, q)[..., 2]


def floor_positions(arm, q) -> np.ndarray:
    """Positions (numpy (..., K, 3), m) of :func:`floor_heights`' points, in its order."""
    P = as_params(arm)
    T = kin.frame_array(q, kin.flexible_dh(P))
    return np.concatenate([T[..., 2:, :3, 3], mass_positions(P, q)], axis=-2)


def joint_load_torques(arm, q, force_N, J=None):
    """The load torque at every joint (..., n_joints), Nm: J^T [f_e; 0] plus the weight's."""
    P = as_params(arm)
    J = jacobian(P, q) if J is None else J
    t = load_torques(J, force_N)
    if P.weightless:
        return t
    return t + weight_torques(P, q)


def weight_motor_torques(arm, q):
    """The weight's share of the motors' load torques (..., n_motors), Nm."""
    P = as_params(arm)
    return select(weight_torques(P, q), P.structure.motor_joints)


def weight_link_moments(arm, q) -> np.ndarray:
    """The link moments the weight alone would bend each link with at q (..., n_links), Nm:
    the largest site moment from the weight's torques at the springs, a beam link's root its
    weight's exact moment there (numpy; as :func:`link_moments` of an unloaded arm)."""
    P = as_params(arm)
    Q = np.asarray(q, float)
    t = select(weight_torques(P, Q), P.structure.spring_joints)
    m = np.sqrt(_sites_squared(P, Q, t))
    st = P.structure
    return np.stack([m.take(index_array(st.hinges_of_link(i)), axis=-1).max(axis=-1)
                     for i in range(st.n_links)], axis=-1)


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


def equilibrium_residual(arm, q, force_N, J=None, joint_torques=None):
    """k q_k - J_k(q)^T f_e - tau_g,k (..., n_springs), Nm: zero when the springs balance the
    load (and the weight); ``joint_torques``: :func:`joint_load_torques` at q, when the caller
    has them."""
    P = as_params(arm)
    t = joint_load_torques(P, q, force_N, J) if joint_torques is None else joint_torques
    return spring_torques(P, q) - select(t, P.structure.spring_joints)


def motor_load_torques(arm, q, force_N, J=None):
    """tau_m = J_m^T f_e + tau_g,m (..., n_motors), Nm: the load torques that the motors hold
    (the weight's included)."""
    P = as_params(arm)
    return select(joint_load_torques(P, q, force_N, J), P.structure.motor_joints)


def motor_torque_residual(arm, q, force_N, motor_torques_Nm, J=None):
    """J_m(q)^T f_e - tau_m (..., n_motors), Nm: zero when the load explains the readings."""
    return motor_load_torques(arm, q, force_N, J) - motor_torques_Nm


def spring_step(arm, q, force_N, J=None):
    """The article's fixed-point step: new spring angles J_k(q)^T f_e / k (..., n_springs).

    Iterating q_k <- spring_step(q) is the article's spring loop (Fig. 5); its fixed points are
    the roots of :func:`equilibrium_residual`.
    """
    P = as_params(arm)
    t = select(joint_load_torques(P, q, force_N, J), P.structure.spring_joints)
    return t / P.k if is_casadi(t, P.k) else t / np.asarray(P.k)


def load_from_motor_torques(arm, q, motor_torques_Nm, J=None, ridge_m2=0.0):
    """The EE load f_e (..., 3) that explains the motors' load torques at q.

    Solves tau_m - tau_g,m(q) = J_m(q)^T f_e (3 equations, mu_e = 0; the weight's share of the
    torques taken off first, so f_e is the external load only) in the least-squares sense with
    an optional ridge: (A^T A + ridge I) f = A^T (tau_m - tau_g,m) with A = J_m^T. With
    ``ridge_m2 = 0`` and three motors this is the exact 3x3 solve of the article's loop.
    """
    P = as_params(arm)
    J = jacobian(P, q) if J is None else J
    if not P.weightless:
        motor_torques_Nm = motor_torques_Nm - weight_motor_torques(P, q)
    ops = ops_for(J, motor_torques_Nm)
    A = ops.transpose(ops.cols(ops.rows(J, range(3)), P.structure.motor_joints))  # tau = A f
    At = ops.transpose(A)
    if not is_casadi(J, motor_torques_Nm):
        N = At @ A + ridge_m2 * np.eye(3)
        return ops.solve(N, ops.matvec(At, np.asarray(motor_torques_Nm, float)))
    # DM's identity mixes with SX, MX and DM alike (SX's made an MX input fail)
    return ca.solve(ca.mtimes(At, A) + ridge_m2 * ca.DM.eye(3), ca.mtimes(At, motor_torques_Nm))


def link_moments_squared(arm, q):
    """Squared bending moment at each wrinkling site (..., n_hinges), from the springs (smooth).

    A site is a hinge (its two springs' torques), except the first of a link with two hinges
    or more (a beam link): there it is the link's root, where a link loaded from its tip bends
    most and wrinkles first. The root's moment is the forces' about it, on the root's two
    bending axes (:func:`_root_components`): the load recovered from the springs' torques (at
    an equilibrium k q_k - tau_g,k = J_k^T f, for every spring of the arm) and the weight's
    own. One hinge a link (the article's): its hinge, as the article checks it.
    """
    P = as_params(arm)
    return _sites_squared(P, q, spring_torques(P, q))


def _sites_squared(P, q, t):
    """Squared site moments from spring-axis torques t (the springs' k q_k, or the weight's
    share alone); a beam link's root: the moment about it of the load the torques' load part
    comes from and of the weight (t the weight's alone: exactly the weight's root moment)."""
    st = P.structure
    beam = st.n_hinges != st.n_links
    if not is_casadi(t) and not is_casadi(P.hinge) and not P.casadi:  # numbers
        c = np.array(t, float)  # a hinge's site: its own two springs
        if beam:
            for h, (ta, tb) in _root_components(P, np.asarray(q, float), c).items():
                c[..., 2 * h], c[..., 2 * h + 1] = ta, tb
        return c[..., 0::2] ** 2 + c[..., 1::2] ** 2
    sites = [[t[a], t[b]] for a, b in st.hinge_springs()]
    if beam:
        for h, (ta, tb) in _root_components_sym(P, q, t).items():
            sites[h] = [ta, tb]
    return ca.vertcat(*[ta**2 + tb**2 for ta, tb in sites])


def _root_of(structure, link: int) -> int:
    """The joint whose axis passes through a link's root: the motor before it (the shoulder
    for link 1, the elbow for link 2)."""
    return structure.motor_joints[link + 1]


#: The load recovered from the spring torques solves (J_k J_k^T + eps I) f = J_k t with eps
#: this fraction of the trace: exact to ~1e-12 where J_k is well conditioned, the least-norm
#: load where it has not rank 3 (a straight arm: the force along it bends no spring, and has
#: no moment about a root on its line). On a nearly straight arm the ridge shrinks the load's
#: component along it, which has little moment about the root: a review's 1000 N axial load
#: with 0.1 N across gave 0.0171 against 0.0184 Nm (1e-3 Nm, against M_w of 2-20 Nm).
LOAD_RECOVERY_RIDGE = 1e-12


def _root_components(P, Q, t) -> dict:
    """{root site: (M_a, M_b)} of every beam link (numbers, (...) each): the moment about the
    link's root o of the load f and the weight, on the root's two bending axes e
    (:func:`_root_axes`): e . ((p_e - o) x f + sum_{masses after o} m (p - o) x g). The load
    comes from the spring-axis torques t: at an equilibrium t - tau_g,k = J_k^T f for every
    spring of the arm, so f = (J_k J_k^T)^-1 J_k (t - tau_g,k) (least squares, ridge
    :data:`LOAD_RECOVERY_RIDGE`); t the weight's share alone gives f = 0, the weight's own root
    moment. (Extrapolating the first two hinges' torques to the root instead is exact for a
    straight link only: the bent hinges turn their spring axes, 0.9 % low at the shipped beam
    pose and 7.5 % with E = 25 MPa.)"""
    st = P.structure
    T = kin.frame_array(Q, kin.flexible_dh(P))
    sj = list(st.spring_joints)
    z, o, pe = T[..., :-1, :3, 2], T[..., :-1, :3, 3], T[..., -1, :3, 3]
    J = np.cross(z[..., sj, :], pe[..., None, :] - o[..., sj, :])  # (..., n_springs, 3)
    lever = None
    load_t = t
    if not P.weightless:
        g = np.asarray(P.gravity, float)
        lever = _weight_levers(P, T)  # (..., n_joints, 3)
        load_t = t - np.einsum("...jc,...jc->...j", z[..., sj, :],
                               np.cross(lever[..., sj, :], g))
    N = np.einsum("...ja,...jb->...ab", J, J)
    ridge = LOAD_RECOVERY_RIDGE * np.trace(N, axis1=-2, axis2=-1) + 1e-300
    f = np.linalg.solve(N + ridge[..., None, None] * np.eye(3),
                        np.einsum("...ja,...j->...a", J, load_t)[..., None])[..., 0]
    pairs = st.hinge_springs()
    out = {}
    for link in range(st.n_links):
        hs = st.hinges_of_link(link)
        if len(hs) < 2:
            continue
        j0 = _root_of(st, link)
        M = np.cross(pe - o[..., j0, :], f)
        if lever is not None:
            M = M + np.cross(lever[..., j0, :], g)
        axes = _root_axes(T[..., sj[pairs[hs[0]][0]], :3, :3])
        out[hs[0]] = tuple(np.einsum("...c,...c->...", e, M) for e in axes)
    return out


def _root_axes(R):
    """The two bending axes at a link's root from the rotation R (..., 3, 3) of the frame of
    its first hinge's out-of-plane spring (x along the root segment u, z that spring's axis
    z_a): z_a and u x z_a, the in-plane axis before the first spring turns it (the spring
    axes themselves tilt toward u as the arm bends out of plane: torsion would leak in)."""
    if isinstance(R, (ca.SX, ca.MX, ca.DM)):
        return R[:, 2], ca.cross(R[:, 0], R[:, 2])
    return R[..., :, 2], np.cross(R[..., :, 0], R[..., :, 2])


def _root_components_sym(P, q, t) -> dict:
    """:func:`_root_components` in CasADi: {root site: (M_a, M_b)}."""
    st = P.structure
    T = kin.frames(q, kin.flexible_dh(P))
    sj = list(st.spring_joints)
    pe = T[-1][:3, 3]
    J = [ca.cross(T[j][:3, 2], pe - T[j][:3, 3]) for j in sj]
    load_t = [t[i] for i in range(len(sj))]
    if not P.weightless:
        tw = weight_torques(P, q)
        load_t = [t[i] - tw[j] for i, j in enumerate(sj)]
    N = sum(ca.mtimes(c, c.T) for c in J)
    ridge = LOAD_RECOVERY_RIDGE * (N[0, 0] + N[1, 1] + N[2, 2]) + 1e-300
    f = ca.solve(N + ridge * ca.SX.eye(3), sum(c * lt for c, lt in zip(J, load_t)))
    pos, pts = (mass_positions(P, q), mass_points(P)) if not P.weightless else ((), ())
    pairs = st.hinge_springs()
    out = {}
    for link in range(st.n_links):
        hs = st.hinges_of_link(link)
        if len(hs) < 2:
            continue
        j0 = _root_of(st, link)
        o = T[j0][:3, 3]
        M = ca.cross(pe - o, f)
        for (a, _, m), p in zip(pts, pos):
            if a >= j0:
                M = M + ca.cross(m * (p - o), P.gravity)
        axes = _root_axes(T[sj[pairs[hs[0]][0]]][:3, :3])
        out[hs[0]] = tuple(ca.dot(e, M) for e in axes)
    return out


def hinge_moments(arm, q):
    """Bending moment M = sqrt(tau_a^2 + tau_b^2) at each wrinkling site (..., n_hinges), Nm
    (:func:`link_moments_squared`: a beam link's first site is its root)."""
    return np.sqrt(link_moments_squared(arm, np.asarray(q, float)))


def link_moments(arm, q) -> np.ndarray:
    """Largest bending moment of each link over its wrinkling sites (..., n_links), Nm (numpy;
    a beam link's is its root's, :func:`link_moments_squared`)."""
    P = as_params(arm)
    m = hinge_moments(P, q)
    st = P.structure
    if st.n_hinges == st.n_links:  # one hinge per link: its moment
        return m
    return np.stack([m.take(index_array(st.hinges_of_link(i)), axis=-1).max(axis=-1)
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
    if not is_casadi(P.radius, c):  # numbers: M_w(1 kPa) of each link times p
        return np.multiply.outer(wrinkling_moment_kPa(1.0, np.asarray(P.radius, float), c), p)
    return np.array([wrinkling_moment_kPa(p, P.radius[i], c) for i in range(P.structure.n_links)])


def wrinkling_moments(arm, pressure_kPa):
    """M_w(p) of both links, Nm: (n_links,) for one pressure in kPa, (n_links, N) for N."""
    return wrinkling_moment(arm, pressure_kPa)


def wrinkling_constraint(arm, q, pressure_kPa, safety_factor):
    """((s M_h)^2 - M_w(p)^2) / M_w(1 kPa)^2 per hinge (n_hinges,), <= 0 when valid: a
    CasADi column on CasADi input, numpy (..., n_hinges) on numbers.

    The squared, scaled form keeps the NLPs smooth (no square root at M = 0) and of order one.
    """
    P = as_params(arm)
    m2 = link_moments_squared(P, q)
    out = []
    for h, link in enumerate(_hinge_link(P.structure)):
        mw, unit = wrinkling_moment(P, pressure_kPa, link), wrinkling_moment(P, 1.0, link)
        m2h = m2[h] if is_casadi(m2) else m2[..., h]
        out.append((safety_factor**2 * m2h - mw**2) / unit**2)
    if is_casadi(*out):
        return ca.vertcat(*out)
    return np.stack(np.broadcast_arrays(*out), axis=-1)  # (a DM had come back for numbers)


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


def stiffness_matrix(arm, q, force_N, J=None):
    """H = d(k q_k - J_k^T f_e - tau_g,k)/dq_k (..., n_springs, n_springs), Nm/rad.

    H is the Hessian of the potential 1/2 sum k q_k^2 - f . p_e - sum_i m_i g . p_i over the
    spring angles. On numbers it is the closed form of a revolute chain, from one pass over
    the frames: for joints i <= j, d^2 p / dq_i dq_j = z_i x (z_j x (p - p_j)) (z, p: the
    joints' axes and origins) for any point p after joint j, so H_ij = k_i delta_ij - f .
    (z_i x (z_j x (p_e - p_j))) - sum_{masses after j} m g . (z_i x (z_j x (p_m - p_j)));
    independent of CasADi's derivatives. For a CasADi symbol q it is CasADi's exact Jacobian.
    Weightless, on numbers, it comes from the Jacobian (``J`` when the caller has it): with
    z_i = J_w,i and z_j x (p_e - p_j) = J_v,j, f . (z_i x J_v,j) = (f x z_i) . J_v,j.
    """
    P = as_params(arm)
    st = P.structure
    if isinstance(q, ca.DM):  # numbers in a CasADi matrix: the exact Jacobian, evaluated there
        qs = ca.SX.sym("q", q.numel())
        return ca.Function("stiffness", [qs], [stiffness_matrix(P, qs, force_N)])(q)
    if is_casadi(q):
        r = equilibrium_residual(P, q, force_N)
        return ca.jacobian(r, q)[:, list(st.spring_joints)]
    Q = np.asarray(q, float)
    f = np.asarray(force_N, float)
    later, eye = _upper(st.n_springs)  # i <= j: i is the earlier joint
    if P.weightless:
        Js = (jacobian(P, Q) if J is None else np.asarray(J)).take(index_array(st.spring_joints),
                                                                  axis=-1)
        # [i, j] = (f x z_i) . J_v,j = z_i^T F^T J_v,j with F = [f]x, F^T = -F (two small
        # matrix products: several times cheaper than a batched cross product on one answer)
        S = -(np.swapaxes(Js[..., 3:, :], -1, -2) @ (_skew(f) @ Js[..., :3, :]))
        return np.asarray(P.k) * eye - np.where(later, S, np.swapaxes(S, -1, -2))
    T = kin.frame_array(Q, kin.flexible_dh(P))
    Ts = T[..., list(st.spring_joints), :3, :]
    z = Ts[..., 2]  # (..., n, 3) the springs' axes
    r = T[..., -1:, :3, 3] - Ts[..., 3]  # p_e - p_j
    # f . (z_i x (z_j x r_j)) = (f . z_j)(z_i . r_j) - (f . r_j)(z_i . z_j), i the earlier:
    # with w_j = (f . z_j) r_j - (f . r_j) z_j, S_ij = z_i . w_j
    fz, fr = (z @ f[..., :, None])[..., 0], (r @ f[..., :, None])[..., 0]  # (..., n)
    S = z @ np.swapaxes(fz[..., None] * r - fr[..., None] * z, -1, -2)
    if not P.weightless:  # each point mass after joint j pulls like m g at its position
        g = np.asarray(P.gravity, float)
        lever = _weight_levers(P, T)[..., list(st.spring_joints), :]  # (..., n, 3)
        zz = z @ np.swapaxes(z, -1, -2)
        S = S + (z @ g)[..., None, :] * (z @ np.swapaxes(lever, -1, -2)) - \
            (lever @ g)[..., None, :] * zz
    return np.asarray(P.k) * eye - np.where(later, S, np.swapaxes(S, -1, -2))


def _skew(f) -> np.ndarray:
    """[f]x (..., 3, 3): the matrix with [f]x v = f x v."""
    f = np.asarray(f, float)
    K = np.zeros(f.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -f[..., 2], f[..., 1], -f[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = f[..., 2], -f[..., 1], f[..., 0]
    return K


@functools.lru_cache(maxsize=8)
def _upper(n: int):
    return np.triu(np.ones((n, n), bool)), np.eye(n)


def stability_margin(arm, q, force_N, J=None) -> np.ndarray:
    """Smallest eigenvalue (...) of the symmetrized stiffness matrix under load, Nm/rad
    (``J``: the Jacobians at q, when the caller has them).

    The equilibrium is stable (what the arm settles into) only when it is positive. On numbers
    (numpy, or a DM: a DM back); a CasADi symbol has no eigenvalues, so SX and MX are a
    TaskError (formulations bound the leading principal minors of :func:`stiffness_matrix`).
    """
    H = stiffness_matrix(arm, q, force_N, J)  # symmetric by construction (its closed form
    if isinstance(H, ca.DM):  # copies the upper triangle to the lower one)
        Hs = 0.5 * (np.asarray(H) + np.asarray(H).T)
        return ca.DM(np.linalg.eigvalsh(Hs)[0])
    if is_casadi(H):
        raise TaskError("stability_margin is an eigenvalue, numbers only: on a CasADi symbol"
                        " bound the leading principal minors of stiffness_matrix instead", key="q")
    return np.linalg.eigvalsh(H)[..., 0]
