"""The pose NLP with the measured stiffness inside: k = k(p) in the equilibrium constraints.

Decision variables x = [q (joint angles, rad); p (kPa)].
Parameters        P = [target; load f_e; safety factor; the robot's numbers; the table: its
                  pressures p_i (kPa), each row's k_i per spring and the interpolant's slopes
                  m_i per spring (Nm/rad per kPa)].
Constraints       fk(q) = target; k(p) q_k - J_k(q)^T f_e - tau_g,k = 0;
                  the wrinkling bound at p; the floor.
Objective         minimize p.

Unlike the constant-k pose NLP, the pressure now moves the angles (softer springs at a lower
pressure deflect more and load the links differently), so the minimum p is where the bound is
active at the stiffness of that same p. k(p) is the table's interpolant written in CasADi:
piecewise linear (``linear``, continuous) or the monotone cubic Hermite of
:mod:`inflarm_opt.model.stiffness` (``smooth``, C1), constant outside the rows. This is the
reference (``method="nlp"``) for the outer fixed point of :func:`~inflarm_opt.pose.solve.
solve_pose` (``method="auto"``); a test holds the two to 1e-9.
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca
import numpy as np

from ..core.nlp import IPOPT_OPTIONS, BuiltNLP, with_robot
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure
from ..model.stiffness import pchip_slopes


def k_of_p(p, P, K, M, kind: str):
    """k(p) (n_springs,) of a table (pressures P (rows,), k K (rows, n), slopes M (rows, n)) in
    CasADi: piecewise linear or cubic Hermite, constant outside the rows."""
    rows = P.shape[0]
    out = []
    for j in range(K.shape[1]):
        k = K[0, j]  # below the first row
        if kind == "linear":
            for i in range(rows - 1):
                slope = (K[i + 1, j] - K[i, j]) / (P[i + 1] - P[i])
                k = k + slope * (ca.fmin(ca.fmax(p, P[i]), P[i + 1]) - P[i])
        else:
            k = ca.if_else(p >= P[rows - 1], K[rows - 1, j], K[0, j])
            for i in range(rows - 1):
                h = P[i + 1] - P[i]
                s = (p - P[i]) / h
                herm = ((2 * s**3 - 3 * s**2 + 1) * K[i, j] + (s**3 - 2 * s**2 + s) * h * M[i, j]
                        + (-2 * s**3 + 3 * s**2) * K[i + 1, j] + (s**3 - s**2) * h * M[i + 1, j])
                k = ca.if_else((p >= P[i]) * (p < P[i + 1]), herm, k)
        out.append(k)
    return ca.vertcat(*out)


class CoupledPoseNLP(BuiltNLP):
    """The pose NLP of the module docstring for a table of ``rows`` rows."""

    def __init__(self, structure: Structure, rows: int, kind: str, max_iter: int):
        self.structure, self.rows, self.kind = structure, rows, kind
        ns = structure.n_springs
        x = Layout(("q", structure.n_joints), ("p", 1))
        p = with_robot(structure, ("target", 3), ("load", 3), ("safety_factor", 1),
                       ("table_p", rows), ("table_k", rows * ns), ("table_m", rows * ns))
        xs, ps = ca.SX.sym("x", x.size), ca.SX.sym("par", p.size)
        xb, pb = x.unpack(xs), p.unpack(ps)
        q, pk = xb["q"], xb["p"]
        K = ca.reshape(pb["table_k"], ns, rows).T
        M = ca.reshape(pb["table_m"], ns, rows).T
        arm = dataclasses.replace(params_from_vector(structure, pb["robot"]),
                                  k=k_of_p(pk, pb["table_p"], K, M, kind))
        floor = statics.floor_heights(arm, q)
        g = ca.vertcat(statics.ee_position(arm, q) - pb["target"],
                       statics.equilibrium_residual(arm, q, pb["load"]),
                       statics.wrinkling_constraint(arm, q, pk, pb["safety_factor"]), floor)
        self.n_eq, self.n_floor = 3 + ns, int(floor.shape[0])
        super().__init__("pose_coupled", x, p, pk, g, xs, ps,
                         {**IPOPT_OPTIONS, "ipopt.max_iter": max_iter})

    def solve_coupled(self, x0, robot: Robot, target, load, sf):
        """IPOPT from x0 = [q; p]; returns (q, p, stats)."""
        st = self.structure
        lbx, ubx = self.bounds()
        ip, iq = self.x.slice("p").start, self.x.slice("q").start
        lbx[ip], ubx[ip] = robot.pressure_range_kPa
        springs = [iq + j for j in st.spring_joints]
        lbx[springs], ubx[springs] = -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD
        if robot.motor_limits_rad is not None:
            for j, (a, b) in zip(st.motor_joints, robot.motor_limits_rad):
                lbx[iq + j], ubx[iq + j] = a, b
        n_w = self.n_g - self.n_eq - self.n_floor
        floor = -np.inf if robot.floor_z_m is None else robot.floor_z_m
        lbg = np.concatenate([np.zeros(self.n_eq), np.full(n_w, -np.inf),
                              np.full(self.n_floor, floor)])
        ubg = np.concatenate([np.zeros(self.n_eq + n_w), np.full(self.n_floor, np.inf)])
        P, K, M = table_arrays(robot)
        x, stats, _, _ = self.solve(x0, robot, lbx, ubx, lbg, ubg, target=target, load=load,
                                    safety_factor=sf, table_p=P, table_k=K.ravel(),
                                    table_m=M.ravel())
        return x[self.x.slice("q")], float(x[ip]), stats


def table_arrays(robot: Robot):
    """(pressures (rows,), k (rows, n_springs), slopes (rows, n_springs)) of the robot's links'
    tables on a common set of pressures (a link without a table: its constant k)."""
    st = robot.structure
    P = robot.table_pressures_kPa
    K = np.array([robot.at_pressure(p).params.k for p in P])
    if robot.stiffness_interpolation == "linear":
        M = np.zeros_like(K)
    else:
        M = np.column_stack([pchip_slopes(np.array(P), K[:, j]) for j in range(st.n_springs)])
    return np.array(P), K, M


@functools.lru_cache(maxsize=16)
def build_coupled_nlp(structure: Structure, rows: int, kind: str,
                      max_iter: int = 200) -> CoupledPoseNLP:
    """The coupled pose NLP for tables of ``rows`` rows read ``kind``-wise, built once."""
    return CoupledPoseNLP(structure, rows, kind, max_iter)


__all__ = ["CoupledPoseNLP", "build_coupled_nlp", "k_of_p", "table_arrays"]
