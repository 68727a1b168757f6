"""Load and pose estimation from motor readings: verified, flagged answers (issue 4).

For each reading (motor angles q_m, the motors' load torques tau_m, the pressure p) the square
problem of :mod:`inflarm_opt.estimation.problem` gives the EE load f_e and the spring angles q_k;
from them come the arm's real EE position, the link moments and the margin to wrinkling.
Each reading gets one status:

* ``solved``: Newton converged, the answer passed the numpy re-check (|J_m^T f_e - tau_m| and
  |k q_k - J_k^T f_e| below 1e-9 Nm), the load is observable and both link moments are within
  M_w(p).
* ``outside_validity``: as solved, but a link moment exceeds M_w(p): the fabric wrinkles and the
  PRBM no longer describes the arm. The numbers are kept (the model's answer), flagged.
* ``unobservable``: the 3x3 matrix A = J_m(q)^T that maps f_e to tau_m has a condition number
  above ``max_condition_number``. Load, spring angles and everything derived from them are NaN
  (JSON null); the condition number and the rigid EE position are kept.
* ``unstable``: observable, and Newton found equilibria that explain the reading, but only
  unstable ones (the springs' stiffness under load has a negative eigenvalue): the arm cannot
  rest there, so no load is reported. In a log the reading is first restarted from the nearest
  answered one. Answers are also refused when a spring is bent beyond +-90 deg or, with the
  robot's floor, when the arm passes through it (``floor_clearance_m`` < 0).
* ``not_converged``: observable, but Newton (in a log also restarted from the nearest answered
  reading) found no verified root. Estimates are NaN.
* ``torque_limit``: with ``motor_torque_limits_Nm`` in the robot, a measured torque exceeds
  its motor's limit: the numbers are kept (the model's answer), flagged (a sensor or the
  limits are wrong, or the motor was overloaded).

The condition number is taken at the solution (at q_k = 0 when there is none). Default limit
:data:`MAX_CONDITION_NUMBER` = 100: a relative torque error e can become a relative load error
of up to cond(A) * e, so at 100 a 1 % torque error may already be a 100 % load error. Near the
stretched arm cond(A) ~ 5 / (elbow angle in rad): 100 flags elbow angles below ~3 degrees.
"""

from __future__ import annotations

import time
from functools import partial

import numpy as np

from ..core import results as R
from ..core.angles import halton
from ..core.errors import (
    MAX_MAGNITUDE,
    TaskError,
    _short,
    as_count,
    as_flag,
    as_floats,
    check_magnitude,
    is_real,
)
from ..core.nlp import tile_robot
from ..core.status import Status
from ..core.verify import (
    ATOL_BOUND,
    ATOL_EQUILIBRIUM_NM,
    ATOL_MOMENT_NM,
    ATOL_TORQUE_NM,
    equilibrium_checks,
)
from ..model import kinematics as kin
from ..model import statics
from ..model.ops import NumpyOps
from ..model.robot import SPRING_LIMIT_RAD, Robot, require_robot
from . import problem as nlp
from .result import (
    AMBIGUOUS,
    ANSWERED,
    ESTIMATE_STATUSES,
    MAX_CONDITION_NUMBER,
    NOT_CONVERGED,
    OUTSIDE_VALIDITY,
    SOLVED,
    TORQUE_LIMIT,
    UNOBSERVABLE,
    UNSTABLE,
    EstimateBatch,
    EstimateLogResult,
    EstimateResult,
    LogSample,
    LogTotals,
    NoiseModel,
    reading_result,
)

__all__ = ["ANSWERED", "ESTIMATE_STATUSES", "MAX_CONDITION_NUMBER", "NOT_CONVERGED",
           "OUTSIDE_VALIDITY", "SOLVED", "UNOBSERVABLE", "UNSTABLE", "VERIFY_MODES", "EstimateBatch",
           "EstimateLogResult", "EstimateResult", "NoiseModel", "estimate", "estimate_batch",
           "estimate_log", "estimate_log_chunks", "reading_result"]

#: "numpy": every reading re-evaluated with statics.py in numpy (batched, the default);
#: "casadi": the same statics functions compiled by nlp.common.symbolic_arm, over the batch.
VERIFY_MODES = ("numpy", "casadi")
CHUNK = 1024
#: Logs with more readings than this show a progress bar (on stderr, if it is a terminal).
PROGRESS_MIN_READINGS = 2 * CHUNK


def _check_range(robot, pressure_kPa, per_reading: bool) -> None:
    """TaskError naming the first positive finite pressure outside the robot's range (the
    range where its k and M_w are known, as for a task), and its reading."""
    flat = np.ravel(np.asarray(pressure_kPa, float))
    lo, hi = robot.pressure_range_kPa
    bad = np.flatnonzero(np.isfinite(flat) & (flat > 0) & ((flat < lo) | (flat > hi)))
    if bad.size:
        which = f"reading {bad[0]}: " if per_reading else ""
        raise TaskError(which + robot.pressure_misfit(float(flat[bad[0]])), key="pressure_kPa")


def _as_readings(motor_angles_rad, motor_torques_Nm, pressure_kPa, robot=None):
    qm = np.atleast_2d(as_floats(motor_angles_rad, "motor_angles_rad", finite=False))
    tau = np.atleast_2d(as_floats(motor_torques_Nm, "motor_torques_Nm", finite=False))
    for name, a in (("motor_angles_rad", qm), ("motor_torques_Nm", tau)):
        if a.ndim != 2 or a.shape[1] != 3:
            raise TaskError(f"must be (N, 3), got shape {a.shape}", key=name)
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        if bad.size:
            raise TaskError(f"reading {bad[0]} is not finite: {a[bad[0]]}", key=name)
        big = np.flatnonzero(np.any(np.abs(a) > MAX_MAGNITUDE, axis=1))
        if big.size:
            check_magnitude(a[big[0]], name, f"reading {big[0]}: ")
    if qm.shape != tau.shape or not qm.shape[0]:
        raise TaskError(f"{qm.shape[0]} angle rows but {tau.shape[0]} torque rows (at least"
                        " one reading)", key="motor_torques_Nm")
    pk = as_floats(pressure_kPa, "pressure_kPa", finite=False)
    p = np.broadcast_to(pk, (qm.shape[0],)).copy() \
        if pk.ndim == 0 or pk.shape == (qm.shape[0],) else None  # ((1, N): refused)
    if p is None or not np.all(np.isfinite(p) & (p > 0)):
        raise TaskError("must be a positive number (or one per reading)", key="pressure_kPa")
    if robot is not None:
        _check_range(robot, p, pk.ndim > 0)
    return qm, tau, p


def _matrices(flat, n):
    """(3, 3n) side-by-side blocks from a mapped Function -> (n, 3, 3)."""
    return flat.reshape(3, n, 3).transpose(1, 0, 2)


#: Above this the 3x3 closed form hands a matrix to the SVD (rare: the closed form is good to
#: ~1e-16 cond in relative terms, the SVD keeps the near-singular readings exact).
CLOSED_FORM_CONDITION = 1e4


