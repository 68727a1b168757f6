"""One catalogue of statuses for every job, and the order in which a failure is named.

A status is a :class:`Status` (a ``str``: it compares, prints and serializes as its value).
Only :attr:`Status.SOLVED` is an answer for pose, trajectory and forward statics; estimation
also answers with :attr:`Status.OUTSIDE_VALIDITY` (a model answer, flagged).
"""

from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """Every status a job returns, with what it means in :data:`MEANINGS`.

    A ``str`` enum: a status compares, prints and serializes as its value. Only ``SOLVED``
    is an answer for pose, trajectory and forward statics; estimation also answers with
    ``OUTSIDE_VALIDITY`` (a model answer, flagged).

    Attributes
    ----------
    SOLVED : str
        "solved": a verified answer, every check of the model passed.
    UNREACHABLE : str
        "unreachable": the target (or a sample) is out of the arm's reach, loaded or not.
    PRESSURE_EXCEEDED : str
        "pressure_exceeded": keeping the links below the wrinkling moment needs more than the
        robot's maximum pressure.
    JOINT_LIMITS : str
        "joint_limits": the motor limits exclude every solution found.
    UNSTABLE_EQUILIBRIUM : str
        "unstable_equilibrium": every equilibrium found on the target is unstable (pose,
        trajectory: the springs are too soft for the load).
    UNSTABLE : str
        "unstable": the only equilibria consistent with the reading (estimation) or the motor
        angles (forward statics) are unstable.
    NOT_CONVERGED : str
        "not_converged": the solver found no answer that passes the checks.
    DISCONTINUOUS : str
        "discontinuous": a trajectory verified sample by sample, but no continuous motion
        joins them (a motor step above ``max_motor_step_deg``).
    UNOBSERVABLE : str
        "unobservable": the readings do not determine the load (ill-conditioned J_m^T).
    OUTSIDE_VALIDITY : str
        "outside_validity": a model answer, but a link moment exceeds M_w(p).
    AMBIGUOUS : str
        "ambiguous": estimation: more than one stable equilibrium within M_w(p) explains the
        same reading (every candidate is listed).
    FITTED, REFERENCE : str
        "fitted", "reference": characterization: fitted to bench points; a published table
        taken as it is.
    NO_YOUNG_MODULUS : str
        "no_young_modulus": characterization: no positive Young's modulus reproduces k_bar.
    TORQUE_LIMIT : str
        "torque_limit": a motor's load torque exceeds its limit (``motor_torque_limits_Nm``).

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> ia.Status("solved") is ia.Status.SOLVED, ia.Status.SOLVED == "solved"
    (True, True)
    >>> print(ia.Status.PRESSURE_EXCEEDED, f"[{ia.Status.SOLVED:>8}]")
    pressure_exceeded [  solved]
    >>> from inflarm_opt.core.status import MEANINGS
    >>> MEANINGS[ia.Status.UNOBSERVABLE]
    'the readings do not determine the load (ill-conditioned J_m^T)'
    """

    SOLVED = "solved"
    UNREACHABLE = "unreachable"
    PRESSURE_EXCEEDED = "pressure_exceeded"
    JOINT_LIMITS = "joint_limits"
    UNSTABLE_EQUILIBRIUM = "unstable_equilibrium"
    UNSTABLE = "unstable"
    NOT_CONVERGED = "not_converged"
    DISCONTINUOUS = "discontinuous"
    UNOBSERVABLE = "unobservable"
    OUTSIDE_VALIDITY = "outside_validity"
    AMBIGUOUS = "ambiguous"
    FITTED = "fitted"
    REFERENCE = "reference"
    NO_YOUNG_MODULUS = "no_young_modulus"
    TORQUE_LIMIT = "torque_limit"

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec) -> str:
        return format(self.value, spec)


