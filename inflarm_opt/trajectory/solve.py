"""Turn the trajectory formulation into verified answers: guess, one solve, checks, statuses.

The initial guess follows one inverse-kinematics branch along the whole path: the pose NLP at
the first sample picks the branch (lowest pressure) and its compensation; every later sample
takes the rigid branch nearest to the previous one plus the first sample's compensation
offset, then :func:`inflarm_opt.trajectory.problem.refine_guess` (spring fixed-point and motor
Newton steps, vectorized). Every sample of the answer is then re-checked by
:func:`inflarm_opt.core.verify.verify_pose` with the shared pressure.

The NLP is solved with the pressure's upper bound left open: the joint angles do not depend on
it (the equalities fix them), so one solve gives either the answer or, for an overloaded path,
the pressure it would need (status ``pressure_exceeded``, never ``solved``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..core import results as R
from ..core.angles import (
    angle_gap,
    follow_branch,
    into_limits,
    nearest_branches,
    unwrap_path,
    wrap_angle,
)
from ..core.coupling import below_operating_note, lowest_consistent_pressure, operating_note
from ..core.errors import TaskError, as_float, as_floats, check_magnitude
from ..core.status import Status, diagnose, over_limit_kPa
from ..core.verify import ATOL_BOUND, ATOL_TORQUE_NM, passed, pose_checks
from ..model import kinematics as kin
from ..model import statics
from ..model.link import recommended_pressure_kPa
from ..model.robot import Robot, require_robot
from ..pose.reach import closest_distance_m
from ..pose.solve import (
    LIMIT_PROBE_KPA,
    RETRIED_HIGHER,
    STABILITY_SET_KPA,
    UNREACHABLE_UNDER_LOAD_M,
    first_answered_higher,
    solve_pose,
    stability_note,
    stable_branches,
    torque_message,
)
from .problem import DEFAULT_SMOOTHNESS, build_trajectory_nlp, evaluate, pack, refine_guess, unpack
from .result import TrajectoryResult, TrajectoryVerification

#: A motor step between neighbours above this many times the median step (and above
#: BRANCH_JUMP_MIN_RAD) is reported as a possible branch jump in the message.
BRANCH_JUMP_FACTOR = 20.0
BRANCH_JUMP_MIN_RAD = 0.2
#: Rounds of (two spring fixed-point steps, one motor Newton step) in the initial guess.
GUESS_ROUNDS = 2


# ---------------------------------------------------------------------------- the guess


def _rigid_branches(robot, targets, start):
    """Rigid IK motor angles (N, 3) along one branch: each sample the branch nearest to the
    previous one, unwrapped so that the angles are continuous (a target on the yaw axis keeps
    the previous sample's yaw). None where unreachable."""
    branches, ok = kin.rigid_ik_branches(robot, targets)
    if not ok.all():
        return None
    return follow_branch(branches, start, free_first=kin.on_yaw_axis(targets))


#: A load whose part across the yaw axis is below this fraction of its size (or of 1 N) is
#: along the axis: an arm whose end effector is on the axis may then turn freely about it.
AXIAL_LOAD_RTOL = 1e-12


def _axial(v, rtol=AXIAL_LOAD_RTOL) -> bool:
    """Whether a vector (3,) lies along the yaw axis (its part across is below ``rtol`` of its
    size, or of 1)."""
    v = np.asarray(v, float)
    return math.hypot(v[0], v[1]) <= rtol * max(1.0, float(np.linalg.norm(v)))


def leaving_yaws(robot: Robot, targets, loads, start_motor_rad) -> list:
    """Motor angles at sample 0, once per yaw the path may leave the yaw axis with, when it
    starts on the axis under a load along it (and the weight too): there the sample's yaw is
    free (turning the arm about the axis changes none of its statics; the floor is level),
    and the pose solve's yaw (0) would make the first step a turn of any size. The yaws are
    those of the first off-axis sample's rigid branches (reaching out, and over the top: half
    a turn apart), the one of the branch nearest in the other angles first; each shifted by
    whole turns into the motor limits, and left out where it does not fit. Otherwise
    [``start_motor_rad``]."""
    start = np.array(start_motor_rad, float)
    on = kin.on_yaw_axis(targets)
    if not on[0] or on.all() or not np.all(np.isfinite(start)) or not _axial(loads[0]) or \
            (robot.weighs and not _axial(robot.gravity_m_per_s2)):
        return [start]
    lead = int(np.argmax(~on))
    branches, ok = kin.rigid_ik_branches(robot, np.asarray(targets[lead], float))
    if not ok:
        return [start]
    d = wrap_angle(np.asarray(branches, float) - start)
    out = []
    for j in np.argsort(np.abs(d[:, 1:]).max(axis=1), kind="stable"):
        s = start.copy()
        s[0] = start[0] + d[j, 0]
        if robot.motor_limits_rad is not None:
            s[0] = into_limits(s, robot.motor_limits_rad)[0]
            lo, hi = robot.motor_limits_rad[0]
            if not lo - ATOL_BOUND <= s[0] <= hi + ATOL_BOUND:
                continue
        if all(abs(wrap_angle(s[0] - o[0])) > 1e-9 for o in out):
            out.append(s)
    return out or [start]


def _leaving_starts(robot, targets, loads, starts, branches):
    """``starts`` with each one on the axis once per yaw it may leave with
    (:func:`leaving_yaws`), and ``branches``' kept entries (its first ``len(starts)``, as
    :func:`_branch_starts` fills it) to match, in place."""
    out, kept = [], []
    for i, s in enumerate(starts):
        for m in leaving_yaws(robot, targets, loads, s):
            out.append(m)
            if len(branches) >= len(starts):  # (the joint angles only for the yaw they are)
                same = np.array_equal(m, branches[i][0])
                kept.append((m, branches[i][1], branches[i][2] if same else None))
    if len(branches) >= len(starts):
        branches[:len(starts)] = kept
    return out


def path_guess(robot: Robot, targets, loads, safety_factor=1.0, start_motor_rad=None,
               rounds: int = GUESS_ROUNDS):
    """Decision vector (7N+1,) on one branch, and the pose result of the first sample.

    The branch is the one of ``start_motor_rad`` (compensated motor angles at sample 0), by
    default the pose NLP's lowest-pressure answer at sample 0. ``rounds``: of
    :func:`~inflarm_opt.trajectory.problem.refine_guess` (0: the rigid branch with the
    compensation offset, enough for Newton; IPOPT gets the refined guess).
    """
    first = None
    comp0 = start_motor_rad
    if comp0 is None:
        first = solve_pose(robot, targets[0], loads[0], safety_factor)
        comp0 = first.motor_angles_rad
        comp0 = leaving_yaws(robot, targets, loads, comp0)[0]
    if not np.all(np.isfinite(comp0)):
        comp0 = kin.rigid_ik(robot, targets[0])[0][1]
    comp0 = np.asarray(comp0, float)
    rigid = _rigid_branches(robot, targets, comp0)
    st = robot.structure
    Q = np.zeros((len(targets), st.n_joints))
    Q[:, list(st.motor_joints)] = rigid + (comp0 - rigid[0])
    Q, moments = refine_guess(robot, Q, targets, loads, rounds)
    p0 = statics.required_pressure_kPa(robot, moments.max(axis=0), safety_factor)
    return pack(Q, max(p0, robot.pressure_range_kPa[0])), first


# ---------------------------------------------------------------------------- solving


def _path_arrays(targets_m, loads_N):
    targets = as_floats(targets_m, "targets_m", finite=False)
    if targets.ndim != 2 or targets.shape[1] != 3 or len(targets) < 2:
        raise TaskError(f"must be an (N, 3) array with N >= 2, got shape {targets.shape}",
                        key="targets_m")
    loads = as_floats(loads_N, "loads_N", finite=False)
    if loads.shape == (3,):
        loads = np.tile(loads, (len(targets), 1))
    if loads.shape != targets.shape:
        raise TaskError(f"must be 3 numbers or one row of 3 per sample ({len(targets)}),"
                        f" got shape {loads.shape}", key="loads_N")
    for name, a in (("targets_m", targets), ("loads_N", loads)):
        if not np.all(np.isfinite(a)):
            raise TaskError("must be finite numbers", key=name)
        check_magnitude(a, name)
    return targets, loads


def _whole_turns(robot: Robot, x):
    """Motor angles shifted by whole turns along the path (:func:`~inflarm_opt.core.angles.
    unwrap_path`): unwrapped, or moved towards the middle of the motor limits."""
    st = robot.structure
    Q, p = unpack(x, st)
    m = list(st.motor_joints)
    Q[:, m] = unwrap_path(Q[:, m], robot.motor_limits_rad)
    return pack(Q, p)


#: Branches at sample 0 whose pressures agree to this are mirrors ("over the top" against
#: "in front": the same shape), so only the first is followed, kPa.
MIRROR_TIE_KPA = 1e-7


def _branch_starts(robot, targets, loads, sf, branches=None):
    """Compensated motor angles at sample 0 of each distinct branch, lowest pressure first;
    ``branches`` (a list) receives every stable branch there as (motor angles, minimum
    pressure at sample 0, joint angles): the returned ones first, in their order, then the
    mirrors left out."""
    first = solve_pose(robot, targets[0], loads[0], sf)
    if first.status == Status.PRESSURE_EXCEEDED:  # sample 0 alone needs more than the maximum:
        # every branch there, as without the maximum (its cheapest alone had been followed,
        # and a path needing 56.59 kPa reported where another branch's needs 52.11)
        lo = robot.pressure_range_kPa[0]
        wide = solve_pose(robot.with_pressures(pressure_range_kPa=(
            lo, CONTINUATION_PRESSURE_KPA)), targets[0], loads[0], sf)
        first = wide if wide.ok else first
    st = robot.structure
    starts, seen = [first.motor_angles_rad], [first.min_pressure_kPa]
    joints = [st.assemble(first.motor_angles_rad, first.spring_angles_rad)]
    if not first.ok:
        return starts
    for a in first.alternatives:
        q = st.assemble(a.motor_angles_rad, a.spring_angles_rad)
        mirror = any(abs(a.min_pressure_kPa - p) <= MIRROR_TIE_KPA * max(1.0, p) for p in seen)
        if mirror and robot.motor_limits_rad is None:
            if branches is not None:
                branches.append((a.motor_angles_rad, a.min_pressure_kPa, q))
            continue
        starts.append(a.motor_angles_rad)
        seen.append(a.min_pressure_kPa)
        joints.append(q)
    if branches is not None:  # the kept branches first (the cheaper-branch retry pairs them)
        branches[:0] = list(zip(starts, seen, joints))
    return starts


#: Two paths whose motor angles differ by no more than this anywhere are the same, rad.
SAME_PATH_RAD = 1e-6
#: Two paths found at different k whose motor angles differ by no more than this anywhere are
#: on the same branch, rad (a k(p) table's stiffness moves a branch's angles a little).
SAME_BRANCH_RAD = 0.1

#: A path whose pressure exceeds a branch's own at sample 0 by more than this (relative) is
#: retried from that branch (and its mirror) continued sample by sample.
CHEAPER_BRANCH_RTOL = 1e-3


#: Upper pressure of the continuation's pose solves, kPa (the path's pressure is the NLP's).
CONTINUATION_PRESSURE_KPA = 1e7


def continued_guess(robot, targets, loads, sf, start_motor_rad):
    """Joint angles (N, n) continued sample by sample from ``start_motor_rad`` at sample 0
    (motor angles, the springs undeflected; or every joint angle): each sample's pose
    warm-started from the previous answer (it stays on that branch when it verifies).
    Returns (decision vector or None, the sample where the branch was lost or -1).
    """
    st = robot.structure
    lo = robot.pressure_range_kPa[0]
    wide = robot.with_pressures(pressure_range_kPa=(lo, CONTINUATION_PRESSURE_KPA))
    start = np.asarray(start_motor_rad, float)
    q = start if start.shape == (st.n_joints,) else st.assemble(start, np.zeros(st.n_springs))
    Q = []
    for i, (t, f) in enumerate(zip(targets, loads)):
        r = solve_pose(wide, t, f, sf, initial_guess=q)
        if not (r.ok and r.branch == "initial guess"):
            return None, i
        q = st.assemble(r.motor_angles_rad, r.spring_angles_rad)
        Q.append(q)
    Q = np.array(Q)
    pmin = statics.required_pressure_kPa(robot, statics.link_moments(robot, Q).max(axis=0), sf)
    return _whole_turns(robot, pack(Q, max(pmin, lo))), -1


def _guesses(robot, targets, loads, sf, initial_guess, starts, rounds=GUESS_ROUNDS):
    """Initial decision vectors: the user's, or one per distinct branch at sample 0
    (``starts``, from :func:`_branch_starts`)."""
    if initial_guess is None:
        return [_whole_turns(robot, path_guess(robot, targets, loads, sf, start, rounds)[0])
                for start in starts]
    return [_guess(robot, targets, loads, sf, initial_guess)]


def _guess(robot, targets, loads, sf, initial_guess):
    g, n = as_floats(initial_guess, "initial_guess").ravel(), len(targets)
    nj = robot.structure.n_joints
    if g.size not in (nj * n, nj * n + 1):
        raise TaskError(f"must be (N, {nj}) joint angles or a ({nj}N+1,) vector for N = {n},"
                        f" got {g.size} numbers", key="initial_guess")
    Q = g[: nj * n].reshape(n, nj)
    if g.size == nj * n:
        m = statics.link_moments(robot, Q).max(axis=0)
        p = statics.required_pressure_kPa(robot, m, sf)
    else:
        p = g[-1]
    return _whole_turns(robot, pack(Q, max(p, robot.pressure_range_kPa[0])))


@dataclass(frozen=True)
class _Run:
    robot: Robot
    x: np.ndarray
    stats: dict
    verification: TrajectoryVerification
    wall_s: float
    min_pressure_kPa: float = math.nan
    max_step_rad: float = math.nan
    step_sample: int = -1

    @functools.cached_property
    def ok_but_pressure(self) -> bool:
        """Every check passes except, possibly, the pressure's upper bound."""
        return self.verification.ok_but_pressure()

    def continuous(self, limit_rad: float) -> bool:
        """No motor moves more than ``limit_rad`` between neighbouring samples."""
        return self.max_step_rad <= limit_rad


NEWTON_STATUS = "newton"
#: A sample's Newton root counts when its residual (m and Nm) is below this.
NEWTON_CONVERGED = 1e-10


def _newton_path(robot, x0, targets, loads, sf):
    """The path by Newton, sample by sample in one batched call, from the guess ``x0``: each
    sample is a square system (the pressure does not enter the equilibrium), the shared
    pressure the closed-form minimum over the path (the range's lower end at least). None
    when a sample does not converge or leaves the motor limits (then IPOPT solves it)."""
    from ..pose.search import newton

    st = robot.structure
    Q0, _ = unpack(x0, st)
    steps = np.zeros(len(Q0), int)
    Q, res = newton(robot, Q0, targets, loads, steps)
    if not np.all(res <= NEWTON_CONVERGED):
        return None, 0
    if robot.motor_limits_rad is not None:
        qm, lim = Q[:, list(st.motor_joints)], np.array(robot.motor_limits_rad)
        if np.any((qm < lim[:, 0] - ATOL_BOUND) | (qm > lim[:, 1] + ATOL_BOUND)):
            return None, 0
    pmin = statics.required_pressure_kPa(robot, statics.link_moments(robot, Q).max(axis=0), sf)
    return pack(Q, max(float(pmin), robot.pressure_range_kPa[0])), int(steps.max())


#: Two verified continuous paths whose minimum pressures agree to this (relative) are a tie,
#: won by the smaller largest motor step: a path from the yaw axis, where sample 0's yaw is
#: free, needs the same pressure at any yaw there (IPOPT had kept a 42 deg first step).
PATH_TIE_RTOL = 1e-9


def _run(nlp, robot, x0, targets, loads, sf, smoothness, timing, method="auto") -> _Run:
    t0 = time.perf_counter()
    x, steps = _newton_path(robot, x0, targets, loads, sf) if method == "auto" else (None, 0)
    if x is not None:  # iterations: the Newton steps of the slowest sample
        stats = {"return_status": NEWTON_STATUS, "iter_count": steps, "success": True}
    else:
        if method == "auto":  # IPOPT from the refined guess (Newton's was the rigid branch)
            Q0, p0 = unpack(x0, robot.structure)
            Q0, _ = refine_guess(robot, Q0, targets, loads, GUESS_ROUNDS)
            x0 = pack(Q0, p0)
        x, stats, _ = nlp.solve(x0, robot, targets, loads, sf, nlp.bounds(robot, math.inf),
                                smoothness)
    wall = time.perf_counter() - t0
    if robot.motor_limits_rad is None:
        x = _whole_turns(robot, x)
    t1 = time.perf_counter()
    Q, p = unpack(x, robot.structure)
    # the unclipped minimum pressure (the NLP's p stops at the range's lower end)
    pmin = statics.required_pressure_kPa(robot, statics.link_moments(robot, Q).max(axis=0), sf)
    own = max(robot.pressure_range_kPa[0], pmin)
    if own < p:  # an IPOPT run that stopped above its path's own requirement (it failed, or
        x, p = pack(Q, own), own  # stopped early): the path runs at what it needs (it had
        # reported 20.2388 kPa with its minimum pressure 20.2347)
    ver = TrajectoryVerification(pose_checks(robot, Q, p, targets, loads, sf))
    steps = motor_steps(robot, Q)
    i = int(np.argmax(steps)) if steps.size else -1
    timing["nlp"] = timing.get("nlp", 0.0) + wall
    timing["verify"] = timing.get("verify", 0.0) + time.perf_counter() - t1
    return _Run(robot, x, stats, ver, wall, float(pmin),
                float(steps[i]) if steps.size else 0.0, i)


def _newton_seeded(nlp, robot, x0s, targets, loads, sf, smoothness, timing,
                   paths=None) -> list[_Run]:
    """For ``method="nlp"``: IPOPT from each start's Newton path (where Newton converges on
    every sample; ``paths``: those paths, computed already), and that path itself unless IPOPT
    succeeds from it and verifies (a failed IPOPT run that verifies may have left the path: from
    the yaw axis, where sample 0's yaw is free, it had jumped 23-42 deg). Run when no IPOPT run
    from ``x0s`` both succeeded and verified, and for the starts whose Newton path needs less
    pressure than IPOPT's answer (:func:`_cheaper_newton`)."""
    out = []
    for i, x0 in enumerate(x0s):
        xn = _newton_path(robot, x0, targets, loads, sf)[0] if paths is None else paths[i]
        if xn is None:
            continue
        r = _run(nlp, robot, xn, targets, loads, sf, smoothness, timing, "nlp")
        out.append(r)
        if r.ok_but_pressure and r.stats.get("success"):
            break  # (below: Newton from its own root, one step, to evaluate that path)
        out.append(_run(nlp, robot, xn, targets, loads, sf, smoothness, timing, "auto"))
    return out


def _cheaper_newton(robot, x0s, targets, loads, sf, p_kPa):
    """The starts of ``x0s`` whose Newton path converges and needs less than ``p_kPa`` (by more
    than :data:`CHEAPER_BRANCH_RTOL`), and those paths. IPOPT's answer is a local one: from the
    yaw axis, where sample 0's yaw is free, it had succeeded on a path needing 15.86 kPa where
    the Newton path of the same start needs 14.89."""
    starts, paths = [], []
    for x0 in x0s:
        xn, _ = _newton_path(robot, x0, targets, loads, sf)
        if xn is None:
            continue
        Q, _ = unpack(xn, robot.structure)
        pmin = statics.required_pressure_kPa(robot, statics.link_moments(robot, Q).max(axis=0),
                                             sf)
        if pmin < p_kPa * (1 - CHEAPER_BRANCH_RTOL):
            starts.append(x0)
            paths.append(xn)
    return starts, paths


class _LazyNLP:
    """The trajectory NLP, built on first use (the Newton path may never need it: at 5,000
    samples the build alone takes seconds); the build's time goes to ``timing["build"]``."""

    def __init__(self, build, timing):
        self._build, self._timing, self._nlp = build, timing, None

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        if self._nlp is None:
            t0 = time.perf_counter()
            self._nlp = self._build()
            self._timing["build"] += time.perf_counter() - t0
        return getattr(self._nlp, name)


def motor_steps(robot: Robot, Q) -> np.ndarray:
    """Largest motor step (N - 1,) between neighbouring samples of joint angles (N, n), rad."""
    qm = np.asarray(Q)[:, list(robot.structure.motor_joints)]
    return np.max(np.abs(np.diff(qm, axis=0)), axis=1)


#: The default step limit is this many times the rigid arm's largest motor step along one
#: branch of the same path, at least MIN_STEP_LIMIT_DEG, and at most STEP_LIMIT_MARGIN_DEG
#: beyond that rigid step: a jump to another branch turns the yaw by about 180 deg (the
#: mirror: yaw + pi), which 3x a path's rigid step close to the yaw axis (the rigid yaw
#: sweeping 60 deg a sample) would otherwise pass; a coarse path whose rigid arm itself steps
#: 150 deg keeps a limit above that.
STEP_LIMIT_FACTOR = 3.0
MIN_STEP_LIMIT_DEG = 15.0
STEP_LIMIT_MARGIN_DEG = 90.0


def default_step_limit_rad(robot: Robot, targets) -> float:
    """The default ``max_motor_step``: 3x the rigid arm's largest step along its branch nearest
    to "shoulder front, elbow up" (continued sample to sample), at most 90 deg more than that
    step, at least 15 deg. The steps out of the samples the path starts with on the yaw axis
    count without their yaw (any yaw reaches such a sample: the rigid branch's yaw there is a
    placeholder, and a path leaving the axis had been given a limit of 176 deg, which let a
    156.5 deg jump pass; an on-axis sample later on keeps the yaw before it, so the step out of
    it is the path's own turn, and counts)."""
    branches = kin.rigid_ik(robot, targets[0])
    rigid = _rigid_branches(robot, targets, branches[0][1]) if branches else None
    base = 0.0
    if rigid is not None and len(rigid) > 1:
        steps = np.abs(np.diff(rigid, axis=0))
        steps[:_leading_on_axis(targets), 0] = 0.0
        base = float(np.max(steps))
    return max(math.radians(MIN_STEP_LIMIT_DEG),
               min(STEP_LIMIT_FACTOR * base, base + math.radians(STEP_LIMIT_MARGIN_DEG)))


def _leading_on_axis(targets) -> int:
    """How many samples the path starts with on the yaw axis (all of them: their count)."""
    on = kin.on_yaw_axis(targets)
    return int(on.size if on.all() else np.argmax(~on))


#: How solve_trajectory may answer (as :data:`inflarm_opt.pose.solve.METHODS`).
METHODS = ("auto", "nlp")


def solve_trajectory(robot: Robot, targets_m, loads_N, safety_factor: float = 1.0, *,
                     initial_guess=None, smoothness=DEFAULT_SMOOTHNESS,
                     max_motor_step_rad=None, method: str = "auto",
                     time_s=None) -> TrajectoryResult:
    """Motor angles along a path and the lowest pressure that keeps both links unwrinkled.

    One NLP over all samples with a single shared pressure, seeded by one guess per distinct
    IK branch at sample 0; every sample of the answer is re-checked.

    Parameters
    ----------
    robot : Robot
        The arm (geometry, spring stiffness, pressure range, motor limits).
    targets_m : (N, 3) array_like
        End-effector targets in the base frame, one row per sample (N >= 2), m.
    loads_N : (3,) or (N, 3) array_like
        Force the environment applies to the end effector: one for the whole path or one row
        per sample, N.
    safety_factor : float, default 1.0
        Dimensionless, >= 1; each link must hold ``safety_factor * M <= M_w(p)``.
    initial_guess : (N, 7) or (7 N + 1,) array_like, optional
        Joint angles per sample in the order of ``robot.structure`` (rad), or the flat
        decision vector with the shared pressure (kPa) last. By default one
        :func:`~inflarm_opt.trajectory.solve.path_guess` per distinct IK branch at sample 0
        (mirror branches skipped when there are no motor limits), each solved, the lowest
        verified pressure returned.
    smoothness : float, default 0.01
        Weight w >= 0 of the smoothness term ``w (N - 1) sum |q_m,i+1 - q_m,i|^2`` added to the
        pressure in the objective, kPa/rad^2. It steers the iterates away from branch jumps,
        not the answer.
    max_motor_step_rad : float, optional
        Continuity limit, rad: a path is solved only when no motor moves more than this
        between neighbouring samples (else ``discontinuous``). Default
        :func:`default_step_limit_rad`: 3 times the rigid arm's largest step along one branch
        of the same path, at least 15 deg.
    method : {"auto", "nlp"}, default "auto"
        "auto": each sample is a square system, so each guess is solved by Newton over all
        samples in one batched (compiled) call with the shared pressure in closed form,
        verified like every answer; the trajectory NLP (IPOPT) runs only where that does not
        converge or leaves the motor limits. "nlp": every run by IPOPT (the reference path);
        where no IPOPT run both succeeds and verifies, IPOPT starts from each start's Newton
        path too (from auto's guesses), and where one does, from the Newton path of each start
        that needs less than its answer (IPOPT's is a local minimum); such a path is kept
        unless IPOPT succeeds from it and verifies (the evidence for the status: a path over a
        torque limit is torque_limit, as with auto; or the answer: verified paths needing the
        same pressure to 1e-9 are a tie won by the smaller largest motor step, so an answer
        can be Newton's).
        ``solver.name`` says which produced the answer.
    time_s : (N,) array_like, optional
        Each sample's time from the start, s (not decreasing): carried into the result
        (``time_s``, ``duration_s``, the CSV, the motor figure's x-axis); the solve does not
        use it.

    Returns
    -------
    TrajectoryResult
        ``status`` is "solved" only when every sample passed verification and the pressure is
        inside the robot's range; then ``motor_angles_rad`` (N, 3) rad, ``pressure_kPa`` (the
        shared minimum, kPa), ``recommended_pressure_kPa`` (kPa), ``peak_moment_Nm`` with its
        ``peak_sample`` (0-based) and ``peak_link`` (1-based). An overloaded path is
        "pressure_exceeded", with the pressure it would need.

    Raises
    ------
    TaskError
        Malformed targets or loads, a safety factor below 1, a negative smoothness or a
        malformed ``initial_guess``.

    Examples
    --------
    >>> import numpy as np
    >>> import inflarm_opt as ia
    >>> path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 11)   # m
    >>> r = ia.solve_trajectory(ia.prototype(), path, [0, 10, -15])
    >>> print(r.status, round(r.pressure_kPa, 2), r.recommended_pressure_kPa)
    solved 42.66 50.0
    >>> r.motor_angles_rad.shape, round(r.peak_moment_Nm, 2), r.peak_sample, r.peak_link
    ((11, 3), 17.51, 10, 1)
    >>> print(ia.solve_trajectory(ia.prototype(), path, [0, 10, -25]).message)
    the path needs 60.44 kPa (peak moment 24.81 Nm at sample 10, link 1) to keep both links ...
    """
    if time_s is not None:  # the samples' times ride along: the solve does not use them
        t = as_floats(time_s, "time_s").ravel()
        n = len(_path_arrays(targets_m, loads_N)[0])  # (the targets checked first: "abc" had
        # raised numpy's ValueError, [[1, 2]] a time_s error)
        if t.shape != (n,) or np.any(np.diff(t) < 0):
            raise TaskError(f"must be {n} times, one per sample, not decreasing", key="time_s")
        r = solve_trajectory(robot, targets_m, loads_N, safety_factor,
                             initial_guess=initial_guess, smoothness=smoothness,
                             max_motor_step_rad=max_motor_step_rad, method=method)
        return dataclasses.replace(r, time_s=t)
    if isinstance(robot, Robot) and robot.stiffness_uncertainty is not None:
        r = solve_trajectory(dataclasses.replace(robot, stiffness_uncertainty=None), targets_m,
                             loads_N, safety_factor, initial_guess=initial_guess,
                             smoothness=smoothness, max_motor_step_rad=max_motor_step_rad,
                             method=method)
        if not r.ok:
            return r
        from ..uncertainty.analysis import analyze_path

        u = analyze_path(robot, r.motor_angles_rad, r.spring_angles_rad, r.targets_m,
                         r.loads_N, r.pressure_kPa, r.safety_factor)
        return dataclasses.replace(r, uncertainty=u)
    t_start = time.perf_counter()
    targets, loads = _path_arrays(targets_m, loads_N)
    require_robot(robot)
    safety_factor = as_float(safety_factor, "safety_factor", minimum=1.0)
    smoothness = as_float(smoothness, "smoothness", minimum=0.0)
    if method not in METHODS:
        raise TaskError(f"must be one of {', '.join(METHODS)}, got {method!r}", key="method")
    if robot.stiffness_varies:  # k(p): the shared pressure moves every sample's angles
        return _with_table(robot, targets, loads, safety_factor, initial_guess=initial_guess,
                           smoothness=smoothness, max_motor_step_rad=max_motor_step_rad,
                           method=method)
    timing = {"build": 0.0}
    nlp = _LazyNLP(lambda: build_trajectory_nlp(robot, len(targets)), timing)
    bad = _unreachable(robot, targets)
    inner = bad is not None and _only_inner(robot, targets)
    if bad is not None and not inner:
        return _empty(robot, targets, loads, safety_factor, Status.UNREACHABLE, bad, timing)
    t0 = time.perf_counter()
    branches0 = []  # every stable branch at sample 0 (mirrors too) with its pressure there
    starts = _branch_starts(robot, targets, loads, safety_factor, branches0) \
        if initial_guess is None else []
    starts = _leaving_starts(robot, targets, loads, starts, branches0)
    if inner and initial_guess is None:  # samples inside the rigid arm's inner radius: no
        # rigid path to start from; the poses continued along the path, as a bent arm reaches
        x0s = [x for x in (continued_guess(robot, targets, loads, safety_factor, s)[0]
                           for s in starts if np.all(np.isfinite(s))) if x is not None]
        if not x0s:
            return _empty(robot, targets, loads, safety_factor, Status.UNREACHABLE, bad,
                          timing)
    else:
        x0s = _guesses(robot, targets, loads, safety_factor, initial_guess, starts,
                       0 if method == "auto" else GUESS_ROUNDS)
    timing["guess"] = time.perf_counter() - t0

    def _newton_guesses():  # auto's guesses (IPOPT gets refined ones)
        if method == "auto" or initial_guess is not None or inner:
            return x0s
        return _guesses(robot, targets, loads, safety_factor, None, starts, 0)

    runs = [_run(nlp, robot, x0, targets, loads, safety_factor, smoothness, timing, method)
            for x0 in x0s]
    limit = default_step_limit_rad(robot, targets) if max_motor_step_rad is None else \
        as_float(max_motor_step_rad, "max_motor_step_rad", above=0.0)
    timing["max_motor_step_rad"] = limit
    def rank(r):  # continuous verified branches first, then the lowest unclipped pressure
        return (not r.ok_but_pressure, not r.continuous(limit), r.min_pressure_kPa)

    def best(runs):  # rank's first; of runs tied with it in pressure, the smoothest
        top = min(runs, key=rank)
        tied = [r for r in runs if rank(r)[:2] == rank(top)[:2] and abs(
            r.min_pressure_kPa - top.min_pressure_kPa) <= PATH_TIE_RTOL * max(
                1.0, abs(top.min_pressure_kPa))]
        return min(tied, key=lambda r: r.max_step_rad)  # (min keeps the first of equals)

    main = best(runs)
    if initial_guess is None and not (main.ok_but_pressure and main.continuous(limit)):
        # retry from per-sample answers continued along the path, from each branch at sample 0
        t0 = time.perf_counter()
        for start in starts:  # the pose search at sample 0 already ran: reuse its branches
            if not np.all(np.isfinite(start)):
                continue
            x0, _ = continued_guess(robot, targets, loads, safety_factor, start)
            if x0 is not None:
                runs.append(_run(nlp, robot, x0, targets, loads, safety_factor, smoothness,
                                 timing, method))
        timing["continuation"] = time.perf_counter() - t0
        main = best(runs)
    elif initial_guess is None and len(branches0) > 1 and len(runs) >= len(starts):
        # a continuous path, but a branch at sample 0 needs less than it and its own solve
        # (or, for a mirror the first solves skip, its twin's) gave no continuous path: that
        # branch continued sample by sample may hold all the way
        # a start's path holds its branch when it is continuous, verified and still on that
        # branch at sample 0 (from a branch's motor angles with the springs undeflected,
        # Newton can land on another family: a path at 76.48 kPa had stood for a branch whose
        # own path needs 74.45)
        kept = branches0[:len(starts)]
        held = [r.ok_but_pressure and r.continuous(limit) and angle_gap(
            unpack(r.x, robot.structure)[0][0, list(robot.structure.motor_joints)], mk)
            <= SAME_BRANCH_RAD for r, (mk, _, _) in zip(runs, kept)]

        def failed(p):  # the kept branch of this pressure (a mirror's twin) found no path
            return not any(h and abs(p - pk) <= MIRROR_TIE_KPA * max(1.0, pk)
                           for h, (_, pk, _) in zip(held, kept))

        cheaper = [(q if q is not None else m) for m, p, q in branches0
                   if p < main.min_pressure_kPa * (1 - CHEAPER_BRANCH_RTOL) and failed(p)]
        t0 = time.perf_counter()
        for m in cheaper:  # from the branch's joint angles at sample 0, springs too
            x0, _ = continued_guess(robot, targets, loads, safety_factor, m)
            if x0 is not None:
                runs.append(_run(nlp, robot, x0, targets, loads, safety_factor, smoothness,
                                 timing, method))
        if cheaper:
            timing["continuation"] = time.perf_counter() - t0
            main = best(runs)
    if initial_guess is None and not main.ok_but_pressure and not inner:
        # no path verifies from the pose's branches at sample 0: a stable branch there that
        # needs more than the robot's maximum (which the pose leaves out) may still be
        # continuous along the path, and name the failure (a soft heavy arm had been called
        # unstable_equilibrium where its path on such a branch is discontinuous)
        # Only those: the others (mirrors, and an on-axis sample 0's copies at every yaw) are
        # the pose's branches, tried already; 94 on-axis copies continued had cost 15 s.
        t0 = time.perf_counter()
        top = robot.pressure_range_kPa[1]
        for m, pm in stable_branches(robot, targets[0], loads[0], safety_factor):
            if pm > top:
                x0, _ = continued_guess(robot, targets, loads, safety_factor, m)
                if x0 is not None:
                    runs.append(_run(nlp, robot, x0, targets, loads, safety_factor,
                                     smoothness, timing, method))
        timing["continuation"] = timing.get("continuation", 0.0) + time.perf_counter() - t0
        main = best(runs)
    if method == "nlp" and not (main.ok_but_pressure and main.stats.get("success")):
        # IPOPT from no start succeeded and verified: start it from the Newton path of each
        # start too, and keep that path as evidence for the status (a path over a torque limit
        # is torque_limit, as auto says, not not_converged) or as the answer (an IPOPT run that
        # failed yet verifies need not be the minimum, nor continuous: a path from the yaw
        # axis had kept a 42 deg first step and 19 % more pressure)
        # Newton runs from auto's guesses: from IPOPT's refined ones it can land on another
        # branch at later samples (a path from the yaw axis: a 169 deg step, where auto's
        # guess gives a continuous path needing 14.89 kPa against IPOPT's 15.86)
        runs += _newton_seeded(nlp, robot, _newton_guesses(), targets, loads, safety_factor,
                               smoothness, timing)
        main = best(runs)
    elif method == "nlp" and main.continuous(limit):
        # IPOPT succeeded, on a local minimum: a start whose Newton path needs less is solved
        # from that path too; on most paths this costs one batched Newton solve per start
        t0 = time.perf_counter()
        cheap, paths = _cheaper_newton(robot, _newton_guesses(), targets, loads,
                                       safety_factor, main.min_pressure_kPa)
        timing["nlp"] = timing.get("nlp", 0.0) + time.perf_counter() - t0
        if cheap:
            runs += _newton_seeded(nlp, robot, cheap, targets, loads, safety_factor,
                                   smoothness, timing, paths)
            main = best(runs)
    free = None
    if not main.ok_but_pressure and robot.motor_limits_rad is not None:
        unlimited = dataclasses.replace(robot, motor_limits_rad=None)
        free = _run(nlp, unlimited, _whole_turns(unlimited, x0s[0]), targets, loads,
                    safety_factor, smoothness, timing, method)
        if not free.ok_but_pressure:  # the whole search without the limits (retries too)
            alt = solve_trajectory(unlimited, targets, loads, safety_factor,
                                   smoothness=smoothness, max_motor_step_rad=limit,
                                   method=method)
            if alt.status in (Status.SOLVED, Status.PRESSURE_EXCEEDED):  # an answer, if
                # over the top: evidence enough that the limits are not all that stops it
                Q = unlimited.structure.assemble(alt.motor_angles_rad, alt.spring_angles_rad)
                again = _run(nlp, unlimited, pack(Q, alt.pressure_kPa), targets, loads,
                             safety_factor, smoothness, timing, method)
                free = again if again.ok_but_pressure else free
    res = _finish(robot, targets, loads, safety_factor, main, free,
                  runs + ([free] if free else []), timing, limit)
    timing["total"] = time.perf_counter() - t_start
    return res


def _with_table(robot: Robot, targets, loads, sf, **kw) -> TrajectoryResult:
    """:func:`solve_trajectory` for a robot whose k depends on the pressure: the path at k of
    the range's lower end, then warm re-solves at k(p) until p is the lowest pressure that
    covers the path's own requirement at k(p)
    (:func:`~inflarm_opt.core.coupling.lowest_consistent_pressure`: the path's moments at k(p)
    need p), and the motor angles for the operating pressure (:meth:`Robot.operating_pressure`)
    at k(p_op), with the minimum pressure's own angles beside them."""
    lo = robot.pressure_range_kPa[0]
    st = robot.structure

    answered = (Status.SOLVED, Status.PRESSURE_EXCEEDED)

    @functools.lru_cache(maxsize=None)
    def cold(p):
        """The path at k(p) from the whole search (once per pressure)."""
        return solve_trajectory(robot.at_pressure(p), targets, loads, sf, **kw)

    def warm(p, prev, statuses=(Status.SOLVED,)):
        """The path at k(p) from ``prev``'s angles; from the whole search when that start
        gives no answer (IPOPT can leave the branch at a sample: a 171.8 deg jump)."""
        if prev is None:
            return cold(p)
        Q = st.assemble(prev.motor_angles_rad, prev.spring_angles_rad)
        r = solve_trajectory(robot.at_pressure(p), targets, loads, sf,
                             **{**kw, "initial_guess": Q})
        if r.status in statuses:
            return r
        return cold(p) if cold(p).status in statuses else r

    def required(p, prev):
        r = warm(p, prev, answered)
        return (r.min_pressure_kPa if r.status in answered else None), r

    def branch_paths(p, best):
        """[(path, its pressure)]: ``best`` (the path at k(p) from the whole search) and the
        other answered paths, one from each distinct branch at sample 0: the coupled minimum
        of another branch can be the lower one (k(p) moves each branch's requirement
        differently). A branch with no answered path at k(p) (softer springs: a 167 deg jump
        between two samples) is tried at the table's pressures above, in increasing order
        (:func:`~inflarm_opt.pose.solve.first_answered_higher`), and coupled from there."""
        rounds = 0 if kw.get("method", "auto") == "auto" else GUESS_ROUNDS

        def from_start(pk, start):
            at = robot.at_pressure(pk)
            x0 = _whole_turns(at, path_guess(at, targets, loads, sf, start, rounds)[0])
            return solve_trajectory(at, targets, loads, sf, **{**kw, "initial_guess": x0})

        out = [(best, p)]
        for start in _branch_starts(robot.at_pressure(p), targets, loads, sf):
            if not np.all(np.isfinite(start)):
                continue
            r, pr = from_start(p, start), p
            if r.status not in answered:
                got = first_answered_higher(robot, lambda pk: from_start(pk, start), answered,
                                            r.status)
                if got is None:
                    continue
                r, pr = got
            same = SAME_PATH_RAD if pr == p else SAME_BRANCH_RAD  # (another k: other angles)
            if all(np.max(angle_gap(r.motor_angles_rad, o.motor_angles_rad)) > same
                   for o, _ in out):
                out.append((r, pr))
        return out

    def coupled(path, p_at):
        """(p_min, p_found, the path at k(p_found)) of the coupling from ``path`` (found at
        k(p_at)); the path is not ok when the coupling lost it."""
        p_found, r = lowest_consistent_pressure(
            lambda p, prev: (path.min_pressure_kPa, path) if p == p_at else required(p, prev),
            lo, robot.table_pressures_kPa, path, lost_below=True)
        return p_coupled(r, p_found), p_found, r

    def p_coupled(r, p_found):
        """The coupling's pressure: its path's own requirement there, or above it where the
        path is first stable (a table whose k rises with p: the requirement is lower there)."""
        return r.min_pressure_kPa if p_found is None or p_found <= lo else \
            max(r.min_pressure_kPa, p_found)

    first, p_s = cold(lo), lo
    if first.status in RETRIED_HIGHER:  # k rising with p: stable, or within the limits, higher?
        got = first_answered_higher(robot, cold, answered, first.status)
        if got is not None:
            first, p_s = got
    if first.status not in answered:
        return first
    found = [coupled(path, p_at) for path, p_at in branch_paths(p_s, first)]
    ok = [c for c in found if c[2].ok]
    if not ok:
        return found[0][2]
    p_min, p_found, r = min(ok, key=lambda c: c[0])  # the lowest; ties: the search's first
    if kw.get("method") == "nlp":  # the NLP with k(p) inside its constraints, from there:
        from .problem import solve_coupled  # IPOPT moves the shared p and every sample's angles

        Q = st.assemble(r.motor_angles_rad, r.spring_angles_rad)
        x, _ = solve_coupled(robot, pack(Q, max(lo, r.min_pressure_kPa)), targets, loads, sf,
                             kw.get("smoothness", DEFAULT_SMOOTHNESS))
        Qc, pc = unpack(x, st)
        if passed(pose_checks(robot.at_pressure(pc), Qc, pc, targets, loads, sf)).all():
            rc = solve_trajectory(robot.at_pressure(pc), targets, loads, sf,
                                  **{**kw, "initial_guess": Qc})
            r = rc if rc.ok else r
    p_min = p_coupled(r, p_found)
    p_op = max(robot.operating_pressure(p_min), p_min)
    op = warm(p_op, r)
    if not op.ok:
        return op
    # r is a path of a constant-k robot at k(p), the operating pressure kept (a beam link's
    # hinges depend on it): its note on that pressure goes, this message's operating_note says it
    head = r.message.replace(below_operating_note(robot.at_pressure(lo), r.min_pressure_kPa), "")
    note = operating_note(robot, p_min)
    if p_min > max(r.min_pressure_kPa, lo) + STABILITY_SET_KPA:  # (r's own message names the
        below = None if robot.motor_limits_rad is None else solve_trajectory(  # the limits?
            robot.at_pressure(max(lo, p_min - LIMIT_PROBE_KPA)), targets, loads, sf,
            **{**kw, "initial_guess": st.assemble(r.motor_angles_rad, r.spring_angles_rad)})
        note += stability_note(p_min, r.min_pressure_kPa,       # pressure its links need)
                               below is not None and below.status == Status.JOINT_LIMITS)
        head = f"solved: all {len(targets)} samples verified at k({p_min:.6g} kPa)"

    def held(x):  # the path at k(p_op) holds at p_op itself (the requirement need not be
        # monotone in k: a path covered at p_min may not be at p_op)
        Q = st.assemble(x.motor_angles_rad, x.spring_angles_rad)
        return TrajectoryVerification(pose_checks(robot.at_pressure(p_op), Q, p_op, targets,
                                                  loads, sf))

    ver = held(op)
    if not ver.ok:
        searched = cold(p_op)  # (the search warm() may have run already)
        ver_cold = held(searched) if searched.ok else None
        if ver_cold is not None and ver_cold.ok:
            op, ver = searched, ver_cold
        else:
            note = (f" (at the operating pressure {p_op:g} kPa no path found keeps the links"
                    " within M_w at its k: the requirement is not monotone in k; the angles"
                    f" are for the minimum pressure {p_min:.6g} kPa)")
            p_op, op = p_min, r  # r: the path at k(p_min)
            ver = held(op)
    msg = (f"{head}; the minimum pressure {p_min:.4g} kPa at its own stiffness, motor"
           f" angles for the operating pressure {p_op:g} kPa{note}")
    return dataclasses.replace(
        op, message=msg, min_pressure_kPa=p_min, pressure_kPa=p_op, verification=ver,
        recommended_pressure_kPa=r.recommended_pressure_kPa, peak_moment_Nm=r.peak_moment_Nm,
        peak_sample=r.peak_sample, peak_link=r.peak_link, operating_pressure_kPa=p_op,
        min_pressure_motor_angles_rad=r.motor_angles_rad,
        min_pressure_spring_angles_rad=r.spring_angles_rad,
        min_pressure_verification=TrajectoryVerification(pose_checks(  # at max(p_min, lo):
            robot.at_pressure(max(p_min, lo)), st.assemble(r.motor_angles_rad,  # as a pose's
                                                           r.spring_angles_rad),
            max(p_min, lo), targets, loads, sf)))


# ---------------------------------------------------------------------------- statuses


def _unreachable(robot: Robot, targets):
    """Message naming the first sample out of the rigid arm's reach, or below the robot's
    floor, or None."""
    _, ok = kin.rigid_ik_branches(robot, targets)
    far = np.flatnonzero(~ok)
    if robot.floor_z_m is not None:
        low = np.flatnonzero(targets[:, 2] < robot.floor_z_m)
        if low.size and not (far.size and far[0] < low[0]):
            i = int(low[0])
            return (f"sample {i} (target {np.array2string(targets[i], precision=4)} m) is"
                    f" {robot.floor_z_m - targets[i, 2]:.4g} m below the floor (z ="
                    f" {robot.floor_z_m:g} m; {low.size} of {len(targets)} samples below it)")
    if not far.size:
        return None
    i = int(far[0])
    inner = abs(robot.links[0].length_m - robot.links[1].length_m)
    return (f"sample {i} (target {np.array2string(targets[i], precision=4)} m) is"
            f" {np.linalg.norm(targets[i]):.4f} m from the shoulder; the arm reaches"
            f" {inner:.4f} to {robot.reach_m:.4f} m ({far.size} of {len(targets)} samples"
            " out of reach)")


def _only_inner(robot: Robot, targets) -> bool:
    """Whether every sample out of the rigid arm's reach is inside its inner radius (within
    the outer reach and above any floor): a bent arm may still reach those."""
    _, ok = kin.rigid_ik_branches(robot, targets)
    out = ~ok
    dist = np.linalg.norm(targets, axis=1)
    low = robot.floor_z_m is not None and bool(np.any(targets[:, 2] < robot.floor_z_m))
    return bool(out.any()) and not low and bool(np.all(dist[out] <= robot.reach_m))


#: How many of the worst failed samples are checked for reach under the load.
REACH_CHECKS = 5


def _loaded_reach(robot: Robot, targets, loads, run):
    """Message naming a failed sample that the loaded arm cannot reach, or None."""
    ver = run.verification
    Q, _ = unpack(run.x, robot.structure)
    worst = sorted(ver.failed_samples, key=lambda i: -ver.samples[i].position_error_m)
    st = robot.structure
    for i in worst[:REACH_CHECKS]:
        seeds = [Q[i]] + [st.assemble(qm, np.zeros(st.n_springs))
                          for _, qm in kin.rigid_ik(robot, targets[i])]
        dist, _ = closest_distance_m(robot, targets[i], loads[i], seeds)
        if dist > UNREACHABLE_UNDER_LOAD_M:
            near = f"gets no closer than {dist:.4g} m" if math.isfinite(dist) else \
                "has no equilibrium near it (no least-distance solve converged)"
            return (f"sample {i} (target {np.array2string(targets[i], precision=4)} m) is out"
                    f" of reach under its load: the loaded arm {near}")
    return None


def _finish(robot, targets, loads, sf, main, free, runs, timing, limit) -> TrajectoryResult:
    """The status of the best branch's run (``free``: the same without motor limits), by the
    shared ladder :func:`~inflarm_opt.core.status.diagnose`; reach under load is checked only
    when nothing else explains the failure."""
    hi = robot.pressure_range_kPa[1]
    run = main
    verified = run.ok_but_pressure
    # without the motor limits it solves: verified (torque aside, as the pose) within the
    # pressure range too (a free path that needs more than the maximum is no evidence that
    # the limits are what stop it)
    free_ok = free is not None and \
        unpack(free.x, robot.structure)[1] <= hi + ATOL_BOUND and (free.ok_but_pressure or (
            robot.motor_torque_limits_Nm is not None and free.verification.ok_but_torque()))
    torque = not verified and robot.motor_torque_limits_Nm is not None and \
        run.verification.ok_but_torque()
    status = diagnose(verified=verified,
                      within_pressure=unpack(run.x, robot.structure)[1] <= hi + ATOL_BOUND,
                      needs_more_torque=torque,
                      unstable_only=not verified and _only_unstable(run),
                      solves_without_limits=free_ok)
    if status in (Status.SOLVED, Status.PRESSURE_EXCEEDED) and not run.continuous(limit):
        status = Status.DISCONTINUOUS  # no path, whatever the pressure (the message says both)
    if status == Status.JOINT_LIMITS:
        run = free
    elif status == Status.NOT_CONVERGED and free is not None and free.ok_but_pressure:
        status, run = Status.PRESSURE_EXCEEDED, free  # even without the limits: over the top
    res = _result(robot, targets, loads, sf, status, run, runs, timing)
    if run is free and status == Status.PRESSURE_EXCEEDED and robot.motor_limits_rad is not None:
        res = dataclasses.replace(res, message=res.message + (
            ", and that is without the motor limits (with them no path was found): the"
            " angles reported leave them"))
    if status == Status.NOT_CONVERGED:
        named = _sample_verdict(robot, targets, loads, sf, main)
        if named is not None:  # a sample no pose can take: its pose's status and reason
            return _empty(robot, targets, loads, sf, named[0], named[1], timing)
        far = _loaded_reach(robot, targets, loads, main)
        if far is not None:
            res = _empty(robot, targets, loads, sf, Status.UNREACHABLE, far, timing)
    return res


def _sample_verdict(robot, targets, loads, sf, run):
    """(status, message) of the first failed sample (of the :data:`REACH_CHECKS` worst) whose
    own pose search finds it unreachable or only unstable, else None: a path's failure named
    as the pose's is, sample by sample (not not_converged beside a pose's answer)."""
    ver = run.verification
    worst = sorted(ver.failed_samples, key=lambda i: -ver.samples[i].position_error_m)
    for i in sorted(worst[:REACH_CHECKS]):
        r = solve_pose(robot, targets[i], loads[i], sf)
        if r.status in (Status.UNREACHABLE, Status.UNSTABLE_EQUILIBRIUM):
            return r.status, f"sample {i}: {r.message}"
    return None


def _only_unstable(run) -> bool:
    """Every failed sample fails only the stability check (the springs are too soft)."""
    samples = run.verification.samples
    return not all(v.stable for v in samples) and all(v.ok_but_stability() for v in samples)


def _message(status, robot, run, summary) -> str:
    ver = run.verification
    if status == Status.SOLVED:
        return (f"solved: all {len(ver.passed)} samples verified at the shared pressure"
                f" {summary['pressure']:.2f} kPa{summary['jump']}"
                f"{below_operating_note(robot, summary['min_pressure'])}")
    where = f"sample {summary['sample']}, link {summary['link']}"
    if status == Status.DISCONTINUOUS:
        i = run.step_sample
        hi = robot.pressure_range_kPa[1]
        over = "" if summary["min_pressure"] <= hi + ATOL_BOUND else \
            f" (above the robot's maximum, {hi:g} kPa)"
        head = (f"no continuous motion: every sample verifies at {summary['pressure']:.2f}"
                f" kPa{over}, but the motors jump by {math.degrees(run.max_step_rad):.1f} deg"
                f" between samples {i} and {i + 1} (limit {math.degrees(summary['limit']):.1f}"
                " deg, max_motor_step_deg)")
        if i < _leading_on_axis(summary["targets"]):  # leaving the axis: the load sets the yaw
            return (head + ": the arm turns there as it leaves the yaw axis, from the yaw the"
                    " load sets on the axis (more samples do not shrink that turn; a larger"
                    " max_motor_step_deg allows it)")
        return (head + ": no branch found turns slower than that there (a branch lost, or one"
                " turning faster than the limit: more samples, or a larger max_motor_step_deg,"
                " tell which)")
    if status == Status.PRESSURE_EXCEEDED:
        need = over_limit_kPa(summary["min_pressure"], robot.pressure_range_kPa[1])
        return (f"the path needs {need} kPa (peak moment"
                f" {summary['peak']:.2f} Nm at {where}) to keep both links below the wrinkling"
                f" moment; the robot's maximum is {robot.pressure_range_kPa[1]:g} kPa")
    if status == Status.JOINT_LIMITS:
        qm = unpack(run.x, robot.structure)[0][:, list(robot.structure.motor_joints)]
        lim = np.array(robot.motor_limits_rad)
        out = np.flatnonzero(np.any((qm < lim[:, 0] - ATOL_BOUND) | (qm > lim[:, 1] + ATOL_BOUND),
                                    axis=1))
        first = f", first at sample {out[0]}" if out.size else ""
        return (f"the motor limits exclude the path: without them it solves, with {out.size}"
                f" sample(s) outside the limits{first}")
    if status == Status.TORQUE_LIMIT:
        ex = np.asarray(ver.checks["torque_excess_Nm"])
        i = int(np.argmax(ex))
        Q, _ = unpack(run.x, robot.structure)
        return torque_message(robot, Q[i], summary["loads"][i], f"sample {i} of the path") + \
            f"; {int(np.sum(ex > ATOL_TORQUE_NM))} of {len(ex)} samples are over a limit"
    if status == Status.UNSTABLE_EQUILIBRIUM:
        bad = [i for i, v in enumerate(ver.samples) if not v.stable]
        worst = min(v.stiffness_margin_Nm_per_rad for v in ver.samples)
        return (f"the springs are too soft for this load: {len(bad)} sample(s) sit at unstable"
                f" equilibria, first at sample {bad[0]} (smallest stiffness eigenvalue"
                f" {worst:.3g} Nm/rad)")
    i = int(np.argmax([max(v.position_error_m, v.equilibrium_residual_Nm)
                       for v in ver.samples]))
    v = ver.samples[i]
    return (f"IPOPT did not converge ({run.stats.get('return_status')}); worst sample {i}:"
            f" position error {v.position_error_m:.3g} m, equilibrium residual"
            f" {v.equilibrium_residual_Nm:.3g} Nm ({len(ver.failed_samples)} samples fail)")


def _peak(robot: Robot, moments, sf):
    """(min pressure kPa, sample, link 1-based) of the sample and link that set the pressure."""
    req = statics.required_pressure_per_link_kPa(robot, moments, sf)
    i, j = np.unravel_index(int(np.argmax(req)), req.shape)
    return float(req[i, j]), int(i), int(j) + 1


def _rigid_nearest(robot: Robot, targets, motor):
    """Per sample the rigid IK branch nearest to ``motor``, unwrapped next to it (N, 3); a
    target on the yaw axis (any yaw reaches it) takes ``motor``'s yaw."""
    branches, ok = kin.rigid_ik_branches(robot, targets)
    on_axis = kin.on_yaw_axis(targets)
    if on_axis.any():  # the branch nearest in shoulder and elbow, at the answer's yaw
        branches = np.array(branches, float)
        branches[on_axis, :, 0] = np.asarray(motor, float)[on_axis, None, 0]
    out = nearest_branches(branches, motor)
    out[~ok] = np.nan
    return out


def _jump(motor):
    """(largest motor step between neighbours, rad; message suffix on a likely branch jump)."""
    steps = np.max(np.abs(np.diff(motor, axis=0)), axis=1)
    big = float(steps.max())
    if big > max(BRANCH_JUMP_MIN_RAD, BRANCH_JUMP_FACTOR * float(np.median(steps))):
        i = int(np.argmax(steps))
        return big, (f"; warning: the motor angles jump by {big:.3f} rad between samples {i}"
                     f" and {i + 1} (a change of branch, or a pass near the base axis?)")
    return big, ""


def _result(robot, targets, loads, sf, status, run, runs, timing) -> TrajectoryResult:
    Q, p = unpack(run.x, robot.structure)
    lo, hi = robot.pressure_range_kPa
    if lo - ATOL_BOUND <= p <= hi + ATOL_BOUND:  # IPOPT may stop a hair outside its bound
        p = min(max(p, lo), hi)
    moments = statics.link_moments(robot, Q)
    ee, motor_torques = evaluate(robot, Q, loads)
    pmin, i, j = _peak(robot, moments, sf)
    motor = Q[:, list(robot.structure.motor_joints)]
    step, jump = _jump(motor)
    summary = {"pressure": p, "min_pressure": pmin, "peak": moments[i, j - 1], "sample": i,
               "link": j, "jump": jump, "limit": timing.get("max_motor_step_rad", math.inf),
               "loads": loads, "targets": targets}
    lo = robot.pressure_range_kPa[0]
    rec = recommended_pressure_kPa(max(pmin, lo), robot.tested_pressures_kPa)
    return TrajectoryResult(
        status=status, message=_message(status, robot, run, summary), targets_m=targets,
        loads_N=loads, safety_factor=sf, motor_angles_rad=motor,
        rigid_motor_angles_rad=_rigid_nearest(robot, targets, motor),
        spring_angles_rad=Q[:, list(robot.structure.spring_joints)],
        spring_names=robot.structure.spring_names,
        ee_position_m=ee, link_moments_Nm=moments, motor_torques_Nm=motor_torques,
        min_pressure_kPa=pmin, pressure_kPa=p,
        recommended_pressure_kPa=rec if status == Status.SOLVED else None,
        peak_moment_Nm=float(moments[i, j - 1]), peak_sample=i, peak_link=j,
        max_motor_step_rad=step, verification=run.verification,
        solver=_solver_info(run, runs, timing), timing_s=timing,
        weight_motor_torques_Nm=statics.weight_motor_torques(robot, Q) if robot.weighs
        else None,
        weight_link_moments_Nm=statics.weight_link_moments(robot, Q) if robot.weighs
        else None,
    )


def _solver_info(run, runs, timing) -> R.SolverInfo:
    from ..pose.search import newton_path

    status = run.stats.get("return_status", "unknown")
    name = f"newton ({newton_path(run.robot.structure)})" if status == NEWTON_STATUS else "ipopt"
    return R.SolverInfo(
        name=name, return_status=str(status),
        iterations=int(run.stats.get("iter_count", -1)),
        solve_time_s=float(sum(r.wall_s for r in runs)), build_time_s=timing.get("build", 0.0),
        solves=len(runs),
    )


def _empty(robot, targets, loads, sf, status, message, timing) -> TrajectoryResult:
    n = len(targets)
    nan = np.full((n, 3), np.nan)
    info = R.SolverInfo("none", "not run", 0, 0.0, timing.get("build", 0.0), 0)
    return TrajectoryResult(
        status=status, message=message, targets_m=targets, loads_N=loads, safety_factor=sf,
        motor_angles_rad=nan, rigid_motor_angles_rad=nan, spring_angles_rad=np.full((n, robot.structure.n_springs), np.nan),
        ee_position_m=nan, link_moments_Nm=np.full((n, 2), np.nan), motor_torques_Nm=nan,
        min_pressure_kPa=math.nan, pressure_kPa=math.nan, recommended_pressure_kPa=None,
        peak_moment_Nm=math.nan, peak_sample=None, peak_link=None, max_motor_step_rad=math.nan,
        verification=None, solver=info, timing_s=timing,
        spring_names=robot.structure.spring_names,
    )
