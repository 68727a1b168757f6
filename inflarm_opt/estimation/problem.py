"""The estimation problem: end-effector load and spring angles from motor readings.

Square form (one reading, exactly as many equations as unknowns)::

    unknowns    x = [f_e (3, N); q_k (n_springs, rad)]
    parameters  P = [q_m (3, rad); tau_m (3, Nm); the robot's numbers]
    equations   J_m(q)^T f_e - tau_m = 0          (3, the motors' load torques)
                k q_k - J_k(q)^T f_e = 0          (one per spring: equilibrium)
    with q = (q_m, q_k) and mu_e = 0 (docs/model.md).

It is solved by Newton started from the article's fixed point (:data:`FIXED_POINT_STEPS`
steps of :func:`~inflarm_opt.model.statics.spring_step`, written symbolically so the guess
costs one function call): :data:`NEWTON_STEPS` steps written out in one Function with the
guess inside it, compiled to C by :mod:`inflarm_opt.core.compiled` (in-process until the
library is built, or without a compiler); a reading not converged after them gets more
rounds (:data:`NEWTON_ROUNDS`).
:func:`mapped` gives the same Functions over n readings (``Function.map``), so a log is a few
calls, not one Python call per reading.

Least-squares form (noisy or redundant readings): n readings share one load, the equilibrium is
the model and holds exactly, the torques are the noisy data::

    min   sum_i || w * (J_m(q^i)^T f_e - tau_m^i) ||^2 + || w_0 * (f_e - f_0) ||^2
    s.t.  k q_k^i - J_k(q^i)^T f_e = 0,  i = 1..n
    over  f_e (3), q_k^1 .. q_k^n (n_springs each)

with w = 1 / sigma_tau per motor and an optional prior f_0 with weights w_0 = 1 / sigma_f
(w_0 = 0: no prior). It is an IPOPT NLP, built once per (robot shape, n).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core import signals
from ..core.compiled import Compiled, compiled, newton_steps
from ..core.nlp import IPOPT_OPTIONS, chunk_sizes, evaluate_batch, mapped, symbolic_arm, with_robot  # noqa: F401
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure

#: Fixed-point steps of the article's loop used as Newton's initial guess: two steps put the
#: guess close enough that Newton needs about three iterations (measured, scripts/).
FIXED_POINT_STEPS = 2
#: A reading goes on with another round of Newton steps while an equation is above this (Nm);
#: the solver layer re-checks in numpy.
NEWTON_ABSTOL_NM = 1e-12
#: Newton steps per round (the guess needs about three), and the rounds of a solve and of a
#: restart (32 steps at most, as the old rootfinder's 30 iterations).
NEWTON_STEPS = 8
NEWTON_ROUNDS = 4
#: Rounds of the ambiguity search's Newton from quasi-random starts: a start that has not
#: converged by then is abandoned (the converged ones need 4-8 steps).
SEARCH_ROUNDS = 2
#: A search start whose iterate comes this close (max-norm over the unknowns, N and rad) to
#: the reading's own root stops there and counts as that root: 97 % of the starts come back
#: to it, and this saves a quarter of the search's Newton steps (measured on 500 readings of
#: the bench's kind: no start ending on another root passed within 1e-2 of it).
ANCHOR_RADIUS = 1e-4
#: Ridge term of the guess's 3x3 solve, m^2 (A^T A is ~0.1-1 m^2): keeps the guess finite when
#: the rigid arm is singular although the deflected one is not (stretched arm, transverse load).
GUESS_REGULARIZATION_M2 = 1e-9


@functools.lru_cache(maxsize=32)
def unknowns(structure: Structure) -> Layout:
    """Layout of the unknowns x = [f_e; q_k]."""
    return Layout(("load", 3), ("springs", structure.n_springs))


@functools.lru_cache(maxsize=32)
def layout(structure: Structure) -> Layout:
    """Layout of the parameters P = [q_m; tau_m; robot]."""
    return with_robot(structure, ("motor", structure.n_motors), ("torques", structure.n_motors))


def n_unknowns(structure: Structure) -> int:
    return unknowns(structure).size


def _residual_expr(structure, x, par):
    """g(x; P) from one Jacobian evaluation: motor-torque and equilibrium residuals."""
    xb, pb = unknowns(structure).unpack(x), layout(structure).unpack(par)
    arm = params_from_vector(structure, pb["robot"])
    q = structure.assemble(pb["motor"], xb["springs"])
    J = statics.jacobian(arm, q)
    f = xb["load"]
    return ca.vertcat(statics.motor_torque_residual(arm, q, f, pb["torques"], J),
                      statics.equilibrium_residual(arm, q, f, J))


def _fixed_point_expr(structure, par, steps: int):
    """The article's loop (Fig. 5) unrolled: q_k = 0; f from tau_m; q_k = spring_step."""
    pb = layout(structure).unpack(par)
    arm = params_from_vector(structure, pb["robot"])
    qk, f = ca.SX.zeros(structure.n_springs), ca.SX.zeros(3)
    for _ in range(steps):
        q = structure.assemble(pb["motor"], qk)
        J = statics.jacobian(arm, q)
        f = statics.load_from_motor_torques(arm, q, pb["torques"], J, GUESS_REGULARIZATION_M2)
        qk = statics.spring_step(arm, q, f, J)
    return ca.vertcat(f, qk)


