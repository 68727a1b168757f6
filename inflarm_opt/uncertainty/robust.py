"""Robust compensation: motor angles that keep the EE nearest the target for every stiffness of
the box, not only for the nominal one.

A scenario NLP over the box's vertices (one stiffness vector k_s per scenario):

    variables   q_m (shared motor angles), q_k,s (the springs of each scenario), t
    minimize    t
    subject to  k_s q_k,s - tau_k(q_m, q_k,s) = 0            (each scenario's equilibrium)
                |p_e(q_m, q_k,s) - target|^2 / scale <= t    (the epigraph of the worst error)
                every spring within +-90 deg

started from the nominal answer (its motor angles, each vertex's equilibrium there). Its worst
error over the whole box is then measured like the nominal answer's
(:func:`~inflarm_opt.uncertainty.analysis.analyze_pose`), so the two compare on one scale; angles
no better than the nominal answer's there are not reported (the nominal ones are, with
``kept_nominal``): the NLP holds only the vertices admissible at the nominal answer, has no
stability constraint, and a vertex may settle on another branch than the NLP's.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from ..core.nlp import BuiltNLP, with_robot
from ..core.results import jsonable
from ..forward.problem import equilibrium
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure
from .analysis import _equilibria, analyze_pose, nominal_robot

#: Squared errors are divided by this (1 cm^2) so that t is of order one.
SCALE_M2 = 1e-4


@dataclass(frozen=True)
class RobustCompensation:
    """The robust motor angles and what they buy against the nominal answer's.

    Attributes
    ----------
    motor_angles_rad : (3,) the robust motor angles, rad.
    spring_angles_rad : (n_springs,) the springs at the nominal k with them, rad.
    nominal_k_ee_error_m : their EE error at the nominal k, m (the nominal answer's is 0).
    worst_case_error_m : their worst EE error over the box, m.
    nominal_worst_case_error_m : the nominal answer's worst EE error over the box, m.
    scenarios : the box's vertices the NLP held.
    solver_status : IPOPT's return status (and, when the nominal angles are kept, why).
    kept_nominal : True when the scenario NLP's angles are no better over the whole box than
        the nominal answer's (the NLP holds only the vertices admissible at the nominal
        answer, and a vertex may settle on another branch): the nominal angles are reported.
    """

    motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    nominal_k_ee_error_m: float
    worst_case_error_m: float
    nominal_worst_case_error_m: float
    scenarios: int
    solver_status: str
    kept_nominal: bool = False

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


class ScenarioNLP(BuiltNLP):
    """The scenario NLP of the module docstring for ``n`` scenarios."""

    def __init__(self, structure: Structure, n: int):
        self.structure, self.n = structure, n
        ns = structure.n_springs
        x = Layout(("motor", structure.n_motors), ("qk", ns * n), ("t", 1))
        p = with_robot(structure, ("target", 3), ("load", 3), ("k", ns * n))
        xs, ps = ca.SX.sym("x", x.size), ca.SX.sym("par", p.size)
        xb, pb = x.unpack(xs), p.unpack(ps)
        base = params_from_vector(structure, pb["robot"])
        eq, err = [], []
        for s in range(n):
            arm = dataclasses.replace(base, k=pb["k"][s * ns:(s + 1) * ns])
            q = structure.assemble(xb["motor"], xb["qk"][s * ns:(s + 1) * ns])
            eq.append(statics.equilibrium_residual(arm, q, pb["load"]))
            err.append(ca.sumsqr(statics.ee_position(arm, q) - pb["target"]) / SCALE_M2
                       - xb["t"])
        self.n_eq = ns * n
        super().__init__("robust", x, p, xb["t"], ca.vertcat(*eq, *err), xs, ps)


@functools.lru_cache(maxsize=8)
def build_scenario_nlp(structure: Structure, n: int) -> ScenarioNLP:
    """The scenario NLP for ``n`` scenarios, built once per structure."""
    return ScenarioNLP(structure, n)


def _nominal_kept(qm0, qk0, nom, scenarios, status, kept=True) -> RobustCompensation:
    """The nominal answer's angles as the robust compensation (``status`` says why)."""
    return RobustCompensation(
        motor_angles_rad=qm0, spring_angles_rad=np.asarray(qk0, float), nominal_k_ee_error_m=0.0,
        worst_case_error_m=nom.worst_case_error_m,
        nominal_worst_case_error_m=nom.worst_case_error_m, scenarios=scenarios,
        solver_status=status, kept_nominal=kept)


