"""The estimation problem: end-effector load and spring angles from motor readings.

Square form (one reading, exactly as many equations as unknowns)::

    unknowns    x = [f_e (3, N); q_k (4, rad)]
    parameters  P = [q_m (3, rad); tau_m (3, Nm)]
    equations   J_m(q)^T f_e - tau_m = 0          (3, the motors' load torques)
                k q_k - J_k(q)^T f_e = 0          (4, spring equilibrium)
    with q = (q_m, q_k) and mu_e = 0 (MODEL.md).

It is solved by CasADi's Newton rootfinder started from the article's fixed point
(:data:`FIXED_POINT_STEPS` steps, written symbolically so the guess costs one function call).
:func:`mapped` gives the same Functions over n readings (``Function.map``), so a log is a few
calls, not one Python call per reading.

Least-squares form (noisy or redundant readings): n readings share one load, the equilibrium is
the model and holds exactly, the torques are the noisy data::

    min   sum_i || w * (J_m(q^i)^T f_e - tau_m^i) ||^2 + || w_0 * (f_e - f_0) ||^2
    s.t.  k q_k^i - J_k(q^i)^T f_e = 0,  i = 1..n
    over  f_e (3), q_k^1 .. q_k^n (4 each)

with w = 1 / sigma_tau per motor and an optional prior f_0 with weights w_0 = 1 / sigma_f
(w_0 = 0: no prior). It is an IPOPT NLP, built once per (robot shape, n).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.nlp import IPOPT_OPTIONS, symbolic_arm
from ..model import kinematics as kin
from ..model import statics
from ..model.robot import Robot

N_X = 7
N_PAR = 6
#: Fixed-point steps of the article's loop used as Newton's initial guess: two steps put the
#: guess close enough that Newton needs about three iterations (measured, scripts/).
FIXED_POINT_STEPS = 2
#: Newton stops when every equation is below this (Nm); the solver layer re-checks in numpy.
NEWTON_ABSTOL_NM = 1e-12
NEWTON_MAX_ITER = 30
#: Ridge term of the guess's 3x3 solve, m^2 (A^T A is ~0.1-1 m^2): keeps the guess finite when
#: the rigid arm is singular although the deflected one is not (stretched arm, transverse load).
GUESS_REGULARIZATION_M2 = 1e-9


def _columns(J, idx):
    return ca.horzcat(*[J[:3, i] for i in idx])


def _residual_expr(robot: Robot, x, par):
    """g(x; P) (7,) from one Jacobian evaluation (statics.load_torques)."""
    q = kin.assemble_joints(par[:3], x[3:])
    J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
    tau = statics.load_torques(J, x[:3])
    return ca.vertcat(statics.select(tau, kin.MOTOR_JOINTS) - par[3:],
                      statics.spring_torques(robot, q) - statics.select(tau, kin.SPRING_JOINTS))


def _fixed_point_expr(robot: Robot, par, steps: int):
    """The article's loop (Fig. 5) unrolled: q_k = 0; f = J_m^-T tau_m; q_k = J_k^T f / k."""
    k = np.asarray(robot.stiffness_vector)
    qk = ca.SX.zeros(4)
    f = ca.SX.zeros(3)
    for _ in range(steps):
        J = kin.geometric_jacobian(kin.assemble_joints(par[:3], qk), kin.flexible_dh(robot))
        A = _columns(J, kin.MOTOR_JOINTS).T  # tau_m = A f
        f = ca.solve(ca.mtimes(A.T, A) + GUESS_REGULARIZATION_M2 * ca.SX.eye(3),
                     ca.mtimes(A.T, par[3:]))
        qk = ca.mtimes(_columns(J, kin.SPRING_JOINTS).T, f) / k
    return ca.vertcat(f, qk)


def _sensitivity_expr(robot: Robot, x, qm):
    """(dtau_m/df_e, dtau_m/dq_m) along the equilibrium manifold (implicit function theorem)."""
    f, qk = x[:3], x[3:]
    q = kin.assemble_joints(qm, qk)
    tau = statics.motor_load_torques(robot, q, f)
    eq = statics.equilibrium_residual(robot, q, f)
    solve = ca.solve(ca.jacobian(eq, qk), ca.horzcat(ca.jacobian(eq, f), ca.jacobian(eq, qm)))
    dqk_df, dqk_dqm = solve[:, :3], solve[:, 3:]
    t_qk = ca.jacobian(tau, qk)
    return (ca.jacobian(tau, f) - ca.mtimes(t_qk, dqk_df),
            ca.jacobian(tau, qm) - ca.mtimes(t_qk, dqk_dqm))


@dataclass(frozen=True)
class EstimationProblem:
    """The built square problem of one robot shape (all CasADi SX Functions, one reading).

    residual(x, P) -> g (7); guess(P) -> x0 (7); newton(x0, P) -> x (7);
    solve(P) -> x (7): guess, then Newton;
    check(x, q_m) -> (equilibrium residual (4), motor torques J_m^T f_e (3)) from the shared
    :func:`~inflarm_opt.nlp.common.symbolic_arm`, not from ``residual`` (``verify="casadi"``);
    sensitivity(x, q_m) -> (dtau_m/df_e, dtau_m/dq_m) (3x3 each) along the equilibrium.
    """

    shape: Robot
    residual: ca.Function
    guess: ca.Function
    newton: ca.Function
    solve: ca.Function
    check: ca.Function
    sensitivity: ca.Function


