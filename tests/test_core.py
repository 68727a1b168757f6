"""The one model core: parameter layouts, structure as data, physics written once, one
verification and status catalogue for every job (issue 10)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.cli import main
from inflarm_opt.core import angles
from inflarm_opt.core.nlp import robot_symbols, symbolic_arm
from inflarm_opt.core.results import Result
from inflarm_opt.core.status import MEANINGS, Status, diagnose
from inflarm_opt.core.verify import verify_equilibria
from inflarm_opt.estimation import problem as est_problem
from inflarm_opt.forward import problem as fwd
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.model.params import ArmParams, Layout, params_from_vector
from inflarm_opt.model.robot import SPRING_LIMIT_RAD, Structure
from inflarm_opt.pose import problem as pose_problem
from inflarm_opt.trajectory import problem as traj_problem

from .reference import (
    ARTICLE_LOAD_N,
    ARTICLE_MOTOR_JOINTS,
    ARTICLE_N_JOINTS,
    ARTICLE_SPRING_JOINTS,
    ATOL_EXACT,
    ATOL_FD,
    FD_STEP,
    PAPER_TARGET_M,
    PROBLEMS,
    ROOT,
    robot_with_k,
)

ATOL_SENSITIVITY = 1e-6  # d q_k / d k: CasADi's exact derivative against central differences
K_STEP = 1e-3  # Nm/rad, the central-difference step in k
SOFT_K = 20.0  # Nm/rad: the paper's reading has only an unstable root (issue 10)


# --- (a) tier 1: layouts, structure, identities ---------------------------------------------


@pytest.mark.tier1
def test_layout_packs_and_unpacks_by_name():
    lay = Layout(("target", 3), ("load", 3), ("safety_factor", 1)) + Layout(("robot", 2))
    v = lay.pack(target=[1, 2, 3], load=[4, 5, 6], safety_factor=1.5, robot=[7, 8])
    assert lay.size == 9 and v.tolist() == [1, 2, 3, 4, 5, 6, 1.5, 7, 8]
    b = lay.unpack(v)
    assert b["load"].tolist() == [4, 5, 6] and b["robot"].tolist() == [7, 8]
    cols = lay.pack_columns(2, target=[[1, 2, 3], [4, 5, 6]], load=[0, 0, 1], safety_factor=1,
                            robot=[7, 8])
    assert cols.shape == (9, 2) and cols[:, 1].tolist() == [4, 5, 6, 0, 0, 1, 1, 7, 8]
    sym = lay.unpack(ca.SX.sym("p", 9))
    assert sym["target"].shape == (3, 1)
    with pytest.raises(ia.TaskError, match="load"):
        lay.pack(target=[1, 2, 3], load=[4, 5], safety_factor=1, robot=[7, 8])
    with pytest.raises(ia.TaskError, match="unknown"):
        lay.pack(target=[1, 2, 3], load=[4, 5, 6], safety_factor=1, robot=[7, 8], extra=1)


@pytest.mark.tier1
def test_robot_vector_is_its_numbers_in_the_layout():
    r = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=(100.0, 200.0), radius_m=0.05),
                        ia.Link(length_m=0.7, hinge_offset_m=0.05)),
                 wrinkling_criterion="onset")
    b = r.structure.parameters.unpack(r.vector)
    assert b["k"].tolist() == [100.0, 200.0, 172.71, 172.71]
    assert b["length"].tolist() == [0.6, 0.7] and b["hinge"].tolist() == [0.03, 0.05]
    assert b["radius"].tolist() == [0.05, 0.055]
    assert b["wrinkling"][0] == pytest.approx(np.pi / 2)
    np.testing.assert_array_equal(r.params.k, b["k"])


@pytest.mark.tier1
def test_structure_is_data_of_the_robot():
    st = ia.Robot().structure
    assert (st.n_joints, st.motor_joints, st.spring_joints) == (
        ARTICLE_N_JOINTS, ARTICLE_MOTOR_JOINTS, ARTICLE_SPRING_JOINTS)
    assert st.spring_link == (0, 0, 1, 1) and st.hinge_springs() == ((0, 1), (2, 3))
    three = Structure((3, 2))
    assert three.n_joints == 3 + 2 * 5 and three.n_springs == 10
    assert three.motor_joints == (0, 1, 8)
    q = three.assemble(np.array([1.0, 2.0, 3.0]), np.arange(10.0) + 10)
    assert q[list(three.motor_joints)].tolist() == [1, 2, 3]
    assert q[list(three.spring_joints)].tolist() == list(np.arange(10.0) + 10)


def _multi_hinge_params(hinges=(3, 2)):
    st = Structure(hinges)
    offsets = [0.03, 0.2, 0.4][: hinges[0]] + [0.05, 0.3][: hinges[1]]
    v = st.parameters.pack(k=np.full(st.n_springs, 150.0), length=[0.6, 0.55], hinge=offsets,
                           radius=[0.055, 0.05], wrinkling=np.pi**2 / 4, gravity=np.zeros(3),
                           link_mass=[0.0, 0.0], motor_mass=[0.0], ee_mass=0.0)
    return params_from_vector(st, v)


@pytest.mark.tier1
def test_any_hinge_count_at_zero_springs_is_the_rigid_arm():
    P = _multi_hinge_params()
    st = P.structure
    rng = np.random.default_rng(1)
    for qm in rng.uniform(-2, 2, (5, 3)):
        q = st.assemble(qm, np.zeros(st.n_springs))
        np.testing.assert_allclose(statics.ee_position(P, q),
                                   kin.forward_kinematics(qm, kin.rigid_dh(P)), atol=ATOL_EXACT)
        # with no load every spring is at rest and stable with margin min(k)
        assert np.max(np.abs(statics.equilibrium_residual(P, q, np.zeros(3)))) == 0
        assert statics.stability_margin(P, q, np.zeros(3)) == pytest.approx(150.0, rel=1e-6)


@pytest.mark.tier1
def test_physics_is_the_same_on_numpy_sx_mx_and_dm(robot):
    """Every function of the physics written once, on numbers and on SX, MX and DM (q and a
    second input: the load, or the motor torques for the load from them). The load from the
    torques had failed on MX and DM, the stiffness matrix and the stability margin on DM."""
    q = np.array([0.3, 0.5, 0.02, -0.03, 1.0, 0.04, 0.01])
    f = np.asarray(ARTICLE_LOAD_N, float)
    tau = statics.motor_load_torques(robot, q, f)
    fns = {"residual": (statics.equilibrium_residual, f),
           "motor": (statics.motor_load_torques, f), "step": (statics.spring_step, f),
           "motor residual": (lambda a, q, t: statics.motor_torque_residual(a, q, f, t), tau),
           "load from torques": (statics.load_from_motor_torques, tau),
           "spring torques": (lambda a, q, _: statics.spring_torques(a, q), f),
           "moments squared": (lambda a, q, _: statics.link_moments_squared(a, q), f),
           "wrinkling": (lambda a, q, _: statics.wrinkling_constraint(a, q, 30.0, 1.0), f),
           "stiffness": (statics.stiffness_matrix, f)}
    for name, (fn, b) in fns.items():
        on_numbers = fn(robot, q, b)
        assert isinstance(on_numbers, np.ndarray), name  # the wrinkling constraint gave a DM
        ref = np.ravel(on_numbers)
        for kind in (ca.SX, ca.MX):
            qs, bs = kind.sym("q", 7), kind.sym("b", 3)
            P, arm = robot_symbols(robot.structure, kind)
            F = ca.Function("f", [qs, bs, P], [fn(arm, qs, bs)])
            np.testing.assert_allclose(np.asarray(F(q, b, robot.vector)).ravel(order="F"), ref,
                                       atol=ATOL_EXACT, err_msg=f"{name} {kind.__name__}")
        dm = fn(params_from_vector(robot.structure, ca.DM(robot.vector)), ca.DM(q), ca.DM(b))
        assert isinstance(dm, ca.DM), name
        np.testing.assert_allclose(np.asarray(dm).ravel(order="F"), ref, atol=ATOL_EXACT,
                                   err_msg=f"{name} DM")
    margin = statics.stability_margin(params_from_vector(robot.structure, ca.DM(robot.vector)),
                                      ca.DM(q), ca.DM(f))
    assert float(margin) == pytest.approx(float(statics.stability_margin(robot, q, f)),
                                          abs=1e-9)
    P, arm = robot_symbols(robot.structure)
    with pytest.raises(ia.TaskError, match="principal minors"):
        statics.stability_margin(arm, ca.SX.sym("q", 7), f)


@pytest.mark.tier1
def test_load_from_motor_torques_inverts_the_motor_torques(robot, rng):
    Q = np.column_stack([rng.uniform(-3, 3, 20), rng.uniform(-1, 1, 20),
                         rng.uniform(0.01, 0.05, (20, 2)), rng.uniform(0.5, 2.5, 20),
                         rng.uniform(-0.05, 0.05, (20, 2))])
    F = rng.uniform(-20, 20, (20, 3))
    tau = statics.motor_load_torques(robot, Q, F)
    np.testing.assert_allclose(statics.load_from_motor_torques(robot, Q, tau), F, atol=1e-9)


@pytest.mark.tier1
def test_rigid_ik_branches_batched_and_symbolic_agree(robot):
    targets = np.array([[0.7, 0.4, 0.5], [0.2, -0.5, 0.9], [-0.6, 0.1, 0.2], [2.0, 0, 0]])
    motor, ok = kin.rigid_ik_branches(robot, targets)
    assert ok.tolist() == [True, True, True, False]
    for i in range(3):
        for b in range(4):
            p = kin.forward_kinematics(motor[i, b], kin.rigid_dh(robot))
            np.testing.assert_allclose(p, targets[i], atol=1e-12)
    t = ca.SX.sym("t", 3)
    P, arm = robot_symbols(robot.structure)
    branches, _ = kin.rigid_ik_branches(arm, t)
    F = ca.Function("ik", [t, P], branches)
    for b, out in enumerate(F(targets[0], robot.vector)):
        np.testing.assert_allclose(angles.wrap_angle(np.asarray(out).ravel() - motor[0, b]), 0,
                                   atol=1e-12)


@pytest.mark.tier1
def test_angle_helpers():
    lim = ((0.0, 2 * np.pi), (-1.0, 1.0), (-3.0, 3.0))
    out = angles.into_limits([-0.5, 0.2 + 2 * np.pi, 1.0], lim)
    np.testing.assert_allclose(out, [2 * np.pi - 0.5, 0.2, 1.0])
    path = np.column_stack([np.linspace(3.0, 3.4, 5), np.zeros(5), np.zeros(5)])
    path[:, 0] = angles.wrap_angle(path[:, 0])  # crosses +-pi
    assert np.max(np.abs(np.diff(angles.unwrap_path(path), axis=0))) < 0.2
    assert angles.nearest_branch([[0, 0, 1], [3, 0, -1]], [2 * np.pi, 0, 0.9]).tolist() == \
        pytest.approx([2 * np.pi, 0, 1])


@pytest.mark.tier1
def test_status_catalogue():
    assert Status.SOLVED == "solved" and f"{Status.UNSTABLE}" == "unstable"
    assert json.dumps({"s": Status.NOT_CONVERGED}) == '{"s": "not_converged"}'
    assert set(MEANINGS) == set(Status)
    assert diagnose(verified=True) == Status.SOLVED
    assert diagnose(verified=True, within_pressure=False) == Status.PRESSURE_EXCEEDED
    assert diagnose(verified=False, unstable_only=True, unreachable=True) == \
        Status.UNSTABLE_EQUILIBRIUM
    assert diagnose(verified=False, unreachable=True, solves_without_limits=True) == \
        Status.UNREACHABLE
    assert diagnose(verified=False) == Status.NOT_CONVERGED


@pytest.mark.tier1
def test_every_result_type_derives_from_result():
    from inflarm_opt.baseline import CLIKResult, FixedPointResult
    from inflarm_opt.characterization.result import Characterization
    from inflarm_opt.estimation.result import EstimateLogResult, EstimateResult
    from inflarm_opt.estimation.shared import SharedLoadResult
    from inflarm_opt.forward.solve import SimulationResult
    from inflarm_opt.pose.result import PoseResult
    from inflarm_opt.trajectory.result import TrajectoryResult

    for cls in (PoseResult, TrajectoryResult, EstimateResult, EstimateLogResult,
                SharedLoadResult, SimulationResult, FixedPointResult, CLIKResult,
                Characterization):
        assert issubclass(cls, Result), cls
        assert hasattr(cls, "raise_for_status") and hasattr(cls, "to_dict")


@pytest.mark.tier1
def test_the_physics_is_written_once():
    """`def` of each physical law exactly once in the package; nothing reads the old
    hard-coded stiffness vector or joint-index constants."""
    src = {p: p.read_text() for p in (ROOT / "inflarm_opt").rglob("*.py")}
    for name in ("equilibrium_residual", "spring_step", "stability_margin", "spring_torques",
                 "load_from_motor_torques", "motor_torque_residual", "link_moments_squared",
                 "wrinkling_constraint", "stiffness_matrix"):
        where = [p for p, s in src.items() if re.search(rf"^def {name}\(", s, re.M)]
        assert [p.name for p in where] == ["statics.py"], (name, where)
    for banned in ("stiffness_vector", "MOTOR_JOINTS", "SPRING_JOINTS", "robot.shape()"):
        assert not [p for p, s in src.items() if banned in s], banned
    bare = [p.name for p, s in src.items() if re.search(r"raise (ValueError|TypeError)\(", s)]
    assert not bare, f"bad input must raise TaskError: {bare}"
    outside_model = {p: s for p, s in src.items() if "model" not in p.parts}
    assert not [p for p, s in outside_model.items() if "(0, 1, 4)" in s or "(2, 3, 5, 6)" in s]


# --- (b) tier 2: derivatives with respect to the robot's numbers ---------------------------


@pytest.mark.tier2
def test_spring_angles_differentiate_with_respect_to_k(robot):
    """Robot numbers are parameters, so d q_k / d k comes from CasADi; check it against
    central differences of the forward equilibrium."""
    st = robot.structure
    qm = np.array([0.4, 0.3, 1.1])
    qk_s, P = ca.SX.sym("qk", st.n_springs), ca.SX.sym("robot", st.parameters.size)
    arm = params_from_vector(st, P)
    res = statics.equilibrium_residual(arm, st.assemble(qm, qk_s), ARTICLE_LOAD_N)
    # implicit function theorem: dq/dP = -(dr/dq)^-1 dr/dP
    dq_dP = -ca.solve(ca.jacobian(res, qk_s), ca.jacobian(res, P))
    F = ca.Function("sens", [qk_s, P], [dq_dP])
    qk, _, ok = fwd.equilibrium(robot, qm, ARTICLE_LOAD_N)
    assert ok
    exact = np.asarray(F(qk, robot.vector))[:, st.parameters.slice("k")]
    fd = np.zeros_like(exact)
    for j in range(st.n_springs):
        vals = []
        for h in (K_STEP, -K_STEP):
            ks = np.array(robot.params.k, float)
            ks[j] += h
            links = (ia.Link(stiffness_Nm_per_rad=tuple(ks[:2])),
                     ia.Link(stiffness_Nm_per_rad=tuple(ks[2:])))
            vals.append(fwd.equilibrium(ia.Robot(links=links), qm, ARTICLE_LOAD_N)[0])
        fd[:, j] = (vals[0] - vals[1]) / (2 * K_STEP)
    np.testing.assert_allclose(exact, fd, atol=ATOL_SENSITIVITY)
    assert np.all(np.diag(exact) * np.sign(qk) < 0)  # a stiffer spring bends less


@pytest.mark.tier2
def test_closed_form_stiffness_matrix_matches_differences_and_casadi(robot, rng):
    """The verification's H (closed form over the frames) against central differences of the
    equilibrium residual and against CasADi's exact Jacobian, on a multi-hinge arm too."""
    for arm in (robot, _multi_hinge_params()):
        st = arm.structure if hasattr(arm, "structure") else arm.structure
        Q = rng.uniform(-1.2, 1.2, (20, st.n_joints))
        F = rng.uniform(-30, 30, (20, 3))
        H = statics.stiffness_matrix(arm, Q, F)
        fd = np.zeros_like(H)
        for j, col in enumerate(st.spring_joints):
            d = np.zeros(st.n_joints)
            d[col] = FD_STEP
            fd[:, :, j] = (statics.equilibrium_residual(arm, Q + d, F)
                           - statics.equilibrium_residual(arm, Q - d, F)) / (2 * FD_STEP)
        np.testing.assert_allclose(H, fd, atol=ATOL_FD * 10)
        qs, fs = ca.SX.sym("q", st.n_joints), ca.SX.sym("f", 3)
        P, sym = robot_symbols(st)
        exact = ca.Function("H", [qs, fs, P], [statics.stiffness_matrix(sym, qs, fs)])
        vec = arm.vector if hasattr(arm, "vector") else st.parameters.pack(
            k=arm.k, length=arm.length, hinge=arm.hinge, radius=arm.radius,
            wrinkling=arm.wrinkling, gravity=arm.gravity, link_mass=arm.link_mass,
            motor_mass=arm.motor_mass, ee_mass=arm.ee_mass)
        for i in range(3):
            np.testing.assert_allclose(H[i], np.asarray(exact(Q[i], F[i], vec)), atol=1e-10)
        np.testing.assert_allclose(H, np.swapaxes(H, -1, -2), atol=1e-10)  # a Hessian


