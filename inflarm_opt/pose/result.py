"""The pose job's result: motor angles, deflections, moments and the minimum pressure."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..core.results import Result, SolverInfo, jsonable


@dataclass(frozen=True)
class Alternative:
    """Another inverse-kinematics branch that reaches the target: its motor angles, minimum
    pressure and spring angles there (rad)."""

    branch: str
    motor_angles_rad: np.ndarray
    min_pressure_kPa: float
    spring_angles_rad: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class PoseResult(Result):
    """Answer to one pose task. Only ``status == "solved"`` is a verified answer.

    Angles in rad, positions in m, torques and moments in Nm, pressures in kPa. On failure the
    arrays hold the solver's last iterate (or NaN) and ``message`` says why. For a robot with
    weight, ``weight_motor_torques_Nm`` and ``weight_link_moments_Nm`` are the weight's share
    at the answer (what the weight alone puts on the motors and bends the links with; the
    totals include it); None for a weightless arm.
    """

    target_m: np.ndarray
    load_N: np.ndarray
    safety_factor: float
    motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    ee_position_m: np.ndarray
    spring_torques_Nm: np.ndarray
    motor_torques_Nm: np.ndarray
    link_moments_Nm: np.ndarray
    wrinkling_moments_Nm: np.ndarray
    min_pressure_kPa: float
    pressure_kPa: float
    recommended_pressure_kPa: float | None
    rigid: RigidComparison
    branch: str
    alternatives: tuple[Alternative, ...]
    verification: object
    solver: SolverInfo
    extra: dict = field(default_factory=dict)
    weight_motor_torques_Nm: np.ndarray | None = None
    weight_link_moments_Nm: np.ndarray | None = None
    #: With a stiffness table (k(p)): the pressure the motor angles are for, kPa, and the
    #: minimum pressure's own angles and check (at k(p_min)); None for a constant k.
    operating_pressure_kPa: float | None = None
    min_pressure_motor_angles_rad: np.ndarray | None = None
    min_pressure_spring_angles_rad: np.ndarray | None = None
    min_pressure_verification: object = None
    #: With the robot's ``stiffness_uncertainty``: what the springs' spread does to this answer
    #: (:class:`~inflarm_opt.uncertainty.analysis.PoseUncertainty`); None without.
    uncertainty: object = None
    #: With ``robust``: the robust compensation (:class:`~inflarm_opt.uncertainty.robust.
    #: RobustCompensation`: its motor angles and worst-case error against this answer's).
    robust: object = None
    #: The springs' names, in the order of ``spring_angles_rad`` (link1_out ... for one hinge a
    #: link, link1_h1_out ... for beams), as the CSV's columns.
    spring_names: tuple = ()

    @property
    def rigid_motor_angles_rad(self) -> np.ndarray:
        """The rigid arm's IK branch nearest to the answer (uncompensated), rad (3,)."""
        return self.rigid.values[0]

    @property
    def rigid_joint_angles_under_load_rad(self) -> np.ndarray:
        """Where the loaded arm settles at the rigid motor angles (n_joints,), rad."""
        return self.rigid.values[1]

    @property
    def rigid_ee_position_under_load_m(self) -> np.ndarray:
        """Its EE position (3,), m."""
        return self.rigid.values[2]

    @property
    def rigid_error_m(self) -> float:
        """How far the uncompensated (rigid-IK) motor angles put the EE from the target."""
        return float(np.linalg.norm(self.rigid_ee_position_under_load_m - self.target_m))

    def to_dict(self) -> dict:
        out = {}
        for f in fields(self):
            if f.name == "rigid":
                for name in RIGID_KEYS:
                    out[name] = jsonable(getattr(self, name))
            elif f.name != "extra" and not (f.name in _OPTIONAL
                                            and getattr(self, f.name) is None) \
                    and not (f.name == "spring_names" and not self.spring_names):
                out[f.name] = jsonable(getattr(self, f.name))
        out["rigid_error_m"] = jsonable(self.rigid_error_m)
        out.update(jsonable(self.extra))
        out["ok"] = self.ok  # (as every result's to_dict has it)
        return out


#: Fields left out of the JSON when None (a weightless arm, a constant k).
_OPTIONAL = ("weight_motor_torques_Nm", "weight_link_moments_Nm", "operating_pressure_kPa",
             "min_pressure_motor_angles_rad", "min_pressure_spring_angles_rad",
             "min_pressure_verification", "uncertainty", "robust")

RIGID_KEYS = ("rigid_motor_angles_rad", "rigid_ee_position_under_load_m",
              "rigid_joint_angles_under_load_rad")


class RigidComparison:
    """What the uncompensated arm would do, computed when first asked for (a summary, the
    JSON, a figure; not for a controller's warm re-solve): ``values`` = (rigid motor angles
    (3,), the loaded arm's joints there (n_joints,), its EE position (3,)), from ``compute``
    (a function of no arguments), or the arrays given."""

    def __init__(self, compute=None, values=None):
        self._compute, self._values = compute, values

    @property
    def values(self):
        if self._values is None:
            self._values = tuple(np.asarray(v, float) for v in self._compute())
            self._compute = None
        return self._values
