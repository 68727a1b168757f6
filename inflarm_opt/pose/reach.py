"""Reach under load: how close can the loaded arm get to a target?

Decision variables q (joint angles); parameters [target (3); load (3); the robot's numbers].
Minimize |fk(q) - target|^2 subject to spring equilibrium k q_k = J_k(q)^T f_e, every spring
within +-90 deg.

A target the rigid arm reaches can still be out of reach of the loaded arm (stretched out, the
springs cannot straighten against a load across the arm). When the minimum distance is not zero,
the pose task is unreachable, and this distance is the number that says so.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..core.nlp import IPOPT_OPTIONS, BuiltNLP, with_robot
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure


@functools.lru_cache(maxsize=8)
def _build(structure: Structure) -> BuiltNLP:
    x = Layout(("q", structure.n_joints))
    p = with_robot(structure, ("target", 3), ("load", 3))
    xs, ps = ca.SX.sym("q", x.size), ca.SX.sym("par", p.size)
    pb = p.unpack(ps)
    arm = params_from_vector(structure, pb["robot"])
    d = statics.ee_position(arm, xs) - pb["target"]
    g = statics.equilibrium_residual(arm, xs, pb["load"])
    return BuiltNLP("reach", x, p, ca.dot(d, d), g, xs, ps,
                    {**IPOPT_OPTIONS, "ipopt.tol": 1e-14})


def closest_distance_m(robot: Robot, target_m, load_N, seeds) -> tuple[float, np.ndarray]:
    """Smallest |fk(q) - target| over equilibria of the loaded arm with every spring within
    +-90 deg (the admissible ones: a folded arm is no answer), from each seed (n_joints,).

    Returns (distance in m, the joint angles that achieve it); inf when no solve converged.
    """
    nlp = _build(robot.structure)
    n = robot.structure.n_joints
    lbx, ubx = nlp.bounds()
    springs = list(robot.structure.spring_joints)  # the admissible equilibria: within +-90 deg
    lbx[springs], ubx[springs] = -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD
    zeros = np.zeros(nlp.n_g)
    best, best_q = np.inf, np.full(n, np.nan)
    for q0 in seeds:
        q, stats, res, f = nlp.solve(np.asarray(q0, float)[:n], robot, lbx, ubx, zeros, zeros,
                                     target=np.asarray(target_m, float),
                                     load=np.asarray(load_N, float))
        if stats.get("success") or np.max(np.abs(res)) < 1e-9:
            dist = float(np.sqrt(max(f, 0.0)))
            if dist < best:
                best, best_q = dist, q
    return best, best_q