# --- (c) tier 3: one build for a sweep, one verification for every job ----------------------


@pytest.mark.tier3
def test_a_stiffness_sweep_builds_each_formulation_once():
    from inflarm_opt.pose import search

    pose_problem._build.cache_clear()
    traj_problem._build.cache_clear()
    est_problem._build.cache_clear()
    search.newton_function.cache_clear()
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 20)
    angles_seen = []
    for k in (120.0, 150.0, 172.71, 200.0, 220.0):
        robot = robot_with_k(k)
        pose = ia.solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
        assert pose.ok and pose.verification.ok
        angles_seen.append(pose.spring_angles_rad)
        assert ia.solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, method="nlp").ok  # the NLP
        assert ia.solve_trajectory(robot, path, ARTICLE_LOAD_N).ok
        assert ia.solve_trajectory(robot, path, ARTICLE_LOAD_N, method="nlp").ok  # the NLP
        tau, _ = statics.motor_load_torques(robot, fwd.equilibrium(robot, pose.motor_angles_rad,
                                                                   ARTICLE_LOAD_N)[1],
                                            ARTICLE_LOAD_N), None
        est = ia.estimate(robot, pose.motor_angles_rad, tau, 50.0)
        np.testing.assert_allclose(est.load_N, ARTICLE_LOAD_N, atol=1e-8)
    assert pose_problem._build.cache_info().misses == 1
    assert traj_problem._build.cache_info().misses == 1
    assert est_problem._build.cache_info().misses == 1
    assert search.newton_function.cache_info().misses == 1  # the compiled Newton steps too
    # the answers do change with k: the spring angles scale roughly as 1/k
    norms = [np.linalg.norm(a) for a in angles_seen]
    assert all(a > b for a, b in zip(norms, norms[1:]))


