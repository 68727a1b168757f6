"""Tier 1 and tier 2: identities, hand-checked values, derivatives against finite differences."""

import math

import casadi as ca
import numpy as np
import pytest

from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.model.link import min_pressure_kPa, recommended_pressure_kPa, wrinkling_moment_kPa
from inflarm_opt.model.robot import Link, Robot

from .reference import (
    ARTICLE_K_BAR,
    ARTICLE_PEAK_MOMENT_NM,
    ARTICLE_PEAK_PRESSURE_KPA,
    ARTICLE_RADIUS_M,
    ARTICLE_RECOMMENDED_KPA,
    ATOL_EXACT,
    ATOL_FD,
    ATOL_KPA,
    ATOL_TABLE3_NM,
    FD_STEP,
    TABLE3,
    TABLE3_PRESSURES_KPA,
)

pytestmark = pytest.mark.tier1


def test_wrinkling_moment_matches_table3():
    for p, (_, _, _, mw) in TABLE3.items():
        assert wrinkling_moment_kPa(p, ARTICLE_RADIUS_M) == pytest.approx(mw, abs=ATOL_TABLE3_NM)


def test_article_peak_moment_gives_42_65_kPa_and_50_recommended():
    p = min_pressure_kPa(ARTICLE_PEAK_MOMENT_NM, ARTICLE_RADIUS_M)
    assert p == pytest.approx(ARTICLE_PEAK_PRESSURE_KPA, abs=ATOL_KPA)
    assert recommended_pressure_kPa(p, TABLE3_PRESSURES_KPA) == ARTICLE_RECOMMENDED_KPA
    assert recommended_pressure_kPa(61.0, TABLE3_PRESSURES_KPA) is None


def test_other_criteria_scale_as_documented():
    onset = wrinkling_moment_kPa(40, ARTICLE_RADIUS_M, "onset")
    collapse = wrinkling_moment_kPa(40, ARTICLE_RADIUS_M, "collapse")
    assert onset == pytest.approx(math.pi / 2 * 40e3 * ARTICLE_RADIUS_M**3, rel=ATOL_EXACT)
    assert collapse == pytest.approx(2 * onset, rel=ATOL_EXACT)


def test_flexible_arm_at_zero_springs_is_the_rigid_arm(robot, rng):
    for _ in range(20):
        qm = rng.uniform(-math.pi, math.pi, 3)
        q = kin.assemble_joints(qm, np.zeros(4))
        pf = kin.forward_kinematics(q, kin.flexible_dh(robot))
        pr = kin.forward_kinematics(qm, kin.rigid_dh(robot))
        np.testing.assert_allclose(pf, pr, atol=ATOL_EXACT)
        Jf = kin.geometric_jacobian(q, kin.flexible_dh(robot))
        Jr = kin.geometric_jacobian(qm, kin.rigid_dh(robot))
        np.testing.assert_allclose(Jf[:, list(kin.Structure().motor_joints)], Jr, atol=ATOL_EXACT)


@pytest.mark.parametrize("q, expected", [
    ([0, 0, 0, 0, 0, 0, 0], [1.2, 0, 0]),
    ([0, math.pi / 2, 0, 0, 0, 0, 0], [0, 0, 1.2]),
    ([math.pi / 2, 0, 0, 0, 0, 0, 0], [0, 1.2, 0]),
    ([0, 0, 0, 0, math.pi / 2, 0, 0], [0.6, 0, 0.6]),
    # in-plane spring of link 1 bent 90 deg: 30 mm along x, then 1.17 m straight up
    ([0, 0, 0, math.pi / 2, 0, 0, 0], [0.03, 0, 1.17]),
    # out-of-plane spring of link 1 bent 90 deg: the rest of the arm swings to +y
    ([0, 0, math.pi / 2, 0, 0, 0, 0], [0.03, 1.17, 0]),
    # in-plane spring of link 2: 0.63 m along x, then 0.57 m up
    ([0, 0, 0, 0, 0, 0, math.pi / 2], [0.63, 0, 0.57]),
])
def test_forward_kinematics_hand_checked(robot, q, expected):
    p = kin.forward_kinematics(np.array(q, float), kin.flexible_dh(robot))
    np.testing.assert_allclose(p, expected, atol=ATOL_EXACT)


def _skew_to_vec(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.tier2
@pytest.mark.parametrize("which", ["flexible", "rigid"])
def test_jacobian_matches_finite_differences(robot, rng, which):
    table = kin.flexible_dh(robot) if which == "flexible" else kin.rigid_dh(robot)
    n = len(table)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, n)
        J = kin.geometric_jacobian(q, table)
        T0 = kin.frames(q, table)[-1]
        for i in range(n):
            dq = np.zeros(n)
            dq[i] = FD_STEP
            Tp, Tm = kin.frames(q + dq, table)[-1], kin.frames(q - dq, table)[-1]
            dp = (Tp[:3, 3] - Tm[:3, 3]) / (2 * FD_STEP)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * FD_STEP)
            omega = _skew_to_vec(dR @ T0[:3, :3].T)
            np.testing.assert_allclose(J[:3, i], dp, atol=ATOL_FD)
            np.testing.assert_allclose(J[3:, i], omega, atol=ATOL_FD)


