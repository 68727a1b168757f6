"""Links that bend like the beam (issue 18): the n-hinge link model in the robot, in every job.

The arm's model with links of three hinges is checked against eq. 1 in closed form, through the
whole arm's statics; every job runs on such a robot and its answer passes its verification;
the robot block, ``characterize`` and ``compare --link-model`` read and write it.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

import inflarm_opt as ia
from inflarm_opt.characterization.fit import BenchSetup, fit_young_modulus
from inflarm_opt.compare import link_models as lm
from inflarm_opt.core.robot_file import parse_robot, robot_to_dict
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.model.beam import beam_tip_compliances, chain_tip_compliances, relative_errors
from inflarm_opt.model.link import probe_stiffness, young_modulus_from_stiffness
from inflarm_opt.payload.problem import scaled_minors

from .reference import PAPER_CHARACTERIZATION_FILE, PAPER_POSE_FILE, PROBLEMS

pytestmark = pytest.mark.tier3

#: The issue's bound on the tip responses against eq. 1 (the fit is exact to rounding).
RTOL_BEAM = 0.01
#: The whole arm's EE deflection under a small tip load against the two-beam closed form:
#: the load is small enough (0.2 N) that the geometric nonlinearity is below 1e-4.
RTOL_ARM = 1e-3
#: Every verified answer's position error and equilibrium residual (the jobs' own checks).
ATOL_POSITION_M, ATOL_EQUILIBRIUM_NM = 1e-9, 1e-8

E_MPA, NU = 136.0, 0.3
BEAM3 = ia.BeamLinkModel(hinges=3, young_modulus_MPa=E_MPA, poisson_ratio=NU)


def beam_robot(hinges=3, **kw) -> ia.Robot:
    model = ia.BeamLinkModel(hinges=hinges, young_modulus_MPa=E_MPA, poisson_ratio=NU)
    return ia.Robot(links=(ia.Link(link_model=model), ia.Link(link_model=model)), **kw)


# --- the model ------------------------------------------------------------------------------

@pytest.mark.tier1
@pytest.mark.parametrize("hinges", [1, 2, 3, 5])
def test_a_beam_robot_has_3_plus_4n_joints_with_its_hinges_in_the_parameters(hinges):
    r = beam_robot(hinges)
    st = r.structure
    assert st.hinges_per_link == (hinges, hinges)
    assert st.n_joints == 3 + 4 * hinges and len(st.spring_names) == 4 * hinges
    x, k = r.links[0].hinges_at(r.beam_pressure_kPa)
    np.testing.assert_array_equal(r.params.hinge, np.r_[x, x])
    np.testing.assert_array_equal(r.params.k, np.r_[k, k])
    assert np.all(np.diff(x) > 0) and 0 < x[0] and x[-1] < r.links[0].length_m
    assert all(k[2 * i] == k[2 * i + 1] for i in range(hinges))  # the tube: both planes alike
    # the DH table: the link's segments add up to its length
    table = kin.flexible_dh(r)
    assert len(table) == st.n_joints
    assert sum(row.a for row in table) == pytest.approx(2 * r.links[0].length_m, abs=1e-15)


@pytest.mark.tier1
def test_the_article_link_model_is_the_default_and_unchanged(robot):
    assert robot.structure.n_joints == 7 and not robot.beam_links
    explicit = ia.Robot(links=(ia.Link(link_model=None), ia.Link(link_model=None)))
    np.testing.assert_array_equal(explicit.vector, robot.vector)
    assert robot.structure.spring_names == ("link1_out", "link1_in", "link2_out", "link2_in")


@pytest.mark.parametrize("p", [10.0, 35.0, 60.0])
def test_each_links_chain_in_the_robot_matches_eq_1_at_its_pressure(p):
    r = beam_robot(operating_pressure_kPa=p)
    assert r.beam_pressure_kPa == p
    lk = r.links[0]
    b = beam_tip_compliances(lk.length_m, p * 1e3, lk.radius_m, lk.wall_thickness_m,
                             E_MPA * 1e6, NU)
    x, k = r.params.hinge[:3], r.params.k[1:6:2]  # link 1's in-plane springs
    err = relative_errors(chain_tip_compliances(x, k, lk.length_m), b)
    assert max(err.values()) < 1e-12 < RTOL_BEAM + 1  # exact to rounding: well within 1 %


@pytest.mark.tier2
@pytest.mark.parametrize("direction", [(0.0, 0.0, -1.0), (0.0, 1.0, 0.0)],
                         ids=["in-plane", "out-of-plane"])
def test_the_whole_arms_tip_deflection_is_two_eq_1_beams_in_series(direction):
    """The straight arm along x under a small tip force: link 2 is a cantilever from the elbow,
    link 1 carries the force and the moment F L2 at its tip (eq. 1's four tip responses)."""
    r = beam_robot()
    F = 0.2
    load = F * np.asarray(direction)
    sim = ia.simulate(r, [0.0, 0.0, 0.0], load)
    assert sim.ok
    q0 = r.structure.assemble([0.0, 0.0, 0.0], np.zeros(r.structure.n_springs))
    ee0 = kin.forward_kinematics(q0, kin.flexible_dh(r))
    np.testing.assert_allclose(ee0, [1.2, 0.0, 0.0], atol=1e-15)
    L1, L2 = (lk.length_m for lk in r.links)
    lk = r.links[0]
    b1 = beam_tip_compliances(L1, r.beam_pressure_kPa * 1e3, lk.radius_m, lk.wall_thickness_m,
                              E_MPA * 1e6, NU)
    b2 = beam_tip_compliances(L2, r.beam_pressure_kPa * 1e3, lk.radius_m, lk.wall_thickness_m,
                              E_MPA * 1e6, NU)
    M = F * L2
    delta1 = F * b1["delta_F"] + M * b1["delta_M"]
    theta1 = F * b1["theta_F"] + M * b1["theta_M"]
    expected = delta1 + theta1 * L2 + F * b2["delta_F"]
    moved = (sim.ee_position_m - ee0) @ np.asarray(direction)
    assert moved == pytest.approx(expected, rel=RTOL_ARM)
    # the links wrinkle at their roots: the moment there is the load's, F (L1 + L2) and F L2
    q = r.structure.assemble([0.0, 0.0, 0.0], sim.spring_angles_rad)
    np.testing.assert_allclose(statics.link_moments(r, q), [F * (L1 + L2), F * L2], rtol=1e-4)
    # the article's one hinge a link is short of it (the issue: by about 40 %)
    art = ia.simulate(ia.Robot(), [0.0, 0.0, 0.0], load)
    assert (art.ee_position_m - ee0) @ np.asarray(direction) < 0.75 * expected


@pytest.mark.tier2
@pytest.mark.parametrize("n", [3, 6, 12])
def test_the_payloads_minors_are_the_determinants_for_any_size(n, rng):
    import casadi as ca

    A = ca.SX.sym("A", n, n)
    f = ca.Function("minors", [A], [scaled_minors(A, 2.0)])
    M = rng.normal(size=(n, n))
    M = M @ M.T + n * np.eye(n)
    expected = [np.linalg.det(M[:i, :i]) / 2.0**i for i in range(1, n + 1)]
    np.testing.assert_allclose(f(M).full().ravel(), expected, rtol=1e-10)


# --- every job on a three-hinge robot ---------------------------------------------------------

TARGET, LOAD = np.array([0.7, 0.4, 0.5]), np.array([0.0, 10.0, -15.0])


def _check_pose(r, robot, target, load):
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    assert np.linalg.norm(statics.ee_position(robot, q) - target) < ATOL_POSITION_M
    assert np.max(np.abs(statics.equilibrium_residual(robot, q, load))) < ATOL_EQUILIBRIUM_NM
    assert np.linalg.eigvalsh(statics.stiffness_matrix(robot, q, load)).min() > 0
    m = statics.link_moments(robot, q)
    assert np.all(m <= statics.wrinkling_moments(robot, r.pressure_kPa) * (1 + 1e-9))


def test_the_pose_job_on_three_hinges_verifies_and_compensates_more():
    robot = beam_robot()
    r = ia.solve_pose(robot, TARGET, LOAD)
    assert r.ok and r.verification.ok
    _check_pose(r, robot, TARGET, LOAD)
    # the rigid arm's angles miss by more than on the article's arm (the beam bends more)
    art = ia.solve_pose(ia.Robot(), TARGET, LOAD)
    assert r.rigid_error_m > 1.3 * art.rigid_error_m


def test_a_short_beam_link_solves_with_its_end_hinges_moved():
    """0.5 and 0.3 m links of the prototype's tube, 3 hinges: the old fit refused link 2 (the
    shear too large for the Gauss nodes); its hinges now reach nearer the ends, the chain
    matches eq. 1 and the pose verifies."""
    model = ia.BeamLinkModel(hinges=3)
    robot = ia.Robot(links=(ia.Link(length_m=0.5, link_model=model),
                            ia.Link(length_m=0.3, link_model=model)))
    gauss = 0.3 / 2 * (1 + np.polynomial.legendre.leggauss(3)[0])
    x, _ = robot.links[1].hinges_at(robot.beam_pressure_kPa)
    assert x[0] < gauss[0] and x[-1] > gauss[-1]
    target, load = np.array([0.5, 0.2, 0.3]), np.array([0.0, 5.0, -8.0])
    r = ia.solve_pose(robot, target, load)
    assert r.ok and r.verification.ok
    _check_pose(r, robot, target, load)


def test_the_trajectory_job_on_three_hinges_verifies_every_sample():
    robot = beam_robot()
    path = np.linspace([0.9, -0.3, 0.3], [0.6, 0.4, 0.6], 12)
    r = ia.solve_trajectory(robot, path, LOAD)
    assert r.ok and r.spring_angles_rad.shape == (12, 12)
    for i in range(len(path)):
        q = robot.structure.assemble(r.motor_angles_rad[i], r.spring_angles_rad[i])
        assert np.linalg.norm(statics.ee_position(robot, q) - path[i]) < ATOL_POSITION_M
        assert np.max(np.abs(statics.equilibrium_residual(robot, q, LOAD))) < ATOL_EQUILIBRIUM_NM


def test_the_estimation_job_on_three_hinges_reads_back_a_simulated_load():
    robot = beam_robot()
    qm, f = np.array([0.5, 0.3, 1.2]), np.array([2.0, 8.0, -12.0])
    sim = ia.simulate(robot, qm, f)
    tau = sim.motor_torques_Nm
    r = ia.estimate(robot, qm, tau, 50.0)
    assert r.ok
    np.testing.assert_allclose(r.load_N, f, atol=1e-8)
    np.testing.assert_allclose(r.spring_angles_rad, sim.spring_angles_rad, atol=1e-10)
    # a small log, batched (the compiled or the in-process path alike)
    Q = np.tile(qm, (5, 1)) + np.linspace(0, 0.1, 5)[:, None]
    T = np.array([ia.simulate(robot, q, f).motor_torques_Nm for q in Q])
    log = ia.estimate_log(robot, np.arange(5.0), Q, T, 50.0, progress=False)
    assert log.ok
    np.testing.assert_allclose(log.estimates.load_N, np.tile(f, (5, 1)), atol=1e-8)


def test_the_payload_and_map_jobs_on_three_hinges_verify():
    from inflarm_opt.capability.task import MapTask

    robot = beam_robot(motor_torque_limits_Nm=(40.0, 25.0, 12.0))
    r = ia.solve_payload(robot, TARGET, direction=[0.0, 0.0, -1.0], pressure_kPa=60.0)
    assert r.ok, r.message
    load = r.payload_N * np.array([0.0, 0.0, -1.0])
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    assert np.max(np.abs(statics.equilibrium_residual(robot, q, load))) < ATOL_EQUILIBRIUM_NM
    assert np.max(np.abs(statics.motor_load_torques(robot, q, load))) <= 25.0 * (1 + 1e-6)
    from inflarm_opt.capability.solve import solve_map

    for quantity in ("min_pressure", "max_payload"):
        spec = MapTask(quantity=quantity, axes=((0.4, 1.0, 3), (0.0, 0.0, 1), (0.0, 0.6, 3)),
                       load_N=(0.0, 0.0, 0.0) if quantity == "max_payload" else tuple(LOAD),
                       pressure_kPa=60.0 if quantity == "max_payload" else None)
        m = solve_map(robot, spec)
        assert (np.asarray(m.point_status) == "solved").sum() >= 6, quantity


def test_compare_urdf_and_export_run_on_three_hinges(tmp_path):
    robot = beam_robot()
    robot_file = tmp_path / "robot.yaml"
    robot_file.write_text(yaml.safe_dump({"robot": robot_to_dict(robot)}))
    from inflarm_opt.compare.solve import compare_pose

    c = compare_pose(robot, TARGET, LOAD, modes=("position",))
    assert [str(m.status) for m in c.methods] == ["solved", "reached"]
    assert c.agreement["CLIK position"]["motor_angles_rad"] < 1e-5
    from inflarm_opt.urdf.build import to_urdf

    assert to_urdf(robot).count('type="revolute"') == 15
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "export", str(robot_file),
                          "--out", str(tmp_path / "c"), "--readings", "20"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    header = (tmp_path / "c" / "inflarm.h").read_text()
    assert "#define INFLARM_N_SPRINGS 12" in header


def test_compare_link_model_moves_the_angles_and_measures_the_miss():
    task = ia.load_task(PAPER_POSE_FILE)
    same = lm.compare_link_models(task, None)  # the article against itself: nothing moves
    assert same.ok and same.differences["motor_angles_deg"] == 0.0
    assert same.differences["ee_miss_m"] < 1e-9
    c = lm.compare_link_models(task, 3)
    assert c.ok and [a.n_joints for a in c.answers] == [7, 15]
    d = c.differences
    assert 1.0 < d["motor_angles_deg"] < 20.0  # the same branch, compensated differently
    # the article's angles on the beam arm miss, and that miss is the beam arm's own
    # forward statics at those angles
    sim = ia.simulate(lm.with_link_model(task.robot, 3), c.answers[0].motor_angles_rad,
                      task.spec.load_N)
    assert d["ee_miss_m"] == pytest.approx(np.linalg.norm(sim.ee_position_m - TARGET), rel=1e-9)
    assert d["ee_miss_m"] > 0.02


@pytest.mark.tier1
def test_a_beam_link_back_to_the_articles_hinge_gets_the_benchs_k():
    r = beam_robot()
    art = lm.with_link_model(r, None)
    k = art.links[0].stiffness_Nm_per_rad[0]
    assert k == pytest.approx(probe_stiffness(E_MPA * 1e6, r.beam_pressure_kPa * 1e3, 0.055,
                                              0.0005, 0.5, 0.03, NU))
    E = young_modulus_from_stiffness(k, r.beam_pressure_kPa * 1e3, 0.055, 0.0005, 0.5, 0.03, NU)
    assert E / 1e6 == pytest.approx(E_MPA, rel=1e-12)


# --- the robot block ---------------------------------------------------------------------------

@pytest.mark.tier1
def test_the_robot_block_reads_and_writes_link_models():
    r = parse_robot({"link_model": {"hinges": 3, "young_modulus_MPa": 120},
                     "links": [{}, {"link_model": "article", "spring_stiffness_Nm_per_rad": 150}]},
                    "t.yaml")
    assert r.structure.hinges_per_link == (3, 1)
    assert r.links[0].link_model.young_modulus_MPa == 120.0
    assert r.links[1].link_model is None and r.links[1].stiffness_Nm_per_rad == (150.0, 150.0)
    again = parse_robot(robot_to_dict(r), "t.yaml")
    assert again == r
    np.testing.assert_array_equal(again.vector, r.vector)


@pytest.mark.bad_input
@pytest.mark.parametrize("block, key, words", [
    ({"link_model": {"hinges": 0}}, "robot.link_model.hinges", "at least 1"),
    ({"link_model": {"hinges": 13}}, "robot.link_model.hinges", "at most 12"),
    ({"link_model": {"hinges": 2.5}}, "robot.link_model.hinges", "whole number"),
    ({"link_model": {"hinges": 3, "E": 1}}, "robot.link_model", "E"),
    ({"link_model": {"young_modulus_MPa": 100}}, "robot.link_model.hinges", "missing"),
    ({"link_model": "beam"}, "robot.link_model", "article or a mapping"),
    ({"link_model": {"hinges": 3, "poisson_ratio": 0.7}}, "robot.link_model.poisson_ratio",
     "(-1, 0.5]"),
    ({"link_model": {"hinges": 3}, "spring_stiffness_Nm_per_rad": 150},
     "robot.spring_stiffness_Nm_per_rad", "beam link model"),
    ({"link_model": {"hinges": 3}, "hinge_offset_m": 0.05}, "robot.hinge_offset_m",
     "beam link model"),
    ({"link_model": {"hinges": 3}, "stiffness_uncertainty": {"sigma_Nm_per_rad": 5}},
     "robot.stiffness_uncertainty", "beam link"),
    ({"link_model": {"hinges": 3}, "link_length_m": 0.01}, "robot.link_model", "no chain of 3 hinges within this 0.01 m link"),
    ({"link_model": {"hinges": 3, "pressure_kPa": -5}}, "robot.link_model.pressure_kPa",
     "at least 0"),
])
def test_bad_link_models_are_named(block, key, words):
    with pytest.raises(ia.TaskError) as e:
        parse_robot(block, "t.yaml")
    assert e.value.source == "t.yaml" and e.value.key.startswith(key), str(e.value)
    assert words in str(e.value)


@pytest.mark.bad_input
def test_the_cli_refuses_a_bad_link_model_switch(tmp_path):
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "compare", str(PAPER_POSE_FILE),
                          "--link-model", "0"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "--link-model" in out.stderr


# --- characterize -------------------------------------------------------------------------------

@pytest.mark.tier2
def test_one_young_modulus_is_recovered_from_an_eq_1_bench():
    s = BenchSetup()
    p = np.array([10.0, 25.0, 40.0, 60.0])
    k = [probe_stiffness(121e6, pk * 1e3, s.radius_m, s.wall_thickness_m, s.probe_distance_m,
                         s.hinge_offset_m, s.poisson_ratio) for pk in p]
    E, misfit = fit_young_modulus(s, p, k)
    assert E == pytest.approx(121.0, rel=1e-9) and misfit < 1e-9


@pytest.mark.tier2
def test_the_fitted_modulus_is_the_least_squares_one_on_the_articles_table():
    from inflarm_opt.characterization.cli import run_setup
    from inflarm_opt.characterization.task import load_setup

    setup = load_setup(PAPER_CHARACTERIZATION_FILE)
    c = run_setup(setup)
    p, k = c.pressures_kPa, [e.k_Nm_per_rad for e in c.pressures]
    E, misfit = fit_young_modulus(setup.bench, p, k)
    each = [setup.bench.young_modulus_MPa(kk, pk) for kk, pk in zip(k, p)]
    assert min(each) < E < max(each)
    assert 130.0 < E < 140.0  # the article's 136-140 MPa from k_bar, within its spread

    def sq(e):
        from inflarm_opt.model.link import probe_compliance_m_per_N

        b = setup.bench
        model = np.array([probe_compliance_m_per_N(e * 1e6, pk * 1e3, b.radius_m,
                                                   b.wall_thickness_m, b.probe_distance_m,
                                                   b.poisson_ratio) for pk in p])
        return np.sum((model / (b.lever_arm_m**2 / np.asarray(k)) - 1) ** 2)

    h = 1e-3 * E
    assert sq(E) < sq(E - h) and sq(E) < sq(E + h)  # a minimum (finite differences)
    assert np.sqrt(sq(E) / len(p)) == pytest.approx(misfit, rel=1e-9)


def test_characterize_writes_a_beam_robot_that_every_job_reads(tmp_path):
    setup = tmp_path / "bench.yaml"
    text = PAPER_CHARACTERIZATION_FILE.read_text() + "\nlink_model: {hinges: 3}\n"
    setup.write_text(text)
    robot_file = tmp_path / "robot.yaml"
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "characterize", str(setup),
                          "--robot", str(robot_file)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "3-hinge link model: E =" in out.stdout
    robot = ia.load_robot(robot_file)
    assert robot.structure.hinges_per_link == (3, 3)
    assert 130.0 < robot.links[0].link_model.young_modulus_MPa < 140.0
    pose = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(PAPER_POSE_FILE),
                           "--robot", str(robot_file)], capture_output=True, text=True,
                          timeout=300)
    assert pose.returncode == 0, pose.stderr
    assert "link 1 x3, link 2 x3" in pose.stdout


