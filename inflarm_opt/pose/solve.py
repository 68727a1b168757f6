"""Turn the pose formulation into verified answers: seeds, statuses, diagnosis.

Every IPOPT answer is re-checked by :func:`inflarm_opt.core.verify.verify_pose` (reach, equilibrium,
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

from ..core import results as R
from ..core.angles import angle_gap, into_limits, nearest_branch, wrap_angle
from ..core.coupling import below_operating_note, lowest_consistent_pressure, operating_note
from ..core.errors import TaskError, as_count, as_float, as_floats, as_vector3
from ..core.status import Status, diagnose, over_limit_kPa
from ..core.verify import ATOL_BOUND, Verification, verify_pose, verify_poses
from ..forward.problem import equilibrium
from ..model import kinematics as kin
from ..model import statics
from ..model.link import recommended_pressure_kPa
from ..model.robot import SPRING_LIMIT_RAD, Robot, require_robot
from .problem import DEFAULT_MAX_ITER, build_pose_nlp
from .reach import closest_distance_m
from .result import Alternative, PoseResult, RigidComparison
from .search import (
    CONVERGED_RESIDUAL,
    DEFAULT_EXTRA_SEEDS,
    NEWTON_STEPS,
    continue_many,
    newton,
    search,
    search_many,
)

#: Two branches are the same answer when their motor angles agree to this (rad, wrapped).
BRANCH_ATOL_RAD = 1e-6
#: ... and when they agree to this (rad) at the same pressure (to 1 Pa + 1e-6 of it): at a
#: singularity (the stretched arm) Newton's 1e-10 residual leaves a root 1e-5-1e-3 rad wide
#: (16 "distinct" equilibria of the arm at full reach had been listed, two being real).
SINGULAR_BRANCH_RAD = 1e-3
SAME_PRESSURE_KPA, SAME_PRESSURE_RTOL = 1e-3, 1e-6
#: A target the loaded arm misses by more than this (at best) is unreachable, m.
UNREACHABLE_UNDER_LOAD_M = 1e-6
#: Upper pressure used to find what an overloaded task would need, kPa.
RELAXED_PRESSURE_KPA = 1e7
#: Bounds of a pose solve's counts: IPOPT iterations (CasADi takes an int; 2**31 printed IPOPT's
#: whole option list) and extra search starts (10**12 had been a 21.8 TiB allocation).
MAX_ITER_BOUND = 100_000
MAX_EXTRA_SEEDS = 100_000


@dataclass(frozen=True)
class _Attempt:
    branch: str
    x: np.ndarray
    stats: dict
    verification: Verification
    min_pressure_kPa: float
    wall_s: float
    structure: object = None
    #: The answer's row of :func:`_pose_numbers` at its pressure, when already computed.
    numbers: dict | None = None

    @property
    def q(self) -> np.ndarray:
        return self.x[: self.structure.n_joints]

    @property
    def pressure_kPa(self) -> float:
        return float(self.x[self.structure.n_joints])

    @property
    def motor(self) -> np.ndarray:
        return statics.motor_angles(self.q, self.structure)


def below_floor(robot: Robot, target) -> bool:
    """Whether a target lies below the robot's floor (never, without one)."""
    return robot.floor_z_m is not None and float(target[2]) < robot.floor_z_m


def _guess_seed(robot: Robot, initial_guess):
    """[("initial guess", x0)] from a user's guess (joint angles, optionally a pressure)."""
    if initial_guess is None:
        return []
    st, lo = robot.structure, robot.pressure_range_kPa[0]
    g = as_floats(initial_guess, "initial_guess").ravel()
    if g.size not in (st.n_joints, st.n_joints + 1):
        raise TaskError(f"must be {st.n_joints} joint angles (and optionally a pressure),"
                        f" got {g.size} numbers", key="initial_guess")
    return [("initial guess", np.append(g, lo) if g.size == st.n_joints else g)]


def _branch_seeds(robot: Robot, target, load):
    """(branch name, x0) pairs: each rigid IK branch with one spring fixed-point step."""
    st, lo = robot.structure, robot.pressure_range_kPa[0]
    seeds = []
    for name, qm in kin.rigid_ik(robot, target):
        q = st.assemble(into_limits(qm, robot.motor_limits_rad), np.zeros(st.n_springs))
        qk = statics.spring_step(robot, q, load)
        seeds.append((name, np.append(st.assemble(statics.motor_angles(q, st), qk), lo)))
    return seeds


def _attempt(nlp, robot, name, x0, target, load, sf, bounds, check_range=True) -> _Attempt:
    t0 = time.perf_counter()
    x, stats, _ = nlp.solve_pose(x0, robot, target, load, sf, bounds)
    wall = time.perf_counter() - t0
    q, p = nlp.split(x)
    if robot.motor_limits_rad is None:  # same configuration, angles users can read
        m = list(robot.structure.motor_joints)
        q[m] = wrap_angle(q[m])
        x = nlp.pack(q, p)
    ver = verify_pose(robot, q, p, target, load, sf, check_pressure_range=check_range)
    pmin = statics.required_pressure_kPa(robot, statics.link_moments(robot, q), sf)
    return _Attempt(name, x, stats, ver, pmin, wall, robot.structure)


#: Branches whose pressures agree to this are ties, kept in seed order (front branches first):
#: the "over the top" branches mirror the front ones and often need the same pressure.
PRESSURE_TIE_KPA = 1e-7


def _distinct(attempts):
    """Distinct answers, lowest pressure first (ties in seed order)."""
    order = {id(a): i for i, a in enumerate(attempts)}
    out = []
    ranked = sorted(attempts, key=lambda a: (round(a.min_pressure_kPa / PRESSURE_TIE_KPA),
                                             order[id(a)]))
    def same(a, b):
        gap = angle_gap(a.motor, b.motor)
        return gap <= BRANCH_ATOL_RAD or (  # near a singularity (the arm at full reach) one
            gap <= SINGULAR_BRANCH_RAD and  # root converges to 1e-5-1e-3 rad apart from
            abs(a.min_pressure_kPa - b.min_pressure_kPa)  # different starts
            <= SAME_PRESSURE_KPA + SAME_PRESSURE_RTOL * abs(b.min_pressure_kPa))

    for a in ranked:
        if not any(same(a, b) for b in out):
            out.append(a)
    return out


def _run(nlp, robot, seeds, target, load, sf, pressure_upper=None, check_range=True):
    bounds = nlp.pose_bounds(robot, pressure_upper)
    attempts = [_attempt(nlp, robot, n, x0, target, load, sf, bounds, check_range)
                for n, x0 in seeds]
    return attempts, [a for a in attempts if a.verification.ok]


#: How solve_pose may answer: "auto" (the square system by Newton, IPOPT only where that does
#: not verify) or "nlp" (every answer from the pose NLP, IPOPT: the reference path).
METHODS = ("auto", "nlp")