@pytest.mark.tier3
def test_simulate_returns_the_end_effector_and_lands_a_pose_on_its_target(robot):
    pose = ia.solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    sim = ia.simulate(robot, pose.motor_angles_rad, ARTICLE_LOAD_N)
    assert sim.ok and sim.status == "solved" and sim.verification.stable
    np.testing.assert_allclose(sim.ee_position_m, PAPER_TARGET_M, atol=1e-9)
    np.testing.assert_allclose(sim.motor_torques_Nm, pose.motor_torques_Nm, atol=1e-9)
    assert sim.to_dict()["ok"] is True
    with pytest.raises(ia.TaskError, match="motor_angles_rad"):
        ia.simulate(robot, [0, 0], ARTICLE_LOAD_N)


@pytest.mark.tier3
def test_verification_flags_a_folded_spring_and_an_unstable_equilibrium(robot):
    q = np.array([0.0, 0.5, 0.0, SPRING_LIMIT_RAD + 0.1, 1.0, 0.0, 0.0])
    v = verify_equilibria(robot, q[None], np.zeros(3))[0]
    assert not v.ok and any("beyond +-90 deg" in m for m in v.failures())


def _soft_paper_reading():
    """The shipped reading (problems/paper_estimate.yaml) read with k = 20 Nm/rad."""
    task = ia.load_task(PROBLEMS / "paper_estimate.yaml")
    s = task.spec
    return np.ravel(s.motor_angles_rad), np.ravel(s.motor_torques_Nm), float(np.ravel(s.pressure_kPa)[0])


