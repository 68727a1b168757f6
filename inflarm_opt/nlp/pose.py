"""The pose NLP: motor angles and minimum pressure for one target under one load.

Decision variables x = [q (7 joint angles, rad); p (kPa)].
Parameters        P = [target (3, m); load f_e (3, N); safety factor (1)].
Constraints       fk(q) = target (3); k q_k - J_k(q)^T f_e = 0 (4);
                  (s M_i)^2 - M_w,i(p)^2 <= 0 for both links (2), scaled by M_w at 1 kPa.
Objective         minimize p.
Bounds            p in the robot's pressure range; motor angles in their limits; spring
                  angles within +-kinematics.SPRING_LIMIT_RAD (90 degrees).

The seven equalities fix the seven joint angles locally (one isolated solution per
inverse-kinematics branch), so no regularization is needed: the objective only sets p, which is
either the lower end of the pressure range or the value where the most loaded link's bound is
active. Branches are chosen by the initial guess (see :mod:`inflarm_opt.solve`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import kinematics as kin
from ..link import wrinkling_moment_kPa
from ..robot import Robot
from .common import IPOPT_OPTIONS, symbolic_arm

DEFAULT_MAX_ITER = 200
N_X = 8
N_G = 9
P_INDEX = 7


@dataclass(frozen=True)
class PoseNLP:
    """A built pose NLP; call :meth:`solve` with new targets, loads and bounds."""

    solver: ca.Function
    shape: Robot

    def bounds(self, robot: Robot, pressure_upper_kPa: float | None = None):
        """(lbx, ubx, lbg, ubg) for ``robot``'s pressure range and motor limits."""
        lbx = np.full(N_X, -np.inf)
        ubx = np.full(N_X, np.inf)
        lo, hi = robot.pressure_range_kPa
        lbx[P_INDEX] = lo
        ubx[P_INDEX] = hi if pressure_upper_kPa is None else pressure_upper_kPa
        lbx[list(kin.SPRING_JOINTS)] = -kin.SPRING_LIMIT_RAD
        ubx[list(kin.SPRING_JOINTS)] = kin.SPRING_LIMIT_RAD
        if robot.motor_limits_rad is not None:
            for j, (a, b) in zip((0, 1, 4), robot.motor_limits_rad):
                lbx[j], ubx[j] = a, b
        lbg = np.concatenate([np.zeros(7), np.full(2, -np.inf)])
        ubg = np.zeros(N_G)
        return lbx, ubx, lbg, ubg

    def solve(self, x0, target_m, load_N, safety_factor, bounds):
        """Run IPOPT; returns (x (8,), stats dict, g (9,))."""
        lbx, ubx, lbg, ubg = bounds
        par = np.concatenate([target_m, load_N, [safety_factor]])
        x0 = np.clip(np.asarray(x0, float), lbx, ubx)
        sol = self.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        return np.asarray(sol["x"]).ravel(), self.solver.stats(), np.asarray(sol["g"]).ravel()


@functools.lru_cache(maxsize=16)
def _build(shape: Robot, max_iter: int) -> PoseNLP:
    arm = symbolic_arm(shape)
    x = ca.SX.sym("x", N_X)
    par = ca.SX.sym("par", 7)
    q, p = x[:7], x[P_INDEX]
    target, force, sf = par[:3], par[3:6], par[6]
    mw = ca.vertcat(*[wrinkling_moment_kPa(p, lk.radius_m, shape.wrinkling_criterion)
                      for lk in shape.links])
    scale = ca.vertcat(*[wrinkling_moment_kPa(1.0, lk.radius_m, shape.wrinkling_criterion) ** 2
                         for lk in shape.links])
    wrinkle = (sf**2 * arm.moments_sq(q) - mw**2) / scale
    g = ca.vertcat(arm.fk(q) - target, arm.residual(q, force), wrinkle)
    nlp = {"x": x, "p": par, "f": p, "g": g}
    opts = {**IPOPT_OPTIONS, "ipopt.max_iter": max_iter}
    return PoseNLP(ca.nlpsol("pose", "ipopt", nlp, opts), shape)


def build_pose_nlp(robot: Robot, max_iter: int = DEFAULT_MAX_ITER) -> PoseNLP:
    """The pose NLP for ``robot``'s geometry and stiffness, built once and cached.

    ``max_iter`` caps IPOPT's iterations per solve (part of the cache key).
    """
    return _build(robot.shape(), int(max_iter))
