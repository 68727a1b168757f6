"""The article's iterative baseline (fixed point, CLIK) against the NLPs on the same model."""

import dataclasses
import json
import math

import numpy as np
import pytest

from inflarm_opt import baseline as bl
from inflarm_opt.cli import main
from inflarm_opt.compare.solve import (
    compare_estimate,
    compare_estimate_task,
    compare_pose,
    compare_trajectory,
    wrap_angle,
)
from inflarm_opt.core.io import to_json
from inflarm_opt.core.tasks import load_task
from inflarm_opt.estimation.solve import estimate, estimate_batch
from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.model.robot import Robot
from inflarm_opt.pose.solve import solve_pose
from inflarm_opt.trajectory.solve import solve_trajectory
from inflarm_opt.trajectory.task import resample_polyline

from .reference import (
    ARTICLE_LOAD_N,
    ATOL_BASELINE_LOAD_N,
    ATOL_MOTOR_RAD,
    PAPER_ESTIMATE_FILE,
    PAPER_ESTIMATE_LOG_FILE,
    PAPER_POSE_FILE,
    PAPER_TARGET_M,
    PAPER_TRAJECTORY_FILE,
    PROBLEMS,
    WIDE_PRESSURE_RANGE_KPA,
    equilibrium_reading,
    robot_with_k,
)

pytestmark = pytest.mark.tier3

#: The fixed point's own accuracy at its 1e-12 rad stopping tolerance.
ATOL_FIXED_POINT_RAD = 1e-10
ATOL_FIXED_POINT_N = 1e-8
#: CLIK runs in these tests stop at 1e-9 m so that motor angles are well inside 1e-6 rad.
TIGHT = bl.CLIKOptions(position_tolerance_m=1e-9,
                       fixed_point=bl.FixedPointOptions(backend="casadi"))
FAST_POSITION = dataclasses.replace(TIGHT, mode="position", gain_per_s=50.0)
#: A soft link (k = 10 Nm/rad) under the article's load: the fixed point stalls.
SOFT = robot_with_k(10.0)


@pytest.fixture(scope="module")
def paper():
    return solve_pose(Robot(), PAPER_TARGET_M, ARTICLE_LOAD_N)


# ----------------------------------------------------------------- the fixed point (Fig. 5)


def test_spring_fixed_point_matches_newton_and_the_nlp(robot, paper):
    fp = bl.spring_fixed_point(robot, paper.motor_angles_rad, ARTICLE_LOAD_N)
    assert fp.status == bl.CONVERGED and fp.ok
    assert fp.jacobian_evaluations == fp.iterations
    qk, _, ok = equilibrium(robot, paper.motor_angles_rad, ARTICLE_LOAD_N)
    assert ok
    np.testing.assert_allclose(fp.spring_angles_rad, qk, atol=ATOL_FIXED_POINT_RAD)
    np.testing.assert_allclose(fp.spring_angles_rad, paper.spring_angles_rad,
                               atol=ATOL_FIXED_POINT_RAD)
    np.testing.assert_allclose(fp.spring_torques_Nm, robot.params.k * qk,
                               atol=1e-8)


def test_estimation_fixed_point_round_trips_simulated_loads(robot, rng):
    """Simulate a load (Newton), read the motor torques, estimate the load back (Fig. 5)."""
    for _ in range(8):
        qm = rng.uniform([-np.pi, 0.3, -2.2], [np.pi, 1.4, -0.4])
        load = rng.uniform(-15, 15, 3)
        qk, tau = equilibrium_reading(robot, qm, load)
        est = bl.estimate_fixed_point(robot, qm, tau)
        assert est.status == bl.CONVERGED, est.message
        np.testing.assert_allclose(est.load_N, load, atol=ATOL_FIXED_POINT_N)
        np.testing.assert_allclose(est.spring_angles_rad, qk, atol=ATOL_FIXED_POINT_RAD)


def test_both_backends_evaluate_the_same_model(robot, paper):
    a = bl.spring_fixed_point(robot, paper.motor_angles_rad, ARTICLE_LOAD_N)
    b = bl.spring_fixed_point(robot, paper.motor_angles_rad, ARTICLE_LOAD_N,
                              bl.FixedPointOptions(backend="casadi"))
    assert a.iterations == b.iterations
    np.testing.assert_allclose(a.spring_angles_rad, b.spring_angles_rad, atol=1e-14)


