"""The global search of a pose: every stable equilibrium on the target that the seeds reach.

With three motors the pose is a square system in the joint angles q (n_joints unknowns):

    fk(q) - target = 0                          (3)
    k q_k - J_k(q)^T f_e = 0                    (one per spring)

and the pressure does not enter it (one stiffness per spring), so every solution has its own
minimum pressure in closed form from its link moments. The search solves the system by Newton
from a deterministic seed set, in a few batched calls (:data:`NEWTON_STEPS` Newton steps
written out in one Function, compiled to C by :mod:`inflarm_opt.core.compiled`, mapped over
the seeds), and keeps the distinct admissible solutions:

* the rigid arm's inverse-kinematics branches (up to 4), undeflected and after one fixed-point
  step of the springs (:func:`~inflarm_opt.model.statics.spring_step`);
* continuation in the load along each branch: the load grown in :data:`CONTINUATION_STEPS`
  steps from zero, each solve starting from the last;
* a sweep of :data:`YAW_SWEEP` yaw angles, at each the planar IK of the target's projection
  onto that vertical plane, elbow up and down, undeflected and after one spring step (the
  seeds near the yaw axis, where bending lets many yaws reach the target), and bent onto the
  target: the springs' least-energy deflection that closes the plane's sideways miss to
  first order (a soft spring bent out of the plane can hold the arm at a yaw off the
  target's: a family no undeflected seed reaches; these rows get no mirror of their own, the
  sweep's plane at yaw + pi is bent too);
* ``extra_seeds`` quasi-random motor-angle triples (a Halton sequence over whole turns),
  undeflected (default :data:`DEFAULT_EXTRA_SEEDS`);
* the mirror image of every other solution (yaw + pi, shoulder pi - angle, the rest negated),
  which is an equilibrium of the same pressure, polished by Newton.

A solution is kept when Newton converged (residuals below 1e-10), every spring is within
+-90 deg and the equilibrium is stable; two solutions are the same when their joint angles
agree to :data:`SAME_SOLUTION_RAD` (motor angles modulo whole turns). One search is
:func:`seed_count` Newton starts in 7 batched calls; ``scripts/bench_pose.py`` times it against
the local solve.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.angles import TURN, halton, into_limits, wrap_angle
from ..core.compiled import Compiled, compiled, newton_steps
from ..core.errors import TaskError
from ..core.nlp import evaluate_batch, with_robot
from ..model import kinematics as kin
from ..model import statics
from ..model.params import params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure

#: Quasi-random seeds beyond the rigid branches and the yaw sweep, by default.
DEFAULT_EXTRA_SEEDS = 16
#: Yaw angles of the sweep: at each, the planar two-link IK of the target's projection onto
#: that vertical plane, elbow up and down (the seeds that find equilibria near the yaw axis,
#: where out-of-plane bending lets many yaws reach the target).
#: 12 (30 deg apart), not 8: a family bent between two planes 45 deg apart was found for 4 of
#: 9 loads within 0.1 % of each other (springs of 25 / 40 Nm/rad; its Newton basin from their
#: seeds is fractal), and for all 9 with 12 (188 starts a search, 148 before).
YAW_SWEEP = 12
#: Load fractions of the continuation from the unloaded arm.
CONTINUATION_STEPS = (0.25, 0.5, 0.75, 1.0)
#: A seed whose residual (Nm and m) is above this after a round of Newton steps goes on.
NEWTON_ABSTOL = 1e-12
#: A converged seed must have residuals below this (the verification re-checks to 1e-9).
CONVERGED_RESIDUAL = 1e-10
#: Two solutions closer than this (rad, motor angles wrapped) are the same equilibrium.
SAME_SOLUTION_RAD = 1e-6


@functools.lru_cache(maxsize=32)
def layout(structure: Structure):
    return with_robot(structure, ("target", 3), ("load", 3))


#: Newton steps written out in one compiled Function; a seed not converged after them gets
#: another round, up to :data:`NEWTON_ROUNDS` (24 steps, as the old rootfinder's 25).
NEWTON_STEPS = 8
NEWTON_ROUNDS = 3


def residual_function(structure: Structure) -> ca.Function:
    """The pose's square system g(q; par) = [p_e(q) - target; k q_k - J_k^T f] (SX)."""
    q = ca.SX.sym("q", structure.n_joints)
    par = ca.SX.sym("par", layout(structure).size)
    b = layout(structure).unpack(par)
    arm = params_from_vector(structure, b["robot"])
    g = ca.vertcat(statics.ee_position(arm, q) - b["target"],
                   statics.equilibrium_residual(arm, q, b["load"]))
    return ca.Function("pose_residual", [q, par], [ca.cse(g)])


