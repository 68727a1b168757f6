"""The maximum payload at a target: the payload NLP from every branch, verified, its limit named.

For each distinct stable branch of the pose at the preload (the pose job's global search),
the payload NLP (:mod:`inflarm_opt.payload.problem`) pushes the payload s along the direction
until a limit stops it; each answer is re-checked in numpy (reach, equilibrium under the total
load, wrinkling at the pressure, the motor torque and joint limits, stability); the largest
verified s is returned. Its limit is the one with the smallest relative slack; a pose search at
1 % more payload, and at each larger factor of :data:`BEYOND_LADDER`, must then find no answer
at that pressure (``maximal``): the payloads held need not form an interval (a branch that is
no stable equilibrium under the preload alone can hold more), and where one of those searches
holds, the NLP climbs from its pose.

Each answer is polished to the root of its active-set system (the equalities and its one
active limit at its bound, :mod:`inflarm_opt.payload.problem`); a map continues a branch's
payload from a grid neighbour's by Newton on that system, kept where the root is a KKT point
of the payload NLP (:func:`newton_on_active`).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..core import results as R
from ..core.angles import angle_gap
from ..core.errors import TaskError, as_float, as_vector3
from ..core.status import Status
from ..core.verify import ATOL_BOUND, Verification, verify_pose
from ..forward.problem import equilibrium
from ..model import kinematics as kin
from ..model import statics
from ..model.link import STANDARD_GRAVITY_M_PER_S2
from ..model.robot import Robot, require_robot
from ..pose.search import mirror
from ..pose.solve import MOTOR_NAMES, searched_holds, solve_pose
from .problem import (
    STABILITY_MINOR,
    active_layout,
    active_newton,
    build_payload_nlp,
    limit_bounds,
    minors,
)
from .result import PayloadResult

#: Standard gravity, m/s^2: a vertical payload in kg.
G = STANDARD_GRAVITY_M_PER_S2
#: A limit whose relative slack is below this is active.
ACTIVE_SLACK = 1e-6
#: The payload beyond the answer that a pose search must find infeasible (1 %).
BEYOND = 1.01
#: ... and these larger factors (the pose job's search alone, batched): on soft arms the held
#: payloads form islands, a branch stable only under loads well above the NLP's answer (one
#: held 26.91 N, nothing at 1.01-1.1x, 1.15-1.2x again; another 30.40 N, then 1.05-1.1x).
BEYOND_LADDER = (1.05, 1.1, 1.2, 1.35, 1.5, 2.0)
#: A branch whose motor angles are a kept branch's mirror image to this (rad) is not solved.
MIRROR_ATOL_RAD = 1e-6
#: Two branches' payloads within this (relative) are a tie, won by the first in the pose's
#: order: a mirror pair holds the same payload, and the map's continued Newton and the job's
#: IPOPT round it differently (9.851722994766549 against ...547 N picked the other mirror).
PAYLOAD_TIE_RTOL = 1e-9
#: An entry of the limits vector sits on its bound when its slack, over max(1, |bound|), is
#: below this; the active set is clear (one entry) when every other slack is above
#: :data:`CLEAR_SLACK`.
ACTIVE_ENTRY, CLEAR_SLACK = 1e-6, 1e-4
#: A root of the active-set system must have residuals below this, and the other limits
#: hold to this (relative to max(1, |bound|)).
ACTIVE_RESIDUAL, LIMIT_TOL = 1e-10, 1e-9


@dataclasses.dataclass(frozen=True)
class BranchAnswer:
    """One branch's payload answer, for the next grid point to continue: q (n_joints,) and s,
    the active entry of the limits vector and its bound (None: no single active limit)."""

    q: np.ndarray
    s: float
    entry: tuple | None


def _active_par(robot, target, f0, d, p, sf, entry):
    st = robot.structure
    lay = active_layout(st)
    sel = np.zeros(lay.slice("select").stop - lay.slice("select").start)
    j, bound = (0, 0.0) if entry is None else entry[:2]
    sel[j] = 1.0
    return lay.pack(robot=robot.vector, target=target, preload=f0, direction=d, pressure=p,
                    safety_factor=sf, select=sel, bound=bound)


def _limits_at(robot, x, par):
    G, nu = active_newton(robot.structure)[1](x, par)
    return np.asarray(G, float).ravel(), float(nu)


def active_entry(robot, q, s, target, f0, d, p, sf):
    """(index, bound, side) of the one limit the answer (q, s) sits on (side +1: an upper
    bound, -1: a lower one), or None when none or more than one is (a fold: 'reach')."""
    lo, hi = limit_bounds(build_payload_nlp(robot.structure, True), robot)
    G, _ = _limits_at(robot, np.append(q, s), _active_par(robot, target, f0, d, p, sf, None))
    with np.errstate(invalid="ignore"):
        below = np.where(np.isfinite(lo), (G - lo) / np.maximum(1.0, np.abs(lo)), np.inf)
        above = np.where(np.isfinite(hi), (hi - G) / np.maximum(1.0, np.abs(hi)), np.inf)
    slack = np.concatenate([below, above])
    order = np.argsort(slack)
    if not slack[order[0]] <= ACTIVE_ENTRY or not slack[order[1]] > CLEAR_SLACK:
        return None
    k = int(order[0])
    n = len(G)
    return (k, float(lo[k]), -1) if k < n else (k - n, float(hi[k - n]), 1)


def newton_on_active(robot, x0, entry, target, f0, d, p, sf):
    """The root (q, s) of the active-set system for ``entry`` from x0 = [q; s], when it is a
    KKT point of the payload NLP (the entry's multiplier positive, every limit held), else
    None (:mod:`inflarm_opt.payload.problem`)."""
    j, bound, side = entry
    par = _active_par(robot, target, f0, d, p, sf, entry)
    x, r = active_newton(robot.structure)[0](np.asarray(x0, float), par)
    x, r = np.asarray(x, float).ravel(), float(r)
    if not (np.all(np.isfinite(x)) and r <= ACTIVE_RESIDUAL):
        return None
    G, nu = _limits_at(robot, x, par)
    lo, hi = limit_bounds(build_payload_nlp(robot.structure, True), robot)
    tol = LIMIT_TOL * np.maximum(1.0, np.abs(np.where(np.isfinite(lo), lo, hi)))
    ok = np.all((G >= lo - tol) | ~np.isfinite(lo)) and np.all((G <= hi + tol) | ~np.isfinite(hi))
    if not (ok and np.isfinite(nu) and side * nu > 0 and x[-1] >= 0):
        return None
    return x[:-1], float(x[-1])


def solve_payload(robot: Robot, target_m, direction=None, preload_N=(0, 0, 0),
                  pressure_kPa=None, safety_factor: float = 1.0, *,
                  check_maximal: bool = True) -> PayloadResult:
    """The largest payload along ``direction`` the arm holds on ``target_m``.

    Parameters
    ----------
    robot : Robot
        The arm (its motor limits and ``motor_torque_limits_Nm`` are limits of the payload).
    target_m : (3,) array_like
        End-effector target in the base frame, m.
    direction : (3,) array_like, optional
        The payload's direction (scaled to unit length); default straight down: along the
        robot's gravity when it has one, else -z.
    preload_N : (3,) array_like, default zero
        A fixed load on top of which the payload comes, N.
    pressure_kPa : float, optional
        The operating pressure (default: the robot's maximum), kPa.
    safety_factor : float, default 1.0
        Each link must hold ``safety_factor * M <= M_w(p)``.
    check_maximal : bool, default True
        Run the pose job at 1 % more payload, and its search at the larger factors of
        :data:`BEYOND_LADDER` (``maximal``); False skips them (``maximal`` is then None), as a
        map's first pass does: the search costs more than the payload NLP when it fails.

    Returns
    -------
    PayloadResult
        ``payload_N`` (and ``payload_kg`` for a vertical direction), the ``active_limit``,
        the pose at the maximum, the verification; a status other than "solved" when even
        the preload cannot be held (the pose job's status, e.g. "pressure_exceeded").

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> r = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5])
    >>> print(r.status, r.active_limit, round(r.payload_N, 2), round(r.payload_kg, 3))
    solved wrinkling link 1 31.73 3.236
    """
    target, f0, d, p, sf = payload_inputs(robot, target_m, direction, preload_N, pressure_kPa,
                                          safety_factor)
    robot = robot.at_pressure(p)  # a stiffness table: the springs at k of this pressure
    t0 = time.perf_counter()
    base = solve_pose(operated_at(robot, p), target, f0, sf)
    return payload_from_pose(robot, base, d, p, sf, t0, check_maximal=check_maximal)


def payload_inputs(robot, target_m, direction, preload_N, pressure_kPa, safety_factor):
    """:func:`solve_payload`'s inputs checked: (target, preload, unit direction, pressure,
    safety factor)."""
    require_robot(robot)
    target, f0 = as_vector3(target_m, "target_m"), as_vector3(preload_N, "preload_N")
    d = robot.down if direction is None else as_vector3(direction, "direction")
    n = math.hypot(*d)  # scaled: a tiny direction does not underflow to zero
    if not n > 0:
        raise TaskError("must be a nonzero direction", key="direction")
    d = d / n
    sf = as_float(safety_factor, "safety_factor", minimum=1.0)
    hi = robot.pressure_range_kPa[1]
    p = hi if pressure_kPa is None else as_float(pressure_kPa, "pressure_kPa", above=0.0)
    why = robot.pressure_misfit(p)
    if why is not None:
        raise TaskError(why, key="pressure_kPa")
    return target, f0, d, p, sf


def payload_mass_kg(robot: Robot, direction, payload_N: float) -> float | None:
    """The payload as a mass, kg, when it pulls along gravity: s / |g| along the robot's
    gravity (when it has one), else s / 9.80665 for a vertical direction; None otherwise."""
    d = np.asarray(direction, float)
    g = float(np.linalg.norm(robot.gravity_m_per_s2))
    if g > 0:
        return payload_N / g if abs(float(d @ robot.down) - 1.0) <= 1e-12 else None
    return payload_N / G if abs(abs(d[2]) - 1.0) <= 1e-12 else None


def operated_at(robot: Robot, p: float) -> Robot:
    """The robot run at no more than ``p`` kPa (its range and tested pressures cut there, and
    its ``operating_pressure_kPa``, when it has one, is ``p``: the job's pressure). At the
    range's lower end the range is [lo, lo + ATOL_BOUND]: a robot's range must not be empty,
    and the checks accept pressures within ATOL_BOUND of a bound anyway."""
    lo, hi = robot.pressure_range_kPa
    op = {} if robot.operating_pressure_kPa is None else \
        {"operating_pressure_kPa": float(min(max(p, lo), hi))}
    if p >= hi:
        return robot.with_pressures(**op) if op else robot
    return robot.with_pressures(
        pressure_range_kPa=(lo, max(p, lo + ATOL_BOUND)),
        tested_pressures_kPa=tuple(x for x in robot.tested_pressures_kPa if x <= p), **op)


#: At most this many climbs from a pose that holds more than the payload NLP's answer (each at
#: most doubles it: 3 had ended at 1.636 N where 22.98 N are held); climbs that still end below
#: a held load (1 % a climb where the NLP from the pose gains nothing) give way to the pose
#: job's bisection along the direction.
MAX_CLIMBS = 8


def beyond_loads(f0, d, s: float, ladder: bool = True):
    """The loads of the checks beyond the payload ``s``: (factors, (n, 3) loads), 1 % more
    first, then (``ladder``) :data:`BEYOND_LADDER`."""
    factors = (BEYOND, *BEYOND_LADDER) if ladder else (BEYOND,)
    return factors, np.array([f0 + f * max(s, 1e-9) * d for f in factors])


#: A map checks the whole ladder beyond a point's payload when some link can bend at least
#: this far (rad, one plane, every hinge of the link at M_w(p) / safety factor): the arms
#: whose held payloads were found in islands bend 0.46-0.74 rad so; the article's arm 0.14 rad
#: at 60 kPa, where the ladder changed none of 900 points of a payload plane and doubled its
#: cost. Elsewhere a map checks 1 % more only, unless the robot has motor limits (the payload
#: job always checks the ladder).
LADDER_BEND_RAD = 0.25


def bends_far(robot: Robot, p: float, sf: float) -> bool:
    """Whether some link of ``robot`` bends :data:`LADDER_BEND_RAD` or more in one plane with
    every hinge of it at M_w(p) / ``sf`` (the sum of M_w / k over the link's springs in that
    plane)."""
    st = robot.structure
    mw = np.asarray(statics.wrinkling_moments(robot, p), float).ravel() / sf
    k = np.broadcast_to(np.asarray(robot.params.k, float), (st.n_springs,))
    plane = [st.roles[j][3] for j in st.spring_joints]
    bend = {}
    for i, (lk, pl) in enumerate(zip(st.spring_link, plane)):
        bend[lk, pl] = bend.get((lk, pl), 0.0) + mw[lk] / k[i]
    return max(bend.values()) >= LADDER_BEND_RAD


def _held_beyond(at_p: Robot, target, f0, d, s: float, sf: float):
    """(the pose job's answer, its factor) at the smallest factor beyond ``s`` that the robot
    holds (:func:`beyond_loads`: the pose job itself at 1 % more, its search alone at the
    larger factors, all of them in one batch), else (the 1 % answer, None)."""
    factors, loads = beyond_loads(f0, d, s)
    first = solve_pose(at_p, target, loads[0], sf)
    if first.ok:
        return first, factors[0]
    held = searched_holds(at_p, [target] * (len(factors) - 1), loads[1:], sf)
    for f, load, h in zip(factors[1:], loads[1:], held):
        if h:
            r = solve_pose(at_p, target, load, sf)
            if r.ok:
                return r, f
    return first, None


def payload_from_pose(robot: Robot, base, d, p: float, sf: float, t0: float, *,
                      check_maximal: bool = True, previous: dict | None = None,
                      answers: dict | None = None) -> PayloadResult:
    """The rest of :func:`solve_payload` once the pose at the preload (``base``, the pose
    job's answer on :func:`operated_at` the pressure, with its alternatives) is known: the
    payload NLP from each of its branches (mirrors skipped), the best verified answer.

    ``previous``: {branch: BranchAnswer} of a neighbouring grid point, continued where a
    branch has one (a map); ``answers``, a dict to fill with this point's."""
    target, f0 = base.target_m, base.load_N
    st = robot.structure
    best, solves, note = None, 0, ""
    if not base.ok:  # the preload alone cannot be held at this pressure
        what = f"the preload cannot be held at {p:g} kPa"  # (the reach is no pressure's)
        if base.status == Status.UNREACHABLE:
            what = "the target is out of reach" + (" under the preload" if np.any(f0) else "")
        failed = _failed(robot, target, d, f0, p, sf, base.status, f"{what}: {base.message}",
                         t0, base)
        if base.status != Status.JOINT_LIMITS:
            return failed
        # outside the motor limits under the preload alone: the payload bends the links, and
        # a larger load may need angles within them (an elbow at -140.9 deg for 0 N, within
        # its 140 deg at 5-41 N): the pose job along the direction, bisected
        got = _bisected_payload(robot, target, f0, d, p, sf, JOINT_LIMIT_HALVINGS)
        if got[0] is None:
            return dataclasses.replace(failed, solver=_ran(failed.solver, got[-1]))
        best, solves = got[:-1], got[-1]
        note = (f"; the preload alone is not held ({base.status}: its angles are outside the"
                " motor limits): the payload is the pose job's along the direction, bisected")
    starts = [] if best is not None else _payload_starts(robot, base)
    for name, q0 in starts:
        q, s, ver, stats, n, answer = _payload_on_branch(
            robot, q0, target, f0, d, p, sf, None if previous is None else previous.get(name),
            [o for other, o in starts if other != name])
        solves += n
        if answers is not None and ver.ok:
            answers[name] = answer
        if ver.ok and (best is None or s > best[1] * (1.0 + PAYLOAD_TIE_RTOL)):
            best = (name, s, q, ver, stats)  # (a tie, e.g. a mirror pair: the first branch)
    if best is None:  # the NLP verified nowhere: the pose job along the direction, bisected
        got = _bisected_payload(robot, target, f0, d, p, sf)
        solves += got[-1]
        if got[0] is not None:
            best = got[:-1]
    if best is None:
        failed = _failed(robot, target, d, f0, p, sf, Status.NOT_CONVERGED,
                         f"no payload NLP answer verified from {len(starts)} branch(es), nor a"
                         " bisection of the pose job along the direction", t0, base)
        return dataclasses.replace(failed, solver=_ran(failed.solver, solves))
    name, s, q, ver, stats = best
    maximal = None
    # a map skips the 1 % check (a pose solve a point) unless no limit binds: a maximum where
    # none does is the NLP stopped short (or the arm at full reach), worth the check
    slack = _slack(robot, q, f0 + s * d, p, sf, d)
    if check_maximal or _active(slack) == "reach":
        at_p = operated_at(robot, p)
        beyond, factor = _held_beyond(at_p, target, f0, d, s, sf)
        # a pose beyond: the NLP stopped at a lesser maximum (it may leave its branch, or a
        # branch unstable under the preload holds more); climb from that pose, as long as each
        # climb verifies and holds more (the pose itself when the NLP from it does not)
        for _ in range(MAX_CLIMBS):
            if factor is None:
                break
            qb = st.assemble(beyond.motor_angles_rad, beyond.spring_angles_rad)
            sb = factor * max(s, 1e-9)
            q2, s2, ver2, stats2, n, _ = _payload_on_branch(robot, qb, target, f0, d, p, sf,
                                                            s0=sb)
            solves += n
            if not (ver2.ok and s2 > sb):
                q2, s2, stats2 = qb, sb, {"return_status": "pose search", "iter_count": 0}
                ver2 = verify_pose(robot, qb, p, target, f0 + sb * d, sf)
                if not ver2.ok:
                    break
            name, s, q, ver, stats = beyond.branch, s2, q2, ver2, stats2
            slack = _slack(robot, q, f0 + s * d, p, sf, d)
            beyond, factor = _held_beyond(at_p, target, f0, d, s, sf)
        if factor is not None:  # the climbs crept (1 % a climb where the NLP from the pose
            # gains nothing: 0.956 N after 30, where about 18 N are held): the pose job along
            # the direction, bisected, when it holds more
            got = _bisected_payload(robot, target, f0, d, p, sf)
            solves += got[-1]
            if got[0] is not None and got[1] > s:
                name, s, q, ver, stats = got[:-1]
                slack = _slack(robot, q, f0 + s * d, p, sf, d)
                beyond, factor = _held_beyond(at_p, target, f0, d, s, sf)
        maximal = factor is None
    if not check_maximal:
        maximal = None
    active = _active(slack)
    msg = (f"the arm holds {s:.4g} N along {np.array2string(d, precision=3)} on the target at"
           f" {p:g} kPa (branch '{name}'), limited by {active}{note}")
    if maximal is False:
        msg += (f"; warning: a pose search at {factor:g}x finds an answer on branch"
                f" '{beyond.branch}' (the maximum may be larger there)")
    wall = time.perf_counter() - t0
    how = {"active-set Newton": "newton (active set)", "pose bisection": "pose bisection",
           "pose search": "pose search"}
    info = R.SolverInfo(how.get(stats.get("return_status"), "ipopt"),  # the best branch's path
                        str(stats.get("return_status", "unknown")),
                        int(stats.get("iter_count", -1)), wall, 0.0, solves)
    return PayloadResult(
        spring_names=robot.structure.spring_names,
        status=Status.SOLVED, message=msg, target_m=target, direction=d, preload_N=f0,
        pressure_kPa=p, safety_factor=sf, payload_N=s, payload_kg=payload_mass_kg(robot, d, s),
        active_limit=active, slack=slack, load_N=f0 + s * d,
        motor_angles_rad=statics.motor_angles(q, robot.structure),
        spring_angles_rad=statics.spring_angles(q, robot.structure),
        ee_position_m=kin.forward_kinematics(q, kin.flexible_dh(robot)),
        motor_torques_Nm=statics.motor_load_torques(robot, q, f0 + s * d),
        link_moments_Nm=statics.link_moments(robot, q),
        wrinkling_moments_Nm=statics.wrinkling_moments(robot, p), branch=name,
        maximal=maximal, verification=ver, solver=info,
        preload_min_pressure_kPa=float(base.min_pressure_kPa)
        if np.isfinite(base.min_pressure_kPa) else None,
        unbound_limits=tuple(sorted(getattr(slack, "unbound", ()))))


#: A preload outside the motor limits probes a moment's worth of payload (M_w / reach) and at
#: most this many halvings of it: a small load bends the links too little to bring the angles
#: into the limits (a map's point that holds nothing costs 4 failing pose solves, not 25).
JOINT_LIMIT_HALVINGS = 3

#: The pose-job bisection (the NLP's fallback) stops when its bracket is this narrow,
#: relative.
BISECTION_RTOL = 1e-7


def _payload_starts(robot, base) -> list:
    """(branch, q) of the preload's pose answer and its alternatives, a kept one's mirror
    left out."""
    st, f0 = robot.structure, base.load_N
    starts = [(base.branch, st.assemble(base.motor_angles_rad, base.spring_angles_rad))]
    for a in base.alternatives:
        q = equilibrium(robot, a.motor_angles_rad, f0)[1]
        # without motor limits, a branch that is a kept one's mirror image (yaw + pi, shoulder
        # pi - angle, the rest negated: the same links in space) has the same moments,
        # |torques| and stiffness under any load, so the same maximum: it is not solved again
        if robot.motor_limits_rad is None and any(
                angle_gap(statics.motor_angles(mirror(st, q0), st),
                          statics.motor_angles(q, st)) <= MIRROR_ATOL_RAD for _, q0 in starts):
            continue
        starts.append((a.branch, q))
    return starts


def _bisected_payload(robot, target, f0, d, p, sf, halvings=None):
    """(branch, s, q, verification, stats, pose solves) of the largest payload the pose job
    holds along ``d`` (at ``p``), by doubling then bisection from the preload (which holds):
    the fallback where no payload NLP answer verifies (IPOPT stopping short of the stability
    minors' answer). Assumes the payloads held form an interval from 0, as the NLP does not;
    (None, ..., solves) when not even a first step holds. ``halvings``: at most this many
    halvings of a first step that is not held (None: down to 1e-6 N)."""
    rob = operated_at(robot, p)
    solves = 0

    def held(s):
        nonlocal solves
        solves += 1
        r = solve_pose(rob, target, f0 + s * d, sf)
        return r if r.ok else None

    lo, r_lo = 0.0, None
    hi = float(np.max(statics.wrinkling_moments(robot, p))) / robot.reach_m  # a moment's worth
    while (r := held(hi)) is not None and hi < MAX_BISECTION_N:
        lo, r_lo, hi = hi, r, 2.0 * hi
    smallest = 1e-6 if halvings is None else hi * 0.5 ** halvings
    while r_lo is None and hi > smallest * (1 + 1e-12):  # the first step too big: shrink it
        hi *= 0.5
        if (r := held(hi)) is not None:
            lo, r_lo = hi, r
            hi *= 2.0
    if r_lo is None:
        return None, None, None, None, None, solves
    while hi - lo > BISECTION_RTOL * hi:
        mid = 0.5 * (lo + hi)
        if (r := held(mid)) is not None:
            lo, r_lo = mid, r
        else:
            hi = mid
    st = robot.structure
    q = st.assemble(r_lo.motor_angles_rad, r_lo.spring_angles_rad)
    ver = verify_pose(robot, q, p, target, f0 + lo * d, sf)
    if not ver.ok:
        return None, None, None, None, None, solves
    stats = {"return_status": "pose bisection", "iter_count": solves}
    return r_lo.branch, lo, q, ver, stats, solves


#: The bisection's doubling stops here, N.
MAX_BISECTION_N = 1e5


def _payload_on_branch(robot, q0, target, f0, d, p, sf, previous: BranchAnswer | None = None,
                       others=(), s0: float = 0.0):
    """The payload from one branch: (q, s, verification, stats, IPOPT solves, BranchAnswer).

    With ``previous`` (a neighbouring grid point's answer on this branch, with one active
    limit), Newton on the active-set system from it first: kept when its root is a KKT point
    that verifies and whose motor angles are nearer this branch's start ``q0`` than the other
    branches' starts ``others`` (a root of another branch is not this one's continuation).

    Else the payload NLP: first without the stability minors (kept when its answer verifies
    and its minors satisfy the bound, so the full NLP's extra constraints are inactive there:
    the same maximum), else the full NLP; its answer is then polished to the active-set
    system's root (the same maximum to round-off, the same number whichever way a point was
    reached)."""
    def checked(q, s):
        return verify_pose(robot, q, p, target, f0 + s * d, sf)

    if previous is not None and previous.entry is not None:
        got = newton_on_active(robot, np.append(previous.q, previous.s), previous.entry,
                               target, f0, d, p, sf)
        st = robot.structure
        if got is not None and others:
            m = statics.motor_angles(got[0], st)
            own = angle_gap(m, statics.motor_angles(q0, st))
            if any(angle_gap(m, statics.motor_angles(o, st)) < own for o in others):
                got = None  # nearer another branch's start: that branch's root, not this one's
        if got is not None:
            ver = checked(*got)
            if ver.ok:
                return (*got, ver, {"return_status": "active-set Newton", "iter_count": 0}, 0,
                        BranchAnswer(got[0], got[1], previous.entry))

    def solve(stability):
        nlp = build_payload_nlp(robot.structure, stability)
        x, stats = nlp.solve_payload(np.append(q0, s0), robot, target, f0, d, p, sf)
        q, s = x[:-1], float(x[-1])
        return q, s, checked(q, s), stats

    q, s, ver, stats = solve(False)
    n = 1
    if not (ver.ok and np.all(minors(robot, q, f0 + s * d) >= STABILITY_MINOR)):
        q, s, ver, stats = solve(True)
        n = 2
    entry = active_entry(robot, q, s, target, f0, d, p, sf) if ver.ok else None
    if entry is not None:
        got = newton_on_active(robot, np.append(q, s), entry, target, f0, d, p, sf)
        polished = None if got is None else checked(*got)
        if polished is not None and polished.ok:
            (q, s), ver = got, polished
        else:
            entry = None
    return q, s, ver, stats, n, BranchAnswer(q, s, entry)


class Slacks(dict):
    """:func:`_slack`'s numbers by limit; ``unbound``: the limits on their bound that bind
    nothing (a motor the target holds on its limit), never named as the payload's limit."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.unbound = set()


def _active(slack: dict) -> str:
    """The binding limit of :func:`_slack`'s numbers, "reach" when none binds."""
    free = getattr(slack, "unbound", set())
    live = {k: v for k, v in slack.items() if k not in free}
    return min(live, key=live.get) if live and min(live.values()) <= ACTIVE_SLACK \
        else "reach"


def _slack(robot, q, f, p, sf, direction=None) -> Slacks:
    """Every limit's relative slack at the answer: wrinkling per link, torque per motor (with
    limits), the motor limits (per motor, over the limits' span; those on their bound that
    more payload along ``direction`` does not push out in ``unbound``), the floor, stability
    (the smallest of the stiffness's leading minors over k_mean^i, above STABILITY_MINOR). A
    spring at +-90 deg is the link folding: "reach", as when no bound is active."""
    mw = statics.wrinkling_moments(robot, p) / sf
    m = statics.link_moments(robot, q)
    out = Slacks({f"wrinkling link {i + 1}": float((mw[i] - m[i]) / mw[i])
                  for i in range(len(m))})
    if robot.motor_torque_limits_Nm is not None:
        tau = np.abs(statics.motor_load_torques(robot, q, f))
        for i, lim in enumerate(robot.motor_torque_limits_Nm):
            out[f"torque {MOTOR_NAMES[i]}"] = float((lim - tau[i]) / lim)
    st = robot.structure
    if robot.motor_limits_rad is not None:
        qm = statics.motor_angles(q, st)
        gaps = [float(min(qm[i] - a, b - qm[i]) / (b - a))
                for i, (a, b) in enumerate(robot.motor_limits_rad)]
        # on its limit, a motor binds only if more payload pushes it out
        rate = _motor_rates(robot, q, f, direction) if min(gaps) <= ACTIVE_SLACK else None
        for i, (a, b) in enumerate(robot.motor_limits_rad):
            name = f"motor limit {MOTOR_NAMES[i]}"
            out[name] = gaps[i]
            if rate is not None and gaps[i] <= ACTIVE_SLACK:
                out_of = -rate[i] if qm[i] - a <= b - qm[i] else rate[i]
                if not out_of > MOTOR_RATE_RAD_PER_N:  # (the target fixes it there, or more
                    out.unbound.add(name)              # payload moves it in)
    clear = _floor_clearance(robot, q)
    if clear is not None:  # relative to the arm's reach
        out["floor"] = float(clear / robot.reach_m)
    # the NLP bounds the stiffness's leading minors over k_mean^i below by STABILITY_MINOR:
    # its slack is the smallest minor's (the smallest eigenvalue over k_mean is larger, about
    # 1e-5 where a minor is on its bound, and had named such payloads "reach")
    out["stability"] = float(np.min(minors(robot, q, f)) - STABILITY_MINOR)
    return out


#: A motor on its limit binds the payload only if more payload moves it outward faster than
#: this, rad/N (a yaw the target fixes at -180 deg, on its limit, binds nothing).
MOTOR_RATE_RAD_PER_N = 1e-9


def _motor_rates(robot, q, f, direction):
    """d q_m / d s (n_motors,) along the branch at q under load f (the payload s along
    ``direction``): the square system's implicit derivative, by a Newton solve at s + ds (N)
    from q; None without a direction or when Newton does not converge there."""
    from ..pose.search import CONVERGED_RESIDUAL, newton

    if direction is None:
        return None
    ds = 1e-6 * max(1.0, float(np.linalg.norm(f)))
    target = statics.ee_position(robot, q)
    Q, res = newton(robot, np.asarray(q, float)[None, :], target, f + ds * np.asarray(direction))
    if not res[0] <= CONVERGED_RESIDUAL:
        return None
    st = robot.structure
    return (statics.motor_angles(Q[0], st) - statics.motor_angles(q, st)) / ds


#: A point of the arm this close (m) to the end effector is pinned with it on the target.
PINNED_M = 1e-9


def _floor_clearance(robot, q) -> float | None:
    """The lowest height above the floor (m) of the points the floor holds that the target
    does not pin: the end effector, and a point mass on it, stay on the target whatever the
    payload, so a target on the floor leaves the floor a limit of nothing (it was named the
    limit at a clearance of -6e-13 m). None: no floor, or no point it could stop."""
    if robot.floor_z_m is None:
        return None
    pts = statics.floor_positions(robot, q)
    ee = statics.ee_position(robot, q)
    free = np.linalg.norm(pts - ee, axis=-1) > PINNED_M
    return float(np.min(pts[free, 2]) - robot.floor_z_m) if free.any() else None


def _ran(info: R.SolverInfo, solves: int) -> R.SolverInfo:
    """A failure's report after ``solves`` solves (payload NLPs, the bisection's poses) that
    verified nothing."""
    if not solves:
        return info
    return dataclasses.replace(info, name="ipopt", return_status="no verified answer",
                               solves=int(solves))


def _failed(robot, target, d, f0, p, sf, status, msg, t0, base=None) -> PayloadResult:
    """No payload answer. ``base``, the pose job's answer at the preload (when it ran): its
    numbers stay in the result (the preload's pose, torques, moments and minimum pressure),
    the diagnosis a user reads; without an equilibrium of its own they are NaN."""
    nan3 = np.full(3, np.nan)
    ns = robot.structure.n_springs
    ver = Verification(math.inf, math.inf, math.inf, False, False)
    info = R.SolverInfo("none", "not run", 0, time.perf_counter() - t0, 0.0, 0)
    pose = {"load_N": nan3, "motor_angles_rad": nan3, "spring_angles_rad": np.full(ns, np.nan),
            "ee_position_m": nan3, "motor_torques_Nm": nan3,
            "link_moments_Nm": np.full(robot.structure.n_links, np.nan), "branch": "none",
            "verification": ver, "preload_min_pressure_kPa": None}
    if base is not None and np.all(np.isfinite(base.motor_angles_rad)):
        pose = {"load_N": np.asarray(f0, float), "motor_angles_rad": base.motor_angles_rad,
                "spring_angles_rad": base.spring_angles_rad, "ee_position_m": base.ee_position_m,
                "motor_torques_Nm": base.motor_torques_Nm, "link_moments_Nm": base.link_moments_Nm,
                "branch": base.branch, "verification": base.verification,
                "preload_min_pressure_kPa": float(base.min_pressure_kPa)
                if np.isfinite(base.min_pressure_kPa) else None}
    return PayloadResult(
        spring_names=robot.structure.spring_names,
        status=status, message=msg, target_m=target, direction=d, preload_N=f0,
        pressure_kPa=p, safety_factor=sf, payload_N=math.nan, payload_kg=None,
        active_limit="none", slack={},
        wrinkling_moments_Nm=statics.wrinkling_moments(robot, p), maximal=None, solver=info,
        **pose)