def test_soft_link_fixed_point_stalls_where_newton_and_the_nlp_solve(paper):
    """k = 10 Nm/rad under the article's load: the iteration oscillates, Newton converges."""
    qm = bl.rigid_start(SOFT, PAPER_TARGET_M)
    fp = bl.spring_fixed_point(SOFT, qm, ARTICLE_LOAD_N)
    assert fp.status == bl.MAX_ITERATIONS and not fp.ok
    assert fp.step_rad > 0.1  # still jumping by tenths of a radian per pass
    _, q, ok = equilibrium(SOFT, qm, ARTICLE_LOAD_N)
    assert ok and np.max(np.abs(statics.equilibrium_residual(SOFT, q, ARTICLE_LOAD_N))) < 1e-9
    # the estimation fixed point on the same equilibrium runs away
    est = bl.estimate_fixed_point(SOFT, qm, statics.motor_load_torques(SOFT, q, ARTICLE_LOAD_N))
    assert est.status == bl.DIVERGED and not est.ok
    # the pose NLP finds only unstable equilibria on the target, and says so
    r = solve_pose(SOFT, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.status == "unstable_equilibrium", r.message
    assert r.verification.stiffness_margin_Nm_per_rad < 0


def test_softer_link_fixed_point_stalls_where_the_nlp_solves_a_stable_pose():
    """k = 20 Nm/rad: the article's loop stalls from the rigid start; the NLP's answer is a
    stable equilibrium, on which the same loop then converges (a cross-check)."""
    soft20 = robot_with_k(20.0, pressure_range_kPa=WIDE_PRESSURE_RANGE_KPA)
    fp = bl.spring_fixed_point(soft20, bl.rigid_start(soft20, PAPER_TARGET_M), ARTICLE_LOAD_N)
    assert fp.status == bl.MAX_ITERATIONS and not fp.ok
    r = solve_pose(soft20, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.ok, r.message
    assert r.verification.stiffness_margin_Nm_per_rad > 1.0
    again = bl.spring_fixed_point(soft20, r.motor_angles_rad, ARTICLE_LOAD_N)
    assert again.status == bl.CONVERGED
    np.testing.assert_allclose(again.spring_angles_rad, r.spring_angles_rad, atol=1e-9)
    # the CLIK's inner fixed point fails at its rigid start: a status, not an answer
    c = bl.clik_pose(soft20, PAPER_TARGET_M, ARTICLE_LOAD_N, TIGHT, near_rad=r.motor_angles_rad)
    assert c.status == bl.FIXED_POINT_FAILED and not c.ok
    assert "did not converge" in c.message


def test_heavy_load_on_soft_link_diverges_and_the_nlp_says_why():
    heavy = 2 * ARTICLE_LOAD_N
    qm = bl.rigid_start(SOFT, PAPER_TARGET_M)
    fp = bl.spring_fixed_point(SOFT, qm, heavy)
    assert fp.status == bl.DIVERGED and "diverged" in fp.message
    _, q, ok = equilibrium(SOFT, qm, heavy)  # the equilibrium exists: Newton finds it
    assert ok and np.max(np.abs(statics.equilibrium_residual(SOFT, q, heavy))) < 1e-9
    r = solve_pose(SOFT, PAPER_TARGET_M, heavy)
    assert not r.ok and r.message  # a status with its reason, never a silent answer


def test_singular_motor_jacobian_is_reported():
    """Stretched arm (elbow 0): J_m^T loses rank, the torques cannot give the load."""
    est = bl.estimate_fixed_point(Robot(), [0.0, 0.0, 0.0], [0.0, 1.0, 0.5])
    assert est.status == bl.SINGULAR and not np.any(np.isfinite(est.load_N))


# ----------------------------------------------------------------------- CLIK (Fig. 6)


@pytest.mark.tier1
def test_clik_step_is_eq_9_with_the_right_pseudo_inverse(robot, paper):
    """One Euler step equals dt * rows_m(pinv(J)) (v_d + K e) for both forms."""
    q = kin.assemble_joints(paper.motor_angles_rad, paper.spring_angles_rad)
    J = kin.geometric_jacobian(q, kin.flexible_dh(robot))
    v = np.array([0.01, -0.02, 0.03])
    for mode, Ju, v_full in (("6d", J, np.r_[v, 0, 0, 0]), ("position", J[:3], v)):
        run = bl._Run(robot, ARTICLE_LOAD_N[None], bl.CLIKOptions(mode=mode, dt_s=0.01),
                      paper.motor_angles_rad)
        assert run.advance(J, v)
        expect = paper.motor_angles_rad + 0.01 * (np.linalg.pinv(Ju) @ v_full)[[0, 1, 4]]
        np.testing.assert_allclose(run.qm, expect, atol=1e-13)


@pytest.mark.parametrize("mode", bl.MODES)
def test_clik_converges_to_the_nlp_answer(robot, paper, mode):
    opts = dataclasses.replace(TIGHT, mode=mode)
    c = bl.clik_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, opts,
                     near_rad=paper.motor_angles_rad)
    assert c.status == bl.REACHED and c.ok, c.message
    assert c.position_error_m[0] <= 1e-9 and c.error_m[-1] <= 1e-9
    gap = np.max(np.abs(wrap_angle(c.motor_angles_rad[0] - paper.motor_angles_rad)))
    assert gap <= ATOL_MOTOR_RAD
    np.testing.assert_allclose(c.spring_angles_rad[0], paper.spring_angles_rad,
                               atol=ATOL_MOTOR_RAD)
    # starts from the rigid IK of the NLP's branch; counters are consistent
    np.testing.assert_allclose(c.start_motor_angles_rad, paper.rigid_motor_angles_rad,
                               atol=1e-12)
    assert c.jacobian_evaluations == c.fixed_point_iterations >= c.steps
    assert c.fk_evaluations == c.steps + 1 == len(c.time_s)


def test_6d_form_runs_away_where_position_only_converges(robot):
    """The article's 6-D form: motor rows of a 7-joint pseudo-inverse that also asks for zero
    angular velocity. At this target its loop matrix has an eigenvalue with negative real part:
    the run diverges at any gain, while the position-only form converges."""
    target = [0.6, -0.3, 0.0]
    r = solve_pose(robot, target, ARTICLE_LOAD_N)
    six = bl.clik_pose(robot, target, ARTICLE_LOAD_N, TIGHT, near_rad=r.motor_angles_rad)
    assert six.status == bl.DIVERGED and not six.ok
    assert not np.any(np.isfinite(six.motor_angles_rad))  # no answer is reported
    pos = bl.clik_pose(robot, target, ARTICLE_LOAD_N, FAST_POSITION,
                       near_rad=r.motor_angles_rad)
    assert pos.status == bl.REACHED, pos.message
    assert np.max(np.abs(wrap_angle(pos.motor_angles_rad[0] - r.motor_angles_rad))) \
        <= ATOL_MOTOR_RAD


def test_clik_statuses(robot):
    capped = dataclasses.replace(TIGHT, max_steps=5)
    c = bl.clik_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, capped)
    assert c.status == bl.NOT_REACHED and "after 5 steps" in c.message
    assert c.position_error_m[0] > 1e-9  # where it stopped, flagged, not an answer
    far = bl.clik_pose(robot, [2.0, 0.0, 0.0], ARTICLE_LOAD_N, TIGHT)
    assert far.status == bl.NOT_REACHED and "reach" in far.message
    with pytest.raises(ValueError):
        bl.CLIKOptions(mode="4d")
    with pytest.raises(ValueError):
        bl.CLIKOptions(gain_per_s=-1.0)
    with pytest.raises(ValueError):
        bl.FixedPointOptions(max_iterations=0)


