"""The trajectory NLP: joint angles along a path and one shared minimum pressure.

Decision variables x = [q_0; q_1; ...; q_{N-1} (7 joint angles each, rad); p (kPa)].
Parameters        P = [targets (3N, m); loads f_e (3N, N); safety factor s; smoothness w].
Constraints       per sample i, in this order (9 per sample):
                  fk(q_i) = target_i (3); k q_k,i - J_k(q_i)^T f_e,i = 0 (4);
                  ((s M_ij)^2 - M_w,j(p)^2) / M_w,j(1 kPa)^2 <= 0 for links j = 1, 2 (2),
                  the scaled squared form of :mod:`inflarm_opt.nlp.pose`.
Objective         p + w (N - 1) sum_i |q_m,i+1 - q_m,i|^2 (motor angles only).
Bounds            p in the robot's pressure range; motor angles in their limits.

Why the smoothness term changes nothing in the answer: the seven equalities of a sample fix
its seven joint angles locally (an isolated solution per inverse-kinematics branch), so on the
feasible set near a solution the term is a constant and the optimum is the same p and angles
as N separate pose NLPs with a shared pressure. It only acts on the way there: the filter line
search weighs trial points by objective too, so iterates whose motor angles jump between
neighbours (a sample drifting to another branch) are penalized. The factor (N - 1) makes it
about w times the squared length of the motor path, independent of the sample count; the
default w = 0.01 kPa/rad^2 keeps it a few hundredths of a kPa next to p.

Why the Hessian leaves out the curvature of the constraints in the joint angles: IPOPT's step
solves the linearized constraints exactly, and the 7N equalities (exact Jacobian) determine
the joint-angle step on their own, while p is fixed by the active wrinkling bound or the
pressure bound. The solution is thus a vertex of its active set and the Hessian only shapes
the multiplier estimates, which converge with the primal steps. Dropping the second
derivatives of fk and J^T f (two thirds of the evaluation time) keeps Newton's quadratic
convergence; the p-p entry (from M_w(p)^2) and the smoothness term are kept exactly.
``exact_hessian=True`` builds the full one, for comparison (scripts/bench_trajectory.py).

The x and g layouts are sample-major, so the KKT matrix is block banded (one 7x7 block per
sample, coupled by the smoothness term and the single p column).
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

N_Q = 7
G_PER_SAMPLE = 9
MOTOR_ROWS = kin.MOTOR_JOINTS
SPRING_ROWS = kin.SPRING_JOINTS
#: Default smoothness weight w, kPa/rad^2 (see the module docstring).
DEFAULT_SMOOTHNESS = 1e-2

#: IPOPT settings: the shared ones, warm-started (the initial guess comes from a pose solve
#: and a continuation along the path, so the barrier can start small).
TRAJECTORY_IPOPT_OPTIONS = {
    **IPOPT_OPTIONS,
    "ipopt.linear_solver": "mumps",
    "ipopt.mu_init": 1e-8,
    "ipopt.max_iter": 300,
}


def n_variables(samples: int) -> int:
    return N_Q * samples + 1


def pack(q_rad, pressure_kPa) -> np.ndarray:
    """Decision vector from joint angles (N, 7) and the pressure (kPa)."""
    return np.append(np.asarray(q_rad, float).ravel(), float(pressure_kPa))


def unpack(x):
    """(joint angles (N, 7), pressure kPa) from a decision vector."""
    x = np.asarray(x, float).ravel()
    return x[:-1].reshape(-1, N_Q), float(x[-1])


@dataclass(frozen=True)
class TrajectoryNLP:
    """A built trajectory NLP for one robot shape and sample count."""

    solver: ca.Function
    shape: Robot
    samples: int
    exact_hessian: bool

    def bounds(self, robot: Robot, pressure_upper_kPa: float | None = None):
        """(lbx, ubx, lbg, ubg) for ``robot``'s pressure range and motor limits."""
        n = self.samples
        lbx = np.full(n_variables(n), -np.inf)
        ubx = np.full(n_variables(n), np.inf)
        lo, hi = robot.pressure_range_kPa
        lbx[-1] = lo
        ubx[-1] = hi if pressure_upper_kPa is None else pressure_upper_kPa
        lq, uq = lbx[:-1].reshape(n, N_Q), ubx[:-1].reshape(n, N_Q)  # views
        lq[:, list(SPRING_ROWS)] = -kin.SPRING_LIMIT_RAD
        uq[:, list(SPRING_ROWS)] = kin.SPRING_LIMIT_RAD
        if robot.motor_limits_rad is not None:
            for j, (a, b) in zip(MOTOR_ROWS, robot.motor_limits_rad):
                lq[:, j], uq[:, j] = a, b
        per = np.r_[np.zeros(7), -np.inf, -np.inf]
        return lbx, ubx, np.tile(per, n), np.zeros(G_PER_SAMPLE * n)

    def solve(self, x0, targets_m, loads_N, safety_factor, bounds,
              smoothness=DEFAULT_SMOOTHNESS):
        """Run IPOPT; returns (x (7N+1,), stats dict, g (9N,)).

        targets_m, loads_N : (N, 3) arrays, m and N.
        """
        lbx, ubx, lbg, ubg = bounds
        par = np.concatenate([np.asarray(targets_m, float).ravel(),
                              np.asarray(loads_N, float).ravel(), [safety_factor, smoothness]])
        x0 = np.clip(np.asarray(x0, float).ravel(), lbx, ubx)
        sol = self.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        return np.asarray(sol["x"]).ravel(), self.solver.stats(), np.asarray(sol["g"]).ravel()


