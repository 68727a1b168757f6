"""Motor torque limits (issue 14, item 1): the robot block's ``motor_torque_limits_Nm``, checked
by every job; ``torque_limit`` when a motor cannot hold the load."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.core import verify as V
from inflarm_opt.core.robot_file import parse_robot, robot_to_dict
from inflarm_opt.estimation.solve import estimate_batch
from inflarm_opt.model import statics

from .reference import ARTICLE_LOAD_N, PAPER_TARGET_M

pytestmark = pytest.mark.tier3

#: The same answer with and without limits that do not bind (rad, kPa).
SAME = 1e-12


def _limited(robot, limits):
    return dataclasses.replace(robot, motor_torque_limits_Nm=limits)


def test_the_robot_block_reads_and_writes_the_limits():
    robot = parse_robot({"motor_torque_limits_Nm": [30, 12.5, 8]}, "task.yaml")
    assert robot.motor_torque_limits_Nm == (30.0, 12.5, 8.0)
    assert parse_robot(robot_to_dict(robot), "again.yaml") == robot
    assert parse_robot({}, "task.yaml").motor_torque_limits_Nm is None


@pytest.mark.parametrize("value, words", [
    ([30, 12], "3 entries"), ([30, -1, 8], "positive"), ([30, 0, 8], "positive"),
    ("12", "list"), ([30, "a", 8], "number")])
def test_bad_limits_name_the_key(value, words):
    with pytest.raises(ia.TaskError) as e:
        parse_robot({"motor_torque_limits_Nm": value}, "task.yaml")
    assert "motor_torque_limits_Nm" in str(e.value) and words in str(e.value)


def test_limits_that_do_not_bind_change_nothing():
    free = ia.Robot()
    r0 = ia.solve_pose(free, PAPER_TARGET_M, ARTICLE_LOAD_N)
    held = np.abs(r0.motor_torques_Nm)
    r1 = ia.solve_pose(_limited(free, tuple(held + 0.01)), PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r1.status == ia.Status.SOLVED
    np.testing.assert_allclose(r1.motor_angles_rad, r0.motor_angles_rad, atol=SAME)
    assert abs(r1.min_pressure_kPa - r0.min_pressure_kPa) <= SAME
    assert r1.verification.torque_excess_Nm < 0
    assert r0.verification.torque_excess_Nm is None


def test_a_binding_limit_picks_a_branch_the_motors_can_hold_or_names_the_motor():
    free = ia.Robot()
    r0 = ia.solve_pose(free, PAPER_TARGET_M, ARTICLE_LOAD_N)
    branches = [(r0.motor_angles_rad, r0.motor_torques_Nm)]
    st = free.structure
    for a in r0.alternatives:
        q = ia.simulate(free, a.motor_angles_rad, ARTICLE_LOAD_N).joint_angles_rad
        branches.append((a.motor_angles_rad,
                         statics.motor_load_torques(free, q, np.asarray(ARTICLE_LOAD_N, float))))
    held = np.abs(np.array([t for _, t in branches]))  # (branches, motors)
    m = int(np.argmax(held.max(axis=0) - held.min(axis=0)))  # the motor the branches differ on
    lo, hi = held[:, m].min(), held[:, m].max()
    assert hi - lo > 0.1, "the branches load one motor differently"
    names = ("yaw", "shoulder", "elbow")
    # a limit between the branches' torques: the cheapest answer that motor can hold
    cap = np.full(3, 1e3)
    cap[m] = 0.5 * (lo + hi)
    r = ia.solve_pose(_limited(free, tuple(cap)), PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.status == ia.Status.SOLVED and abs(r.motor_torques_Nm[m]) <= cap[m] + 1e-9
    assert r.min_pressure_kPa >= r0.min_pressure_kPa - 1e-9  # a costlier branch, if any
    # below every branch: torque_limit, naming the motor
    cap[m] = 0.5 * lo
    r = ia.solve_pose(_limited(free, tuple(cap)), PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.status == ia.Status.TORQUE_LIMIT and not r.ok
    assert f"{names[m]} motor" in r.message and f"{cap[m]:g} Nm" in r.message
    assert st.n_joints == 7


def test_the_trajectory_names_the_sample_and_the_motor():
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 30)
    free = ia.Robot()
    r0 = ia.solve_trajectory(free, path, ARTICLE_LOAD_N)
    peak = np.abs(r0.motor_torques_Nm).max(axis=0)
    r1 = ia.solve_trajectory(_limited(free, tuple(peak + 0.01)), path, ARTICLE_LOAD_N)
    assert r1.ok
    np.testing.assert_allclose(r1.motor_angles_rad, r0.motor_angles_rad, atol=SAME)
    cap = 0.9 * peak[1]
    r2 = ia.solve_trajectory(_limited(free, (1e3, cap, 1e3)), path, ARTICLE_LOAD_N)
    assert r2.status == ia.Status.TORQUE_LIMIT
    over = int(np.sum(np.abs(r0.motor_torques_Nm[:, 1]) > cap))
    assert "shoulder motor" in r2.message and f"{over} of 30 samples" in r2.message


def test_estimation_flags_readings_above_a_limit_and_keeps_their_numbers():
    free = ia.Robot()
    qm = np.array([[0.4, 1.2, -1.2], [0.1, 0.6, -1.6]])
    loads = np.array([[0.0, 10.0, -15.0], [1.0, 2.0, -3.0]])
    tau = np.array([ia.simulate(free, a, f).motor_torques_Nm for a, f in zip(qm, loads)])
    cap = 0.5 * (np.abs(tau[0]) + np.abs(tau[1])).max()  # between the two readings' peaks
    limits = (1e3, cap, 1e3) if abs(tau[0][1]) > cap > abs(tau[1][1]) else None
    assert limits is not None
    b, _ = estimate_batch(_limited(free, limits), qm, tau, 50.0)
    assert b.status[0] == ia.Status.TORQUE_LIMIT and b.status[1] == ia.Status.SOLVED
    np.testing.assert_allclose(b.load_N, loads, atol=1e-9)  # the model's numbers are kept
    b0, _ = estimate_batch(free, qm, tau, 50.0)
    assert list(b0.status) == [ia.Status.SOLVED, ia.Status.SOLVED]


def test_a_reading_over_a_limit_names_the_motor_and_the_other_roots_it_has():
    """The message names the motor over its limit, with its torque and limit
    (``motor_torque_excess_Nm``), and a reading that also fits two stable roots within M_w(p)
    says so: its candidates are kept (the torque_limit status came first, and the message had
    named neither)."""
    link = ia.Link(stiffness_Nm_per_rad=30.0)
    free = ia.Robot(links=(link, link))
    qm = np.radians([-89.92014, 103.47815, -41.37898])
    tau = np.array([-0.2843954971342413, -4.383413696815715, 1.2816901890912344])
    e0 = ia.estimate(free, qm, tau, 60.0)
    assert e0.status == "ambiguous" and len(e0.candidates) == 2
    assert "motor_torque_excess_Nm" not in e0.to_dict()
    e = ia.estimate(_limited(free, (10.0, 4.0, 10.0)), qm, tau, 60.0)
    assert e.status == ia.Status.TORQUE_LIMIT
    np.testing.assert_allclose(e.motor_torque_excess_Nm, np.abs(tau) - [10.0, 4.0, 10.0])
    assert "shoulder motor's measured torque 4.38 Nm exceeds its limit 4 Nm" in e.message
    assert "2 stable equilibria within M_w(p)" in e.message and len(e.candidates) == 2
    np.testing.assert_allclose(e.load_N, e0.load_N, atol=1e-12)


def test_a_shared_load_over_a_motor_limit_is_torque_limit_naming_the_motor():
    """A fit whose readings' torques exceed the elbow's limit is flagged like a reading (it
    had been solved, exit 0): the load kept, the worst motor named."""
    free = ia.Robot()
    rng = np.random.default_rng(3)
    qm = np.column_stack([rng.uniform(-1, 1, 12), rng.uniform(0.3, 1.0, 12),
                          rng.uniform(-2.0, -0.8, 12)])
    load = np.array([3.0, -6.0, -12.0])
    tau = np.array([ia.simulate(free, a, load).motor_torques_Nm for a in qm])
    cap = float(np.median(np.abs(tau[:, 2])))
    r = ia.estimate_shared_load(_limited(free, (1e3, 1e3, cap)), qm, tau, 60.0,
                                torque_sigma_Nm=0.01)
    over = int(np.sum(np.abs(tau[:, 2]) > cap + 1e-9))
    assert r.status == ia.Status.TORQUE_LIMIT and 0 < over < 12
    assert f"{over} of 12 readings" in r.message and "elbow motor" in r.message
    assert f"{np.abs(tau[:, 2]).max():.3g} Nm against {cap:.3g} Nm" in r.message
    np.testing.assert_allclose(r.load_N, load, atol=1e-8)
    assert ia.estimate_shared_load(free, qm, tau, 60.0, torque_sigma_Nm=0.01).status == \
        ia.Status.SOLVED


def test_forward_statics_names_the_motor_that_cannot_hold():
    free = ia.Robot()
    s0 = ia.simulate(free, [0.4, 1.2, -1.2], ARTICLE_LOAD_N)
    lim = np.abs(s0.motor_torques_Nm)
    assert ia.simulate(_limited(free, tuple(lim + 0.01)), [0.4, 1.2, -1.2],
                       ARTICLE_LOAD_N).status == ia.Status.SOLVED
    s = ia.simulate(_limited(free, (lim[0] + 1, lim[1] + 1, 0.5 * lim[2])), [0.4, 1.2, -1.2],
                    ARTICLE_LOAD_N)
    assert s.status == ia.Status.TORQUE_LIMIT and "elbow motor" in s.message


def test_the_checks_agree_on_the_torque_excess():
    robot = _limited(ia.Robot(), (20.0, 10.0, 5.0))
    rng = np.random.default_rng(2)
    Q = rng.uniform(-0.5, 0.5, (8, 7))
    F = rng.uniform(-20, 20, (8, 3))
    c = V.equilibrium_checks(robot, Q, F)
    held = np.abs(statics.motor_load_torques(robot, Q, F))
    np.testing.assert_allclose(c["torque_excess_Nm"], (held - [20, 10, 5]).max(axis=1),
                               atol=1e-12)
    vs = V.verifications(c)
    assert [v.torque_excess_Nm for v in vs] == c["torque_excess_Nm"].tolist()
    assert V.passed(c).tolist() == [v.ok for v in vs]
    assert V.passed(c, pressure=False, torque=False).tolist() == [v.ok_but_torque() for v in vs]
    assert any(x > 0 for x in c["torque_excess_Nm"])  # some over a limit, to be told apart


def test_the_cli_exits_1_with_the_torque_limit(tmp_path):
    task = tmp_path / "t.yaml"
    task.write_text("robot: {motor_torque_limits_Nm: [100, 1, 100]}\n"
                    "task: {kind: pose, target_m: [0.7, 0.4, 0.5], load_N: [0, 10, -15]}\n")
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task), "--json",
                          "-"], capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] == "torque_limit" and "shoulder motor" in data["message"]


def test_motor_and_torque_limits_binding_together_are_joint_limits_not_a_failure():
    """Every equilibrium on the target is outside the motor limits and over a torque limit:
    joint_limits (each limit alone gives its own status), for a pose and a path, not
    not_converged."""

    def link(length, hinge, radius):
        return ia.Link(length_m=length, hinge_offset_m=hinge, radius_m=radius,
                       stiffness_Nm_per_rad=(391.46692404639475,) * 2)

    robot = ia.Robot(
        links=(link(0.6107751450249252, 0.21150674989426935, 0.08443871007486728),
               link(0.8941988715832492, 0.39358529221420613, 0.08498186694150106)),
        pressure_range_kPa=(20.0, 155.33034682537794), wrinkling_criterion="onset",
        motor_limits_rad=((3.73564845841891, 5.363679832932867),
                          (2.4400382378410788, 8.112884144893727),
                          (-5.178623876260016, -0.19062033076138674)),
        motor_torque_limits_Nm=(39.80230843715815, 19.499327160687226, 9.484870799374564))
    t = [0.5812677522580975, -0.37238745582962074, 0.7527818995717058]
    f = [-21.748789116775626, 38.9199709895277, 40.65740150269107]
    r = ia.solve_pose(robot, t, f)
    assert r.status == ia.Status.JOINT_LIMITS and "more motor torque" in r.message
    assert ia.solve_pose(dataclasses.replace(robot, motor_limits_rad=None), t, f).status == \
        ia.Status.TORQUE_LIMIT
    assert ia.solve_pose(dataclasses.replace(robot, motor_torque_limits_Nm=None), t, f).status \
        == ia.Status.JOINT_LIMITS
    assert ia.solve_trajectory(robot, np.array([t, t]), f).status == ia.Status.JOINT_LIMITS
