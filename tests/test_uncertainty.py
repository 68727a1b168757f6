"""Stiffness uncertainty (issue 16, items 2 and 3): the worst case over the box against Monte
Carlo, the linearized spread against the sample's, the robust pressure, robust compensation."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.model import statics
from inflarm_opt.model.stiffness import StiffnessTable, StiffnessUncertainty
from inflarm_opt.uncertainty.analysis import _equilibria, _robot_with_k, sensitivity

from .reference import ARTICLE_LOAD_N

pytestmark = pytest.mark.tier3

TARGET = np.array([0.7, 0.4, 0.5])
#: Table 3's spread of the per-pressure k, Nm/rad.
TABLE3_RANGE = (155.89, 187.30)
DRAWS = 1000


def _answer(spec, **kw):
    robot = ia.Robot(stiffness_uncertainty=spec, **kw)
    r = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    assert r.ok and r.uncertainty is not None
    return robot, r


def _errors(robot, r, K, target=TARGET):
    """EE deviations (M, 3) from the target with r's motor angles at each stiffness row."""
    st = robot.structure
    QK, ok = _equilibria(robot, K, r.motor_angles_rad, ARTICLE_LOAD_N, r.spring_angles_rad)
    Q = st.assemble(np.tile(r.motor_angles_rad, (len(K), 1)), QK)
    assert ok.all() and np.all(np.isfinite(QK))
    return statics.ee_position(robot, Q) - target


def test_no_draw_in_the_box_exceeds_the_worst_case_and_the_bound_is_reached():
    robot, r = _answer(StiffnessUncertainty(range_Nm_per_rad=TABLE3_RANGE))
    u = r.uncertainty
    K = np.random.default_rng(16).uniform(*TABLE3_RANGE, (DRAWS, 4))
    e = np.linalg.norm(_errors(robot, r, K), axis=1)
    assert e.max() <= u.worst_case_error_m + 1e-12
    assert max(e.max(), u.vertex_error_m) >= 0.99 * u.worst_case_error_m
    assert 5e-3 < u.worst_case_error_m < 2e-2  # the 8-11 mm scale
    # the worst point is an equilibrium at its own k, off the target by the bound
    rob = _robot_with_k(robot, u.worst_case_k_Nm_per_rad)
    assert np.all(u.worst_case_k_Nm_per_rad >= u.k_low_Nm_per_rad - 1e-9)
    sim = ia.simulate(rob, r.motor_angles_rad, ARTICLE_LOAD_N)
    assert np.linalg.norm(sim.ee_position_m - TARGET) == pytest.approx(u.worst_case_error_m,
                                                                     rel=1e-6)


@pytest.mark.parametrize("sigma", [1.48, 3.37, 6.22])  # Table 3's sigma_k
def test_the_linearized_spread_is_the_samples(sigma):
    robot, r = _answer(StiffnessUncertainty(sigma_Nm_per_rad=sigma))
    K = 172.71 + sigma * np.random.default_rng(int(sigma * 100)).standard_normal((DRAWS, 4))
    dx = _errors(robot, r, K)
    rms = float(np.sqrt(np.mean(np.sum(dx**2, axis=1))))
    assert r.uncertainty.sigma_error_m == pytest.approx(rms, rel=0.10)
    np.testing.assert_allclose(r.uncertainty.covariance_m2, np.cov(dx.T), atol=0.25 * rms**2)


def test_the_sensitivity_is_the_equilibriums_finite_difference():
    robot, r = _answer(StiffnessUncertainty(sigma_Nm_per_rad=3.0))
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    S = sensitivity(robot, q, ARTICLE_LOAD_N)
    h, k0 = 1e-3, robot.params.k
    for j in range(4):
        d = np.zeros(4)
        d[j] = h
        fd = (_errors(robot, r, [k0 + d]) - _errors(robot, r, [k0 - d]))[0] / (2 * h)
        np.testing.assert_allclose(S[:, j], fd, atol=1e-9)


