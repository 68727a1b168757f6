"""Forward statics: spring equilibrium for given motor angles and load (Newton rootfinder).

This is the simulator the tests and the results use to check inverse answers: given q_m and
f_e, solve k q_k = J_k(q_m, q_k)^T f_e for q_k. It is independent of the NLPs (a square
Newton solve, not IPOPT) and of the article's fixed point (see :mod:`inflarm_opt.baseline`).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .. import kinematics as kin
from ..robot import Robot
from .common import symbolic_arm


@functools.lru_cache(maxsize=32)
def _rootfinder(shape: Robot) -> ca.Function:
    arm = symbolic_arm(shape)
    qk = ca.SX.sym("qk", 4)
    par = ca.SX.sym("par", 6)  # motor angles (3), force (3)
    q = kin.assemble_joints(par[:3], qk)
    g = ca.Function("g", [qk, par], [arm.residual(q, par[3:])])
    return ca.rootfinder(
        "equilibrium", "newton", g, {"abstol": 1e-13, "max_iter": 60, "error_on_fail": False,
                      "show_eval_warnings": False}
    )


def simulate(robot: Robot, motor_angles_rad, load_N, spring_guess_rad=None):
    """Spring angles at equilibrium and the full joint vector.

    Returns
    -------
    spring_angles (4,), q (7,), converged (bool): converged means the residual is below 1e-9 Nm.
    """
    rf = _rootfinder(robot.shape())
    qm = np.asarray(motor_angles_rad, float)
    f = np.asarray(load_N, float)
    guess = np.zeros(4) if spring_guess_rad is None else np.asarray(spring_guess_rad, float)
    qk = np.asarray(rf(guess, np.concatenate([qm, f]))).ravel()
    q = kin.assemble_joints(qm, qk)
    res = np.asarray(symbolic_arm(robot).residual(q, f)).ravel()
    return qk, q, bool(np.all(np.isfinite(res)) and np.max(np.abs(res)) <= 1e-9)
