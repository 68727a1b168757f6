"""Tier 3: the pose NLP against the model, the forward simulator and its own limits."""

import dataclasses
import math

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.core import results as R
from inflarm_opt.core.errors import InfeasibleTask
from inflarm_opt.core.verify import ATOL_EQUILIBRIUM_NM, ATOL_POSITION_M
from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.model.robot import Link, Robot
from inflarm_opt.pose.problem import build_pose_nlp
from inflarm_opt.pose.search import seed_count
from inflarm_opt.pose.solve import solve_pose

from .reference import (
    ARTICLE_LOAD_N,
    ARTICLE_RADIUS_M,
    ATOL_ROUNDTRIP_M,
    ATOL_SPRING_RAD,
    PAPER_TARGET_M,
)

pytestmark = pytest.mark.tier3

RTOL_PRESSURE = 1e-9  # min pressure: the formula on the answer's own moments


def random_reachable_targets(rng, n):
    """Targets 0.35-1.05 m from the shoulder, any direction above the floor."""
    out = []
    while len(out) < n:
        d = rng.normal(size=3)
        d[2] = abs(d[2])
        out.append(d / np.linalg.norm(d) * rng.uniform(0.35, 1.05))
    return out


def test_random_targets_and_loads_solve_verify_and_round_trip(robot, rng):
    for target in random_reachable_targets(rng, 12):
        load = rng.uniform(-12, 12, 3)
        r = solve_pose(robot, target, load)
        assert r.status == R.SOLVED, r.message
        assert r.verification.position_error_m <= ATOL_POSITION_M
        assert r.verification.equilibrium_residual_Nm <= ATOL_EQUILIBRIUM_NM
        # Simulate the found motor angles forward under the load: the EE lands on target.
        qk, q, ok = equilibrium(robot, r.motor_angles_rad, load)
        assert ok
        np.testing.assert_allclose(qk, r.spring_angles_rad, atol=ATOL_SPRING_RAD)
        np.testing.assert_allclose(kin.forward_kinematics(q, kin.flexible_dh(robot)), target,
                                   atol=ATOL_ROUNDTRIP_M)
        # min pressure is the formula applied to the answer's moments
        expect = 4 * max(r.link_moments_Nm) / (math.pi**2 * ARTICLE_RADIUS_M**3) / 1e3
        assert r.min_pressure_kPa == pytest.approx(expect, rel=RTOL_PRESSURE)
        assert r.pressure_kPa == pytest.approx(max(expect, 10.0), rel=1e-7)


def test_paper_load_pose_needs_the_pressure_its_moments_say(robot):
    r = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.ok
    # active wrinkling bound: the more loaded link sits exactly at M_w(p)
    assert max(r.link_moments_Nm) == pytest.approx(max(r.wrinkling_moments_Nm), rel=1e-9)
    assert r.recommended_pressure_kPa == min(p for p in robot.tested_pressures_kPa
                                             if p >= r.min_pressure_kPa)
    # compensation matters: the rigid IK angles miss the target under this load
    assert r.rigid_error_m > 0.05
    np.testing.assert_allclose(kin.forward_kinematics(r.rigid_motor_angles_rad,
                                                      kin.rigid_dh(robot)), r.target_m, atol=1e-9)


def test_branches_are_listed_and_the_lowest_pressure_wins(robot):
    r = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert len(r.alternatives) >= 1
    assert all(a.min_pressure_kPa >= r.min_pressure_kPa - 1e-6 for a in r.alternatives)
    for a in r.alternatives:
        assert np.max(np.abs(a.motor_angles_rad - r.motor_angles_rad)) > 1e-3


def test_zero_load_is_the_rigid_arm(robot):
    r = solve_pose(robot, [0.5, -0.3, 0.6], [0, 0, 0])
    assert r.ok
    np.testing.assert_allclose(r.spring_angles_rad, 0, atol=1e-12)
    np.testing.assert_allclose(r.motor_angles_rad, r.rigid_motor_angles_rad, atol=1e-9)
    assert r.pressure_kPa == pytest.approx(10.0)


def test_safety_factor_scales_the_pressure_not_the_pose(robot):
    a = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, 1.0)
    b = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, 1.5)
    assert b.min_pressure_kPa == pytest.approx(1.5 * a.min_pressure_kPa, rel=1e-9)
    np.testing.assert_allclose(b.motor_angles_rad, a.motor_angles_rad, atol=1e-9)


def test_overload_reports_the_pressure_it_needs(robot):
    r = solve_pose(robot, PAPER_TARGET_M, [0, 40, -60])
    assert r.status == R.PRESSURE_EXCEEDED
    assert r.min_pressure_kPa > 60
    assert f"{r.min_pressure_kPa:.2f} kPa" in r.message and "60 kPa" in r.message
    with pytest.raises(InfeasibleTask):
        r.raise_for_status()


