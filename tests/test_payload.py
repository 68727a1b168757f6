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


def test_the_payload_at_the_lowest_pressure_of_the_range():
    """p = the range's lower end is a valid pressure (it raised a pressure_range_kPa error):
    the payload there is the limit of the payloads just above it, wrinkling at M_w(lo)."""
    robot = ia.Robot()
    lo = robot.pressure_range_kPa[0]
    at = ia.solve_payload(robot, [0.7, 0.4, 0.5], pressure_kPa=lo)
    above = [ia.solve_payload(robot, [0.7, 0.4, 0.5], pressure_kPa=lo + h) for h in (1e-3, 2e-3)]
    assert at.ok and at.pressure_kPa == lo and at.active_limit.startswith("wrinkling")
    slope = (above[1].payload_N - above[0].payload_N) / 1e-3
    assert slope > 0 and at.payload_N == pytest.approx(above[0].payload_N - slope * 1e-3,
                                                       rel=1e-6)
    link = int(at.active_limit[-1]) - 1
    mw = statics.wrinkling_moments(robot, lo)[link]
    assert abs(at.link_moments_Nm[link] - mw) <= 1e-6 * mw


def test_a_payload_below_the_robots_operating_pressure_runs_at_its_own():
    """A robot with operating_pressure_kPa 50 asked for its payload at 30 kPa: it had been
    refused (exit 2, the operating pressure outside the cut range); it is the payload of the
    same robot without one, at 30 kPa."""
    plain = ia.Robot()
    run = dataclasses.replace(plain, operating_pressure_kPa=50.0)
    a = ia.solve_payload(run, [0.7, 0.4, 0.5], pressure_kPa=30.0)
    b = ia.solve_payload(plain, [0.7, 0.4, 0.5], pressure_kPa=30.0)
    assert a.ok and a.payload_N == pytest.approx(b.payload_N, rel=1e-9)
    assert a.pressure_kPa == 30.0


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


def test_a_payload_under_the_robots_own_gravity_is_weighed_by_it(tmp_path):
    """With gravity g, the default direction is along g and the kg is s / |g| (Mars: 3.71
    m/s^2); a gravity along -x makes -x the weight's direction and -z a sideways push; a task
    file's pressure outside the range names the file and key."""
    mars = ia.Robot(gravity_m_per_s2=(0.0, 0.0, -3.71))
    r = ia.solve_payload(mars, [0.7, 0.4, 0.5])
    np.testing.assert_allclose(r.direction, [0, 0, -1])
    assert r.ok and r.payload_kg == pytest.approx(r.payload_N / 3.71, rel=1e-12)
    side = ia.Robot(gravity_m_per_s2=(-9.81, 0.0, 0.0))
    a = ia.solve_payload(side, [0.7, 0.4, 0.5])
    np.testing.assert_allclose(a.direction, [-1, 0, 0])
    assert a.payload_kg == pytest.approx(a.payload_N / 9.81, rel=1e-12)
    b = ia.solve_payload(side, [0.7, 0.4, 0.5], direction=[0, 0, -1])
    assert b.payload_kg is None
    earth = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5])  # weightless: -z, standard g
    assert earth.payload_kg == pytest.approx(earth.payload_N / 9.80665, rel=1e-12)
    task = tmp_path / "p.yaml"
    task.write_text("task: {kind: payload, target_m: [0.7, 0.4, 0.5], pressure_kPa: 100}\n")
    with pytest.raises(ia.TaskError) as err:
        ia.load_task(task)
    assert err.value.source == str(task) and err.value.key == "task.pressure_kPa"


def test_a_preload_beyond_the_pressure_is_its_status():
    r = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], preload_N=[0, 0, -200], pressure_kPa=20)
    assert r.status == ia.Status.PRESSURE_EXCEEDED and not r.ok
    with pytest.raises(ia.TaskError):
        ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], pressure_kPa=80)
    with pytest.raises(ia.TaskError):
        ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], direction=[0, 0, 0])


