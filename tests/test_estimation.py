"""Issue 4: load and pose estimation from motor readings.

Round trips (simulate the arm forward, estimate back), the unobservable stretched arm, batch =
per reading, the noisy synthetic log against its truth and its own error bars, the shared-load
least squares, task files, and the shipped problems through the CLI. (Bad task files, CSV
errors and bad readings: test_bad_input.py.)
"""

import json

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.cli import main
from inflarm_opt.core.errors import TaskError
from inflarm_opt.core.tasks import load_task
from inflarm_opt.estimation import shared as ES
from inflarm_opt.estimation import solve as E
from inflarm_opt.estimation.task import LOG_COLUMNS
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics

from .reference import (
    ARTICLE_LOAD_N,
    ATOL_LOAD_N,
    ATOL_SPRING_RAD,
    PAPER_ESTIMATE_FILE,
    PAPER_ESTIMATE_LOG_FILE,
    PROBLEMS,
    TABLE3,
    equilibrium_reading,
    write_estimate_task,
)

pytestmark = pytest.mark.tier3

#: Normalized errors (estimate - truth) / load_std_N of the noisy log: their RMS is 1 when the
#: reported standard deviations are right; with ~2800 readings its sampling spread is ~1.5 %.
Z_RMS_RANGE = (0.9, 1.1)
Z_MAX = 6.0
ISSUE_FIELDS = {"status", "load_N", "spring_angles_rad", "spring_torques_Nm", "ee_position_m",
                "rigid_ee_position_m", "link_moments_Nm", "wrinkling_margin_Nm",
                "min_pressure_kPa", "observable", "condition_number", "within_validity"}
HEADER = ",".join(LOG_COLUMNS)


def random_readings(robot, rng, n):
    """Observable poses (elbow bent, EE off the yaw axis) and loads up to 12 N."""
    qm = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.8, 1.2, n),
                          rng.choice([-1, 1], n) * rng.uniform(0.4, 2.4, n)])
    f = rng.normal(size=(n, 3))
    f *= (rng.uniform(2.0, 12.0, n) / np.linalg.norm(f, axis=1))[:, None]
    qk, tau = zip(*(equilibrium_reading(robot, a, b) for a, b in zip(qm, f)))
    return qm, f, np.array(qk), np.array(tau)


@pytest.fixture(scope="module")
def readings():
    from inflarm_opt.model.robot import prototype

    robot = prototype()
    return (robot, *random_readings(robot, np.random.default_rng(4), 40))


def test_round_trip_recovers_load_and_spring_angles(readings):
    robot, qm, f, qk, tau = readings
    batch, info = E.estimate_batch(robot, qm, tau, 60.0)
    assert list(batch.status) == [E.SOLVED] * len(qm)
    assert np.max(np.abs(batch.load_N - f)) < ATOL_LOAD_N
    assert np.max(np.abs(batch.spring_angles_rad - qk)) < ATOL_SPRING_RAD
    assert np.max(batch.torque_residual_Nm) <= E.ATOL_TORQUE_NM
    assert info.solves == len(qm) and info.build_time_s >= 0


def test_derived_quantities_match_the_model(readings):
    robot, qm, _, qk, tau = readings
    batch, _ = E.estimate_batch(robot, qm[:5], tau[:5], 40.0)
    for i in range(5):
        q = kin.assemble_joints(qm[i], qk[i])
        ee = kin.forward_kinematics(q, kin.flexible_dh(robot))
        rigid = kin.forward_kinematics(qm[i], kin.rigid_dh(robot))
        m = statics.link_moments(robot, q)
        mw = statics.wrinkling_moments(robot, 40.0)
        np.testing.assert_allclose(batch.ee_position_m[i], ee, atol=1e-9)
        np.testing.assert_allclose(batch.rigid_ee_position_m[i], rigid, atol=1e-12)
        np.testing.assert_allclose(batch.link_moments_Nm[i], m, atol=1e-8)
        np.testing.assert_allclose(batch.spring_torques_Nm[i], statics.spring_torques(robot, q),
                                   atol=1e-8)
        assert batch.wrinkling_margin_Nm[i] == pytest.approx(np.min(mw - m), abs=1e-8)
        assert batch.min_pressure_kPa[i] == pytest.approx(
            statics.required_pressure_kPa(robot, m), rel=1e-9)
        J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
        assert batch.condition_number[i] == pytest.approx(
            np.linalg.cond(J[:3, list(kin.Structure().motor_joints)]), rel=1e-6)