def _sensitivity_expr(structure, x, qm, P):
    """(dtau_m/df_e, dtau_m/dq_m, dtau_m/dk) along the equilibrium manifold (implicit function
    theorem; k enters the equilibrium k q_k - tau_k = 0 as diag(q_k))."""
    xb = unknowns(structure).unpack(x)
    f, qk = xb["load"], xb["springs"]
    arm = params_from_vector(structure, P)
    q = structure.assemble(qm, qk)
    tau = statics.motor_load_torques(arm, q, f)
    eq = statics.equilibrium_residual(arm, q, f)
    solve = ca.solve(ca.jacobian(eq, qk), ca.horzcat(ca.jacobian(eq, f), ca.jacobian(eq, qm),
                                                     ca.diag(qk)))
    ns = structure.n_springs
    dqk_df, dqk_dqm, dqk_dk = solve[:, :3], solve[:, 3:3 + structure.n_motors], \
        solve[:, 3 + structure.n_motors:3 + structure.n_motors + ns]
    t_qk = ca.jacobian(tau, qk)
    return (ca.jacobian(tau, f) - ca.mtimes(t_qk, dqk_df),
            ca.jacobian(tau, qm) - ca.mtimes(t_qk, dqk_dqm), -ca.mtimes(t_qk, dqk_dk))


@dataclass(frozen=True)
class EstimationProblem:
    """The built square problem of one robot structure (CasADi SX Functions, one reading).

    residual(x, P) -> g; guess(P) -> x0; steps(x0, P) -> (x, max |g|), first(P) -> (x,
    max |g|) and seeded(x0, P, a) -> (x, max |g|): :data:`NEWTON_STEPS` Newton steps (from x0,
    from the guess, from x0's spring angles with the load from the torques), compiled;
    :meth:`solve`, :meth:`newton` and :meth:`from_springs` run them over column-stacked
    readings;
    check(x, q_m, robot) -> (equilibrium residual, motor torques J_m^T f_e) from the shared
    :func:`~inflarm_opt.core.nlp.symbolic_arm`, not from ``residual`` (``verify="casadi"``);
    sensitivity(x, q_m, robot) -> (dtau_m/df_e, dtau_m/dq_m, dtau_m/dk) along the equilibrium,
    compiled (its ``function`` is the one to call).
    P is :func:`layout`'s [q_m; tau_m; robot].
    """

    structure: Structure
    residual: ca.Function
    guess: ca.Function
    steps: Compiled
    first: Compiled
    check: ca.Function
    sensitivity: Compiled
    seeded: Compiled

    def _rounds(self, X, r, P, rounds):
        """More rounds of steps for the columns still above the tolerance (in place)."""
        for _ in range(rounds - 1):
            more = np.flatnonzero(np.isfinite(r) & (r > NEWTON_ABSTOL_NM))
            if not more.size:
                break
            Xm, rm = evaluate_batch(self.steps.function, X[:, more], P[:, more])
            X[:, more], r[more] = Xm, rm.ravel()
        return X

    def solve(self, P) -> np.ndarray:
        """x (n_unknowns, N) of N readings (P columns): the guess, then Newton."""
        X, r = evaluate_batch(self.first.function, P)
        return self._rounds(X, r.ravel(), P, NEWTON_ROUNDS)

    def newton(self, X0, P, rounds: int = NEWTON_ROUNDS) -> np.ndarray:
        """x (n_unknowns, N) by Newton from X0 (n_unknowns, N)."""
        X, r = evaluate_batch(self.steps.function, np.asarray(X0, float), P)
        return self._rounds(X, r.ravel(), P, rounds)

    def from_springs(self, QK, P, rounds: int = NEWTON_ROUNDS, known=None) -> np.ndarray:
        """x (n_unknowns, N) by Newton from spring angles QK (n_springs, N), each start's
        load the one that explains the torques there. ``known`` (n_unknowns, N; non-finite
        columns: none): a root already known for each start's reading; a start that comes
        within :data:`ANCHOR_RADIUS` of it stops and returns it."""
        X0 = np.vstack([np.zeros((3, QK.shape[1])), QK])
        A = np.full(X0.shape, np.inf) if known is None else \
            np.where(np.all(np.isfinite(known), axis=0), known, np.inf)
        X, r = evaluate_batch(self.seeded.function, X0, P, A)
        r = r.ravel()
        with np.errstate(invalid="ignore"):
            back = np.max(np.abs(X - A), axis=0) <= ANCHOR_RADIUS
        X[:, back], r[back] = A[:, back], 0.0
        return self._rounds(X, r, P, rounds)

    @property
    def path(self) -> str:
        """"compiled C" or "in-process": how the Newton steps run now."""
        return self.steps.path

    def parameters(self, robot: Robot, motor_angles_rad, motor_torques_Nm) -> np.ndarray:
        """P columns (size, N) for N readings (N, 3) of ``robot``."""
        qm = np.atleast_2d(np.asarray(motor_angles_rad, float))
        return layout(self.structure).pack_columns(
            qm.shape[0], motor=qm, torques=np.atleast_2d(motor_torques_Nm), robot=robot.vector)