def test_a_failed_payload_keeps_the_numbers_that_explain_it(tmp_path):
    """A preload needing 75.64 kPa at 60: the diagnosis keeps the preload's pose (its angles,
    torques and moments, the same as the pose job's) and its minimum pressure; maximal is
    None (there is no payload answer to be maximal). They were NaN, and maximal False."""
    import json

    from inflarm_opt.cli import main

    r = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], preload_N=[0, 0, -40])
    pose = ia.solve_pose(ia.Robot(), [0.7, 0.4, 0.5], [0, 0, -40])
    assert r.status == ia.Status.PRESSURE_EXCEEDED and r.maximal is None
    assert r.preload_min_pressure_kPa == pytest.approx(75.64, abs=0.01)
    assert r.preload_min_pressure_kPa == pytest.approx(pose.min_pressure_kPa, rel=1e-9)
    np.testing.assert_allclose(r.link_moments_Nm, pose.link_moments_Nm, rtol=1e-9)
    np.testing.assert_allclose(r.load_N, [0, 0, -40])
    task = tmp_path / "p.yaml"
    task.write_text("task: {kind: payload, target_m: [0.7, 0.4, 0.5], load_N: [0, 0, -40]}\n")
    assert main(["payload", str(task), "--json", str(tmp_path / "p.json")]) == 1
    d = json.loads((tmp_path / "p.json").read_text())
    assert d["status"] == "pressure_exceeded" and d["maximal"] is None
    assert d["preload_min_pressure_kPa"] == pytest.approx(75.64, abs=0.01)
    assert all(np.isfinite(d["motor_angles_rad"]))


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
    wide = ia.Robot(motor_limits_rad=((-60, 60), (-60, 60), (-60, 60)))  # every branch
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
    q, s, ver, _, solves, _ = _payload_on_branch(robot, q0, np.array(target, float), f0, d, p,
                                                 1.0)
    x, _ = build_payload_nlp(robot.structure, True).solve_payload(
        np.append(q0, 0.0), robot, target, f0, d, p, 1.0)
    assert ver.ok and abs(s - x[-1]) <= 1e-9 * max(1.0, x[-1])
    light = solves == 1
    assert light == bool(np.all(minors(robot, q, f0 + s * d) >= STABILITY_MINOR)) or not light


# --- the payload on its active set: Newton continuation and polish -------------------------------

ACTIVE_ROBOTS = {
    "wrinkling": ia.Robot(),
    "torque": ia.Robot(motor_torque_limits_Nm=(40.0, 18.0, 9.0)),
}


@pytest.mark.parametrize("name", ACTIVE_ROBOTS)
def test_the_active_set_root_is_the_nlps_maximum_at_a_neighbouring_target(name):
    """From one target's answer, Newton on the active-set system lands on the neighbouring
    target's payload NLP answer (IPOPT, cold) to 1e-9: a map continues the payload with it."""
    from inflarm_opt.payload.solve import active_entry, newton_on_active

    robot = ACTIVE_ROBOTS[name]
    d, f0 = np.array([0.0, 0.0, -1.0]), np.zeros(3)
    p = robot.pressure_range_kPa[1]
    here = ia.solve_payload(robot, [0.6, 0.2, 0.3], check_maximal=False)
    assert here.ok
    q = robot.structure.assemble(here.motor_angles_rad, here.spring_angles_rad)
    entry = active_entry(robot, q, here.payload_N, here.target_m, f0, d, p, 1.0)
    assert entry is not None
    assert here.active_limit.startswith(name)  # the entry is the limit the job names
    there = np.array([0.62, 0.2, 0.3])
    got = newton_on_active(robot, np.append(q, here.payload_N), entry, there, f0, d, p, 1.0)
    assert got is not None
    cold = ia.solve_payload(robot, there, check_maximal=False)
    assert cold.ok and cold.active_limit == here.active_limit
    assert got[1] == pytest.approx(cold.payload_N, rel=1e-9)
    np.testing.assert_allclose(robot.structure.assemble(cold.motor_angles_rad,
                                                        cold.spring_angles_rad), got[0],
                               atol=1e-8)
    # the polished answer sits on its limit to round-off (the issue asks for 1e-6)
    assert min(cold.slack.values()) == pytest.approx(0.0, abs=1e-12)