def test_clik_path_settles_on_every_sample_and_tracking_lags(robot):
    path = PAPER_TARGET_M + np.outer(np.linspace(0, 0.05, 4), [0.0, 1.0, 0.0])
    c = bl.clik_path(robot, path, ARTICLE_LOAD_N, FAST_POSITION)
    assert c.status == bl.REACHED and np.all(c.position_error_m <= 1e-9)
    for i, t in enumerate(path):
        r = solve_pose(robot, t, ARTICLE_LOAD_N, initial_guess=None)
        assert np.max(np.abs(wrap_angle(c.motor_angles_rad[i] - r.motor_angles_rad))) \
            <= ATOL_MOTOR_RAD
    lag = bl.clik_path(robot, path, ARTICLE_LOAD_N, dataclasses.replace(FAST_POSITION,
                                                                         settle=False))
    assert lag.status == bl.NOT_REACHED and np.all(np.isfinite(lag.position_error_m))
    assert np.max(lag.position_error_m) > 1e-6


def test_results_serialize(robot, paper):
    c = bl.clik_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, FAST_POSITION)
    data = json.loads(to_json(c))
    assert data["status"] == "reached" and len(data["error_m"]) == c.steps + 1
    fp = json.loads(to_json(bl.spring_fixed_point(robot, paper.motor_angles_rad,
                                                  ARTICLE_LOAD_N)))
    assert fp["status"] == "converged" and "jacobian" not in fp


# --------------------------------------------------------------------- compare, the CLI


def test_compare_pose_measures_both_methods_on_the_model(robot):
    task = load_task(PAPER_POSE_FILE)
    s = task.spec
    c = compare_pose(task.robot, s.target_m, s.load_N, s.safety_factor, clik_options=TIGHT,
                     modes=bl.MODES)
    nlp, six, pos = c.methods
    assert c.ok and nlp.ok and six.ok and pos.ok
    for m in (six, pos):
        assert c.agreement[m.method]["motor_angles_rad"] <= ATOL_MOTOR_RAD
        assert m.ee_error_m <= 1e-9 and m.equilibrium_residual_Nm <= 1e-9
        assert m.min_pressure_kPa == pytest.approx(nlp.min_pressure_kPa, rel=1e-5)
        assert m.jacobian_evaluations > m.iterations > 0
    assert nlp.ee_error_m <= 1e-9 and nlp.equilibrium_residual_Nm <= 1e-9


