"""The trajectory NLP: joint angles along a path and one shared minimum pressure.

Decision variables x = [q_0; q_1; ...; q_{N-1} (n joint angles each, rad); p (kPa)].
Parameters        P = [targets (3N, m); loads f_e (3N, N); safety factor s; smoothness w;
                       the robot's numbers].
Constraints       per sample i, in this order (3 + n_springs + n_hinges per sample):
                  fk(q_i) = target_i (3); k q_k,i - J_k(q_i)^T f_e,i = 0 (one per spring);
                  ((s M_ih)^2 - M_w(p)^2) / M_w(1 kPa)^2 <= 0 per hinge h, the scaled squared
                  form of :func:`inflarm_opt.model.statics.wrinkling_constraint`.
Objective         p + w (N - 1) sum_i |q_m,i+1 - q_m,i|^2 (motor angles only).
Bounds            p in the robot's pressure range; motor angles in their limits; spring
                  angles within +-90 degrees.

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

The x and g layouts are sample-major, so the KKT matrix is block banded (one n x n block per
sample, coupled by the smoothness term and the single p column).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core import signals
from ..core.errors import TaskError
from ..core.nlp import IPOPT_OPTIONS, symbolic_arm, tile_robot, with_robot
from ..model import statics
from ..model.params import params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure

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


def n_variables(structure: Structure, samples: int) -> int:
    return structure.n_joints * samples + 1


def pack(q_rad, pressure_kPa) -> np.ndarray:
    """Decision vector from joint angles (N, n_joints) and the pressure (kPa)."""
    return np.append(np.asarray(q_rad, float).ravel(), float(pressure_kPa))


def unpack(x, structure: Structure | None = None):
    """(joint angles (N, n_joints), pressure kPa) from a decision vector."""
    x = np.asarray(x, float).ravel()
    return x[:-1].reshape(-1, (structure or Structure()).n_joints), float(x[-1])


def g_per_sample(structure: Structure) -> int:
    return 3 + structure.n_springs + structure.n_hinges + n_floor(structure)


@functools.lru_cache(maxsize=8)
def n_floor(structure: Structure) -> int:
    """Rows of one sample's floor constraints (:func:`~inflarm_opt.model.statics.
    floor_heights`: the joint origins after the shoulder's and the point masses)."""
    arm = params_from_vector(structure, ca.SX.sym("robot", structure.parameters.size))
    return int(statics.floor_heights(arm, ca.SX.sym("q", structure.n_joints)).shape[0])


def layout(structure: Structure, samples: int):
    """Parameter layout of the trajectory NLP for ``samples`` samples."""
    return with_robot(structure, ("targets", 3 * samples), ("loads", 3 * samples),
                      ("safety_factor", 1), ("smoothness", 1))


def bounds(st: Structure, n: int, robot: Robot, pressure_upper_kPa: float | None = None):
    """(lbx, ubx, lbg, ubg) of the trajectory NLP of n samples (plain or with k(p)) for
    ``robot``'s pressure range, motor limits, springs and floor."""
    lbx = np.full(n_variables(st, n), -np.inf)
    ubx = np.full(n_variables(st, n), np.inf)
    lo, hi = robot.pressure_range_kPa
    lbx[-1] = lo
    ubx[-1] = hi if pressure_upper_kPa is None else pressure_upper_kPa
    lq, uq = lbx[:-1].reshape(n, st.n_joints), ubx[:-1].reshape(n, st.n_joints)  # views
    lq[:, list(st.spring_joints)] = -SPRING_LIMIT_RAD
    uq[:, list(st.spring_joints)] = SPRING_LIMIT_RAD
    if robot.motor_limits_rad is not None:
        for j, (a, b) in zip(st.motor_joints, robot.motor_limits_rad):
            lq[:, j], uq[:, j] = a, b
    n_eq, nf = 3 + st.n_springs, n_floor(st)
    floor = -np.inf if robot.floor_z_m is None else robot.floor_z_m
    lo_g = np.r_[np.zeros(n_eq), np.full(st.n_hinges, -np.inf), np.full(nf, floor)]
    hi_g = np.r_[np.zeros(n_eq + st.n_hinges), np.full(nf, np.inf)]
    return lbx, ubx, np.tile(lo_g, n), np.tile(hi_g, n)


@dataclass(frozen=True)
class TrajectoryNLP:
    """A built trajectory NLP for one robot structure and sample count."""

    solver: ca.Function
    structure: Structure
    samples: int
    exact_hessian: bool

    def bounds(self, robot: Robot, pressure_upper_kPa: float | None = None):
        """(lbx, ubx, lbg, ubg) for ``robot``'s pressure range and motor limits."""
        return bounds(self.structure, self.samples, robot, pressure_upper_kPa)

    def solve(self, x0, robot, targets_m, loads_N, safety_factor, bounds,
              smoothness=DEFAULT_SMOOTHNESS):
        """Run IPOPT; returns (x (nN+1,), stats dict, g).

        targets_m, loads_N : (N, 3) arrays, m and N.
        """
        lbx, ubx, lbg, ubg = bounds
        par = layout(self.structure, self.samples).pack(
            targets=np.asarray(targets_m, float), loads=np.asarray(loads_N, float),
            safety_factor=safety_factor, smoothness=smoothness, robot=robot.vector)
        x0 = np.clip(np.asarray(x0, float).ravel(), lbx, ubx)
        sol = self.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        signals.check()
        return np.asarray(sol["x"]).ravel(), self.solver.stats(), np.asarray(sol["g"]).ravel()


def _sample_constraints(structure: Structure) -> ca.Function:
    """g_i(q, target, load, s, p, robot) of one sample, common subexpressions merged."""
    q, t, f = ca.SX.sym("q", structure.n_joints), ca.SX.sym("t", 3), ca.SX.sym("f", 3)
    sf, p = ca.SX.sym("sf"), ca.SX.sym("p")
    P = ca.SX.sym("robot", structure.parameters.size)
    arm = params_from_vector(structure, P)
    g = ca.vertcat(statics.ee_position(arm, q) - t, statics.equilibrium_residual(arm, q, f),
                   statics.wrinkling_constraint(arm, q, p, sf), statics.floor_heights(arm, q))
    return ca.Function("sample_g", [q, t, f, sf, p, P], [ca.cse(g)])


def _hessian(structure: Structure, x, par, f, samples: int) -> ca.Function:
    """Lagrangian Hessian without the joint-angle curvature of the constraints (triu)."""
    gs = g_per_sample(structure)
    n_eq = 3 + structure.n_springs
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", gs * samples)
    p = x[-1]
    arm = params_from_vector(structure, layout(structure, samples).unpack(par)["robot"])
    lw = ca.reshape(lam_g, gs, samples)[n_eq:n_eq + structure.n_hinges, :]
    # the p-dependent part of the wrinkling rows (M = 0), identical for every sample
    wr = statics.wrinkling_constraint(arm, ca.SX.zeros(structure.n_joints), p, 0.0)
    lag = lam_f * f + ca.dot(ca.sum2(lw), wr)
    h = ca.triu(ca.hessian(lag, x)[0])
    return ca.Function("nlp_hess_l", [x, par, lam_f, lam_g], [h],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


@functools.lru_cache(maxsize=8)
def _build(structure: Structure, samples: int, exact_hessian: bool) -> TrajectoryNLP:
    n, st = samples, structure
    lay = layout(st, n)
    x = ca.SX.sym("x", n_variables(st, n))
    par = ca.SX.sym("par", lay.size)
    pb = lay.unpack(par)
    Q, p = ca.reshape(x[:-1], st.n_joints, n), x[-1]
    targets, loads = ca.reshape(pb["targets"], 3, n), ca.reshape(pb["loads"], 3, n)
    sf, w = pb["safety_factor"], pb["smoothness"]
    g = _sample_constraints(st).map(n)(Q, targets, loads, ca.repmat(sf, 1, n),
                                       ca.repmat(p, 1, n), ca.repmat(pb["robot"], 1, n))
    qm = Q[list(st.motor_joints), :]
    f = p + w * (n - 1) * ca.sumsqr(qm[:, 1:] - qm[:, :-1])
    opts = dict(TRAJECTORY_IPOPT_OPTIONS)
    if not exact_hessian:
        opts["hess_lag"] = _hessian(st, x, par, f, n)
    nlp = {"x": x, "p": par, "f": f, "g": ca.vec(g)}
    return TrajectoryNLP(ca.nlpsol("trajectory", "ipopt", nlp, opts), st, n, exact_hessian)


@functools.lru_cache(maxsize=8)
def _build_coupled(structure: Structure, samples: int, rows: int, kind: str):
    """The trajectory NLP with each sample's equilibrium at k(p) of the shared pressure
    variable (the table's interpolant, :func:`~inflarm_opt.pose.coupled.k_of_p`); exact
    Hessian. Returns (solver, parameter layout)."""
    from ..pose.coupled import k_of_p

    n, st, ns = samples, structure, structure.n_springs
    lay = with_robot(st, ("targets", 3 * n), ("loads", 3 * n), ("safety_factor", 1),
                     ("smoothness", 1), ("table_p", rows), ("table_k", rows * ns),
                     ("table_m", rows * ns))
    x = ca.SX.sym("x", n_variables(st, n))
    par = ca.SX.sym("par", lay.size)
    pb = lay.unpack(par)
    Q, p = ca.reshape(x[:-1], st.n_joints, n), x[-1]
    targets, loads = ca.reshape(pb["targets"], 3, n), ca.reshape(pb["loads"], 3, n)
    K = ca.reshape(pb["table_k"], ns, rows).T
    M = ca.reshape(pb["table_m"], ns, rows).T
    arm = dataclasses.replace(params_from_vector(st, pb["robot"]),
                              k=k_of_p(p, pb["table_p"], K, M, kind))
    g = []
    for i in range(n):
        q = Q[:, i]
        g.append(ca.vertcat(statics.ee_position(arm, q) - targets[:, i],
                            statics.equilibrium_residual(arm, q, loads[:, i]),
                            statics.wrinkling_constraint(arm, q, p, pb["safety_factor"]),
                            statics.floor_heights(arm, q)))
    qm = Q[list(st.motor_joints), :]
    f = p + pb["smoothness"] * (n - 1) * ca.sumsqr(qm[:, 1:] - qm[:, :-1])
    nlp = {"x": x, "p": par, "f": f, "g": ca.vertcat(*g)}
    return ca.nlpsol("trajectory_coupled", "ipopt", nlp, TRAJECTORY_IPOPT_OPTIONS), lay


def solve_coupled(robot: Robot, x0, targets_m, loads_N, safety_factor,
                  smoothness=DEFAULT_SMOOTHNESS):
    """IPOPT on the trajectory NLP with k(p) inside its constraints, from x0 (``pack``);
    returns (x, stats)."""
    from ..pose.coupled import table_arrays

    st, n = robot.structure, len(targets_m)
    P, K, M = table_arrays(robot)
    solver, lay = _build_coupled(st, n, len(P), robot.stiffness_interpolation)
    lbx, ubx, lbg, ubg = bounds(st, n, robot)
    par = lay.pack(targets=np.asarray(targets_m, float), loads=np.asarray(loads_N, float),
                   safety_factor=safety_factor, smoothness=smoothness, robot=robot.vector,
                   table_p=P, table_k=K.ravel(), table_m=M.ravel())
    sol = solver(x0=np.clip(np.asarray(x0, float), lbx, ubx), p=par, lbx=lbx, ubx=ubx,
                 lbg=lbg, ubg=ubg)
    signals.check()
    return np.asarray(sol["x"]).ravel(), solver.stats()


def build_trajectory_nlp(robot: Robot, samples: int, exact_hessian: bool = False) -> TrajectoryNLP:
    """The trajectory NLP for ``robot``'s structure and ``samples`` samples, built once."""
    if int(samples) != samples or samples < 2:
        raise TaskError(f"a trajectory needs at least 2 samples, got {samples!r}")
    return _build(robot.structure, int(samples), bool(exact_hessian))


# ---------------------------------------------------------------- vectorized evaluations


@functools.lru_cache(maxsize=8)
def _mapped(structure: Structure, samples: int):
    """(fk, jac, spring_step, motor_torques, moments_sq) of the symbolic arm, mapped."""
    arm = symbolic_arm(structure)
    return tuple(fn.map(samples) for fn in (arm.fk, arm.jac, arm.spring_step,
                                            arm.motor_torques, arm.moments_sq))


def _spring_step(robot: Robot, maps, Q, loads, P):
    """One fixed-point step (:func:`~inflarm_opt.model.statics.spring_step`) for every
    sample (Q is (n_joints, N), in place)."""
    Q[list(robot.structure.spring_joints), :] = np.asarray(maps[2](Q, loads.T, P))


def _motor_step(robot: Robot, maps, Q, targets, P, damping=1e-3):
    """One damped Newton step of the motor angles on the EE position error (in place)."""
    st, n = robot.structure, Q.shape[1]
    err = np.asarray(maps[0](Q, P)).T - targets  # (N, 3)
    J = np.asarray(maps[1](Q, P)).reshape(6, n, st.n_joints)
    Jm = J[:3][:, :, list(st.motor_joints)].transpose(1, 0, 2)
    JmT = Jm.transpose(0, 2, 1)
    step = JmT @ np.linalg.solve(Jm @ JmT + damping**2 * np.eye(3), err[..., None])
    Q[list(st.motor_joints), :] -= step[..., 0].T


def refine_guess(robot: Robot, q_rad, targets_m, loads_N, rounds: int = 2):
    """Improve joint angles (N, n_joints) towards the per-sample equilibria, for a guess.

    Each round takes two spring fixed-point steps (k q_k = J_k^T f, as the article's
    algorithm) and one damped Newton step of the motors on the EE error, for all samples at
    once with the mapped CasADi model. Returns (joint angles (N, n_joints), link moments
    (N, n_links), Nm).
    """
    Q = np.array(q_rad, float).T
    targets, loads = np.asarray(targets_m, float), np.asarray(loads_N, float)
    maps = _mapped(robot.structure, Q.shape[1])
    P = tile_robot(robot, Q.shape[1])
    for _ in range(rounds):
        _spring_step(robot, maps, Q, loads, P)
        _spring_step(robot, maps, Q, loads, P)
        _motor_step(robot, maps, Q, targets, P)
    return Q.T, statics.link_moments(robot, Q.T)


def evaluate(robot: Robot, q_rad, loads_N):
    """EE positions (N, 3), m, and motor load torques J_m^T f (N, 3), Nm, of joints (N, n)
    (the model in numpy, one frames pass)."""
    Q = np.asarray(q_rad, float)
    J = statics.jacobian(robot, Q)
    return statics.ee_position(robot, Q), statics.motor_load_torques(robot, Q, loads_N, J)