def test_the_robust_pressure_is_the_largest_over_the_box():
    robot, r = _answer(StiffnessUncertainty(range_Nm_per_rad=TABLE3_RANGE))
    u = r.uncertainty
    assert u.nominal_min_pressure_kPa == pytest.approx(r.min_pressure_kPa, rel=1e-9)
    K = np.random.default_rng(3).uniform(*TABLE3_RANGE, (300, 4))
    st = robot.structure
    QK, ok = _equilibria(robot, K, r.motor_angles_rad, ARTICLE_LOAD_N, r.spring_angles_rad)
    assert ok.all()
    for k, qk in zip(K, QK):
        rob = _robot_with_k(robot, k)
        m = statics.link_moments(rob, st.assemble(r.motor_angles_rad, qk))
        assert statics.required_pressure_kPa(rob, m) <= u.robust_min_pressure_kPa + 1e-9
    assert u.robust_min_pressure_kPa > u.nominal_min_pressure_kPa


def test_robust_compensation_lowers_the_worst_case():
    robot = ia.Robot(stiffness_uncertainty=StiffnessUncertainty(range_Nm_per_rad=TABLE3_RANGE))
    r = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N, robust=True)
    rc = r.robust
    assert rc.worst_case_error_m < rc.nominal_worst_case_error_m - 5e-4
    assert rc.nominal_worst_case_error_m == r.uncertainty.worst_case_error_m
    assert rc.nominal_k_ee_error_m > 0  # the price: off the target at the nominal k
    K = np.random.default_rng(8).uniform(*TABLE3_RANGE, (DRAWS, 4))
    robust_answer = dataclasses.replace(r, motor_angles_rad=rc.motor_angles_rad,
                                        spring_angles_rad=rc.spring_angles_rad)
    assert np.linalg.norm(_errors(robot, robust_answer, K), axis=1).max() <= \
        rc.worst_case_error_m + 1e-9
    with pytest.raises(ia.TaskError):
        ia.solve_pose(ia.Robot(), TARGET, ARTICLE_LOAD_N, robust=True)


def test_sigma_from_the_table_is_read_at_the_pressure():
    t = StiffnessTable((10.0, 60.0), (172.71, 172.71), (2.0, 6.0))
    robot = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2,
                     stiffness_uncertainty=StiffnessUncertainty(from_table=True))
    r = ia.solve_pose(robot, TARGET, ARTICLE_LOAD_N)
    p = r.pressure_kPa
    np.testing.assert_allclose(r.uncertainty.sigma_Nm_per_rad, 2.0 + 4.0 * (p - 10) / 50)


def test_the_robot_block_and_the_json_carry_the_spread(tmp_path):
    task = tmp_path / "t.yaml"
    doc = {"robot": {"stiffness_uncertainty": {"range_Nm_per_rad": list(TABLE3_RANGE)}},
           "task": {"kind": "pose", "target_m": TARGET.tolist(),
                    "load_N": list(ARTICLE_LOAD_N), "robust": True}}
    task.write_text(json.dumps(doc))
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task), "--json",
                          "-"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["uncertainty"]["worst_case_error_m"] > d["robust"]["worst_case_error_m"] > 0
    for block, key in [({"sigma_Nm_per_rad": -1}, "sigma_Nm_per_rad"),
                       ({"range_Nm_per_rad": [180, 150]}, "range_Nm_per_rad"),
                       ({"sigma_Nm_per_rad": 2, "range_Nm_per_rad": [150, 180]},
                        "stiffness_uncertainty"),
                       ({"from_table": True}, "from_table"),
                       # k - 3 sigma <= 0: was accepted, then ended the solve naming
                       # stiffness_Nm_per_rad (the NLP's k a hair below the 1e-3 clip)
                       ({"sigma_Nm_per_rad": 60}, "stiffness_uncertainty.sigma_Nm_per_rad: k - 3"
                                                  " sigma must stay above 0")]:
        doc["robot"]["stiffness_uncertainty"] = block
        task.write_text(json.dumps(doc))
        out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task)],
                             capture_output=True, text=True)
        assert out.returncode == 2 and key in out.stderr, (block, out.stderr)
    del doc["robot"]
    task.write_text(json.dumps(doc))
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "task.robust" in out.stderr


