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
  answered one. Answers are also refused when a spring is bent beyond +-90 deg.
* ``not_converged``: observable, but Newton (in a log also restarted from the nearest answered
  reading) found no verified root. Estimates are NaN.

The condition number is taken at the solution (at q_k = 0 when there is none). Default limit
:data:`MAX_CONDITION_NUMBER` = 100: a relative torque error e can become a relative load error
of up to cond(A) * e, so at 100 a 1 % torque error may already be a 100 % load error. Near the
stretched arm cond(A) ~ 5 / (elbow angle in rad): 100 flags elbow angles below ~3 degrees.
"""

from __future__ import annotations

import time

import numpy as np

from ..core import results as R
from ..core.angles import halton
from ..core.errors import TaskError, as_floats
from ..core.nlp import tile_robot
from ..core.status import Status
from ..core.verify import ATOL_BOUND, ATOL_EQUILIBRIUM_NM, ATOL_TORQUE_NM, verify_equilibria
from ..model import kinematics as kin
from ..model import statics
from ..model.robot import SPRING_LIMIT_RAD, Robot
from . import problem as nlp
from .result import (
    AMBIGUOUS,
    ANSWERED,
    ESTIMATE_STATUSES,
    MAX_CONDITION_NUMBER,
    NOT_CONVERGED,
    OUTSIDE_VALIDITY,
    SOLVED,
    UNOBSERVABLE,
    UNSTABLE,
    EstimateBatch,
    EstimateLogResult,
    EstimateResult,
    NoiseModel,
    reading_result,
)

__all__ = ["ANSWERED", "ESTIMATE_STATUSES", "MAX_CONDITION_NUMBER", "NOT_CONVERGED",
           "OUTSIDE_VALIDITY", "SOLVED", "UNOBSERVABLE", "UNSTABLE", "VERIFY_MODES", "EstimateBatch",
           "EstimateLogResult", "EstimateResult", "NoiseModel", "estimate", "estimate_batch",
           "estimate_log", "reading_result"]

#: "numpy": every reading re-evaluated with statics.py in numpy (batched, the default);
#: "casadi": the same statics functions compiled by nlp.common.symbolic_arm, over the batch.
VERIFY_MODES = ("numpy", "casadi")
CHUNK = 1024
#: Logs with more readings than this show a progress bar (on stderr, if it is a terminal).
PROGRESS_MIN_READINGS = 2 * CHUNK


def _as_readings(motor_angles_rad, motor_torques_Nm, pressure_kPa):
    qm = np.atleast_2d(as_floats(motor_angles_rad, "motor_angles_rad", finite=False))
    tau = np.atleast_2d(as_floats(motor_torques_Nm, "motor_torques_Nm", finite=False))
    for name, a in (("motor_angles_rad", qm), ("motor_torques_Nm", tau)):
        if a.ndim != 2 or a.shape[1] != 3:
            raise TaskError(f"must be (N, 3), got shape {a.shape}", key=name)
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        if bad.size:
            raise TaskError(f"reading {bad[0]} is not finite: {a[bad[0]]}", key=name)
    if qm.shape != tau.shape or not qm.shape[0]:
        raise TaskError(f"{qm.shape[0]} angle rows but {tau.shape[0]} torque rows (at least"
                        " one reading)", key="motor_torques_Nm")
    pk = as_floats(pressure_kPa, "pressure_kPa", finite=False)
    p = np.broadcast_to(pk, (qm.shape[0],)).copy() \
        if pk.ndim == 0 or pk.size == qm.shape[0] else None
    if p is None or not np.all(np.isfinite(p) & (p > 0)):
        raise TaskError("must be a positive number (or one per reading)", key="pressure_kPa")
    return qm, tau, p


def _matrices(flat, n):
    """(3, 3n) side-by-side blocks from a mapped Function -> (n, 3, 3)."""
    return flat.reshape(3, n, 3).transpose(1, 0, 2)


def _condition(A):
    s = np.linalg.svd(A, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = s[:, 0] / s[:, -1]
    return np.where(np.isfinite(c), c, np.inf)


def _evaluate(problem, robot, qm, tau, X, verify, torque_atol):
    """Model quantities (numpy, batched), residuals, condition numbers, stability and masks of
    the iterates X (n_unknowns, N): ``eq`` (an equilibrium that explains the torques) and
    ``conv`` (an admissible answer: also stable, every spring within +-90 deg)."""
    st = robot.structure
    finite = np.all(np.isfinite(X), axis=0)
    Xc = np.where(finite, X, 0.0)
    q, f = st.assemble(qm, Xc[3:].T), Xc[:3].T
    J = statics.jacobian(robot, q)
    if verify == "numpy":  # the model in numpy on the answer: the shared verification
        ver = verify_equilibria(robot, q, f, motor_torques_Nm=tau, check_motor_limits=False,
                                jacobian=J)
        res = np.array([[v.torque_residual_Nm, v.equilibrium_residual_Nm] for v in ver])
        margin = np.array([v.stiffness_margin_Nm_per_rad for v in ver])
        r_tau = statics.motor_torque_residual(robot, q, f, tau, J)
    else:  # the same statics, compiled by core.nlp.symbolic_arm, over the batch
        eq, tau_model = nlp.evaluate_batch(problem.check, Xc, qm.T, tile_robot(robot, len(qm)))
        r_tau, r_eq = tau_model.T - tau, eq.T
        res = np.column_stack([np.max(np.abs(r_tau), axis=1), np.max(np.abs(r_eq), axis=1)])
        margin = statics.stability_margin(robot, q, f)
    res[~finite] = np.inf
    bent = np.max(np.abs(Xc[3:]), axis=0) > SPRING_LIMIT_RAD + ATOL_BOUND
    eq = finite & (res[:, 0] <= torque_atol) & (res[:, 1] <= ATOL_EQUILIBRIUM_NM)
    conv = eq & ~bent & (margin > 0)
    if not eq.all():  # no equilibrium at all: the condition number of the rigid arm (q_k = 0)
        J[~eq] = statics.jacobian(robot, st.assemble(qm[~eq], np.zeros(st.n_springs)))
    return {"ee": statics.ee_position(robot, q),
            "rigid": kin.forward_kinematics(qm, kin.rigid_dh(robot)),
            "moments": statics.link_moments(robot, q), "res": res, "conv": conv, "eq": eq,
            "unstable": eq & ~bent & ~(margin > 0), "margin": np.where(eq, margin, np.nan),
            "cond": _condition(np.swapaxes(J[:, :3, list(st.motor_joints)], 1, 2)),
            "r_tau": r_tau}


def _nearest_answered(problem, robot, qm, tau, X, conv):
    """Starts for the readings without an admissible answer: the nearest earlier (else later)
    answered reading's solution. None when there is none."""
    bad, good = np.flatnonzero(~conv), np.flatnonzero(conv)
    if not bad.size or not good.size:
        return None
    pos = np.clip(np.searchsorted(good, bad) - 1, 0, good.size - 1)
    return X[:, good[pos]]