def solve_pose(robot: Robot, target_m, load_N, safety_factor: float = 1.0, *,
               initial_guess=None, max_iter: int = DEFAULT_MAX_ITER,
               extra_seeds: int = DEFAULT_EXTRA_SEEDS, method: str = "auto",
               robust: bool = False) -> PoseResult:
    """Motor angles and minimum safe pressure that put the EE on ``target_m`` under ``load_N``.

    A global search (:mod:`inflarm_opt.pose.search`: Newton on the square system from the
    rigid branches, a load continuation, a yaw sweep, quasi-random seeds and every solution's
    mirror, in a few batched calls) finds the distinct stable equilibria on the target; each
    is re-checked (reach, equilibrium, stability, wrinkling, bounds), the lowest-pressure one
    is polished by the pose NLP (IPOPT) and returned, every other in ``alternatives``. When
    none is admissible, the stable ones found name the limit to blame (each is an answer
    without it); when the search finds no stable one (or ``method="nlp"``), every rigid branch
    seeds an IPOPT solve; when nothing verifies, the status says which limit is to blame,
    after an answer without that limit was found.

    Parameters
    ----------
    robot : Robot
        The arm (geometry, spring stiffness, pressure range, motor limits).
    target_m : (3,) array_like
        End-effector target in the base frame, m.
    load_N : (3,) array_like
        Force the environment applies to the end effector, in the base frame, N.
    safety_factor : float, default 1.0
        Dimensionless, >= 1; each link must hold ``safety_factor * M <= M_w(p)``.
    initial_guess : (7,) or (8,) array_like, optional
        Warm start: the full joint vector q in the order of ``robot.structure`` (motor and
        spring angles interleaved, rad; e.g. ``robot.structure.assemble(motor, spring)``),
        optionally followed by a pressure, kPa. Solved first; when its answer verifies it is
        returned alone (branch ``"initial guess"``, no alternatives), as a controller
        re-solving nearby targets wants. Otherwise every rigid IK branch is tried as without
        a guess.
    max_iter : int, default 200
        IPOPT's iteration cap per branch solve (a count, no unit).
    extra_seeds : int, default 16
        Quasi-random Newton starts of the global search beyond the rigid branches and the
        yaw sweep (a count; 0 keeps only the structured seeds). See
        :mod:`inflarm_opt.pose.search`.
    method : {"auto", "nlp"}, default "auto"
        "auto": the pose is a square system (the pressure does not enter the equilibrium), so
        its answers come from Newton (compiled, :mod:`inflarm_opt.core.compiled`) with the
        minimum pressure in closed form, verified like every answer; IPOPT only runs where
        that does not verify (a motor limit or the pressure range active, no stable root
        found). "nlp": every answer from the pose NLP (IPOPT), the reference path.
        ``solver.name`` says which produced the answer.
    robust : bool, default False
        Also the robust compensation (:mod:`inflarm_opt.uncertainty.robust`: the motor angles
        minimizing the worst EE error over the stiffness box's vertices), in ``robust``;
        needs the robot's ``stiffness_uncertainty``, whose analysis is in ``uncertainty``.

    Returns
    -------
    PoseResult
        ``status`` is "solved" only for an answer that passed verification; then
        ``motor_angles_rad`` (3,) rad, ``min_pressure_kPa`` (the lowest pressure keeping both
        links below M_w, kPa), ``recommended_pressure_kPa`` (the lowest tested pressure that
        covers it, kPa), ``ee_position_m`` (3,) m and the rest of the model's numbers.

    Raises
    ------
    TaskError
        A target or load that is not three finite numbers, a safety factor below 1, or a
        malformed ``initial_guess``.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> task = ia.load_task("problems/paper_pose.yaml")
    >>> r = ia.solve_pose(task.robot, [0.7, 0.4, 0.5], [0, 10, -15])
    >>> print(r.status, r.branch)
    solved shoulder front, elbow up
    >>> r.motor_angles_rad.round(3).tolist(), round(r.min_pressure_kPa, 2)
    ([0.466, 1.291, -1.269], 37.36)
    >>> r.recommended_pressure_kPa, r.ee_position_m.round(3).tolist()
    (40.0, [0.7, 0.4, 0.5])

    A warm start from the previous answer stays on its branch:

    >>> q = task.robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    >>> near = ia.solve_pose(task.robot, [0.71, 0.4, 0.5], [0, 10, -15], initial_guess=q)
    >>> print(near.status, near.branch)
    solved initial guess
    >>> near.motor_angles_rad.round(3).tolist()
    [0.459, 1.277, -1.249]
    """
    require_robot(robot)
    spread = robot.stiffness_uncertainty
    if not isinstance(robust, bool):
        raise TaskError(f"must be true or false, got {robust!r}", key="robust")
    if robust and spread is None:
        raise TaskError("needs the robot's stiffness_uncertainty (the box to be robust to)",
                        key="robust")
    if spread is None:
        return _solve_pose(robot, target_m, load_N, safety_factor, initial_guess=initial_guess,
                           max_iter=max_iter, extra_seeds=extra_seeds, method=method)
    r = _solve_pose(dataclasses.replace(robot, stiffness_uncertainty=None), target_m, load_N,
                    safety_factor, initial_guess=initial_guess, max_iter=max_iter,
                    extra_seeds=extra_seeds, method=method)
    if not r.ok:
        return r
    from ..uncertainty.analysis import analyze_pose

    u = analyze_pose(robot, r.motor_angles_rad, r.spring_angles_rad, r.target_m, r.load_N,
                     r.pressure_kPa, r.safety_factor)
    rc = None
    if robust:
        from ..uncertainty.robust import robust_compensation

        rc = robust_compensation(robot, r.motor_angles_rad, r.spring_angles_rad, r.target_m,
                                 r.load_N, r.pressure_kPa, u)
    return dataclasses.replace(r, uncertainty=u, robust=rc)


def _solve_pose(robot: Robot, target_m, load_N, safety_factor: float = 1.0, *,
                initial_guess=None, max_iter: int = DEFAULT_MAX_ITER,
                extra_seeds: int = DEFAULT_EXTRA_SEEDS, method: str = "auto",
                _inside: bool = False) -> PoseResult:
    """:func:`solve_pose` without the stiffness-uncertainty analysis (``_inside``: a target
    inside the rigid arm's inner radius, tried by the bent arm)."""
    require_robot(robot)
    target, load = as_vector3(target_m, "target_m"), as_vector3(load_N, "load_N")
    safety_factor = as_float(safety_factor, "safety_factor", minimum=1.0)
    max_iter = as_count(max_iter, "max_iter", 1, MAX_ITER_BOUND)
    extra_seeds = as_count(extra_seeds, "extra_seeds", 0, MAX_EXTRA_SEEDS)
    if method not in METHODS:
        raise TaskError(f"must be one of {', '.join(METHODS)}, got {method!r}", key="method")
    if robot.stiffness_varies:  # k(p): the pressure moves the angles
        return _solve_with_table(robot, target, load, safety_factor, initial_guess=initial_guess,
                                 max_iter=max_iter, extra_seeds=extra_seeds, method=method)
    nlp = _LazyNLP(robot, max_iter)  # built only when IPOPT runs
    dist = math.hypot(*target)
    guess = _guess_seed(robot, initial_guess)
    if not _inside and (dist > robot.reach_m or not kin.rigid_reachable(robot, target)):
        if dist <= robot.reach_m:  # inside the inner radius: a bent arm may still get there
            r = _solve_pose(robot, target, load, safety_factor, initial_guess=initial_guess,
                            max_iter=max_iter, extra_seeds=extra_seeds, method=method,
                            _inside=True)
            if r.ok or r.status in (Status.PRESSURE_EXCEEDED, Status.TORQUE_LIMIT,
                                    Status.JOINT_LIMITS):  # an equilibrium on the target
                return r
        return _failed(robot, target, load, safety_factor, Status.UNREACHABLE,
                       f"target is {dist:.4f} m from the shoulder; the arm reaches"
                       f" {abs(robot.links[0].length_m - robot.links[1].length_m):.4f}"
                       f" to {robot.reach_m:.4f} m", [], nlp.build_s)
    if below_floor(robot, target):
        return _failed(robot, target, load, safety_factor, Status.UNREACHABLE,
                       f"target is {robot.floor_z_m - target[2]:.4g} m below the floor (z ="
                       f" {robot.floor_z_m:g} m)", [], nlp.build_s)
    if guess and method == "auto":  # warm start by Newton: its root when it verifies
        fast = _newton_attempt(robot, guess[0][1], target, load, safety_factor)
        if fast.verification.ok:
            return _solved(robot, target, load, safety_factor, [fast], [fast], nlp.build_s)
    if guess:  # warm start: stay on the guess's branch when it verifies
        first, good = _run(nlp, robot, guess, target, load, safety_factor)
        if good:
            return _solved(robot, target, load, safety_factor, good, first, nlp.build_s)
    t0 = time.perf_counter()
    stable, unstable, n_starts = search(robot, target, load, int(extra_seeds))
    return _after_search(robot, target, load, safety_factor, nlp, guess, method,
                         (stable, unstable, n_starts), t0)


