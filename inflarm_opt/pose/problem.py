"""The pose NLP: motor angles and minimum pressure for one target under one load.

Decision variables x = [q (joint angles, rad); p (kPa)].
Parameters        P = [target (3, m); load f_e (3, N); safety factor s; the robot's numbers].
Constraints       fk(q) = target (3); k q_k - J_k(q)^T f_e = 0 (one per spring);
                  ((s M_h)^2 - M_w(p)^2) / M_w(1 kPa)^2 <= 0 per hinge
                  (:func:`inflarm_opt.model.statics.wrinkling_constraint`).
Objective         minimize p.
Bounds            p in the robot's pressure range; motor angles in their limits; spring
                  angles within +-SPRING_LIMIT_RAD (90 degrees).

With three motors the equalities fix the joint angles locally (one isolated solution per
inverse-kinematics branch), so no regularization is needed: the objective only sets p, which is
either the lower end of the pressure range or the value where the most loaded link's bound is
active. Branches are chosen by the initial guess (see :mod:`inflarm_opt.pose.solve`).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..core.nlp import IPOPT_OPTIONS, BuiltNLP, with_robot
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure

DEFAULT_MAX_ITER = 200


class PoseNLP(BuiltNLP):
    """A built pose NLP; :meth:`solve_pose` with new targets, loads, robots and bounds."""

    def __init__(self, structure: Structure, max_iter: int):
        self.structure = structure
        x = Layout(("q", structure.n_joints), ("p", 1))
        p = with_robot(structure, ("target", 3), ("load", 3), ("safety_factor", 1))
        xs, ps = ca.SX.sym("x", x.size), ca.SX.sym("par", p.size)
        xb, pb = x.unpack(xs), p.unpack(ps)
        arm = params_from_vector(structure, pb["robot"])
        q, pk = xb["q"], xb["p"]
        floor = statics.floor_heights(arm, q)
        g = ca.vertcat(statics.ee_position(arm, q) - pb["target"],
                       statics.equilibrium_residual(arm, q, pb["load"]),
                       statics.wrinkling_constraint(arm, q, pk, pb["safety_factor"]), floor)
        self.n_eq = 3 + structure.n_springs
        self.n_floor = int(floor.shape[0])
        super().__init__("pose", x, p, pk, g, xs, ps, {**IPOPT_OPTIONS, "ipopt.max_iter": max_iter})

    def pose_bounds(self, robot: Robot, pressure_upper_kPa: float | None = None):
        """(lbx, ubx, lbg, ubg) for ``robot``'s pressure range and motor limits."""
        st = self.structure
        lbx, ubx = self.bounds()
        ip, iq = self.x.slice("p").start, self.x.slice("q").start
        lo, hi = robot.pressure_range_kPa
        lbx[ip], ubx[ip] = lo, hi if pressure_upper_kPa is None else pressure_upper_kPa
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
        return lbx, ubx, lbg, ubg

    def solve_pose(self, x0, robot, target_m, load_N, safety_factor, bounds):
        """Run IPOPT; returns (x, stats dict, g)."""
        x, stats, g, _ = self.solve(x0, robot, *bounds, target=target_m, load=load_N,
                                    safety_factor=safety_factor)
        return x, stats, g

    def split(self, x):
        """(joint angles, pressure kPa) of a decision vector."""
        b = self.x.unpack(x)
        return b["q"], float(b["p"][0])

    def pack(self, q, pressure_kPa):
        return self.x.pack(q=q, p=pressure_kPa)


@functools.lru_cache(maxsize=16)
def _build(structure: Structure, max_iter: int) -> PoseNLP:
    return PoseNLP(structure, max_iter)


def build_pose_nlp(robot: Robot, max_iter: int = DEFAULT_MAX_ITER) -> PoseNLP:
    """The pose NLP for ``robot``'s structure, built once and cached.

    The robot's numbers are parameters: every robot with the same structure shares the build.
    ``max_iter`` caps IPOPT's iterations per solve (part of the cache key).
    """
    return _build(robot.structure, int(max_iter))