def _rigid_load_start(problem, robot, qm, tau, X, conv, sign=0.0):
    """Starts [f_0; sign * spring_step(q_0, f_0)] with f_0 the load that explains the torques
    on the rigid arm (q_k = 0): sign 0 is the undeflected arm, -1 the first step reversed."""
    st = robot.structure
    bad = np.flatnonzero(~conv)
    q0 = st.assemble(qm[bad], np.zeros((bad.size, st.n_springs)))
    f0 = statics.load_from_motor_torques(robot, q0, tau[bad],
                                         ridge_m2=nlp.GUESS_REGULARIZATION_M2)
    return np.vstack([f0.T, sign * statics.spring_step(robot, q0, f0).T])


def _flipped(problem, robot, qm, tau, X, conv):
    """Starts with the springs of the root found mirrored (q_k -> -q_k), the same load."""
    x0 = X[:, ~conv].copy()
    x0[3:] *= -1
    return np.where(np.isfinite(x0), x0, 0.0)


#: The restarts tried, in order, for readings whose root is not admissible (no root, an
#: unstable or a folded one): the nearest answered reading (a log's continuity), then the
#: rigid arm's load undeflected, the first fixed-point step reversed, and the root mirrored.
RESTARTS = (_nearest_answered, _rigid_load_start,
            lambda *a: _rigid_load_start(*a, sign=-1.0), _flipped)


