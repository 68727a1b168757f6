"""The maximum payload (issue 14, item 2): a real NLP, its limit named and active, 1 % more
infeasible, the task kind and the command."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.model import statics

from .reference import PROBLEMS

pytestmark = pytest.mark.tier3

#: The named limit's relative slack at the answer.
ACTIVE = 1e-6


def _robots():
    free = ia.Robot()
    return [free, dataclasses.replace(free, motor_torque_limits_Nm=(40.0, 18.0, 9.0))]


def _targets(n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        r, yaw, z = rng.uniform(0.45, 0.95), rng.uniform(-np.pi, np.pi), rng.uniform(-0.3, 0.7)
        t = np.array([r * np.cos(yaw), r * np.sin(yaw), z])
        if 0.35 < np.linalg.norm(t) < 1.05:
            out.append(t)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("robot", _robots(), ids=["free", "torque-limited"])
def test_the_named_limit_is_active_and_one_percent_more_is_infeasible(robot):
    for t in _targets(5, 7 if robot.motor_torque_limits_Nm else 3):
        r = ia.solve_payload(robot, t)
        assert r.ok, r.message
        assert r.maximal
        if r.active_limit != "reach":
            assert r.slack[r.active_limit] <= ACTIVE
        assert all(v >= -ACTIVE for v in r.slack.values())  # every limit respected
        more = ia.solve_pose(robot, t, r.preload_N + 1.01 * r.payload_N * r.direction)
        p_ok = more.ok and more.min_pressure_kPa <= r.pressure_kPa
        assert not p_ok, f"1 % more payload holds at {t}"
        # the answer itself: on the target, in equilibrium under the whole load
        q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
        np.testing.assert_allclose(statics.ee_position(robot, q), t, atol=1e-9)
        np.testing.assert_allclose(statics.equilibrium_residual(robot, q, r.load_N), 0,
                                   atol=1e-9)


def test_a_wrinkling_limited_payload_needs_exactly_the_pressure():
    r = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], pressure_kPa=40.0)
    assert r.ok and r.active_limit.startswith("wrinkling")
    pose = ia.solve_pose(ia.Robot(), [0.7, 0.4, 0.5], r.load_N)
    # the pose at that load needs the pressure, on the payload's branch or a cheaper one
    assert pose.min_pressure_kPa <= 40.0 * (1 + 1e-6)
    link = int(r.active_limit[-1]) - 1
    mw = statics.wrinkling_moments(ia.Robot(), 40.0)[link]
    assert abs(r.link_moments_Nm[link] - mw) <= 1e-6 * mw
    assert r.payload_kg == pytest.approx(r.payload_N / 9.80665)


def test_a_torque_limited_payload_holds_the_motor_at_its_limit():
    robot = dataclasses.replace(ia.Robot(), motor_torque_limits_Nm=(40.0, 14.0, 20.0))
    r = ia.solve_payload(robot, [0.7, 0.4, 0.5])
    assert r.ok and r.active_limit == "torque shoulder"
    assert abs(abs(r.motor_torques_Nm[1]) - 14.0) <= 14.0 * ACTIVE
    free = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5])
    assert r.payload_N < free.payload_N


def test_soft_springs_stop_at_the_reach_or_stability():
    soft = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=(8.0, 8.0)),
                           ia.Link(stiffness_Nm_per_rad=(8.0, 8.0))))
    r = ia.solve_payload(soft, [0.7, 0.4, 0.5])
    assert r.ok and r.active_limit in ("reach", "stability") and r.maximal
    assert r.payload_N < ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5]).payload_N


def test_a_horizontal_payload_has_no_kg_and_a_preload_counts():
    r = ia.solve_payload(ia.Robot(), [0.8, 0.0, 0.3], direction=[2, 0, 0])
    assert r.ok and r.payload_kg is None
    np.testing.assert_allclose(r.direction, [1, 0, 0])
    pre = ia.solve_payload(ia.Robot(), [0.8, 0.0, 0.3], direction=[1, 0, 0],
                           preload_N=[0.5 * r.payload_N, 0, 0])
    assert pre.payload_N == pytest.approx(0.5 * r.payload_N, rel=1e-6)


def test_a_preload_beyond_the_pressure_is_its_status():
    r = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], preload_N=[0, 0, -200], pressure_kPa=20)
    assert r.status == ia.Status.PRESSURE_EXCEEDED and not r.ok
    with pytest.raises(ia.TaskError):
        ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], pressure_kPa=80)
    with pytest.raises(ia.TaskError):
        ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], direction=[0, 0, 0])


def test_the_shipped_payload_task_from_the_command_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "payload",
                          str(PROBLEMS / "payload.yaml"), "--json", "-"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] == "solved" and data["maximal"]
    assert data["active_limit"] in ("torque shoulder", "torque elbow", "wrinkling link 1")
    assert data["payload_kg"] == pytest.approx(data["payload_N"] / 9.80665)
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: {kind: payload, target_m: [0.7, 0.4, 0.5],"
                   " payload_direction: [0, 0, 0]}\n")
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "payload", str(bad)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "task.payload_direction" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_mirror_branches_are_solved_once_and_change_nothing():
    wide = ia.Robot(motor_limits_rad=((-100, 100), (-100, 100), (-100, 100)))  # every branch
    rng = np.random.default_rng(0)
    for _ in range(3):
        t = np.array([rng.uniform(0.3, 0.9), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.6)])
        d = rng.normal(size=3)
        a, b = ia.solve_payload(ia.Robot(), t, direction=d), ia.solve_payload(wide, t, direction=d)
        assert a.payload_N == pytest.approx(b.payload_N, rel=1e-9)
        assert a.solver.solves < b.solver.solves


@pytest.mark.parametrize("robot, target", [
    (ia.Robot(), [0.7, 0.4, 0.5]),
    (ia.Robot(motor_torque_limits_Nm=(40.0, 18.0, 9.0)), [0.5, -0.3, 0.2]),
    (ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=15.0),) * 2), [0.8, 0.2, 0.4]),
], ids=["wrinkling", "torque", "soft"])
def test_the_light_nlp_answer_is_the_full_nlps(robot, target):
    """The payload NLP without the stability minors is kept only where its answer meets them;
    either way the payload is the full NLP's from the same branch."""
    from inflarm_opt.payload.problem import STABILITY_MINOR, build_payload_nlp, minors
    from inflarm_opt.payload.solve import _payload_on_branch

    base = ia.solve_pose(robot, target, [0, 0, 0])
    q0 = robot.structure.assemble(base.motor_angles_rad, base.spring_angles_rad)
    d, f0, p = np.array([0, 0, -1.0]), np.zeros(3), robot.pressure_range_kPa[1]
    q, s, ver, _, solves = _payload_on_branch(robot, q0, np.array(target, float), f0, d, p, 1.0)
    x, _ = build_payload_nlp(robot.structure, True).solve_payload(
        np.append(q0, 0.0), robot, target, f0, d, p, 1.0)
    assert ver.ok and abs(s - x[-1]) <= 1e-9 * max(1.0, x[-1])
    light = solves == 1
    assert light == bool(np.all(minors(robot, q, f0 + s * d) >= STABILITY_MINOR)) or not light