def test_every_row_measures_the_floor_and_a_baseline_under_it_says_so():
    """The article's loops do not know the floor: each row gives its lowest clearance, and a
    CLIK that converges with the elbow under the floor keeps its status, its message saying
    by how much (it had read "reached" beside an NLP that refused that pose)."""
    from inflarm_opt.compare.solve import _clik_summary

    ground = load_task(PROBLEMS / "ground_pose.yaml").robot
    target, load = [0.3, 0.1, 0.4], [0.0, 0.0, -5.0]
    c = compare_pose(ground, target, load, modes=("position",))
    nlp, clik = c.methods
    assert nlp.ok and clik.ok
    assert nlp.floor_clearance_m == pytest.approx(c.nlp_result.verification.floor_clearance_m,
                                                  abs=1e-12)
    assert clik.floor_clearance_m == pytest.approx(nlp.floor_clearance_m, abs=1e-5)
    assert "floor" not in clik.message
    assert json.loads(to_json(c))["methods"][1]["floor_clearance_m"] == clik.floor_clearance_m
    # the elbow-down branch, its elbow 0.137 m under the shoulder, with the floor at -0.1 m
    (_, down), = [(n, q) for n, q in kin.rigid_ik(ground, target) if n.endswith("elbow down")
                  and n.startswith("shoulder front")]
    run = bl.clik_pose(ground, target, load, bl.CLIKOptions(mode="position"), near_rad=down)
    assert run.ok
    q = ground.structure.assemble(run.motor_angles_rad[0], run.spring_angles_rad[0])
    low = float(np.min(kin.frame_array(q, kin.flexible_dh(ground))[2:, 2, 3]))
    assert low < -0.13
    m = _clik_summary(dataclasses.replace(ground, floor_z_m=-0.1), run, 1.0, True)
    assert m.status == run.status and m.floor_clearance_m == pytest.approx(low + 0.1, abs=1e-12)
    assert f"passes {-(low + 0.1):.3g} m through the floor" in m.message
    bare = compare_pose(dataclasses.replace(ground, floor_z_m=None), target, load,
                        modes=("position",))
    assert all(r.floor_clearance_m is None for r in bare.methods)


def test_a_failed_table_pose_is_compared_at_the_k_of_its_own_answer():
    """A k(p) robot whose pose is pressure_exceeded has no operating pressure: the rows are
    measured, and the CLIK run, at the k its answer is in equilibrium at (k(hi) here), not at
    the table's mean k (the NLP's row had shown a residual of 0.16 Nm and the CLIK had
    reached another pose)."""
    from inflarm_opt.model.robot import Link
    from inflarm_opt.model.stiffness import StiffnessTable

    t = StiffnessTable((10.0, 20.0, 30.0), (60.0, 80.0, 100.0), None)
    robot = Robot(links=(Link(stiffness_table=t),) * 2, pressure_range_kPa=(10.0, 30.0))
    task = load_task(PAPER_POSE_FILE).spec
    c = compare_pose(robot, task.target_m, task.load_N, clik_options=TIGHT, modes=("position",))
    nlp, pos = c.methods
    assert nlp.status == "pressure_exceeded" and pos.ok
    assert nlp.equilibrium_residual_Nm <= 1e-9
    assert c.agreement[pos.method]["motor_angles_rad"] <= ATOL_MOTOR_RAD
    assert pos.min_pressure_kPa == pytest.approx(nlp.min_pressure_kPa, rel=1e-5)


