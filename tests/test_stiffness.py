"""Measured stiffness k(p) (issue 16, item 1): the table, its interpolation, the coupling of
the pressure into the deflection in the pose and the trajectory, every job at its k."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.core.robot_file import parse_robot, robot_to_dict
from inflarm_opt.core.verify import verify_pose
from inflarm_opt.model import statics
from inflarm_opt.model.stiffness import StiffnessTable

from .reference import ARTICLE_LOAD_N

pytestmark = pytest.mark.tier3

#: The article's Table 3: k and sigma_k at 10-60 kPa, Nm/rad.
TABLE3_P = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
TABLE3_K = (182.56, 187.30, 155.89, 174.42, 163.38, 172.71)
TABLE3_S = (3.37, 1.48, 2.66, 6.22, 4.06, 3.12)
TARGET = [0.7, 0.4, 0.5]


def tabled(k, interpolation="linear", **kw) -> ia.Robot:
    t = StiffnessTable(TABLE3_P[:len(k)], tuple(k), None)
    return ia.Robot(links=(ia.Link(stiffness_table=t),) * 2,
                    stiffness_interpolation=interpolation, **kw)


def test_a_table_of_equal_ks_is_the_constant_k_exactly():
    const = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=150.0),) * 2)
    flat = tabled([150.0] * 6)
    assert not flat.stiffness_varies
    a, b = ia.solve_pose(const, TARGET, ARTICLE_LOAD_N), ia.solve_pose(flat, TARGET, ARTICLE_LOAD_N)
    np.testing.assert_array_equal(a.motor_angles_rad, b.motor_angles_rad)
    assert (a.min_pressure_kPa, a.branch) == (b.min_pressure_kPa, b.branch)
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 21)
    ta, tb = (ia.solve_trajectory(r, path, ARTICLE_LOAD_N) for r in (const, flat))
    np.testing.assert_array_equal(ta.motor_angles_rad, tb.motor_angles_rad)
    assert ta.min_pressure_kPa == tb.min_pressure_kPa
    qm = a.motor_angles_rad
    sa, sb = ia.simulate(const, qm, ARTICLE_LOAD_N), ia.simulate(flat, qm, ARTICLE_LOAD_N)
    np.testing.assert_array_equal(sa.spring_angles_rad, sb.spring_angles_rad)
    ea = ia.estimate(const, qm, sa.motor_torques_Nm, 40.0)
    eb = ia.estimate(flat, qm, sa.motor_torques_Nm, 40.0)
    np.testing.assert_array_equal(ea.load_N, eb.load_N)


def test_linear_and_smooth_interpolation_meet_the_rows_and_stay_constant_outside():
    t = StiffnessTable(TABLE3_P, TABLE3_K, TABLE3_S)
    for kind in ("linear", "smooth"):
        for p, k in zip(TABLE3_P, TABLE3_K):
            assert t.k_at(p, kind)[0] == pytest.approx(k, abs=1e-12)
        assert t.k_at(1.0, kind)[0] == TABLE3_K[0] and t.k_at(90.0, kind)[1] == TABLE3_K[-1]
    assert t.k_at(25.0, "linear")[0] == pytest.approx((187.30 + 155.89) / 2)
    # smooth: monotone between rows (no overshoot) and C1 (slopes meet at the rows)
    for a, b, ka, kb in zip(TABLE3_P, TABLE3_P[1:], TABLE3_K, TABLE3_K[1:]):
        ks = [t.k_at(p, "smooth")[0] for p in np.linspace(a, b, 41)]
        assert min(ka, kb) - 1e-9 <= min(ks) and max(ks) <= max(ka, kb) + 1e-9
    h = 1e-6
    for p in TABLE3_P[1:-1]:
        left = (t.k_at(p, "smooth")[0] - t.k_at(p - h, "smooth")[0]) / h
        right = (t.k_at(p + h, "smooth")[0] - t.k_at(p, "smooth")[0]) / h
        assert left == pytest.approx(right, abs=1e-3)


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_k_growing_with_pressure_moves_the_minimum_pressure_and_it_verifies_at_its_k(
        interpolation):
    """Stiffer springs at higher pressure deflect less, so the pressure changes the angles;
    the minimum pressure is the one whose own k needs exactly it."""
    robot = tabled([60.0, 90.0, 120.0, 150.0, 180.0, 210.0], interpolation)
    r = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    assert r.ok and r.operating_pressure_kPa == r.recommended_pressure_kPa
    p = r.min_pressure_kPa
    at = robot.at_pressure(p)
    q = robot.structure.assemble(r.min_pressure_motor_angles_rad, r.min_pressure_spring_angles_rad)
    assert verify_pose(at, q, p, TARGET, ARTICLE_LOAD_N).ok
    need = statics.required_pressure_kPa(at, statics.link_moments(at, q))
    assert need == pytest.approx(p, abs=1e-8)  # a fixed point of p -> p_req(q(k(p)))
    for k in (60.0, 210.0, robot.links[0].stiffness_Nm_per_rad[0]):  # any one k differs
        one = ia.solve_pose(ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=k),) * 2), TARGET,
                            ARTICLE_LOAD_N)
        assert abs(one.min_pressure_kPa - p) > 1e-3
    # the reported angles are the operating pressure's, at its k, and differ from p_min's
    op = robot.at_pressure(r.operating_pressure_kPa)
    q_op = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    assert verify_pose(op, q_op, r.operating_pressure_kPa, TARGET, ARTICLE_LOAD_N).ok
    assert np.abs(r.motor_angles_rad - r.min_pressure_motor_angles_rad).max() > 1e-4
    d = r.to_dict()
    assert d["operating_pressure_kPa"] == r.operating_pressure_kPa
    assert len(d["min_pressure_motor_angles_rad"]) == 3


def test_an_operating_pressure_is_the_one_the_angles_are_for():
    robot = tabled([60.0, 90.0, 120.0, 150.0, 180.0, 210.0], operating_pressure_kPa=55.0)
    r = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    assert r.ok and r.operating_pressure_kPa == 55.0 and r.pressure_kPa == 55.0
    sim = ia.simulate(robot, r.motor_angles_rad, ARTICLE_LOAD_N)  # at the operating pressure
    np.testing.assert_allclose(sim.ee_position_m, TARGET, atol=1e-9)
    off = ia.simulate(robot, r.motor_angles_rad, ARTICLE_LOAD_N, pressure_kPa=20.0)
    assert np.linalg.norm(off.ee_position_m - TARGET) > 1e-3  # softer springs sag more


def test_a_trajectory_couples_the_shared_pressure_too():
    robot = tabled([60.0, 90.0, 120.0, 150.0, 180.0, 210.0])
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 21)
    r = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N)
    assert r.ok and r.verification.ok
    at = robot.at_pressure(r.min_pressure_kPa)
    one = ia.solve_trajectory(at, path, ARTICLE_LOAD_N)  # the fixed point: k(p_min) needs p_min
    assert one.min_pressure_kPa == pytest.approx(r.min_pressure_kPa, abs=1e-7)
    assert r.operating_pressure_kPa >= r.min_pressure_kPa
    # the minimum pressure's own path, as the pose gives it (the JSON had only its motor
    # angles): each sample on its target in equilibrium at k(p_min), its checks passed there
    assert r.min_pressure_verification.ok
    Q = robot.structure.assemble(r.min_pressure_motor_angles_rad,
                                 r.min_pressure_spring_angles_rad)
    np.testing.assert_allclose(statics.ee_position(at, Q), path, atol=1e-9)
    np.testing.assert_allclose(statics.equilibrium_residual(at, Q, ARTICLE_LOAD_N), 0,
                               atol=1e-8)
    need = statics.required_pressure_kPa(at, statics.link_moments(at, Q)).max()
    assert need == pytest.approx(r.min_pressure_kPa, abs=1e-7)
    d = r.to_dict()
    assert d["min_pressure_verification"]["ok"] is True
    for i in (0, 20):
        s = d["samples"][i]
        np.testing.assert_allclose(s["min_pressure_spring_angles_rad"],
                                   r.min_pressure_spring_angles_rad[i], atol=0)
        assert s["min_pressure_verified"] is True
    plain = ia.solve_trajectory(ia.Robot(), path, ARTICLE_LOAD_N).to_dict()  # constant k
    assert "min_pressure_verification" not in plain and \
        "min_pressure_spring_angles_rad" not in plain["samples"][0]


def test_readings_at_different_pressures_use_their_own_k():
    robot = tabled([60.0, 90.0, 120.0, 150.0, 180.0, 210.0])
    qm, f = np.array([0.4, 1.0, -1.1]), np.array([1.0, 8.0, -12.0])
    rows, torques = [], []
    for p in (15.0, 35.0, 35.0, 55.0):
        sim = ia.simulate(robot, qm, f, pressure_kPa=p)
        rows.append(qm)
        torques.append(sim.motor_torques_Nm)
        one = ia.estimate(robot, qm, sim.motor_torques_Nm, p)
        np.testing.assert_allclose(one.load_N, f, atol=1e-9)
    from inflarm_opt.estimation.solve import estimate_batch

    batch, _ = estimate_batch(robot, np.array(rows), np.array(torques), [15.0, 35.0, 35.0, 55.0])
    np.testing.assert_allclose(batch.load_N, np.tile(f, (4, 1)), atol=1e-9)


def test_the_robot_block_reads_and_writes_a_table(tmp_path):
    robot = dataclasses.replace(tabled(TABLE3_K, "smooth"), operating_pressure_kPa=50.0)
    assert parse_robot(robot_to_dict(robot), "x.yaml") == robot
    task = tmp_path / "t.yaml"
    rows = [{"pressure_kPa": p, "k_Nm_per_rad": k, "sigma_k_Nm_per_rad": s}
            for p, k, s in zip(TABLE3_P, TABLE3_K, TABLE3_S)]
    task.write_text(json.dumps({"robot": {"stiffness_table": rows,
                                          "operating_pressure_kPa": 50},
                                "task": {"kind": "pose", "target_m": TARGET,
                                         "load_N": list(ARTICLE_LOAD_N)}}))
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task), "--json",
                          "-"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["operating_pressure_kPa"] == 50.0 and d["status"] == "solved"
    bad = [({"stiffness_table": rows[::-1]}, "robot.stiffness_table", "increasing"),
           ({"stiffness_table": rows, "spring_stiffness_Nm_per_rad": 170},
            "robot.stiffness_table", "not both"),
           ({"stiffness_table": [rows[0], {"pressure_kPa": 20, "k_Nm_per_rad": 180}]},
            "robot.stiffness_table", "every row or in none"),
           ({"stiffness_table": rows, "stiffness_interpolation": "cubic"},
            "robot.stiffness_interpolation", "linear"),
           ({"stiffness_table": rows, "operating_pressure_kPa": 70},
            "robot.operating_pressure_kPa", "range")]
    for robot_block, key, words in bad:
        task.write_text(json.dumps({"robot": robot_block, "task": {"kind": "pose",
                                                                   "target_m": TARGET}}))
        out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task)],
                             capture_output=True, text=True)
        assert out.returncode == 2 and key in out.stderr and words in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_the_nlp_with_k_of_p_inside_agrees_with_the_fixed_point(interpolation):
    """method="nlp": IPOPT on the pose NLP whose equilibrium uses k(p) of its own pressure
    variable; the default path iterates the pressure outside. The same answers to 1e-9."""
    import casadi as ca

    from inflarm_opt.pose.coupled import k_of_p, table_arrays

    robot = tabled(TABLE3_K, interpolation)
    P, K, M = table_arrays(robot)
    p = ca.SX.sym("p")
    f = ca.Function("k", [p], [k_of_p(p, ca.DM(P), ca.DM(K), ca.DM(M), interpolation)])
    for x in (5.0, 10.0, 17.3, 33.3, 59.9, 75.0):
        np.testing.assert_allclose(np.asarray(f(x)).ravel(), robot.at_pressure(x).params.k,
                                   atol=1e-9)
    for target in (TARGET, [0.3, -0.5, 0.2], [-0.4, 0.6, 0.6]):
        a = ia.solve_pose(robot, target, ARTICLE_LOAD_N)
        b = ia.solve_pose(robot, target, ARTICLE_LOAD_N, method="nlp")
        assert a.ok and b.ok and a.branch == b.branch
        assert abs(a.min_pressure_kPa - b.min_pressure_kPa) <= 1e-9
        np.testing.assert_allclose(a.min_pressure_motor_angles_rad,
                                   b.min_pressure_motor_angles_rad, atol=1e-9)
        np.testing.assert_allclose(a.motor_angles_rad, b.motor_angles_rad, atol=1e-9)


def test_the_trajectory_nlp_with_k_of_p_inside_agrees():
    robot = tabled([60.0, 90.0, 120.0, 150.0, 180.0, 210.0], "smooth")
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 11)
    a = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N)
    b = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N, method="nlp")
    assert a.ok and b.ok
    assert abs(a.min_pressure_kPa - b.min_pressure_kPa) <= 1e-9
    np.testing.assert_allclose(a.min_pressure_motor_angles_rad, b.min_pressure_motor_angles_rad,
                               atol=1e-9)


def _step_table_robot():
    """k falls from 260 to 30 Nm/rad between 33 and 35 kPa: the pose's requirement at k(p)
    falls as p rises (37.59 kPa at k = 260, 31.57 at k = 30), so p <- p_req(k(p)) swings
    between the two and neither is consistent."""
    t = StiffnessTable((10.0, 33.0, 35.0, 60.0), (260.0, 260.0, 30.0, 30.0), None)
    return ia.Robot(links=(ia.Link(stiffness_table=t),) * 2)


def _requirement(robot, q, p):
    at = robot.at_pressure(p)
    return float(statics.required_pressure_kPa(at, statics.link_moments(at, q)))


def test_a_stiffness_falling_with_pressure_gets_its_lowest_consistent_pressure():
    from inflarm_opt.pose.search import newton

    robot = _step_table_robot()
    a = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    b = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N, method="nlp")
    assert a.ok and b.ok
    assert a.min_pressure_kPa == pytest.approx(34.84, abs=0.005)
    assert abs(a.min_pressure_kPa - b.min_pressure_kPa) <= 1e-6  # IPOPT's own tolerance
    p = a.min_pressure_kPa
    q = robot.structure.assemble(a.min_pressure_motor_angles_rad,
                                 a.min_pressure_spring_angles_rad)
    assert _requirement(robot, q, p) <= p + 1e-9  # covered by its own pressure
    assert a.min_pressure_verification.ok
    assert verify_pose(robot.at_pressure(p), q, p, TARGET, ARTICLE_LOAD_N).ok
    for lower in (p - 1e-3, p - 1.0, 31.57, 20.0):  # and by no lower one (same branch)
        Q, res = newton(robot.at_pressure(lower), q[None], np.array(TARGET),
                        np.array(ARTICLE_LOAD_N, float))
        assert res[0] < 1e-10 and _requirement(robot, Q[0], lower) > lower
    path = np.linspace([0.75, 0.3, 0.45], TARGET, 11)
    t = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N)
    assert t.ok
    assert t.min_pressure_kPa == pytest.approx(a.min_pressure_kPa, abs=0.5)
    at = robot.at_pressure(t.min_pressure_kPa)
    again = ia.solve_trajectory(at, path, ARTICLE_LOAD_N)  # consistent: k(p_min) needs p_min
    assert again.min_pressure_kPa == pytest.approx(t.min_pressure_kPa, abs=1e-7)


def test_a_shared_load_takes_k_at_the_readings_pressure():
    """The shared-load fit used the table's unread k (its mean here): 0.37 N off on noise-free
    readings with chi^2 per dof 191; now k(p) of the readings' pressure, exact. Readings at
    several pressures are refused (one load, one k)."""
    t = StiffnessTable((10.0, 60.0), ((100.0, 100.0), (300.0, 300.0)), None)
    robot = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2)
    f = np.array([0.0, 10.0, -15.0])
    Q = np.radians([[30, 30, 60], [-40, 50, 90], [100, 20, 45], [10, 70, 100]])
    T = np.array([ia.simulate(robot, q, f, pressure_kPa=20.0).motor_torques_Nm for q in Q])
    r = ia.estimate_shared_load(robot, Q, T, 20.0, torque_sigma_Nm=0.01)
    np.testing.assert_allclose(r.load_N, f, atol=1e-9)
    assert r.chi2_per_dof < 1e-12
    from inflarm_opt.core.errors import TaskError

    with pytest.raises(TaskError, match="one pressure"):
        ia.estimate_shared_load(robot, Q, T, [20.0, 20.0, 30.0, 20.0], torque_sigma_Nm=0.01)


#: A table robot whose warm-started pose the coupled NLP alone did not verify: method="nlp" had
#: returned the answer at k(p_low) as solved (1.15 Nm off equilibrium at its own k(p)).
WARM_TABLE_ROBOT = {"links": [
    {"length_m": 0.5316209009637005, "hinge_offset_m": 0.1253688920849876,
     "radius_m": 0.03470369120904661, "wall_thickness_m": 0.0005, "stiffness_table": [
         {"pressure_kPa": 10.0, "k_Nm_per_rad": 208.56768883860022},
         {"pressure_kPa": 30.0, "k_Nm_per_rad": 224.61446716898112},
         {"pressure_kPa": 60.0, "k_Nm_per_rad": 254.95793522281755}]},
    {"length_m": 0.6310343559965479, "hinge_offset_m": 0.16616590554507232,
     "radius_m": 0.06869202859142166, "wall_thickness_m": 0.0005, "stiffness_table": [
         {"pressure_kPa": 10.0, "k_Nm_per_rad": 88.0581630565832},
         {"pressure_kPa": 30.0, "k_Nm_per_rad": 91.02518197665458},
         {"pressure_kPa": 60.0, "k_Nm_per_rad": 97.62499842809954}]}],
    "pressure_range_kPa": [14.651434137229353, 69.52840284820537],
    "tested_pressures_kPa": [20.0, 30.0, 40.0, 50.0, 60.0], "wrinkling_criterion": "collapse",
    "motor_torque_limits_Nm": [29.033789878316718, 24.956729144957748, 20.248312712609923]}


def test_the_nlp_path_on_a_table_verifies_at_its_own_stiffness_as_auto_does():
    robot = parse_robot(WARM_TABLE_ROBOT, "test")
    target = [0.3861248148719429, 0.22284091895969993, 0.7059756453644738]
    load = [-2.982500802453102, -9.216505908404695, 2.6986670046625787]
    sf = 1.3314908041214153
    guess = [0.5690715157341577, 1.852347736874533, -0.010130859232534668,
             0.02247058843062704, -1.5674624169616675, -0.02996956466990649,
             0.02401158151004809]
    got = {m: ia.solve_pose(robot, target, load, sf, initial_guess=guess, method=m)
           for m in ("auto", "nlp")}
    assert all(r.status == ia.Status.SOLVED for r in got.values())
    a, n = got["auto"], got["nlp"]
    assert n.min_pressure_kPa == pytest.approx(a.min_pressure_kPa, abs=1e-9)
    np.testing.assert_allclose(n.motor_angles_rad, a.motor_angles_rad, atol=1e-9)
    st = robot.structure
    q = st.assemble(n.motor_angles_rad, n.spring_angles_rad)
    assert verify_pose(robot.at_pressure(n.pressure_kPa), q, n.pressure_kPa, target, load,
                       sf).ok


def test_a_table_pose_without_a_coupled_pressure_is_not_called_solved(monkeypatch):
    """When no branch gets a pressure that covers its moments at k(p), the search's answer at
    k(p_low) is not one of this robot: not_converged, saying so (it had been returned as
    solved)."""
    from inflarm_opt.pose import solve as S

    robot = parse_robot(WARM_TABLE_ROBOT, "test")
    monkeypatch.setattr(S, "_coupled_pressure", lambda *a: None)
    monkeypatch.setattr(S, "_coupled_nlp", lambda *a: None)
    r = ia.solve_pose(robot, [0.3861248148719429, 0.22284091895969993, 0.7059756453644738],
                      [-2.982500802453102, -9.216505908404695, 2.6986670046625787])
    assert r.status == ia.Status.NOT_CONVERGED and "at k(" in r.message
    assert r.recommended_pressure_kPa is None


def _dip_robot() -> ia.Robot:
    """k 35 Nm/rad up to 30 kPa, falling to 15 at 39 (an audit's table): R(30) > 30 and
    R(39) > 39, but the pressures from 31.84 to about 36.5 kPa cover themselves."""
    t = StiffnessTable((10.0, 30.0, 39.0, 60.0), (35.0, 35.0, 15.0, 15.0), None)
    return ia.Robot(links=(ia.Link(stiffness_table=t),) * 2)


def test_a_requirement_that_dips_between_two_rows_is_found():
    robot = _dip_robot()
    a = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    b = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N, method="nlp")
    assert a.ok and b.ok, (a.message, b.message)
    assert abs(a.min_pressure_kPa - b.min_pressure_kPa) <= 1e-6  # IPOPT's own tolerance
    p = a.min_pressure_kPa
    assert 31.5 < p < 32.0  # between the rows 30 and 39 kPa (the old answer: 37.02)
    assert a.min_pressure_verification.ok
    # the oracle: the whole search at constant k(p), every stable branch, on a grid below p
    for lower in [*np.arange(10.0, p - 0.1, 0.5), p - 0.05]:
        at = robot.at_pressure(float(lower))
        r = ia.solve_pose(at, TARGET, ARTICLE_LOAD_N)
        need = min([r.min_pressure_kPa] + [x.min_pressure_kPa for x in r.alternatives])
        assert need > lower, (lower, need)  # no lower pressure covers itself
    at = robot.at_pressure(p)
    assert ia.solve_pose(at, TARGET, ARTICLE_LOAD_N).min_pressure_kPa <= p + 1e-6


def test_a_path_on_a_dipping_table_solves_by_both_methods():
    robot = _dip_robot()
    path = np.linspace(TARGET, [0.7, 0.45, 0.5], 5)
    a = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N)
    b = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N, method="nlp")
    assert a.ok and b.ok, (a.message, b.message)  # both were not_converged
    assert abs(a.min_pressure_kPa - b.min_pressure_kPa) <= 1e-6
    pose = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N).min_pressure_kPa
    assert pose <= a.min_pressure_kPa + 1e-9  # sample 0 alone needs no more than the path
    again = ia.solve_trajectory(robot.at_pressure(a.min_pressure_kPa), path, ARTICLE_LOAD_N)
    assert again.min_pressure_kPa == pytest.approx(a.min_pressure_kPa, abs=1e-6)


def test_an_operating_pressure_below_the_minimum_is_raised_and_said():
    robot = dataclasses.replace(tabled(TABLE3_K), operating_pressure_kPa=30.0)
    r = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    assert r.ok and r.min_pressure_kPa > 30.0
    assert r.operating_pressure_kPa == r.pressure_kPa == r.min_pressure_kPa
    assert "operating_pressure_kPa 30 is below the minimum pressure" in r.message
    t = ia.solve_trajectory(robot, np.linspace([0.75, 0.3, 0.45], TARGET, 5), ARTICLE_LOAD_N)
    assert t.ok and t.operating_pressure_kPa == t.min_pressure_kPa > 30.0
    assert "operating_pressure_kPa 30 is below the minimum pressure" in t.message
    fine = dataclasses.replace(robot, operating_pressure_kPa=50.0)
    assert "below the minimum" not in ia.solve_pose(fine, TARGET, ARTICLE_LOAD_N).message


@pytest.mark.parametrize("op, holds", [(38.0, True), (37.0, False)])
def test_the_answer_at_the_operating_pressure_holds_there_or_is_not_given(op, holds):
    """On the dipping table the requirement is not monotone in k: a branch covered at p_min
    need not be at p_op. At 38 kPa another branch holds (the lowest at k(38) needs 35.88 kPa);
    at 37 none does (the lowest needs 37.03 kPa), so the angles are p_min's, and the
    message says so. Before, both were `solved` with a link over M_w(p_op)."""
    robot = dataclasses.replace(_dip_robot(), operating_pressure_kPa=op)
    path = np.linspace(TARGET, [0.7, 0.45, 0.5], 5)
    for r in (ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N),
              ia.solve_trajectory(robot, path, ARTICLE_LOAD_N)):
        assert r.ok and r.verification.ok, r.message
        assert r.pressure_kPa == r.operating_pressure_kPa == (op if holds else r.min_pressure_kPa)
        mw = statics.wrinkling_moments(robot.at_pressure(r.pressure_kPa), r.pressure_kPa)
        moments = np.atleast_2d(r.link_moments_Nm)
        assert np.all(moments <= mw + 1e-9)
        assert ("no " in r.message and "keeps the links within M_w" in r.message) == (not holds)
    # where the minimum pressure's branch holds at p_op, nothing of that is said (a warm
    # re-solve's label 'initial guess' had made every table pose say it did not)
    t3 = dataclasses.replace(tabled(TABLE3_K), operating_pressure_kPa=40.0)
    r = ia.solve_pose(t3, TARGET, ARTICLE_LOAD_N)
    assert r.ok and r.branch == "shoulder front, elbow up" and "does not hold" not in r.message
    assert r.pressure_kPa == 40.0 and r.verification.ok


def test_a_table_robots_minimum_below_the_range_is_not_clipped():
    """A light load needs 7.54 kPa, below the range's 10: the constant k and a table of equal
    rows said so, but a table whose rows differ by 0.01 Nm/rad said 10.0 for every branch."""
    load = [0.0, 2.0, -3.0]
    const = ia.solve_pose(ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=120.0),) * 2), TARGET,
                          load)
    near = tabled([120.0 + 0.01 * i for i in range(6)])
    r = ia.solve_pose(near, TARGET, load)
    assert const.ok and r.ok and const.min_pressure_kPa < 10.0
    assert r.min_pressure_kPa == pytest.approx(const.min_pressure_kPa, rel=1e-6)
    assert r.pressure_kPa == 10.0 and r.branch == const.branch  # the angles: within the range
    np.testing.assert_allclose(sorted(a.min_pressure_kPa for a in r.alternatives),
                               sorted(a.min_pressure_kPa for a in const.alternatives), rtol=1e-6)
    assert r.min_pressure_verification.ok and r.verification.ok


def test_a_table_paths_minimum_below_the_range_verifies_at_the_ranges_end():
    """A light load on Table 3's springs needs 8.55 kPa over the path, below the range's 10:
    the minimum pressure's angles are checked at k(10 kPa) and 10 kPa, as a pose's (they had
    been checked at 8.55 kPa itself, outside the range: every sample failed)."""
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 21)
    r = ia.solve_trajectory(tabled(TABLE3_K), path, [0.0, 2.0, -3.0])
    assert r.ok and r.min_pressure_kPa < 10.0
    assert r.min_pressure_kPa == pytest.approx(8.551, abs=1e-3)
    assert r.min_pressure_verification.ok and r.verification.ok


def test_a_table_too_soft_at_the_ranges_low_end_is_solved_where_it_holds():
    """k rising from 12 Nm/rad at 10 kPa to 250 at 60: at k(10) every equilibrium on the
    target is unstable, and the job had said so (unstable_equilibrium) for the whole robot. The
    search now runs at the first table pressure where it finds an answer, and the coupling
    looks below it too: the pose needs 37.32 kPa at its own k (the constant-k arm at k(37.32)
    needs the same), and a path over the same springs is solved as well."""
    t = StiffnessTable((10.0, 20.0, 30.0, 40.0, 60.0), (12.0, 60.0, 120.0, 180.0, 250.0), None)
    rising = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2)
    load = [0.0, 10.0, -15.0]
    low = ia.solve_pose(rising.at_pressure(10.0), TARGET, load)
    assert low.status == "unstable_equilibrium"
    r = ia.solve_pose(rising, TARGET, load)
    assert r.ok, r.message
    assert r.min_pressure_kPa == pytest.approx(37.32, abs=0.01)
    const = ia.solve_pose(rising.at_pressure(r.min_pressure_kPa), TARGET, load)
    assert const.ok and const.min_pressure_kPa == pytest.approx(r.min_pressure_kPa, rel=1e-6)
    assert r.min_pressure_verification.ok and r.verification.ok
    path = ia.solve_trajectory(rising, np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 11), load)
    assert path.ok, path.message
    assert path.min_pressure_verification.ok


def test_a_minimum_pressure_set_by_stability_is_the_lowest_stable_one_and_says_so():
    """The same rising table on tubes of 0.1 m radius: the links need only 6-7 kPa, but below
    10.5475 kPa the springs are too soft for a stable equilibrium on the target. The minimum is
    that stability edge, followed down from the first pressure the search holds at (the
    constant-k arm is unstable 0.01 kPa below it and solved 0.01 above), and the message says
    that stability sets it; the path's likewise (11.4746 kPa), its p_min the coupling's, not
    its links' 6.39 kPa (which had been reported, then failed at the operating pressure)."""
    t = StiffnessTable((10.0, 20.0, 30.0, 40.0, 60.0), (12.0, 60.0, 120.0, 180.0, 250.0), None)
    rising = ia.Robot(links=(ia.Link(stiffness_table=t, radius_m=0.1),) * 2)
    load = [0.0, 10.0, -15.0]
    r = ia.solve_pose(rising, TARGET, load)
    assert r.ok and r.min_pressure_kPa == pytest.approx(10.5475, abs=1e-3), r.message
    assert "set by stability" in r.message and r.min_pressure_verification.ok
    for dp, status in ((-0.01, "unstable_equilibrium"), (0.01, "solved")):
        assert ia.solve_pose(rising.at_pressure(r.min_pressure_kPa + dp), TARGET,
                             load).status == status
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 11)
    p = ia.solve_trajectory(rising, path, load)
    assert p.ok and p.min_pressure_kPa == pytest.approx(11.4746, abs=1e-3), p.message
    assert "set by stability" in p.message and p.min_pressure_verification.ok
    below = ia.solve_trajectory(rising.at_pressure(p.min_pressure_kPa - 0.01), path, load)
    assert below.status == "unstable_equilibrium"