def _coupled_pressure(robot: Robot, q, target, load, sf, limited: bool = True):
    """(p, q): the lowest p >= the range's lower end that covers the requirement of q's branch
    solved at k(p) (:func:`~inflarm_opt.core.coupling.lowest_consistent_pressure`; Newton from
    the nearest pressure's root each time), q that root; None where Newton loses the branch.
    ``limited``: a root outside the motor limits counts as lost too (below the pressure where
    the branch enters them it is no answer); where that loses the branch altogether (it leaves
    them again higher up, between two of the scan's pressures) the branch is coupled without
    them, and the answer's own check says whether its pressure is within them."""
    limits = robot.motor_limits_rad if limited else None

    def required(p, q0):
        at = robot.at_pressure(p)
        q_p, admissible, inside = _branch_root(at, q0, target, load, limits)
        if not (admissible and inside):
            return None, q0
        return float(statics.required_pressure_kPa(at, statics.link_moments(at, q_p), sf)), q_p

    p, q_p = lowest_consistent_pressure(required, robot.pressure_range_kPa[0],
                                        robot.table_pressures_kPa, np.asarray(q, float),
                                        lost_below=True)
    if p is None and limits is not None:
        return _coupled_pressure(robot, q, target, load, sf, limited=False)
    return None if p is None else (p, q_p)


def _branch_root(at: Robot, q0, target, load, limits):
    """(q, admissible, within the limits): Newton on the pose's square system at ``at``'s k
    from ``q0``; admissible: converged, stable, springs within +-90 deg; ``limits`` None:
    always within."""
    st = at.structure
    Q, res = newton(at, np.asarray(q0, float)[None, :], target, load)
    admissible = bool(res[0] <= CONVERGED_RESIDUAL
                      and np.all(np.abs(Q[0, list(st.spring_joints)])
                                 <= SPRING_LIMIT_RAD + ATOL_BOUND)
                      and statics.stability_margin(at, Q, np.asarray(load, float))[0] > 0)
    inside = _within_limits(into_limits(statics.motor_angles(Q[0], st), limits), limits)
    return Q[0], admissible, inside


def _left_limits_below(robot: Robot, q, p: float, target, load) -> bool:
    """Whether this branch (joints ``q``), solved at k(p) by Newton from q, is a stable
    admissible root outside the motor limits: then the limits, not stability, end it below."""
    if robot.motor_limits_rad is None:
        return False
    _, admissible, inside = _branch_root(robot.at_pressure(p), q, target, load,
                                         robot.motor_limits_rad)
    return admissible and not inside


def _within_limits(motor_rad, limits) -> bool:
    return limits is None or all(lo - ATOL_BOUND <= a <= hi + ATOL_BOUND
                                 for a, (lo, hi) in zip(motor_rad, limits))


def first_answered_higher(robot: Robot, solve, answered, status):
    """(result, p): ``solve(p)`` at the lowest of :func:`search_pressures` where its status is
    in ``answered``, or None; ``status``: the one at k(lo). For an unstable arm the stiffest
    pressure is tried first: stiffer springs only add stability, so with no answer there none
    is looked for below it (a task unstable at every k costs one more solve, not one a table
    row). Motor limits are not monotone in k (a limit may bound a motor on the side stiffer
    springs move it to): for joint_limits every pressure is tried, in increasing order."""
    ps = search_pressures(robot)
    if status == Status.UNSTABLE_EQUILIBRIUM:
        stiff = max(ps, key=lambda p: float(np.min(robot.at_pressure(p).params.k)))
        top = solve(stiff)
        if top.status not in answered:
            return None
        ps = [p for p in ps if p < stiff]
    else:
        top, stiff = None, None
    for p in ps:
        r = solve(p)
        if r.status in answered:
            return r, p
    return None if top is None else (top, stiff)


def _coupled_nlp(robot: Robot, q, target, load, sf):
    """(p, q) of the pose NLP with k(p) inside its constraints (:mod:`inflarm_opt.pose.
    coupled`), from q at the range's lower end; None unless IPOPT's answer is an equilibrium
    on the target at its own k(p) (checked in numpy)."""
    from .coupled import build_coupled_nlp, table_arrays

    P = table_arrays(robot)[0]
    nlp = build_coupled_nlp(robot.structure, len(P), robot.stiffness_interpolation)
    lo = robot.pressure_range_kPa[0]
    qs, p, stats = nlp.solve_coupled(np.append(q, lo), robot, target, load, sf)
    ver = verify_pose(robot.at_pressure(p), qs, p, target, load, sf)
    return (p, qs) if ver.ok else None


#: The answer solved at a coupled minimum stays on the coupled branch to this (motor angles,
#: rad); else the branch does not hold there (it left the motor limits) and the next is tried.
SAME_COUPLED_RAD = 1e-3
#: A table robot's minimum pressure this far above its answer's own requirement is set by
#: stability (below it the softer springs leave no stable equilibrium on the branch), kPa.
STABILITY_SET_KPA = 1e-6
#: How far below such a minimum a table robot is solved again to tell whether the motor limits
#: (joint_limits there) or stability set it, kPa.
LIMIT_PROBE_KPA = 0.01


def stability_note(p_min: float, need: float, limited: bool = False) -> str:
    """The message's note for a minimum pressure set by stability (``limited``: or by the
    motor limits, which the softer springs' equilibria leave), not by the wrinkling."""
    if limited:
        return (f" (set by stability or the motor limits: below {p_min:.6g} kPa the softer"
                " springs of the table leave no stable equilibrium on this branch within the"
                f" motor limits; its links need only {need:.4g} kPa there)")
    return (f" (set by stability: below {p_min:.6g} kPa the softer springs of the table leave"
            f" no stable equilibrium on this branch; its links need only {need:.4g} kPa there)")


#: A table robot's statuses at k(lo) that are tried again at :func:`search_pressures`: with k
#: rising with p, the arm may be stable, or its equilibria within the motor limits, only higher.
RETRIED_HIGHER = (Status.UNSTABLE_EQUILIBRIUM, Status.JOINT_LIMITS)


def search_pressures(robot: Robot) -> list:
    """The pressures above the range's lower end at which a table robot's search is tried
    when it finds no answer at k(lo), in increasing order: the table's rows inside the range,
    then its upper end (a table whose k rises with p can leave the arm unstable at low
    pressure; the coupling then looks for the lowest consistent pressure below as well)."""
    lo, hi = robot.pressure_range_kPa
    return sorted({float(p) for p in robot.table_pressures_kPa if lo < p < hi} | {float(hi)})