def _sample_constraints(shape: Robot) -> ca.Function:
    """g_i(q, target, load, s, p) (9,) of one sample, common subexpressions merged."""
    arm = symbolic_arm(shape)
    q, t, f = ca.SX.sym("q", N_Q), ca.SX.sym("t", 3), ca.SX.sym("f", 3)
    sf, p = ca.SX.sym("sf"), ca.SX.sym("p")
    g = ca.vertcat(arm.fk(q) - t, arm.residual(q, f), _wrinkling(shape, arm.moments_sq(q), sf, p))
    return ca.Function("sample_g", [q, t, f, sf, p], [ca.cse(g)])


def _wrinkling(shape: Robot, moments_sq, sf, p):
    mw = [wrinkling_moment_kPa(p, lk.radius_m, shape.wrinkling_criterion) for lk in shape.links]
    scale = [wrinkling_moment_kPa(1.0, lk.radius_m, shape.wrinkling_criterion) ** 2
             for lk in shape.links]
    return ca.vertcat(*[(sf**2 * moments_sq[j] - mw[j] ** 2) / scale[j] for j in range(2)])


def _hessian(shape: Robot, x, par, f, samples: int) -> ca.Function:
    """Lagrangian Hessian without the joint-angle curvature of the constraints (triu)."""
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", G_PER_SAMPLE * samples)
    p = x[-1]
    zero = ca.SX.zeros(2)
    lw = ca.reshape(lam_g, G_PER_SAMPLE, samples)[7:, :]
    wr = _wrinkling(shape, zero, 0.0, p)  # the p-dependent part, identical for every sample
    lag = lam_f * f + ca.dot(ca.sum2(lw), wr)
    h = ca.triu(ca.hessian(lag, x)[0])
    return ca.Function("nlp_hess_l", [x, par, lam_f, lam_g], [h],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


@functools.lru_cache(maxsize=8)
def _build(shape: Robot, samples: int, exact_hessian: bool) -> TrajectoryNLP:
    n = samples
    x = ca.SX.sym("x", n_variables(n))
    par = ca.SX.sym("par", 6 * n + 2)
    Q, p = ca.reshape(x[:-1], N_Q, n), x[-1]
    targets, loads = ca.reshape(par[: 3 * n], 3, n), ca.reshape(par[3 * n: 6 * n], 3, n)
    sf, w = par[6 * n], par[6 * n + 1]
    g = _sample_constraints(shape).map(n)(Q, targets, loads, ca.repmat(sf, 1, n),
                                          ca.repmat(p, 1, n))
    qm = Q[list(MOTOR_ROWS), :]
    f = p + w * (n - 1) * ca.sumsqr(qm[:, 1:] - qm[:, :-1])
    opts = dict(TRAJECTORY_IPOPT_OPTIONS)
    if not exact_hessian:
        opts["hess_lag"] = _hessian(shape, x, par, f, n)
    nlp = {"x": x, "p": par, "f": f, "g": ca.vec(g)}
    return TrajectoryNLP(ca.nlpsol("trajectory", "ipopt", nlp, opts), shape, n, exact_hessian)


def build_trajectory_nlp(robot: Robot, samples: int, exact_hessian: bool = False) -> TrajectoryNLP:
    """The trajectory NLP for ``robot``'s shape and ``samples`` samples, built once and cached."""
    if int(samples) != samples or samples < 2:
        raise ValueError(f"a trajectory needs at least 2 samples, got {samples!r}")
    return _build(robot.shape(), int(samples), bool(exact_hessian))


# ---------------------------------------------------------------- vectorized evaluations


@functools.lru_cache(maxsize=8)
def _mapped(shape: Robot, samples: int):
    """(fk, jac, residual, motor_torques, moments_sq) of the symbolic arm, mapped."""
    arm = symbolic_arm(shape)
    return tuple(fn.map(samples) for fn in (arm.fk, arm.jac, arm.residual, arm.motor_torques,
                                            arm.moments_sq))


def _spring_step(robot: Robot, maps, Q, loads):
    """One fixed-point step k q_k <- J_k(q)^T f for every sample (Q is (7, N), in place)."""
    res = np.asarray(maps[2](Q, loads.T))
    Q[list(SPRING_ROWS), :] -= res / np.asarray(robot.stiffness_vector)[:, None]


def _motor_step(maps, Q, targets, damping=1e-3):
    """One damped Newton step of the motor angles on the EE position error (in place)."""
    n = Q.shape[1]
    err = np.asarray(maps[0](Q)).T - targets  # (N, 3)
    Jm = np.asarray(maps[1](Q)).reshape(6, n, 7)[:3][:, :, list(MOTOR_ROWS)].transpose(1, 0, 2)
    JmT = Jm.transpose(0, 2, 1)
    step = JmT @ np.linalg.solve(Jm @ JmT + damping**2 * np.eye(3), err[..., None])
    Q[list(MOTOR_ROWS), :] -= step[..., 0].T


def refine_guess(robot: Robot, q_rad, targets_m, loads_N, rounds: int = 2):
    """Improve joint angles (N, 7) towards the per-sample equilibria, for an initial guess.

    Each round takes two spring fixed-point steps (k q_k = J_k^T f, as the article's
    algorithm) and one damped Newton step of the motors on the EE error, for all samples at
    once with the mapped CasADi model. Returns (joint angles (N, 7), link moments (N, 2), Nm).
    """
    Q = np.array(q_rad, float).T
    targets, loads = np.asarray(targets_m, float), np.asarray(loads_N, float)
    maps = _mapped(robot.shape(), Q.shape[1])
    for _ in range(rounds):
        _spring_step(robot, maps, Q, loads)
        _spring_step(robot, maps, Q, loads)
        _motor_step(maps, Q, targets)
    return Q.T, np.sqrt(np.asarray(maps[4](Q)).T)


def evaluate(robot: Robot, q_rad, loads_N):
    """EE positions (N, 3), m, and motor load torques J_m^T f (N, 3), Nm, of joint angles (N, 7)."""
    Q = np.asarray(q_rad, float).T
    maps = _mapped(robot.shape(), Q.shape[1])
    return np.asarray(maps[0](Q)).T, np.asarray(maps[3](Q, np.asarray(loads_N, float).T)).T