def test_batch_equals_single_readings_and_verifiers_agree(readings):
    robot, qm, _, _, tau = readings
    batch, _ = E.estimate_batch(robot, qm[:6], tau[:6], 50.0)
    fast, _ = E.estimate_batch(robot, qm[:6], tau[:6], 50.0, verify="casadi")
    assert list(fast.status) == list(batch.status)
    np.testing.assert_allclose(fast.torque_residual_Nm, batch.torque_residual_Nm, atol=1e-12)
    for i in range(6):
        one = E.estimate(robot, qm[i], tau[i], 50.0)
        assert one.status == batch.status[i]
        for name in ("load_N", "spring_angles_rad", "ee_position_m", "link_moments_Nm",
                     "condition_number", "wrinkling_margin_Nm"):
            np.testing.assert_allclose(getattr(one, name), getattr(batch, name)[i], atol=1e-12)


def test_chunked_log_equals_per_reading(readings):
    robot, qm, f, _, tau = readings
    idx = np.arange(E.CHUNK + 300) % 7  # several chunks and power-of-two remainders
    log = E.estimate_log(robot, np.arange(idx.size) * 0.01, qm[idx], tau[idx], 50.0,
                         progress=False, verify="casadi", true_load_N=f[idx])
    assert len(log.readings) == idx.size and log.status == E.SOLVED
    np.testing.assert_allclose(log.estimates.load_N, f[idx], atol=ATOL_LOAD_N)
    assert log.summary()["load_error_max_N"] < ATOL_LOAD_N
    r = log.reading(E.CHUNK + 5)
    assert r.time_s == pytest.approx((E.CHUNK + 5) * 0.01)
    np.testing.assert_allclose(r.load_N, f[idx[E.CHUNK + 5]], atol=ATOL_LOAD_N)


@pytest.mark.parametrize("elbow_rad", [0.0, 1e-3, 1e-2])
def test_stretched_arm_is_flagged_unobservable(robot, elbow_rad):
    qm, f = np.array([0.4, 0.3, elbow_rad]), np.array([1.0, 2.0, -3.0])
    _, tau = equilibrium_reading(robot, qm, f)
    r = E.estimate(robot, qm, tau, 50.0)
    assert r.status == E.UNOBSERVABLE and not r.observable
    assert r.condition_number > E.MAX_CONDITION_NUMBER
    assert np.all(np.isnan(r.load_N)) and np.all(np.isnan(r.spring_angles_rad))
    d = r.to_dict()
    assert d["load_N"] == [None] * 3 and d["within_validity"] is None
    assert d["rigid_ee_position_m"] is not None


def test_condition_number_near_stretched_arm_follows_five_over_elbow(robot):
    """The documented rule of thumb behind the default limit: cond ~ 5 / elbow angle."""
    for elbow in (0.01, 0.02):
        r = E.estimate(robot, [0.4, 0.3, elbow], [0.0, 0.0, 0.0], 50.0,
                       max_condition_number=1e9)
        assert r.status == E.SOLVED
        assert r.condition_number == pytest.approx(5.0 / elbow, rel=0.02)


def test_overloaded_reading_is_outside_validity(robot):
    qm, f = np.radians([30.0, 30.0, 60.0]), ARTICLE_LOAD_N
    _, tau = equilibrium_reading(robot, qm, f)
    r = E.estimate(robot, qm, tau, 30.0, true_load_N=f)  # M_1 = 15.3 Nm > M_w(30 kPa) = 12.3
    assert r.status == E.OUTSIDE_VALIDITY and not r.within_validity
    assert r.load_error_N < ATOL_LOAD_N
    mw = statics.wrinkling_moments(robot, 30.0)
    assert mw[0] == pytest.approx(TABLE3[30][3], abs=0.01)  # article Table 3
    assert r.link_moments_Nm[0] == pytest.approx(15.302, abs=1e-3)
    assert r.wrinkling_margin_Nm == pytest.approx(mw[0] - r.link_moments_Nm[0], abs=1e-12)
    assert r.min_pressure_kPa == pytest.approx(30.0 * r.link_moments_Nm[0] / mw[0], rel=1e-12)