def _solve_with_table(robot: Robot, target, load, sf, **kw) -> PoseResult:
    """:func:`solve_pose` for a robot whose k depends on the pressure.

    The global search runs at k of the range's lower end; every branch it finds then gets its
    coupled minimum pressure (:func:`_coupled_pressure`: the moments at k(p) need p itself;
    with ``method="nlp"``, :func:`_coupled_nlp`: the pose NLP with k(p) in its constraints),
    the lowest one wins and is solved (and verified) at k(p_min); the motor angles reported are
    the ones for the operating pressure (:meth:`Robot.operating_pressure`), solved and verified
    at k(p_op), with the minimum pressure's own angles beside them.
    """
    lo = robot.pressure_range_kPa[0]
    answered = (Status.SOLVED, Status.PRESSURE_EXCEEDED, Status.TORQUE_LIMIT)
    first = solve_pose(robot.at_pressure(lo), target, load, sf, **kw)
    st = robot.structure
    p_s = lo  # where the search found the branches: lo, else the first table pressure above
    if first.status in RETRIED_HIGHER:  # k rising with p: stable, or within the limits, higher?
        got = first_answered_higher(
            robot, lambda p: solve_pose(robot.at_pressure(p), target, load, sf, **kw), answered,
            first.status)
        if got is not None:
            first, p_s = got
    if first.status not in answered:
        return first
    at_lo, at_s = robot.at_pressure(lo), robot.at_pressure(p_s)
    starts = [(first.branch, st.assemble(first.motor_angles_rad, first.spring_angles_rad))]
    for a in first.alternatives:
        starts.append((a.branch, equilibrium(at_s, a.motor_angles_rad, load)[1]))
    coupled = []
    via_nlp = kw.get("method") == "nlp"
    for name, q0 in starts:
        got = _coupled_nlp(robot, q0, target, load, sf) if via_nlp else None
        if got is None:  # (IPOPT's coupled answer did not verify: Newton's coupling, as auto)
            got = _coupled_pressure(robot, q0, target, load, sf)
        if got is not None:
            p, q = got
            if p <= lo:  # covered at the range's lower end: its own requirement there, which
                # may be below the range, as a constant k's minimum is (k taken at lo)
                p = float(statics.required_pressure_kPa(at_lo, statics.link_moments(at_lo, q),
                                                        sf))
            coupled.append((p, name, q))
    if not coupled:  # ``first`` holds at k(p_s) only: not an answer of this robot
        return dataclasses.replace(first, status=Status.NOT_CONVERGED, message=(
            f"no branch found a pressure that covers its own moments at k(p) (the table's"
            f" stiffness); the angles are the answer at k({p_s:g} kPa) only"),
            recommended_pressure_kPa=None)
    # lowest pressure first; ties (a mirror branch needs the same) in the search's order
    coupled = [c for _, c in sorted(enumerate(coupled), key=lambda ic: (
        round(ic[1][0] / PRESSURE_TIE_KPA), ic[0]))]
    at_min, first_try = None, None
    for i, (p_min, name, q_min) in enumerate(coupled):  # the lowest that holds on its branch
        p_k = max(p_min, lo)  # where k is taken (and the answer checked): within the range
        got = solve_pose(robot.at_pressure(p_k), target, load, sf, initial_guess=q_min,
                         extra_seeds=kw.get("extra_seeds", DEFAULT_EXTRA_SEEDS),
                         method=kw.get("method", "auto"))
        q_got = st.assemble(got.motor_angles_rad, got.spring_angles_rad) if got.ok else None
        if got.ok and angle_gap(got.motor_angles_rad, statics.motor_angles(q_min, st)) <= \
                SAME_COUPLED_RAD and verify_pose(robot.at_pressure(p_k), q_got, p_k, target,
                                                 load, sf).ok:
            at_min, coupled = got, coupled[i:]  # (the ones before do not hold: not listed)
            break
        # (a branch coupled without the motor limits may hold at that pressure only
        # outside them: the solve leaves it; the next branch's minimum is the answer)
        first_try = first_try or got
    if at_min is None:
        if not first_try.ok:
            return first_try
        return dataclasses.replace(first, status=Status.NOT_CONVERGED, message=(
            "no branch holds at the pressure that covers its own moments at k(p) (the"
            f" table's stiffness) within the motor limits; the angles are the answer at"
            f" k({p_s:g} kPa) only"), recommended_pressure_kPa=None)
    p_op = max(robot.operating_pressure(p_min), p_k)
    q_at_min = st.assemble(at_min.motor_angles_rad, at_min.spring_angles_rad)
    op = at_min if p_op == p_k else solve_pose(
        robot.at_pressure(p_op), target, load, sf, initial_guess=q_at_min,
        method=kw.get("method", "auto"))
    if not op.ok:
        return op
    note, branch = operating_note(robot, p_min), name
    at_k = robot.at_pressure(p_k)
    need = float(statics.required_pressure_kPa(at_k, statics.link_moments(at_k, q_at_min), sf))
    if p_min > max(need, lo) + STABILITY_SET_KPA:
        note += stability_note(p_min, need, _left_limits_below(
            robot, q_at_min, max(lo, p_min - LIMIT_PROBE_KPA), target, load))
    if op is not at_min:  # the answer at k(p_op) must hold at p_op itself: the requirement
        # need not be monotone in k, so a branch covered at p_min may not be at p_op
        held, other = _held_at(robot.at_pressure(p_op), op, target, load, sf, p_op,
                               kw.get("method", "auto"))
        if held is None:
            note = (f" (at the operating pressure {p_op:g} kPa no equilibrium on the target"
                    " found keeps the links within M_w at its k: the requirement is not"
                    f" monotone in k; the angles are for the minimum pressure, at {p_k:.6g}"
                    " kPa)")
            op, p_op = at_min, p_k
        elif other is not None:
            op, branch = held, other
            note += (" (the minimum pressure's equilibrium does not hold at the operating"
                     f" pressure: the angles there are another stable one's, branch '{other}')")
    others = tuple(Alternative(n, statics.motor_angles(q, st), p, statics.spring_angles(q, st))
                   for p, n, q in coupled[1:])
    k_min = robot.at_pressure(p_k).params.k
    k_op = robot.at_pressure(p_op).params.k
    msg = (f"solved on branch '{name}': the minimum pressure {p_min:.4g} kPa at its own"
           f" stiffness (k = {np.array2string(k_min, precision=2)} Nm/rad); motor angles for the"
           f" operating pressure {p_op:g} kPa (k = {np.array2string(k_op, precision=2)} Nm/rad)"
           + note)
    rec = recommended_pressure_kPa(p_k, robot.tested_pressures_kPa)
    at_op = robot.at_pressure(p_op)
    q_op = st.assemble(op.motor_angles_rad, op.spring_angles_rad)
    return dataclasses.replace(
        op, message=msg, branch=branch, min_pressure_kPa=p_min, recommended_pressure_kPa=rec,
        pressure_kPa=p_op, verification=verify_pose(at_op, q_op, p_op, target, load, sf),
        wrinkling_moments_Nm=statics.wrinkling_moments(at_op, p_op),
        alternatives=others, operating_pressure_kPa=p_op,
        min_pressure_motor_angles_rad=at_min.motor_angles_rad,
        min_pressure_spring_angles_rad=at_min.spring_angles_rad,
        min_pressure_verification=verify_pose(robot.at_pressure(p_k), q_at_min, p_k, target,
                                              load, sf))