def test_unreachable_target_reports_distance_and_reach(robot):
    r = solve_pose(robot, [1.0, 0.8, 0.0], ARTICLE_LOAD_N)
    assert r.status == R.UNREACHABLE
    assert "1.2806 m" in r.message and "1.2000 m" in r.message
    assert r.recommended_pressure_kPa is None


def test_joint_limits_that_exclude_every_branch(robot):
    limited = dataclasses.replace(robot, motor_limits_rad=((-0.1, 0.1), (-0.1, 0.1), (-0.1, 0.1)))
    r = solve_pose(limited, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.status == R.JOINT_LIMITS, r.message


@pytest.mark.parametrize("limits_deg", [((-10, 10), (-180, 180), (-180, 180)),
                                        ((0, 20), (-180, 180), (-180, 180)),
                                        ((-180, 180), (-90, 180), (-150, -75))])
def test_joint_limits_names_the_answer_nearest_to_the_limits(robot, limits_deg):
    """The failure names, of the stable answers without the limits, the one whose largest gap
    past a limit is smallest, its angles shifted by whole turns towards the limits (the
    cheapest had been named: yaw limits of [-10, 10] deg gave [-153.31 106. 72.73], a whole
    branch away, where [26.45 -1.51 77.48] is 16.5 deg past)."""
    lim = tuple((math.radians(a), math.radians(b)) for a, b in limits_deg)
    r = solve_pose(dataclasses.replace(robot, motor_limits_rad=lim), PAPER_TARGET_M,
                   ARTICLE_LOAD_N)
    assert r.status == R.JOINT_LIMITS, r.message
    lo, hi = np.array(lim).T

    def gap(qm):  # past the limits, each motor at its best whole-turn shift (own numpy)
        shifts = np.asarray(qm)[:, None] + 2 * np.pi * np.arange(-2, 3)
        return np.max(np.min(np.maximum(lo[:, None] - shifts, 0)
                             + np.maximum(shifts - hi[:, None], 0), axis=1))

    free = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    answers = [free.motor_angles_rad] + [a.motor_angles_rad for a in free.alternatives]
    assert len(answers) >= 4
    assert gap(r.motor_angles_rad) == pytest.approx(min(gap(a) for a in answers), abs=1e-3)
    # the angles the message gives are the result's, each within a whole turn's shift
    assert np.array2string(np.degrees(r.motor_angles_rad), precision=2) in r.message
    assert np.all(np.minimum(r.motor_angles_rad - lo, hi - r.motor_angles_rad)
                  >= -gap(r.motor_angles_rad) - 1e-12)
    assert f"({np.degrees(gap(r.motor_angles_rad)):.3g} deg past the limits)" in r.message


def test_joint_limits_select_a_branch(robot):
    free = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    # forbid an elbow above 0: only the elbow-down branches remain
    limited = dataclasses.replace(robot, motor_limits_rad=((-4, 4), (-4, 4), (0.0, 3.0)))
    r = solve_pose(limited, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.ok and r.motor_angles_rad[2] >= 0
    assert r.min_pressure_kPa >= free.min_pressure_kPa - 1e-9


def test_built_once_per_robot_structure(robot):
    """The robot's numbers are parameters: bounds, stiffness and geometry share one build."""
    other_bounds = dataclasses.replace(robot, pressure_range_kPa=(5.0, 80.0))
    assert build_pose_nlp(robot) is build_pose_nlp(other_bounds)
    softer = Robot(links=(Link(stiffness_Nm_per_rad=(100.0, 100.0)), Link(length_m=0.5)))
    assert build_pose_nlp(softer) is build_pose_nlp(robot)
    assert build_pose_nlp(robot, max_iter=50) is not build_pose_nlp(robot)


def test_softer_link_deflects_more_and_still_verifies(robot):
    softer = Robot(links=(Link(stiffness_Nm_per_rad=(80.0, 120.0)), Link()))
    a = solve_pose(robot, [0.6, 0.2, 0.7], ARTICLE_LOAD_N)
    b = solve_pose(softer, [0.6, 0.2, 0.7], ARTICLE_LOAD_N)
    assert a.ok and b.ok
    assert np.linalg.norm(b.spring_angles_rad[:2]) > np.linalg.norm(a.spring_angles_rad[:2])
    np.testing.assert_allclose(statics.equilibrium_residual(softer, kin.assemble_joints(
        b.motor_angles_rad, b.spring_angles_rad), ARTICLE_LOAD_N), 0, atol=1e-9)


def test_iteration_cap_only_limits_the_polish_of_a_found_answer(robot):
    """The global search's Newton answer stands even when IPOPT may not iterate."""
    r = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, max_iter=1)
    assert r.ok and r.verification.ok
    assert r.min_pressure_kPa == pytest.approx(solve_pose(robot, PAPER_TARGET_M,
                                                          ARTICLE_LOAD_N).min_pressure_kPa)


def test_iteration_cap_gives_not_converged_with_residuals(robot, monkeypatch):
    """With a search that finds nothing, the IPOPT fallback capped at one iteration fails."""
    import inflarm_opt.pose.solve as pose_solve

    monkeypatch.setattr(pose_solve, "search", lambda *a, **k: ([], [], 0))
    r = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, max_iter=1)
    assert r.status == R.NOT_CONVERGED
    assert "Maximum_Iterations_Exceeded" in r.message and "position" in r.message
    assert r.verification.position_error_m > 1e-9
    assert r.recommended_pressure_kPa is None