@pytest.mark.tier3
def test_estimate_never_returns_an_unstable_root_as_an_answer():
    """Issue 10: with k = 20 Nm/rad the shipped reading's root is unstable (link 1 bent
    -41.5 deg, smallest stiffness eigenvalue -3.29 Nm/rad): status unstable, no load."""
    soft = robot_with_k(SOFT_K)
    qm, tau, p = _soft_paper_reading()
    r = ia.estimate(soft, qm, tau, p)
    assert r.status == Status.UNSTABLE and not r.ok
    assert r.stiffness_margin_Nm_per_rad == pytest.approx(-3.29, abs=0.01)
    assert np.all(np.isnan(r.load_N))
    assert "unstable" in r.message
    # the same reading on the article's robot is solved and stable
    stiff = ia.estimate(ia.Robot(), qm, tau, p)
    assert stiff.ok and stiff.stiffness_margin_Nm_per_rad > 0


@pytest.mark.tier3
def test_cli_estimate_with_soft_springs_reports_unstable(tmp_path, capsys):
    soft = tmp_path / "soft20.yaml"
    soft.write_text("robot:\n  spring_stiffness_Nm_per_rad: 20\n")
    code = main(["estimate", str(PROBLEMS / "paper_estimate.yaml"), "--robot", str(soft),
                 "--json", "-"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["status"] == "unstable"


@pytest.mark.tier3
def test_no_solved_reading_is_unstable_or_folded_in_a_soft_random_log():
    """Readings simulated at rest on soft arms, plus readings whose torques no stable rest
    explains: every answered reading is stable with springs within +-90 deg, and the
    stable ones simulated forward are found."""
    rng = np.random.default_rng(5)
    soft = robot_with_k(40.0)
    n = 300
    qm = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.2, 1.2, n),
                          rng.uniform(0.3, 2.8, n)])
    tau = rng.uniform(-12, 12, (n, 3))
    log = ia.estimate_log(soft, np.arange(n) * 0.01, qm, tau, 60.0, progress=False)
    e = log.estimates
    answered = e.answered
    assert answered.any() and (e.status == Status.UNSTABLE).any()
    assert np.all(e.stiffness_margin_Nm_per_rad[answered] > 0)
    assert np.all(np.abs(e.spring_angles_rad[answered]) <= SPRING_LIMIT_RAD + 1e-9)
    unstable = e.status == Status.UNSTABLE
    assert np.all(e.stiffness_margin_Nm_per_rad[unstable] <= 0)
    assert np.all(np.isnan(e.load_N[unstable]))


