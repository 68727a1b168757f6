"""Denavit-Hartenberg frames, forward kinematics and the geometric Jacobian.

One code for numbers and symbols: every function takes joint angles as a numpy array or as a
CasADi SX/MX column and returns the same kind. Standard (distal) DH,
A_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i) (MODEL.md).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import casadi as ca
import numpy as np

from .robot import Robot

#: 0-based indices of the motor and spring joints in the 7-joint flexible arm.
MOTOR_JOINTS = (0, 1, 4)
SPRING_JOINTS = (2, 3, 5, 6)
#: Largest virtual-hinge angle the solvers consider: a link folded beyond 90 degrees is no
#: longer an inflated beam, and with very soft springs such folds are spurious equilibria.
SPRING_LIMIT_RAD = 1.5707963267948966


class DHRow(NamedTuple):
    a: float
    alpha: float
    d: float


class _NumpyOps:
    """numpy, batched: a leading shape (...) of joint vectors gives (..., 4, 4) frames."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)

    @staticmethod
    def cross(a, b):
        if np.ndim(a) == 1 and np.ndim(b) == 1:  # np.cross is slow on two 3-vectors
            return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                             a[0] * b[1] - a[1] * b[0]])
        return np.cross(a, b, axis=-1)

    @staticmethod
    def matrix(rows):
        if all(np.ndim(x) == 0 for r in rows for x in r):  # one pose: the fast path
            return np.array(rows, dtype=float)
        flat = np.broadcast_arrays(*[np.asarray(x, float) for r in rows for x in r])
        return np.stack(flat, axis=-1).reshape(flat[0].shape + (len(rows), len(rows[0])))

    @staticmethod
    def vstack(parts):
        if all(np.ndim(x) == 1 for x in parts):
            return np.concatenate(parts)
        lead = np.broadcast_shapes(*[np.shape(x)[:-1] for x in parts])
        return np.concatenate([np.broadcast_to(x, lead + np.shape(x)[-1:]) for x in parts],
                              axis=-1)

    @staticmethod
    def hstack(cols):
        if all(np.ndim(x) == 1 for x in cols):
            return np.column_stack(cols)
        return np.stack(np.broadcast_arrays(*cols), axis=-1)

    @staticmethod
    def eye(n):
        return np.eye(n)

    @staticmethod
    def entry(q, i):
        return q[..., i]

    @staticmethod
    def translation(T):
        return T[..., :3, 3]

    @staticmethod
    def z_axis(T):
        return T[..., :3, 2]


class _CasadiOps:
    cos = staticmethod(ca.cos)
    sin = staticmethod(ca.sin)
    cross = staticmethod(ca.cross)

    @staticmethod
    def matrix(rows):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])

    @staticmethod
    def vstack(parts):
        return ca.vertcat(*parts)

    @staticmethod
    def hstack(cols):
        return ca.horzcat(*cols)

    @staticmethod
    def eye(n):
        return ca.SX.eye(n)

    @staticmethod
    def entry(q, i):
        return q[i]

    @staticmethod
    def translation(T):
        return T[:3, 3]

    @staticmethod
    def z_axis(T):
        return T[:3, 2]


def _ops(q):
    return _CasadiOps if isinstance(q, (ca.SX, ca.MX)) else _NumpyOps


def _as_joints(q):
    return q if isinstance(q, (ca.SX, ca.MX)) else np.asarray(q, float)


def flexible_dh(robot: Robot) -> tuple[DHRow, ...]:
    """DH table of the 7-joint flexible arm (article Table 2)."""
    rows = [DHRow(0.0, math.pi / 2, 0.0)]
    for link in robot.links:
        rows += [
            DHRow(link.hinge_offset_m, -math.pi / 2, 0.0),  # motor
            DHRow(0.0, math.pi / 2, 0.0),  # spring, out-of-plane bending
            DHRow(link.tip_segment_m, 0.0, 0.0),  # spring, in-plane bending
        ]
    return tuple(rows)