@pytest.mark.parametrize("method", ["auto", "nlp"])
def test_a_table_path_couples_every_branch_and_the_lowest_wins(method):
    """k rising 25 -> 250 Nm/rad over the range: the cheapest path at k(10) (elbow down) is
    not the cheapest at its own k. The path is coupled from each branch at sample 0 and needs
    what its worst sample's table pose needs (42.36 kPa; it had reported 42.82, the one branch
    it coupled, and auto and nlp had disagreed); the constant-k arm at k(p_min) needs the
    same."""
    t = StiffnessTable((10.0, 20.0, 30.0, 40.0, 50.0, 60.0),
                       (25.0, 40.0, 60.0, 100.0, 150.0, 250.0), None)
    rising = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2)
    # 51 samples: at k(10) the winning branch's path jumps 167 deg between two samples, so it
    # is found at the table's pressures above and coupled from there (11 samples do not jump)
    path, load = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 51), [0.0, 10.0, -15.0]
    r = ia.solve_trajectory(rising, path, load, method=method)
    assert r.ok, r.message
    worst = max(ia.solve_pose(rising, x, load).min_pressure_kPa for x in path[[0, -1]])
    assert r.min_pressure_kPa == pytest.approx(worst, abs=1e-3)
    assert r.min_pressure_kPa == pytest.approx(42.364, abs=1e-3)
    const = ia.solve_trajectory(rising.at_pressure(r.min_pressure_kPa), path, load)
    assert const.ok and const.min_pressure_kPa == pytest.approx(r.min_pressure_kPa, rel=1e-6)