def test_numpy_and_casadi_give_the_same_model(robot, rng):
    q_sym, f_sym = ca.SX.sym("q", 7), ca.SX.sym("f", 3)
    table = kin.flexible_dh(robot)
    fn = ca.Function("m", [q_sym, f_sym], [
        kin.forward_kinematics(q_sym, table), kin.geometric_jacobian(q_sym, table),
        statics.equilibrium_residual(robot, q_sym, f_sym),
        statics.link_moments_squared(robot, q_sym)])
    for _ in range(5):
        q, f = rng.normal(size=7), rng.normal(size=3) * 20
        out = [np.asarray(x) for x in fn(q, f)]
        np.testing.assert_allclose(out[0].ravel(), kin.forward_kinematics(q, table), atol=1e-14)
        np.testing.assert_allclose(out[1], kin.geometric_jacobian(q, table), atol=1e-14)
        np.testing.assert_allclose(out[2].ravel(), statics.equilibrium_residual(robot, q, f),
                                   atol=1e-12)
        np.testing.assert_allclose(out[3].ravel(), statics.link_moments_squared(robot, q),
                                   atol=1e-10)


@pytest.mark.tier2
def test_load_torques_are_virtual_work_gradient(robot, rng):
    """tau_i = d(f . p_e)/dq_i: the Jacobian transpose against finite differences."""
    table = kin.flexible_dh(robot)
    for _ in range(5):
        q, f = rng.normal(size=7), rng.normal(size=3) * 10
        tau = statics.load_torques(kin.geometric_jacobian(q, table), f)
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = FD_STEP
            w = (f @ kin.forward_kinematics(q + dq, table)
                 - f @ kin.forward_kinematics(q - dq, table)) / (2 * FD_STEP)
            assert tau[i] == pytest.approx(w, abs=ATOL_FD * 10)


def test_link_moments_and_required_pressure(robot):
    q = kin.assemble_joints([0, 0, 0], [0.03, 0.04, 0.0, 0.01])
    k = ARTICLE_K_BAR
    m = statics.link_moments(robot, q)
    np.testing.assert_allclose(m, [k * 0.05, k * 0.01], rtol=1e-12)
    p = statics.required_pressure_kPa(robot, m, safety_factor=1.5)
    assert p == pytest.approx(1.5 * 4 * k * 0.05 / (math.pi**2 * ARTICLE_RADIUS_M**3) / 1e3,
                              rel=1e-12)


def test_per_link_geometry_and_stiffness_are_used():
    r = Robot(links=(Link(length_m=0.5, stiffness_Nm_per_rad=(100.0, 200.0)),
                     Link(length_m=0.7, radius_m=0.05)))
    assert tuple(r.params.k) == (100.0, 200.0, ARTICLE_K_BAR, ARTICLE_K_BAR)
    p = kin.forward_kinematics(np.zeros(7), kin.flexible_dh(r))
    np.testing.assert_allclose(p, [1.2, 0, 0], atol=ATOL_EXACT)
    q = kin.assemble_joints([0, 0, 0], [0.1, 0.1, 0.0, 0.0])
    res = statics.equilibrium_residual(r, q, np.zeros(3))
    np.testing.assert_allclose(res, [10.0, 20.0, 0, 0], atol=1e-12)


def test_rigid_ik_branches_reach_the_target(robot, rng):
    for _ in range(20):
        qm = rng.uniform(-math.pi, math.pi, 3)
        target = kin.forward_kinematics(qm, kin.rigid_dh(robot))
        branches = kin.rigid_ik(robot, target)
        assert len(branches) == 4
        for _, sol in branches:
            np.testing.assert_allclose(kin.forward_kinematics(sol, kin.rigid_dh(robot)), target,
                                       atol=1e-10)
    assert kin.rigid_ik(robot, [1.3, 0, 0]) == []


def test_batched_numpy_model_equals_one_pose_at_a_time(robot, rng):
    table = kin.flexible_dh(robot)
    Q, F = rng.normal(size=(6, 7)), rng.normal(size=(6, 3)) * 10
    P, J = kin.forward_kinematics(Q, table), kin.geometric_jacobian(Q, table)
    res = statics.equilibrium_residual(robot, Q, F)
    M = statics.link_moments(robot, Q)
    assert P.shape == (6, 3) and J.shape == (6, 6, 7) and res.shape == (6, 4) and M.shape == (6, 2)
    for i in range(6):
        np.testing.assert_allclose(P[i], kin.forward_kinematics(Q[i], table), atol=1e-15)
        np.testing.assert_allclose(J[i], kin.geometric_jacobian(Q[i], table), atol=1e-15)
        np.testing.assert_allclose(res[i], statics.equilibrium_residual(robot, Q[i], F[i]),
                                   atol=1e-13)
        np.testing.assert_allclose(M[i], statics.link_moments(robot, Q[i]), atol=1e-13)


@pytest.mark.tier2
def test_stiffness_margin_matches_the_exact_hessian(robot, rng):
    """verify.stiffness_margin (central differences) against CasADi's exact Hessian of the
    potential 1/2 sum k q_k^2 - f . p_e over the spring angles."""
    from inflarm_opt.core.verify import stiffness_margin

    q, f = ca.SX.sym("q", 7), ca.SX.sym("f", 3)
    k = robot.params.k
    qk = ca.vertcat(*[q[i] for i in kin.Structure().spring_joints])
    potential = 0.5 * ca.sum1(k * qk**2) - ca.dot(f, kin.forward_kinematics(q, kin.flexible_dh(robot)))
    H = ca.Function("H", [q, f], [ca.hessian(potential, qk)[0]])
    Q, F = rng.normal(size=(5, 7)) * 0.3, rng.normal(size=(5, 3)) * 200
    margins = stiffness_margin(robot, Q, F)
    for i in range(5):
        exact = np.linalg.eigvalsh(np.asarray(H(Q[i], F[i])))[0]
        assert margins[i] == pytest.approx(exact, abs=1e-6)