def _max_eigenvalue3(g00, g11, g22, g01, g02, g12):
    """Largest eigenvalues of symmetric 3x3 matrices given by their entries (arrays),
    trigonometric closed form (accurate relative to the largest eigenvalue, as the exported
    C's)."""
    q = (g00 + g11 + g22) / 3.0
    a, b, c = g00 - q, g11 - q, g22 - q
    p2 = a * a + b * b + c * c + 2.0 * (g01 * g01 + g02 * g02 + g12 * g12)
    p = np.sqrt(p2 / 6.0)
    d = a * (b * c - g12 * g12) - g01 * (g01 * c - g12 * g02) + g02 * (g01 * g12 - b * g02)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.clip(d / (2.0 * p**3), -1.0, 1.0)
    return np.where(p2 > 0.0, q + 2.0 * p * np.cos(np.arccos(r) / 3.0), q)


def _gram_max(u, v, w):
    """Largest eigenvalue of M^T M, M given by its columns u, v, w (each (N, 3))."""
    return _max_eigenvalue3((u * u).sum(1), (v * v).sum(1), (w * w).sum(1), (u * v).sum(1),
                            (u * w).sum(1), (v * w).sum(1))


def _condition(A):
    """cond_2 of matrices A (N, m, n); inf when singular or not finite. 3x3: sigma_max(A)
    sigma_max(A^-1) from the largest eigenvalues of A^T A and A^-T A^-1 (A^-1 by cross
    products of A's columns, several times cheaper than a batched SVD), the SVD where that
    exceeds :data:`CLOSED_FORM_CONDITION`."""
    A = np.asarray(A, float)
    if A.ndim != 3 or A.shape[1:] != (3, 3) or not len(A):
        return _condition_svd(A)
    a0, a1, a2 = A[:, :, 0], A[:, :, 1], A[:, :, 2]
    # A^-1's rows are (a1 x a2, a2 x a0, a0 x a1) / det(A)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r0, r1, r2 = NumpyOps.cross(a1, a2), NumpyOps.cross(a2, a0), NumpyOps.cross(a0, a1)
        c = np.sqrt(_gram_max(a0, a1, a2) * _gram_max(r0, r1, r2)) / np.abs((a0 * r0).sum(1))
    finite = np.isfinite(A).all(axis=(1, 2))
    c[~finite] = np.inf
    redo = finite & ~(c <= CLOSED_FORM_CONDITION)
    if redo.any():
        c[redo] = _condition_svd(A[redo])
    return c


def _motor_condition(structure, J):
    """cond(J_m^T) of geometric Jacobians J (N, 6, n_joints): the 3x3 map from the load to
    the motor torques."""
    return _condition(np.swapaxes(J[:, :3, list(structure.motor_joints)], 1, 2))


