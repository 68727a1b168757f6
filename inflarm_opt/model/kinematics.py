"""Denavit-Hartenberg frames, forward kinematics, the geometric Jacobian and rigid IK.

One code for numbers and symbols: joint angles and the robot's numbers may be numpy arrays
(joint vectors batched as (..., n)) or CasADi columns (SX, MX, DM), and every function returns
the same kind (see :mod:`inflarm_opt.model.ops`). Standard (distal) DH,
A_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i) (docs/model.md).

``arm`` is a :class:`~inflarm_opt.model.robot.Robot` (its numbers) or an
:class:`~inflarm_opt.model.params.ArmParams` (numbers or symbols: a built function's
parameters).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from .ops import CasadiOps, NumpyOps, is_casadi, ops_for
from .params import as_params
from .robot import SPRING_LIMIT_RAD, Structure  # noqa: F401 (re-exported)

__all__ = ["DHRow", "SPRING_LIMIT_RAD", "assemble_joints", "dh_transform", "flexible_dh",
           "forward_kinematics", "frames", "geometric_jacobian", "rigid_dh", "rigid_ik",
           "rigid_ik_branches", "BRANCH_NAMES", "on_yaw_axis"]


class DHRow(NamedTuple):
    """One DH row; ``a`` and ``d`` may be symbols, ``alpha`` is structure (a number)."""

    a: object
    alpha: float
    d: object


def _as_joints(q):
    return q if is_casadi(q) else np.asarray(q, float)


def flexible_dh(arm) -> tuple[DHRow, ...]:
    """DH table of the flexible arm (the article's Table 2 for one hinge per link).

    Per link: the motor row (a = first segment, alpha = -pi/2), then per hinge an
    out-of-plane spring (a = 0, alpha = pi/2) and an in-plane spring (a = next segment,
    alpha = -pi/2 before another hinge of the same link, 0 after the link's last one).
    """
    P = as_params(arm)
    cached = P.__dict__.get("_flexible_dh")
    if cached is not None:
        return cached
    st = P.structure
    rows = [DHRow(0.0, math.pi / 2, 0.0)]
    for link in range(st.n_links):
        seg = P.segments(link)
        if not P.casadi:
            seg = [float(x) for x in seg]
        rows.append(DHRow(seg[0], -math.pi / 2, 0.0))  # motor
        n = st.hinges_per_link[link]
        for h in range(n):
            rows.append(DHRow(0.0, math.pi / 2, 0.0))  # spring, out-of-plane bending
            rows.append(DHRow(seg[h + 1], 0.0 if h == n - 1 else -math.pi / 2, 0.0))  # in-plane
    rows = tuple(rows)
    if not P.casadi:  # numbers: one table per robot, kept on its (immutable) parameters
        object.__setattr__(P, "_flexible_dh", rows)
    return rows


def rigid_dh(arm) -> tuple[DHRow, ...]:
    """DH table of the rigid arm (the article's Table 1): yaw, then one pitch per link."""
    P = as_params(arm)
    num = (lambda x: x) if P.casadi else float
    return (DHRow(0.0, math.pi / 2, 0.0),
            *[DHRow(num(P.length[i]), 0.0, 0.0) for i in range(P.structure.n_links)])


def dh_transform(theta, row: DHRow, ops=NumpyOps):
    """Homogeneous transform A_i of one DH row (4x4)."""
    ct, st = ops.cos(theta), ops.sin(theta)
    # exact zeros for alpha = 0, +-pi/2 keep the symbolic graphs small (cos(pi/2) is 6e-17)
    ca_, sa = (round(v, 15) + 0.0 for v in (math.cos(row.alpha), math.sin(row.alpha)))
    if ops is NumpyOps and np.ndim(theta) == 0 and isinstance(row.a, float):  # one pose
        return np.array([[ct, -st * ca_, st * sa, row.a * ct], [st, ct * ca_, -ct * sa, row.a * st],
                         [0.0, sa, ca_, row.d], [0.0, 0.0, 0.0, 1.0]])
    if ops is NumpyOps:  # a batch: fill one array (the same entries as below)
        shape = np.broadcast_shapes(np.shape(ct), np.shape(row.a), np.shape(row.d))
        A = np.zeros(shape + (4, 4))
        A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = ct, -st * ca_, st * sa, row.a * ct
        A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st, ct * ca_, -ct * sa, row.a * st
        A[..., 2, 1], A[..., 2, 2], A[..., 2, 3], A[..., 3, 3] = sa, ca_, row.d, 1.0
        return A
    return ops.matrix(
        [
            [ct, -st * ca_, st * sa, row.a * ct],
            [st, ct * ca_, -ct * sa, row.a * st],
            [0.0, sa, ca_, row.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _ops_of(q, table):
    if is_casadi(q):
        return CasadiOps
    if _table_constants(table) is not None:  # plain numbers (the common case, cached)
        return NumpyOps
    for r in table:
        if is_casadi(r.a, r.d):
            return CasadiOps
    return NumpyOps


def frames(q, table):
    """Frames T_0^0 ... T_0^n of the chain, in the base frame.

    Parameters
    ----------
    q : (..., n) array or CasADi column
        Joint angles, rad; numpy input may carry leading batch dimensions.
    table : sequence of DHRow, length n

    Returns
    -------
    list of n + 1 (..., 4, 4) transforms; the first is the identity.
    """
    q = _as_joints(q)
    ops = _ops_of(q, table)
    if ops is NumpyOps:
        T = frame_array(q, table)
        return [T[..., i, :, :] for i in range(len(table) + 1)]
    T = [ops.eye(4)]
    for i, row in enumerate(table):
        T.append(T[-1] @ dh_transform(ops.entry(q, i), row, ops))
    return T


def frame_array(q, table) -> np.ndarray:
    """Frames T_0^0 ... T_0^n as one numpy array (..., n + 1, 4, 4) (numbers only; a fresh
    copy the caller may change)."""
    q = np.asarray(q, float)
    key = _frames_key(q, table)
    if key is not None and key in _FRAMES:
        return _FRAMES[key].copy()
    consts = _table_constants(table)
    if consts is None:  # DH numbers that are arrays (a batch of robots): row by row
        T = [np.eye(4)]
        for i, row in enumerate(table):
            T.append(T[-1] @ dh_transform(q[..., i], row, NumpyOps))
        T = np.stack(np.broadcast_arrays(*T), axis=-3)
    else:  # A_i = Rot_z(theta_i) C_i with C_i = Trans_z(d) Trans_x(a) Rot_x(alpha), constant
        T = _chain(q, consts)
    if key is not None:
        _remember(key, T.copy())
    return T


#: Up to this many chains, the link transforms are filled and multiplied one by one (fewer
#: numpy calls); beyond, each step is two column updates and one (4N x 4) @ C_i product.
SMALL_BATCH = 16


def _chain(q, C):
    lead, n = q.shape[:-1], q.shape[-1]
    c, s = np.cos(q), np.sin(q)
    T = np.empty(lead + (n + 1, 4, 4))
    if q.size <= SMALL_BATCH * n:
        c, s = c[..., None], s[..., None]
        A = np.empty(q.shape + (4, 4))
        A[..., 0, :] = c * C[:, 0, :] - s * C[:, 1, :]
        A[..., 1, :] = s * C[:, 0, :] + c * C[:, 1, :]
        A[..., 2:, :] = C[:, 2:, :]
        T[..., 0, :, :] = np.eye(4)
        for i in range(n):
            np.matmul(T[..., i, :, :], A[..., i, :, :], out=T[..., i + 1, :, :])
        return T
    cur = np.empty(lead + (4, 4))  # T_i Rot_z mixes two columns; then one product
    cur[...] = np.eye(4)
    T[..., 0, :, :] = cur
    for i in range(n):
        ci, si = c[..., i, None], s[..., i, None]
        x, y = cur[..., :, 0].copy(), cur[..., :, 1]
        cur[..., :, 0] = ci * x + si * y
        cur[..., :, 1] = ci * y - si * x
        cur = (cur.reshape(-1, 4) @ C[i]).reshape(cur.shape)
        T[..., i + 1, :, :] = cur
    return T


def _table_constants(table):
    """C_i = Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i) (n, 4, 4) of a table of plain numbers
    (so that A_i = Rot_z(theta_i) C_i), else None."""
    hit = _BY_ID.get(id(table))
    if hit is not None and hit[0] is table:  # the robot's own (immutable) table, seen before
        return hit[1]
    for r in table:
        if type(r.a) is not float or type(r.d) is not float:
            return None
    C = _constants(tuple(table))
    if isinstance(table, tuple):
        if len(_BY_ID) >= 64:
            _BY_ID.clear()
        _BY_ID[id(table)] = (table, C)
    return C


_BY_ID: dict = {}  # id(table) -> (table, C): the table is kept, so its id is not reused


@functools.lru_cache(maxsize=64)
def _constants(table):
    C = np.stack([dh_transform(0.0, r) for r in table])  # theta = 0: C_i itself
    C.setflags(write=False)
    return C


#: numpy chains remembered (the checks and the result of one answer evaluate the same q a
#: dozen times); keyed by the joint values and the DH numbers, so never stale.
FRAMES_CACHE = 16
_FRAMES: dict = {}


#: Joint arrays up to this many numbers are cached (a chunk of 1,024 readings: the frames of
#: one chunk, about 1 MB, serve its Jacobian, EE and stiffness checks).
CACHE_MAX_NUMBERS = 8192


def _frames_key(q, table):
    """A key of numpy chains with plain-number DH rows, else None (not cached)."""
    if q.size > CACHE_MAX_NUMBERS or _table_constants(table) is None:
        return None
    return (q.shape, q.tobytes(), tuple(table))


def forward_kinematics(q, table):
    """End-effector position p_e (..., 3), metres."""
    q = _as_joints(q)
    if _ops_of(q, table) is NumpyOps:
        return frame_array(q, table)[..., -1, :3, 3]
    return CasadiOps.translation(frames(q, table)[-1])


def geometric_jacobian(q, table):
    """Geometric Jacobian (..., 6, n) of revolute joints (article eq. 4): linear rows first."""
    q = _as_joints(q)
    ops = _ops_of(q, table)
    if ops is NumpyOps:  # every column at once: z_i x (p_e - p_i) over i
        q = np.asarray(q, float)
        base = _frames_key(q, table)
        key = None if base is None else ("J",) + base
        if key is not None and key in _FRAMES:
            return _FRAMES[key].copy()
        T = frame_array(q, table)
        z, p = T[..., :-1, :3, 2], T[..., :-1, :3, 3]  # (..., n, 3)
        pe = T[..., -1:, :3, 3]
        J = np.swapaxes(np.concatenate([NumpyOps.cross(z, pe - p), z], axis=-1), -1, -2)
        if key is not None:
            _remember(key, J.copy())
        return J
    T = frames(q, table)
    pe = ops.translation(T[-1])
    cols = []
    for i in range(len(table)):
        z, p = ops.z_axis(T[i]), ops.translation(T[i])
        cols.append(ops.vstack([ops.cross(z, pe - p), z]))
    return ops.hstack(cols)


def _remember(key, value):
    if len(_FRAMES) >= FRAMES_CACHE:
        _FRAMES.pop(next(iter(_FRAMES)))
    _FRAMES[key] = value


def assemble_joints(motor, spring, structure: Structure | None = None):
    """Full q from motor angles (..., n_motors) and spring angles (..., n_springs).

    ``structure`` defaults to the article's (one hinge per link).
    """
    return (structure or Structure()).assemble(motor, spring)


#: Names of the rigid arm's four closed-form IK branches, in :func:`rigid_ik_branches` order.
BRANCH_NAMES = ("shoulder front, elbow up", "shoulder front, elbow down",
                "shoulder over, elbow up", "shoulder over, elbow down")
#: Targets this close to the base axis take yaw 0 (atan2 is undefined there), m.
AXIS_TOLERANCE_M = 1e-12


def on_yaw_axis(points) -> np.ndarray:
    """Whether each point (..., 3) lies on the base's yaw axis (any yaw reaches it)."""
    p = np.asarray(points, float)
    return np.hypot(p[..., 0], p[..., 1]) <= AXIS_TOLERANCE_M


def _wrap(a, ops):
    """Angles to [-pi, pi) with the given ops (numpy) or to (-pi, pi] (CasADi's atan2)."""
    if ops is NumpyOps:
        return (np.asarray(a, float) + math.pi) % (2 * math.pi) - math.pi
    return ops.arctan2(ops.sin(a), ops.cos(a))


def rigid_ik_branches(arm, target):
    """The rigid arm's four closed-form IK branches, batched or symbolic.

    Parameters
    ----------
    arm : Robot or ArmParams (numbers or CasADi symbols)
    target : (..., 3) array or CasADi column, m

    Returns
    -------
    motor : numpy (..., 4, 3) or a list of 4 CasADi columns (3,), rad, in
        :data:`BRANCH_NAMES` order; the elbow cosine is clipped to [-1, 1], so a target out
        of reach gets the stretched (or folded) arm pointing at it.
    reachable : numpy bool (...) or a CasADi expression (1 where reachable)
        Whether the target is within the rigid arm's reach (elbow cosine within 1e-12 of
        [-1, 1]).
    """
    P = as_params(arm)
    ops = ops_for(target, P.length)
    if ops is NumpyOps:
        return _rigid_ik_numpy(P, np.asarray(target, float))
    import casadi as ca

    l1, l2 = P.length[0], P.length[1]
    x, y, z = (ops.entry(ops.asarray(target), i) for i in range(3))
    rho = ops.sqrt(x * x + y * y)
    c3 = (rho**2 + z**2 - l1**2 - l2**2) / (2 * l1 * l2)
    reachable = ca.fabs(c3) <= 1 + REACH_SLACK
    c3 = ca.fmin(ca.fmax(c3, -1.0), 1.0)
    yaw = ca.if_else(rho > AXIS_TOLERANCE_M, ca.atan2(y, x), 0.0)
    out = []
    for yaw_i, r in ((yaw, rho), (yaw + math.pi, -rho)):
        for sign in (-1.0, 1.0):  # elbow up, elbow down
            t3 = sign * ops.arccos(c3)
            t2 = ops.arctan2(z, r) - ops.arctan2(l2 * ops.sin(t3), l1 + l2 * ops.cos(t3))
            out.append(ops.stack([_wrap(yaw_i, ops), _wrap(t2, ops), t3]))
    return out, reachable


#: The four branches as (yaw offset, sign of the radius, elbow sign): the expressions of
#: :func:`rigid_ik_branches`, evaluated for all four at once on numbers.
_BRANCH_YAW = np.array([0.0, 0.0, math.pi, math.pi])
_BRANCH_RHO = np.array([1.0, 1.0, -1.0, -1.0])
_BRANCH_ELBOW = np.array([-1.0, 1.0, -1.0, 1.0])


def _elbow_cosine(P, x, y, z):
    """(rho, cos of the rigid elbow angle) of targets (numbers): the law of cosines."""
    l1, l2 = float(P.length[0]), float(P.length[1])
    rho = np.sqrt(x * x + y * y)
    return rho, (rho**2 + z**2 - l1**2 - l2**2) / (2 * l1 * l2)


#: The elbow cosine may exceed 1 in magnitude by this (round-off) and still be reachable.
REACH_SLACK = 1e-12


def rigid_reachable(arm, target) -> bool:
    """Whether one target (3,) is within the rigid arm's reach (as :func:`rigid_ik_branches`
    decides it), without the branches."""
    x, y, z = (float(v) for v in np.asarray(target, float).ravel())
    return bool(abs(_elbow_cosine(as_params(arm), x, y, z)[1]) <= 1 + REACH_SLACK)


def _rigid_ik_numpy(P, target):
    """:func:`rigid_ik_branches` on numbers, the four branches side by side."""
    l1, l2 = float(P.length[0]), float(P.length[1])
    x, y, z = target[..., 0, None], target[..., 1, None], target[..., 2, None]
    rho, c3 = _elbow_cosine(P, x, y, z)
    reachable = np.abs(c3[..., 0]) <= 1 + REACH_SLACK
    yaw = np.where(rho > AXIS_TOLERANCE_M, np.arctan2(y, x), 0.0) + _BRANCH_YAW
    t3 = _BRANCH_ELBOW * np.arccos(np.clip(c3, -1.0, 1.0))
    t2 = np.arctan2(z, _BRANCH_RHO * rho) - np.arctan2(l2 * np.sin(t3), l1 + l2 * np.cos(t3))
    motor = np.stack([_wrap(yaw, NumpyOps), _wrap(t2, NumpyOps), t3], axis=-1)
    return motor, reachable


def rigid_ik(arm, target) -> list[tuple[str, np.ndarray]]:
    """All closed-form inverse-kinematics branches of the rigid arm for one target.

    Returns
    -------
    list of (name, motor angles (3,)) pairs, names "shoulder front/over, elbow up/down";
    empty when the target is out of the rigid arm's reach.
    """
    motor, ok = rigid_ik_branches(arm, np.asarray(target, float).ravel())
    if not ok:
        return []
    return [(name, motor[i].copy()) for i, name in enumerate(BRANCH_NAMES)]