@functools.lru_cache(maxsize=16)
def _build(shape: Robot) -> EstimationProblem:
    arm = symbolic_arm(shape)
    x, par, qm = ca.SX.sym("x", N_X), ca.SX.sym("par", N_PAR), ca.SX.sym("qm", 3)
    residual = ca.Function("estimation_residual", [x, par], [ca.cse(_residual_expr(shape, x, par))])
    guess = ca.Function("estimation_guess", [par],
                        [ca.cse(_fixed_point_expr(shape, par, FIXED_POINT_STEPS))])
    newton = ca.rootfinder("estimation_newton", "newton", residual,
                           {"abstol": NEWTON_ABSTOL_NM, "max_iter": NEWTON_MAX_ITER,
                            "error_on_fail": False, "show_eval_warnings": False})
    solve = ca.Function("estimate", [par], [newton(guess(par), par)])
    q = kin.assemble_joints(qm, x[3:])
    check = ca.Function("estimation_check", [x, qm],
                        [arm.residual(q, x[:3]), arm.motor_torques(q, x[:3])])
    sensitivity = ca.Function("estimation_sensitivity", [x, qm],
                              list(_sensitivity_expr(shape, x, qm)))
    return EstimationProblem(shape, residual, guess, newton, solve, check, sensitivity)


def build_estimation(robot: Robot) -> EstimationProblem:
    """The square estimation problem for ``robot``'s geometry and stiffness, built once."""
    return _build(robot.shape())


@functools.lru_cache(maxsize=64)
def _mapped(fn: ca.Function, n: int) -> ca.Function:
    return fn.map(n, "serial")


def mapped(fn: ca.Function, n: int) -> ca.Function:
    """``fn`` over n readings side by side (columns), built once per (fn, n)."""
    return _mapped(fn, int(n))


def evaluate_batch(fn: ca.Function, *args, chunk: int = 1024):
    """Evaluate a one-reading Function on column-stacked inputs (each (rows, N)).

    The readings go through maps of ``chunk`` columns and, for the rest, of power-of-two sizes,
    so at most a dozen mapped Functions exist per ``fn`` whatever N is.

    Returns
    -------
    list of numpy arrays, one per output: (rows, cols * N), reading i in columns
    ``cols * i`` to ``cols * (i + 1)`` (a column vector output is (rows, N)).
    """
    n = args[0].shape[1]
    outs, start = [], 0
    for size in chunk_sizes(n, chunk):
        res = mapped(fn, size)(*[a[:, start:start + size] for a in args])
        res = res if isinstance(res, (list, tuple)) else [res]
        outs.append([np.asarray(r) for r in res])
        start += size
    return [np.hstack([o[i] for o in outs]) for i in range(fn.n_out())]


def chunk_sizes(n: int, chunk: int = 1024) -> list[int]:
    """n as full chunks and then descending powers of two (1024 -> [1024], 1500 -> [1024, 256,
    128, 64, 16, 8, 4])."""
    sizes = [chunk] * (n // chunk)
    rest = n % chunk
    bit = 1 << max(rest.bit_length() - 1, 0)
    while rest:
        if rest >= bit:
            sizes.append(bit)
            rest -= bit
        bit >>= 1
    return sizes


# ----------------------------------------------------------------------------- least squares

@dataclass(frozen=True)
class SharedLoadNLP:
    """The least-squares NLP for n readings sharing one load (see the module docstring).

    x = [f_e (3); q_k of reading 1 (4); ...]; p = [q_m (3n, column-major); tau_m (3n);
    w (3); f_0 (3); w_0 (3)]; g = the 4n equilibrium residuals (= 0).
    """

    solver: ca.Function
    n: int

    def solve(self, x0, motor_angles_rad, motor_torques_Nm, weights, prior_N, prior_weights):
        """Run IPOPT; arrays are (n, 3). Returns (x (3 + 4n,), stats dict, objective)."""
        par = np.concatenate([np.ravel(motor_angles_rad), np.ravel(motor_torques_Nm),
                              weights, prior_N, prior_weights])
        zeros = np.zeros(4 * self.n)
        sol = self.solver(x0=x0, p=par, lbg=zeros, ubg=zeros)
        return np.asarray(sol["x"]).ravel(), self.solver.stats(), float(sol["f"])


@functools.lru_cache(maxsize=8)
def _build_shared(shape: Robot, n: int) -> SharedLoadNLP:
    arm = symbolic_arm(shape)
    qm, qk, f, tau, w = (ca.SX.sym(s, m) for s, m in
                         (("qm", 3), ("qk", 4), ("f", 3), ("tau", 3), ("w", 3)))
    q = kin.assemble_joints(qm, qk)
    one = ca.Function("ls_reading", [qm, qk, f, tau, w],
                      [w * (arm.motor_torques(q, f) - tau), arm.residual(q, f)])
    F, QK = ca.MX.sym("f", 3), ca.MX.sym("qk", 4, n)
    QM, TAU = ca.MX.sym("qm", 3, n), ca.MX.sym("tau", 3, n)
    W, F0, W0 = ca.MX.sym("w", 3), ca.MX.sym("f0", 3), ca.MX.sym("w0", 3)
    R, E = one.map(n, "serial")(QM, QK, ca.repmat(F, 1, n), TAU, ca.repmat(W, 1, n))
    nlp = {"x": ca.vertcat(F, ca.vec(QK)), "p": ca.vertcat(ca.vec(QM), ca.vec(TAU), W, F0, W0),
           "f": ca.sumsqr(R) + ca.sumsqr(W0 * (F - F0)), "g": ca.vec(E)}
    return SharedLoadNLP(ca.nlpsol("shared_load", "ipopt", nlp, IPOPT_OPTIONS), n)


def build_shared_load(robot: Robot, n: int) -> SharedLoadNLP:
    """The least-squares NLP for ``n`` readings of ``robot`` sharing one load, built once."""
    return _build_shared(robot.shape(), int(n))