def _held_at(at: Robot, r: PoseResult, target, load, sf, p: float, method: str):
    """(answer, branch): ``r`` (a pose answer at ``at``'s constant k) and None when it holds at
    the pressure ``p`` (its checks at p pass), else the lowest-pressure branch of the whole
    search at that k that does, re-solved there, and its name; (None, None) when none does."""
    st = at.structure

    def holds(x):
        q = st.assemble(x.motor_angles_rad, x.spring_angles_rad)
        return x.ok and verify_pose(at, q, p, target, load, sf).ok

    if holds(r):
        return r, None
    cold = solve_pose(at, target, load, sf, method=method)  # every branch at this k
    if holds(cold):
        return cold, cold.branch
    for a in sorted(cold.alternatives, key=lambda a: a.min_pressure_kPa):
        if not a.min_pressure_kPa <= p:
            break
        _, q0, _ = equilibrium(at, a.motor_angles_rad, load)
        again = solve_pose(at, target, load, sf, initial_guess=q0, method=method)
        if holds(again):
            return again, a.branch
    return None, None


def solve_poses(robot: Robot, targets_m, load_N, safety_factor: float = 1.0, *,
                extra_seeds: int = DEFAULT_EXTRA_SEEDS, previous=None,
                searched_out=None) -> list[PoseResult]:
    """:func:`solve_pose` (cold, ``method="auto"``) for several targets under one load, the
    global searches' Newton calls batched over all of them
    (:func:`~inflarm_opt.pose.search.search_many`): each result is the one
    :func:`solve_pose` gives for its target alone (the timing fields aside).

    ``previous`` (optional, one entry per target): a neighbouring target's search answer
    (stable, unstable) to continue from (:func:`~inflarm_opt.pose.search.continue_many`) instead
    of the full search, which still runs where the continuation breaks (or the entry is None).
    ``searched_out`` (optional list): receives each target's (stable, unstable) search answer,
    None for a target out of the rigid arm's reach.
    """
    require_robot(robot)
    load = as_vector3(load_N, "load_N")
    targets = [as_vector3(t, "targets_m") for t in targets_m]
    safety_factor = as_float(safety_factor, "safety_factor", minimum=1.0)
    out = [None] * len(targets)
    reach = []
    if robot.stiffness_varies:  # each target its own coupled pressure
        if searched_out is not None:
            searched_out[:] = [None] * len(targets)
        return [solve_pose(robot, t, load, safety_factor, extra_seeds=extra_seeds)
                for t in targets]
    for i, t in enumerate(targets):
        if float(np.linalg.norm(t)) > robot.reach_m or not kin.rigid_reachable(robot, t) \
                or below_floor(robot, t):
            out[i] = solve_pose(robot, t, load, safety_factor, extra_seeds=extra_seeds)
        else:
            reach.append(i)
    t0 = time.perf_counter()
    searched = [None] * len(reach)
    if previous is not None:
        cont = [k for k, i in enumerate(reach) if previous[i] is not None]
        got = continue_many(robot, [targets[reach[k]] for k in cont], load,
                            [previous[reach[k]] for k in cont])
        for k, g in zip(cont, got):
            searched[k] = g
    full = [k for k, s in enumerate(searched) if s is None]
    for k, g in zip(full, search_many(robot, [targets[reach[k]] for k in full], load,
                                      int(extra_seeds))):
        searched[k] = g
    found = _candidate_attempts_many(robot, [s[0] for s in searched],
                                     [targets[i] for i in reach], load, safety_factor)
    share = (time.perf_counter() - t0) / max(1, len(reach))
    # the answers found verified: the model's numbers of all their best rows in one batch
    good = [_distinct([a for a in f if a.verification.ok]) for f in found]
    best = [d[0] for d in good if d]
    if best:
        numbers = _pose_numbers(robot, np.array([b.q for b in best]), load,
                                [_clipped_pressure(robot, b) for b in best])
    at = 0
    for i, (stable, unstable, n), f, d in zip(reach, searched, found, good):
        if d:  # as _after_search with these numbers
            row = {k: v[at] for k, v in numbers.items()}
            at += 1
            out[i] = _solved(robot, targets[i], load, safety_factor, d, [d[0]] + f, 0.0, n,
                             share, numbers=row)
            continue
        nlp = _LazyNLP(robot, DEFAULT_MAX_ITER)
        out[i] = _after_search(robot, targets[i], load, safety_factor, nlp, [], "auto",
                               (stable, unstable, n), time.perf_counter() - share, found=f)
    if searched_out is not None:
        searched_out[:] = [None] * len(targets)
        for i, (stable, unstable, _) in zip(reach, searched):
            searched_out[i] = (stable, unstable)
    return out


def searched_holds(robot: Robot, targets_m, loads_N, safety_factor: float = 1.0) -> np.ndarray:
    """(n,) bool: the global search of :func:`solve_pose` under each target's own load (the
    rows of ``loads_N``, (n, 3)) finds an answer that verifies, every check included (the
    robot's pressure range among them), the Newton calls of all targets batched. This is
    ``solve_pose(...).ok`` without IPOPT's fallback and the failure's diagnosis, which cost
    about 90 ms a failing pose (a payload map's 1 % check, where it mostly fails). A robot
    whose k varies with the pressure takes :func:`solve_pose` itself."""
    targets = [np.asarray(t, float) for t in targets_m]
    loads = np.asarray(loads_N, float).reshape(len(targets), 3)
    out = np.zeros(len(targets), bool)
    if robot.stiffness_varies:
        return np.array([solve_pose(robot, t, f, safety_factor).ok
                         for t, f in zip(targets, loads)], bool)
    reach = [i for i, t in enumerate(targets) if float(np.linalg.norm(t)) <= robot.reach_m
             and kin.rigid_reachable(robot, t) and not below_floor(robot, t)]
    if not reach:
        return out
    searched = search_many(robot, [targets[i] for i in reach], loads[reach])
    found = _candidate_attempts_many(robot, [s[0] for s in searched],
                                     [targets[i] for i in reach], loads[reach], safety_factor)
    out[reach] = [any(a.verification.ok for a in f) for f in found]
    return out


def stable_branches(robot: Robot, target, load, safety_factor: float = 1.0,
                    extra_seeds: int = DEFAULT_EXTRA_SEEDS) -> list:
    """[(motor angles, minimum pressure)] of every distinct stable equilibrium the global
    search finds on the target that passes every check but the pressure range's top, lowest
    pressure first: the pose's answer and alternatives, and the branches that need more than
    the robot's maximum (which a pose does not list; a trajectory that finds no path from the
    pose's branches tries them: along one, the path may be what names its failure)."""
    stable, _, _ = search(robot, np.asarray(target, float), np.asarray(load, float),
                          int(extra_seeds))
    found = _candidate_attempts(robot, stable, target, load, safety_factor)
    return [(a.motor, a.min_pressure_kPa)
            for a in _distinct([a for a in found if a.verification.ok_but_pressure()])]


