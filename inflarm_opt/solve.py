"""Turn the pose formulation into verified answers: seeds, statuses, diagnosis.

Every IPOPT answer is re-checked by :func:`inflarm_opt.verify.verify_pose` (reach, equilibrium,
its stability, wrinkling, bounds) before it is called solved. When no branch verifies, the task
is re-solved with one limit relaxed at a time to say why: the pressure it would need, an unstable
equilibrium (springs too soft), how close the loaded arm gets (unreachable), the joint limits,
or the solver's own failure.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from . import kinematics as kin
from . import results as R
from . import statics
from .errors import TaskError
from .kinematics import wrap_angle
from .link import recommended_pressure_kPa
from .nlp.forward import simulate
from .nlp.pose import DEFAULT_MAX_ITER, P_INDEX, build_pose_nlp
from .nlp.reach import closest_distance_m
from .robot import Robot
from .verify import Verification, verify_pose

#: Two branches are the same answer when their motor angles agree to this (rad, wrapped).
BRANCH_ATOL_RAD = 1e-6
#: A target the loaded arm misses by more than this (at best) is unreachable, m.
UNREACHABLE_UNDER_LOAD_M = 1e-6
#: Upper pressure used to find what an overloaded task would need, kPa.
RELAXED_PRESSURE_KPA = 1e7


@dataclass(frozen=True)
class _Attempt:
    branch: str
    x: np.ndarray
    stats: dict
    verification: Verification
    min_pressure_kPa: float
    wall_s: float


def into_limits(motor_rad, limits):
    """Motor angles shifted by whole turns into their limits where they fit (else nearest)."""
    out = np.array(motor_rad, float)
    if limits is None:
        return out
    for j, (lo, hi) in enumerate(limits):
        cands = out[j] + 2 * math.pi * np.arange(-3, 4)
        gap = np.maximum(lo - cands, 0) + np.maximum(cands - hi, 0)
        out[j] = cands[np.lexsort((np.abs(cands - 0.5 * (lo + hi)), gap))[0]]
    return out


def _seeds(robot: Robot, target, load, initial_guess):
    """(branch name, x0) pairs: each rigid IK branch with one spring-deflection step."""
    lo = robot.pressure_range_kPa[0]
    seeds = []
    if initial_guess is not None:
        g = np.asarray(initial_guess, float).ravel()
        if g.size not in (7, 8) or not np.all(np.isfinite(g)):
            raise TaskError(f"must be 7 joint angles (and optionally a pressure), got {g.size}"
                            " numbers", key="initial_guess")
        x0 = np.append(g, lo) if g.size == 7 else g
        seeds.append(("initial guess", x0))
    k = np.asarray(robot.stiffness_vector)
    for name, qm in kin.rigid_ik(robot, target):
        qm = into_limits(qm, robot.motor_limits_rad)
        q = kin.assemble_joints(qm, np.zeros(4))
        J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
        qk = statics.load_torques(J, load)[list(kin.SPRING_JOINTS)] / k
        seeds.append((name, np.append(kin.assemble_joints(qm, qk), lo)))
    return seeds


def _attempt(nlp, robot, name, x0, target, load, sf, bounds, check_range=True) -> _Attempt:
    t0 = time.perf_counter()
    x, stats, _ = nlp.solve(x0, target, load, sf, bounds)
    wall = time.perf_counter() - t0
    if robot.motor_limits_rad is None:  # same configuration, angles users can read
        x[list(kin.MOTOR_JOINTS)] = wrap_angle(x[list(kin.MOTOR_JOINTS)])
    q = x[:7]
    ver = verify_pose(robot, q, x[P_INDEX], target, load, sf, check_pressure_range=check_range)
    pmin = statics.required_pressure_kPa(robot, statics.link_moments(robot, q), sf)
    return _Attempt(name, x, stats, ver, pmin, wall)


#: Branches whose pressures agree to this are ties, kept in seed order (front branches first):
#: the "over the top" branches mirror the front ones and often need the same pressure.
PRESSURE_TIE_KPA = 1e-7


def _distinct(attempts):
    """Distinct answers, lowest pressure first (ties in seed order)."""
    order = {id(a): i for i, a in enumerate(attempts)}
    out = []
    ranked = sorted(attempts, key=lambda a: (round(a.min_pressure_kPa / PRESSURE_TIE_KPA),
                                             order[id(a)]))
    for a in ranked:
        qm = statics.motor_angles(a.x[:7])
        if all(np.max(np.abs(wrap_angle(qm - statics.motor_angles(b.x[:7])))) > BRANCH_ATOL_RAD
               for b in out):
            out.append(a)
    return out


def _run(nlp, robot, seeds, target, load, sf, pressure_upper=None, check_range=True):
    bounds = nlp.bounds(robot, pressure_upper)
    attempts = [_attempt(nlp, robot, n, x0, target, load, sf, bounds, check_range)
                for n, x0 in seeds]
    return attempts, [a for a in attempts if a.verification.ok]


def solve_pose(robot: Robot, target_m, load_N, safety_factor: float = 1.0, *,
               initial_guess=None, max_iter: int = DEFAULT_MAX_ITER) -> R.PoseResult:
    """Motor angles and minimum safe pressure that put the EE on ``target_m`` under ``load_N``.

    Parameters
    ----------
    robot : Robot
    target_m : (3,) EE target in the base frame, m.
    load_N : (3,) force the environment applies to the EE, N.
    safety_factor : float >= 1; each link must hold ``safety_factor * M <= M_w(p)``.
    initial_guess : (7,) or (8,) optional warm start (joint angles, and pressure in kPa).
        Solved first; when its answer verifies it is returned alone (the branch of the guess,
        no alternatives listed), as a controller re-solving nearby targets wants. Otherwise
        every rigid IK branch is tried as without a guess.
    max_iter : IPOPT's iteration cap per branch solve.

    Returns
    -------
    PoseResult; ``status`` is "solved" only for an answer that passed verification.
    """
    target, load = _vector3(target_m, "target_m"), _vector3(load_N, "load_N")
    if not (math.isfinite(safety_factor) and safety_factor >= 1):
        raise TaskError(f"must be a number >= 1, got {safety_factor!r}", key="safety_factor")
    t_build = time.perf_counter()
    nlp = build_pose_nlp(robot, max_iter)
    build_s = time.perf_counter() - t_build
    dist = float(np.linalg.norm(target))
    seeds = _seeds(robot, target, load, initial_guess)
    if dist > robot.reach_m or not any(n != "initial guess" for n, _ in seeds):
        return _failed(robot, target, load, safety_factor, R.UNREACHABLE,
                       f"target is {dist:.4f} m from the shoulder; the arm reaches"
                       f" {abs(robot.links[0].length_m - robot.links[1].length_m):.4f}"
                       f" to {robot.reach_m:.4f} m", [], build_s)
    if initial_guess is not None:  # warm start: stay on the guess's branch when it verifies
        first, good = _run(nlp, robot, seeds[:1], target, load, safety_factor)
        if good:
            return _solved(robot, target, load, safety_factor, good, first, build_s)
    attempts, good = _run(nlp, robot, seeds, target, load, safety_factor)
    if good:
        return _solved(robot, target, load, safety_factor, _distinct(good), attempts, build_s)
    return _diagnose(nlp, robot, seeds, target, load, safety_factor, attempts, build_s)


def _vector3(v, name):
    a = np.asarray(v, float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise TaskError("must be three finite numbers", key=name)
    return a


def _solver_info(best: _Attempt, attempts, build_s) -> R.SolverInfo:
    return R.SolverInfo(
        name="ipopt",
        return_status=str(best.stats.get("return_status", "unknown")),
        iterations=int(best.stats.get("iter_count", -1)),
        solve_time_s=float(sum(a.wall_s for a in attempts)),
        build_time_s=build_s,
        solves=len(attempts),
    )


def _rigid_comparison(robot, target, load, motor):
    """Rigid IK branch nearest ``motor`` (3,), and the loaded arm's joints at it (7,)."""
    branches = kin.rigid_ik(robot, target)
    if not branches or not np.all(np.isfinite(motor)):
        return np.full(3, np.nan), np.full(7, np.nan)
    qr = min((qm for _, qm in branches),
             key=lambda qm: float(np.max(np.abs(wrap_angle(qm - motor)))))
    qr = motor + wrap_angle(qr - motor)  # the same turn as the answer, to compare them
    _, q, ok = simulate(robot, qr, load)
    return qr, q if ok else np.full(7, np.nan)