def test_a_path_reports_the_spread_per_sample(tmp_path):
    robot = ia.Robot(stiffness_uncertainty=StiffnessUncertainty(range_Nm_per_rad=TABLE3_RANGE))
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 15)
    r = ia.solve_trajectory(robot, path, ARTICLE_LOAD_N)
    u = r.uncertainty
    assert r.ok and u.vertex_error_m.shape == (15,) and u.sigma_error_m.shape == (15,)
    i = 7  # one sample against draws in the box and against the pose analysis
    one = ia.solve_pose(robot, path[i], ARTICLE_LOAD_N)
    pose = dataclasses.replace(one, motor_angles_rad=r.motor_angles_rad[i],
                               spring_angles_rad=r.spring_angles_rad[i])
    K = np.random.default_rng(1).uniform(*TABLE3_RANGE, (300, 4))
    e = np.linalg.norm(_errors(robot, pose, K, path[i]), axis=1)
    assert e.max() <= u.vertex_error_m[i] + 1e-6
    assert u.worst_case_error_m >= u.vertex_error_m.max()
    assert u.robust_min_pressure_kPa >= r.min_pressure_kPa
    d = r.to_dict()["uncertainty"]
    assert len(d["sigma_error_m"]) == 15


def test_the_estimates_std_gains_the_stiffness_term():
    from inflarm_opt.estimation.solve import NoiseModel

    spread = ia.Robot(stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=5.0))
    qm, f = np.array([0.4, 1.0, -1.1]), np.array([1.0, 8.0, -12.0])
    tau = ia.simulate(ia.Robot(), qm, f).motor_torques_Nm
    alone = ia.estimate(spread, qm, tau, 40.0).load_std_N
    noise = ia.estimate(ia.Robot(), qm, tau, 40.0, noise=NoiseModel(0.01)).load_std_N
    both = ia.estimate(spread, qm, tau, 40.0, noise=NoiseModel(0.01)).load_std_N
    np.testing.assert_allclose(both, np.hypot(alone, noise), rtol=1e-12)
    rng = np.random.default_rng(11)
    draws = [ia.estimate(_robot_with_k(ia.Robot(), 172.71 + 5.0 * rng.standard_normal(4)), qm,
                         tau, 40.0).load_N for _ in range(400)]
    np.testing.assert_allclose(alone, np.std(draws, axis=0), rtol=0.10)


def test_vertices_without_an_admissible_equilibrium_are_left_out_and_counted():
    """Soft springs (36 / 40 Nm/rad, sigma 5.3): at 2 of the 16 vertices neither Newton from
    the answer nor the continuation in k finds a converged, stable root within +-90 deg. They
    are counted and left out; before, a diverged root there (a spring at -612 deg, residual
    2e2 Nm) gave a worst case of 1102 mm and a robust pressure of 541 kPa. The worst case that
    remains is a real equilibrium at its k (forward statics lands on it, stable), and the pose
    and a path ending there report the same numbers."""
    links = (ia.Link(stiffness_Nm_per_rad=36.15465798040343),
             ia.Link(stiffness_Nm_per_rad=39.758430855932545))
    robot = ia.Robot(links=links, pressure_range_kPa=(5.0, 100.0),
                     stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=5.277191251960544))
    target = np.array([-0.38487920209985316, 0.6152725594329377, -0.7149479213397696])
    load = np.array([-0.05953790641165136, -10.718069357592075, 13.932943421495555])
    r = ia.solve_pose(robot, target, load)
    assert r.ok
    u = r.uncertainty
    assert u.unverified_vertices == 2
    assert np.isnan(u.vertex_ee_m).any(axis=1).sum() == 2
    assert u.worst_case_error_m == pytest.approx(0.85981, abs=1e-4)
    assert u.robust_min_pressure_kPa == pytest.approx(42.57, abs=0.01)
    sim = ia.simulate(_robot_with_k(robot, u.worst_case_k_Nm_per_rad), r.motor_angles_rad, load,
                      r.spring_angles_rad)
    if not sim.ok:  # the continuation's root: walk k there from the nominal
        qk = r.spring_angles_rad
        k0 = np.asarray(robot.params.k, float)
        for s in (0.25, 0.5, 0.75, 1.0):
            sim = ia.simulate(_robot_with_k(robot, k0 + s * (u.worst_case_k_Nm_per_rad - k0)),
                              r.motor_angles_rad, load, qk)
            qk = sim.spring_angles_rad
    assert sim.ok
    np.testing.assert_allclose(sim.ee_position_m, u.worst_case_ee_m, atol=1e-9)
    assert np.linalg.norm(sim.ee_position_m - target) == pytest.approx(u.worst_case_error_m,
                                                                       abs=1e-9)
    path = np.linspace(target + [0.0, 0.05, 0.05], target, 3)
    t = ia.solve_trajectory(robot, path, load)
    assert t.ok and t.uncertainty.unverified_vertices >= 1
    assert np.all(np.isfinite(t.uncertainty.vertex_error_m))
    assert t.uncertainty.worst_case_error_m < 1.0  # the diverged root's 1.10 m is gone
    assert t.uncertainty.robust_min_pressure_kPa < robot.pressure_range_kPa[1]


