"""What both baseline algorithms share: statuses, option checks, the counted model."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..core.errors import TaskError
from ..core.results import jsonable
from ..model import kinematics as kin
from ..model.robot import Robot

CONVERGED, DIVERGED, MAX_ITERATIONS, SINGULAR = "converged", "diverged", "max_iterations", \
    "singular"
REACHED, NOT_REACHED, FIXED_POINT_FAILED = "reached", "not_reached", "fixed_point_failed"
OUTSIDE_LIMITS = "outside_limits"
BACKENDS = ("numpy", "casadi")
MODES = ("6d", "position")
#: CLIK gain K (1/s) per mode when none is given (see :class:`CLIKOptions`).
DEFAULT_GAIN_PER_S = {"6d": 5.0, "position": 50.0}
#: A linear system with a larger condition number than this is treated as singular.
MAX_CONDITION = 1e12


def _check(ok, name, value, what):
    if not ok:
        raise TaskError(f"{name} must be {what}, got {value!r}")


def _finite(v, shape, name) -> np.ndarray:
    a = np.array(v, dtype=float)
    _check(a.shape == shape and bool(np.all(np.isfinite(a))), name, v,
           f"{shape[0]} finite numbers")
    return a


@dataclass(frozen=True)
class FixedPointOptions:
    """Settings of the spring fixed point (article Fig. 5).

    tolerance_rad : stop when no spring angle changes by more than this in one pass (1e-12).
    max_iterations : give up with status ``max_iterations`` after this many passes (500).
    divergence_rad : a spring angle beyond this is status ``diverged`` (pi: hinge folded back).
    backend : ``"numpy"`` (the model functions, default) or ``"casadi"`` (the same, compiled).
    """

    tolerance_rad: float = 1e-12
    max_iterations: int = 500
    divergence_rad: float = math.pi
    backend: str = "numpy"

    def __post_init__(self):
        _check(self.tolerance_rad > 0, "tolerance_rad", self.tolerance_rad, "positive")
        _check(int(self.max_iterations) >= 1, "max_iterations", self.max_iterations, ">= 1")
        _check(self.divergence_rad > 0, "divergence_rad", self.divergence_rad, "positive")
        _check(self.backend in BACKENDS, "backend", self.backend, f"one of {BACKENDS}")


class Evaluator:
    """Jacobian (6x7) and EE position (3,) of one robot's flexible arm, with call counters."""

    def __init__(self, robot: Robot, backend: str = "numpy"):
        self.robot, self.structure = robot, robot.structure
        self.jacobian_evaluations = self.fk_evaluations = 0
        if backend == "casadi":
            from ..core.nlp import symbolic_arm

            arm, P = symbolic_arm(robot.structure), robot.vector
            self._jac = lambda q: np.asarray(arm.jac(q, P))
            self._fk = lambda q: np.asarray(arm.fk(q, P)).ravel()
        else:
            table = kin.flexible_dh(robot)
            self._jac = lambda q: kin.geometric_jacobian(q, table)
            self._fk = lambda q: kin.forward_kinematics(q, table)

    def jacobian(self, q) -> np.ndarray:
        self.jacobian_evaluations += 1
        return self._jac(q)

    def fk(self, q) -> np.ndarray:
        self.fk_evaluations += 1
        return self._fk(q)


def _to_dict(obj, skip=()) -> dict:
    return {f.name: jsonable(getattr(obj, f.name)) for f in fields(obj) if f.name not in skip}


