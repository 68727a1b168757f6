"""Reach under load: how close can the loaded arm get to a target?

Decision variables q (7 joint angles); parameters [target (3); load (3)].
Minimize |fk(q) - target|^2 subject to spring equilibrium k q_k = J_k(q)^T f_e (4).

A target the rigid arm reaches can still be out of reach of the loaded arm (stretched out, the
springs cannot straighten against a load across the arm). When the minimum distance is not zero,
the pose task is unreachable, and this distance is the number that says so.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..robot import Robot
from .common import IPOPT_OPTIONS, symbolic_arm


@functools.lru_cache(maxsize=16)
def _build(shape: Robot) -> ca.Function:
    arm = symbolic_arm(shape)
    q = ca.SX.sym("q", 7)
    par = ca.SX.sym("par", 6)
    d = arm.fk(q) - par[:3]
    nlp = {"x": q, "p": par, "f": ca.dot(d, d), "g": arm.residual(q, par[3:])}
    return ca.nlpsol("reach", "ipopt", nlp, {**IPOPT_OPTIONS, "ipopt.tol": 1e-14})


def closest_distance_m(robot: Robot, target_m, load_N, seeds) -> tuple[float, np.ndarray]:
    """Smallest |fk(q) - target| over equilibria of the loaded arm, from each seed (7,).

    Returns (distance in m, the joint angles that achieve it); inf when no solve converged.
    """
    solver = _build(robot.shape())
    par = np.concatenate([np.asarray(target_m, float), np.asarray(load_N, float)])
    best, best_q = np.inf, np.full(7, np.nan)
    for q0 in seeds:
        sol = solver(x0=np.asarray(q0, float)[:7], p=par, lbg=0, ubg=0)
        stats = solver.stats()
        q = np.asarray(sol["x"]).ravel()
        res = np.asarray(sol["g"]).ravel()
        if stats.get("success") or np.max(np.abs(res)) < 1e-9:
            dist = float(np.sqrt(max(float(sol["f"]), 0.0)))
            if dist < best:
                best, best_q = dist, q
    return best, best_q