def test_the_spread_must_stay_above_zero_stiffness_only_where_it_is_used():
    """k - 3 sigma is checked over the pressure range: a table row outside it (5 kPa, k = 10)
    does not count; a beam link gets the beam's own refusal first."""
    t = StiffnessTable((5.0, 30.0, 60.0), (10.0, 170.0, 200.0), None)
    ok = ia.Robot(links=(ia.Link(stiffness_table=t),) * 2, pressure_range_kPa=(20.0, 60.0),
                  stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=5.0))
    assert ok.stiffness_uncertainty.sigma_Nm_per_rad == 5.0  # k(20 kPa) = 106 > 15
    from inflarm_opt.core.errors import TaskError

    with pytest.raises(TaskError, match="at 10 kPa"):  # the range's end, k(10) = 42 < 45
        ia.Robot(links=(ia.Link(stiffness_table=t),) * 2, pressure_range_kPa=(10.0, 60.0),
                 stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=15.0))
    with pytest.raises(TaskError, match="sigmas_Nm_per_rad"):
        ia.Robot(stiffness_uncertainty=StiffnessUncertainty(
            sigmas_Nm_per_rad=(1.0, 1.0, 1.0, 60.0)))
    with pytest.raises(TaskError, match="link_model: article"):
        ia.Robot(links=(ia.Link(link_model=ia.BeamLinkModel(hinges=3)),) * 2,
                 stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=60.0))


def test_a_pose_analysis_without_an_admissible_vertex_reports_nan_not_a_crash():
    from inflarm_opt.uncertainty.analysis import analyze_pose
    from inflarm_opt.uncertainty.robust import robust_compensation

    soft = (ia.Link(stiffness_Nm_per_rad=5.5), ia.Link(stiffness_Nm_per_rad=5.5))
    robot = ia.Robot(links=soft,
                     stiffness_uncertainty=StiffnessUncertainty(range_Nm_per_rad=(5.0, 6.0)))
    args = ([0.0, 0.3, -0.3], np.zeros(4), TARGET, [0.0, 0.0, -200.0], 60.0)
    u = analyze_pose(robot, *args)
    assert u.unverified_vertices == 16 and np.isnan(u.worst_case_error_m)
    assert np.all(np.isnan(u.worst_case_ee_m))
    rc = robust_compensation(robot, *args)
    assert rc.scenarios == 0 and "no vertex" in rc.solver_status