MEANINGS = {
    Status.SOLVED: "a verified answer: every check of the model passed",
    Status.UNREACHABLE: "the target (or a sample) is out of the arm's reach, loaded or not",
    Status.PRESSURE_EXCEEDED: "the load needs more pressure than the robot's maximum to keep"
                              " the links below the wrinkling moment",
    Status.JOINT_LIMITS: "the motor limits exclude every solution found",
    Status.UNSTABLE_EQUILIBRIUM: "every equilibrium found on the target is unstable (the"
                                 " springs are too soft for the load)",
    Status.UNSTABLE: "the only equilibria consistent with the reading are unstable",
    Status.NOT_CONVERGED: "the solver found no answer that passes the checks",
    Status.DISCONTINUOUS: "a trajectory's answers are verified sample by sample, but no"
                          " continuous motion joins them (a motor step above the limit)",
    Status.UNOBSERVABLE: "the readings do not determine the load (ill-conditioned J_m^T)",
    Status.OUTSIDE_VALIDITY: "an answer of the model, but a link moment exceeds M_w(p): the"
                             " fabric wrinkles and the model no longer describes the arm",
    Status.AMBIGUOUS: "estimation: more than one stable equilibrium within M_w(p) explains the"
                       " same reading; every candidate is listed",
    Status.FITTED: "characterization: k, sigma_k, M_max and E fitted to bench points",
    Status.REFERENCE: "characterization: a published table taken as it is (no fit)",
    Status.NO_YOUNG_MODULUS: "characterization: no positive Young's modulus reproduces k_bar"
                             " at some pressure (the pressure alone is stiffer)",
    Status.TORQUE_LIMIT: "a motor's load torque exceeds its limit (motor_torque_limits_Nm):"
                         " the motors cannot hold that load there",
}

#: Statuses that carry a model answer in estimation (the numbers are kept).
ANSWERED = (Status.SOLVED, Status.OUTSIDE_VALIDITY, Status.AMBIGUOUS, Status.TORQUE_LIMIT)
#: Statuses that say the task is impossible within the robot's limits (not a solver failure).
INFEASIBLE = (Status.UNREACHABLE, Status.PRESSURE_EXCEEDED, Status.JOINT_LIMITS,
              Status.UNSTABLE_EQUILIBRIUM, Status.UNSTABLE, Status.UNOBSERVABLE,
              Status.OUTSIDE_VALIDITY, Status.NO_YOUNG_MODULUS, Status.DISCONTINUOUS,
              Status.AMBIGUOUS, Status.TORQUE_LIMIT)


def diagnose(*, verified: bool, within_pressure: bool = True, needs_more_pressure: bool = False,
             needs_more_torque: bool = False, unstable_only: bool = False,
             unreachable: bool = False, solves_without_limits: bool = False) -> Status:
    """The one status ladder of the inverse jobs (pose and trajectory).

    The checks are asked in this order: a verified answer inside the pressure range is
    solved; one that only needs more pressure is pressure_exceeded; one that only needs more
    motor torque than a motor's limit is torque_limit; equilibria that fail only the
    stability check are unstable_equilibrium; a target the loaded arm cannot get to
    is unreachable; an answer that exists without the motor limits is joint_limits; anything
    else is not_converged.
    """
    if verified:
        return Status.SOLVED if within_pressure else Status.PRESSURE_EXCEEDED
    if needs_more_pressure:
        return Status.PRESSURE_EXCEEDED
    if needs_more_torque:
        return Status.TORQUE_LIMIT
    if unstable_only:
        return Status.UNSTABLE_EQUILIBRIUM
    if unreachable:
        return Status.UNREACHABLE
    if solves_without_limits:
        return Status.JOINT_LIMITS
    return Status.NOT_CONVERGED


def over_limit_kPa(required_kPa: float, limit_kPa: float) -> str:
    """A required pressure above a limit, with enough digits that it reads as above it
    (60.004 kPa against 60 kPa, not "60.00")."""
    for digits in (2, 3, 4, 6, 9):
        text = f"{required_kPa:.{digits}f}"
        if float(text) > limit_kPa:
            return text
    return f"{required_kPa!r}"