# ------------------------------------------------------------------------ the noisy log

@pytest.fixture(scope="module")
def noisy_log():
    task = load_task(PAPER_ESTIMATE_LOG_FILE)
    s = task.spec
    log = E.estimate_log(task.robot, s.times_s, s.motor_angles_rad, s.motor_torques_Nm,
                         s.pressure_kPa, progress=False, verify="casadi",
                         noise=E.NoiseModel(s.torque_sigma_Nm, s.angle_sigma_rad),
                         true_load_N=s.true_load_N)
    return task, log


def test_noisy_log_estimates_match_truth_within_their_error_bars(noisy_log):
    task, log = noisy_log
    e = log.estimates
    solved = e.status == E.SOLVED
    assert solved.sum() > 0.9 * len(e)
    z = (e.load_N[solved] - task.spec.true_load_N[solved]) / e.load_std_N[solved]
    rms = np.sqrt(np.mean(z**2, axis=0))
    assert np.all((rms > Z_RMS_RANGE[0]) & (rms < Z_RMS_RANGE[1])), rms
    assert np.max(np.abs(z)) < Z_MAX
    # the shipped log exercises the flags: the elbow straightens, the load peaks past M_w
    counts = e.counts()
    assert counts[E.UNOBSERVABLE] > 0 and counts[E.OUTSIDE_VALIDITY] > 0
    assert np.all(e.condition_number[e.status == E.UNOBSERVABLE] > E.MAX_CONDITION_NUMBER)


# ------------------------------------------------------------------------ least squares

def test_shared_load_least_squares(robot, rng):
    f = np.array([2.0, 8.0, -12.0])
    n, sigma = 30, 0.05
    qm = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-0.5, 1, n), rng.uniform(0.4, 2, n)])
    tau = np.array([equilibrium_reading(robot, a, f)[1] for a in qm])
    exact = ES.estimate_shared_load(robot, qm, tau, 50.0, torque_sigma_Nm=sigma)
    assert exact.status == E.SOLVED
    np.testing.assert_allclose(exact.load_N, f, atol=1e-7)
    noisy = ES.estimate_shared_load(robot, qm, tau + rng.normal(0, sigma, tau.shape), 50.0,
                                   torque_sigma_Nm=sigma)
    assert noisy.status == E.SOLVED
    assert np.all(np.abs(noisy.load_N - f) < 4 * noisy.load_std_N)
    assert 0.4 < noisy.chi2_per_dof < 1.8
    # the noise not given: the same load, its deviation from the residuals (a posteriori)
    blind = ES.estimate_shared_load(robot, qm, noisy.estimates.motor_torques_Nm, 50.0,
                                   torque_sigma_Nm=None)
    assert blind.status == E.SOLVED and not blind.noise_known and noisy.noise_known
    np.testing.assert_allclose(blind.load_N, noisy.load_N, atol=1e-7)
    np.testing.assert_allclose(blind.load_std_N,
                               noisy.load_std_N * np.sqrt(noisy.chi2_per_dof), rtol=1e-6)
    np.testing.assert_allclose(blind.chi2_per_dof, noisy.chi2_per_dof * sigma**2, rtol=1e-6)
    with pytest.raises(TaskError, match="torque_sigma_Nm"):
        ES.estimate_shared_load(robot, qm, tau, 50.0, torque_sigma_Nm=None, prior_sigma_N=5.0)


def test_one_reading_shared_has_no_degree_of_freedom(robot):
    """One reading: 3 torques for 3 load components, the fit exact. chi^2 per dof is not
    defined, and without the noise the deviation is not known (it was 2e-15 N, from a
    residual of zero divided by one); with the noise it is the linearized one, as a
    reading's."""
    f = np.array([0.0, 10.0, -15.0])
    qm = np.array([[0.5, 0.3, 1.2]])
    tau = np.array([equilibrium_reading(robot, qm[0], f)[1]])
    blind = ES.estimate_shared_load(robot, qm, tau, 50.0, torque_sigma_Nm=None)
    assert blind.status == E.SOLVED and np.allclose(blind.load_N, f, atol=1e-6)
    assert np.isnan(blind.chi2_per_dof) and np.all(np.isnan(blind.load_std_N))
    known = ES.estimate_shared_load(robot, qm, tau, 50.0, torque_sigma_Nm=0.02)
    alone = E.estimate(robot, qm[0], tau[0], 50.0, noise=E.NoiseModel(0.02))
    assert np.isnan(known.chi2_per_dof)
    np.testing.assert_allclose(known.load_std_N, alone.load_std_N, rtol=1e-6)
    d = blind.to_dict()
    assert d["chi2_per_dof"] is None and d["load_std_N"] == [None, None, None]