def test_a_root_on_a_limit_that_is_not_the_maximum_is_refused():
    """Newton on another limit (link 2's wrinkling, inactive at the maximum) finds a root where
    link 1 is beyond M_w: not a KKT point of the payload NLP, so it is not taken."""
    from inflarm_opt.payload.problem import build_payload_nlp, limit_bounds
    from inflarm_opt.payload.solve import active_entry, newton_on_active

    robot = ia.Robot()
    d, f0, p = np.array([0.0, 0.0, -1.0]), np.zeros(3), 60.0
    r = ia.solve_payload(robot, [0.7, 0.4, 0.5], check_maximal=False)
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    j, bound, side = active_entry(robot, q, r.payload_N, r.target_m, f0, d, p, 1.0)
    assert r.active_limit == "wrinkling link 1" and (j, side) == (0, 1)
    lo, hi = limit_bounds(build_payload_nlp(robot.structure, True), robot)
    other = (1, float(hi[1]), 1)  # link 2's wrinkling bound
    assert newton_on_active(robot, np.append(q, r.payload_N), other, r.target_m, f0, d, p,
                            1.0) is None
    # and the wrong side of the right limit: a negative multiplier
    assert newton_on_active(robot, np.append(q, r.payload_N), (0, bound, -1), r.target_m, f0, d,
                            p, 1.0) is None


@pytest.mark.parametrize("robot, limits, n, solved", [
    (ia.Robot(motor_torque_limits_Nm=(40.0, 25.0, 12.0)), {"torque shoulder", "torque elbow"},
     8, 40),
    # (6 x 6: the soft arm's point-by-point map costs 0.35 s a point; 32 of 36 are solved)
    (ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=15.0),) * 2), {"stability", "reach"}, 6, 25),
], ids=["torque", "soft"])
def test_a_continued_payload_map_is_the_point_by_point_map_with_fewer_nlp_solves(
        monkeypatch, robot, limits, n, solved):
    from inflarm_opt.capability.solve import solve_map
    from inflarm_opt.capability.task import MapTask
    from inflarm_opt.payload.problem import PayloadNLP

    calls = []
    real = PayloadNLP.solve_payload

    def counted(self, *a, **k):
        calls.append(1)
        return real(self, *a, **k)

    monkeypatch.setattr(PayloadNLP, "solve_payload", counted)
    spec = MapTask("max_payload", ((0.1, 1.1, n), (0.0, 0.0, 1), (-0.5, 0.9, n)),
                   pressure_kPa=60.0)
    cont = solve_map(robot, spec)
    n_cont = len(calls)
    calls.clear()
    own = solve_map(robot, dataclasses.replace(spec, continuation=False))
    n_own = len(calls)
    np.testing.assert_array_equal(cont.point_status, own.point_status)
    np.testing.assert_array_equal(cont.active_limit, own.active_limit)
    np.testing.assert_array_equal(cont.branch, own.branch)
    ok = cont.point_status == "solved"
    assert ok.sum() >= solved and limits <= set(cont.active_limit[ok])  # several limits
    np.testing.assert_allclose(cont.payload_N[ok], own.payload_N[ok], rtol=1e-12)
    assert n_cont < 0.6 * n_own, (n_cont, n_own)


