"""The article's fixed point (Fig. 5): spring equilibrium and load estimation."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..core.results import Result
from ..model import kinematics as kin
from ..model import statics
from ..model.robot import Robot
from .common import (
    CONVERGED,
    DIVERGED,
    MAX_CONDITION,
    MAX_ITERATIONS,
    SINGULAR,
    Evaluator,
    FixedPointOptions,
    _finite,
    _to_dict,
)


@dataclass(frozen=True)
class FixedPointResult(Result):
    """One fixed point. Only ``status == "converged"`` is an answer.

    Angles rad, force N, torques Nm; ``step_rad`` the last change of q_k; ``jacobian`` (6x7)
    the last one built (at a q_k within ``step_rad`` of the answer; not serialized).
    """

    iterations: int
    step_rad: float
    motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    load_N: np.ndarray
    spring_torques_Nm: np.ndarray
    jacobian_evaluations: int
    wall_time_s: float
    jacobian: np.ndarray = field(default=None, repr=False, compare=False)
    structure: object = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status == CONVERGED

    @property
    def joint_angles_rad(self) -> np.ndarray:
        return kin.assemble_joints(self.motor_angles_rad, self.spring_angles_rad, self.structure)

    def to_dict(self) -> dict:
        return {**_to_dict(self, ("jacobian", "structure")), "ok": self.ok}


_MESSAGES = {
    CONVERGED: "converged in {it} iterations (last change {step:.1e} rad)",
    DIVERGED: "diverged after {it} iterations: a spring angle left [-{lim:.3g}, {lim:.3g}] rad",
    MAX_ITERATIONS: "did not converge in {it} iterations (last change {step:.1e} rad)",
    SINGULAR: "J_m is singular at iteration {it}: the motor torques do not determine the load",
}


def _iterate(ev: Evaluator, qm, qk, load_of, opts: FixedPointOptions):
    """q_k <- statics.spring_step(q) with f = load_of(q, J) (None: singular).

    Returns (status, iterations, step, q_k, f, J).
    """
    step, f, J = math.inf, np.full(3, np.nan), None
    for it in range(1, int(opts.max_iterations) + 1):
        q = ev.structure.assemble(qm, qk)
        J = ev.jacobian(q)
        f = load_of(q, J)
        if f is None:
            return SINGULAR, it, step, qk, np.full(3, np.nan), J
        new = statics.spring_step(ev.robot, q, f, J)
        step, qk = float(np.max(np.abs(new - qk))), new
        if not (np.all(np.isfinite(qk)) and np.max(np.abs(qk)) <= opts.divergence_rad):
            return DIVERGED, it, step, qk, f, J
        if step <= opts.tolerance_rad:
            return CONVERGED, it, step, qk, f, J
    return MAX_ITERATIONS, int(opts.max_iterations), step, qk, f, J


def _fixed_point(robot, qm, guess, load_of, opts, ev) -> FixedPointResult:
    t0 = time.perf_counter()
    opts = opts or FixedPointOptions()
    ev = ev or Evaluator(robot, opts.backend)
    n0 = ev.jacobian_evaluations
    qm = _finite(qm, (3,), "motor_angles_rad")
    ns = ev.structure.n_springs
    qk0 = np.zeros(ns) if guess is None else _finite(guess, (ns,), "spring_guess_rad")
    status, it, step, qk, f, J = _iterate(ev, qm, qk0, load_of, opts)
    return FixedPointResult(
        status=status, message=_MESSAGES[status].format(it=it, step=step,
                                                        lim=opts.divergence_rad),
        iterations=it, step_rad=step, motor_angles_rad=qm, spring_angles_rad=qk, load_N=f,
        spring_torques_Nm=statics.spring_torques(robot, ev.structure.assemble(qm, qk)), jacobian_evaluations=ev.jacobian_evaluations - n0,
        wall_time_s=time.perf_counter() - t0, jacobian=J,
        structure=ev.structure)


def spring_fixed_point(robot: Robot, motor_angles_rad, load_N, options=None, *,
                       spring_guess_rad=None, evaluator=None) -> FixedPointResult:
    """Spring angles under a known EE load by the article's fixed point.

    Parameters
    ----------
    motor_angles_rad : (3,) yaw, shoulder, elbow.
    load_N : (3,) force the environment applies to the EE, N.
    options : FixedPointOptions, optional.
    spring_guess_rad : (n_springs,) start (zeros by default, as in the article).
    evaluator : Evaluator, optional, whose counters the run adds to.
    """
    f = _finite(load_N, (3,), "load_N")
    return _fixed_point(robot, motor_angles_rad, spring_guess_rad, lambda q, J: f, options,
                        evaluator)


def _load_from(robot, tau_m):
    def load_of(q, J):
        A = J[:3, list(robot.structure.motor_joints)].T  # tau_m = J_m^T f (mu_e = 0)
        if not np.all(np.isfinite(A)) or np.linalg.cond(A) > MAX_CONDITION:
            return None
        return statics.load_from_motor_torques(robot, q, tau_m, J)
    return load_of


def estimate_fixed_point(robot: Robot, motor_angles_rad, motor_torques_Nm, options=None, *,
                         spring_guess_rad=None, evaluator=None) -> FixedPointResult:
    """Load and pose estimation (article Fig. 5) from motor angles and motor torques.

    ``motor_torques_Nm`` (3,) are the load torques the motors hold, tau_m = J_m^T f_e
    (docs/model.md's sign). Returns ``load_N`` = f_e, ``spring_angles_rad`` = q_k and
    ``spring_torques_Nm`` = tau_k = k q_k.
    """
    tau = _finite(motor_torques_Nm, (3,), "motor_torques_Nm")
    return _fixed_point(robot, motor_angles_rad, spring_guess_rad, _load_from(robot, tau), options,
                        evaluator)