@pytest.mark.parametrize("target, load", [
    ([1.2, 0, 0], ARTICLE_LOAD_N),            # at the rigid reach: the loaded arm cannot stretch
    ([1.1999, 0, 0], ARTICLE_LOAD_N),
    ([1.199, 0, 0], [0, 100, -150]),          # reachable unloaded, not under this load
])
def test_reach_under_load(robot, target, load):
    r = solve_pose(robot, target, load)
    assert r.status == R.UNREACHABLE, r.message
    assert "no closer than" in r.message


def test_reach_under_load_is_a_real_distance(robot):
    from inflarm_opt.pose.reach import closest_distance_m

    seeds = [kin.assemble_joints(qm, np.zeros(4)) for _, qm in kin.rigid_ik(robot, [1.2, 0, 0])]
    dist, q = closest_distance_m(robot, [1.2, 0, 0], ARTICLE_LOAD_N, seeds)
    assert 1e-4 < dist < 1e-2
    # the closest configuration is a true equilibrium, at the distance reported
    assert np.max(np.abs(statics.equilibrium_residual(robot, q, ARTICLE_LOAD_N))) < 1e-9
    ee = kin.forward_kinematics(q, kin.flexible_dh(robot))
    assert np.linalg.norm(ee - [1.2, 0, 0]) == pytest.approx(dist, rel=1e-6)
    # reachable targets are at distance zero
    d0, _ = closest_distance_m(robot, PAPER_TARGET_M, ARTICLE_LOAD_N,
                               [kin.assemble_joints(qm, np.zeros(4))
                                for _, qm in kin.rigid_ik(robot, PAPER_TARGET_M)])
    assert d0 < 1e-9


def test_motor_limits_not_centred_on_zero(robot):
    """Limits [0, 360] deg on the yaw: the answer is found a whole turn up, not refused."""
    limited = dataclasses.replace(
        robot, motor_limits_rad=((0.0, 2 * math.pi), (-math.pi / 2, math.pi / 2),
                                 (-2.6, 2.6)))
    r = solve_pose(limited, [-0.7, -0.4, 0.5], ARTICLE_LOAD_N)
    assert r.ok, r.message
    assert 0 <= r.motor_angles_rad[0] <= 2 * math.pi
    assert abs(r.motor_angles_rad[0] - r.rigid_motor_angles_rad[0]) < 0.2


def test_warm_start_stays_on_the_guess_branch(robot):
    cold = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    other = cold.alternatives[1]  # a branch that is not the cheapest
    guess = kin.assemble_joints(other.motor_angles_rad, np.zeros(4))
    warm = solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, initial_guess=guess)
    assert warm.ok and warm.solver.solves == 1
    assert warm.branch == "initial guess" and warm.alternatives == ()
    np.testing.assert_allclose(warm.motor_angles_rad, other.motor_angles_rad, atol=1e-9)
    assert warm.min_pressure_kPa == pytest.approx(other.min_pressure_kPa, rel=1e-9)