def test_a_payload_stopped_by_a_motor_limit_names_it():
    """The shoulder motor's upper limit set halfway to where the wrinkling-limited payload of
    the "shoulder front, elbow up" branch takes it (the shoulder at most 2 rad, so the
    "shoulder over" branches, whose maximum is higher, are out): the payload stops with that
    motor on its limit, named as such (it was labelled "reach")."""
    base = dataclasses.replace(ia.Robot(), motor_limits_rad=((-np.pi, np.pi), (-1.0, 2.0),
                                                             (-3.0, -0.5)))
    free = ia.solve_payload(base, [0.7, 0.4, 0.5])
    start = ia.solve_pose(base, [0.7, 0.4, 0.5], [0, 0, 0]).motor_angles_rad
    assert free.ok and free.active_limit.startswith("wrinkling") and free.maximal
    assert free.branch == "shoulder front, elbow up"
    top = float(start[1] + 0.5 * (free.motor_angles_rad[1] - start[1]))
    assert free.motor_angles_rad[1] > top > start[1]
    limited = dataclasses.replace(base, motor_limits_rad=((-np.pi, np.pi), (-1.0, top),
                                                          (-3.0, -0.5)))
    r = ia.solve_payload(limited, [0.7, 0.4, 0.5])
    assert r.ok and r.active_limit == "motor limit shoulder" and r.maximal
    assert abs(r.motor_angles_rad[1] - top) <= 1e-8 and r.slack["motor limit shoulder"] <= 1e-8
    assert 0 < r.payload_N < free.payload_N
    assert min(v for k, v in r.slack.items() if k != "motor limit shoulder") > 1e-3


def _soft_heavy(**kw):
    link = dataclasses.replace(ia.Link(), stiffness_Nm_per_rad=(40.0, 40.0), mass_kg=0.2)
    return ia.Robot(links=(link, link), gravity_m_per_s2=(0.0, 0.0, -9.81), **kw)


#: A folded soft arm under its weight near the base: the payload NLP from the preload's branch
#: stops at 43.45 N on another branch, limited by nothing; a pose holds 1 % more.
FOLDED_TARGET = [0.1, 0.0, -0.02]


def test_a_payload_the_nlp_stopped_short_of_is_climbed_to_the_maximum(tmp_path):
    """The NLP's 43.45 N (maximal False) is climbed from the pose 1 % beyond it to 125.47 N,
    where wrinkling binds: 0.999x holds, 1.01x does not (a bisection of pose solves agrees).
    A map of that point gives the same number (it had given 43.45 N with no flag)."""
    robot = _soft_heavy()
    r = ia.solve_payload(robot, FOLDED_TARGET, pressure_kPa=50.0)
    assert r.ok and r.maximal is True and r.active_limit.startswith("wrinkling")
    assert r.payload_N == pytest.approx(125.472, abs=1e-2)
    from inflarm_opt.payload.solve import operated_at

    rob = operated_at(robot, 50.0)
    d = np.asarray(r.direction)
    assert ia.solve_pose(rob, FOLDED_TARGET, 0.999 * r.payload_N * d).ok
    assert not ia.solve_pose(rob, FOLDED_TARGET, 1.01 * r.payload_N * d).ok
    from inflarm_opt.capability.solve import solve_map

    task = tmp_path / "m.yaml"
    task.write_text("robot: {spring_stiffness_Nm_per_rad: 40, gravity_m_per_s2: [0, 0, -9.81],"
                    " link_mass_kg: 0.2}\ntask: {kind: map, quantity: max_payload,"
                    " pressure_kPa: 50, grid: {x_m: [0.1, 0.1, 1], y_m: [0, 0, 1],"
                    " z_m: [-0.02, -0.02, 1]}}\n")
    t = ia.load_task(task)
    m = solve_map(t.robot, t.spec, workers=1, progress=False)
    assert float(np.ravel(m.payload_N)[0]) == pytest.approx(r.payload_N, rel=1e-6)


#: Soft springs (25 out of plane, 40 in plane), no weight: at 45 kPa the payload NLP from the
#: preload's branches stops at 26.91 N (wrinkling); the pose job holds nothing at 1.01-1.1x,
#: then 1.15-1.2x again on a branch bent onto the target.
ISLAND_ROBOT = dict(links=(ia.Link(stiffness_Nm_per_rad=(25.0, 40.0)),) * 2)
ISLAND_TARGET, ISLAND_DIRECTION = [0.6, 0.05, 0.5], [0.3, 0.0, -1.0]


