"""Forward statics: spring equilibrium for given motor angles and load (Newton, compiled).

This is the simulator the tests and the results use to check inverse answers: given q_m and
f_e, solve k q_k = J_k(q_m, q_k)^T f_e for q_k. It is independent of the NLPs (a square
Newton solve, not IPOPT: :data:`NEWTON_STEPS` steps written out and compiled, in rounds) and
of the article's fixed point (see :mod:`inflarm_opt.baseline`).
Parameters: [motor angles; load; the robot's numbers], so one build serves every robot of a
structure.
"""

from __future__ import annotations

import functools
import math
import time

import casadi as ca
import numpy as np

from ..core.compiled import Compiled, compiled, newton_steps, path_of
from ..core.nlp import evaluate_batch, with_robot
from ..model import statics
from ..model.params import params_from_vector
from ..model.robot import Robot, Structure


def layout(structure: Structure):
    """Parameter layout of the Newton steps: [motor angles; load; robot]."""
    return with_robot(structure, ("motor", structure.n_motors), ("load", 3))


#: Newton steps per round (compiled, :mod:`inflarm_opt.core.compiled`) and the rounds at most
#: (64 steps: soft springs under a large load need more than the pose's 24).
NEWTON_STEPS, NEWTON_ROUNDS = 8, 8
#: Newton goes on while the residual is above this, Nm.
NEWTON_ABSTOL_NM = 1e-13


def _residual(structure: Structure) -> ca.Function:
    qk = ca.SX.sym("qk", structure.n_springs)
    par = ca.SX.sym("par", layout(structure).size)
    blk = layout(structure).unpack(par)
    arm = params_from_vector(structure, blk["robot"])
    q = structure.assemble(blk["motor"], qk)
    return ca.Function("g", [qk, par], [statics.equilibrium_residual(arm, q, blk["load"])])


@functools.lru_cache(maxsize=8)
def _newton(structure: Structure) -> Compiled:
    return compiled(factory=lambda: newton_steps("forward_newton", _residual(structure),
                                                 NEWTON_STEPS),
                    name="forward_newton", recipe=("forward_newton", structure, NEWTON_STEPS))


def equilibrium(robot: Robot, motor_angles_rad, load_N, spring_guess_rad=None):
    """Spring angles at equilibrium and the full joint vector (Newton from ``spring_guess``).

    Returns
    -------
    spring_angles (n_springs,), q (n_joints,), converged (bool): the residual is below 1e-9 Nm.
    """
    qk, q, ok, _ = solve_equilibrium(robot, motor_angles_rad, load_N, spring_guess_rad)
    return qk, q, ok


def solve_equilibrium(robot: Robot, motor_angles_rad, load_N, spring_guess_rad=None):
    """:func:`equilibrium` and how it ran: (spring angles, q, converged, info), info a dict
    of ``path`` ("compiled C" or "in-process"), ``rounds`` (of :data:`NEWTON_STEPS` steps)
    and ``seconds``."""
    t0 = time.perf_counter()
    st = robot.structure
    newton = _newton(st)
    fn = newton.function
    qm = np.asarray(motor_angles_rad, float)
    f = np.asarray(load_N, float)
    guess = np.zeros(st.n_springs) if spring_guess_rad is None else \
        np.asarray(spring_guess_rad, float)
    par = layout(st).pack(motor=qm, load=f, robot=robot.vector)
    qk, r, rounds = guess, math.inf, 0
    for rounds in range(1, NEWTON_ROUNDS + 1):
        out = evaluate_batch(fn, qk[:, None], par[:, None])
        qk, r = out[0][:, 0], float(out[1][0, 0])
        if not (math.isfinite(r) and r > NEWTON_ABSTOL_NM):
            break
    q = st.assemble(qm, qk)
    res = statics.equilibrium_residual(robot, q, f)
    ok = bool(np.all(np.isfinite(res)) and np.max(np.abs(res)) <= 1e-9)
    return qk, q, ok, {"path": path_of(fn), "rounds": rounds,
                       "seconds": time.perf_counter() - t0}