def test_cli_compare_pose_writes_json_and_plot(tmp_path, capsys):
    out, png = tmp_path / "c.json", tmp_path / "c.png"
    assert main(["compare", str(PAPER_POSE_FILE), "--backend", "casadi", "--json", str(out),
                 "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "NLP (Newton)" in text and "CLIK 6d" in text and "CLIK position" in text
    data = json.loads(out.read_text())
    assert [m["method"] for m in data["methods"]] == ["NLP (Newton)", "CLIK 6d",
                                                      "CLIK position"]
    assert all(m["status"] in ("solved", "reached") for m in data["methods"])
    assert data["settings"]["position_tolerance_m"] == 1e-6
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_cli_compare_failed_nlp_exits_1_and_keeps_only_the_diagnosis(tmp_path, capsys):
    task = tmp_path / "far.yaml"
    task.write_text("task:\n  kind: pose\n  target_m: [1.5, 0, 0]\n  load_N: [0, 0, -1]\n")
    out, fig = tmp_path / "c.json", tmp_path / "c.png"
    assert main(["compare", str(task), "--clik-mode", "position", "--json", str(out),
                 "--plot", str(fig)]) == 1
    assert "unreachable" in capsys.readouterr().out and not fig.exists()
    assert "unreachable" in out.read_text()
    assert main(["compare", str(PAPER_POSE_FILE), "--gain", "-2"]) == 2


def test_compare_solves_at_the_nominal_k_and_says_so(tmp_path, capsys):
    """A robot with a stiffness spread and a robust pose task: compare solves both methods at
    the nominal k (the NLP row had timed the spread's analysis, 0.4 s against 15 ms, and took
    ``robust: true`` silently), with a note on stderr; the answer is the nominal robot's."""
    task = tmp_path / "rb.yaml"
    task.write_text("robot:\n  stiffness_uncertainty: {sigma_Nm_per_rad: 4}\ntask:\n"
                    "  kind: pose\n  target_m: [0.6, 0.2, 0.4]\n  load_N: [0, 5, -10]\n"
                    "  robust: true\n")
    out = tmp_path / "c.json"
    assert main(["compare", str(task), "--clik-mode", "position", "--json", str(out)]) == 0
    err = capsys.readouterr().err
    assert "note: robust: true and the robot's stiffness_uncertainty are not used" in err
    nominal = solve_pose(Robot(), [0.6, 0.2, 0.4], [0, 5, -10])
    c = compare_pose(load_task(task).robot, [0.6, 0.2, 0.4], [0, 5, -10],
                     modes=("position",))
    assert c.nlp_result.uncertainty is None and c.nlp_result.robust is None
    assert np.max(np.abs(np.asarray(c.nlp_result.motor_angles_rad)
                         - nominal.motor_angles_rad)) < 1e-12
    d = json.loads(out.read_text())
    assert d["methods"][0]["min_pressure_kPa"] == pytest.approx(nominal.min_pressure_kPa,
                                                                rel=1e-9)


def test_compare_of_link_models_solves_both_at_the_nominal_k(capsys):
    """--link-model on a robot with a spread: the article model had kept it (its row timed the
    spread's analysis, the other's not), and the note spoke of a baseline that path lacks."""
    from inflarm_opt.compare.link_models import compare_link_models

    from .reference import PROBLEMS

    task = load_task(PROBLEMS / "pose_spread.yaml")
    assert task.robot.stiffness_uncertainty is not None
    c = compare_link_models(task, 3)
    assert c.results[0].uncertainty is None and c.results[1].uncertainty is None
    assert main(["compare", str(PROBLEMS / "pose_spread.yaml"), "--link-model", "3"]) == 0
    err = capsys.readouterr().err
    assert "solves both link models at the nominal k" in err and "baseline" not in err


# ------------------------------------------------------------------- trajectory, estimation


#: Position-only CLIK at its fastest: K dt = 2, the reference jumping to each sample.
JUMPING = dataclasses.replace(FAST_POSITION, gain_per_s=200.0, approach_time_s=0.01,
                              sample_time_s=0.01)


def test_clik_along_the_shipped_path_agrees_with_the_trajectory_nlp():
    task = load_task(PAPER_TRAJECTORY_FILE)
    c = compare_trajectory(task.robot, task.spec.targets_m, task.spec.loads_N,
                           clik_options=JUMPING, modes=("position",))
    nlp, pos = c.methods
    assert nlp.ok and pos.ok, (nlp.message, pos.message)
    assert len(pos.motor_angles_rad) == task.spec.samples
    assert c.agreement["CLIK position"]["motor_angles_rad"] <= ATOL_MOTOR_RAD
    assert pos.ee_error_m <= 1e-9 and pos.min_pressure_kPa == pytest.approx(
        nlp.min_pressure_kPa, rel=1e-5)


def test_clik_on_a_resampled_path_agrees_with_the_trajectory_nlp():
    task = load_task(PAPER_TRAJECTORY_FILE)
    targets = resample_polyline(task.spec.waypoints_m, 6)
    load = task.spec.loads_N[0]
    c = compare_trajectory(task.robot, targets, load, clik_options=TIGHT, modes=("position",))
    nlp, pos = c.methods
    assert nlp.ok and pos.ok, (nlp.message, pos.message)
    assert c.agreement["CLIK position"]["motor_angles_rad"] <= ATOL_MOTOR_RAD
    assert pos.ee_error_m <= 1e-9 and nlp.ee_error_m <= 1e-9
    assert pos.min_pressure_kPa == pytest.approx(nlp.min_pressure_kPa, rel=1e-5)
    # the NLP's own answer, sample by sample, is what the CLIK settled on
    r = solve_trajectory(task.robot, targets, load)
    np.testing.assert_allclose(wrap_angle(c.baseline_results[0].motor_angles_rad
                                          - r.motor_angles_rad), 0, atol=ATOL_MOTOR_RAD)


def test_estimation_nlp_and_fixed_point_agree_on_random_readings(robot, rng):
    qm = rng.uniform([-np.pi, 0.3, -2.2], [np.pi, 1.3, -0.4], (20, 3))
    loads = rng.uniform(-15, 15, (20, 3))
    tau = np.array([statics.motor_load_torques(robot, equilibrium(robot, a, f)[1], f)
                    for a, f in zip(qm, loads)])
    batch, _ = estimate_batch(robot, qm, tau, 60.0)
    assert batch.answered.all()
    for i in range(20):
        fp = bl.estimate_fixed_point(robot, qm[i], tau[i])
        assert fp.ok
        np.testing.assert_allclose(fp.load_N, batch.load_N[i], atol=ATOL_BASELINE_LOAD_N)
        np.testing.assert_allclose(fp.load_N, loads[i], atol=ATOL_BASELINE_LOAD_N)
        np.testing.assert_allclose(fp.spring_angles_rad, batch.spring_angles_rad[i],
                                   atol=ATOL_MOTOR_RAD)


def test_compare_estimate_on_the_shipped_reading():
    task = load_task(PAPER_ESTIMATE_FILE)
    s = task.spec
    c = compare_estimate(task.robot, s.motor_angles_rad, s.motor_torques_Nm, s.pressure_kPa,
                         true_load_N=s.true_load_N)
    nlp, fp = c.methods
    assert nlp.ok and fp.ok and fp.status == bl.CONVERGED
    assert c.agreement["fixed point"]["load_N"] <= ATOL_BASELINE_LOAD_N
    assert nlp.load_error_N <= ATOL_BASELINE_LOAD_N and fp.load_error_N <= ATOL_BASELINE_LOAD_N
    assert fp.jacobian_evaluations == fp.iterations > 0


@pytest.mark.slow
def test_fixed_point_agrees_with_the_nlp_on_the_shipped_log():
    task = load_task(PAPER_ESTIMATE_LOG_FILE)
    c = compare_estimate_task(task, fixed_point_options=bl.FixedPointOptions(backend="casadi"))
    nlp, fp = c.methods
    gap = c.agreement["fixed point"]
    assert nlp.ok and gap["readings_compared"] >= 0.9 * len(task.spec.motor_angles_rad)
    assert gap["load_N"] <= ATOL_BASELINE_LOAD_N and gap["spring_angles_rad"] <= ATOL_MOTOR_RAD
    # each error is over the readings the method answered: the NLP's miss the truth by the
    # readings' noise; the fixed point also "converges" on the readings the NLP rejects (an
    # unstable or ambiguous root), so its largest error is no smaller
    assert nlp.load_error_N < 5.0
    assert fp.load_error_N >= nlp.load_error_N - ATOL_BASELINE_LOAD_N


def test_soft_link_estimation_diverges_where_newton_estimates():
    """k = 10 Nm/rad, spring angles up to 0.87 rad: the fixed point runs away, Newton does not.
    (At the paper's pose target the soft arm has a second equilibrium with the same motor
    readings, 11 N from the truth; there the NLP returns that verified root.)"""
    qm = bl.rigid_start(SOFT, [0.8, 0.0, 0.3])
    _, tau = equilibrium_reading(SOFT, qm, ARTICLE_LOAD_N)
    r = estimate(SOFT, qm, tau, 60.0, true_load_N=ARTICLE_LOAD_N)
    assert r.status in ("solved", "outside_validity"), r.message
    assert r.load_error_N <= ATOL_BASELINE_LOAD_N
    c = compare_estimate(SOFT, qm, tau, 60.0, true_load_N=ARTICLE_LOAD_N)
    nlp, fp = c.methods
    assert fp.status == bl.DIVERGED and not fp.ok and fp.load_error_N == math.inf  # "n/a"
    assert np.all(np.isnan(fp.load_N))  # its last iterate is no estimate
    assert nlp.status == r.status


@pytest.mark.parametrize("path", [pytest.param(PAPER_TRAJECTORY_FILE, marks=pytest.mark.slow),
                                  PAPER_ESTIMATE_FILE], ids=lambda p: p.name)
def test_cli_compare_trajectory_and_estimate(path, tmp_path, capsys):
    out, png = tmp_path / "c.json", tmp_path / "c.png"
    assert main(["compare", str(path), "--clik-mode", "position", "--backend", "casadi",
                 "--json", str(out), "--plot", str(png)]) == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    assert data["ok"] and data["methods"][0]["status"] == "solved"
    assert data["methods"][1]["status"] in ("reached", "converged")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_clik_answer_outside_the_motor_limits_is_not_reached():
    """The CLIK does not enforce motor limits; an answer outside them is not reported as one."""
    limited = Robot(motor_limits_rad=((-0.5, 0.5), (0.0, 1.05), (-1.6, 0.0)))
    c = bl.clik_pose(limited, PAPER_TARGET_M, ARTICLE_LOAD_N, bl.CLIKOptions(mode="position"))
    assert c.status == bl.OUTSIDE_LIMITS and not c.ok
    assert "motor 2" in c.message
    free = bl.clik_pose(Robot(), PAPER_TARGET_M, ARTICLE_LOAD_N, bl.CLIKOptions(mode="position"))
    assert free.status == bl.REACHED


def test_a_failing_baseline_keeps_the_nlps_own_numbers():
    """Issue 17, item 2: the fixed point stopped after two passes fails; the NLP row still has
    its load error, residual and minimum pressure."""
    import numpy as np

    import inflarm_opt as ia
    from inflarm_opt.baseline.fixed_point import FixedPointOptions
    from inflarm_opt.compare.solve import compare_estimate

    robot, qm, f = ia.Robot(), np.radians([30.0, 30.0, 60.0]), [0.0, 10.0, -15.0]
    tau = ia.simulate(robot, qm, f).motor_torques_Nm
    c = compare_estimate(robot, qm, tau, 50.0, true_load_N=f,
                         fixed_point_options=FixedPointOptions(max_iterations=2))
    nlp, fp = c.methods
    assert nlp.status == "solved" and fp.status != "converged"
    assert nlp.load_error_N <= 1e-9 and nlp.equilibrium_residual_Nm <= 1e-9
    assert nlp.min_pressure_kPa == pytest.approx(ia.estimate(robot, qm, tau, 50.0)
                                                 .min_pressure_kPa, rel=1e-9)
    assert fp.load_error_N is None or not fp.load_error_N < 1e-9


def test_a_log_axis_under_a_decade_labels_its_ticks_with_their_values():
    """Ticks at 1.05e-6 and 1.35e-6 had read "1e-6" and "1.3e-6" (two digits): 5 % off."""
    import matplotlib.pyplot as plt

    from inflarm_opt.compare.plot import _log_ticks

    fig, ax = plt.subplots()
    ax.semilogy([0, 1], [7.6e-7, 1.5e-6])
    _log_ticks(ax)
    fig.canvas.draw()
    lo, hi = ax.get_ylim()
    fmt = ax.yaxis.get_major_formatter()
    ticks = [v for v in ax.get_yticks() if lo <= v <= hi]
    assert len(ticks) >= 3
    for v in ticks:
        assert float(fmt(v, 0)) == pytest.approx(v, rel=1e-3), (v, fmt(v, 0))
    plt.close(fig)


def test_a_clik_step_too_small_for_its_moves_is_bad_input():
    """dt = 1e-300 s made the reference's approach 5e299 Euler steps (the run never ended):
    a move of more than MAX_EULER_STEPS steps, or a max_steps above it, is refused naming the
    option; the largest step counts allowed are accepted."""
    from inflarm_opt.baseline.clik import MAX_EULER_STEPS, CLIKOptions
    from inflarm_opt.core.errors import TaskError

    with pytest.raises(TaskError, match=r"dt_s must be large enough .*approach_time_s / dt_s"
                                        r" = 5e\+299"):
        CLIKOptions(dt_s=1e-300)
    with pytest.raises(TaskError, match="sample_time_s / dt_s"):
        CLIKOptions(dt_s=1e-7, approach_time_s=0.05, sample_time_s=1.0)
    with pytest.raises(TaskError, match="max_steps must be between 1 and 1,000,000"):
        CLIKOptions(max_steps=MAX_EULER_STEPS + 1)
    ok = CLIKOptions(dt_s=0.5 / MAX_EULER_STEPS, max_steps=MAX_EULER_STEPS)
    assert ok.max_steps == MAX_EULER_STEPS


@pytest.mark.parametrize("argv, option", [(["--dt", "0"], "--dt"), (["--gain", "0"], "--gain"),
                                          (["--tolerance", "0"], "--tolerance"),
                                          (["--max-steps", "2000000"], "--max-steps")])
def test_a_bad_clik_option_is_named_by_the_option(argv, option, capsys):
    """The message names the command line's option and points to --help (it had named the
    CLIKOptions field: dt_s, gain_per_s, position_tolerance_m)."""
    assert main(["compare", str(PAPER_POSE_FILE), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"command line: {option}: must be" in err and "(see inflarm compare --help)" in err
    assert "dt_s must" not in err and "gain_per_s" not in err


def test_compare_of_an_estimate_task_solves_it_with_the_tasks_settings(tmp_path, monkeypatch):
    """The NLP side of compare gets the task's ambiguity_seeds and noise, as estimate does
    (it had run the default 12 starts and no noise model)."""
    import inflarm_opt.estimation.solve as es
    from inflarm_opt.compare.solve import compare_estimate_task

    seen, real = [], es.estimate_batch
    monkeypatch.setattr(es, "estimate_batch", lambda *a, **kw: seen.append(kw) or real(*a, **kw))
    task = tmp_path / "e.yaml"
    task.write_text("task: {kind: estimate, motor_angles_deg: [30, 30, 60],"
                    " motor_torques_Nm: [3.19, -13.40, -5.39], pressure_kPa: 50,"
                    " ambiguity_seeds: 2, max_condition_number: 50,"
                    " noise: {torque_sigma_Nm: 0.05}}\n")
    c = compare_estimate_task(load_task(task))
    assert c.nlp.ok and len(seen) == 1
    kw = seen[0]
    assert kw["ambiguity_seeds"] == 2 and kw["max_condition_number"] == 50
    assert kw["noise"].torque_sigma_Nm == 0.05


SOFT20 = "robot:\n  spring_stiffness_Nm_per_rad: 20\n  pressure_range_kPa: [10, 200]\n"


@pytest.mark.parametrize("task", [
    "task: {kind: pose, target_m: [0.7, 0.4, 0.5], load_N: [0, 10, -15]}\n",
    "task: {kind: trajectory, start_m: [0.7, 0.4, 0.5], end_m: [0.7, 0.3, 0.5], samples: 3,"
    " load_N: [0, 10, -15]}\n"], ids=["pose", "trajectory"])
def test_compare_draws_a_figure_when_every_clik_fails_at_its_start(task, tmp_path, capsys):
    """k = 20 Nm/rad: the CLIK's first fixed point stalls (fixed_point_failed), so no CLIK has
    a history; the figure had failed on an empty log axis (exit 3, nothing written)."""
    path, png, out = tmp_path / "soft.yaml", tmp_path / "c.png", tmp_path / "c.json"
    path.write_text(SOFT20 + task)
    assert main(["compare", str(path), "--plot", str(png), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["methods"][0]["status"] == "solved"
    assert all(m["status"] == "fixed_point_failed" for m in data["methods"][1:])
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_a_fixed_point_that_does_not_converge_gives_no_load(tmp_path, capsys):
    """At k = 20 and 100 kPa the fixed point stops at its iteration limit on the NLP's own
    reading: its last iterate (26 N off) had been reported as its load and drawn as one."""
    path, png, out = tmp_path / "one.yaml", tmp_path / "c.png", tmp_path / "c.json"
    path.write_text(SOFT20 + "task:\n  kind: estimate\n  pressure_kPa: 100\n"
                    "  motor_angles_deg: [-39.80720061525545, 94.87411781495395,"
                    " -69.97753272116618]\n"
                    "  motor_torques_Nm: [7.000000000000002, -1.0238635286238602,"
                    " -0.5234056239232885]\n  true_load_N: [0, 10, -15]\n")
    assert main(["compare", str(path), "--plot", str(png), "--json", str(out)]) == 0
    nlp, fp = json.loads(out.read_text())["methods"]
    assert nlp["status"] == "solved" and fp["status"] == bl.MAX_ITERATIONS
    np.testing.assert_allclose(nlp["load_N"], [0, 10, -15], atol=1e-9)
    assert fp["load_N"] == [None] * 3 and fp["load_error_N"] is None
    row = next(line for line in capsys.readouterr().out.splitlines()
               if line.startswith("fixed point "))
    assert row.split()[7] == "n/a"  # the load error: no answer (not "-", no such figure)


def test_compare_names_a_task_dt_s_the_clik_cannot_step_through(tmp_path, capsys):
    path = tmp_path / "slow.yaml"
    path.write_text("task: {kind: trajectory, start_m: [0.9, -0.3, 0.3], end_m: [0.9, -0.29,"
                    " 0.3], speed_m_per_s: 0.00001, dt_s: 20000, load_N: [0, 10, -15]}\n")
    assert main(["compare", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"{path}: task.dt_s:" in err and "20000 s" in err and "--dt" in err


def test_a_comparison_is_a_result_with_the_nlps_status():
    """ia.compare's Comparison had no raise_for_status and no status or message in its
    to_dict, against the README's "every result derives from ia.Result"."""
    import inflarm_opt as ia

    c = ia.compare(load_task(PAPER_POSE_FILE))
    assert isinstance(c, ia.Result) and c.raise_for_status() is c
    d = c.to_dict()
    assert d["status"] == "solved" == str(c.status) and d["message"] == c.nlp.message
    far = load_task(PAPER_POSE_FILE)
    far = dataclasses.replace(far, spec=dataclasses.replace(far.spec, target_m=(1.5, 0.0, 0.0)))
    bad = ia.compare(far, modes=("position",))
    assert bad.status == "unreachable" and not bad.ok
    with pytest.raises(ia.InfeasibleTask, match="the arm reaches"):
        bad.raise_for_status()