@pytest.mark.tier1
def test_the_shipped_beam_robot_file_is_three_hinges():
    robot = ia.load_robot(PROBLEMS / "robot_beam3.yaml")
    assert robot.structure.n_joints == 15 and robot.beam_pressure_kPa == 35.0


@pytest.mark.slow
def test_the_cosserat_validation_script_runs_or_names_the_missing_extra(tmp_path):
    """With PyElastica (the validation extra): the 3-hinge chain within the issue's 2 % of the
    rod and the article's hinge short of it; without: exit 2 and the one-line install hint."""
    import importlib.util

    from .reference import ROOT

    out = tmp_path / "v.json"
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "validate_link_model.py"),
                          "--quick", "--no-convergence", "--json", str(out)],
                         capture_output=True, text=True, timeout=600)
    if importlib.util.find_spec("elastica") is None:
        assert run.returncode == 2 and run.stderr.strip().count("\n") == 0
        assert "pip install 'inflarm-opt[validation]'" in run.stderr
        return
    assert run.returncode == 0, run.stderr
    import json

    s = json.loads(out.read_text())["summary"]
    for kind in ("force", "moment"):
        for resp in ("deflection", "rotation"):
            assert abs(s["nhinge"][kind][resp]) < 2.0
    assert s["article"]["force"]["rotation"] < -25.0  # the issue's 30-36 % short


