"""The payload job's result: the largest payload, the limit that sets it, the pose there."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.results import Result, SolverInfo


@dataclass(frozen=True)
class PayloadResult(Result):
    """The largest load ``s d`` (on top of the preload) the arm holds on the target at the
    given pressure. Only ``status == "solved"`` is a verified answer.

    ``payload_N`` is s, N (``payload_kg`` s / g for a vertical direction, else None);
    ``active_limit`` names what stops it: "wrinkling link 1" / "wrinkling link 2" (a link
    moment at M_w(p) / safety factor), "torque yaw" / "torque shoulder" / "torque elbow" (a
    motor at its torque limit), "motor limit yaw" / "motor limit shoulder" / "motor limit
    elbow" (a motor angle at the robot's ``motor_limits_deg``), "stability" (the springs'
    stiffness under load at its margin),
    "floor" (the arm touches the robot's floor) or "reach" (no bound active, or a spring at
    +-90 deg: the branch folds, the loaded arm can no longer stay on the target). ``slack``
    gives every limit's relative slack at the answer (0: active, except the limits in
    ``unbound_limits``: a motor on its limit that more payload does not push outward, e.g. a
    yaw the target fixes there, binds nothing);
    ``maximal`` says that the pose job at 1 % more payload, and its search at 1.05-2x, find no
    answer at that pressure
    (None: not checked, or no payload answer). A failed payload keeps the numbers that explain
    it: the preload's pose (motor and spring angles, torques, link moments) when the pose job
    found one, and ``preload_min_pressure_kPa``.
    Angles in rad, positions in m, torques and moments in Nm, pressures in kPa.
    """

    target_m: np.ndarray
    direction: np.ndarray
    preload_N: np.ndarray
    pressure_kPa: float
    safety_factor: float
    payload_N: float
    payload_kg: float | None
    active_limit: str
    slack: dict
    load_N: np.ndarray
    motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    ee_position_m: np.ndarray
    motor_torques_Nm: np.ndarray
    link_moments_Nm: np.ndarray
    wrinkling_moments_Nm: np.ndarray
    branch: str
    maximal: bool | None
    verification: object
    solver: SolverInfo
    #: The preload's own minimum pressure (its pose answer's), kPa; on a failure the number
    #: that explains it (e.g. a preload that needs more than the pressure given).
    preload_min_pressure_kPa: float | None = None
    #: The limits on their bound at the answer that bind nothing (more payload does not push
    #: them out): never the ``active_limit``.
    unbound_limits: tuple = ()
    #: The springs' names, in the order of ``spring_angles_rad`` (link1_out ... for one hinge a
    #: link, link1_h1_out ... for beams), as the CSV's columns.
    spring_names: tuple = ()