def _condition_svd(A):
    s = np.linalg.svd(A, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = s[..., 0] / s[..., -1]
    return np.where(np.isfinite(c), c, np.inf)


def _evaluate(problem, robot, qm, tau, X, verify, torque_atol):
    """Model quantities (numpy, batched), residuals, condition numbers, stability and masks of
    the iterates X (n_unknowns, N): ``eq`` (an equilibrium that explains the torques) and
    ``conv`` (an admissible answer: also stable, every spring within +-90 deg and, with the
    robot's floor, every point of the arm above it: ``floor`` the clearance, m)."""
    st = robot.structure
    finite = np.all(np.isfinite(X), axis=0)
    Xc = np.where(finite, X, 0.0)
    q, f = st.assemble(qm, Xc[3:].T), Xc[:3].T
    J = statics.jacobian(robot, q)
    if verify == "numpy":  # the model in numpy on the answer: the shared verification
        ver = equilibrium_checks(robot, q, f, motor_torques_Nm=tau, check_motor_limits=False,
                                 jacobian=J)
        res = np.column_stack([ver["torque_residual_Nm"], ver["equilibrium_residual_Nm"]])
        margin = ver["stiffness_margin_Nm_per_rad"]
        r_tau = statics.motor_torque_residual(robot, q, f, tau, J)
    else:  # the same statics, compiled by core.nlp.symbolic_arm, over the batch
        eq, tau_model = nlp.evaluate_batch(problem.check, Xc, qm.T, tile_robot(robot, len(qm)))
        r_tau, r_eq = tau_model.T - tau, eq.T
        res = np.column_stack([np.max(np.abs(r_tau), axis=1), np.max(np.abs(r_eq), axis=1)])
        margin = statics.stability_margin(robot, q, f)
    res[~finite] = np.inf
    clear = np.full(len(qm), np.inf)  # the lowest point's height above the floor
    if robot.floor_z_m is not None:
        clear = ver["floor_clearance_m"] if verify == "numpy" else \
            np.min(statics.floor_heights(robot, q), axis=-1) - robot.floor_z_m
        clear = np.where(finite, clear, -np.inf)
    bent = (np.max(np.abs(Xc[3:]), axis=0) > SPRING_LIMIT_RAD + ATOL_BOUND) | \
        ~(clear >= -ATOL_BOUND)  # folded, or through the floor: not admissible
    eq = finite & (res[:, 0] <= torque_atol) & (res[:, 1] <= ATOL_EQUILIBRIUM_NM)
    conv = eq & ~bent & (margin > 0)
    if not eq.all():  # no equilibrium at all: the condition number of the rigid arm (q_k = 0)
        J[~eq] = statics.jacobian(robot, st.assemble(qm[~eq], np.zeros(st.n_springs)))
    return {"ee": statics.ee_position(robot, q),
            "rigid": kin.forward_kinematics(qm, kin.rigid_dh(robot)),
            "moments": statics.link_moments(robot, q), "res": res, "conv": conv, "eq": eq,
            "unstable": eq & ~bent & ~(margin > 0), "margin": np.where(eq, margin, np.nan),
            "cond": _motor_condition(st, J),
            "r_tau": r_tau, "floor": clear}


def _nearest_answered(problem, robot, qm, tau, X, conv, before=None):
    """Starts for the readings without an admissible answer: the nearest earlier (else later)
    answered reading's solution; ``before`` is the last one of the log's previous chunk.
    None when there is none."""
    bad, good = np.flatnonzero(~conv), np.flatnonzero(conv)
    if not bad.size or not (good.size or before is not None):
        return None
    cols = X[:, good]
    if before is not None:  # the earlier answer, as if at index -1
        cols, good = np.column_stack([before, cols]), np.concatenate([[-1], good])
    pos = np.clip(np.searchsorted(good, bad) - 1, 0, good.size - 1)
    return cols[:, pos]


def _rigid_load_start(problem, robot, qm, tau, X, conv, before=None, sign=0.0):
    """Starts [f_0; sign * spring_step(q_0, f_0)] with f_0 the load that explains the torques
    on the rigid arm (q_k = 0): sign 0 is the undeflected arm, -1 the first step reversed."""
    st = robot.structure
    bad = np.flatnonzero(~conv)
    q0 = st.assemble(qm[bad], np.zeros((bad.size, st.n_springs)))
    f0 = statics.load_from_motor_torques(robot, q0, tau[bad],
                                         ridge_m2=nlp.GUESS_REGULARIZATION_M2)
    return np.vstack([f0.T, sign * statics.spring_step(robot, q0, f0).T])


def _flipped(problem, robot, qm, tau, X, conv, before=None):
    """Starts with the springs of the root found mirrored (q_k -> -q_k), the same load."""
    x0 = X[:, ~conv].copy()
    x0[3:] *= -1
    return np.where(np.isfinite(x0), x0, 0.0)


#: The restarts tried, in order, for readings whose root is not admissible (no root, an
#: unstable or a folded one): the nearest answered reading (a log's continuity), then the
#: rigid arm's load undeflected, the first fixed-point step reversed, and the root mirrored.
RESTARTS = (_nearest_answered, _rigid_load_start, partial(_rigid_load_start, sign=-1.0),
            _flipped)


def _restart(problem, robot, qm, tau, X, ev, verify, before=None):
    """Newton from each of :data:`RESTARTS` for the readings still without an admissible
    answer (in place). A stable root replaces anything; an unstable one (springs within +-90
    deg, above the floor) replaces no root and an inadmissible one (folded, or through the
    floor: a stable folded root had kept a reading ``not_converged`` whose only admissible
    roots are unstable). ``before``: the last answered reading of the log's previous chunk."""
    for start in RESTARTS:
        bad = np.flatnonzero(~ev["conv"])
        if not bad.size:
            return
        x0 = start(problem, robot, qm, tau, X, ev["conv"], before=before)
        if x0 is None:
            continue
        Xb = problem.newton(x0, problem.parameters(robot, qm[bad], tau[bad]))
        evb = _evaluate(problem, robot, qm[bad], tau[bad], Xb, verify, ATOL_TORQUE_NM)
        take = evb["conv"] | (evb["unstable"] & ~ev["unstable"][bad])
        X[:, bad[take]] = Xb[:, take]
        for k, v in ev.items():
            v[bad[take]] = evb[k][take]


def _load_std(problem, robot, qm, X, noise: NoiseModel, mask, p=None):
    """The linearized load standard deviation (N, 3): S^-1 C S^-T with S = dtau_m/df along
    the equilibrium and C the torque noise, the angle noise mapped by dtau_m/dq_m and, with the
    robot's ``stiffness_uncertainty``, the springs' spread mapped by dtau_m/dk (sigma_k per
    spring at the reading's pressure ``p``)."""
    std = np.full((qm.shape[0], 3), np.nan)
    idx = np.flatnonzero(mask)
    spread = robot.stiffness_uncertainty
    if (noise is None and spread is None) or not idx.size:
        return std
    S, T, Tk = nlp.evaluate_batch(problem.sensitivity.function, X[:, idx], qm[idx].T,
                                  tile_robot(robot, idx.size))
    n = idx.size
    S, T = _matrices(S, n), _matrices(T, n)
    C = np.zeros((n, 3, 3))
    if noise is not None:
        C = C + noise.torque_sigma_Nm**2 * np.eye(3) + \
            noise.angle_sigma_rad**2 * T @ T.transpose(0, 2, 1)
    if spread is not None:
        Tk = np.reshape(Tk.T, (n, robot.structure.n_springs, 3)).transpose(0, 2, 1)
        pk = float(np.ravel(p)[0]) if p is not None else robot.pressure_range_kPa[1]
        _, _, sigma = spread.box(robot.params.k, robot.spring_sigmas(pk))
        C = C + Tk @ np.diag(sigma**2) @ Tk.transpose(0, 2, 1)
    Si = np.linalg.inv(S)
    std[idx] = np.sqrt(np.einsum("nii->ni", Si @ C @ Si.transpose(0, 2, 1)))
    return std


def _assemble(problem, robot, qm, tau, p, X, ev, limit, noise, cands=None) -> EstimateBatch:
    # judged at the root found; with no root at all (a Newton failure) the reading is
    # not_converged, unless even the rigid arm there is singular (cond > 10^6: no restart can
    # make those torques determine a load)
    observable = (ev["cond"] <= limit) | (~ev["eq"] & (ev["cond"] <= SINGULAR_CONDITION))
    moments = ev["moments"]
    mw = statics.wrinkling_moments(robot, p).T
    margin = np.min(mw - moments, axis=1)
    valid = margin >= -ATOL_MOMENT_NM  # as the pose's check: a pose's answer reads back valid
    ambiguous = np.zeros(len(qm), bool) if cands is None else \
        np.array([len(c) > 1 for c in cands], bool)
    over = np.zeros(len(qm), bool)  # the readings' torques above a motor's limit
    excess = None
    if robot.motor_torque_limits_Nm is not None:
        excess = np.abs(tau) - np.asarray(robot.motor_torque_limits_Nm, float)
        over = np.any(excess > ATOL_TORQUE_NM, axis=1)
    # unstable before unobservable: an unstable root's condition number is that of a pose the
    # arm cannot rest in (a reading at a rigid cond of 4.5 had been unobservable, cond 111
    # taken at a root bent -85.8 deg)
    order = np.array([Status(v) for v in (UNSTABLE, UNOBSERVABLE, NOT_CONVERGED, TORQUE_LIMIT,
                                          AMBIGUOUS, OUTSIDE_VALIDITY, SOLVED)], dtype=object)
    status = order[np.select([ev["unstable"], ~observable, ~ev["conv"], over, ambiguous,
                              ~valid], np.arange(6), 6)]
    ans = np.isin(status, ANSWERED)
    blank = np.where(ans[:, None], 1.0, np.nan)
    # an unstable reading keeps its root's spring angles: the diagnosis (how far it bends)
    qk = X[3:].T * np.where((ans | (status == Status(UNSTABLE)))[:, None], 1.0, np.nan)
    pmin = statics.required_pressure_kPa(robot, moments)
    return EstimateBatch(
        status=status, motor_angles_rad=qm, motor_torques_Nm=tau, pressure_kPa=p,
        load_N=X[:3].T * blank, load_std_N=_load_std(problem, robot, qm, X, noise, ans, p),
        spring_angles_rad=qk,
        spring_torques_Nm=statics.spring_torques(robot, robot.structure.assemble(qm, qk)),
        ee_position_m=ev["ee"] * blank, rigid_ee_position_m=ev["rigid"],
        link_moments_Nm=moments * blank, wrinkling_moments_Nm=mw,
        wrinkling_margin_Nm=margin * blank[:, 0], min_pressure_kPa=pmin * blank[:, 0],
        observable=observable, condition_number=ev["cond"], within_validity=valid & ans,
        torque_residual_Nm=ev["res"][:, 0], equilibrium_residual_Nm=ev["res"][:, 1],
        stiffness_margin_Nm_per_rad=ev["margin"], candidates=cands,
        floor_clearance_m=None if robot.floor_z_m is None else ev["floor"],
        motor_torque_excess_Nm=excess)


def _progress(n, enabled):
    if not (enabled and n > PROGRESS_MIN_READINGS):
        return None
    from tqdm import tqdm

    return tqdm(total=n, unit="reading", desc="estimating", leave=False, disable=None)


def _solve_all(problem, robot, qm, tau, verify, bar=None, before=None):
    """Newton over the readings in slices of CHUNK, then the restarts for failures.

    Returns X, the evaluation, and the last reading answered by the first pass (else
    ``before``): the next chunk's ``before``."""
    n = qm.shape[0]
    X = np.empty((nlp.n_unknowns(robot.structure), n))
    evs = []
    for start in range(0, n, CHUNK):
        sl = slice(start, min(start + CHUNK, n))
        X[:, sl] = problem.solve(problem.parameters(robot, qm[sl], tau[sl]))
        evs.append(_evaluate(problem, robot, qm[sl], tau[sl], X[:, sl], verify, ATOL_TORQUE_NM))
        if bar is not None:
            bar.update(sl.stop - sl.start)
    ev = {k: np.concatenate([e[k] for e in evs]) for k in evs[0]}
    good = np.flatnonzero(ev["conv"])
    last = X[:, good[-1]].copy() if good.size else before
    _restart(problem, robot, qm, tau, X, ev, verify, before)
    return X, ev, last


#: Without a root, a reading is unobservable only when the rigid arm's J_m^T is this singular.
SINGULAR_CONDITION = 1e6
#: Starts per answered reading of the ambiguity search: the wrinkling-edge starts
#: (:func:`_edge_starts`, 2 per link) first, then quasi-random ones.
AMBIGUITY_SEEDS = 12
#: At a link's wrinkling-edge start the other links' out-of-plane springs are bent this
#: fraction of their own edge, the same way (the missed roots' pattern, measured).
EDGE_OTHER_FRACTION = 1.0 / 3.0
#: Two roots of one reading closer than this (rad, N) are the same.
SAME_ROOT = 1e-6
#: Readings searched at once by the ambiguity search (their starts, roots and checks are held
#: together: 12 starts of a 65,536-reading log chunk had peaked at 750 MB).
SEARCH_BLOCK = 4096


#: Most starts per reading of the ambiguity search (a task file's bound too).
MAX_AMBIGUITY_SEEDS = 1000


def _check_seeds(seeds) -> int:
    return as_count(seeds, "ambiguity_seeds", 0, MAX_AMBIGUITY_SEEDS)


def _candidate(x, ee, moments) -> dict:
    return {"load_N": x[:3].copy(), "spring_angles_rad": x[3:].copy(),
            "ee_position_m": np.asarray(ee, float).copy(),
            "link_moments_Nm": np.asarray(moments, float).copy()}


def _edge_starts(robot, p, X, idx, n):
    """The first ``n`` (at most 2 per link) wrinkling-edge starts of the readings ``idx``:
    (n, len(idx), n_springs).

    Each keeps the in-plane springs of the reading's root (X's; 0 where it has none) and
    bends the out-of-plane ones to the edge of validity of one link, both ways: that link's
    springs at +-M_w(p) / k (at most 0.8 x 90 deg), the other links' at
    :data:`EDGE_OTHER_FRACTION` of theirs, the same way; the tip link first. The stable roots
    a few quasi-random starts miss most are of this kind: the arm bent sideways under a
    large load, a link near its wrinkling moment (on 6,000 readings of the prototype and of
    two soft arms, 8 quasi-random starts left 58 of 153 ambiguous readings short of a
    candidate, these 4 and 8 quasi-random ones 9: README "Ambiguity")."""
    st = robot.structure
    qk = np.where(np.isfinite(X[3:, idx]), X[3:, idx], 0.0).T
    qk = np.clip(qk, -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD)
    mw = np.broadcast_to(statics.wrinkling_moments(robot, p).T, (len(p) if np.ndim(p) else 1,
                                                                 st.n_links))
    mw = mw[idx] if mw.shape[0] > 1 else mw
    link = np.asarray(st.spring_link)
    edge = np.minimum(mw[:, link] / np.asarray(robot.params.k, float), 0.8 * SPRING_LIMIT_RAD)
    out = np.array([r[3] == "out-of-plane" for r in (st.roles[j] for j in st.spring_joints)])
    starts = []
    for lk in reversed(range(st.n_links)):
        share = np.where(link == lk, 1.0, EDGE_OTHER_FRACTION) * out
        for sign in (1.0, -1.0):
            starts.append(np.where(out, sign * share * edge, qk))
    return np.asarray(starts[:n]).reshape(n, len(idx), st.n_springs)


def _seeded_roots(problem, robot, qm, tau, idx, seeds, p=None, X=None, anchored=False):
    """Newton from ``seeds`` starts for each reading of ``idx``, batched: with the reading's
    pressure ``p`` and roots ``X``, the wrinkling-edge starts first (:func:`_edge_starts`),
    then quasi-random spring angles (a Halton set over +-0.8 x 90 deg); each start's load
    the one that explains the torques there; ``anchored``: X holds verified roots, and a start
    that comes back to its reading's one stops there
    (:data:`~inflarm_opt.estimation.problem.ANCHOR_RADIUS`). Returns (the reading of each
    start, the roots (n_unknowns, seeds * len(idx))): start j is reading
    ``idx[j % len(idx)]``."""
    n_edge = 0 if X is None else min(seeds, 2 * robot.structure.n_links)
    H = (halton(seeds - n_edge, robot.structure.n_springs) * 2 - 1) * 0.8 * SPRING_LIMIT_RAD
    rep = np.tile(idx, seeds)
    QK = np.repeat(H, idx.size, axis=0)
    if n_edge:
        QK = np.vstack([_edge_starts(robot, p, X, idx, n_edge).reshape(-1, H.shape[1]), QK])
    return rep, problem.from_springs(QK.T, problem.parameters(robot, qm[rep], tau[rep]),
                                     nlp.SEARCH_ROUNDS, X[:, rep] if anchored else None)


def _rescue(problem, robot, qm, tau, p, X, ev, seeds, verify):
    """The readings still without an admissible answer after the restarts, searched from the
    ambiguity search's starts (in place; the edge starts keep the in-plane springs of the
    unstable or folded root found, else none): a stable root found there is the answer, the one
    with the lowest largest link moment over M_w(p) (so one within validity when there is
    one; the search then lists any others). A reading is ``not_converged`` or ``unstable``
    only when no start finds a stable root either; with none, an unstable root a start finds
    is the reading's (``unstable``) unless it has one already."""
    bad = np.flatnonzero(~ev["conv"])
    if not (bad.size and seeds):
        return
    rep, Xs = _seeded_roots(problem, robot, qm, tau, bad, seeds, p, X)
    evs = _evaluate(problem, robot, qm[rep], tau[rep], Xs, verify, ATOL_TORQUE_NM)
    mw = statics.wrinkling_moments(robot, p).T
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(evs["conv"], np.max(evs["moments"] / mw[rep], axis=1), np.inf)
    # start j is reading bad[j % n] (rep = np.tile(bad, seeds)): the best start per reading
    n = bad.size
    j = np.argmin(ratio.reshape(seeds, n), axis=0) * n + np.arange(n)
    found = np.isfinite(ratio[j])
    # without a stable root: the first unstable one, for a reading that has none
    shaky = evs["unstable"].reshape(seeds, n)
    u = np.argmax(shaky, axis=0) * n + np.arange(n)
    alt = ~found & shaky.any(axis=0) & ~ev["unstable"][bad]
    j = np.where(found, j, u)
    take = found | alt
    i, j = bad[take], j[take]
    X[:, i] = Xs[:, j]
    for k, v in ev.items():
        v[i] = evs[k][j]


def _ambiguity(problem, robot, qm, tau, p, X, ev, seeds, verify, prev=None,
               limit=MAX_CONDITION_NUMBER):
    """Every stable root within M_w(p) of each answered reading (in place for a log: the
    reported root becomes the one continuous with the previous answered reading).

    Newton from ``seeds`` starts per answered reading (:func:`_seeded_roots`: the
    wrinkling-edge starts, then a Halton set over +-0.8 x 90 deg; the load from the torques
    at those angles), batched; the roots that
    pass the checks and stay within M_w(p), deduplicated, are the candidates (the first is the
    reported answer). Returns an object array of candidate lists, one per reading (empty
    unless the reading is ambiguous: two or more candidates), and the spring angles of the
    last answered reading (``prev``: the previous chunk's).
    """
    n = qm.shape[0]
    cands = np.empty(n, dtype=object)
    for i in range(n):
        cands[i] = []
    idx = np.flatnonzero(ev["conv"])
    if not idx.size:
        return cands, prev
    mw = statics.wrinkling_moments(robot, p).T
    primary_ok = np.all(ev["moments"] <= mw + ATOL_MOMENT_NM, axis=1)
    if not seeds:
        return cands, X[3:, idx[-1]].copy()
    for blk in np.array_split(idx, -(-idx.size // SEARCH_BLOCK)):  # bounded memory
        rep, Xs = _seeded_roots(problem, robot, qm, tau, blk, seeds, p, X, anchored=True)
        # a root counts when it differs from the reading's own answer and from the roots kept
        # so far (a seed back on the answer has its moments: no second root within M_w either
        # way); only the other finite roots with springs within +-90 deg are checked (most
        # seeds come back to the answer), and the answer is listed only once there is another
        fresh = np.flatnonzero(np.all(np.isfinite(Xs), axis=0)
                               & (np.max(np.abs(Xs - X[:, rep]), axis=0) > SAME_ROOT)
                               & (np.max(np.abs(Xs[3:]), axis=0)
                                  <= SPRING_LIMIT_RAD + ATOL_BOUND))
        evs = _evaluate(problem, robot, qm[rep[fresh]], tau[rep[fresh]], Xs[:, fresh], verify,
                        ATOL_TORQUE_NM) if fresh.size else None
        ok = np.zeros(0, bool) if evs is None else \
            evs["conv"] & np.all(evs["moments"] <= mw[rep[fresh]] + ATOL_MOMENT_NM, axis=1)
        for jj in np.flatnonzero(ok):
            j = fresh[jj]
            i, x = rep[j], Xs[:, j]
            if all(np.max(np.abs(x - np.concatenate([c["load_N"], c["spring_angles_rad"]])))
                   > SAME_ROOT for c in cands[i]):
                if not cands[i] and primary_ok[i]:
                    cands[i].append(_candidate(X[:, i], ev["ee"][i], ev["moments"][i]))
                cands[i].append(_candidate(x, evs["ee"][jj], evs["moments"][jj]))
    for i in idx:
        swap = cands[i] and (not primary_ok[i] or ev["cond"][i] > limit)
        seen = _candidate_conditions(robot, qm[i], cands[i]) <= limit if swap else \
            np.zeros(0, bool)
        if seen.any():  # the answer wrinkles a link or does not determine the load, and the
            # search found roots within M_w: those are the candidates, and the first
            # observable one is the answer (an unobservable one would not determine the load:
            # the answer then stays), as in a log (a reading that is ambiguous in a log had
            # been unobservable alone, Newton's root at cond 3.83 over the limit 3.5)
            k = int(np.argmax(seen))
            cands[i].insert(0, cands[i].pop(k))
            X[:, i] = np.concatenate([cands[i][0]["load_N"], cands[i][0]["spring_angles_rad"]])
            one = _evaluate(problem, robot, qm[i:i + 1], tau[i:i + 1], X[:, i:i + 1], verify,
                            ATOL_TORQUE_NM)
            for key, v in ev.items():
                v[i] = one[key][0]
        if len(cands[i]) < 2:  # one root within M_w alone is no ambiguity: nothing to list
            cands[i] = []
    return cands, _prefer_continuity(problem, robot, qm, tau, X, ev, cands, verify, prev,
                                     limit)


def _candidate_conditions(robot, qm, c):
    """cond(J_m^T) at each candidate of one reading."""
    st = robot.structure
    q = st.assemble(np.repeat(qm[None], len(c), axis=0),
                    np.array([x["spring_angles_rad"] for x in c]))
    return _motor_condition(st, statics.jacobian(robot, q))


def _prefer_continuity(problem, robot, qm, tau, X, ev, cands, verify, prev=None,
                       limit=MAX_CONDITION_NUMBER):
    """In a log, an ambiguous reading reports the candidate nearest (in spring angles) to the
    previous answered reading's answer among those whose condition number is within
    ``limit`` (all of them when none is; so the reading stays ``ambiguous``, as it is alone)
    (its candidates reordered; X and ev updated); ``prev`` is the last answered reading of the
    previous chunk. Returns the last answered spring angles."""
    for i in range(len(cands)):
        c = cands[i]
        if len(c) > 1 and prev is not None:
            gap = np.array([np.max(np.abs(x["spring_angles_rad"] - prev)) for x in c])
            seen = _candidate_conditions(robot, qm[i], c) <= limit
            k = int(np.argmin(np.where(seen, gap, np.inf))) if seen.any() else \
                int(np.argmin(gap))
            if k:
                c.insert(0, c.pop(k))
                X[:, i] = np.concatenate([c[0]["load_N"], c[0]["spring_angles_rad"]])
                one = _evaluate(problem, robot, qm[i:i + 1], tau[i:i + 1], X[:, i:i + 1],
                                verify, ATOL_TORQUE_NM)
                for key, v in ev.items():
                    v[i] = one[key][0]
        if ev["conv"][i]:
            prev = X[3:, i].copy()
    return prev


def _check_options(limit, verify):
    if not (is_real(limit) and limit >= 1):  # (np.int64 too, and inf: no limit; not True)
        raise TaskError(f"must be a number >= 1, got {limit!r}", key="max_condition_number")
    if verify not in VERIFY_MODES:
        raise TaskError(f"must be one of {', '.join(VERIFY_MODES)}, got {verify!r}",
                        key="verify")


def estimate_batch(robot: Robot, motor_angles_rad, motor_torques_Nm, pressure_kPa, *,
                   max_condition_number: float = MAX_CONDITION_NUMBER, noise=None,
                   verify: str = "numpy", progress: bool = False,
                   ambiguity_seeds: int = AMBIGUITY_SEEDS):
    """Estimate load and pose for N readings in batch (a few mapped CasADi calls).

    Parameters
    ----------
    robot : Robot
    motor_angles_rad, motor_torques_Nm : (N, 3) or (3,) arrays: q_m, rad, and tau_m, Nm.
    pressure_kPa : float or (N,) array, the inflation pressure (sets M_w).
    max_condition_number : readings with cond(J_m^T) above this are "unobservable".
    noise : NoiseModel, optional; gives ``load_std_N`` (linearized: S^-1 C S^-T, S = dtau/df
        along the equilibrium, C the torque covariance plus the angle noise mapped by dtau/dq_m).
    verify : "numpy" or "casadi" (see :data:`VERIFY_MODES`).
    progress : show a tqdm bar for logs of more than :data:`PROGRESS_MIN_READINGS` readings.
    ambiguity_seeds : int, starts per answered reading of the search for other stable roots
        within M_w(p) (:data:`AMBIGUITY_SEEDS`; 0: no search).

    Returns
    -------
    (EstimateBatch, SolverInfo)

    Raises
    ------
    TaskError
        On malformed or non-finite readings, or a pressure not positive or outside the robot's
        ``pressure_range_kPa``.
    """
    qm, tau, p = _as_readings(motor_angles_rad, motor_torques_Nm, pressure_kPa, robot)
    est = _Estimator(robot, max_condition_number, noise, verify, ambiguity_seeds)
    bar = _progress(len(qm), progress)
    try:
        batch = est(qm, tau, p, bar)
    finally:
        if bar is not None:
            bar.close()
    return batch, est.info()


class _Estimator:
    """Estimates chunks of readings in order, carrying a log's continuity from one chunk to
    the next (the last answered reading: the restart of a failed reading, the choice among
    an ambiguous reading's candidates), so that a log solved in chunks gets the answers it
    would get whole."""

    def __init__(self, robot, limit, noise, verify, seeds):
        require_robot(robot)
        _check_options(limit, verify)
        if noise is not None and not isinstance(noise, NoiseModel):
            raise TaskError(f"must be a NoiseModel, got {type(noise).__name__}", key="noise")
        self.seeds = _check_seeds(seeds)
        self.robot, self.limit, self.noise, self.verify = robot, limit, noise, verify
        t0 = time.perf_counter()
        self.problem = nlp.build_estimation(robot)
        self.build_time_s, self.solve_time_s = time.perf_counter() - t0, 0.0
        self.before = self.prev = None
        self.n = self.n_conv = 0

    def __call__(self, qm, tau, p, bar=None) -> EstimateBatch:
        if not self.robot.stiffness_varies:
            return self._run(qm, tau, p, bar)
        # k(p): each run of readings at one pressure with the springs at its k, in order
        base, parts = self.robot, []
        try:
            for idx in np.split(np.arange(len(p)), np.flatnonzero(np.diff(p)) + 1):
                self.robot = base.at_pressure(float(p[idx[0]]))
                parts.append(self._run(qm[idx], tau[idx], p[idx], bar))
        finally:
            self.robot = base
        return EstimateBatch.concat(parts)

    def _run(self, qm, tau, p, bar=None) -> EstimateBatch:
        t0 = time.perf_counter()
        problem, robot, verify = self.problem, self.robot, self.verify
        X, ev, self.before = _solve_all(problem, robot, qm, tau, verify, bar, self.before)
        _rescue(problem, robot, qm, tau, p, X, ev, self.seeds, verify)
        cands, self.prev = _ambiguity(problem, robot, qm, tau, p, X, ev, self.seeds, verify,
                                      self.prev, self.limit)
        batch = _assemble(problem, robot, qm, tau, p, X, ev, self.limit, self.noise, cands)
        self.n += len(batch)
        self.n_conv += int(np.sum(ev["conv"]))
        self.solve_time_s += time.perf_counter() - t0
        return batch

    def info(self) -> R.SolverInfo:
        return R.SolverInfo(name=f"newton, batched ({self.problem.path})",
                            return_status=f"{self.n_conv} of {self.n} converged", iterations=-1,
                            solve_time_s=self.solve_time_s, build_time_s=self.build_time_s,
                            solves=self.n)


def estimate(robot: Robot, motor_angles_rad, motor_torques_Nm, pressure_kPa, *,
             max_condition_number: float = MAX_CONDITION_NUMBER, noise=None,
             true_load_N=None, ambiguity_seeds: int = AMBIGUITY_SEEDS,
             verify: str = "numpy") -> EstimateResult:
    """Estimate the end-effector load and the arm's pose from one motor reading.

    Newton on the square system J_m^T f_e = tau_m, k q_k = J_k^T f_e (the load and the
    spring angles), then the model's checks in numpy; see the module docstring for the
    statuses.

    Parameters
    ----------
    robot : Robot
        The arm (geometry, spring stiffness, wrinkling criterion).
    motor_angles_rad : (3,) array_like
        Measured yaw, shoulder and elbow angles, rad.
    motor_torques_Nm : (3,) array_like
        Load torques the three motors hold (what their torque sensors read as load), Nm.
    pressure_kPa : float
        Inflation gauge pressure, kPa; sets the wrinkling moment M_w(p).
    max_condition_number : float, default 100
        Dimensionless limit on cond(J_m^T); a reading above it is "unobservable".
    noise : NoiseModel, optional
        Sensor noise, 1 sigma (``inflarm_opt.estimation.solve.NoiseModel``: torques in Nm,
        angles in rad); gives ``load_std_N``, the linearized load standard deviation, N.
    true_load_N : (3,) array_like, optional
        The true load, N, when known (synthetic data): carried along so that the result
        reports ``load_error_N``.
    ambiguity_seeds : int, default 12 (:data:`AMBIGUITY_SEEDS`)
        Newton starts per answered reading of the search for other stable roots within
        M_w(p): the wrinkling-edge starts (4 for two links) first, then quasi-random ones (a
        count; 0 turns the search off). A reading with more than one
        is ``ambiguous`` and lists every candidate.
    verify : {"numpy", "casadi"}, default "numpy"
        Re-check the answer with the statics in numpy, or with the same model functions
        compiled by CasADi (as :func:`estimate_batch`).

    Returns
    -------
    EstimateResult
        ``status`` "solved" or "outside_validity" (a link moment above M_w(p)) carry numbers:
        ``load_N`` (3,) N, ``spring_angles_rad`` rad, ``ee_position_m`` (3,) m,
        ``link_moments_Nm`` Nm, ``wrinkling_margin_Nm`` Nm; for "unobservable", "unstable" and
        "not_converged" they are NaN ("unstable" keeps its root's ``spring_angles_rad``).

    Raises
    ------
    TaskError
        Angles or torques that are not three finite numbers, or a pressure not positive or
        outside the robot's ``pressure_range_kPa``.

    Examples
    --------
    >>> import numpy as np
    >>> import inflarm_opt as ia
    >>> task = ia.load_task("problems/paper_estimate.yaml")   # a synthetic reading
    >>> s = task.spec
    >>> r = ia.estimate(task.robot, s.motor_angles_rad[0], s.motor_torques_Nm[0], 50,
    ...                 true_load_N=s.true_load_N)
    >>> print(r.status, r.message)
    solved estimated and verified; margin to wrinkling 5.22 Nm
    >>> np.allclose(r.load_N, [0, 10, -15]), r.load_error_N < 1e-9
    (True, True)
    >>> r.ee_position_m.round(3).tolist(), round(float(r.condition_number), 2)
    ([0.486, 0.35, 0.858], 4.52)

    The same reading at 20 kPa: the model answers, but link 1 would wrinkle.

    >>> print(ia.estimate(task.robot, s.motor_angles_rad[0], s.motor_torques_Nm[0], 20).status)
    outside_validity
    """
    qm = as_floats(motor_angles_rad, "motor_angles_rad", finite=False)
    tau = as_floats(motor_torques_Nm, "motor_torques_Nm", finite=False)
    for name, a in (("motor_angles_rad", qm), ("motor_torques_Nm", tau)):
        if a.shape != (3,):
            raise TaskError("must be three numbers", key=name)
    batch, info = estimate_batch(robot, qm, tau, pressure_kPa,
                                 max_condition_number=max_condition_number, noise=noise,
                                 ambiguity_seeds=ambiguity_seeds, verify=verify)
    truth = None if true_load_N is None else as_floats(true_load_N, "true_load_N", (3,))
    weight = moments = None
    if robot.weighs:
        q = robot.structure.assemble(qm, batch.spring_angles_rad[0])
        robot = robot.at_pressure(float(pressure_kPa))
        weight = statics.weight_motor_torques(robot, q)
        moments = statics.weight_link_moments(robot, q)
    return reading_result(batch, 0, max_condition_number, true_load_N=truth, solver=info,
                          weight_motor_torques_Nm=weight, weight_link_moments_Nm=moments,
                          spring_names=robot.structure.spring_names)


def log_status(totals):
    """(status, message) of a log (its :class:`LogTotals` or an :class:`EstimateBatch`):
    "solved" when at least one reading is solved."""
    counts = totals.counts() if callable(totals.counts) else totals.counts
    n = sum(counts.values())
    text = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    if counts[SOLVED]:
        return SOLVED, f"{n} reading{'' if n == 1 else 's'}: {text}"
    return max(counts, key=counts.get), f"no reading solved ({text})"


def estimate_log(robot: Robot, times_s, motor_angles_rad, motor_torques_Nm, pressure_kPa,
                 progress: bool = True, *, max_condition_number: float = MAX_CONDITION_NUMBER,
                 noise=None, verify: str = "numpy", true_load_N=None,
                 ambiguity_seeds: int = AMBIGUITY_SEEDS) -> EstimateLogResult:
    """Estimate the end-effector load and the arm's pose along a log of N readings, in batch.

    Each reading is estimated as by :func:`estimate` (a few mapped CasADi calls for the whole
    log); a reading without an admissible answer is restarted once from the nearest answered
    one.

    Parameters
    ----------
    robot : Robot
        The arm (geometry, spring stiffness, wrinkling criterion).
    times_s : (N,) array_like
        Time of each reading, s; never going back (equal times allowed), as in a log file.
    motor_angles_rad : (N, 3) array_like
        Measured yaw, shoulder and elbow angles per reading, rad.
    motor_torques_Nm : (N, 3) array_like
        Load torques the three motors hold per reading, Nm.
    pressure_kPa : float or (N,) array_like
        Inflation gauge pressure, one for the log or one per reading, kPa.
    progress : bool, default True
        Show a tqdm progress bar (on stderr, if it is a terminal) for logs of more than
        :data:`PROGRESS_MIN_READINGS` readings.
    max_condition_number : float, default 100
        Dimensionless limit on cond(J_m^T); readings above it are "unobservable".
    noise : NoiseModel, optional
        Sensor noise, 1 sigma (``inflarm_opt.estimation.solve.NoiseModel``: torques in Nm,
        angles in rad); gives each answered reading a linearized ``load_std_N``, N.
    verify : {"numpy", "casadi"}, default "numpy"
        How the answers are re-checked (see :data:`VERIFY_MODES`).
    true_load_N : (N, 3) array_like, optional
        The true load per reading, N, when known: the summary reports the load error.
    ambiguity_seeds : int, default 12 (:data:`AMBIGUITY_SEEDS`)
        Newton starts per answered reading of the search for other stable roots within
        M_w(p): the wrinkling-edge starts (4 for two links) first, then quasi-random ones (a
        count; 0 turns the search off). A reading with more than one
        is ``ambiguous``: every candidate is listed, the one reported is the candidate
        continuous with the previous answered reading.

    Returns
    -------
    EstimateLogResult
        ``status`` "solved" when at least one reading is solved, else the most frequent
        reading status; ``estimates`` holds every reading as arrays (units in the field
        names), ``reading(i)`` one as an :class:`EstimateResult`, ``summary()`` the counts
        and the worst cases.

    Raises
    ------
    TaskError
        Times, readings or truth of mismatched lengths, non-finite values, times that go
        back, or a pressure not positive or outside the robot's ``pressure_range_kPa``.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> task = ia.load_task("problems/paper_estimate_log.yaml")   # synthetic, 3000 readings
    >>> s = task.spec
    >>> log = ia.estimate_log(task.robot, s.times_s, s.motor_angles_rad, s.motor_torques_Nm,
    ...                       s.pressure_kPa, progress=False, true_load_N=s.true_load_N)
    >>> print(log.status, log.message)
    solved 3000 readings: 2860 solved, 101 outside_validity, 39 unobservable
    >>> summary = log.summary()
    >>> round(summary["required_pressure_kPa"], 2), round(summary["load_error_rms_N"], 3)
    (50.36, 0.147)
    >>> r = log.reading(0)
    >>> print(r.status, r.time_s, r.load_N.round(2).tolist())
    solved 0.0 [-0.03, 12.52, -10.51]
    """
    qm, tau, p = _as_readings(motor_angles_rad, motor_torques_Nm, pressure_kPa, robot)
    t, truth = _chunk_times_truth(times_s, true_load_N, len(qm), None, true_load_N is not None)
    chunks = ((t[a:a + LOG_CHUNK], qm[a:a + LOG_CHUNK], tau[a:a + LOG_CHUNK],
               None if truth is None else truth[a:a + LOG_CHUNK])
              for a in range(0, len(qm), LOG_CHUNK))
    return estimate_log_chunks(robot, chunks, p, n_readings=len(qm), keep=None,
                               progress=progress, max_condition_number=max_condition_number,
                               noise=noise, verify=verify, ambiguity_seeds=ambiguity_seeds,
                               with_truth=truth is not None)


def _chunk_times_truth(times_s, true_load_N, m: int, last, with_truth: bool, offset: int = 0):
    """A log's (or a chunk's) times, (m,) finite, never going back (from ``last``, the previous
    chunk's last time), and its truth, (m, 3) finite, required ``with_truth`` (None without),
    or a TaskError naming them (chunks had been taken unchecked: times going back, a NaN time,
    1 time for 3 readings, a missing truth read as a perfect score)."""
    t = as_floats(times_s, "times_s", finite=False)
    if t.shape != (m,) or not np.all(np.isfinite(t)):
        raise TaskError(f"must be {m} finite times, one per reading, got shape {t.shape}",
                        key="times_s")
    check_magnitude(t, "times_s")
    prev = np.concatenate([[t[0] if last is None else last], t[:-1]])
    back = np.flatnonzero(t < prev)
    if back.size:  # as a log file's reader refuses it
        i = int(back[0])
        raise TaskError(f"goes back at reading {offset + i} ({t[i]:g} after {prev[i]:g})",
                        key="times_s")
    if not with_truth:
        return t, None
    if true_load_N is None:
        raise TaskError(f"readings {offset} to {offset + m - 1} have no true load, and"
                        " with_truth is set", key="true_load_N")
    truth = as_floats(true_load_N, "true_load_N")
    if truth.shape != (m, 3):
        raise TaskError(f"must be ({m}, 3), got {truth.shape}", key="true_load_N")
    check_magnitude(truth, "true_load_N")
    return t, truth


#: Readings estimated at a time along a log (in memory or read from its file).
LOG_CHUNK = 65_536
#: Readings at most in the figure of a log too long to keep (every k-th, k a power of 2).
PLOT_READINGS = 20_000


class _Sampler:
    """Every ``stride``-th reading of a stream, at most ``limit`` of them (the stride doubles
    when the sample fills up): a figure of a log of any length."""

    def __init__(self, limit):
        self.limit, self.stride, self.parts, self.n = limit, 1, [], 0

    def add(self, times, batch, truth):
        idx = np.flatnonzero((np.arange(self.n, self.n + len(batch)) % self.stride) == 0)
        self.n += len(batch)
        self.parts.append((times[idx], batch.take(idx), None if truth is None else truth[idx]))
        while sum(len(p[0]) for p in self.parts) > self.limit:
            whole = self._joined()
            keep = slice(0, None, 2)  # the kept indices are multiples of stride, from 0
            self.parts = [(whole[0][keep], whole[1].take(keep),
                           None if whole[2] is None else whole[2][keep])]
            self.stride *= 2

    def _joined(self):
        t = np.concatenate([p[0] for p in self.parts])
        b = EstimateBatch.concat(p[1] for p in self.parts)
        tr = None if self.parts[0][2] is None else np.concatenate([p[2] for p in self.parts])
        return t, b, tr

    def sample(self) -> LogSample:
        t, b, tr = self._joined()
        return LogSample(self.stride, t, b, tr)


def estimate_log_chunks(robot: Robot, chunks, pressure_kPa, *, n_readings: int | None = None,
                        keep: int | None = None,
                        on_chunk=None, progress: bool = True,
                        max_condition_number: float = MAX_CONDITION_NUMBER, noise=None,
                        verify: str = "numpy", ambiguity_seeds: int = AMBIGUITY_SEEDS,
                        with_truth: bool = False) -> EstimateLogResult:
    """Estimate a log given chunk by chunk, in bounded memory.

    The engine of :func:`estimate_log` and of ``inflarm estimate`` on a log file: each chunk
    is estimated as by :func:`estimate_log`, the last answered reading carried to the next.

    Parameters
    ----------
    robot : Robot
        The arm.
    chunks : iterable of (times_s, motor_angles_rad, motor_torques_Nm, true_load_N or None)
        Consecutive readings, (m,), (m, 3), (m, 3) and (m, 3) arrays (s, rad, Nm, N), e.g.
        :meth:`inflarm_opt.estimation.task.Readings.chunks`.
    pressure_kPa : float or (N,) array_like
        The inflation pressure, kPa, for the log or per reading.
    n_readings : int, optional
        The log's length, for the progress bar.
    keep : int, optional
        Readings whose estimates the result keeps (``estimates``, the JSON; ``inflarm
        estimate`` keeps ``EstimateLogResult.MAX_JSON_READINGS``); None: all.
        The summary (``totals``) covers every reading either way, and a log longer than
        ``keep`` gets a ``sample`` of at most :data:`PLOT_READINGS` for its figure.
    on_chunk : callable, optional
        Called as ``on_chunk(times_s, batch, true_load_N)`` after each chunk (a CSV writer).
    progress : bool, default True
        Show a tqdm progress bar for long logs (as :func:`estimate_log`).
    max_condition_number : float, default 100
        Dimensionless limit on cond(J_m^T); readings above it are "unobservable".
    noise : NoiseModel, optional
        Sensor noise, 1 sigma: gives each answered reading ``load_std_N``, N.
    verify : {"numpy", "casadi"}, default "numpy"
        How the answers are re-checked.
    ambiguity_seeds : int, default 12 (:data:`AMBIGUITY_SEEDS`)
        Starts per answered reading of the search for other stable roots (0: off).
    with_truth : bool, default False
        The chunks carry the true load: the summary reports the load error.

    Returns
    -------
    EstimateLogResult
        As :func:`estimate_log`'s, with ``estimates`` the first ``keep`` readings,
        ``n_readings`` and ``summary()`` over all of them, and ``sample`` for a figure.

    Raises
    ------
    TaskError
        Malformed or non-finite readings, a pressure not positive or outside the range.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> task = ia.load_task("problems/paper_estimate_log.yaml")   # synthetic, 3000 readings
    >>> s = task.spec
    >>> log = ia.estimate_log_chunks(task.robot, s.readings.chunks(500), s.pressure_kPa,
    ...                              keep=100, progress=False, with_truth=True)
    >>> log.n_readings, len(log.estimates), log.summary()["counts"]["solved"]
    (3000, 100, 2860)
    >>> log.sample.stride, len(log.sample.times_s)   # every reading fits a figure
    (1, 3000)
    """
    with_truth, progress = as_flag(with_truth, "with_truth"), as_flag(progress, "progress")
    if keep is not None:
        keep = as_count(keep, "keep", 1, 10**15)
    if on_chunk is not None and not callable(on_chunk):
        raise TaskError(f"must be a function or None, got {_short(on_chunk)}", key="on_chunk")
    try:
        chunks = iter(chunks)
    except TypeError:
        raise TaskError(f"must be an iterable of chunks, got {_short(chunks)}",
                        key="chunks") from None
    est = _Estimator(robot, max_condition_number, noise, verify, ambiguity_seeds)
    totals = LogTotals(with_truth)
    kept, sampler, offset = [], _Sampler(PLOT_READINGS), 0
    bar = _progress(n_readings or 0, progress)
    pk = as_floats(pressure_kPa, "pressure_kPa", finite=False)
    if pk.ndim > 1:
        raise TaskError(f"must be a number or one per reading (N,), got shape {pk.shape}",
                        key="pressure_kPa")
    # every pressure is known now: refused before any chunk is solved (the chunks name a
    # pressure that is not a positive number)
    _check_range(robot, pk, pk.ndim > 0)
    last = None
    try:
        for chunk in chunks:
            if not (isinstance(chunk, (tuple, list)) and len(chunk) == 4):
                raise TaskError("each chunk must be (times_s, motor_angles_rad,"
                                f" motor_torques_Nm, true_load_N or None), got {_short(chunk)}",
                                key="chunks")
            times, qm, tau, truth = chunk
            m = len(qm) if hasattr(qm, "__len__") else 0
            p_chunk = pk if pk.ndim == 0 else pk[offset:offset + m]
            qm, tau, p = _as_readings(qm, tau, p_chunk)  # (the range checked above)
            m = len(qm)
            times, truth = _chunk_times_truth(times, truth, m, last, with_truth, offset)
            last = float(times[-1])
            batch = est(qm, tau, p, bar)
            totals.add(batch, times, truth)
            if on_chunk is not None:
                on_chunk(times, batch, truth)
            room = m if keep is None else max(0, min(m, keep - offset))
            if room:
                kept.append((times[:room], batch.take(slice(0, room)),
                             None if truth is None else truth[:room]))
            if keep is not None:
                sampler.add(times, batch, truth)
            offset += m
    finally:
        if bar is not None:
            bar.close()
    if not kept:
        raise TaskError("no readings", key="motor_angles_rad")
    t = np.concatenate([k[0] for k in kept])
    batch = EstimateBatch.concat(k[1] for k in kept)
    truth = None if kept[0][2] is None else np.concatenate([k[2] for k in kept])
    status, message = log_status(totals)
    sample = sampler.sample() if keep is not None and totals.n > keep else None
    return EstimateLogResult(status, message, t, batch, float(max_condition_number), verify,
                             est.info(), truth, totals, sample)