def test_the_minimum_pressure_is_the_links_roots_whatever_the_hinge_count():
    """The wrinkling bound sits at each beam link's root, so the minimum pressure is the
    beam's, not the first hinge's (which moves with n): 2, 3 and 6 hinges agree to 0.05 %, at
    38.56 kPa (with the root extrapolated from the first two hinges they spread by 0.3 %:
    38.29, 38.24, 38.37 kPa for 2, 3, 5)."""
    got = {}
    for n in (2, 3, 6):
        r = ia.solve_pose(beam_robot(n), TARGET, LOAD)
        assert r.ok and r.branch == "shoulder front, elbow up"
        got[n] = r.min_pressure_kPa
    assert max(got.values()) / min(got.values()) - 1 < 5e-4, got
    assert got[3] == pytest.approx(38.56, abs=0.01)


@pytest.mark.tier1
def test_a_narrowed_pressure_range_keeps_a_beam_links_springs():
    """The payload job cuts the range at its pressure, the trajectory's continuation widens it:
    neither may move the springs, which eq. 1 takes at the robot's beam pressure."""
    from inflarm_opt.payload.solve import operated_at

    r = beam_robot()
    for other in (operated_at(r, 30.0), r.with_pressures(pressure_range_kPa=(10.0, 1e7))):
        np.testing.assert_array_equal(other.params.k, r.params.k)
        np.testing.assert_array_equal(other.params.hinge, r.params.hinge)
    pinned = ia.Robot(links=(ia.Link(link_model=ia.BeamLinkModel(pressure_kPa=60.0)),) * 2)
    assert not np.allclose(pinned.params.k, r.params.k)  # the pin is eq. 1 at 60 kPa