def test_readings_unobservable_alone_are_observable_together(robot):
    """Stretched-arm readings at different poses share one load: jointly determined."""
    f = np.array([1.0, 2.0, -3.0])
    qm = np.column_stack([np.linspace(-1.0, 1.0, 4), np.linspace(-0.3, 0.9, 4), np.zeros(4)])
    tau = np.array([equilibrium_reading(robot, a, f)[1] for a in qm])
    alone, _ = E.estimate_batch(robot, qm, tau, 50.0)
    assert set(alone.status) == {E.UNOBSERVABLE}
    together = ES.estimate_shared_load(robot, qm, tau, 50.0, torque_sigma_Nm=0.01)
    assert together.status == E.SOLVED and together.observable
    np.testing.assert_allclose(together.load_N, f, atol=1e-6)


# ------------------------------------------------------------------------ task files, CLI

@pytest.mark.tier1
def test_csv_comments_and_blank_lines_are_skipped(tmp_path):
    text = f"# SYNTHETIC\n\n{HEADER}\n# mid comment\n0,10,20,30,1,2,3\n\n0.5,11,21,31,1,2,3\n"
    spec = load_task(write_estimate_task(tmp_path, "  log_csv: log.csv\n", text)).spec
    assert spec.is_log and spec.times_s.tolist() == [0.0, 0.5]
    np.testing.assert_allclose(spec.motor_angles_rad[1], np.radians([11, 21, 31]))