def test_a_shared_loads_std_gains_the_stiffness_term_which_does_not_average_out():
    """One k for every reading: its share of the shared load's deviation stays as the readings
    grow in number (the noise's falls as 1/sqrt(n)). Against 200 draws of the springs' k."""
    spread = ia.Robot(stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=5.0))
    qms = np.array([[0.4, 1.0, -1.1], [0.2, 0.8, -0.9], [0.6, 1.1, -1.3], [0.3, 0.9, -0.7]])
    f = np.array([1.0, 8.0, -12.0])
    taus = np.array([ia.simulate(ia.Robot(), q, f).motor_torques_Nm for q in qms])
    r = ia.estimate_shared_load(spread, qms, taus, 40.0, torque_sigma_Nm=1e-3)
    assert r.ok, r.message
    plain = ia.estimate_shared_load(ia.Robot(), qms, taus, 40.0, torque_sigma_Nm=1e-3)
    assert plain.ok and np.all(plain.load_std_N < r.load_std_N / 3)
    rng = np.random.default_rng(12)
    draws = [ia.estimate_shared_load(
        _robot_with_k(ia.Robot(), 172.71 + 5.0 * rng.standard_normal(4)), qms, taus, 40.0,
        torque_sigma_Nm=1e-3).load_N for _ in range(200)]
    spread_part = np.sqrt(r.load_std_N**2 - plain.load_std_N**2)  # the noise's is plain's
    np.testing.assert_allclose(spread_part, np.std(draws, axis=0), rtol=0.12)
    np.testing.assert_allclose(r.estimates.load_std_N[0], r.load_std_N)  # every row carries it


def test_robust_angles_no_better_over_the_box_are_not_reported():
    """Soft springs (38.8 / 22.2 Nm/rad, sigma 4.0): the scenario NLP's optimum holds 15 of
    the 16 vertices at unstable or other-branch equilibria, and its angles measured over the
    whole box are 958.9 mm off at worst against the nominal answer's 449.7 mm: they had been
    reported as the robust compensation. The nominal angles are now kept, and say so."""
    robot = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=38.82065505109954),
                            ia.Link(stiffness_Nm_per_rad=22.238863266158496)),
                     pressure_range_kPa=(5.0, 100.0),
                     stiffness_uncertainty=StiffnessUncertainty(sigma_Nm_per_rad=4.021662369645447))
    target = [-0.6509251463216287, 0.437227797232846, 0.2984269503001488]
    load = [14.344312189101325, -5.745570067887912, 1.4465259830432422]
    r = ia.solve_pose(robot, target, load, robust=True)
    rc = r.robust
    assert r.ok and rc.kept_nominal and "nominal angles are kept" in rc.solver_status
    # (and the NLP's angles lose a vertex the nominal answer holds: no fair comparison)
    assert "1 vertex the nominal answer holds has no admissible equilibrium" in rc.solver_status
    np.testing.assert_array_equal(rc.motor_angles_rad, r.motor_angles_rad)
    assert rc.worst_case_error_m == rc.nominal_worst_case_error_m == \
        r.uncertainty.worst_case_error_m
    assert rc.worst_case_error_m == pytest.approx(0.44973, abs=1e-5)
    assert rc.nominal_k_ee_error_m == 0.0
    assert rc.to_dict()["kept_nominal"] is True


def test_a_range_that_leaves_out_a_springs_nominal_stiffness_is_bad_input():
    """[20, 30] Nm/rad around springs of 172.71: the box never holds the springs the answer is
    solved for (it had been accepted: a worst case of 533.63 mm beside a 1-sigma of 1.44 mm);
    one end equal to a spring's k is a range that holds it."""
    from inflarm_opt.core.errors import TaskError

    with pytest.raises(TaskError, match="link 1 has k = 172.71") as e:
        ia.Robot(stiffness_uncertainty=StiffnessUncertainty(range_Nm_per_rad=(20.0, 30.0)))
    assert e.value.key == "stiffness_uncertainty.range_Nm_per_rad"
    mixed = (ia.Link(), ia.Link(stiffness_Nm_per_rad=(150.0, 190.0)))
    with pytest.raises(TaskError, match="link 2 has k = 190"):
        ia.Robot(links=mixed, stiffness_uncertainty=StiffnessUncertainty(
            range_Nm_per_rad=(150.0, 180.0)))
    ok = ia.Robot(links=mixed, stiffness_uncertainty=StiffnessUncertainty(
        range_Nm_per_rad=(150.0, 190.0)))
    assert ok.stiffness_uncertainty.range_Nm_per_rad == (150.0, 190.0)