def _restart(problem, robot, qm, tau, X, ev, verify):
    """Newton from each of :data:`RESTARTS` for the readings still without an admissible
    answer (in place). A stable root replaces anything; an unstable one replaces no root."""
    for start in RESTARTS:
        bad = np.flatnonzero(~ev["conv"])
        if not bad.size:
            return
        x0 = start(problem, robot, qm, tau, X, ev["conv"])
        if x0 is None:
            continue
        (Xb,) = nlp.evaluate_batch(problem.newton, x0, problem.parameters(robot, qm[bad],
                                                                          tau[bad]))
        evb = _evaluate(problem, robot, qm[bad], tau[bad], Xb, verify, ATOL_TORQUE_NM)
        take = evb["conv"] | (evb["unstable"] & ~ev["eq"][bad])
        X[:, bad[take]] = Xb[:, take]
        for k, v in ev.items():
            v[bad[take]] = evb[k][take]


def _load_std(problem, robot, qm, X, noise: NoiseModel, mask):
    std = np.full((qm.shape[0], 3), np.nan)
    idx = np.flatnonzero(mask)
    if noise is None or not idx.size:
        return std
    S, T = nlp.evaluate_batch(problem.sensitivity, X[:, idx], qm[idx].T,
                              tile_robot(robot, idx.size))
    S, T = _matrices(S, idx.size), _matrices(T, idx.size)
    C = noise.torque_sigma_Nm**2 * np.eye(3) + noise.angle_sigma_rad**2 * T @ T.transpose(0, 2, 1)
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
    valid = margin >= 0
    ambiguous = np.zeros(len(qm), bool) if cands is None else \
        np.array([len(c) > 1 for c in cands], bool)
    status = np.select([~observable, ev["unstable"], ~ev["conv"], ambiguous, ~valid],
                       [UNOBSERVABLE, UNSTABLE, NOT_CONVERGED, AMBIGUOUS, OUTSIDE_VALIDITY],
                       SOLVED).astype(object)
    status = np.array([Status(v) for v in status], dtype=object)
    ans = np.isin(status, ANSWERED)
    blank = np.where(ans[:, None], 1.0, np.nan)
    qk = X[3:].T * blank
    pmin = statics.required_pressure_kPa(robot, moments)
    return EstimateBatch(
        status=status, motor_angles_rad=qm, motor_torques_Nm=tau, pressure_kPa=p,
        load_N=X[:3].T * blank, load_std_N=_load_std(problem, robot, qm, X, noise, ans),
        spring_angles_rad=qk,
        spring_torques_Nm=statics.spring_torques(robot, robot.structure.assemble(qm, qk)),
        ee_position_m=ev["ee"] * blank, rigid_ee_position_m=ev["rigid"],
        link_moments_Nm=moments * blank, wrinkling_moments_Nm=mw,
        wrinkling_margin_Nm=margin * blank[:, 0], min_pressure_kPa=pmin * blank[:, 0],
        observable=observable, condition_number=ev["cond"], within_validity=valid & ans,
        torque_residual_Nm=ev["res"][:, 0], equilibrium_residual_Nm=ev["res"][:, 1],
        stiffness_margin_Nm_per_rad=ev["margin"], candidates=cands)


def _progress(n, enabled):
    if not (enabled and n > PROGRESS_MIN_READINGS):
        return None
    from tqdm import tqdm

    return tqdm(total=n, unit="reading", desc="estimating", leave=False, disable=None)


def _solve_all(problem, robot, qm, tau, verify, progress):
    """Newton over the readings in chunks of CHUNK, then the restarts for failures."""
    n = qm.shape[0]
    X = np.empty((nlp.n_unknowns(robot.structure), n))
    evs = []
    bar = _progress(n, progress)
    for start in range(0, n, CHUNK):
        sl = slice(start, min(start + CHUNK, n))
        (X[:, sl],) = nlp.evaluate_batch(problem.solve,
                                         problem.parameters(robot, qm[sl], tau[sl]))
        evs.append(_evaluate(problem, robot, qm[sl], tau[sl], X[:, sl], verify, ATOL_TORQUE_NM))
        if bar is not None:
            bar.update(sl.stop - sl.start)
    if bar is not None:
        bar.close()
    ev = {k: np.concatenate([e[k] for e in evs]) for k in evs[0]}
    _restart(problem, robot, qm, tau, X, ev, verify)
    return X, ev