def newton_source(structure: Structure) -> ca.Function:
    """(q0, par) -> (q, max |residual|) after :data:`NEWTON_STEPS` Newton steps on the pose's
    square system (SX); par is :func:`layout`'s."""
    return newton_steps("pose_newton", residual_function(structure), NEWTON_STEPS)


@functools.lru_cache(maxsize=8)
def newton_function(structure: Structure) -> Compiled:
    """:func:`newton_source`, compiled (:mod:`inflarm_opt.core.compiled`; a run that finds
    the library does not build the SX graph)."""
    return compiled(factory=lambda: newton_source(structure), name="pose_newton",
                    recipe=("pose_newton", structure, NEWTON_STEPS))


def newton_path(structure: Structure) -> str:
    """"compiled C" or "in-process": how the pose's Newton steps run now."""
    return newton_function(structure).path


@dataclass(frozen=True)
class Candidate:
    """One distinct admissible equilibrium on the target.

    ``label`` names the seed that found it first (a rigid branch, its continuation, or
    ``search #i``); ``q`` the joint angles (motor angles shifted by whole turns into the motor
    limits where they fit); ``margin`` the smallest stiffness eigenvalue, Nm/rad.
    """

    label: str
    q: np.ndarray
    margin: float


def newton(robot, Q0, target, load, steps_out=None):
    """Newton from each row of Q0 (M, n_joints), batched; the seeds not converged after a
    round of :data:`NEWTON_STEPS` go on, up to :data:`NEWTON_ROUNDS` rounds. Returns
    (Q (M, n), residual max (M,)), the residual the compiled steps end on (inf: no answer;
    the callers' numpy verification re-checks every answer they keep); ``steps_out`` (an (M,)
    int array), when given, receives the Newton steps each seed took."""
    st = robot.structure
    fn = newton_function(st).function
    M = Q0.shape[0]
    par = layout(st).pack_columns(M, target=target, load=np.atleast_2d(load), robot=robot.vector)
    X, r = evaluate_batch(fn, np.asarray(Q0, float).T, par)
    r = r.ravel()
    steps = np.full(M, NEWTON_STEPS)
    for _ in range(NEWTON_ROUNDS - 1):
        if r.max() <= NEWTON_ABSTOL:  # every seed converged (NaN: not; it goes on below)
            break
        more = np.flatnonzero(np.isfinite(r) & (r > NEWTON_ABSTOL))
        if not more.size:
            break
        Xm, rm = evaluate_batch(fn, X[:, more], par[:, more])
        X[:, more], r[more] = Xm, rm.ravel()
        steps[more] += NEWTON_STEPS
    if steps_out is not None:
        steps_out[...] = steps
    Q = X.T
    ok = np.isfinite(Q).all(axis=1) & np.isfinite(r)
    if ok.all():
        return Q, r
    return np.where(ok[:, None], Q, 0.0), np.where(ok, r, np.inf)