def rigid_dh(robot: Robot) -> tuple[DHRow, ...]:
    """DH table of the 3-joint rigid arm (article Table 1)."""
    l1, l2 = (link.length_m for link in robot.links)
    return (DHRow(0.0, math.pi / 2, 0.0), DHRow(l1, 0.0, 0.0), DHRow(l2, 0.0, 0.0))


def dh_transform(theta, row: DHRow, ops=_NumpyOps):
    """Homogeneous transform A_i of one DH row (4x4)."""
    ct, st = ops.cos(theta), ops.sin(theta)
    # exact zeros for alpha = 0, +-pi/2 keep the symbolic graphs small (cos(pi/2) is 6e-17)
    ca_, sa = (round(v, 15) + 0.0 for v in (math.cos(row.alpha), math.sin(row.alpha)))
    return ops.matrix(
        [
            [ct, -st * ca_, st * sa, row.a * ct],
            [st, ct * ca_, -ct * sa, row.a * st],
            [0.0, sa, ca_, row.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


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
    ops = _ops(q)
    T = [ops.eye(4)]
    for i, row in enumerate(table):
        T.append(T[-1] @ dh_transform(ops.entry(q, i), row, ops))
    return T


def forward_kinematics(q, table):
    """End-effector position p_e (..., 3), metres."""
    q = _as_joints(q)
    return _ops(q).translation(frames(q, table)[-1])


def geometric_jacobian(q, table):
    """Geometric Jacobian (..., 6, n) of revolute joints (article eq. 4): linear rows first."""
    q = _as_joints(q)
    ops = _ops(q)
    T = frames(q, table)
    pe = ops.translation(T[-1])
    cols = []
    for i in range(len(table)):
        z, p = ops.z_axis(T[i]), ops.translation(T[i])
        cols.append(ops.vstack([ops.cross(z, pe - p), z]))
    return ops.hstack(cols)


def assemble_joints(motor, spring):
    """Full q (..., 7) from motor angles (..., 3) and spring angles (..., 4)."""
    if isinstance(motor, (ca.SX, ca.MX)) or isinstance(spring, (ca.SX, ca.MX)):
        m, s = motor, spring
        return ca.vertcat(m[0], m[1], s[0], s[1], m[2], s[2], s[3])
    m, s = np.asarray(motor, float), np.asarray(spring, float)
    parts = [m[..., 0], m[..., 1], s[..., 0], s[..., 1], m[..., 2], s[..., 2], s[..., 3]]
    return np.stack(np.broadcast_arrays(*parts), axis=-1)


def wrap_angle(a):
    """Angles to [-pi, pi) (floats or arrays)."""
    return (np.asarray(a, float) + math.pi) % (2 * math.pi) - math.pi


def rigid_ik(robot: Robot, target) -> list[tuple[str, np.ndarray]]:
    """All closed-form inverse-kinematics branches of the rigid arm.

    Returns
    -------
    list of (name, motor angles (3,)) pairs, names "shoulder front/over, elbow up/down";
    empty when the target is out of the rigid arm's reach.
    """
    x, y, z = (float(v) for v in target)
    l1, l2 = (link.length_m for link in robot.links)
    rho = math.hypot(x, y)
    c3 = (rho**2 + z**2 - l1**2 - l2**2) / (2 * l1 * l2)
    if abs(c3) > 1 + 1e-12:
        return []
    c3 = max(-1.0, min(1.0, c3))
    yaw = math.atan2(y, x) if rho > 1e-12 else 0.0
    out = []
    for side, yaw_i, r in (("front", yaw, rho), ("over", yaw + math.pi, -rho)):
        for elbow, sign in (("up", -1.0), ("down", 1.0)):
            t3 = sign * math.acos(c3)
            t2 = math.atan2(z, r) - math.atan2(l2 * math.sin(t3), l1 + l2 * math.cos(t3))
            out.append((f"shoulder {side}, elbow {elbow}", np.array([float(wrap_angle(yaw_i)), float(wrap_angle(t2)), t3])))
    return out