#: Without a root, a reading is unobservable only when the rigid arm's J_m^T is this singular.
SINGULAR_CONDITION = 1e6
#: Quasi-random spring-angle starts per answered reading of the ambiguity search.
AMBIGUITY_SEEDS = 8
#: Two roots of one reading closer than this (rad, N) are the same.
SAME_ROOT = 1e-6


def _check_seeds(seeds) -> int:
    if isinstance(seeds, bool) or not isinstance(seeds, (int, np.integer)) or seeds < 0:
        raise TaskError(f"must be a whole number >= 0, got {seeds!r}", key="ambiguity_seeds")
    return int(seeds)


def _candidate(x, ee, moments) -> dict:
    return {"load_N": x[:3].copy(), "spring_angles_rad": x[3:].copy(),
            "ee_position_m": np.asarray(ee, float).copy(),
            "link_moments_Nm": np.asarray(moments, float).copy()}


def _ambiguity(problem, robot, qm, tau, p, X, ev, seeds, verify):
    """Every stable root within M_w(p) of each answered reading (in place for a log: the
    reported root becomes the one continuous with the previous answered reading).

    Newton from ``seeds`` quasi-random spring-angle starts per answered reading (a Halton set
    over +-0.8 x 90 deg, the load from the torques at those angles), batched; the roots that
    pass the checks and stay within M_w(p), deduplicated, are the candidates (the first is the
    reported answer). Returns an object array of candidate lists, one per reading: empty
    unless the reading is ambiguous (two or more candidates).
    """
    st = robot.structure
    n = qm.shape[0]
    cands = np.empty(n, dtype=object)
    for i in range(n):
        cands[i] = []
    idx = np.flatnonzero(ev["conv"])
    if not idx.size:
        return cands
    mw = statics.wrinkling_moments(robot, p).T
    primary_ok = np.all(ev["moments"] <= mw, axis=1)
    if not seeds:
        return cands
    H = (halton(seeds, st.n_springs) * 2 - 1) * 0.8 * SPRING_LIMIT_RAD
    rep = np.tile(idx, seeds)
    QK = np.repeat(H, idx.size, axis=0)
    q0 = st.assemble(qm[rep], QK)
    f0 = statics.load_from_motor_torques(robot, q0, tau[rep],
                                         ridge_m2=nlp.GUESS_REGULARIZATION_M2)
    (Xs,) = nlp.evaluate_batch(problem.newton_search, np.vstack([f0.T, QK.T]),
                               problem.parameters(robot, qm[rep], tau[rep]))
    evs = _evaluate(problem, robot, qm[rep], tau[rep], Xs, verify, ATOL_TORQUE_NM)
    ok = evs["conv"] & np.all(evs["moments"] <= mw[rep], axis=1)
    # a root counts when it differs from the reading's own answer (when that is within M_w)
    # and from the roots kept so far; the answer itself is listed only once there is another
    other = ok & ~(primary_ok[rep] & (np.max(np.abs(Xs - X[:, rep]), axis=0) <= SAME_ROOT))
    for j in np.flatnonzero(other):
        i, x = rep[j], Xs[:, j]
        if all(np.max(np.abs(x - np.concatenate([c["load_N"], c["spring_angles_rad"]])))
               > SAME_ROOT for c in cands[i]):
            if not cands[i] and primary_ok[i]:
                cands[i].append(_candidate(X[:, i], ev["ee"][i], ev["moments"][i]))
            cands[i].append(_candidate(x, evs["ee"][j], evs["moments"][j]))
    for i in idx:  # one root within M_w alone is no ambiguity: nothing to list
        if len(cands[i]) < 2:
            cands[i] = []
    if n > 1:
        _prefer_continuity(problem, robot, qm, tau, X, ev, cands, verify)
    return cands


def _prefer_continuity(problem, robot, qm, tau, X, ev, cands, verify):
    """In a log, an ambiguous reading reports the candidate nearest (in spring angles) to the
    previous answered reading's answer (its candidates reordered; X and ev updated)."""
    prev = None
    for i in range(len(cands)):
        c = cands[i]
        if len(c) > 1 and prev is not None:
            k = int(np.argmin([np.max(np.abs(x["spring_angles_rad"] - prev)) for x in c]))
            if k:
                c.insert(0, c.pop(k))
                X[:, i] = np.concatenate([c[0]["load_N"], c[0]["spring_angles_rad"]])
                one = _evaluate(problem, robot, qm[i:i + 1], tau[i:i + 1], X[:, i:i + 1],
                                verify, ATOL_TORQUE_NM)
                for key, v in ev.items():
                    v[i] = one[key][0]
        if ev["conv"][i]:
            prev = X[3:, i]