def robust_compensation(robot: Robot, motor_angles_rad, spring_angles_rad, target_m, load_N,
                        pressure_kPa: float, nominal=None) -> RobustCompensation:
    """Motor angles minimizing the worst EE error over the box's vertices (the robot's
    ``stiffness_uncertainty`` at ``pressure_kPa``), from the nominal answer (its motor and
    spring angles); ``nominal``: its :class:`PoseUncertainty`, when already computed."""
    spec = robot.stiffness_uncertainty
    plain = nominal_robot(robot, pressure_kPa)
    st = plain.structure
    k0 = np.asarray(plain.params.k, float)
    lo, hi, _ = spec.box(k0, robot.spring_sigmas(pressure_kPa))
    V = np.array(list(itertools.product(*zip(lo, hi))))
    qm0, target, load = (np.asarray(v, float) for v in (motor_angles_rad, target_m, load_N))
    QK, keep = _equilibria(plain, V, qm0, load, spring_angles_rad)
    V, QK = V[keep], QK[keep]
    nom = nominal or analyze_pose(robot, qm0, spring_angles_rad, target, load, pressure_kPa)
    if not len(V):  # no vertex has an admissible equilibrium: nothing to hold, keep the answer
        return _nominal_kept(qm0, spring_angles_rad, nom, 0,
                             "not run: no vertex has an admissible equilibrium", kept=False)
    nlp = build_scenario_nlp(st, len(V))
    lbx, ubx = nlp.bounds()
    iq = nlp.x.slice("qk")
    lbx[iq], ubx[iq] = -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD
    if robot.motor_limits_rad is not None:
        im = nlp.x.slice("motor").start
        for j, (a, b) in enumerate(robot.motor_limits_rad):
            lbx[im + j], ubx[im + j] = a, b
    Q = st.assemble(np.tile(qm0, (len(V), 1)), QK)
    t0 = float(np.max(np.sum((statics.ee_position(plain, Q) - target) ** 2, axis=1))) / SCALE_M2
    x0 = nlp.x.pack(motor=qm0, qk=QK.ravel(), t=t0)
    lbg = np.concatenate([np.zeros(nlp.n_eq), np.full(len(V), -np.inf)])
    ubg = np.zeros(nlp.n_g)
    x, stats, _, _ = nlp.solve(x0, plain, lbx, ubx, lbg, ubg, target=target, load=load,
                               k=V.ravel())
    qm = x[nlp.x.slice("motor")]
    qk, q, ok = equilibrium(plain, qm, load, spring_angles_rad)
    status = str(stats.get("return_status", "unknown"))
    if not ok:  # no equilibrium at the nominal k near the robust angles: keep the nominal
        return _nominal_kept(qm0, spring_angles_rad, nom, len(V),
                             f"{status}; the arm has no admissible equilibrium at the nominal k"
                             " near its angles: the nominal angles are kept")
    rob = analyze_pose(robot, qm, qk, target, load, pressure_kPa)
    # measured over the whole box, and over every vertex the nominal answer holds (a vertex
    # left without an admissible equilibrium, folded, unstable or through the floor, would
    # make the worst case look smaller than it is)
    lost = np.isnan(rob.vertex_ee_m[:, 0]) & ~np.isnan(nom.vertex_ee_m[:, 0])
    if lost.any() or not rob.worst_case_error_m < nom.worst_case_error_m:
        n = int(lost.sum())
        why = f"{n} {'vertex' if n == 1 else 'vertices'} the nominal answer holds" \
            f" {'has' if n == 1 else 'have'} no admissible equilibrium with its angles" \
            if n else \
            f"its angles' worst case over the box, {rob.worst_case_error_m * 1e3:.2f} mm, is no" \
            " better than the nominal answer's"
        return _nominal_kept(qm0, spring_angles_rad, nom, len(V),
                             f"{status}; {why}: the nominal angles are kept")
    if robot.motor_limits_rad is None:  # the same angles, as a reader expects them
        qm = (qm + np.pi) % (2 * np.pi) - np.pi
    return RobustCompensation(
        motor_angles_rad=qm, spring_angles_rad=qk,
        nominal_k_ee_error_m=float(np.linalg.norm(statics.ee_position(plain, q) - target)),
        worst_case_error_m=rob.worst_case_error_m,
        nominal_worst_case_error_m=nom.worst_case_error_m, scenarios=len(V),
        solver_status=status)


__all__ = ["RobustCompensation", "build_scenario_nlp", "robust_compensation"]