@pytest.mark.tier1
@pytest.mark.parametrize("k", [100.0, 172.71, 300.0])
def test_the_link_model_conversions_of_compare_invert_each_other(k):
    robot = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=k),) * 2)
    beam = lm.with_link_model(robot, 3)
    back = lm.with_link_model(beam, None)
    assert back.links[0].stiffness_Nm_per_rad == pytest.approx((k, k), rel=1e-12)


@pytest.mark.tier1
def test_a_beam_link_pinned_to_its_own_pressure_converts_at_it():
    """A beam link whose model sets pressure_kPa gets eq. 1 there, in the robot and in the
    conversion to the article's hinge (it took the robot's beam pressure): the hinge's k is
    the probe stiffness at 60 kPa, not at the robot's 35."""
    from inflarm_opt.model.link import probe_stiffness

    m = ia.BeamLinkModel(pressure_kPa=60.0)
    robot = ia.Robot(links=(ia.Link(link_model=m), ia.Link(link_model=ia.BeamLinkModel())))
    assert robot.beam_pressure_kPa == pytest.approx(35.0)
    back = lm.with_link_model(robot, None)
    lk = robot.links[0]
    at = {pk: probe_stiffness(m.young_modulus_MPa * 1e6, pk * 1e3, lk.radius_m,
                              lk.wall_thickness_m, 0.5, 0.03, m.poisson_ratio,
                              m.shear_coefficient) for pk in (60.0, 35.0)}
    assert back.links[0].stiffness_Nm_per_rad == pytest.approx((at[60.0],) * 2, rel=1e-12)
    assert back.links[1].stiffness_Nm_per_rad == pytest.approx((at[35.0],) * 2, rel=1e-12)
    assert abs(at[60.0] / at[35.0] - 1) > 1e-3