def test_a_payload_beyond_a_gap_of_unheld_payloads_is_found():
    """The held payloads need not form an interval: the job called 26.91 N maximal (1 % more
    fails) while 1.2x that holds. Its checks at 1.05-2x find the island and the NLP climbs
    from there to 33.35 N, where the loaded arm stops being stable."""
    from inflarm_opt.payload.solve import operated_at

    robot = ia.Robot(**ISLAND_ROBOT)
    r = ia.solve_payload(robot, ISLAND_TARGET, ISLAND_DIRECTION, pressure_kPa=45.0)
    assert r.ok and r.maximal is True
    at = operated_at(robot, 45.0)
    d = np.asarray(r.direction)
    assert ia.solve_pose(at, ISLAND_TARGET, 1.2 * 26.9136 * d).ok  # the old answer was short
    assert r.payload_N == pytest.approx(33.353, abs=5e-3) and r.payload_N > 1.2 * 26.9136
    assert r.active_limit == "stability"
    # the answer itself, checked in numpy: on the target, in equilibrium, within M_w at 45 kPa,
    # stable; and 1 % more is not held
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    np.testing.assert_allclose(statics.ee_position(robot, q), ISLAND_TARGET, atol=1e-9)
    np.testing.assert_allclose(statics.equilibrium_residual(robot, q, r.load_N), 0, atol=1e-8)
    assert np.all(statics.link_moments(robot, q) <= statics.wrinkling_moments(robot, 45.0)
                  + 1e-9)
    assert statics.stability_margin(robot, q, r.load_N) > -1e-9
    assert ia.solve_pose(at, ISLAND_TARGET, 0.999 * r.payload_N * d).ok
    assert not ia.solve_pose(at, ISLAND_TARGET, 1.01 * r.payload_N * d).ok


def test_a_map_finds_the_island_as_the_payload_job_does():
    """A map's point gets the payload job's number there, island included (26.91 N before)."""
    from inflarm_opt.capability.solve import solve_map
    from inflarm_opt.capability.task import MapTask

    robot = ia.Robot(**ISLAND_ROBOT)
    x, y, z = ISLAND_TARGET
    spec = MapTask("max_payload", ((x, x, 1), (y, y, 1), (z - 0.05, z, 2)),
                   pressure_kPa=45.0, payload_direction=tuple(ISLAND_DIRECTION))
    m = solve_map(robot, spec, workers=1, progress=False)
    job = ia.solve_payload(robot, ISLAND_TARGET, ISLAND_DIRECTION, pressure_kPa=45.0)
    assert float(np.ravel(m.payload_N)[-1]) == pytest.approx(job.payload_N, rel=1e-9)
    assert job.payload_N > 33.0
    # a map checks the whole ladder on arms that bend far (this one: 0.74 rad at M_w), 1 %
    # more alone on the article's (0.14 rad at 60 kPa)
    from inflarm_opt.payload.solve import LADDER_BEND_RAD, bends_far

    assert bends_far(robot, 45.0, 1.0) and not bends_far(ia.Robot(), 60.0, 1.0)
    assert bends_far(ia.Robot(), 60.0 * LADDER_BEND_RAD / 0.1426, 1.0)
    assert not bends_far(ia.Robot(), 60.0 * LADDER_BEND_RAD / 0.1427, 1.0)


def test_a_payload_no_nlp_answer_verifies_is_bisected_with_the_pose_job():
    """With a floor the payload NLP verified from no branch (IPOPT stopped short with the
    stability minors): it had been not_converged although 50 N are held at 12.6 kPa; the pose
    job bisected along the direction gives the maximum, wrinkling-limited."""
    robot = _soft_heavy(floor_z_m=-0.25)
    r = ia.solve_payload(robot, FOLDED_TARGET, pressure_kPa=50.0)
    assert r.ok and r.payload_N == pytest.approx(125.472, abs=1e-2)
    assert r.active_limit.startswith("wrinkling") and r.maximal is True