def test_a_table_whose_low_k_leaves_the_motor_limits_is_solved_where_it_holds():
    """k rising 40 -> 250 Nm/rad: at k(10) every equilibrium on the target needs motor angles
    outside the limits, and the job had said joint_limits for the whole robot. The search runs
    at the table's pressures above, as for an unstable arm: the pose needs 37.28 kPa at its own
    k (the constant-k arm there needs the same), and a path ending there is solved too."""
    t = StiffnessTable((10.0, 60.0), (40.0, 250.0), None)
    lim = np.radians([[-90, 90], [-90, 80], [-150, 0]])
    robot = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2, motor_limits_rad=lim)
    load = [0.0, 10.0, -15.0]
    assert ia.solve_pose(robot.at_pressure(10.0), TARGET, load).status == "joint_limits"
    r = ia.solve_pose(robot, TARGET, load)
    assert r.ok and r.min_pressure_kPa == pytest.approx(37.28, abs=0.01), r.message
    const = ia.solve_pose(robot.at_pressure(r.min_pressure_kPa), TARGET, load)
    assert const.ok and const.min_pressure_kPa == pytest.approx(r.min_pressure_kPa, rel=1e-6)
    p = ia.solve_trajectory(robot, np.linspace([0.75, 0.3, 0.45], TARGET, 6), load)
    assert p.ok and p.min_pressure_kPa == pytest.approx(37.28, abs=0.01), p.message