def _yaw_sweep(robot: Robot, target):
    """(labels, motor angles (2 YAW_SWEEP, 3)): planar IK in YAW_SWEEP vertical planes."""
    P = robot.params
    l1, l2 = float(P.length[0]), float(P.length[1])
    x, y, z = (float(v) for v in target)
    out, labels = [], []
    for i in range(YAW_SWEEP):
        yaw = -math.pi + TURN * i / YAW_SWEEP
        r = x * math.cos(yaw) + y * math.sin(yaw)  # the target projected onto that plane
        c3 = float(np.clip((r * r + z * z - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0))
        for sign, name in ((-1.0, "up"), (1.0, "down")):
            t3 = sign * math.acos(c3)
            t2 = math.atan2(z, r) - math.atan2(l2 * math.sin(t3), l1 + l2 * math.cos(t3))
            out.append((yaw, t2, t3))
            labels.append(f"yaw sweep {math.degrees(yaw):.0f} deg, elbow {name}")
    return labels, np.array(out)


def _seeds(robot: Robot, target, load, extra_seeds: int):
    """(labels, joint vectors (M, n)) of the direct seeds (not the continuation): the rigid
    branches and the yaw sweep, each undeflected and after one spring step, the sweep bent
    onto the target (:func:`_bent_springs`), then the extra quasi-random motor angles
    undeflected."""
    (labels, Q), = _seeds_many(robot, [target], load, extra_seeds)
    return labels, Q


@functools.lru_cache(maxsize=8)
def _halton_motors(n: int) -> np.ndarray:
    """The extra seeds' motor angles: n Halton points over whole turns (3 angles each)."""
    h = (halton(n, 3) - 0.5) * TURN
    h.setflags(write=False)
    return h


def _seeds_many(robot: Robot, targets, load, extra_seeds: int):
    """:func:`_seeds` of several targets, their spring steps in one batched evaluation."""
    st = robot.structure
    parts = []
    for target in targets:
        branches, reachable = kin.rigid_ik_branches(robot, target)
        motors, labels = [], []
        if reachable:
            motors += list(branches)
            labels += [f"{n} (direct)" for n in kin.BRANCH_NAMES]
        sweep_labels, sweep = _yaw_sweep(robot, target)
        motors += list(sweep)
        labels += sweep_labels
        if extra_seeds:
            motors += list(_halton_motors(int(extra_seeds)))
            labels += [f"search #{i}" for i in range(int(extra_seeds))]
        nb = (4 if reachable else 0) + len(sweep)  # these also start deflected by one step
        parts.append((labels, np.array(motors) if motors else np.zeros((0, 3)), nb,
                      len(sweep), np.asarray(target, float)))
    # one spring step for every target's deflected starts (each row its own arm and load),
    # and the sweep's rows bent onto their targets, from one Jacobian evaluation
    firsts = [st.assemble(qm[:nb], np.zeros((nb, st.n_springs))) for _, qm, nb, _, _ in parts]
    rows = np.vstack(firsts) if firsts else np.zeros((0, st.n_joints))
    J = statics.jacobian(robot, rows) if len(rows) else np.zeros((0, 6, st.n_joints))
    loads = np.repeat(_per_target(load, len(parts)), [nb for _, _, nb, _, _ in parts], axis=0)
    steps = statics.spring_step(robot, rows, loads, J) if len(rows) else rows
    out, at = [], 0
    for (labels, qm, nb, ns, target), Q0b in zip(parts, firsts):
        if not len(qm):
            out.append(([], np.zeros((0, st.n_joints))))
            continue
        Q0 = st.assemble(qm, np.zeros((len(qm), st.n_springs)))
        Q1 = st.assemble(qm[:nb], steps[at:at + nb])
        sw = slice(at + nb - ns, at + nb)  # the sweep's rows of this target
        Qb = st.assemble(qm[nb - ns:nb], _bent_springs(robot, Q0b[nb - ns:], J[sw], target))
        at += nb
        Q1[:, list(st.spring_joints)] = np.clip(Q1[:, list(st.spring_joints)],
                                                -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD)
        deflected = [f"{lb} (deflected start)" for lb in labels[:nb]]
        bent = [f"{lb}{BENT}" for lb in labels[nb - ns:nb]]
        out.append((labels[:nb] + deflected + bent + labels[nb:],
                    np.vstack([Q0[:nb], Q1, Qb, Q0[nb:]])))
    return out


#: The bent seeds' spring angles stay within this fraction of +-90 deg.
BENT_SEED_LIMIT = 0.8
#: The bent seeds' label suffix. Their roots get no mirror of their own in a fresh search: the
#: sweep's other planes (yaw + pi among them) are bent too, and find the mirror family
#: directly (16 Newton starts fewer).
BENT = " (bent onto the target)"


def _bent_springs(robot: Robot, Q, J, target) -> np.ndarray:
    """Spring angles (M, n_springs) that carry the undeflected rows Q (M, n) onto the target,
    to first order, with the least elastic energy: min sum k_i q_i^2 subject to
    u . J_k q_k = |miss|, the miss = target - p_e(Q) and u its direction (the yaw sweep's
    planes miss the target sideways; a soft spring bent out of the plane may hold the arm
    there: an equilibrium family that no undeflected seed reaches), i.e. q_i proportional to
    (u . J_i) / k_i. Clipped to :data:`BENT_SEED_LIMIT` of +-90 deg."""
    st = robot.structure
    miss = np.asarray(target, float) - statics.ee_position(robot, Q)
    dist = np.linalg.norm(miss, axis=1)
    u = miss / np.where(dist > 0, dist, 1.0)[:, None]
    lever = np.einsum("mi,mij->mj", u, J[:, :3, list(st.spring_joints)])  # u . J_i, m
    w = lever / np.asarray(robot.params.k, float)
    scale = dist / np.maximum((lever * w).sum(axis=1), 1e-12)
    lim = BENT_SEED_LIMIT * SPRING_LIMIT_RAD
    return np.clip(scale[:, None] * w, -lim, lim)


def mirror(structure: Structure, Q):
    """The arm's mirror image of joint vectors (..., n): yaw + pi, shoulder pi - angle, every
    other joint negated. It puts the end effector at the same point with the same link
    moments, so an equilibrium's mirror is an equilibrium of the same pressure (checked)."""
    M = -np.array(Q, float)
    m = list(structure.motor_joints)
    M[..., m[0]] = Q[..., m[0]] + math.pi
    M[..., m[1]] = math.pi - Q[..., m[1]]
    return M


def search(robot: Robot, target_m, load_N, extra_seeds: int = DEFAULT_EXTRA_SEEDS):
    """Every distinct admissible equilibrium on the target the seeds reach.

    Returns
    -------
    (stable, unstable, n_seeds): lists of :class:`Candidate` in seed order (the rigid
    branches first), the stable ones and the converged ones that fail only stability, and
    the number of Newton starts.
    """
    return search_many(robot, [target_m], load_N, extra_seeds)[0]


def search_many(robot: Robot, targets_m, load_N, extra_seeds: int = DEFAULT_EXTRA_SEEDS):
    """:func:`search` for several targets under one load (3,) or a load each (n_targets, 3),
    its Newton calls batched over all of them (every column's steps are independent, so each
    target gets the roots of its own search, bitwise; the stability margins agree to
    round-off). Returns one (stable, unstable, n_seeds) per target."""
    targets = [np.asarray(t, float) for t in targets_m]
    load = _per_target(load_N, len(targets))
    seeds = _seeds_many(robot, targets, load, extra_seeds)
    cont = _load_continuation_many(robot, targets, load)
    # the direct seeds of every target in one call
    Qd, res_d = _newton_rows(robot, [q for _, q in seeds], targets, load)
    rows, labels, starts = [], [], []
    nb, d_at = len(kin.BRANCH_NAMES), 0
    for (lab, q0), c in zip(seeds, cont):
        parts_q, parts_r, lb = [c[0]], [c[1]], list(c[2])
        parts_q.append(Qd[d_at:d_at + len(q0)])
        parts_r.append(res_d[d_at:d_at + len(q0)])
        d_at += len(q0)
        rows.append((np.vstack(parts_q), np.concatenate(parts_r)))
        labels.append(lb + lab)
        starts.append(len(rows[-1][0]) * 2 - sum(x.endswith(BENT) for x in labels[-1])
                      + (nb if len(c[2]) else 0) * (len(CONTINUATION_STEPS) - 1))
    return _with_mirrors(robot, targets, rows, labels, starts, load, skip_bent=True)


def continue_many(robot: Robot, targets_m, load_N, previous):
    """The search of each target continued from a neighbouring target's answers: Newton from
    the load continuation of the rigid branches (as in :func:`search_many`, so those roots get
    the same labels) and from every candidate of ``previous`` (its (stable, unstable) lists,
    labels inherited), then every row's mirror. Returns one (stable, unstable, n_seeds) per
    target, or None where the continuation breaks: the neighbour had no stable answer, the
    rigid arm's reach differs between the two, one of the neighbour's stable answers does not
    continue to a converged root within the spring limits, or fewer stable roots are kept
    than the neighbour had. The caller runs the full :func:`search_many` there."""
    st = robot.structure
    targets = [np.asarray(t, float) for t in targets_m]
    load = _per_target(load_N, len(targets))
    cont = _load_continuation_many(robot, targets, load)
    seeds = [np.array([c.q for c in s + u]) if s or u else np.zeros((0, st.n_joints))
             for s, u in previous]
    Qd, res_d = _newton_rows(robot, seeds, targets, load)
    rows, labels, starts, held, d_at = [], [], [], [], 0
    springs = list(st.spring_joints)
    for (stable0, unstable0), c, q0 in zip(previous, cont, seeds):
        k = len(q0)
        Q, r = Qd[d_at:d_at + k], res_d[d_at:d_at + k]
        d_at += k
        ns = len(stable0)
        ok = ns > 0 and len(c[2]) > 0 and bool(np.all(r[:ns] <= CONVERGED_RESIDUAL)) and \
            bool(np.all(np.abs(Q[:ns][:, springs]) <= SPRING_LIMIT_RAD))
        held.append(ok)
        rows.append((np.vstack([c[0], Q]), np.concatenate([c[1], r])))
        labels.append(list(c[2]) + [x.label for x in stable0 + unstable0])
        starts.append(len(c[0]) * len(CONTINUATION_STEPS) + 2 * k + len(c[0]))
    out = _with_mirrors(robot, targets, rows, labels, starts, load)
    return [o if h and len(o[0]) >= len(p[0]) else None
            for o, h, p in zip(out, held, previous)]


def _load_continuation_many(robot: Robot, targets, load):
    """Per target (Q (4 or 0, n), residuals, labels): the rigid branches with the load grown
    from zero in :data:`CONTINUATION_STEPS`, every reachable target's rows in each call."""
    st = robot.structure
    branch = [kin.rigid_ik_branches(robot, t) for t in targets]
    cont = [i for i, (_, ok) in enumerate(branch) if ok]
    empty = (np.zeros((0, st.n_joints)), np.zeros(0), ())
    out = [empty] * len(targets)
    if not cont:
        return out
    nb = len(kin.BRANCH_NAMES)
    Qc = np.vstack([st.assemble(branch[i][0], np.zeros((nb, st.n_springs))) for i in cont])
    Tc = np.repeat([targets[i] for i in cont], nb, axis=0)
    Fc = np.repeat(_per_target(load, len(targets))[cont], nb, axis=0)
    res_c = np.zeros(len(Qc))
    for s in CONTINUATION_STEPS:
        Qc, res_c = newton(robot, Qc, Tc, s * Fc)
    for k, i in enumerate(cont):
        out[i] = (Qc[k * nb:(k + 1) * nb], res_c[k * nb:(k + 1) * nb], kin.BRANCH_NAMES)
    return out


def _per_target(load, n: int) -> np.ndarray:
    """(n, 3): one load for each of n targets, from one (3,) for all or n rows."""
    load = np.asarray(load, float)
    if load.ndim == 2 and load.shape != (n, 3):
        raise TaskError(f"{load.shape[0]} loads for {n} targets", key="load_N")
    return np.broadcast_to(load, (n, 3))


def _newton_rows(robot: Robot, Q0s, targets, load):
    """Newton from every target's rows (a list of (M_i, n) arrays), in one call."""
    st = robot.structure
    Q0 = np.vstack(Q0s) if Q0s else np.zeros((0, st.n_joints))
    if not len(Q0):
        return Q0, np.zeros(0)
    counts = [len(q) for q in Q0s]
    T = np.repeat(targets, counts, axis=0)
    return newton(robot, Q0, T, np.repeat(_per_target(load, len(Q0s)), counts, axis=0))


def _mirror_label(label: str) -> str:
    return label[:-len(", mirrored")] if label.endswith(", mirrored") else f"{label}, mirrored"


def _with_mirrors(robot, targets, rows, labels, starts, load, skip_bent=False):
    """Every target's rows (Q, residuals) with their mirrors (polished by Newton in one call;
    ``skip_bent``: not the bent seeds' rows) kept by :func:`_keep_many`: one (stable,
    unstable, n_seeds) per target."""
    st = robot.structure
    masks = [np.array([not (skip_bent and x.endswith(BENT)) for x in lb], bool)
             for lb in labels]
    Qm, res_m = _newton_rows(robot, [mirror(st, q[m]) for (q, _), m in zip(rows, masks)],
                             targets, load)
    items, m_at = [], 0
    for (Q, res), lb, m in zip(rows, labels, masks):
        k = int(m.sum())
        items.append((np.vstack([Q, Qm[m_at:m_at + k]]),
                      np.concatenate([res, res_m[m_at:m_at + k]]),
                      lb + [_mirror_label(x) for x, keep in zip(lb, m) if keep]))
        m_at += k
    return [kept + (n,) for kept, n in zip(_keep_many(robot, items, load), starts)]


def _keep_many(robot, items, load):
    """(stable, unstable) :class:`Candidate` lists of each target's Newton answers, items =
    [(Q (rows in seed order, mirrors last), residuals, labels)], the stability margins of every
    target's distinct roots in one batched call."""
    st = robot.structure
    m = list(st.motor_joints)
    springs = list(st.spring_joints)
    firsts = []
    for Q, res, _ in items:
        conv = (res <= CONVERGED_RESIDUAL) & \
            (np.max(np.abs(Q[:, springs]), axis=1) <= SPRING_LIMIT_RAD)
        idx = np.flatnonzero(conv)
        Qk = Q[idx]
        Qk[:, m] = into_limits(wrap_angle(Qk[:, m]), robot.motor_limits_rad)
        # most seeds land on the same few roots to round-off: the first of each group of rows
        # equal to 1e-9 stands for it (in seed order), then the pairwise closeness decides
        keys = np.round(Qk / EXACT_GROUP_RAD) + 0.0  # + 0.0: -0.0 and 0.0 alike
        seen = {}
        for j, row in enumerate(map(bytes, keys)):
            seen.setdefault(row, j)
        first = np.fromiter(sorted(seen.values()), int, len(seen))
        firsts.append((Qk[first], idx[first]))
    allq = [q for q, _ in firsts if len(q)]
    loads = np.repeat(_per_target(load, len(firsts)), [len(q) for q, _ in firsts], axis=0)
    margins = statics.stability_margin(robot, np.vstack(allq), loads) if allq else np.zeros(0)
    out, at = [], 0
    for (Qk, idx), (_, _, labels) in zip(firsts, items):
        margin = margins[at:at + len(Qk)]
        at += len(Qk)
        stable, unstable = [], []
        close = _close_pairs(Qk, m)
        kept_mask = np.zeros(len(idx), bool)
        for j, i in enumerate(idx):
            if (close[j] & kept_mask).any():  # the same as one kept before (seed order)
                continue
            kept_mask[j] = True
            c = Candidate(labels[i], Qk[j], float(margin[j]))
            (stable if margin[j] > 0 else unstable).append(c)
        out.append((stable, unstable))
    return out


#: Converged rows equal to this (rad) are one root before the closeness test.
EXACT_GROUP_RAD = 1e-9


def _close_pairs(Q, motor_cols) -> np.ndarray:
    """(M, M) bool: joint vectors i and j are the same solution (motor angles modulo turns,
    within :data:`SAME_SOLUTION_RAD`)."""
    d = np.abs(Q[:, None, :] - Q[None, :, :])
    d[..., motor_cols] = np.abs(wrap_angle(Q[:, None, motor_cols] - Q[None, :, motor_cols]))
    return np.max(d, axis=2) <= SAME_SOLUTION_RAD


def seed_count(extra_seeds: int = DEFAULT_EXTRA_SEEDS, branches: int = 4) -> int:
    """Newton starts of one search: the continuation steps, two starts per branch, three per
    row of the yaw sweep, one per extra seed, and the mirrors (of all but the bent rows)."""
    direct = 2 * (branches + 2 * YAW_SWEEP) + 2 * YAW_SWEEP + int(extra_seeds)
    mirrored = branches + direct - 2 * YAW_SWEEP  # the bent seeds' rows are not mirrored
    return branches * len(CONTINUATION_STEPS) + direct + mirrored


__all__ = ["Candidate", "DEFAULT_EXTRA_SEEDS", "continue_many", "newton", "newton_function",
           "newton_path",
           "search", "search_many", "seed_count"]