@pytest.mark.tier3
def test_readings_made_at_stable_rest_are_never_called_unstable():
    """Readings simulated at stable equilibria of soft arms: a stable root exists for each, so
    the restarts (nearest reading, rigid-arm load, reversed step, mirrored springs) must not
    settle for an unstable one; a reading that only has an unstable root found is rare enough
    that none of these 300 may be one."""
    rng = np.random.default_rng(11)
    for k in (20.0, 30.0):
        soft = robot_with_k(k)
        qms, taus = [], []
        while len(qms) < 150:
            qm = np.array([rng.uniform(-3, 3), rng.uniform(-1.2, 1.2), rng.uniform(0.4, 2.6)])
            sim = ia.simulate(soft, qm, rng.uniform(-15, 15, 3))
            if sim.ok:
                qms.append(qm)
                taus.append(sim.motor_torques_Nm)
        e = ia.estimate_log(soft, np.arange(150) * 0.01, np.array(qms), np.array(taus), 60.0,
                            progress=False).estimates
        assert not np.any(e.status == Status.UNSTABLE), k
        assert np.sum(e.answered) >= 140


@pytest.mark.tier3
def test_shared_load_fit_passes_the_same_checks(robot):
    rng = np.random.default_rng(2)
    qm = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-0.5, 0.5, 6),
                          rng.uniform(0.8, 2.0, 6)])
    tau = np.array([statics.motor_load_torques(robot, fwd.equilibrium(robot, a, ARTICLE_LOAD_N)[1],
                                               ARTICLE_LOAD_N) for a in qm])
    r = ia.estimate_shared_load(robot, qm, tau, 50.0)
    assert r.ok
    np.testing.assert_allclose(r.load_N, ARTICLE_LOAD_N, atol=1e-6)
    assert np.all(r.estimates.stiffness_margin_Nm_per_rad > 0)


