"""The article's iterative algorithms, on the same kinematics as the NLPs (the baseline).

* **Fixed point** (article Fig. 5): start with q_k = 0; build J(q_m, q_k); take f_e from the
  motor torques (tau_m = J_m^T f_e, 3x3, mu_e = 0) or the known load; q_k = J_k^T f_e / k;
  repeat until q_k stops changing. :func:`estimate_fixed_point`, :func:`spring_fixed_point`.
* **CLIK** (article Fig. 6, eqs. 8-9): q_m' = J_m^# (v_d + K e), J^# = J^T (J J^T)^-1 the right
  pseudo-inverse of the full 6x7 Jacobian (``mode="6d"``, angular parts of v_d and e zero) or
  of the 3x7 linear one (``mode="position"``), J_m^# its motor rows; explicit Euler steps; at
  each step q_k by the fixed point (warm-started), then x_e by forward kinematics of the full q.
  :func:`clik_pose`, :func:`clik_path`.

Evaluations go through :mod:`inflarm_opt.model.kinematics` in numpy (``backend="casadi"`` evaluates
the same expressions compiled by :func:`inflarm_opt.core.nlp.symbolic_arm`). A fixed point
that does not converge and a CLIK that does not reach its target return that status; they are
never reported as solutions. Fixed-point statuses: converged, diverged (a spring angle beyond
``divergence_rad`` or not finite), max_iterations, singular (J_m^T not invertible). CLIK
statuses: reached, not_reached (step cap, singular J J^T, or out of reach), diverged (tracking
error beyond ``divergence_m``), fixed_point_failed (the inner fixed point at some step).
"""

from .clik import CLIKOptions, CLIKResult, _Run, clik_path, clik_pose, rigid_start
from .common import (
    BACKENDS,
    CONVERGED,
    DEFAULT_GAIN_PER_S,
    DIVERGED,
    FIXED_POINT_FAILED,
    MAX_CONDITION,
    MAX_ITERATIONS,
    MODES,
    NOT_REACHED,
    OUTSIDE_LIMITS,
    REACHED,
    SINGULAR,
    Evaluator,
    FixedPointOptions,
)
from .fixed_point import FixedPointResult, estimate_fixed_point, spring_fixed_point

__all__ = ["BACKENDS", "CONVERGED", "DEFAULT_GAIN_PER_S", "DIVERGED", "FIXED_POINT_FAILED",
           "MAX_CONDITION", "MAX_ITERATIONS", "MODES", "NOT_REACHED", "OUTSIDE_LIMITS", "REACHED",
           "SINGULAR",
           "CLIKOptions", "CLIKResult", "Evaluator", "FixedPointOptions", "FixedPointResult",
           "_Run", "clik_path", "clik_pose", "estimate_fixed_point", "rigid_start",
           "spring_fixed_point"]
