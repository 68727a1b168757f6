"""One load shared by many readings, by weighted least squares (a payload held while the arm
moves). Split from :mod:`inflarm_opt.estimation`, whose per-reading machinery it reuses: readings
that are unobservable one by one can determine the load together.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, fields

import numpy as np

from ..core import results as R
from ..core.errors import TaskError, as_floats
from ..core.nlp import tile_robot
from ..core.results import Result
from ..model.robot import Robot, require_robot
from ..pose.solve import MOTOR_NAMES
from . import problem as nlp
from .result import TORQUE_LIMIT
from .solve import (
    ANSWERED,
    MAX_CONDITION_NUMBER,
    NOT_CONVERGED,
    OUTSIDE_VALIDITY,
    SOLVED,
    UNOBSERVABLE,
    UNSTABLE,
    EstimateBatch,
    _as_readings,
    _assemble,
    _check_options,
    _condition,
    _evaluate,
    _matrices,
    _solve_all,
    reading_result,
)


@dataclass(frozen=True)
class SharedLoadResult(Result):
    """One load shared by n readings, by weighted least squares (:mod:`..nlp.estimation`).

    ``load_std_N``: linearized standard deviation, from (M^T M)^-1 with M the stacked weighted
    sensitivities [w S_1; ...; w S_n; w_0 I], S_i = dtau_m/df_e at reading i along the
    equilibrium; ``condition_number`` is cond(M); ``chi2_per_dof`` the weighted misfit per
    degree of freedom (about 1 when the sigmas are right); ``estimates`` the readings at the
    shared load (their ``torque_residual_Nm`` is the misfit, not a solver error);
    ``noise_known`` False when no torque sigma was given (``load_std_N`` then comes from the
    residuals, ``chi2_per_dof`` is in Nm^2).
    """

    load_N: np.ndarray
    load_std_N: np.ndarray
    condition_number: float
    observable: bool
    chi2_per_dof: float
    gradient_norm: float
    estimates: EstimateBatch
    solver: R.SolverInfo
    noise_known: bool = True
    #: With the readings' true loads (a log's truth_csv): the largest distance of the shared
    #: load from them, N; None without.
    load_error_N: float | None = None
    #: The readings' times, s, and true loads (N, 3), N, when known (a log; its truth_csv):
    #: carried into each reading's entry of the JSON.
    times_s: np.ndarray | None = None
    true_loads_N: np.ndarray | None = None

    def to_dict(self) -> dict:
        out = {f.name: R.jsonable(getattr(self, f.name)) for f in fields(self)
               if f.name not in ("estimates", "times_s", "true_loads_N")}
        t, truth = self.times_s, self.true_loads_N
        out["readings"] = [reading_result(
            self.estimates, i, math.inf, time_s=None if t is None else float(t[i]),
            true_load_N=None if truth is None else truth[i]).to_dict()
            for i in range(len(self.estimates))]
        out["ok"] = self.ok  # (as every result's to_dict has it)
        return out


def _per_axis(sigma, key):
    """A sigma: one positive number or three, as (3,)."""
    a = as_floats(sigma, key)
    if a.shape not in ((), (1,), (3,)) or not np.all(a > 0):
        raise TaskError("must be one positive number or three", key=key)
    return np.broadcast_to(a.ravel() if a.ndim else a, (3,)).astype(float)


def _shared_guess(problem, robot, qm, tau, prior):
    """The median of the per-reading loads and each reading's own springs, from every root
    the per-reading solve found (an unstable root is a start here, never an answer)."""
    X, ev, _ = _solve_all(problem, robot, qm, tau, "casadi")
    a = ev["eq"]
    f = np.median(X[:3, a], axis=1) if a.any() else prior
    return np.concatenate([f, np.where(a[None, :], X[3:], 0.0).T.ravel()])


def _shared_checks(problem, robot, qm, X, w, w0, prior, r_tau, pressure_kPa):
    """Reduced gradient (and its scale), cond of the data, and the load's variance of a shared
    load: the noise's, diag(H^-1) with H = M^T M + W_0^2, and the springs' spread's (the
    robot's ``stiffness_uncertainty``, zeros without), diag(A Sigma_k A^T) with
    A = H^-1 sum_i S_i^T W^2 T_k,i: one k for every reading, so it does not average out."""
    n, f = qm.shape[0], X[:3, 0]
    S, _, Tk = nlp.evaluate_batch(problem.sensitivity.function, X, qm.T, tile_robot(robot, n))
    S = _matrices(S, n)
    terms = np.einsum("nji,nj->ni", S, w**2 * r_tau)
    gnorm = float(np.max(np.abs(terms.sum(axis=0) + w0**2 * (f - prior))))
    scale = float(np.max(np.abs(terms).sum(axis=0))) + float(np.max(np.abs(w0**2 * f)))
    M = (w[:, None] * S).reshape(-1, 3)  # the weighted data rows, stacked
    H = M.T @ M + np.diag(w0**2)
    var_k = np.zeros(3)
    if _condition(H[None])[0] >= 1e15:
        return gnorm, scale, float(_condition(M[None])[0]), np.full(3, np.inf), var_k
    Hi = np.linalg.inv(H)
    spread = robot.stiffness_uncertainty
    if spread is not None:
        ns = robot.structure.n_springs
        Tk = np.reshape(Tk.T, (n, ns, 3)).transpose(0, 2, 1)  # (n, 3, n_springs)
        _, _, sigma = spread.box(robot.params.k, robot.spring_sigmas(pressure_kPa))
        A = Hi @ np.einsum("nji,j,njk->ik", S, w**2, Tk)
        var_k = np.einsum("ik,k,ik->i", A, sigma**2, A)
    return gnorm, scale, float(_condition(M[None])[0]), np.diag(Hi), var_k


#: IPOPT's answer is accepted when the reduced gradient (N^-1 units after weighting) is below
#: this relative to the largest term summed into it.
RTOL_STATIONARITY = 1e-6


def estimate_shared_load(robot: Robot, motor_angles_rad, motor_torques_Nm, pressure_kPa, *,
                         torque_sigma_Nm=1.0, prior_load_N=None, prior_sigma_N=None,
                         max_condition_number: float = MAX_CONDITION_NUMBER,
                         verify: str = "numpy") -> SharedLoadResult:
    """One end-effector load shared by n readings (a payload held while the arm moves).

    Weighted least squares with IPOPT over the load and every reading's spring angles:
    readings that are unobservable one by one can determine the load together. Every
    reading's equilibrium is re-checked in numpy; the optimality of the load is checked
    through the reduced gradient sum_i S_i^T w^2 r_i + w_0^2 (f - f_0).

    Parameters
    ----------
    robot : Robot
        The arm (geometry, spring stiffness, wrinkling criterion).
    motor_angles_rad : (n, 3) array_like
        Measured yaw, shoulder and elbow angles per reading, rad.
    motor_torques_Nm : (n, 3) array_like
        Load torques the three motors hold per reading, Nm.
    pressure_kPa : float or (n,) array_like
        Inflation gauge pressure, one for all readings or one per reading, kPa.
    torque_sigma_Nm : float or (3,) array_like or None, default 1.0
        Torque noise per motor, 1 sigma, Nm; the residuals are weighted by 1/sigma. None: the
        noise is not known; the readings weigh equally and ``load_std_N`` is estimated from
        the fit's own residuals (the linearized deviation at 1 Nm times sqrt(chi^2 per dof),
        the a-posteriori estimate; ``chi2_per_dof`` is then the mean squared torque residual
        per degree of freedom, Nm^2). Not with a prior (its weight is relative to the noise).
    prior_load_N : (3,) array_like, optional
        Mean of a Gaussian prior on the load, N (zero when only ``prior_sigma_N`` is given;
        without ``prior_sigma_N`` it has no effect).
    prior_sigma_N : float or (3,) array_like, optional
        Standard deviation of that prior, N; None: no prior.
    max_condition_number : float, default 100
        Dimensionless limit on the condition number of the stacked weighted sensitivities;
        above it (and without a prior) the status is "unobservable".
    verify : {"numpy", "casadi"}, default "numpy"
        Re-check every reading's equilibrium with the statics in numpy, or with the same
        model functions compiled by CasADi.

    Returns
    -------
    SharedLoadResult
        ``load_N`` (3,) N (NaN unless answered), ``load_std_N`` (3,) its linearized standard
        deviation, N; ``condition_number``, ``chi2_per_dof`` (the weighted misfit per degree
        of freedom, about 1 when the sigmas are right), and ``estimates``, the readings at the
        shared load.

    Raises
    ------
    TaskError
        Malformed or non-finite readings, a non-positive pressure, non-positive sigmas or a
        prior that is not three numbers.

    Examples
    --------
    Three readings of a 10 N / -15 N payload, made with :func:`simulate` (no noise):

    >>> import numpy as np
    >>> import inflarm_opt as ia
    >>> robot = ia.prototype()
    >>> motor = [[0.5, 0.3, 1.2], [0.2, 0.6, 1.0], [-0.3, 0.4, 1.5]]   # rad
    >>> torques = [ia.simulate(robot, q, [0, 10, -15]).motor_torques_Nm for q in motor]
    >>> r = ia.estimate_shared_load(robot, motor, torques, 50, torque_sigma_Nm=0.02)
    >>> print(r.status, r.message)
    solved one load for 3 readings, verified
    >>> np.allclose(r.load_N, [0, 10, -15]), r.load_std_N.round(3).tolist()
    (True, [0.016, 0.021, 0.031])
    """
    require_robot(robot)
    _check_options(max_condition_number, verify)
    qm, tau, p = _as_readings(motor_angles_rad, motor_torques_Nm, pressure_kPa, robot)
    if robot.stiffness_varies:  # k(p): the readings' springs at their pressure's k
        if not np.all(p == p[0]):
            raise TaskError("must be one pressure for every reading of a shared load on a robot"
                            " whose k depends on it (a stiffness table)", key="pressure_kPa")
        robot = robot.at_pressure(float(p[0]))
    unknown = torque_sigma_Nm is None
    if unknown and prior_sigma_N is not None:
        raise TaskError("give the torque noise with a prior (the prior's weight is relative"
                        " to it)", key="torque_sigma_Nm")
    w = 1.0 / _per_axis(1.0 if unknown else torque_sigma_Nm, "torque_sigma_Nm")
    prior = np.zeros(3) if prior_load_N is None else as_floats(prior_load_N, "prior_load_N",
                                                                (3,))
    w0 = np.zeros(3) if prior_sigma_N is None else \
        1.0 / _per_axis(prior_sigma_N, "prior_sigma_N")
    n = qm.shape[0]
    t0 = time.perf_counter()
    problem, ls = nlp.build_estimation(robot), nlp.build_shared_load(robot, n)
    t1 = time.perf_counter()
    x, stats, obj = ls.solve(_shared_guess(problem, robot, qm, tau, prior), robot, qm, tau, w,
                             prior, w0)
    ns = robot.structure.n_springs
    X = np.vstack([np.repeat(x[:3, None], n, axis=1), x[3:].reshape(n, ns).T])
    ev = _evaluate(problem, robot, qm, tau, X, verify, math.inf)
    batch = _assemble(problem, robot, qm, tau, p, X, ev, math.inf, None)
    gnorm, scale, cond, var, var_k = _shared_checks(problem, robot, qm, X, w, w0, prior,
                                                    ev["r_tau"], float(p[0]))
    # accepted on our own checks: IPOPT often stops on "search direction too small" at 1e-12
    converged = bool(np.all(ev["eq"])) and gnorm <= RTOL_STATIONARITY * max(scale, 1.0)
    dof = 3 * n - 3 + int(np.count_nonzero(w0))  # 0: one reading fits exactly
    status, msg = _shared_status(converged, cond, max_condition_number, bool(np.any(w0 > 0)),
                                 batch, stats, gnorm, bool(np.all(ev["eq"])),
                                 robot.motor_torque_limits_Nm)
    load = x[:3] if status in ANSWERED else np.full(3, np.nan)
    info = R.SolverInfo("ipopt", str(stats.get("return_status")), int(stats.get("iter_count", -1)),
                        time.perf_counter() - t1, t1 - t0, 1)
    chi2 = float(obj) / dof if dof > 0 else math.nan
    if unknown:  # the a-posteriori deviation: the noise estimated from the residuals (none
        # to estimate it from without a degree of freedom: the deviation is not known)
        var = var * chi2
    # the sensor noise's and the springs' spread's; none for a load not reported
    std = np.sqrt(var + var_k) if status in ANSWERED else np.full(3, np.nan)
    # every reading carries the shared load, so its deviation too
    batch = dataclasses.replace(batch, load_std_N=np.where(
        batch.answered[:, None], np.broadcast_to(std, (n, 3)), np.nan))
    return SharedLoadResult(status, msg, load, std, cond, cond <= max_condition_number,
                            chi2, gnorm, batch, info, noise_known=not unknown)


def _shared_status(converged, cond, limit, has_prior, batch, stats, gnorm, feasible,
                   torque_limits=None):
    """The fit's status: the condition number is only judged at an iterate where every
    reading is an equilibrium (else the fit did not converge); measured torques over a
    motor's limit (``torque_limits``) come before the wrinkling bound, as for a reading."""
    counts = batch.counts()
    if feasible and not (has_prior or cond <= limit):
        return UNOBSERVABLE, (f"condition number {cond:.3g} > {limit:g}: the readings do not"
                              " determine the load")
    if not converged:
        return NOT_CONVERGED, (f"IPOPT: {stats.get('return_status')}, reduced gradient"
                               f" {gnorm:.2g}, {counts[NOT_CONVERGED]} readings unverified")
    if counts[UNSTABLE] or counts[NOT_CONVERGED]:
        worst = float(np.nanmin(batch.stiffness_margin_Nm_per_rad))
        return UNSTABLE, (f"{counts[UNSTABLE] + counts[NOT_CONVERGED]} of {len(batch)} readings"
                          " sit at unstable (or folded, or through the floor) equilibria under"
                          f" the shared load (smallest stiffness eigenvalue {worst:.3g} Nm/rad)")
    if counts[TORQUE_LIMIT]:
        over = np.abs(batch.motor_torques_Nm) - np.asarray(torque_limits, float)
        i, m = np.unravel_index(int(np.argmax(over)), over.shape)
        return TORQUE_LIMIT, (
            f"{counts[TORQUE_LIMIT]} of {len(batch)} readings' measured torques exceed a motor's"
            f" limit (worst: the {MOTOR_NAMES[m]} motor at"
            f" {abs(float(batch.motor_torques_Nm[i, m])):.3g} Nm against"
            f" {float(torque_limits[m]):.3g} Nm, reading {i}): the load is the model's, but the"
            " motors could not hold it (check the torque sensors and motor_torque_limits_Nm)")
    if counts[OUTSIDE_VALIDITY]:
        return OUTSIDE_VALIDITY, f"{counts[OUTSIDE_VALIDITY]} of {len(batch)} readings exceed M_w"
    data = "" if cond <= limit else \
        f"; the data alone do not determine it (cond {cond:.3g}), the prior does"
    return SOLVED, f"one load for {len(batch)} readings, verified{data}"