def test_a_table_branch_that_leaves_the_motor_limits_below_a_pressure_starts_there():
    """The same rising table with the shoulder limited to 74.3 deg: the branch holds its links
    from 37.31 kPa on, but below 38.90 kPa its softer springs bend the shoulder past its limit.
    The pose's coupling stops where the branch leaves the limits (it had followed it down to
    37.28 kPa, outside them, and said joint_limits), as the path's does, and says why."""
    t = StiffnessTable((10.0, 60.0), (40.0, 250.0), None)
    lim = np.radians([[-90, 90], [-90, 74.3], [-150, 0]])
    robot = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2, motor_limits_rad=lim)
    load = [0.0, 10.0, -15.0]
    r = ia.solve_pose(robot, TARGET, load)
    assert r.ok and r.min_pressure_kPa == pytest.approx(38.9018, abs=1e-3), r.message
    assert "set by stability or the motor limits" in r.message
    assert ia.solve_pose(robot.at_pressure(r.min_pressure_kPa - 0.05), TARGET,
                         load).status == "joint_limits"
    assert ia.solve_pose(robot.at_pressure(r.min_pressure_kPa + 0.05), TARGET, load).ok
    p = ia.solve_trajectory(robot, np.linspace([0.75, 0.3, 0.45], TARGET, 6), load)
    assert p.ok and p.min_pressure_kPa == pytest.approx(r.min_pressure_kPa, abs=1e-6)