def test_the_summary_names_a_beam_robots_springs(tmp_path, capsys):
    from inflarm_opt.cli import main

    task = tmp_path / "payload.yaml"
    task.write_text(f"robot: {PROBLEMS / 'robot_beam3.yaml'}\ntask:\n  kind: payload\n"
                    "  target_m: [0.7, 0.4, 0.5]\n")
    assert main(["payload", str(task)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("spring"))
    assert len(line.split("(")[0].split()) == 3 + 12  # 'spring angles [deg]:' and 12 numbers
    assert line.endswith("(out/in per hinge, joint to tip: link 1 x3, link 2 x3)")


def test_a_target_on_the_floor_leaves_the_floor_a_limit_of_nothing():
    """The end effector (and a point mass on it) stays on the target whatever the payload: a
    target exactly on the floor did not make the floor the payload's limit (it was named at a
    clearance of -6e-13 m, the payload the same as without the floor); the floor's slack is
    the lowest point the target leaves free."""
    target = [0.7, 0.4, -0.2]
    free = ia.solve_payload(ia.Robot(), target)
    robot = dataclasses.replace(ia.Robot(), floor_z_m=-0.2)
    on = ia.solve_payload(robot, target)
    assert free.ok and on.ok and on.maximal
    assert on.active_limit == free.active_limit != "floor"
    assert abs(on.payload_N - free.payload_N) <= 1e-6 * free.payload_N
    q = robot.structure.assemble(on.motor_angles_rad, on.spring_angles_rad)
    pts = statics.floor_positions(robot, q)
    low = min(z for p, z in zip(pts, pts[:, 2]) if np.linalg.norm(p - target) > 1e-6)
    assert on.slack["floor"] == pytest.approx((low + 0.2) / robot.reach_m, abs=1e-9)
    assert on.slack["floor"] > 0.1


def test_an_unreachable_target_is_named_as_such_not_as_a_preload_that_cannot_be_held():
    """With no preload the payload job said 'the preload cannot be held at 60 kPa: target is
    3.0000 m from the shoulder': no pressure is at fault."""
    r = ia.solve_payload(ia.Robot(), [3, 0, 0])
    assert r.status == ia.Status.UNREACHABLE and not r.ok
    assert r.message.startswith("the target is out of reach: target is 3.0000 m"), r.message
    loaded = ia.solve_payload(ia.Robot(), [3, 0, 0], preload_N=[0, 0, -5])
    assert loaded.message.startswith("the target is out of reach under the preload: ")
    held = ia.solve_payload(ia.Robot(), [0.7, 0.4, 0.5], preload_N=[0, 0, -400])
    assert not held.ok and "the preload cannot be held at 60 kPa" in held.message


def _ground_arm(yaw_limit_deg, yaw_high_deg=None):
    return ia.Robot(
        links=(ia.Link(stiffness_Nm_per_rad=(25.0, 40.0), mass_kg=0.14),) * 2,
        gravity_m_per_s2=(0.0, 0.0, -9.81), elbow_motor_mass_kg=0.35, ee_mass_kg=0.10,
        floor_z_m=-0.4, motor_limits_rad=tuple(np.radians(lim) for lim in (
            (-yaw_limit_deg, yaw_limit_deg if yaw_high_deg is None else yaw_high_deg),
            (-90.0, 180.0), (-150.0, 150.0))))


@pytest.mark.parametrize("yaw_limit_deg", [180.0, 190.0])
def test_the_named_limit_is_the_one_that_binds(yaw_limit_deg):
    """A soft arm with weight, floor and motor limits: at [0.4, 0, 0.32] the payload stops
    where the stiffness's 4th leading minor meets the NLP's bound (named "reach": the
    smallest eigenvalue over k_mean, about 1e-5 there, was the slack); at [0.6, 0, -0.4] the
    over-the-top branch holds the yaw at -180 deg, on its limit, but the target fixes the yaw
    there (it was named "motor limit yaw" with the limit at -180 deg and "wrinkling link 1"
    with it at -190, at the same 25.79 N)."""
    from inflarm_opt.payload.problem import STABILITY_MINOR, minors

    arm = _ground_arm(yaw_limit_deg)
    r = ia.solve_payload(arm, [0.4, 0.0, 0.32], pressure_kPa=45.0)
    assert r.ok and r.active_limit == "stability", (r.active_limit, r.slack)
    q = arm.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    assert np.min(minors(arm, q, r.load_N)) == pytest.approx(STABILITY_MINOR, abs=1e-8)
    # (the front branch's mirror holds the same payload and wins the tie: the yaw's upper
    # limit at -170 deg leaves only the over-the-top branch)
    over = ia.solve_payload(_ground_arm(yaw_limit_deg, -170.0), [0.6, 0.0, -0.4],
                            pressure_kPa=45.0)
    assert over.ok and over.active_limit == "wrinkling link 1", (over.active_limit, over.slack)
    assert over.payload_N == pytest.approx(25.79, abs=0.01)
    assert abs(abs(np.degrees(over.motor_angles_rad[0])) - 180.0) < 1e-6
    assert over.unbound_limits == (("motor limit yaw",) if yaw_limit_deg == 180.0 else ())


def test_the_summary_says_the_checks_beyond_the_payload_are_samples():
    """The summary had said "1.01-2x the payload: no answer", a whole interval never checked
    (an arm can hold 1.22-1.33x between two of the factors): it names the factors sampled."""
    from inflarm_opt.payload.cli import _beyond

    assert _beyond(True) == ("no answer at 1.01, 1.05, 1.1, 1.2, 1.35, 1.5, 2x the payload"
                             " (sampled factors: a load held only between them is not seen)")
    assert _beyond(False).startswith("an answer at one of 1.01, 1.05")
    assert _beyond(None) == "not checked"


def test_a_preload_outside_the_motor_limits_still_gets_the_payload_that_is_held():
    """k = 60 Nm/rad, elbow limited to +-140 deg: with no load the pose needs the elbow at
    -140.9 deg (joint_limits), but a load bends the links so that 5-41 N are held within it;
    the job had failed with joint_limits. It now bisects the pose job along the direction:
    41.5 N, set by the elbow's torque limit, and the pose job holds that load."""
    arm = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=60.0),) * 2,
                   motor_limits_rad=tuple(np.radians(lim) for lim in ((-100.0, 100.0),
                                                                      (-60.0, 170.0),
                                                                      (-140.0, 140.0))),
                   motor_torque_limits_Nm=(40.0, 25.0, 12.0))
    target = [0.2667, 0.0, 0.3]
    assert ia.solve_pose(arm, target, [0.0, 0.0, 0.0]).status == "joint_limits"
    r = ia.solve_payload(arm, target, pressure_kPa=50.0)
    assert r.ok, r.message
    assert r.payload_N == pytest.approx(41.52, abs=0.01) and r.active_limit == "torque elbow"
    assert "preload alone is not held" in r.message
    held = ia.solve_pose(arm, target, r.load_N * (1 - 1e-6))
    assert held.ok and held.min_pressure_kPa <= 50.0 + 1e-9