def _after_search(robot, target, load, safety_factor, nlp, guess, method, searched, t0,
                  found=None):
    """The rest of :func:`solve_pose` once the global search has run (``searched`` = its
    (stable, unstable, n_starts); ``t0`` when it started; ``found``: the stable candidates'
    attempts, when already checked)."""
    stable, unstable, n_starts = searched
    if found is None:
        found = _candidate_attempts(robot, stable, target, load, safety_factor)
    search_s = time.perf_counter() - t0
    good = [a for a in found if a.verification.ok]
    if good:
        distinct = _distinct(good)
        best = distinct[0] if method == "auto" else \
            _polish(nlp, robot, distinct[0], target, load, safety_factor)
        return _solved(robot, target, load, safety_factor, [best] + distinct[1:],
                       [best] + found, nlp.build_s, n_starts, search_s)
    searched = found + _candidate_attempts(robot, unstable, target, load, safety_factor)
    named = None
    if found and method == "auto":  # stable equilibria on the target, none admissible: the
        # limit to blame is named from them (each is an answer without that limit), with no
        # IPOPT solves (each rigid branch's solve and its relaxed re-solve, 0.5-2 s in all,
        # would find the same equilibria: the search is the global answer when it solves)
        named = _named_failure(robot, target, load, safety_factor, searched, [], [],
                               nlp.build_s, (n_starts, search_s))
        if named is not None and named.status != Status.JOINT_LIMITS:
            return named
        # joint_limits: IPOPT holds the limits as bounds, and from the rigid branches it finds
        # equilibria within them that the unbounded search can miss (1 in 150-400 random soft
        # arms with off-centre limits had been called joint_limits while solvable); when none
        # verifies, the search's naming stands (no relaxed re-solves)
    seeds = guess + _branch_seeds(robot, target, load)
    attempts, good = _run(nlp, robot, seeds, target, load, safety_factor)
    if good:
        return _solved(robot, target, load, safety_factor, _distinct(good), attempts, nlp.build_s)
    if named is not None:
        return dataclasses.replace(named, solver=dataclasses.replace(
            named.solver, name=named.solver.name + " + ipopt",
            solves=named.solver.solves + len(attempts)))
    return _diagnose(nlp, robot, seeds, target, load, safety_factor, attempts, nlp.build_s,
                     searched)


class _LazyNLP:
    """The pose NLP, built on first use (a warm or searched answer by Newton never needs it:
    the build is about 20 ms in a fresh process); ``build_s`` is the time it took, 0 if not
    built."""

    def __init__(self, robot, max_iter):
        self._robot, self._max_iter, self._nlp, self.build_s = robot, max_iter, None, 0.0

    def __getattr__(self, name):
        if self._nlp is None:
            t0 = time.perf_counter()
            self._nlp = build_pose_nlp(self._robot, self._max_iter)
            self.build_s = time.perf_counter() - t0
        return getattr(self._nlp, name)


NEWTON_STATUS = "newton"


def _newton_attempt(robot, x0, target, load, sf) -> _Attempt:
    """Newton on the square system from a warm start (its joint angles), the pressure in
    closed form (the range's lower end at least), verified."""
    from .search import newton

    st = robot.structure
    t0 = time.perf_counter()
    steps = np.zeros(1, int)
    Q, res = newton(robot, np.asarray(x0, float)[None, : st.n_joints], target, load, steps)
    q = Q[0]
    m = list(st.motor_joints)
    q[m] = into_limits(wrap_angle(q[m]), robot.motor_limits_rad)
    # the model's numbers at q once, in numpy: the pressure, the checks and the result's
    Qr = q[None]
    J, moments = statics.jacobian(robot, Qr), statics.link_moments(robot, Qr)
    pmin = float(statics.required_pressure_kPa(robot, moments[0], sf))
    p = max(pmin, robot.pressure_range_kPa[0])
    pc = _clipped(robot, p)
    out = {}
    ver = verify_pose(robot, q, p, target, load, sf, jacobian=J, moments=moments, out=out)
    stats = {"return_status": NEWTON_STATUS, "iter_count": int(steps[0])}  # Newton steps
    numbers = _pose_numbers(robot, Qr, load, [pc], out) if p == pc else None
    return _Attempt("initial guess", np.append(q, p), stats, ver, pmin, time.perf_counter() - t0,
                    st, numbers and {k: v[0] for k, v in numbers.items()})


def _candidate_attempts(robot, cands, target, load, sf) -> list[_Attempt]:
    """Search candidates as attempts: each one's minimum pressure (not clipped to the range)
    and its verification at the pressure it would run at (the range's lower end at least),
    all checked in one batched call."""
    return _candidate_attempts_many(robot, [cands], [target], load, sf)[0]


def _candidate_attempts_many(robot, cands_per_target, targets, load, sf):
    """:func:`_candidate_attempts` of several targets' candidates, checked in one call
    (``load``: one (3,) for all, or one row per target)."""
    st = robot.structure
    loads = np.broadcast_to(np.asarray(load, float), (len(targets), 3))
    rows = [(c, t, f) for cands, t, f in zip(cands_per_target, targets, loads) for c in cands]
    if not rows:
        return [[] for _ in cands_per_target]
    Q = np.array([c.q for c, _, _ in rows])
    T = np.array([t for _, t, _ in rows], float)
    pmin = np.atleast_1d(statics.required_pressure_kPa(robot, statics.link_moments(robot, Q), sf))
    p = np.maximum(pmin, robot.pressure_range_kPa[0])
    vers = verify_poses(robot, Q, p, T, np.array([f for _, _, f in rows]), sf)
    stats = {"return_status": SEARCH_STATUS, "iter_count": NEWTON_STEPS}  # a round at least
    flat = [_Attempt(c.label, np.append(c.q, pi), stats, v, float(pm), 0.0, st)
            for (c, _, _), pi, v, pm in zip(rows, p, vers, pmin)]
    out, at = [], 0
    for cands in cands_per_target:
        out.append(flat[at:at + len(cands)])
        at += len(cands)
    return out


def _polish(nlp, robot, best: _Attempt, target, load, sf) -> _Attempt:
    """The pose NLP started on the search's best answer: its IPOPT answer when it verifies on
    the same configuration, else the search's own (already verified)."""
    bounds = nlp.pose_bounds(robot)
    a = _attempt(nlp, robot, best.branch, best.x, target, load, sf, bounds)
    if a.stats.get("success") and a.verification.ok and \
            angle_gap(a.motor, best.motor) <= BRANCH_ATOL_RAD:
        return dataclasses.replace(a, min_pressure_kPa=best.min_pressure_kPa)
    return best


MOTOR_NAMES = ("yaw", "shoulder", "elbow")


def torque_message(robot, q, load, what: str) -> str:
    """"the motors cannot hold the load: <what> needs 12.3 Nm at the shoulder motor (limit
    10 Nm)": the motor furthest over its limit at joints ``q``."""
    tau = np.abs(statics.motor_load_torques(robot, np.asarray(q, float), load))
    lim = np.asarray(robot.motor_torque_limits_Nm)
    i = int(np.argmax(tau - lim))
    return (f"the motors cannot hold the load: {what} needs {tau[i]:.4g} Nm at the"
            f" {MOTOR_NAMES[i]} motor (limit {lim[i]:g} Nm, motor_torque_limits_Nm)")


SEARCH_STATUS = "newton (global search)"