@pytest.mark.tier2
def test_the_conversions_read_each_link_on_its_own_scaled_bench():
    """A short link with its own hinge offset: read on the article's bench scaled to it (probe
    at 5/6 of its length, its hinge), the conversions still invert each other and the E is the
    one that bench reads; the article's own link gets the article's bench."""
    from inflarm_opt.model.link import probe_stiffness

    assert lm.bench_of(ia.Link()) == pytest.approx((0.5, 0.03), abs=1e-15)
    short = ia.Link(length_m=0.3, hinge_offset_m=0.02, radius_m=0.03,
                    stiffness_Nm_per_rad=60.0)
    robot = ia.Robot(links=(short, short))
    beam = lm.with_link_model(robot, 3)
    m, p = beam.links[0].link_model, robot.beam_pressure_kPa
    k = probe_stiffness(m.young_modulus_MPa * 1e6, p * 1e3, short.radius_m,
                        short.wall_thickness_m, 0.25, 0.02, m.poisson_ratio,
                        m.shear_coefficient)
    assert k == pytest.approx(60.0, rel=1e-10)
    back = lm.with_link_model(beam, None)
    assert back.links[0].stiffness_Nm_per_rad == pytest.approx((60.0, 60.0), rel=1e-12)
    assert back.links[0].hinge_offset_m == 0.02