def test_table_retries_and_the_limits_coupling_keep_what_holds():
    """Three cases of the coupling with motor limits. A branch that leaves the yaw's limit
    between two scan pressures above its minimum is coupled without the limits and its
    answer checked (it had been not_converged, "no branch found a pressure"); a yaw window
    that k(30) meets and k(10) and k(60) miss is found by the scan in increasing order (the
    stiffest-first retry had given up at k(60)); limits that never bind leave the note's
    "set by stability" alone."""
    t = StiffnessTable((10.0, 60.0), (40.0, 250.0), None)
    load = [0.0, 10.0, -15.0]

    def arm(table, yaw, **kw):
        return ia.Robot(links=(ia.Link(stiffness_table=table),) * 2,
                        motor_limits_deg=[yaw, [-90, 90], [-150, 0]], **kw)

    edge = ia.solve_pose(arm(t, [-90, 26.36], operating_pressure_kPa=37.5), TARGET, load)
    assert edge.ok and edge.min_pressure_kPa == pytest.approx(37.2764, abs=1e-3), edge.message
    t3 = StiffnessTable((10.0, 30.0, 60.0), (40.0, 124.0, 250.0), None)
    window = ia.solve_pose(arm(t3, [25, 27]), TARGET, load)
    assert window.ok and window.min_pressure_kPa == pytest.approx(37.276, abs=1e-3), \
        window.message
    wide = StiffnessTable((10.0, 20.0, 30.0, 40.0, 60.0), (12.0, 60.0, 120.0, 180.0, 250.0),
                          None)
    r = ia.solve_pose(ia.Robot(links=(ia.Link(stiffness_table=wide, radius_m=0.1),) * 2,
                               motor_limits_deg=[[-359, 359]] * 3), TARGET, load)
    assert r.ok and "(set by stability: below" in r.message and "motor limits" not in r.message


