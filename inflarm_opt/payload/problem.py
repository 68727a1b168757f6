"""The maximum-payload NLP: the largest load along a direction that the arm holds on a target.

Decision variables x = [q (joint angles, rad); s (payload, N)].
Parameters        P = [target (3, m); preload f_0 (3, N); direction d (3, unit); pressure p
                  (kPa); safety factor; the robot's numbers].
Objective         maximize s.
Constraints       fk(q) = target (3);
                  k q_k - J_k(q)^T (f_0 + s d) = 0 (one per spring);
                  ((sf M_h)^2 - M_w(p)^2) / M_w(1 kPa)^2 <= 0 per hinge (the wrinkling bound
                  at the given pressure);
                  |J_m(q)^T (f_0 + s d)| <= the motor torque limits (when the robot has them);
                  every joint origin, mass point and the EE above the robot's floor (when
                  it has one);
                  the leading principal minors of the springs' stiffness under load, each
                  divided by k_mean^i, >= :data:`STABILITY_MINOR` (a stable equilibrium: the
                  stiffness positive definite, with a margin that the numpy check sees).
                  The job solves without these first (half the cost) and keeps that answer
                  when its minors satisfy them: it is then a KKT point with the minors
                  inactive, the same maximum.
Bounds            s >= 0; motor angles in their limits; spring angles within +-90 deg.

The equalities fix the seven angles for a given s (one solution per IK branch), so s is the
only freedom: IPOPT moves along the branch until a bound becomes active, or until the branch
folds (the equalities lose rank: the target leaves the loaded arm's reach).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..core.nlp import BuiltNLP, with_robot
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure

#: Each leading principal minor of H / k_mean^i must stay above this (lambda_min(H) then
#: stays above about 1e-5 k_mean where a minor is on its bound, the others' eigenvalues near
#: k_mean: a stability-limited payload is named by its smallest minor's slack).
STABILITY_MINOR = 1e-6


#: Up to this size the minors are CasADi's determinants (the article's 4 springs); beyond,
#: products of elimination pivots (the same numbers, an expression of O(n^3) nodes where the
#: determinants' grow factorially: 12 springs, three hinges a link, would not build).
DET_MINORS_MAX = 4


def scaled_minors(A, scale):
    """The leading principal minors det(A[:i, :i]) / scale^i, i = 1..n, of a symbolic n x n A:
    CasADi's
    determinants for n <= DET_MINORS_MAX, else the running products of the pivots of Gaussian
    elimination without pivoting (det(A[:i, :i]) = d_1 ... d_i while they are nonzero, as they
    are on the feasible side of the minors' positive bound)."""
    n = A.shape[0]
    if n <= DET_MINORS_MAX:
        return ca.vertcat(*[ca.det(A[:i, :i]) / scale**i for i in range(1, n + 1)])
    a = [[A[i, j] / scale for j in range(n)] for i in range(n)]
    out, prod = [], 1
    for i in range(n):
        d = a[i][i]
        prod = prod * d
        out.append(prod)
        for r in range(i + 1, n):
            f = a[r][i] / d
            for c in range(i + 1, n):
                a[r][c] = a[r][c] - f * a[i][c]
    return ca.vertcat(*out)


class PayloadNLP(BuiltNLP):
    """A built payload NLP (one per robot structure)."""

    def __init__(self, structure: Structure, stability: bool = True):
        self.structure = structure
        self.stability = stability
        ns = structure.n_springs
        x = Layout(("q", structure.n_joints), ("s", 1))
        p = with_robot(structure, ("target", 3), ("preload", 3), ("direction", 3),
                       ("pressure", 1), ("safety_factor", 1))
        xs, ps = ca.SX.sym("x", x.size), ca.SX.sym("par", p.size)
        xb, pb = x.unpack(xs), p.unpack(ps)
        arm = params_from_vector(structure, pb["robot"])
        q, s = xb["q"], xb["s"]
        f = pb["preload"] + s * pb["direction"]
        J = statics.jacobian(arm, q)
        H = statics.stiffness_matrix(arm, q, f)
        Hs = 0.5 * (H + H.T)
        kbar = ca.sum1(arm.k) / ns
        minors = scaled_minors(Hs, kbar) if stability else ca.SX(0, 1)
        g = ca.vertcat(statics.ee_position(arm, q) - pb["target"],
                       statics.equilibrium_residual(arm, q, f, J),
                       statics.wrinkling_constraint(arm, q, pb["pressure"], pb["safety_factor"]),
                       statics.motor_load_torques(arm, q, f, J), minors,
                       statics.floor_heights(arm, q))
        self.n_floor = int(g.shape[0]) - (3 + ns + structure.n_hinges + 3 +
                                          (ns if stability else 0))
        self.n_eq = 3 + ns
        self.n_wrinkle = structure.n_hinges
        self.n_minors = ns if stability else 0
        super().__init__("payload", x, p, -s, ca.cse(g), xs, ps)

    def payload_bounds(self, robot: Robot):
        """(lbx, ubx, lbg, ubg): s >= 0, the robot's motor limits, springs within +-90 deg,
        its torque limits (unbounded without), the equalities and the minors' margin."""
        st = self.structure
        lbx, ubx = self.bounds()
        iq, is_ = self.x.slice("q").start, self.x.slice("s").start
        lbx[is_] = 0.0
        springs = [iq + j for j in st.spring_joints]
        lbx[springs], ubx[springs] = -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD
        if robot.motor_limits_rad is not None:
            for j, (a, b) in zip(st.motor_joints, robot.motor_limits_rad):
                lbx[iq + j], ubx[iq + j] = a, b
        lim = np.full(3, np.inf) if robot.motor_torque_limits_Nm is None else \
            np.asarray(robot.motor_torque_limits_Nm, float)
        floor = -np.inf if robot.floor_z_m is None else robot.floor_z_m
        lbg = np.concatenate([np.zeros(self.n_eq), np.full(self.n_wrinkle, -np.inf), -lim,
                              np.full(self.n_minors, STABILITY_MINOR),
                              np.full(self.n_floor, floor)])
        ubg = np.concatenate([np.zeros(self.n_eq), np.zeros(self.n_wrinkle), lim,
                              np.full(self.n_minors, np.inf), np.full(self.n_floor, np.inf)])
        return lbx, ubx, lbg, ubg

    def solve_payload(self, x0, robot, target_m, preload_N, direction, pressure_kPa,
                      safety_factor):
        """Run IPOPT from x0 = [q; s]; returns (x, stats)."""
        x, stats, _, _ = self.solve(x0, robot, *self.payload_bounds(robot), target=target_m,
                                    preload=preload_N, direction=direction,
                                    pressure=pressure_kPa, safety_factor=safety_factor)
        return x, stats


@functools.lru_cache(maxsize=8)
def build_payload_nlp(structure: Structure, stability: bool = True) -> PayloadNLP:
    """The payload NLP of a robot structure, built once (the robot's numbers are parameters);
    ``stability=False``: without the minors' constraints (half the cost of a solve: the
    minors' Hessian is most of the evaluations), for answers that turn out stable anyway."""
    return PayloadNLP(structure, stability)


def minors(robot: Robot, q, load) -> np.ndarray:
    """The leading principal minors of the springs' stiffness under ``load`` at q, each divided
    by k_mean^i (what the NLP bounds below by :data:`STABILITY_MINOR`), numpy."""
    H = statics.stiffness_matrix(robot, np.asarray(q, float), np.asarray(load, float))
    Hs = 0.5 * (H + H.T)
    kbar = float(np.mean(robot.params.k))
    return np.array([np.linalg.det(Hs[:i, :i]) / kbar**i for i in range(1, len(Hs) + 1)])


# ------------------------------------------------------------- the payload on its active set
#
# On one IK branch the equalities fix q for each s, so the payload is the s at which one
# inequality becomes active. Given which one (the active set of a neighbouring grid point, or
# of IPOPT's answer), the maximum is the root of a square system: the equalities and that
# constraint at its bound, n_joints + 1 equations in (q, s). Newton solves it in a few steps,
# and a KKT check (the constraint's multiplier has the sign of a maximum, every other one
# holds) says whether the root is the payload NLP's answer: the map continues the payload
# from point to point with it, and the payload job polishes IPOPT's answer to the exact root.

#: Newton steps of the active-set system (from a grid neighbour's answer: 4 to 6).
ACTIVE_NEWTON_STEPS = 8


@functools.lru_cache(maxsize=8)
def active_layout(structure: Structure) -> Layout:
    """The active-set system's parameters: the payload NLP's, a one-hot selector of the
    active entry of the limits vector (:func:`n_limits`) and the bound it sits on."""
    n = n_limits(structure)
    return with_robot(structure, ("target", 3), ("preload", 3), ("direction", 3),
                      ("pressure", 1), ("safety_factor", 1), ("select", n), ("bound", 1))


def n_limits(structure: Structure) -> int:
    """Entries of the limits vector: per hinge the wrinkling bound, 3 motor torques, the
    stability minors, the floor heights (the payload NLP's inequalities, in its order), then
    the variables (q, s) for their bounds."""
    nlp = build_payload_nlp(structure, True)
    return nlp.n_g - nlp.n_eq + structure.n_joints + 1


def _limits(arm, q, s, f, pb, structure):
    """The payload NLP's inequalities and its variables in one vector (:func:`n_limits`)."""
    H = statics.stiffness_matrix(arm, q, f)
    kbar = ca.sum1(arm.k) / structure.n_springs
    return ca.vertcat(statics.wrinkling_constraint(arm, q, pb["pressure"], pb["safety_factor"]),
                      statics.motor_load_torques(arm, q, f), scaled_minors(0.5 * (H + H.T), kbar),
                      statics.floor_heights(arm, q), q, s)


def active_functions(structure: Structure):
    """(residual, check) Functions of the active-set system, both of (x = [q; s], par):
    residual -> [fk - target; equilibrium; select . limits - bound]; check -> (limits, the
    active constraint's multiplier nu in grad(s) = J_eq^T mu + nu grad(select . limits))."""
    lay = active_layout(structure)
    xs, ps = ca.SX.sym("x", structure.n_joints + 1), ca.SX.sym("par", lay.size)
    pb = lay.unpack(ps)
    arm = params_from_vector(structure, pb["robot"])
    q, s = xs[:structure.n_joints], xs[structure.n_joints]
    f = pb["preload"] + s * pb["direction"]
    G = _limits(arm, q, s, f, pb, structure)
    res = ca.vertcat(statics.ee_position(arm, q) - pb["target"],
                     statics.equilibrium_residual(arm, q, f), ca.dot(pb["select"], G) - pb["bound"])
    J = ca.jacobian(res, xs)
    e = ca.DM.zeros(structure.n_joints + 1)
    e[-1] = 1.0
    y = ca.solve(J.T, e)
    residual = ca.Function("payload_active_residual", [xs, ps], [ca.cse(res)])
    check = ca.Function("payload_active_check", [xs, ps], [ca.cse(G), y[-1]])
    return residual, check


def full_newton_steps(name: str, residual: ca.Function, steps: int) -> ca.Function:
    """(x0, p) -> (x, max |residual|) after ``steps`` full Newton steps (MX calls of one SX
    step). Undamped: from a neighbour's answer the first step may raise |residual| on its way
    to the root (a merit function's backtracking then crawls), and a start that diverges is
    refused by the caller's checks."""
    nx, npar = residual.size1_in(0), residual.size1_in(1)
    xs, ps = ca.SX.sym("x", nx), ca.SX.sym("p", npar)
    g = residual(xs, ps)
    step = ca.Function(f"{name}_step", [xs, ps], [xs - ca.solve(ca.jacobian(g, xs), g)],
                       {"cse": True})
    x0, p = ca.MX.sym("x0", nx), ca.MX.sym("p", npar)
    x = x0
    for _ in range(int(steps)):
        x = step(x, p)
    return ca.Function(name, [x0, p], [x, ca.norm_inf(residual(x, p))])


@functools.lru_cache(maxsize=8)
def active_newton(structure: Structure):
    """(newton, check), compiled: newton (x0, par) -> (x, max |residual|) after
    :data:`ACTIVE_NEWTON_STEPS` full Newton steps; check as in :func:`active_functions`."""
    from ..core.compiled import compiled

    def newton():
        return full_newton_steps("payload_active_newton", active_functions(structure)[0],
                                 ACTIVE_NEWTON_STEPS)

    return (compiled(factory=newton, name="payload_active_newton",
                     recipe=("payload_active_newton_full", structure, ACTIVE_NEWTON_STEPS)),
            compiled(factory=lambda: active_functions(structure)[1], name="payload_active_check",
                     recipe=("payload_active_check", structure)))


def limit_bounds(nlp: PayloadNLP, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the limits vector's entries for this robot (the NLP's bounds)."""
    lbx, ubx, lbg, ubg = nlp.payload_bounds(robot)
    return (np.concatenate([lbg[nlp.n_eq:], lbx]), np.concatenate([ubg[nlp.n_eq:], ubx]))