def _result(robot, target, load, sf, status, message, best: _Attempt, alternatives,
            attempts, build_s) -> R.PoseResult:
    q, p = best.x[:7], float(best.x[P_INDEX])
    moments = statics.link_moments(robot, q)
    qm = statics.motor_angles(q)
    qr, rigid_q = _rigid_comparison(robot, target, load, qm)
    rigid_ee = kin.forward_kinematics(rigid_q, kin.flexible_dh(robot))
    lo = robot.pressure_range_kPa[0]
    rec = recommended_pressure_kPa(max(best.min_pressure_kPa, lo), robot.tested_pressures_kPa)
    return R.PoseResult(
        status=status, message=message, target_m=target, load_N=load, safety_factor=sf,
        motor_angles_rad=qm, spring_angles_rad=statics.spring_angles(q),
        ee_position_m=kin.forward_kinematics(q, kin.flexible_dh(robot)),
        spring_torques_Nm=statics.spring_torques(robot, q),
        motor_torques_Nm=statics.motor_load_torques(robot, q, load),
        link_moments_Nm=moments, wrinkling_moments_Nm=statics.wrinkling_moments(robot, p),
        min_pressure_kPa=best.min_pressure_kPa, pressure_kPa=p,
        recommended_pressure_kPa=rec if status == R.SOLVED else None,
        rigid_motor_angles_rad=qr, rigid_ee_position_under_load_m=rigid_ee,
        rigid_joint_angles_under_load_rad=rigid_q,
        branch=best.branch,
        alternatives=tuple(R.Alternative(a.branch, statics.motor_angles(a.x[:7]),
                                         a.min_pressure_kPa) for a in alternatives),
        verification=best.verification, solver=_solver_info(best, attempts, build_s),
    )