def _check_options(limit, verify):
    if not (isinstance(limit, (int, float)) and limit >= 1):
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
        On malformed or non-finite readings or a non-positive pressure.
    """
    qm, tau, p = _as_readings(motor_angles_rad, motor_torques_Nm, pressure_kPa)
    _check_options(max_condition_number, verify)
    t0 = time.perf_counter()
    problem = nlp.build_estimation(robot)
    t1 = time.perf_counter()
    X, ev = _solve_all(problem, robot, qm, tau, verify, progress)
    seeds = _check_seeds(ambiguity_seeds)
    cands = _ambiguity(problem, robot, qm, tau, p, X, ev, seeds, verify)
    batch = _assemble(problem, robot, qm, tau, p, X, ev, max_condition_number, noise, cands)
    n_conv = int(np.sum(ev["conv"]))
    info = R.SolverInfo(name="casadi newton rootfinder (map)",
                        return_status=f"{n_conv} of {len(batch)} converged", iterations=-1,
                        solve_time_s=time.perf_counter() - t1, build_time_s=t1 - t0,
                        solves=len(batch))
    return batch, info


def estimate(robot: Robot, motor_angles_rad, motor_torques_Nm, pressure_kPa, *,
             max_condition_number: float = MAX_CONDITION_NUMBER, noise=None,
             true_load_N=None, ambiguity_seeds: int = AMBIGUITY_SEEDS) -> EstimateResult:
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
    ambiguity_seeds : int, default 8
        Quasi-random Newton starts per answered reading of the search for other stable
        roots within M_w(p) (a count; 0 turns the search off). A reading with more than one
        is ``ambiguous`` and lists every candidate.

    Returns
    -------
    EstimateResult
        ``status`` "solved" or "outside_validity" (a link moment above M_w(p)) carry numbers:
        ``load_N`` (3,) N, ``spring_angles_rad`` rad, ``ee_position_m`` (3,) m,
        ``link_moments_Nm`` Nm, ``wrinkling_margin_Nm`` Nm; for "unobservable", "unstable" and
        "not_converged" they are NaN.

    Raises
    ------
    TaskError
        Angles or torques that are not three finite numbers, or a non-positive pressure.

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
                                 ambiguity_seeds=ambiguity_seeds)
    truth = None if true_load_N is None else as_floats(true_load_N, "true_load_N", (3,))
    return reading_result(batch, 0, max_condition_number, true_load_N=truth, solver=info)


def log_status(batch: EstimateBatch):
    """(status, message) of a log: "solved" when at least one reading is solved."""
    counts = batch.counts()
    text = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    if counts[SOLVED]:
        return SOLVED, f"{len(batch)} readings: {text}"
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
        Time of each reading, s.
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
    ambiguity_seeds : int, default 8
        Quasi-random Newton starts per answered reading of the search for other stable
        roots within M_w(p) (a count; 0 turns the search off). A reading with more than one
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
        Times, readings or truth of mismatched lengths, non-finite values or a non-positive
        pressure.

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
    t = as_floats(times_s, "times_s", finite=False).ravel()
    if t.shape[0] != np.atleast_2d(motor_angles_rad).shape[0] or not np.all(np.isfinite(t)):
        raise TaskError("must be N finite times, one per reading", key="times_s")
    batch, info = estimate_batch(robot, motor_angles_rad, motor_torques_Nm, pressure_kPa,
                                 max_condition_number=max_condition_number, noise=noise,
                                 verify=verify, progress=progress,
                                 ambiguity_seeds=ambiguity_seeds)
    truth = None
    if true_load_N is not None:
        truth = as_floats(true_load_N, "true_load_N", finite=False)
        if truth.shape != batch.load_N.shape:
            raise TaskError(f"must be ({len(batch)}, 3), got {truth.shape}", key="true_load_N")
    status, message = log_status(batch)
    return EstimateLogResult(status, message, t, batch, float(max_condition_number), verify,
                             info, truth)