def _solver_info(best: _Attempt, attempts, build_s, search=None, robot=None) -> R.SolverInfo:
    """The report on the answer: which path produced it (Newton, compiled or in-process;
    IPOPT), the solves and the time (with a global search's: ``search`` = (Newton starts,
    seconds))."""
    from .search import newton_path

    starts, search_s = search if search is not None else (0, 0.0)
    ipopt = [a for a in attempts  # the solves with their own wall time (IPOPT, warm Newton)
             if a.stats.get("return_status") not in (SEARCH_STATUS, "not run")]
    by_newton = best.stats.get("return_status") in (SEARCH_STATUS, NEWTON_STATUS)
    path = f" ({newton_path(robot.structure)})" if robot is not None and (
        by_newton or search is not None) else ""
    if best.stats.get("return_status") == NEWTON_STATUS:
        name = f"newton{path}"
    elif search is not None:
        name = f"newton search{path}" + ("" if by_newton else " + ipopt")
    elif by_newton:  # a failure reported from the search's roots (e.g. only unstable ones)
        name = f"newton search{path}"
    elif best.stats.get("return_status") == "not run" and not ipopt:
        name = "none"  # refused before any solve (out of reach, below the floor)
    else:
        name = "ipopt"
    return R.SolverInfo(
        name=name,
        return_status=str(best.stats.get("return_status", "unknown")),
        iterations=int(best.stats.get("iter_count", -1)),
        solve_time_s=float(sum(a.wall_s for a in ipopt)) + search_s,
        build_time_s=build_s,
        solves=len(ipopt) + starts,
    )


def _rigid_comparison(robot, target, load, motor):
    """Rigid IK branch nearest ``motor``, and the loaded arm's joints at it (n_joints,)."""
    st = robot.structure
    nan_m, nan_q = np.full(st.n_motors, np.nan), np.full(st.n_joints, np.nan)
    qr = nearest_branch([qm for _, qm in kin.rigid_ik(robot, target)], motor)
    if qr is None:
        return nan_m, nan_q
    _, q, ok = equilibrium(robot, qr, load)
    return qr, q if ok else nan_q


def _pose_numbers(robot, Q, load, P, checked=None) -> dict:
    """The model's numbers of answers Q (N, n) under one load at pressures P (N,), batched:
    what a :class:`PoseResult` shows beside the angles. ``checked``: the numbers the
    verification of Q at P computed (``equilibrium_checks``' ``out``), taken from there."""
    st = robot.structure
    weight = {}
    if robot.weighs:
        weight = {"weight_motor": statics.weight_motor_torques(robot, Q),
                  "weight_moments": statics.weight_link_moments(robot, Q)}
    if checked is not None:
        return {**weight, "ee": checked["ee"], "spring_torques": statics.spring_torques(robot, Q),
                "motor_torques": statics.select(checked["joint_torques"], st.motor_joints),
                "moments": checked["moments"], "wrinkling": checked["wrinkling"]}
    return {**weight, "ee": kin.forward_kinematics(Q, kin.flexible_dh(robot)),
            "spring_torques": statics.spring_torques(robot, Q),
            "motor_torques": statics.motor_load_torques(robot, Q, load),
            "moments": statics.link_moments(robot, Q),
            "wrinkling": np.reshape(statics.wrinkling_moments(robot, np.asarray(P, float)),
                                    (st.n_links, len(Q))).T}


def _clipped_pressure(robot, best: _Attempt) -> float:
    return _clipped(robot, best.pressure_kPa)


def _clipped(robot, p: float) -> float:
    """The pressure an answer runs at: ``p``, into the range when a hair outside it."""
    lo, hi = robot.pressure_range_kPa
    if lo - ATOL_BOUND <= p <= hi + ATOL_BOUND:  # IPOPT may stop a hair outside its bound
        p = min(max(p, lo), hi)
    return p


def _result(robot, target, load, sf, status, message, best: _Attempt, alternatives,
            attempts, build_s, search=None, numbers=None) -> PoseResult:
    """The result of answer ``best``; ``numbers``: its row of :func:`_pose_numbers`, when
    computed in a batch."""
    st = robot.structure
    q = best.q
    p = _clipped_pressure(robot, best)
    if numbers is None:
        numbers = best.numbers
    if numbers is None:
        numbers = {k: v[0] for k, v in _pose_numbers(robot, q[None], load, [p]).items()}
    qm = statics.motor_angles(q, st)

    def rigid():
        qr, rigid_q = _rigid_comparison(robot, target, load, qm)
        return qr, rigid_q, kin.forward_kinematics(rigid_q, kin.flexible_dh(robot))

    lo = robot.pressure_range_kPa[0]
    rec = recommended_pressure_kPa(max(best.min_pressure_kPa, lo), robot.tested_pressures_kPa)
    return PoseResult(
        status=status, message=message, target_m=target, load_N=load, safety_factor=sf,
        motor_angles_rad=qm, spring_angles_rad=statics.spring_angles(q, st),
        ee_position_m=numbers["ee"], spring_torques_Nm=numbers["spring_torques"],
        motor_torques_Nm=numbers["motor_torques"], link_moments_Nm=numbers["moments"],
        wrinkling_moments_Nm=numbers["wrinkling"],
        min_pressure_kPa=best.min_pressure_kPa, pressure_kPa=p,
        recommended_pressure_kPa=rec if status == Status.SOLVED else None,
        rigid=RigidComparison(rigid),
        branch=best.branch,
        alternatives=tuple(Alternative(a.branch, a.motor, a.min_pressure_kPa,
                                       statics.spring_angles(a.q, st))
                           for a in alternatives),
        verification=best.verification,
        solver=_solver_info(best, attempts, build_s, search, robot),
        weight_motor_torques_Nm=numbers.get("weight_motor"),
        weight_link_moments_Nm=numbers.get("weight_moments"), spring_names=st.spring_names,
    )


def _solved(robot, target, load, sf, distinct, attempts, build_s, n_starts=None,
            search_s=0.0, numbers=None):
    best = distinct[0]
    msg = (f"solved on branch '{best.branch}'; {len(distinct)} distinct branch(es) reach"
           " the target")
    search = None
    if n_starts is not None:
        msg = (f"solved on branch '{best.branch}', the lowest pressure of {len(distinct)}"
               f" distinct stable equilibria found on the target ({n_starts} Newton starts)")
        search = (n_starts, search_s)
    msg += below_operating_note(robot, best.min_pressure_kPa)
    return _result(robot, target, load, sf, Status.SOLVED, msg, best, distinct[1:], attempts,
                   build_s, search, numbers)


def _failed(robot, target, load, sf, status, message, attempts, build_s, best=None,
            search=None):
    if best is None:
        nan = np.full(robot.structure.n_joints + 1, np.nan)
        stats = {"return_status": "not run", "iter_count": 0}
        ver = Verification(math.inf, math.inf, math.inf, False, False)
        best = _Attempt("none", nan, stats, ver, math.nan, 0.0, robot.structure)
    res = _result(robot, target, load, sf, status, message, best, [], attempts or [best], build_s,
                  search)
    return dataclasses.replace(res, recommended_pressure_kPa=None)


def _limit_gap_rad(robot: Robot, motor) -> float:
    """How far (rad, the largest over the motors) angles are outside the robot's motor limits,
    each shifted by whole turns nearest to them (0: within)."""
    if robot.motor_limits_rad is None:
        return 0.0
    q = into_limits(motor, robot.motor_limits_rad)
    lo, hi = np.asarray(robot.motor_limits_rad, float).T
    return float(np.max(np.maximum(lo - q, 0) + np.maximum(q - hi, 0)))