def test_a_tiny_direction_is_a_direction(tmp_path):
    """A direction scaled down to 1e-200 is the same direction: its length does not underflow
    to zero (it was refused as "must be a nonzero direction")."""
    f = tmp_path / "tiny.yaml"
    f.write_text("task: {kind: payload, target_m: [0.7, 0.4, 0.5],"
                 " payload_direction: [0, 3e-200, -4e-200]}\n")
    assert ia.load_task(f).spec.payload_direction == pytest.approx((0.0, 0.6, -0.8), abs=1e-15)
    t = np.array([0.7, 0.4, 0.5])
    tiny = ia.solve_payload(ia.Robot(), t, direction=[0.0, 0.0, -1e-200])
    unit = ia.solve_payload(ia.Robot(), t, direction=[0.0, 0.0, -1.0])
    assert tiny.ok and tiny.payload_N == pytest.approx(unit.payload_N, rel=1e-12)
    np.testing.assert_array_equal(tiny.direction, [0.0, 0.0, -1.0])


def test_a_map_picks_the_payload_jobs_mirror_branch():
    """With motor limits both branches of a mirror pair are solved, and they hold the same
    payload up to rounding: the first in the pose's order wins a tie (to 1e-9), so a map's
    point has the payload job's branch and angles (6 of 24 points had the other mirror)."""
    from inflarm_opt.capability.solve import solve_map
    from inflarm_opt.capability.task import MapTask

    robot = ia.Robot(motor_torque_limits_Nm=(30.0, 20.0, 9.0),
                     motor_limits_rad=tuple(map(tuple, np.radians(
                         [[-170, 170], [-80, 170], [-140, 140]]))))
    d, f0 = (0.0, 1.0, -0.5), (1.0, -2.0, -3.0)
    spec = MapTask("max_payload", ((-0.8, 0.9, 6), (0.5, 0.5, 1), (-0.2, 0.8, 4)),
                   pressure_kPa=33.0, safety_factor=1.3, payload_direction=d, load_N=f0)
    m = solve_map(robot, spec, workers=1, progress=False)
    compared = 0
    for ix, x in enumerate(m.x_m):
        for iz, z in enumerate(m.z_m):
            job = ia.solve_payload(robot, [x, 0.5, z], d, f0, pressure_kPa=33.0,
                                   safety_factor=1.3)
            if not job.ok:
                continue
            compared += 1
            assert str(m.branch[ix, 0, iz]) == job.branch, (x, z)
            np.testing.assert_allclose(m.motor_angles_rad[ix, 0, iz], job.motor_angles_rad,
                                       atol=1e-6)
    assert compared >= 20