def test_the_spread_leaves_out_vertices_that_pass_through_the_floor():
    """k 60 Nm/rad spread over [40, 90] with a floor at -0.37 m and the target 4 cm above it:
    without the floor the soft vertices put the EE 29 mm below it; with it those vertices are
    not admissible (counted in unverified_vertices), and every vertex that counts, and the
    worst case, keep every point of the arm above the floor."""
    spread = StiffnessUncertainty(range_Nm_per_rad=(40.0, 90.0))
    floor = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=60.0),) * 2,
                     stiffness_uncertainty=spread, floor_z_m=-0.37)
    target, load = [0.8, 0.2, -0.33], [0.0, 0.0, -15.0]
    free = ia.solve_pose(dataclasses.replace(floor, floor_z_m=None), target, load)
    assert np.nanmin(free.uncertainty.vertex_ee_m[:, 2]) < -0.39
    r = ia.solve_pose(floor, target, load)
    u = r.uncertainty
    assert r.ok and u.unverified_vertices >= 1
    counted = np.isfinite(u.vertex_ee_m[:, 2])
    assert counted.sum() == 16 - u.unverified_vertices
    assert np.all(u.vertex_ee_m[counted, 2] >= -0.37 - 1e-9)
    assert u.worst_case_ee_m[2] >= -0.37 - 1e-9


def test_a_range_is_judged_at_every_row_of_a_stiffness_table_and_not_in_a_sweep():
    """A table link's k moves with the pressure: the range must hold k at every row (between
    and beyond the rows k(p) stays within them), so the robot a solve makes at any pressure
    keeps its range (a table of 150-200 Nm/rad with a range of 160-165 had been accepted and
    then failed inside the solve); a map's sweep of the stiffness drops the spread (a map has
    no use for it, and the range holds the file's k only)."""
    from inflarm_opt.capability.solve import swept_robot
    from inflarm_opt.core.errors import TaskError

    table = StiffnessTable(pressure_kPa=(10.0, 40.0), k_Nm_per_rad=((150.0, 150.0),
                                                                    (200.0, 200.0)))
    links = (ia.Link(stiffness_table=table), ia.Link(stiffness_table=table))
    with pytest.raises(TaskError, match="has k = 150 Nm/rad at 10 kPa, outside") as e:
        ia.Robot(links=links, stiffness_uncertainty=StiffnessUncertainty(
            range_Nm_per_rad=(160.0, 165.0)))
    assert e.value.key == "stiffness_uncertainty.range_Nm_per_rad"
    wide = ia.Robot(links=links, stiffness_uncertainty=StiffnessUncertainty(
        range_Nm_per_rad=(150.0, 200.0)))
    for p in (5.0, 25.0, 60.0):  # every pressure's robot keeps the range
        assert wide.at_pressure(p).stiffness_uncertainty.range_Nm_per_rad == (150.0, 200.0)
    r = ia.solve_pose(wide, [0.6, 0.3, 0.2], [0.0, 0.0, -15.0])
    assert r.ok and r.uncertainty is not None
    spread = ia.Robot(stiffness_uncertainty=StiffnessUncertainty(range_Nm_per_rad=TABLE3_RANGE))
    assert swept_robot(spread, "spring_stiffness_Nm_per_rad", 60.0).stiffness_uncertainty is None


def test_a_smooth_table_whose_k_sags_under_its_spread_between_rows_is_refused_when_loaded():
    """k 100 / 110 / 300 at 10 / 20 / 30 kPa, sigma_k 33.3 / 36.6 / 1: every row keeps
    k - 3 sigma above zero, but between the first two the smooth k sags under the chord
    (103.875 at 15 kPa) where sigma (linear) does not (3 sigma = 104.85): every job at 15 kPa
    had failed with an internal key. The robot is now refused when it is made."""
    table = StiffnessTable((10.0, 20.0, 30.0), (100.0, 110.0, 300.0), (33.3, 36.6, 1.0))
    links = (ia.Link(stiffness_table=table),) * 2
    with pytest.raises(ia.TaskError, match="k - 3 sigma must stay above 0") as e:
        ia.Robot(links=links, stiffness_interpolation="smooth",
                 stiffness_uncertainty=StiffnessUncertainty(from_table=True),
                 operating_pressure_kPa=15.0)
    assert "stiffness_table" in e.value.key
    ok = ia.Robot(links=links, stiffness_uncertainty=StiffnessUncertainty(from_table=True),
                  operating_pressure_kPa=15.0)  # linear: k and sigma along their chords
    assert ok.at_pressure(15.0).params.k[0] == pytest.approx(105.0)