@pytest.mark.tier3
def test_python_m_inflarm_opt_runs_a_task(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve",
                          str(PROBLEMS / "paper_pose.yaml"), "--json", "-"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["status"] == "solved"


@pytest.mark.tier1
def test_symbolic_arm_is_keyed_by_structure():
    assert symbolic_arm(ia.Robot().structure) is symbolic_arm(robot_with_k(50.0).structure)
    assert isinstance(ia.Robot().params, ArmParams)
    assert Path(ia.__file__).parent.name == "inflarm_opt"


@pytest.mark.tier1
def test_a_pressure_over_the_limit_reads_as_over_it():
    from inflarm_opt.core.status import over_limit_kPa

    assert over_limit_kPa(60.004, 60.0) == "60.004"
    assert over_limit_kPa(60.0000001, 60.0) == "60.000000100"
    assert over_limit_kPa(75.123, 60.0) == "75.12"


@pytest.mark.tier3
def test_reported_pressures_stay_inside_the_range(robot):
    rng = np.random.default_rng(8)
    for target, load in [(PAPER_TARGET_M, ARTICLE_LOAD_N)] + [
            (kin.forward_kinematics(q, kin.rigid_dh(robot)), rng.uniform(-3, 3, 3))
            for q in rng.uniform([-3, -1, 0.5], [3, 1, 2.5], (6, 3))]:
        r = ia.solve_pose(robot, target, load)
        assert r.ok
        lo, hi = robot.pressure_range_kPa
        assert lo <= r.pressure_kPa <= hi


@pytest.mark.tier1
def test_the_nearest_branch_breaks_a_tie_in_the_largest_gap_by_every_angle():
    """Both rigid branches are 43.5 deg off the answer in yaw, the largest gap of each: the
    first listed (elbow -19.4 deg against the answer's +21.0) had been taken, though the other
    is nearer in every other angle."""
    answer = np.radians([-9.395, -68.201, 21.001])
    branches = np.radians([[34.077, -54.066, -19.399], [34.077, -78.65, 19.40]])
    np.testing.assert_allclose(angles.nearest_branch(branches, answer), branches[1], atol=1e-12)
    np.testing.assert_allclose(angles.nearest_branch(branches[::-1], answer), branches[1],
                               atol=1e-12)
    shifted = branches + [[0, 0, 0], [2 * np.pi, 0, -2 * np.pi]]  # whole turns: the same gaps
    np.testing.assert_allclose(angles.nearest_branch(shifted, answer), branches[1], atol=1e-9)
    far = np.radians([[90.0, 0, 0], [-9.0, -68.0, 21.0]])  # no tie: the smaller largest gap
    np.testing.assert_allclose(angles.nearest_branch(far, answer), far[1], atol=1e-12)


@pytest.mark.tier3
def test_simulate_outside_the_motor_limits_is_joint_limits_with_the_equilibrium_kept():
    """The shipped pose's motor angles on a robot whose shoulder stops at 70 deg: Newton's
    root holds (6e-14 Nm) and had been called not_converged after a load continuation."""
    q = np.radians([26.687, 73.996, -72.732])
    limited = ia.Robot(motor_limits_deg=[[-180, 180], [-90, 70], [-150, 150]])
    s = ia.simulate(limited, q, [0, 10, -15])
    free = ia.simulate(ia.Robot(), q, [0, 10, -15])
    assert free.ok and s.status == ia.Status.JOINT_LIMITS
    assert "shoulder 74.00 deg not in [-90.00, 70.00]" in s.message
    assert "steps from rest" not in s.solver.return_status  # no continuation for it
    np.testing.assert_allclose(s.spring_angles_rad, free.spring_angles_rad, atol=1e-15)
    with pytest.raises(ia.InfeasibleTask):
        s.raise_for_status()


@pytest.mark.bad_input
@pytest.mark.parametrize("call, key", [
    (lambda: ia.simulate("x", [.1, .2, .3], [0, 0, 0]), "robot"),
    (lambda: ia.estimate(None, [.5, .5, .5], [1, -1, -1], 50), "robot"),
    (lambda: ia.estimate_log(None, [0, 1], [[.5, .5, .5]] * 2, [[1, -1, -1]] * 2, 50), "robot"),
    (lambda: ia.estimate_shared_load(None, [[.5, .5, .5]] * 2, [[1, -1, -1]] * 2, 50), "robot"),
    (lambda: ia.estimate(ia.Robot(), [.5, .5, .5], [1, -1, -1], 50, noise=0.1), "noise"),
    (lambda: ia.compare("abc"), "task"),
    (lambda: ia.Robot(stiffness_uncertainty=5), "stiffness_uncertainty"),
    (lambda: ia.Structure("ab"), "hinges_per_link"),
    (lambda: ia.Structure((2.7, 1)), "hinges_per_link"),
    (lambda: ia.load_robot(5), "path"),
    (lambda: ia.load_task(None), "path"),
    (lambda: ia.load_task(PROBLEMS / "paper_pose.yaml", robot_override="x"), "robot_override"),
    (lambda: ia.Link(stiffness_Nm_per_rad=True), "stiffness_Nm_per_rad"),
    (lambda: ia.Robot(pressure_range_kPa=(True, 50)), "pressure_range_kPa"),
    (lambda: ia.Robot(gravity_m_per_s2=(0, 0, True)), "gravity_m_per_s2"),
    (lambda: ia.Robot(motor_torque_limits_Nm=(True, 1, 1)), "motor_torque_limits_Nm")])
def test_the_api_refuses_bad_arguments_with_a_task_error_naming_them(call, key):
    """Each had raised AttributeError, TypeError or a bare ValueError, or taken True as 1."""
    with pytest.raises(ia.TaskError) as e:
        call()
    assert e.value.key == key


@pytest.mark.tier1
def test_the_api_takes_numpy_numbers_where_it_takes_python_ones():
    """np.float32 and np.int64 had been refused ("must be a positive finite number, got
    np.float32(0.5)"), np.float64 accepted as a float subclass."""
    assert ia.Link(length_m=np.float32(0.5)).length_m == pytest.approx(0.5)
    assert ia.Link(length_m=np.int64(1)).length_m == 1.0
    assert ia.Link(stiffness_Nm_per_rad=np.int64(150)).stiffness_Nm_per_rad == (150.0, 150.0)
    assert ia.Robot(operating_pressure_kPa=np.int64(40)).operating_pressure_kPa == 40.0
    assert ia.Robot(floor_z_m=np.int64(-1)).floor_z_m == -1.0
    assert ia.Structure((np.int64(2), 1.0)).hinges_per_link == (2, 1)


@pytest.mark.bad_input
def test_a_scalar_where_a_list_goes_reads_plainly(tmp_path, capsys):
    bad = tmp_path / "r.yaml"
    bad.write_text("robot:\n  tested_pressures_kPa: 40\n")
    assert main(["solve", str(PROBLEMS / "paper_pose.yaml"), "--robot", str(bad)]) == 2
    assert "tested_pressures_kPa: must be a list of numbers, got int" in capsys.readouterr().err