def test_a_table_minimum_holds_on_its_own_branch_within_the_limits():
    """With the elbow held above -70 deg the elbow-up branch leaves the limits before its
    links are covered; coupled without them it needs 37.28 kPa, but there it is outside them
    and the re-solve slips to elbow down: that branch's own minimum, 37.82 kPa, is the answer
    (it had been reported as 37.28 with elbow-down angles whose links wrinkle there), and the
    branch that does not hold is not listed."""
    t = StiffnessTable((10.0, 60.0), (40.0, 250.0), None)
    robot = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2,
                     motor_limits_deg=[[-90, 90], [-90, 90], [-70, 90]])
    load = [0.0, 10.0, -15.0]
    r = ia.solve_pose(robot, TARGET, load)
    assert r.ok and r.branch == "shoulder front, elbow down", r.message
    assert r.min_pressure_kPa == pytest.approx(37.8154, abs=1e-3)
    assert r.min_pressure_verification.ok and r.alternatives == ()
    const = ia.solve_pose(robot.at_pressure(r.min_pressure_kPa), TARGET, load)
    assert const.min_pressure_kPa == pytest.approx(r.min_pressure_kPa, rel=1e-6)


def test_the_note_names_the_limits_when_this_branch_leaves_them_below():
    """The branch that sets the minimum is stable 0.01 kPa below it but outside the yaw limit
    there: the limits set it, though another branch solves the task at that pressure (the
    note had said stability, from the task's status there)."""
    t = StiffnessTable((10.0, 60.0), (40.0, 250.0), None)
    target, load = [0.5, 0.5, 0.6], [-5.0, 0.0, -15.0]
    at21 = ia.solve_pose(ia.Robot(links=(ia.Link(stiffness_table=t),) * 2).at_pressure(21.0),
                         target, load)
    assert at21.branch == "shoulder front, elbow down"
    yaw = float(np.degrees(at21.motor_angles_rad[0]))
    robot = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2,
                     motor_limits_deg=[[yaw - 0.001, 90], [-180, 180], [-150, 150]])
    r = ia.solve_pose(robot, target, load)
    assert r.ok and "set by stability or the motor limits" in r.message, r.message


def test_a_table_has_at_most_200_rows_and_reads_them_as_arrays_once():
    """Every coupling pressure asks k_at: the rows were turned into arrays (and compared for a
    constant table) at each call, O(rows) each; a 10,000-row table took 3.5 min for one pose.
    The rows are now bounded (each is a point of the minimum pressure's scan)."""
    from inflarm_opt.core.errors import TaskError
    from inflarm_opt.model.stiffness import MAX_TABLE_ROWS, StiffnessTable

    p = tuple(10.0 + 0.25 * i for i in range(MAX_TABLE_ROWS))
    t = StiffnessTable(p, tuple(100.0 + i for i in range(len(p))))
    assert t.k_at(10.125).tolist() == [100.5, 100.5] and not t.constant
    assert t._k is t._k and t._p.shape == (MAX_TABLE_ROWS,)  # built once, kept
    with pytest.raises(TaskError, match="has 201 rows, at most 200"):
        StiffnessTable(p + (70.0,), tuple(100.0 + i for i in range(len(p) + 1)))
    flat = StiffnessTable((10.0, 20.0), (150.0, 150.0))
    assert flat.constant and flat.k_at(15.0).tolist() == [150.0, 150.0]