@pytest.mark.parametrize("kw, key", [
    ({"sigmas_Nm_per_rad": (-5.0,) * 4}, "sigmas_Nm_per_rad"),
    ({"sigmas_Nm_per_rad": (5.0, 5.0, 5.0, "x")}, "sigmas_Nm_per_rad"),
    ({"sigmas_Nm_per_rad": (float("nan"),) * 4}, "sigmas_Nm_per_rad"),
    ({"sigmas_Nm_per_rad": (5.0, 5.0)}, "sigmas_Nm_per_rad")])
def test_the_api_refuses_per_spring_sigmas_that_make_no_box(kw, key):
    """A negative sigma had inverted the box (IPOPT's RuntimeError), two sigmas for four
    springs had raised a broadcast ValueError, NaN a LinAlgError."""
    with pytest.raises(ia.TaskError) as e:
        dataclasses.replace(ia.Robot(), stiffness_uncertainty=StiffnessUncertainty(**kw))
    assert e.value.key.endswith(key)
    with pytest.raises(ia.TaskError, match="positive number"):
        StiffnessTable((10.0, 20.0), (150.0, True))  # True had been k = 1 Nm/rad


def test_a_table_robots_spread_says_whose_pressures_it_gives(tmp_path, capsys):
    """A table whose k falls from 260 to 30 Nm/rad over 33-35 kPa: the spread's robust 33.70
    kPa is that of the motor angles at the operating pressure (40 kPa, k = 30), below the
    minimum pressure 34.84 kPa of the minimum pressure's own angles; the summary had shown the
    two side by side without saying so."""
    from inflarm_opt.cli import main

    task = tmp_path / "fall.yaml"
    task.write_text("robot:\n  stiffness_table:\n"
                    "    - {pressure_kPa: 10, k_Nm_per_rad: 260}\n"
                    "    - {pressure_kPa: 33, k_Nm_per_rad: 260}\n"
                    "    - {pressure_kPa: 35, k_Nm_per_rad: 30}\n"
                    "    - {pressure_kPa: 60, k_Nm_per_rad: 30}\n"
                    "  stiffness_uncertainty: {sigma_Nm_per_rad: 2}\n"
                    "task: {kind: pose, target_m: [0.7, 0.4, 0.5], load_N: [0, 10, -15]}\n")
    assert main(["solve", str(task)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "robust minimum" in x)
    assert "33.70 kPa (nominal 31.57)" in line
    assert "operating pressure 40 kPa" in line and "34.84 kPa" in line


def test_a_table_row_with_no_spread_is_an_exact_k():
    """sigma_k 0 at a row (noise-free bench data): the spread had been refused in every job
    with an internal key (per-spring sigmas had to be positive); a zero-width box there."""
    table = StiffnessTable((10.0, 40.0), (182.56, 187.30), (3.37, 0.0))
    robot = ia.Robot(links=(ia.Link(stiffness_table=table),) * 2, operating_pressure_kPa=40.0,
                     stiffness_uncertainty=StiffnessUncertainty(from_table=True))
    r = ia.solve_pose(robot, [0.7, 0.4, 0.5], ARTICLE_LOAD_N)
    assert r.ok, r.message
    u = r.uncertainty
    np.testing.assert_allclose(u.k_low_Nm_per_rad, u.k_high_Nm_per_rad)  # sigma 0 at 40 kPa
    assert u.worst_case_error_m == pytest.approx(0.0, abs=1e-9)