def _named_failure(robot, target, load, sf, searched, good, tried, build_s, search=None):
    """The failure confirmed by an equilibrium on the target without one limit, in the order
    of :func:`~inflarm_opt.core.status.diagnose` (None when none is): ``searched`` the global
    search's equilibria (stable and unstable) as attempts, ``good`` the verified answers of
    the solves with the pressure range relaxed, ``tried`` every IPOPT attempt; ``search``:
    the search's (Newton starts, seconds), for the solver report."""
    lo, hi = robot.pressure_range_kPa
    over = [a for a in list(searched) + good
            if a.verification.ok_but_pressure() and a.min_pressure_kPa > hi + ATOL_BOUND]
    if over:  # confirmed: the equilibrium exists, only its pressure is above the range
        best = min(over, key=lambda a: a.min_pressure_kPa)
        best = dataclasses.replace(best, verification=verify_pose(
            robot, best.q, best.pressure_kPa, target, load, sf))
        msg = (f"the load needs {over_limit_kPa(best.min_pressure_kPa, hi)} kPa to keep both"
               " links below the"
               f" wrinkling moment; the robot's maximum is {hi:g} kPa")
        status = diagnose(verified=False, needs_more_pressure=True)
        return _failed(robot, target, load, sf, status, msg, tried, build_s, best, search)
    in_range = [a for a in good if a.min_pressure_kPa <= hi + ATOL_BOUND]
    for a in in_range:  # the relaxed solve found an answer the robot can run after all
        q, p = a.q, max(a.min_pressure_kPa, lo)
        ver = verify_pose(robot, q, p, target, load, sf)
        if ver.ok:
            fixed = dataclasses.replace(a, x=np.append(q, p), verification=ver, numbers=None)
            return _solved(robot, target, load, sf, [fixed], tried, build_s)
    floored = [a for a in list(searched) + list(tried)
               if a.verification.ok_but_floor() and not a.verification.ok_but_pressure()]
    held = [a for a in list(searched) + list(tried)
            if a.verification.ok_but_torque() and not a.verification.ok_but_pressure()]
    if held:  # confirmed: equilibria exist, but a motor cannot hold the load at any of them
        # (torque_limit before unreachable, as diagnose asks; the others through the floor)
        best = min(held, key=lambda a: a.verification.torque_excess_Nm)
        what = "every equilibrium found on the target" + (" above the floor" if floored else "")
        msg = torque_message(robot, best.q, load, what)
        if floored:
            msg += f"; the others pass through the floor (z = {robot.floor_z_m:g} m)"
        status = diagnose(verified=False, needs_more_torque=True)
        return _failed(robot, target, load, sf, status, msg, tried, build_s, best, search)
    if floored:  # confirmed: equilibria exist, but each passes through the floor
        best = max(floored, key=lambda a: a.verification.floor_clearance_m)
        msg = (f"every equilibrium found on the target passes through the floor (z ="
               f" {robot.floor_z_m:g} m), the best by"
               f" {-best.verification.floor_clearance_m:.4g} m")
        return _failed(robot, target, load, sf, diagnose(verified=False, unreachable=True), msg,
                       tried, build_s, best, search)
    stable_found = any(a.verification.stable and a.verification.position_error_m is not None
                       and a.verification.position_error_m <= 1e-9 for a in searched)
    limited = [a for a in searched if a.verification.stable and not  # (torque aside too)
               a.verification.within_motor_limits and dataclasses.replace(
                   a.verification, within_motor_limits=True).ok_but_torque()]
    unstable = [a for a in list(tried) + list(searched)
                if not a.verification.stable and a.verification.ok_but_stability()]
    if unstable and not stable_found:
        best = max(unstable, key=lambda a: a.verification.stiffness_margin_Nm_per_rad)
        msg = ("the springs are too soft for this load: every equilibrium found that reaches"
               " the target is unstable (smallest stiffness eigenvalue"
               f" {best.verification.stiffness_margin_Nm_per_rad:.3g} Nm/rad)")
        status = diagnose(verified=False, unstable_only=True)
        return _failed(robot, target, load, sf, status, msg, tried, build_s, best, search)
    if limited:  # confirmed: stable equilibria exist, none with a whole-turn shift into limits
        held_too = [a for a in limited if dataclasses.replace(
            a.verification, within_motor_limits=True).ok_but_pressure()]
        in_range = [a for a in held_too if dataclasses.replace(
            a.verification, within_motor_limits=True).ok]
        best = min(in_range or held_too or limited,
                   key=lambda a: (_limit_gap_rad(robot, a.motor), a.min_pressure_kPa))
        x = best.x.copy()  # its motor angles by whole turns nearest the limits, as the
        m = list(robot.structure.motor_joints)  # message gives them
        x[m] = into_limits(best.motor, robot.motor_limits_rad)
        best = dataclasses.replace(best, x=x)
        qm = np.degrees(best.motor)
        msg = ("the motor limits exclude every solution; without them the nearest needs"
               f" motor angles {np.array2string(qm, precision=2)} deg"
               f" ({np.degrees(_limit_gap_rad(robot, best.motor)):.3g} deg past the limits)")
        if not held_too:
            msg += (", and every one also needs more motor torque than the limits (by"
                    f" {best.verification.torque_excess_Nm:.3g} Nm at that one)")
        elif not in_range:  # (both limits stop it: the message had offered an answer that
            # needs 71.08 kPa of a robot whose maximum is 66.91)
            msg += (f", and every one also needs more pressure than the maximum"
                    f" ({best.min_pressure_kPa:.2f} kPa at that one, the maximum"
                    f" {robot.pressure_range_kPa[1]:g} kPa)")
        status = diagnose(verified=False, solves_without_limits=True)
        return _failed(robot, target, load, sf, status, msg, tried, build_s, best, search)
    return None


def _diagnose(nlp, robot, seeds, target, load, sf, attempts, build_s, searched=()):
    """No answer verified: find which limit is to blame, each only after an answer without
    that limit was found (:func:`~inflarm_opt.core.status.diagnose` asks them in order).

    ``searched``: the global search's equilibria (stable and unstable) as attempts.
    """
    relaxed, good = _run(nlp, robot, seeds, target, load, sf, RELAXED_PRESSURE_KPA, False)
    tried = attempts + relaxed
    named = _named_failure(robot, target, load, sf, searched, good, tried, build_s)
    if named is not None:
        return named
    dist, _ = closest_distance_m(robot, target, load, [x0 for _, x0 in seeds])
    if dist > UNREACHABLE_UNDER_LOAD_M:
        msg = (f"the loaded arm gets no closer than {dist:.4g} m to the target (it is"
               f" {np.linalg.norm(target):.4f} m from the shoulder; the unloaded arm reaches"
               f" {robot.reach_m:.4f} m)") if math.isfinite(dist) else (
            f"under a load of {np.linalg.norm(load):.4g} N the arm has no equilibrium that"
            " reaches near the target (no least-distance solve converged)")
        status = diagnose(verified=False, unreachable=True)
        return _failed(robot, target, load, sf, status, msg, tried, build_s)
    if robot.motor_limits_rad is not None:
        free = dataclasses.replace(robot, motor_limits_rad=None)
        _, good = _run(nlp, free, seeds, target, load, sf, RELAXED_PRESSURE_KPA, False)
        if good:
            best = _distinct(good)[0]
            qm = np.degrees(best.motor)
            msg = ("the motor limits exclude every solution; without them the nearest needs"
                   f" motor angles {np.array2string(qm, precision=2)} deg")
            status = diagnose(verified=False, solves_without_limits=True)
            return _failed(robot, target, load, sf, status, msg, tried, build_s, best)
    best = min(attempts, key=lambda a: max(a.verification.position_error_m,
                                           a.verification.equilibrium_residual_Nm))
    v = best.verification
    msg = (f"IPOPT did not converge ({best.stats.get('return_status')}); best residuals:"
           f" position {v.position_error_m:.3g} m, equilibrium {v.equilibrium_residual_Nm:.3g} Nm")
    return _failed(robot, target, load, sf, diagnose(verified=False), msg, tried, build_s, best)