@pytest.mark.tier2
def test_compare_link_models_on_a_stiffness_table_robot(tmp_path, capsys):
    """k(p) robots: the reverse miss simulates the table robot at its own answer's pressure
    (it was an error asking for a pressure the task never had)."""
    from inflarm_opt.cli import main

    table = ("[{pressure_kPa: 15, k_Nm_per_rad: 95}, {pressure_kPa: 25, k_Nm_per_rad: 110},"
             " {pressure_kPa: 45, k_Nm_per_rad: 130}]")
    link = (f"  - {{length_m: 0.5, hinge_offset_m: 0.05, radius_m: 0.045,"
            f" stiffness_table: {table}}}\n")
    path = tmp_path / "pose.yaml"
    path.write_text("robot:\n  links:\n" + link * 2 + "  pressure_range_kPa: [15, 45]\n"
                    "task:\n  kind: pose\n  target_m: [0.5, 0.3, 0.4]\n  load_N: [0, 5, -8]\n")
    assert main(["compare", str(path), "--link-model", "3"]) == 0
    out = capsys.readouterr().out
    assert "miss the target by" in out and "3-hinge" in out


def test_compare_link_model_names_the_task_file_and_notes_one_hinge(tmp_path, capsys):
    """A valid task whose links cannot be 3-hinge beams (0.18 m: past the shear limit): exit 2
    naming the task file and --link-model (it named no file, and a key not in it); with
    --link-model 1 the converted robot's one-hinge note is printed (it was not)."""
    from inflarm_opt.cli import main

    task = tmp_path / "t.yaml"
    task.write_text("robot:\n  links:\n    - {length_m: 0.5}\n    - {length_m: 0.18}\n"
                    "task: {kind: pose, target_m: [0.5, 0.2, 0.3], load_N: [0, 5, -8]}\n")
    assert main(["compare", str(task), "--link-model", "3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"inflarm: error: {task}: --link-model: the robot's links[1] as a"
                          " 3-hinge beam: no chain of 3 hinges within this 0.18 m link")
    assert main(["compare", str(task), "--link-model", "1"]) == 0
    assert "links 1 and 2 have a one-hinge beam model" in capsys.readouterr().err


@pytest.mark.parametrize("hinges, noted", [(1, True), (3, False)])
def test_a_one_hinge_beam_link_is_noted(tmp_path, capsys, hinges, noted):
    """One hinge at l / 2 sees half the root's moment under a tip load: the minimum pressure
    comes out about 30 % low (26.80 against 38.56 kPa for 2-6 hinges), so every command
    says so in a note on stderr; the answer itself stands (exit 0)."""
    from inflarm_opt.cli import main

    task = tmp_path / "t.yaml"
    task.write_text(f"robot: {{link_model: {{hinges: {hinges}}}}}\n"
                    "task: {kind: pose, target_m: [0.7, 0.4, 0.5], load_N: [0, 10, -15]}\n")
    assert main(["solve", str(task)]) == 0
    err = capsys.readouterr().err
    assert ("one-hinge beam model" in err and "30 % low" in err) == noted


def _root_moments_by_hand(robot, q, f):
    """Each link's bending moment at its root from the forces about it (numpy, independent of
    the springs): M = (p_e - o) x f + sum_{masses after o} m (p - o) x g, less its component
    along the root segment u (torsion): |M - (M . u) u|."""
    st = robot.structure
    T = kin.frame_array(q, kin.flexible_dh(robot))
    o, pe = T[:, :3, 3], T[-1, :3, 3]
    g = np.asarray(robot.gravity_m_per_s2, float)
    pos, pts = statics.mass_positions(robot, q), statics.mass_points(robot)
    out = []
    for link in range(2):
        j0 = st.motor_joints[link + 1]
        M = np.cross(pe - o[j0], f)
        for (a, _, m), p in zip(pts, pos):
            if a >= j0:
                M = M + np.cross(p - o[j0], float(m) * g)
        u = (o[j0 + 1] - o[j0]) / np.linalg.norm(o[j0 + 1] - o[j0])
        out.append(np.linalg.norm(M - (M @ u) * u))
    return np.array(out)


@pytest.mark.parametrize("hinges, young, gravity", [
    (3, E_MPA, None), (2, E_MPA, None), (3, 25.0, None), (4, E_MPA, (3.0, -4.0, -8.0))],
    ids=["3", "2", "3 soft", "4 gravity"])
def test_a_bent_beam_links_root_moment_is_the_forces_about_the_root(hinges, young, gravity):
    """The first two hinges' torques extrapolated to the root are right for a straight link
    only: at the shipped pose they read 15.70 against the root's 15.83 Nm (38.23 against
    38.56 kPa), 7.5 % low with E = 25 MPa. The root's moment now comes from the load the
    springs hold, on every path (numpy, CasADi, the compiled checks)."""
    model = ia.BeamLinkModel(hinges=hinges, young_modulus_MPa=young, poisson_ratio=NU)
    kw = {} if gravity is None else {"gravity_m_per_s2": gravity, "ee_mass_kg": 0.1}
    links = tuple(ia.Link(link_model=model, mass_kg=0.0 if gravity is None else 0.3)
                  for _ in range(2))
    robot = ia.Robot(links=links, **kw)
    f = np.array([0.0, 10.0, -15.0])
    r = ia.solve_pose(robot, [0.7, 0.4, 0.5], f)
    assert r.ok, r.message
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    hand = _root_moments_by_hand(robot, q, f)
    np.testing.assert_allclose(r.link_moments_Nm, hand, rtol=1e-9)
    np.testing.assert_allclose(statics.link_moments(robot, q), hand, rtol=1e-9)
    import casadi as ca

    qs = ca.SX.sym("q", robot.structure.n_joints)
    m2 = ca.Function("m2", [qs], [statics.link_moments_squared(robot, qs)])
    sym = np.sqrt(np.ravel(m2(q).full()))
    np.testing.assert_allclose(sym, statics.hinge_moments(robot, q), rtol=1e-10)
    assert r.min_pressure_kPa == pytest.approx(
        float(statics.required_pressure_kPa(robot, hand)), rel=1e-9)



def test_the_json_names_a_beam_robots_springs(tmp_path, capsys):
    """The spring lists of the JSON come with their names, as the CSV's columns and the
    summary have them (12 unnamed numbers for a 3-hinge arm before)."""
    from inflarm_opt.cli import main

    out = tmp_path / "pose.json"
    assert main(["solve", str(PAPER_POSE_FILE), "--robot", str(PROBLEMS / "robot_beam3.yaml"),
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["spring_names"] == list(beam_robot().structure.spring_names)
    assert len(d["spring_names"]) == len(d["spring_angles_rad"]) == 12
    assert d["spring_names"][:2] == ["link1_h1_out", "link1_h1_in"]
    out = tmp_path / "article.json"
    assert main(["solve", str(PAPER_POSE_FILE), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["spring_names"] == ["link1_out", "link1_in",
                                                           "link2_out", "link2_in"]
    capsys.readouterr()


@pytest.mark.parametrize("job,task", [
    ("solve", "paper_pose.yaml"), ("trajectory", "paper_trajectory.yaml"),
    ("estimate", "paper_estimate.yaml"), ("payload", "payload.yaml")])
def test_the_api_result_has_the_fields_of_the_commands_json(job, task, tmp_path, capsys):
    """The Python result's to_dict() and the command's JSON have the same keys, the spring
    names among them (the trajectory's JSON had none, and the API's results lacked them: only
    the command added them), on the beam robot."""
    import inflarm_opt as ia
    from inflarm_opt.cli import main

    out = tmp_path / "r.json"
    robot_file = PROBLEMS / "robot_beam3.yaml"
    assert main([job, str(PROBLEMS / task), "--robot", str(robot_file), "--json", str(out)]) == 0
    capsys.readouterr()
    cli = json.loads(out.read_text())
    from inflarm_opt.core.tasks import load_robot_file

    t = ia.load_task(PROBLEMS / task, load_robot_file(robot_file))
    s = t.spec
    r = {"solve": lambda: ia.solve_pose(t.robot, s.target_m, s.load_N, s.safety_factor),
         "trajectory": lambda: ia.solve_trajectory(t.robot, s.targets_m, s.loads_N,
                                                   s.safety_factor),
         "estimate": lambda: ia.estimate(t.robot, *[a[0] for a in s.readings.arrays[1:3]],
                                         s.pressure_kPa),
         "payload": lambda: ia.solve_payload(t.robot, s.target_m, s.payload_direction,
                                             s.load_N, s.pressure_kPa, s.safety_factor)
         }[job]()
    assert set(r.to_dict()) == set(cli)
    assert cli["spring_names"] == list(beam_robot().structure.spring_names)



def test_a_stiff_link_past_the_beams_modulus_bound_names_the_option_and_the_field(tmp_path,
                                                                                 capsys):
    """k = 1e7 Nm/rad (inside the robot's bounds) is a Young's modulus of 7.9e6 MPa as a beam,
    past its bound: exit 2 naming --link-model, the link and young_modulus_MPa (it had named
    young_modulus_MPa as if it were a key of the task file)."""
    from inflarm_opt.cli import main

    task = tmp_path / "stiff.yaml"
    task.write_text("robot: {spring_stiffness_Nm_per_rad: 1.0e7}\n"
                    "task: {kind: pose, target_m: [0.5, 0.2, 0.3], load_N: [0, 5, -8]}\n")
    assert main(["compare", str(task), "--link-model", "3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"inflarm: error: {task}: --link-model: the robot's links[0] as a"
                          " 3-hinge beam: young_modulus_MPa must be a number between")


def test_link_model_comparison_of_a_reading_keeps_the_task_settings(tmp_path):
    """compare --link-model solves an estimate task with the task's own settings
    (max_condition_number, noise, ambiguity_seeds, true load), as ``inflarm estimate`` does:
    with max_condition_number 2 the reading is unobservable under both models (it had been
    solved under both, the task's limit dropped)."""
    task_file = tmp_path / "est.yaml"
    task_file.write_text(
        "task:\n  kind: estimate\n  motor_angles_deg: [30, 30, 60]\n"
        "  motor_torques_Nm: [3.1932020990486256, -13.40208456916958, -5.390975688216232]\n"
        "  pressure_kPa: 50\n  max_condition_number: 2\n  true_load_N: [3, 8, -12]\n")
    task = ia.load_task(task_file)
    s = task.spec
    own = ia.estimate(task.robot, s.motor_angles_rad[0], s.motor_torques_Nm[0], s.pressure_kPa,
                      max_condition_number=2)
    assert own.status == "unobservable"
    c = lm.compare_link_models(task, 3)
    assert [a.status for a in c.answers] == ["unobservable", "unobservable"]
    assert not c.ok and c.status == "unobservable" and "condition number" in c.message
    import inflarm_opt.estimation.solve as es  # the noise and the search's starts reach it

    seen, real = [], es.estimate
    monkey = pytest.MonkeyPatch()
    monkey.setattr(es, "estimate", lambda *a, **kw: seen.append(kw) or real(*a, **kw))
    try:
        task_file.write_text(task_file.read_text() + "  ambiguity_seeds: 3\n"
                             "  noise: {torque_sigma_Nm: 0.05}\n")
        lm.compare_link_models(ia.load_task(task_file), 3)
    finally:
        monkey.undo()
    assert len(seen) == 2 and all(kw["ambiguity_seeds"] == 3 for kw in seen)
    assert all(kw["noise"].torque_sigma_Nm == 0.05 for kw in seen)
    loose = ia.load_task(task_file.write_text(task_file.read_text().replace(
        "max_condition_number: 2", "max_condition_number: 1000")) and task_file)
    c = lm.compare_link_models(loose, 3)
    assert [a.status for a in c.answers] == ["solved", "solved"]
    r = c.results[0]  # the task's true load reached the answer
    assert r.load_error_N == pytest.approx(np.linalg.norm(r.load_N - [3, 8, -12]), abs=1e-12)
