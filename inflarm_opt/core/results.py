"""The result base every job's result derives from, and what results share.

A result is a frozen dataclass whose first two fields are ``status`` (a
:class:`~inflarm_opt.core.status.Status`) and ``message``; :class:`Result` gives it ``ok``,
``raise_for_status`` and a JSON-ready ``to_dict``. No solver code here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .status import INFEASIBLE, Status

# The statuses by their old names (the pose and trajectory results' vocabulary).
SOLVED = Status.SOLVED
UNREACHABLE = Status.UNREACHABLE
PRESSURE_EXCEEDED = Status.PRESSURE_EXCEEDED
JOINT_LIMITS = Status.JOINT_LIMITS
NOT_CONVERGED = Status.NOT_CONVERGED
UNSTABLE = Status.UNSTABLE_EQUILIBRIUM
#: Every status a pose or trajectory solve can return; only SOLVED is an answer.
STATUSES = (SOLVED, UNREACHABLE, PRESSURE_EXCEEDED, JOINT_LIMITS, UNSTABLE, NOT_CONVERGED)


def jsonable(value):
    """numpy arrays and scalars to lists and floats; NaN and inf to None."""
    if isinstance(value, Status):
        return value.value
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if hasattr(value, "to_dict"):
        return jsonable(value.to_dict())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def raise_for_status(result):
    """``result`` when ok; else InfeasibleTask (a limit) or SolverFailure (the solver)."""
    from .errors import InfeasibleTask, SolverFailure

    if result.ok:
        return result
    cls = InfeasibleTask if result.status in INFEASIBLE else SolverFailure
    raise cls(result.message, status=str(result.status), result=result)




@dataclass(frozen=True)
class Result:
    """Base of every job's result: ``status``, ``message``, ``ok``, ``raise_for_status``.

    A frozen dataclass; each job's result (``PoseResult``, ``TrajectoryResult``,
    ``EstimateResult``, ...) adds its numbers, with the unit in each field's name (``_m``,
    ``_N``, ``_Nm``, ``_rad``, ``_kPa``). ``to_dict()`` gives every field JSON-ready (arrays
    as lists, NaN and inf as None) and ``ok``.

    Attributes
    ----------
    status : Status (or its string value)
        What happened; only "solved" is an answer (``ok``).
    message : str
        One sentence with the numbers that explain the status.
    ok : bool
        True for a verified answer (a read-only property).

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> r = ia.Result("solved", "done")
    >>> r.ok, r.raise_for_status() is r, r.to_dict()
    (True, True, {'status': 'solved', 'message': 'done', 'ok': True})
    >>> try:
    ...     ia.Result("unreachable", "target too far").raise_for_status()
    ... except ia.InfeasibleTask as e:
    ...     print(e.status, "|", e)
    unreachable | target too far
    """

    status: str
    message: str

    #: Fields left out of :meth:`to_dict` (e.g. large internal arrays).
    _json_skip = ()

    @property
    def ok(self) -> bool:
        """True for a verified answer."""
        return self.status == Status.SOLVED

    def raise_for_status(self):
        """Return self when ``ok``, else raise InfeasibleTask or SolverFailure."""
        return raise_for_status(self)

    def to_dict(self) -> dict:
        """Every field, JSON-ready (arrays as lists, NaN and inf as None), and ``ok``."""
        out = {f.name: jsonable(getattr(self, f.name)) for f in fields(self)
               if f.name not in self._json_skip}
        out["ok"] = self.ok
        return out


@dataclass(frozen=True)
class SolverInfo:
    """What the solver reported: name, its own return status, iterations (-1: not counted,
    null in the JSON), seconds."""

    name: str
    return_status: str
    iterations: int
    solve_time_s: float
    build_time_s: float = 0.0
    solves: int = 1

    def to_dict(self) -> dict:
        out = {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}
        if out["iterations"] is not None and out["iterations"] < 0:
            out["iterations"] = None  # not counted (a batch of fixed Newton steps)
        return out