@pytest.mark.parametrize("change, load, status", [
    ({}, [0.0, 30.0, -30.0], R.PRESSURE_EXCEEDED),
    ({}, [40.0, 0.0, -60.0], R.PRESSURE_EXCEEDED),
    ({"motor_limits_rad": ((-0.1, 0.1), (-0.1, 0.1), (-0.1, 0.1))}, ARTICLE_LOAD_N,
     R.JOINT_LIMITS),
    ({"motor_torque_limits_Nm": (50.0, 2.0, 50.0)}, ARTICLE_LOAD_N, R.Status.TORQUE_LIMIT),
])
def test_a_failure_the_search_explains_is_named_without_ipopt(robot, change, load, status):
    """The global search found stable equilibria on the target and none is admissible: the
    limit to blame is named from them, with no IPOPT solve (the search's starts are the
    report's solves; joint_limits only after IPOPT within the limits), and it is the failure
    the IPOPT path (method "nlp": every rigid branch solved, then re-solved with the pressure
    range relaxed) names, at the same numbers."""
    arm = dataclasses.replace(robot, **change)
    fast = solve_pose(arm, PAPER_TARGET_M, load)
    ref = solve_pose(arm, PAPER_TARGET_M, load, method="nlp")
    assert fast.status == ref.status == status, (fast.message, ref.message)
    assert ref.solver.solves >= 8  # IPOPT: each rigid branch, then each relaxed
    if status == R.JOINT_LIMITS:  # IPOPT within the limits runs before they are blamed: it
        assert fast.solver.solves >= 8  # finds answers the unbounded search can miss
    else:
        assert fast.solver.name.startswith("newton search") and "ipopt" not in fast.solver.name
        assert fast.solver.solves == seed_count()  # the search's Newton starts: no IPOPT
    assert fast.message == ref.message
    np.testing.assert_allclose(fast.motor_angles_rad, ref.motor_angles_rad, atol=1e-7)
    if status == R.PRESSURE_EXCEEDED:
        assert fast.min_pressure_kPa > arm.pressure_range_kPa[1]
        assert fast.min_pressure_kPa == pytest.approx(ref.min_pressure_kPa, rel=1e-9)


def test_an_operating_pressure_below_a_constant_k_arms_minimum_is_said(robot):
    """A table robot raises an operating pressure below the minimum and says so; the constant-k
    arm (whose angles do not depend on the pressure) said nothing at 30 kPa against 37.36."""
    r = solve_pose(dataclasses.replace(robot, operating_pressure_kPa=30.0), PAPER_TARGET_M,
                   ARTICLE_LOAD_N)
    assert r.ok and r.min_pressure_kPa == pytest.approx(37.36, abs=0.01)
    assert "operating_pressure_kPa 30 is below this minimum pressure, 37.36 kPa" in r.message
    above = solve_pose(dataclasses.replace(robot, operating_pressure_kPa=50.0), PAPER_TARGET_M,
                       ARTICLE_LOAD_N)
    assert above.ok and "operating_pressure_kPa" not in above.message


def test_joint_limits_is_named_only_after_ipopt_within_the_limits(tmp_path):
    """A soft arm with off-centre motor limits: the unbounded search finds stable equilibria on
    the target, none within the limits, but IPOPT with the limits as bounds finds one from the
    rigid branches (32.72 kPa). auto had named joint_limits from the search alone; it now runs
    those solves first, and agrees with nlp."""
    task = tmp_path / "t.yaml"
    task.write_text(
        "robot:\n  links:\n"
        "    - {length_m: 0.5082668264479957, hinge_offset_m: 0.1516523228285573, radius_m:"
        " 0.06749083070453682, spring_stiffness_Nm_per_rad: [25.689363309607977,"
        " 31.832812888492583]}\n"
        "    - {length_m: 0.8775933062532446, hinge_offset_m: 0.15689674079133845, radius_m:"
        " 0.06228673583733382, spring_stiffness_Nm_per_rad: [35.62880009920633,"
        " 18.74375408484864]}\n"
        "  motor_limits_deg: [[-185, -155], [-115, -85], [30, 60]]\n"
        "task:\n  kind: pose\n"
        "  target_m: [-0.39905237959015727, 0.9808557344029556, -0.5993859564875959]\n"
        "  load_N: [-4.905378591623983, 23.485651697488496, 14.29145127501552]\n")
    t = ia.load_task(task)
    s = t.spec
    auto = ia.solve_pose(t.robot, s.target_m, s.load_N)
    nlp = ia.solve_pose(t.robot, s.target_m, s.load_N, method="nlp")
    assert auto.ok and nlp.ok, auto.message
    assert auto.min_pressure_kPa == pytest.approx(32.716, abs=1e-3)
    assert auto.min_pressure_kPa == pytest.approx(nlp.min_pressure_kPa, abs=1e-6)
    assert auto.verification.ok and auto.verification.within_motor_limits


@pytest.mark.parametrize("load", [[10.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
def test_the_stretched_arm_is_two_equilibria_not_sixteen(load):
    """At full reach (a singularity) Newton's roots from different starts scatter 1e-5-1e-3
    rad: they are one answer when they also need the same pressure, so the arm stretched to
    [1.2, 0, 0] has its two (the yaw and its mirror), not 9-16 "distinct" ones."""
    r = solve_pose(Robot(), [1.2, 0.0, 0.0], load)
    assert r.ok and len(r.alternatives) == 1, [a.motor_angles_rad for a in r.alternatives]
    np.testing.assert_allclose(np.abs(np.degrees(r.alternatives[0].motor_angles_rad)),
                               [180.0, 180.0, 0.0], atol=0.1)