@functools.lru_cache(maxsize=8)
def newton_sources(structure: Structure):
    """(residual, guess, steps, first, seeded) of the square problem, CasADi Functions (not
    compiled), built once per structure (the compiled Functions' factories ask for them):
    steps(x0, P) -> (x, max |g|), first(P) -> (x, max |g|) with the guess inside, and
    seeded(x0, P, a) -> (x, max |g|) from x0's spring angles with the load that explains the
    torques there, stopping near the known root a (the ambiguity search's starts)."""
    residual, guess = _residual_function(structure), _guess_function(structure)
    return (residual, guess, newton_steps("estimation_newton", residual, NEWTON_STEPS),
            newton_steps("estimate", residual, NEWTON_STEPS, guess=guess),
            newton_steps("estimation_seeded", residual, NEWTON_STEPS,
                         guess=_seed_start_function(structure), anchor_radius=ANCHOR_RADIUS))


def _seed_start_function(structure: Structure) -> ca.Function:
    """(x0, P) -> [f_0; q_k0]: x0's spring angles, the load from the torques at them."""
    x = ca.SX.sym("x", n_unknowns(structure))
    par = ca.SX.sym("par", layout(structure).size)
    pb = layout(structure).unpack(par)
    arm = params_from_vector(structure, pb["robot"])
    qk = unknowns(structure).unpack(x)["springs"]
    q = structure.assemble(pb["motor"], qk)
    f = statics.load_from_motor_torques(arm, q, pb["torques"], None, GUESS_REGULARIZATION_M2)
    return ca.Function("estimation_seed_start", [x, par], [ca.cse(ca.vertcat(f, qk))])


def _residual_function(structure: Structure) -> ca.Function:
    x = ca.SX.sym("x", n_unknowns(structure))
    par = ca.SX.sym("par", layout(structure).size)
    return ca.Function("estimation_residual", [x, par],
                       [ca.cse(_residual_expr(structure, x, par))])


def _guess_function(structure: Structure) -> ca.Function:
    par = ca.SX.sym("par", layout(structure).size)
    return ca.Function("estimation_guess", [par],
                       [ca.cse(_fixed_point_expr(structure, par, FIXED_POINT_STEPS))])


def _sensitivity_function(structure: Structure) -> ca.Function:
    """(x, q_m, robot) -> (dtau_m/df_e, dtau_m/dq_m, dtau_m/dk), SX (compiled by
    :func:`_build`: a log's load deviations evaluate it once per reading)."""
    x = ca.SX.sym("x", n_unknowns(structure))
    qm, P = ca.SX.sym("qm", structure.n_motors), ca.SX.sym("robot", structure.parameters.size)
    return ca.Function("estimation_sensitivity", [x, qm, P],
                       [ca.densify(e) for e in _sensitivity_expr(structure, x, qm, P)],
                       {"cse": True})


@functools.lru_cache(maxsize=8)
def _build(structure: Structure) -> EstimationProblem:
    arm = symbolic_arm(structure)
    x = ca.SX.sym("x", n_unknowns(structure))
    qm, P = ca.SX.sym("qm", structure.n_motors), ca.SX.sym("robot", structure.parameters.size)
    residual = _residual_function(structure)
    guess = _guess_function(structure)
    steps = compiled(factory=lambda: newton_sources(structure)[2], name="estimation_newton",
                     recipe=("estimation_newton", structure, NEWTON_STEPS))
    first = compiled(factory=lambda: newton_sources(structure)[3], name="estimate",
                     recipe=("estimate", structure, NEWTON_STEPS, FIXED_POINT_STEPS))
    seeded = compiled(factory=lambda: newton_sources(structure)[4], name="estimation_seeded",
                      recipe=("estimation_seeded", structure, NEWTON_STEPS))
    xb = unknowns(structure).unpack(x)
    q = structure.assemble(qm, xb["springs"])
    check = ca.Function("estimation_check", [x, qm, P],
                        [arm.residual(q, xb["load"], P), arm.motor_torques(q, xb["load"], P)])
    sensitivity = compiled(factory=lambda: _sensitivity_function(structure),
                           name="estimation_sensitivity",
                           recipe=("estimation_sensitivity", structure))
    return EstimationProblem(structure, residual, guess, steps, first, check, sensitivity,
                             seeded)


