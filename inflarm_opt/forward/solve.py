"""Forward statics as a job: where the arm goes for given motor angles and load."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..core import results as R
from ..core.errors import TaskError, as_float, as_floats, check_magnitude
from ..core.results import Result
from ..core.status import Status
from ..core.verify import ATOL_BOUND, Verification, verify_equilibria
from ..model import kinematics as kin
from ..model import statics
from ..model.robot import Robot, require_robot
from .problem import NEWTON_STEPS, solve_equilibrium


@dataclass(frozen=True)
class SimulationResult(Result):
    """The loaded arm's equilibrium for given motor angles (forward statics).

    Attributes
    ----------
    motor_angles_rad : (3,) the given motor angles, rad.
    load_N : (3,) the given EE load, N.
    spring_angles_rad : (n_springs,) spring angles at equilibrium, rad.
    joint_angles_rad : (n_joints,) the full joint vector, rad.
    ee_position_m : (3,) where the end effector is, m.
    rigid_ee_position_m : (3,) where the rigid arm's end effector would be, m.
    motor_torques_Nm : (3,) load torques the motors hold, J_m^T f_e, Nm.
    link_moments_Nm : (n_links,) bending moment at each link's hinge, Nm.
    verification : Verification of the equilibrium (residual, spring range, stability).
    weight_motor_torques_Nm, weight_link_moments_Nm : the weight's share of the motor torques
        and link moments (robots with weight; None without).
    solver : SolverInfo: ``name`` says the path ("newton (compiled C)" or "newton
        (in-process)"), ``return_status`` whether Newton converged and in how many rounds.
    """

    motor_angles_rad: np.ndarray
    load_N: np.ndarray
    spring_angles_rad: np.ndarray
    joint_angles_rad: np.ndarray
    ee_position_m: np.ndarray
    rigid_ee_position_m: np.ndarray
    motor_torques_Nm: np.ndarray
    link_moments_Nm: np.ndarray
    verification: Verification
    weight_motor_torques_Nm: np.ndarray | None = None
    weight_link_moments_Nm: np.ndarray | None = None
    solver: R.SolverInfo | None = None


#: Steps of the load continuation simulate falls back on when Newton from the unloaded
#: springs finds no admissible stable root.
LOAD_STEPS = 20


def _outside_limits(robot: Robot, qm) -> str:
    """The message of motor angles outside the robot's motor limits (the equilibrium holds)."""
    from ..pose.solve import MOTOR_NAMES

    parts = [f"{name} {math.degrees(a):.2f} deg not in [{math.degrees(lo):.2f},"
             f" {math.degrees(hi):.2f}]" for name, a, (lo, hi) in
             zip(MOTOR_NAMES, qm, robot.motor_limits_rad)
             if not lo - ATOL_BOUND <= a <= hi + ATOL_BOUND]
    return ("the motor angles are outside the robot's motor limits (" + "; ".join(parts)
            + "): the equilibrium there holds (stable, springs within +-90 deg) and is"
            " reported, flagged")


def simulate(robot: Robot, motor_angles_rad, load_N, spring_guess_rad=None, *,
             pressure_kPa=None) -> SimulationResult:
    """Spring equilibrium and end-effector position for given motor angles and EE load.

    Newton's method on k q_k = J_k(q)^T f_e (a square system, not IPOPT), started at
    ``spring_guess_rad`` (zeros by default), then the model's independent checks.

    Parameters
    ----------
    robot : Robot
        The arm (geometry and spring stiffness).
    motor_angles_rad : (3,) array_like
        Yaw, shoulder and elbow angles, rad.
    load_N : (3,) array_like
        Force the environment applies to the end effector, in the base frame, N.
    spring_guess_rad : (n_springs,) array_like, optional
        Newton's start: the spring angles (4 for the two-link arm, in the order of
        ``robot.structure``), rad; zeros by default.
    pressure_kPa : float, optional
        The inflation pressure, for a robot whose links' k depends on it (a stiffness table;
        default its ``operating_pressure_kPa``; within its ``pressure_range_kPa``); ignored
        for a constant k (wrinkling is not checked here: compare ``link_moments_Nm`` with
        M_w(p)).

    Returns
    -------
    SimulationResult
        ``status`` "solved" when the equilibrium was found, is stable and every spring is
        within +-90 deg (and, with a floor, the arm stays above it); "unstable" for an
        equilibrium that is not stable; else "not_converged" (its message says which check
        failed, e.g. by how much the arm passes through the floor).
        ``ee_position_m`` (3,) m, ``spring_angles_rad`` rad, ``motor_torques_Nm`` (3,) Nm (the
        load torques the motors hold) and ``link_moments_Nm`` Nm.

    Raises
    ------
    TaskError
        Motor angles, load or spring guess of the wrong size or not finite.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> sim = ia.simulate(ia.Robot(), [0.5, 0.3, 1.2], [0, 10, -15])
    >>> print(sim.status, sim.ee_position_m.round(3).tolist())
    solved [0.577, 0.376, 0.725]
    >>> sim.rigid_ee_position_m.round(3).tolist(), sim.motor_torques_Nm.round(2).tolist()
    ([0.54, 0.295, 0.776], [5.77, -13.77, -4.58])
    """
    require_robot(robot)
    if robot.stiffness_varies:
        p = robot.operating_pressure_kPa if pressure_kPa is None else \
            as_float(pressure_kPa, "pressure_kPa", above=0.0)
        if p is None:
            raise TaskError("the robot's k depends on the pressure (a stiffness table): give"
                            " the pressure, or the robot's operating_pressure_kPa",
                            key="pressure_kPa")
        if robot.pressure_misfit(p):  # the table's k holds within the range only
            raise TaskError(robot.pressure_misfit(p), key="pressure_kPa")
        robot = robot.at_pressure(p)
    st = robot.structure
    qm = as_floats(motor_angles_rad, "motor_angles_rad", finite=False)
    f = as_floats(load_N, "load_N", finite=False)
    for name, v in (("motor_angles_rad", qm), ("load_N", f)):
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise TaskError("must be three finite numbers", key=name)
        check_magnitude(v, name)
    if spring_guess_rad is not None:
        spring_guess_rad = as_floats(spring_guess_rad, "spring_guess_rad", finite=False)
        if spring_guess_rad.shape != (st.n_springs,) or \
                not np.all(np.isfinite(spring_guess_rad)):  # ((4, 1) had reached numpy)
            raise TaskError(f"must be {st.n_springs} finite numbers", key="spring_guess_rad")
        check_magnitude(spring_guess_rad, "spring_guess_rad")
    qk, q, converged, run = solve_equilibrium(robot, qm, f, spring_guess_rad)

    def checked(q):  # the checks, and the same with the motor angles (given, not solved for)
        # inside their limits: the physics alone decides whether the equilibrium holds
        v = verify_equilibria(robot, q[None], f[None])[0]
        return v, dataclasses.replace(v, within_motor_limits=True)

    ver, phys = checked(q)
    continued = ""  # what the load continuation did, when it ran
    if not phys.ok and spring_guess_rad is None and (np.any(f) or robot.weighs):
        # from the unloaded springs Newton can land on an unstable root (or none) where the
        # load, applied gradually as on the bench, bends the arm to a stable one: continued,
        # the weight grown with it (a soft heavy arm under its weight alone had been
        # not_converged, its stable root at 80.6 deg never reached)
        qc, steps = np.zeros(st.n_springs), 0
        g = np.asarray(robot.gravity_m_per_s2, float)
        what = ("the load and the weight" if np.any(f) else "the weight") if robot.weighs \
            else "the load"
        for a in np.linspace(0.0, 1.0, LOAD_STEPS + 1)[1:]:
            at = dataclasses.replace(robot, gravity_m_per_s2=tuple(a * g)) \
                if robot.weighs and a < 1.0 else robot
            qc, q_c, conv_c, run_c = solve_equilibrium(at, qm, a * f, qc)
            steps += run_c["rounds"]
            if not (conv_c and np.all(np.isfinite(qc))):  # lost on the way: no rescue
                continued = f"; {what} in {LOAD_STEPS} steps from rest lost the equilibrium"
                break
        else:
            ver_c, phys_c = checked(q_c)
            if phys_c.ok:
                qk, q, converged, ver, phys = qc, q_c, conv_c, ver_c, phys_c
                run = {**run_c, "rounds": run["rounds"] + steps,
                       "seconds": run["seconds"] + run_c["seconds"]}
                continued = f", {what} applied in {LOAD_STEPS} steps from rest"
            else:
                continued = (f"; {what} in {LOAD_STEPS} steps from rest ended on an"
                             " equilibrium that fails the checks too")
    verdict = "converged" if converged else "not converged"
    info = R.SolverInfo(f"newton ({run['path']})", f"{verdict} in {run['rounds']} round(s) of"
                        f" {NEWTON_STEPS} steps{continued}", -1, run["seconds"])
    if ver.ok:
        status, msg = Status.SOLVED, "equilibrium found, stable, springs within +-90 deg"
    elif phys.ok:  # (a Newton root at 6e-14 Nm had been not_converged, "motor angle outside
        # its limits", after a load continuation run for nothing)
        status, msg = Status.JOINT_LIMITS, _outside_limits(robot, qm)
    elif phys.ok_but_torque() and not phys.ok_but_pressure():
        from ..pose.solve import torque_message

        status, msg = Status.TORQUE_LIMIT, torque_message(robot, q, f, "the equilibrium")
    elif phys.ok_but_stability():
        status, msg = Status.UNSTABLE, ("the only equilibrium found is unstable (smallest"
                                        f" stiffness eigenvalue"
                                        f" {ver.stiffness_margin_Nm_per_rad:.3g} Nm/rad)")
    else:
        status, msg = Status.NOT_CONVERGED, "; ".join(ver.failures())
    return SimulationResult(
        status=status, message=msg, motor_angles_rad=qm, load_N=f, spring_angles_rad=qk,
        joint_angles_rad=q, ee_position_m=kin.forward_kinematics(q, kin.flexible_dh(robot)),
        rigid_ee_position_m=kin.forward_kinematics(qm, kin.rigid_dh(robot)),
        motor_torques_Nm=statics.motor_load_torques(robot, q, f),
        link_moments_Nm=statics.link_moments(robot, q), verification=ver,
        weight_motor_torques_Nm=statics.weight_motor_torques(robot, q) if robot.weighs
        else None,
        weight_link_moments_Nm=statics.weight_link_moments(robot, q) if robot.weighs
        else None, solver=info)