@pytest.mark.tier1
def test_csv_spaces_around_names_and_numbers_are_allowed(tmp_path):
    """README: spaces or tabs around a header name or a number are allowed; the values are
    those of the plain file."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    plain = load_task(write_estimate_task(tmp_path / "a", "  log_csv: log.csv\n",
                                          f"{HEADER}\n0,10,20,30,1,2,3\n")).spec
    spaced = ", ".join(HEADER.split(",")) + "\n 0 ,\t10, 20 ,30,1 , 2,3\t\n"
    spec = load_task(write_estimate_task(tmp_path / "b", "  log_csv: log.csv\n", spaced)).spec
    np.testing.assert_array_equal(spec.motor_angles_rad, plain.motor_angles_rad)
    np.testing.assert_array_equal(spec.motor_torques_Nm, plain.motor_torques_Nm)


def test_shipped_single_reading_round_trips(tmp_path):
    out = tmp_path / "r.json"
    args = ["estimate", str(PAPER_ESTIMATE_FILE), "--json", str(out),
            "--csv", str(tmp_path / "r.csv"), "--plot", str(tmp_path / "r.png")]
    assert main(args) == 0
    d = json.loads(out.read_text())
    assert ISSUE_FIELDS <= set(d) and d["status"] == "solved"
    assert d["load_error_N"] < 1e-9  # the file's torques carry 15 significant digits
    assert (tmp_path / "r.png").stat().st_size > 0
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 2


def test_shipped_log_runs_with_all_outputs(tmp_path):
    out = tmp_path / "log.json"
    args = ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--json", str(out),
            "--csv", str(tmp_path / "log.csv"), "--plot", str(tmp_path / "log.png"),
            "--verify", "casadi", "--no-progress"]
    assert main(args) == 0
    d = json.loads(out.read_text())
    assert d["status"] == "solved" and d["n_readings"] == len(d["readings"]) == 3000
    assert ISSUE_FIELDS <= set(d["readings"][0])
    assert d["load_error_rms_N"] < 0.5
    lines = (tmp_path / "log.csv").read_text().splitlines()
    assert len(lines) == 3001 and lines[0].startswith("time_s,status,load_x_N")
    assert (tmp_path / "log.png").stat().st_size > 0


def test_shared_load_task_through_the_cli(tmp_path, robot):
    f = np.array([0.0, 5.0, -8.0])
    rows = []
    for i, qm in enumerate(np.radians([[10, 20, 70], [40, 10, 90], [-30, 35, 50]])):
        rows.append([i * 0.1, *np.degrees(qm), *equilibrium_reading(robot, qm, f)[1]])
    text = HEADER + "\n" + "\n".join(",".join(f"{v:.15g}" for v in r) for r in rows) + "\n"
    path = write_estimate_task(tmp_path, "  log_csv: log.csv\n  shared_load: true\n", text)
    out = tmp_path / "s.json"
    assert main(["estimate", str(path), "--json", str(out), "--plot",
                 str(tmp_path / "s.png")]) == 0
    d = json.loads(out.read_text())
    np.testing.assert_allclose(d["load_N"], f, atol=1e-6)
    assert len(d["readings"]) == 3


def test_a_shared_load_task_reports_its_truth_error_and_every_rows_deviation(tmp_path, robot,
                                                                          capsys):
    """With truth_csv the summary and the JSON give the shared load's error (it had none);
    with a torque sigma every CSV row carries the shared load's deviation (they were nan);
    the summary says the angle noise is not in the fit."""
    f = np.array([0.0, 5.0, -8.0])
    rows, truth = [], []
    for i, qm in enumerate(np.radians([[10, 20, 70], [40, 10, 90], [-30, 35, 50]])):
        rows.append([i * 0.1, *np.degrees(qm), *equilibrium_reading(robot, qm, f)[1]])
        truth.append(f"{i * 0.1:.15g},0,5,-7.5")  # the last axis 0.5 N off the load applied
    text = HEADER + "\n" + "\n".join(",".join(f"{v:.15g}" for v in r) for r in rows) + "\n"
    (tmp_path / "truth.csv").write_text("time_s,load_x_N,load_y_N,load_z_N\n"
                                        + "\n".join(truth) + "\n")
    path = write_estimate_task(
        tmp_path, "  log_csv: log.csv\n  truth_csv: truth.csv\n  shared_load: true\n"
        "  noise: {torque_sigma_Nm: 0.02, angle_sigma_deg: 0.01}\n", text)
    out, csv = tmp_path / "s.json", tmp_path / "s.csv"
    assert main(["estimate", str(path), "--json", str(out), "--csv", str(csv)]) == 0
    summary = capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["load_error_N"] == pytest.approx(0.5, abs=1e-6)
    assert "load error vs truth:    0.5000 N" in summary
    assert "angle noise" in summary
    for i, entry in enumerate(d["readings"]):  # every reading's time and truth (were null)
        assert entry["time_s"] == pytest.approx(i * 0.1)
        assert entry["true_load_N"] == [0, 5, -7.5]
    lines = csv.read_text().splitlines()
    head = lines[0].split(",")
    cols = [head.index(f"load_std_{a}_N") for a in "xyz"]
    for line in lines[1:]:
        cells = line.split(",")
        np.testing.assert_allclose([float(cells[c]) for c in cols], d["load_std_N"],
                                   rtol=1e-12)


def test_a_huge_log_lists_the_first_readings_in_its_json(monkeypatch):
    from inflarm_opt.estimation.result import EstimateLogResult

    task = load_task(PAPER_ESTIMATE_LOG_FILE)
    s = task.spec
    log = E.estimate_log(task.robot, s.times_s[:50], s.motor_angles_rad[:50],
                         s.motor_torques_Nm[:50], s.pressure_kPa, progress=False,
                         ambiguity_seeds=0)
    monkeypatch.setattr(EstimateLogResult, "MAX_JSON_READINGS", 20)
    d = log.to_dict()
    assert d["readings_listed"] == 20 and len(d["readings"]) == 20
    assert d["n_readings"] == 50 and sum(d["counts"].values()) == 50
    assert len(log.to_dict(all_readings=True)["readings"]) == 50


def test_the_api_refuses_a_log_whose_time_goes_back_as_its_file_reader_does():
    """ia.estimate_log took times that go back (the CSV reader refuses them); equal times stay
    allowed, as in the file."""
    task = load_task(PAPER_ESTIMATE_LOG_FILE)
    s = task.spec
    t = np.array(s.times_s[:5], float)
    t[3] = t[1]
    with pytest.raises(TaskError, match="goes back at reading 3") as e:
        E.estimate_log(task.robot, t, s.motor_angles_rad[:5], s.motor_torques_Nm[:5],
                       s.pressure_kPa, progress=False, ambiguity_seeds=0)
    assert e.value.key == "times_s"
    t[3] = t[2]  # a repeated time is not going back
    log = E.estimate_log(task.robot, t, s.motor_angles_rad[:5], s.motor_torques_Nm[:5],
                         s.pressure_kPa, progress=False, ambiguity_seeds=0)
    assert len(log.estimates) == 5


def test_a_pose_answer_at_its_own_pressure_reads_back_within_validity():
    """The pose's check allows a moment 1e-9 Nm above M_w; the estimate's did not, so the
    ground pose's answer at its own minimum pressure (margin -7e-15 Nm) read back as
    outside_validity."""
    task = load_task(PROBLEMS / "ground_pose.yaml")
    r = ia.solve_pose(task.robot, task.spec.target_m, task.spec.load_N)
    assert r.ok and r.pressure_kPa == pytest.approx(r.min_pressure_kPa, abs=1e-12)
    e = ia.estimate(task.robot, r.motor_angles_rad, r.motor_torques_Nm, r.pressure_kPa)
    assert e.status == "solved", e.message
    assert abs(e.wrinkling_margin_Nm) <= 1e-9
    np.testing.assert_allclose(e.load_N, task.spec.load_N, atol=1e-9)


def test_an_unstable_reading_keeps_its_roots_spring_angles_as_the_diagnosis():
    """The README's soft-arm reading: the only root bends link 1 by -41.5 deg; that root's
    spring angles had been null with the load (nothing showed the -41.5 deg)."""
    task = load_task(PAPER_ESTIMATE_FILE)
    soft = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=20.0),) * 2)
    s = task.spec
    r = ia.estimate(soft, s.motor_angles_rad[0], s.motor_torques_Nm[0], s.pressure_kPa)
    assert r.status == "unstable" and r.stiffness_margin_Nm_per_rad < 0
    assert np.all(np.isnan(r.load_N)) and np.all(np.isfinite(r.spring_angles_rad))
    assert np.degrees(r.spring_angles_rad[1]) == pytest.approx(-41.5, abs=0.05)
    assert "springs bend up to -41.5 deg" in r.message
    q = soft.structure.assemble(s.motor_angles_rad[0], r.spring_angles_rad)
    f = statics.load_from_motor_torques(soft, q, np.asarray(s.motor_torques_Nm[0], float))
    assert np.max(np.abs(statics.equilibrium_residual(soft, q, f))) < 1e-9  # it is the root
    assert float(statics.stability_margin(soft, q[None], f[None])[0]) == pytest.approx(
        r.stiffness_margin_Nm_per_rad, rel=1e-6)  # and the unstable one the message names


def test_the_log_message_counts_one_reading_in_the_singular():
    from types import SimpleNamespace

    one = {"solved": 1, "ambiguous": 0, "not_converged": 0}
    assert E.log_status(SimpleNamespace(counts=one)) == ("solved", "1 reading: 1 solved")
    two = {"solved": 1, "ambiguous": 1, "not_converged": 0}
    assert E.log_status(SimpleNamespace(counts=two))[1] == "2 readings: 1 solved, 1 ambiguous"


#: Two readings of a soft arm (k = 20 Nm/rad) at 60 kPa whose only admissible equilibria are
#: unstable (an independent 300-start Newton search: smallest stiffness eigenvalues -19.41 and
#: -46.98 Nm/rad for A); A also has a stable root that folds a spring to -94 deg.
UNSTABLE_READINGS = (
    ([0.4881949585652965, -0.1455465190506824, -0.4477330728619231],
     [8.572062901786497, -26.058333333725347, -15.180987838695783]),
    ([0.2920900471327097, 0.7226773685504024, -1.7051342695018499],
     [-18.93976335346842, -18.098032764849904, -28.477357644889185]))


@pytest.mark.parametrize("which", [0, 1])
def test_a_reading_whose_admissible_roots_are_all_unstable_is_unstable(which):
    """Both were ``not_converged``: A because a stable folded root (not admissible) kept the
    unstable ones out, B because the search kept stable roots only. The root reported is an
    equilibrium that explains the torques, with a negative stiffness margin."""
    robot = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=20), ia.Link(stiffness_Nm_per_rad=20)))
    qm, tau = UNSTABLE_READINGS[which]
    r = ia.estimate(robot, qm, tau, 60.0)
    assert r.status == ia.Status.UNSTABLE, r.message
    assert r.stiffness_margin_Nm_per_rad < -1.0 and np.all(np.isnan(r.load_N))  # none reported
    qk = np.asarray(r.spring_angles_rad)
    assert np.max(np.abs(qk)) <= np.pi / 2
    b, _ = E.estimate_batch(robot, np.array([qm]), np.array([tau]), 60.0)
    assert b.status[0] == ia.Status.UNSTABLE
    # the root is an equilibrium of the reading: the torques and the springs hold
    q = robot.structure.assemble(np.asarray(qm), qk)
    f = statics.load_from_motor_torques(robot, q, np.asarray(tau))
    np.testing.assert_allclose(statics.motor_load_torques(robot, q, f), tau, atol=1e-8)
    np.testing.assert_allclose(statics.equilibrium_residual(robot, q, f), 0, atol=1e-8)
    assert statics.stability_margin(robot, q, f) == pytest.approx(r.stiffness_margin_Nm_per_rad,
                                                                  abs=1e-8)


def test_outside_validity_names_the_link_over_its_own_wrinkling_moment():
    """Links of different radii have different M_w(p): the message names the link whose
    moment exceeds its own M_w, with both numbers (link 1 carries the larger moment but is
    within its M_w here; link 2 wrinkles)."""
    robot = ia.Robot(links=(ia.Link(radius_m=0.07), ia.Link(radius_m=0.035)))
    qm, f = np.radians([30.0, 30.0, 60.0]), np.array([0.0, 10.0, -15.0])
    r = ia.estimate(robot, qm, ia.simulate(robot, qm, f).motor_torques_Nm, 20)
    m, mw = r.link_moments_Nm, r.wrinkling_moments_Nm
    assert r.status == E.OUTSIDE_VALIDITY
    assert m[0] > m[1] and m[0] <= mw[0] and m[1] > mw[1]
    assert f"link 2 moment {m[1]:.2f} Nm exceeds its M_w = {mw[1]:.2f} Nm" in r.message


def test_a_shared_load_not_reported_has_no_deviation():
    """Two stretched-arm readings at unstable equilibria under the fitted load: no load, so no
    standard deviation either (the fit's and every reading's are NaN)."""
    robot = ia.prototype()
    qm = np.radians([[30.0, 30.0, 0.0], [30.0, 30.0, 0.1]])
    r = ES.estimate_shared_load(robot, qm, [[1.0, 2.0, 3.0]] * 2, 50, torque_sigma_Nm=None)
    assert r.status not in E.ANSWERED
    assert np.all(np.isnan(r.load_N)) and np.all(np.isnan(r.load_std_N))
    assert np.all(np.isnan(r.estimates.load_std_N))


def test_csv_counts_the_one_root_of_an_answered_reading_over_a_torque_limit():
    """A torque_limit reading is answered (its numbers are the model's): within M_w(p) it has
    one stable root, as a solved reading, and its n_candidates says 1."""
    from inflarm_opt.estimation.cli import CSV_HEADER, csv_lines

    robot = ia.prototype()
    rng = np.random.default_rng(5)
    qm = rng.uniform([-1.0, 0.3, 0.6], [1.0, 1.0, 1.8], (20, 3))
    tau = np.array([ia.simulate(robot, q, [0.0, 10.0, -15.0]).motor_torques_Nm for q in qm])
    limited = ia.Robot(motor_torque_limits_Nm=(30.0, 5.0, 30.0))
    batch, _ = E.estimate_batch(limited, qm, tau, 50)
    col = CSV_HEADER.index("n_candidates")
    rows = [line.rstrip("\n").split(",") for line in csv_lines(batch)]
    status = [str(s) for s in batch.status]
    assert {"solved", "torque_limit"} <= set(status)
    for s, valid, row in zip(status, batch.within_validity, rows):
        want = 1 if s in ("solved", "torque_limit") and valid else 0
        assert int(row[col]) == want, (s, row[col])


def test_one_reading_and_a_shared_load_take_the_verify_option(monkeypatch):
    """--verify casadi reaches a single reading and a shared load (it had been ignored there):
    their answers' checks run in the mode asked for, and the answers agree; an unknown mode is
    a TaskError naming ``verify``."""
    robot = ia.prototype()
    qm = np.array([[0.5, 0.3, 1.2], [0.2, 0.6, 1.0], [-0.3, 0.4, 1.5]])
    tau = np.array([ia.simulate(robot, q, [0.0, 10.0, -15.0]).motor_torques_Nm for q in qm])
    seen = []

    def spy(real):
        def evaluate(problem, robot, qm, tau, X, verify, atol):
            seen.append(verify)
            return real(problem, robot, qm, tau, X, verify, atol)
        return evaluate

    monkeypatch.setattr(E, "_evaluate", spy(E._evaluate))
    monkeypatch.setattr(ES, "_evaluate", spy(ES._evaluate))
    loads = {}
    for verify in ("numpy", "casadi"):
        seen.clear()
        one = ia.estimate(robot, qm[0], tau[0], 50, verify=verify)
        assert seen and set(seen) == {verify}
        seen.clear()
        sh = ES.estimate_shared_load(robot, qm, tau, 50, torque_sigma_Nm=0.02, verify=verify)
        assert seen[-1] == verify  # the answer's check (the guess's starts are CasADi's)
        assert one.ok and sh.ok and one.torque_residual_Nm <= 1e-9
        loads[verify] = (one.load_N, sh.load_N)
    for a, b in zip(*loads.values()):
        np.testing.assert_allclose(a, b, atol=1e-9)
        np.testing.assert_allclose(a, [0.0, 10.0, -15.0], atol=1e-6)
    for call in (lambda: ia.estimate(robot, qm[0], tau[0], 50, verify="sympy"),
                 lambda: ES.estimate_shared_load(robot, qm, tau, 50, verify="sympy")):
        with pytest.raises(TaskError, match="verify"):
            call()


def test_csv_within_validity_is_nan_without_an_answer_as_the_json_is_null():
    """The shipped log's unobservable readings (the elbow straightens near t = 20 s) have no
    answer to judge: within_validity is nan in the CSV (it had been 0), null in the JSON."""
    from inflarm_opt.estimation.cli import CSV_HEADER, csv_lines

    robot = ia.prototype()
    qm = np.array([[0.5, 0.3, 1.2], [0.2, 0.6, 1e-9]])  # the second: the elbow straight
    tau = np.array([ia.simulate(robot, qm[0], [0.0, 10.0, -15.0]).motor_torques_Nm,
                    [0.0, 1.0, 0.0]])
    batch, _ = E.estimate_batch(robot, qm, tau, 50)
    col = CSV_HEADER.index("within_validity")
    rows = [line.rstrip("\n").split(",") for line in csv_lines(batch)]
    assert str(batch.status[0]) == "solved" and rows[0][col] == "1"
    assert str(batch.status[1]) not in E.ANSWERED, batch.status[1]
    assert rows[1][col] == "nan"


def test_a_reading_flagged_alone_is_shaded_in_the_log_figure():
    """A log whose middle reading is unobservable: its band spans halfway to its neighbours
    (t = 1.5 to 2.5 s); fill_between(step="mid") had drawn nothing for a lone flag."""
    from matplotlib.collections import PolyCollection

    from inflarm_opt.estimation.plot import plot_estimate_log

    qm = np.radians([[30, 30, 60]] * 5)
    qm[2] = np.radians([10, 20, 0.2])
    tau = np.array([[4.857, -13.227, -4.050]] * 5)
    tau[2] = [1, 2, 0.01]
    log = E.estimate_log(ia.Robot(), np.arange(5.0), qm, tau, 50.0, progress=False).estimates
    assert [str(s) for s in log.status].count("unobservable") == 1
    fig = plot_estimate_log(np.arange(5.0), log)
    bands = [c for c in fig.axes[0].collections if isinstance(c, PolyCollection)
             and c.get_label() == "unobservable"]
    assert len(bands) == 1
    (box,) = bands[0].get_paths()
    x = box.vertices[:, 0]
    assert (x.min(), x.max()) == pytest.approx((1.5, 2.5))


@pytest.mark.parametrize("args, key", [((-1.0,), "torque_sigma_Nm"), ((0.0,), "torque_sigma_Nm"),
                                       ((0.1, -0.01), "angle_sigma_rad"),
                                       ((True,), "torque_sigma_Nm")])
def test_the_api_refuses_the_noise_a_task_file_refuses(args, key):
    with pytest.raises(TaskError, match=key):
        E.NoiseModel(*args)
