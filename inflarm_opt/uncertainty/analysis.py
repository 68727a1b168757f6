"""What the springs' spread does to a pose answer, with its motor angles fixed.

For the stiffness box k in [k_lo, k_hi] (one interval per spring,
:class:`~inflarm_opt.model.stiffness.StiffnessUncertainty`):

* **worst case**: the largest distance from the EE to the target over the box, an NLP over
  the spring stiffnesses and angles (:func:`build_worst_case_nlp`: maximize |p_e - t|^2
  subject to the equilibrium at the fixed motor angles), started from the box's worst vertices
  (all 2^n are evaluated first by batched Newton); every answer is re-checked in numpy;
* **linearized spread**: dx_e/dk from the implicit function theorem on the equilibrium
  r(q_k, k) = k q_k - tau_k(q) = 0: dq_k/dk = -H^-1 diag(q_k) (H the springs' stiffness under
  load), dx_e/dk = J_v,k dq_k/dk; with independent springs of standard deviation sigma, the EE
  covariance S diag(sigma^2) S^T and its root-mean-square error sqrt(trace);
* **robust minimum pressure**: the largest minimum pressure over the box (the link moments at
  every vertex, and an NLP maximizing each link's moment from its worst vertex).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from dataclasses import dataclass, field, fields

import casadi as ca
import numpy as np

from ..core.nlp import BuiltNLP, evaluate_batch, with_robot
from ..core.results import jsonable
from ..core.verify import ATOL_BOUND
from ..forward import problem as fwd
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure

#: Vertices whose NLP is started (the worst ones by the measure).
NLP_STARTS = 3
#: An NLP answer counts when its equilibrium residual is below this, Nm.
ATOL_EQUILIBRIUM_NM = 1e-9


@dataclass(frozen=True)
class PoseUncertainty:
    """The stiffness spread's effect on one pose answer (motor angles fixed).

    Attributes
    ----------
    k_low_Nm_per_rad, k_high_Nm_per_rad, sigma_Nm_per_rad : (n_springs,)
        The box and the standard deviations used.
    pressure_kPa : the pressure whose k is the nominal one, kPa.
    worst_case_error_m : the largest |p_e - target| over the box, m.
    worst_case_k_Nm_per_rad : (n_springs,) the stiffness reaching it.
    worst_case_ee_m : (3,) where the EE is then, m.
    vertex_error_m : the largest error at the box's vertices alone, m.
    sigma_error_m : the linearized root-mean-square EE error, sqrt(trace(cov)), m.
    covariance_m2 : (3, 3) the linearized EE covariance, m^2.
    sensitivity_m_per_Nm_rad : (3, n_springs) dx_e/dk, m per Nm/rad.
    robust_min_pressure_kPa : the largest minimum pressure over the box, kPa.
    nominal_min_pressure_kPa : the minimum pressure at the nominal k, kPa.
    vertex_ee_m : (2^n_springs, 3) where the EE is at each vertex of the box, m (NaN at an
        unverified vertex).
    unverified_vertices : the vertices where neither Newton from the answer nor the
        continuation in k finds an admissible (converged, within +-90 deg, stable, above the
        robot's floor) equilibrium: the arm may fold, buckle or pass through the floor there,
        and every number above covers the other vertices only.
    """

    k_low_Nm_per_rad: np.ndarray
    k_high_Nm_per_rad: np.ndarray
    sigma_Nm_per_rad: np.ndarray
    pressure_kPa: float
    worst_case_error_m: float
    worst_case_k_Nm_per_rad: np.ndarray
    worst_case_ee_m: np.ndarray
    vertex_error_m: float
    sigma_error_m: float
    covariance_m2: np.ndarray
    sensitivity_m_per_Nm_rad: np.ndarray
    robust_min_pressure_kPa: float
    nominal_min_pressure_kPa: float
    vertex_ee_m: np.ndarray = None
    extra: dict = field(default_factory=dict)
    unverified_vertices: int = 0

    def to_dict(self) -> dict:
        out = {f.name: jsonable(getattr(self, f.name)) for f in fields(self) if f.name != "extra"}
        out.update(jsonable(self.extra))
        return out


def _x_layout(structure: Structure) -> Layout:
    return Layout(("k", structure.n_springs), ("qk", structure.n_springs))


def _p_layout(structure: Structure) -> Layout:
    return with_robot(structure, ("motor", structure.n_motors), ("target", 3), ("load", 3),
                      ("weights", 1 + structure.n_links))


class WorstCaseNLP(BuiltNLP):
    """max w_0 |p_e - t|^2 + sum_i w_i (M_i / M_ref)^2 over (k, q_k) at fixed motor angles,
    subject to the equilibrium; the weights choose the measure (the EE error or a link's
    moment)."""

    def __init__(self, structure: Structure):
        self.structure = structure
        x, p = _x_layout(structure), _p_layout(structure)
        xs, ps = ca.SX.sym("x", x.size), ca.SX.sym("par", p.size)
        xb, pb = x.unpack(xs), p.unpack(ps)
        arm = params_from_vector(structure, pb["robot"])
        arm = dataclasses.replace(arm, k=xb["k"])
        q = structure.assemble(pb["motor"], xb["qk"])
        err2 = ca.sumsqr(statics.ee_position(arm, q) - pb["target"])
        m2 = statics.link_moments_squared(arm, q)
        w = pb["weights"]
        f = w[0] * err2 / 1e-4 + sum(w[1 + i] * m2[i] / 100.0 for i in range(m2.shape[0]))
        g = statics.equilibrium_residual(arm, q, pb["load"])
        super().__init__("worst_case", x, p, -f, g, xs, ps)


@functools.lru_cache(maxsize=8)
def build_worst_case_nlp(structure: Structure) -> WorstCaseNLP:
    """The worst-case NLP of a structure, built once."""
    return WorstCaseNLP(structure)


def _vectors(robot: Robot, K) -> np.ndarray:
    """The robot's parameter vector with each row of K (M, n_springs) as its k: (size, M)."""
    st = robot.structure
    V = np.repeat(robot.vector[:, None], len(K), axis=1)
    V[st.parameters.slice("k"), :] = np.asarray(K, float).T
    return V


def _newton(robot: Robot, K, motor, load, X0):
    """Batched Newton on the springs' equilibrium with each row of K (M, n_springs) as its k,
    from spring angles X0 (M, n_springs); ``motor``, ``load``: (3,) or (M, 3)."""
    st = robot.structure
    fn = fwd._newton(st).function
    M = len(K)
    lay = fwd.layout(st)
    par = np.zeros((lay.size, M))
    par[lay.slice("motor"), :] = np.broadcast_to(np.asarray(motor, float), (M, 3)).T
    par[lay.slice("load"), :] = np.broadcast_to(np.asarray(load, float), (M, 3)).T
    par[lay.slice("robot"), :] = _vectors(robot, K)
    X = np.array(np.asarray(X0, float).T)
    for _ in range(fwd.NEWTON_ROUNDS):
        X, r = evaluate_batch(fn, X, par)
        if not np.any(np.isfinite(r) & (r > fwd.NEWTON_ABSTOL_NM)):
            break
    return X.T


def admissible(robot: Robot, K, Q, load) -> np.ndarray:
    """(M,) bool: which joint vectors Q (M, n) are admissible equilibria of ``robot`` with
    each row of K (M, n_springs) as its k (numpy, independent of the Newton that found them):
    residual k q_k - J_k^T f_e - tau_g,k below :data:`ATOL_EQUILIBRIUM_NM`, every spring within
    +-90 deg, stable (the stiffness under load, with that k, positive definite) and, with the
    robot's floor, every point of the arm above it."""
    st = robot.structure
    Q, K = np.asarray(Q, float), np.asarray(K, float)
    finite = np.all(np.isfinite(Q), axis=1)
    Qc = np.where(finite[:, None], Q, 0.0)
    qk = Qc[:, list(st.spring_joints)]
    k0 = np.asarray(robot.params.k, float)
    # with k0 the nominal: tau_k = k0 q_k - r0, so the row's residual is K q_k - tau_k
    res = K * qk - (k0 * qk - statics.equilibrium_residual(robot, Qc, load))
    H = statics.stiffness_matrix(robot, Qc, load)
    idx = np.arange(st.n_springs)
    H[:, idx, idx] += K - k0  # symmetric by construction, as statics.stability_margin's
    margin = np.linalg.eigvalsh(H)[:, 0]
    above = np.ones(len(Q), bool)
    if robot.floor_z_m is not None:  # the arm at that k must not pass through the floor
        above = np.min(statics.floor_heights(robot, Qc), axis=-1) >= robot.floor_z_m - ATOL_BOUND
    return finite & (np.max(np.abs(res), axis=1) <= ATOL_EQUILIBRIUM_NM) & \
        (np.max(np.abs(qk), axis=1) <= SPRING_LIMIT_RAD) & (margin > 0) & above


#: A vertex whose Newton from the answer's spring angles finds no admissible root is reached by
#: continuation: k moved from the nominal to the vertex in these fractions, each solve starting
#: from the last.
K_CONTINUATION = (0.25, 0.5, 0.75, 1.0)


def _equilibria(robot: Robot, K, motor, load, guess):
    """(QK (M, n_springs), ok (M,)): the springs' equilibrium for each row of K (M, n_springs)
    as the k (batched Newton from ``guess``, then the continuation in k of
    :data:`K_CONTINUATION` from the nominal k for the rows without an admissible root), and
    which rows are admissible (:func:`admissible`; the others' angles are NaN). ``motor``
    (3,) or (M, 3), ``load`` (3,) or (M, 3), ``guess`` (n_springs,) or (M, n_springs)."""
    st = robot.structure
    K = np.asarray(K, float)
    M = len(K)
    motor = np.broadcast_to(np.asarray(motor, float), (M, 3))
    load = np.broadcast_to(np.asarray(load, float), (M, 3))
    X0 = np.broadcast_to(np.asarray(guess, float), (M, st.n_springs))
    QK = _newton(robot, K, motor, load, X0)
    ok = admissible(robot, K, st.assemble(motor, QK), load)
    bad = np.flatnonzero(~ok)
    if bad.size:
        k0 = np.asarray(robot.params.k, float)
        X = X0[bad]
        for s in K_CONTINUATION:
            X = _newton(robot, k0 + s * (K[bad] - k0), motor[bad], load[bad], X)
        good = admissible(robot, K[bad], st.assemble(motor[bad], X), load[bad])
        QK[bad[good]], ok[bad[good]] = X[good], True
    QK[~ok] = np.nan
    return QK, ok


def _robot_with_k(robot: Robot, k) -> Robot:
    """``robot`` with spring stiffnesses k (n_springs,) (per link: out-of-plane, in-plane)."""
    st = robot.structure
    links = tuple(dataclasses.replace(lk, stiffness_table=None, stiffness_Nm_per_rad=tuple(
        float(k[j]) for j in st.springs_of_link(i))) for i, lk in enumerate(robot.links))
    return dataclasses.replace(robot, links=links, stiffness_uncertainty=None)


def nominal_robot(robot: Robot, pressure_kPa: float) -> Robot:
    """``robot`` at the pressure's k (:meth:`Robot.at_pressure`), without its uncertainty: the
    arm the answer's spread is measured around."""
    return dataclasses.replace(robot.at_pressure(pressure_kPa), stiffness_uncertainty=None)


def sensitivity(robot: Robot, q, load):
    """dx_e/dk (3, n_springs) at the equilibrium q (n_joints,) under ``load``, m per Nm/rad."""
    st = robot.structure
    springs = list(st.spring_joints)
    H = statics.stiffness_matrix(robot, q, load)
    J = statics.jacobian(robot, q)[:3, springs]
    dq = -np.linalg.solve(H, np.diag(np.asarray(q, float)[springs]))
    return J @ dq


def analyze_pose(robot: Robot, motor_angles_rad, spring_angles_rad, target_m, load_N,
                 pressure_kPa: float, safety_factor: float = 1.0) -> PoseUncertainty:
    """The stiffness spread's effect on one answer (see the module docstring).

    Parameters
    ----------
    robot : Robot
        With ``stiffness_uncertainty``; its springs at the nominal k (``robot.at_pressure``).
    motor_angles_rad (3,), spring_angles_rad (n_springs,) : the answer, rad.
    target_m (3,), load_N (3,) : its target, m, and load, N.
    pressure_kPa : float
        The pressure the answer runs at (the tables' sigma_k are read there), kPa.
    safety_factor : float
        For the minimum pressures.

    Returns
    -------
    PoseUncertainty
    """
    spec = robot.stiffness_uncertainty
    nominal = nominal_robot(robot, pressure_kPa)
    st = nominal.structure
    k0 = np.asarray(nominal.params.k, float)
    lo, hi, sigma = spec.box(k0, robot.spring_sigmas(pressure_kPa))
    qm, target, load = (np.asarray(v, float) for v in (motor_angles_rad, target_m, load_N))
    q0 = st.assemble(qm, np.asarray(spring_angles_rad, float))
    S = sensitivity(nominal, q0, load)
    cov = S @ np.diag(sigma**2) @ S.T
    V = np.array(list(itertools.product(*zip(lo, hi))))  # the 2^n vertices
    QK, ok = _equilibria(nominal, V, qm, load, spring_angles_rad)
    Q = st.assemble(np.tile(qm, (len(V), 1)), QK)
    Qc = np.where(ok[:, None], Q, q0)  # the unverified vertices are left out below
    err = np.where(ok, np.linalg.norm(statics.ee_position(nominal, Qc) - target, axis=1),
                   -np.inf)
    moments = np.where(ok[:, None], _moments(nominal, Qc, V), 0.0)
    nlp = build_worst_case_nlp(st)
    lbx, ubx = nlp.bounds()
    ik, iq = nlp.x.slice("k"), nlp.x.slice("qk")
    lbx[ik], ubx[ik] = lo, hi
    lbx[iq], ubx[iq] = -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD
    bounds = (lbx, ubx, np.zeros(nlp.n_g), np.zeros(nlp.n_g))

    def climb(weights, order):
        best = []
        for i in order[:NLP_STARTS]:
            x, _, _, _ = nlp.solve(np.concatenate([V[i], QK[i]]), nominal, *bounds,
                                   motor=qm, target=target, load=load, weights=weights)
            k, qk = np.clip(x[ik], lo, hi), x[iq]  # IPOPT may end a hair past a bound
            q = st.assemble(qm, qk)
            if admissible(nominal, k[None], q[None], load)[0]:
                best.append((k, q))
        return best

    worst = (err.max(), V[int(np.argmax(err))], Qc[int(np.argmax(err))]) if ok.any() else \
        (np.nan, np.full(st.n_springs, np.nan), np.full(st.n_joints, np.nan))
    n_w = 1 + st.n_links
    order = np.argsort(-err)[:int(ok.sum())]  # the verified vertices, worst first
    for k, q in climb(np.eye(n_w)[0], order):
        e = float(np.linalg.norm(statics.ee_position(_robot_with_k(nominal, k), q) - target))
        if not e <= worst[0]:
            worst = (e, k, q)
    m_max = moments.max(axis=0)  # per link, over the vertices
    for link in range(st.n_links):
        for k, q in climb(np.eye(n_w)[1 + link],
                          np.argsort(-np.where(ok, moments[:, link], -np.inf))[:int(ok.sum())]):
            m = statics.link_moments(_robot_with_k(nominal, k), q)
            m_max = np.maximum(m_max, m)
    p0 = statics.required_pressure_kPa(nominal, statics.link_moments(nominal, q0), safety_factor)
    robust = statics.required_pressure_kPa(nominal, m_max, safety_factor)
    e_w, k_w, q_w = worst
    return PoseUncertainty(
        k_low_Nm_per_rad=lo, k_high_Nm_per_rad=hi, sigma_Nm_per_rad=sigma,
        pressure_kPa=float(pressure_kPa), worst_case_error_m=float(e_w),
        worst_case_k_Nm_per_rad=np.asarray(k_w, float),
        worst_case_ee_m=statics.ee_position(_robot_with_k(nominal, k_w), q_w)
        if np.all(np.isfinite(k_w)) else np.full(3, np.nan),
        vertex_error_m=float(err.max()) if ok.any() else np.nan,
        sigma_error_m=float(np.sqrt(np.trace(cov))),
        covariance_m2=cov, sensitivity_m_per_Nm_rad=S,
        robust_min_pressure_kPa=float(max(robust, p0)), nominal_min_pressure_kPa=float(p0),
        vertex_ee_m=np.where(ok[:, None], statics.ee_position(nominal, Qc), np.nan),
        unverified_vertices=int((~ok).sum()))


@dataclass(frozen=True)
class PathUncertainty:
    """The stiffness spread's effect on a trajectory answer (motor angles fixed), per sample.

    Attributes
    ----------
    k_low_Nm_per_rad, k_high_Nm_per_rad, sigma_Nm_per_rad : (n_springs,) the box and sigmas.
    vertex_error_m : (N,) each sample's largest EE error at the box's vertices, m.
    sigma_error_m : (N,) each sample's linearized root-mean-square EE error, m.
    worst_case_error_m : the largest over the path: the NLP's at the worst vertex sample, m.
    worst_sample : the sample it is at (0-based).
    robust_min_pressure_kPa : the largest minimum pressure over the vertices and samples, kPa.
    nominal_min_pressure_kPa : the path's at the nominal k, kPa.
    unverified_vertices : (vertex, sample) pairs without an admissible equilibrium (see
        :class:`PoseUncertainty`), left out of the numbers above.
    """

    k_low_Nm_per_rad: np.ndarray
    k_high_Nm_per_rad: np.ndarray
    sigma_Nm_per_rad: np.ndarray
    vertex_error_m: np.ndarray
    sigma_error_m: np.ndarray
    worst_case_error_m: float
    worst_sample: int
    robust_min_pressure_kPa: float
    nominal_min_pressure_kPa: float
    unverified_vertices: int = 0

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


def analyze_path(robot: Robot, motor_angles_rad, spring_angles_rad, targets_m, loads_N,
                 pressure_kPa: float, safety_factor: float = 1.0) -> PathUncertainty:
    """:func:`analyze_pose` for every sample of a path: the vertices and the linearized spread
    per sample (batched), the worst-case NLP at the sample with the worst vertex.

    Parameters
    ----------
    motor_angles_rad (N, 3), spring_angles_rad (N, n_springs), targets_m (N, 3),
    loads_N (N, 3) : the answer, its targets and loads (rad, m, N).
    pressure_kPa : the pressure it runs at, kPa.
    """
    spec = robot.stiffness_uncertainty
    nominal = nominal_robot(robot, pressure_kPa)
    st = nominal.structure
    lo, hi, sigma = spec.box(nominal.params.k, robot.spring_sigmas(pressure_kPa))
    QM, QK0, T, F = (np.asarray(a, float) for a in (motor_angles_rad, spring_angles_rad,
                                                     targets_m, loads_N))
    n = len(QM)
    V = np.array(list(itertools.product(*zip(lo, hi))))
    nv = len(V)
    rows = np.repeat(np.arange(n), nv)
    K = np.tile(V, (n, 1))
    QK, ok = _equilibria(nominal, K, QM[rows], F[rows], QK0[rows])
    Q = np.where(ok[:, None], st.assemble(QM[rows], QK), st.assemble(QM, QK0)[rows])
    err = np.linalg.norm(statics.ee_position(nominal, Q) - T[rows], axis=1)
    err = np.where(ok, err, -np.inf).reshape(n, nv).max(axis=1)
    err = np.where(np.isfinite(err), err, np.nan)  # a sample without a verified vertex: NaN
    m = np.where(ok[:, None], _moments(nominal, Q, K), 0.0)
    robust = float(np.max(statics.required_pressure_kPa(nominal, m, safety_factor)))
    q0 = st.assemble(QM, QK0)
    sig = np.array([np.sqrt(np.trace(S @ np.diag(sigma**2) @ S.T))
                    for S in (sensitivity(nominal, q0[i], F[i]) for i in range(n))])
    p0 = float(np.max(statics.required_pressure_kPa(nominal, statics.link_moments(nominal, q0),
                                                    safety_factor)))
    i = int(np.nanargmax(err)) if np.isfinite(err).any() else 0
    one = analyze_pose(robot, QM[i], QK0[i], T[i], F[i], pressure_kPa, safety_factor)
    return PathUncertainty(
        k_low_Nm_per_rad=lo, k_high_Nm_per_rad=hi, sigma_Nm_per_rad=sigma, vertex_error_m=err,
        sigma_error_m=sig,
        worst_case_error_m=float(np.nanmax([one.worst_case_error_m, np.nanmax(err)]))
        if np.isfinite(err).any() else np.nan,
        worst_sample=i, robust_min_pressure_kPa=max(robust, p0, one.robust_min_pressure_kPa),
        nominal_min_pressure_kPa=p0, unverified_vertices=int((~ok).sum()))


def _moments(robot, Q, K):
    """Link moments (M, n_links) of Q (M, n) with each row's own k (M, n_springs)."""
    st = robot.structure
    t = np.asarray(K, float) * Q[:, list(st.spring_joints)]
    a, b = np.array(st.hinge_springs()).T
    m = np.sqrt(t[:, a] ** 2 + t[:, b] ** 2)
    return np.stack([m[:, list(st.hinges_of_link(i))].max(axis=1) for i in range(st.n_links)],
                    axis=1)


__all__ = ["PathUncertainty", "PoseUncertainty", "admissible", "analyze_path", "analyze_pose",
           "build_worst_case_nlp", "sensitivity"]