@pytest.mark.parametrize("target, direction, held_N, p", [
    ([-0.0326, -0.0157, -0.5578], [-3.131, -22.677, 1.778], 22.961, 22.6),
    ([-0.0194, 0.0135, 1.2044], [-0.108, 2.446, 0.219], 15.0, 40.82),
    ([-0.1133, 0.0401, -1.3715], [-0.331, 1.335, -0.308], 15.0, 36.81)])
def test_a_payload_stopped_far_short_by_a_motor_limit_climbs_to_what_the_pose_holds(
        target, direction, held_N, p):
    """Motor and torque limits, targets near the yaw axis: the payload NLP stopped at 0.094 N
    with the yaw on its limit, and three climbs (each at most doubling) ended at 1.636 N,
    'maximal: false', where the pose job holds 22.96 N at 22.58 kPa; elsewhere each climb
    gained 1 % (0.956 N where 15 N are held at 32.59 kPa). The climbs go on, then the pose
    job's bisection: the payload is at least what the pose holds below its pressure, and
    maximal."""
    links = (ia.Link(length_m=0.8, hinge_offset_m=0.05, radius_m=0.06, wall_thickness_m=6e-4,
                     stiffness_Nm_per_rad=(90.0, 150.0)),) * 2
    robot = ia.Robot(links=links, pressure_range_kPa=(5, 70), tested_pressures_kPa=(5, 35, 70),
                     motor_limits_deg=((-170, 170), (-80, 170), (-145, 145)),
                     motor_torque_limits_Nm=(35, 40, 20))
    d = np.asarray(direction) / np.linalg.norm(direction)
    pose = ia.solve_pose(robot, target, held_N * d)
    assert pose.ok and pose.min_pressure_kPa < p
    r = ia.solve_payload(robot, target, direction=direction, pressure_kPa=p)
    assert r.ok and r.maximal, r.message
    assert r.payload_N >= held_N - 1e-9