def _solved(robot, target, load, sf, distinct, attempts, build_s):
    best = distinct[0]
    msg = (f"solved on branch '{best.branch}'; {len(distinct)} distinct branch(es) reach"
           " the target")
    return _result(robot, target, load, sf, R.SOLVED, msg, best, distinct[1:], attempts, build_s)


def _failed(robot, target, load, sf, status, message, attempts, build_s, best=None):
    if best is None:
        nan = np.full(8, np.nan)
        stats = {"return_status": "not run", "iter_count": 0}
        ver = Verification(math.inf, math.inf, math.inf, False, False)
        best = _Attempt("none", nan, stats, ver, math.nan, 0.0)
    res = _result(robot, target, load, sf, status, message, best, [], attempts or [best], build_s)
    return dataclasses.replace(res, recommended_pressure_kPa=None)


def _diagnose(nlp, robot, seeds, target, load, sf, attempts, build_s):
    """No branch verified: find which limit is to blame."""
    hi = robot.pressure_range_kPa[1]
    relaxed, good = _run(nlp, robot, seeds, target, load, sf, RELAXED_PRESSURE_KPA, False)
    tried = attempts + relaxed
    if good:
        best = _distinct(good)[0]
        # report the checks as they stand against the robot's real range
        best = dataclasses.replace(best, verification=verify_pose(
            robot, best.x[:7], best.x[P_INDEX], target, load, sf))
        msg = (f"the load needs {best.min_pressure_kPa:.2f} kPa to keep both links below the"
               f" wrinkling moment; the robot's maximum is {hi:g} kPa")
        return _failed(robot, target, load, sf, R.PRESSURE_EXCEEDED, msg, tried, build_s, best)
    unstable = [a for a in attempts + relaxed
                if not a.verification.stable and a.verification.ok_but_stability()]
    if unstable:
        best = max(unstable, key=lambda a: a.verification.stiffness_margin_Nm_per_rad)
        msg = ("the springs are too soft for this load: every equilibrium found that reaches"
               " the target is unstable (smallest stiffness eigenvalue"
               f" {best.verification.stiffness_margin_Nm_per_rad:.3g} Nm/rad)")
        return _failed(robot, target, load, sf, R.UNSTABLE, msg, tried, build_s, best)
    dist, _ = closest_distance_m(robot, target, load, [x0 for _, x0 in seeds])
    if dist > UNREACHABLE_UNDER_LOAD_M:
        msg = (f"the loaded arm gets no closer than {dist:.4g} m to the target (it is"
               f" {np.linalg.norm(target):.4f} m from the shoulder; the unloaded arm reaches"
               f" {robot.reach_m:.4f} m)")
        return _failed(robot, target, load, sf, R.UNREACHABLE, msg, tried, build_s)
    if robot.motor_limits_rad is not None:
        free = dataclasses.replace(robot, motor_limits_rad=None)
        _, good = _run(nlp, free, seeds, target, load, sf, RELAXED_PRESSURE_KPA, False)
        if good:
            best = _distinct(good)[0]
            qm = np.degrees(statics.motor_angles(best.x[:7]))
            msg = ("the motor limits exclude every solution; without them the nearest needs"
                   f" motor angles {np.array2string(qm, precision=2)} deg")
            return _failed(robot, target, load, sf, R.JOINT_LIMITS, msg, tried, build_s, best)
    best = min(attempts, key=lambda a: max(a.verification.position_error_m,
                                           a.verification.equilibrium_residual_Nm))
    v = best.verification
    msg = (f"IPOPT did not converge ({best.stats.get('return_status')}); best residuals:"
           f" position {v.position_error_m:.3g} m, equilibrium {v.equilibrium_residual_Nm:.3g} Nm")
    return _failed(robot, target, load, sf, R.NOT_CONVERGED, msg, tried, build_s, best)