def build_estimation(robot: Robot) -> EstimationProblem:
    """The square estimation problem for ``robot``'s structure, built once."""
    return _build(robot.structure)


# the batch helpers live in core.nlp (shared by every job); re-exported for callers here
# ----------------------------------------------------------------------------- least squares

@dataclass(frozen=True)
class SharedLoadNLP:
    """The least-squares NLP for n readings sharing one load (see the module docstring).

    x = [f_e (3); q_k of reading 1; ...]; p = [q_m (3n, column-major); tau_m (3n);
    w (3); f_0 (3); w_0 (3); robot]; g = the equilibrium residuals of every reading (= 0).
    """

    solver: ca.Function
    n: int
    structure: Structure

    def solve(self, x0, robot, motor_angles_rad, motor_torques_Nm, weights, prior_N,
              prior_weights):
        """Run IPOPT; arrays are (n, 3). Returns (x (3 + n_springs n,), stats, objective)."""
        par = shared_layout(self.structure, self.n).pack(
            motors=np.asarray(motor_angles_rad, float), torques=np.asarray(motor_torques_Nm, float),
            weights=weights, prior=prior_N, prior_weights=prior_weights, robot=robot.vector)
        zeros = np.zeros(self.structure.n_springs * self.n)
        # springs within +-90 deg: the admissible equilibria (the checks refuse any other), and
        # a bound that keeps IPOPT's path away from folded arms on hard data
        ub = np.concatenate([np.full(3, np.inf), np.full(zeros.size, SPRING_LIMIT_RAD)])
        sol = self.solver(x0=np.clip(x0, -ub, ub), p=par, lbx=-ub, ubx=ub, lbg=zeros, ubg=zeros)
        signals.check()
        return np.asarray(sol["x"]).ravel(), self.solver.stats(), float(sol["f"])


def shared_layout(structure: Structure, n: int) -> Layout:
    """Parameters of the shared-load NLP: q_m and tau_m of n readings (column-major, reading
    by reading), the weights, the prior and its weights, the robot's numbers."""
    nm = structure.n_motors
    return with_robot(structure, ("motors", nm * n), ("torques", nm * n), ("weights", nm),
                      ("prior", 3), ("prior_weights", 3))


@functools.lru_cache(maxsize=8)
def _build_shared(structure: Structure, n: int) -> SharedLoadNLP:
    arm = symbolic_arm(structure)
    nm, ns, npar = structure.n_motors, structure.n_springs, structure.parameters.size
    qm, qk, f, tau, w = (ca.SX.sym(s, m) for s, m in
                         (("qm", nm), ("qk", ns), ("f", 3), ("tau", nm), ("w", nm)))
    P = ca.SX.sym("robot", npar)
    q = structure.assemble(qm, qk)
    one = ca.Function("ls_reading", [qm, qk, f, tau, w, P],
                      [w * (arm.motor_torques(q, f, P) - tau), arm.residual(q, f, P)])
    F, QK = ca.MX.sym("f", 3), ca.MX.sym("qk", ns, n)
    par, b = shared_layout(structure, n).sym("par", ca.MX)
    QM, TAU = ca.reshape(b["motors"], nm, n), ca.reshape(b["torques"], nm, n)
    W, F0, W0 = b["weights"], b["prior"], b["prior_weights"]
    R, E = one.map(n, "serial")(QM, QK, ca.repmat(F, 1, n), TAU, ca.repmat(W, 1, n),
                                ca.repmat(b["robot"], 1, n))
    nlp = {"x": ca.vertcat(F, ca.vec(QK)), "p": par,
           "f": ca.sumsqr(R) + ca.sumsqr(W0 * (F - F0)), "g": ca.vec(E)}
    return SharedLoadNLP(ca.nlpsol("shared_load", "ipopt", nlp, IPOPT_OPTIONS), n, structure)


def build_shared_load(robot: Robot, n: int) -> SharedLoadNLP:
    """The least-squares NLP for ``n`` readings of ``robot`` sharing one load, built once."""
    return _build_shared(robot.structure, int(n))
