"""Issue 3: the trajectory NLP (one solve over all samples, one shared pressure). (Bad
trajectory task files: test_bad_input.py.)"""

import csv
import json
import math

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.cli import main
from inflarm_opt.core import results as R
from inflarm_opt.core.errors import InfeasibleTask
from inflarm_opt.core.status import Status
from inflarm_opt.core.tasks import load_task
from inflarm_opt.core.verify import ATOL_EQUILIBRIUM_NM, ATOL_POSITION_M, verify_pose
from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model.robot import Robot, prototype
from inflarm_opt.pose.solve import solve_pose, wrap_angle
from inflarm_opt.trajectory.problem import build_trajectory_nlp, unpack
from inflarm_opt.trajectory.solve import path_guess, solve_trajectory
from inflarm_opt.trajectory.task import resample_polyline

from .reference import (
    ARTICLE_LOAD_N,
    ARTICLE_PEAK_MOMENT_NM,
    ARTICLE_PEAK_PRESSURE_KPA,
    ARTICLE_RECOMMENDED_KPA,
    ATOL_MOTOR_RAD,
    PAPER_TARGET_M,
    PAPER_TRAJECTORY_FILE,
    WIDE_PRESSURE_RANGE_KPA,
    robot_with_k,
    write_trajectory_task,
)

pytestmark = pytest.mark.tier3

START_M, END_M = [0.9, -0.3, 0.3], [0.5, 0.6, 0.7]
#: The issue's tolerance for p_min against its formula (motor angles: ATOL_MOTOR_RAD).
RTOL_PRESSURE = 1e-3
#: Two solves of the same well-posed NLP (different Hessian, weight) agree to this.
ATOL_SAME_ANSWER = 1e-9


def line(n, start=START_M, end=END_M):
    return np.linspace(start, end, n)


@pytest.fixture(scope="module")
def paper_run():
    targets = line(15)
    return targets, solve_trajectory(Robot(), targets, ARTICLE_LOAD_N)


def test_every_sample_equals_the_pose_nlp(paper_run):
    targets, r = paper_run
    assert r.status == R.SOLVED, r.message
    pose_pressures = []
    for i, t in enumerate(targets):
        pose = solve_pose(Robot(), t, ARTICLE_LOAD_N)
        assert pose.ok, pose.message
        branches = [pose.motor_angles_rad] + [a.motor_angles_rad for a in pose.alternatives]
        gap = min(np.max(np.abs(wrap_angle(b - r.motor_angles_rad[i]))) for b in branches)
        assert gap <= ATOL_MOTOR_RAD, (i, gap)
        if np.max(np.abs(wrap_angle(pose.motor_angles_rad - r.motor_angles_rad[i]))) < 1e-6:
            np.testing.assert_allclose(r.spring_angles_rad[i], pose.spring_angles_rad,
                                       atol=ATOL_MOTOR_RAD)
            pose_pressures.append(pose.min_pressure_kPa)
    assert len(pose_pressures) == len(targets)  # the path stays on the poses' best branch
    # the shared pressure is the largest of the per-sample requirements
    assert r.min_pressure_kPa == pytest.approx(max(pose_pressures), rel=1e-9)


@pytest.mark.parametrize("sf", [1.0, 1.25])
def test_min_pressure_is_the_wrinkling_formula(sf):
    r = solve_trajectory(Robot(), line(12), ARTICLE_LOAD_N, sf)
    assert r.ok, r.message
    radius = Robot().links[r.peak_link - 1].radius_m
    formula_kPa = 4 * r.peak_moment_Nm * sf / (math.pi**2 * radius**3) / 1e3
    assert r.min_pressure_kPa == pytest.approx(formula_kPa, rel=RTOL_PRESSURE)
    assert r.peak_moment_Nm == pytest.approx(float(r.link_moments_Nm.max()), rel=1e-12)
    assert r.link_moments_Nm[r.peak_sample, r.peak_link - 1] == r.peak_moment_Nm
    assert r.pressure_kPa == pytest.approx(r.min_pressure_kPa, rel=1e-8)  # above 10 kPa
    assert r.recommended_pressure_kPa == (50.0 if sf == 1.0 else 60.0)


def test_every_sample_is_verified_and_reaches_its_target(paper_run):
    targets, r = paper_run
    assert r.verification.ok and len(r.verification.samples) == len(targets)
    assert all(s["verified"] for s in r.to_dict()["samples"])
    for i in range(0, len(targets), 4):
        q = kin.assemble_joints(r.motor_angles_rad[i], r.spring_angles_rad[i])
        v = verify_pose(Robot(), q, r.pressure_kPa, targets[i], ARTICLE_LOAD_N)
        assert v.ok, v.failures()
        # the independent forward simulator lands the commanded motors on the target
        _, q_sim, ok = equilibrium(Robot(), r.motor_angles_rad[i], ARTICLE_LOAD_N)
        assert ok
        np.testing.assert_allclose(q_sim, q, atol=1e-9)
    assert np.max(np.linalg.norm(r.ee_position_m - targets, axis=1)) <= ATOL_POSITION_M


def test_rigid_angles_are_the_nearest_rigid_branch(paper_run):
    targets, r = paper_run
    for i in (0, len(targets) - 1):
        rigid_fk = kin.forward_kinematics(r.rigid_motor_angles_rad[i], kin.rigid_dh(Robot()))
        np.testing.assert_allclose(rigid_fk, targets[i], atol=1e-12)
    gap = np.abs(r.motor_angles_rad - r.rigid_motor_angles_rad)
    assert 0.01 < gap.max() < 0.2  # a few degrees of compensation, as in the article's Fig. 11


@pytest.mark.parametrize("robot,load,needs_kPa", [
    (Robot(pressure_range_kPa=(10.0, 30.0)), ARTICLE_LOAD_N, 42.66),
    (Robot(), 3 * ARTICLE_LOAD_N, None),
])
def test_overloaded_path_is_pressure_exceeded(robot, load, needs_kPa):
    r = solve_trajectory(robot, line(10), load)
    assert r.status == R.PRESSURE_EXCEEDED and not r.ok
    assert r.min_pressure_kPa > robot.pressure_range_kPa[1]
    assert f"{r.min_pressure_kPa:.2f} kPa" in r.message
    if needs_kPa is not None:
        assert r.min_pressure_kPa == pytest.approx(needs_kPa, abs=0.01)
    assert r.recommended_pressure_kPa is None
    assert r.verification.ok is False  # the pressure is outside the robot's range
    with pytest.raises(InfeasibleTask):
        r.raise_for_status()


def test_unreachable_sample_is_named():
    r = solve_trajectory(Robot(), line(9, end=[1.5, 0.6, 0.7]), ARTICLE_LOAD_N)
    assert r.status == R.UNREACHABLE
    first = next(i for i, t in enumerate(line(9, end=[1.5, 0.6, 0.7]))
                 if np.linalg.norm(t) > Robot().reach_m)
    assert f"sample {first} " in r.message
    json.dumps(r.to_dict(), allow_nan=False)


def test_joint_limits_status():
    robot = Robot(motor_limits_rad=((-3.0, 3.0), (-3.0, 3.0), (-0.5, 0.5)))
    r = solve_trajectory(robot, line(8), ARTICLE_LOAD_N)
    assert r.status == R.JOINT_LIMITS and "sample 0" in r.message


def test_hessian_shortcut_and_smoothness_do_not_change_the_answer():
    robot, targets = Robot(), line(10)
    loads = np.tile(ARTICLE_LOAD_N, (10, 1))
    x0, _ = path_guess(robot, targets, loads)
    answers = []
    for exact, w in ((False, 1e-2), (True, 1e-2), (False, 0.0), (False, 10.0)):
        nlp = build_trajectory_nlp(robot, 10, exact_hessian=exact)
        x, stats, _ = nlp.solve(x0, robot, targets, loads, 1.0, nlp.bounds(robot), w)
        assert stats["success"], stats["return_status"]
        answers.append(unpack(x))
    for Q, p in answers[1:]:
        np.testing.assert_allclose(Q, answers[0][0], atol=ATOL_SAME_ANSWER)
        assert p == pytest.approx(answers[0][1], abs=ATOL_SAME_ANSWER)


def test_equilibrium_residuals_are_tight(paper_run):
    _, r = paper_run
    assert r.verification.worst("equilibrium_residual_Nm") <= ATOL_EQUILIBRIUM_NM


# ------------------------------------------------------------------------ tasks and CLI


@pytest.mark.tier1
def test_polyline_is_resampled_by_arc_length(tmp_path):
    pts = resample_polyline([[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 2, 0]], 7)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), 0.5, atol=1e-12)
    task = load_task(write_trajectory_task(tmp_path, "waypoints_m: [[0.9, -0.3, 0.3], "
                                           "[0.7, 0.2, 0.5],\n    [0.5, 0.6, 0.7]]\n"
                                           "speed_m_per_s: 0.1\ndt_s: 0.05\nload_N: [0, 10, -15]"))
    s = task.spec
    steps = np.linalg.norm(np.diff(s.targets_m, axis=0), axis=1)
    assert s.samples == math.ceil(s.length_m / 0.005) + 1
    assert steps.max() <= 0.005
    # equal arc-length steps: every chord but the one across the corner is a full step
    np.testing.assert_allclose(np.sort(steps)[1:], s.length_m / (s.samples - 1), rtol=1e-9)
    assert s.loads_N.shape == (s.samples, 3) and s.dt_s == 0.05


def test_paper_trajectory_cli_outputs(tmp_path, capsys):
    out = tmp_path / "r.json"
    table = tmp_path / "r.csv"
    prefix = tmp_path / "fig"
    code = main(["trajectory", str(PAPER_TRAJECTORY_FILE), "--json", str(out),
                 "--csv", str(table), "--plot", str(prefix)])
    assert code == 0, capsys.readouterr().err
    assert "peak moment" in capsys.readouterr().out
    d = json.loads(out.read_text())
    for k in ("status", "min_pressure_kPa", "recommended_pressure_kPa", "peak_moment_Nm",
              "peak_sample", "peak_link", "solver", "samples"):
        assert k in d, k
    assert d["status"] == "solved" and len(d["samples"]) == 101
    for k in ("target_m", "motor_angles_rad", "rigid_motor_angles_rad", "spring_angles_rad",
              "ee_position_m", "link_moments_Nm"):
        assert k in d["samples"][0], k
    # the article's example: 17.51 Nm on link 1, 42.65 kPa, 50 kPa the lowest tested cover
    assert d["peak_moment_Nm"] == pytest.approx(ARTICLE_PEAK_MOMENT_NM, abs=0.01)
    assert d["peak_link"] == 1
    assert d["min_pressure_kPa"] == pytest.approx(ARTICLE_PEAK_PRESSURE_KPA, abs=0.02)
    assert d["recommended_pressure_kPa"] == ARTICLE_RECOMMENDED_KPA
    rows = list(csv.reader(table.open()))
    assert rows[0][:4] == ["sample", "target_x_m", "target_y_m", "target_z_m"]
    assert len(rows[0]) == 19 and all(h.endswith(("_m", "_rad", "_Nm")) for h in rows[0][1:])
    assert len(rows) == 102
    np.testing.assert_allclose([float(v) for v in rows[-1][4:7]],
                               d["samples"][-1]["motor_angles_rad"], rtol=1e-15)
    for name in ("arm", "motors", "moments"):
        assert (tmp_path / f"fig_{name}.png").stat().st_size > 10_000


def test_failed_cli_run_keeps_only_the_diagnosis(tmp_path):
    task = tmp_path / "t.yaml"
    body = PAPER_TRAJECTORY_FILE.read_text().split("task:")[1]
    task.write_text("robot:\n  pressure_range_kPa: [10, 30]\ntask:" + body)
    out = tmp_path / "r.json"
    assert main(["trajectory", str(task), "--json", str(out), "--csv",
                 str(tmp_path / "r.csv")]) == 1
    assert not (tmp_path / "r.csv").exists()  # only the diagnosis is kept
    d = json.loads(out.read_text())
    assert d["status"] == "pressure_exceeded" and d["min_pressure_kPa"] > 30


def test_trajectory_ending_out_of_reach_under_load_is_unreachable():
    targets = np.linspace([1.0, 0, 0.3], [1.2, 0, 0], 20)
    r = solve_trajectory(prototype(), targets, ARTICLE_LOAD_N)
    assert r.status == R.UNREACHABLE
    assert "sample 19" in r.message and "no closer than" in r.message


def test_trajectory_with_motor_limits_not_centred_on_zero():
    robot = Robot(motor_limits_rad=((0.0, 2 * math.pi), (-math.pi / 2, math.pi / 2), (-2.6, 2.6)))
    r = solve_trajectory(robot, np.linspace([-0.7, -0.4, 0.5], [-0.6, -0.5, 0.4], 20),
                         ARTICLE_LOAD_N)
    assert r.status == R.SOLVED, r.message
    assert np.all((r.motor_angles_rad[:, 0] >= 0) & (r.motor_angles_rad[:, 0] <= 2 * math.pi))


def test_too_soft_springs_give_unstable_equilibrium_not_solved():
    soft = robot_with_k(10.0, pressure_range_kPa=WIDE_PRESSURE_RANGE_KPA)
    r = solve_trajectory(soft, np.linspace(PAPER_TARGET_M, [0.65, 0.45, 0.5], 5), ARTICLE_LOAD_N)
    assert r.status != R.SOLVED
    assert r.status in (R.UNSTABLE, R.NOT_CONVERGED), r.message


def test_every_branch_is_tried_and_the_lowest_pressure_wins():
    """Elbow up is cheapest at sample 0 here, elbow down over the whole move."""
    robot = prototype()
    targets = np.linspace([0.5, 0.5, 0.2], [0.2, 0.6, 0.9], 21)
    r = solve_trajectory(robot, targets, ARTICLE_LOAD_N)
    assert r.ok and r.solver.solves >= 2
    # the answer is the minimum over branches: no single-branch run does better
    down = [a for a in solve_pose(robot, targets[0], ARTICLE_LOAD_N).alternatives
            if "elbow down" in a.branch][0]
    loads = np.tile(ARTICLE_LOAD_N, (21, 1))
    one = solve_trajectory(robot, targets, ARTICLE_LOAD_N,
                           initial_guess=path_guess(robot, targets, loads,
                                                    start_motor_rad=down.motor_angles_rad)[0])
    assert r.min_pressure_kPa <= one.min_pressure_kPa + 1e-9
    assert r.min_pressure_kPa == pytest.approx(43.2852, abs=1e-3)


def test_motor_limits_that_exclude_only_one_branch_still_solve():
    robot = Robot(motor_limits_rad=((-math.pi, math.pi), (-math.pi / 2, math.radians(60)),
                                    (-2.6, 2.6)))
    r = solve_trajectory(robot, np.linspace(START_M, END_M, 21), ARTICLE_LOAD_N)
    assert r.status == R.SOLVED, r.message
    assert np.all(r.motor_angles_rad[:, 1] <= math.radians(60) + 1e-9)


def test_a_speed_gives_every_sample_its_time(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text("task: {kind: trajectory, start_m: [0.9, -0.3, 0.3], end_m: [0.5, 0.6, 0.7],"
                    " speed_m_per_s: 0.2, dt_s: 0.1, load_N: [0, 10, -15]}\n")
    out, table = tmp_path / "r.json", tmp_path / "r.csv"
    assert main(["trajectory", str(task), "--json", str(out), "--csv", str(table), "--plot",
                 str(tmp_path / "traj.png")]) == 0
    text = capsys.readouterr().out
    d = json.loads(out.read_text())
    n = len(d["samples"])
    length = float(np.linalg.norm(np.subtract([0.5, 0.6, 0.7], [0.9, -0.3, 0.3])))
    assert n == int(np.ceil(length / 0.02)) + 1
    assert d["samples"][3]["time_s"] == pytest.approx(0.3)
    assert d["duration_s"] == pytest.approx((n - 1) * 0.1)
    assert f"at {length / ((n - 1) * 0.1):.4g} m/s" in text
    rows = table.read_text().splitlines()
    head = rows[0].split(",")
    assert head[0] == "time_s" and "motor_torque_elbow_Nm" in head
    last = dict(zip(head, rows[-1].split(",")))
    assert float(last["time_s"]) == pytest.approx((n - 1) * 0.1)
    np.testing.assert_allclose([float(last[f"motor_torque_{m}_Nm"]) for m in
                                ("yaw", "shoulder", "elbow")],
                               d["samples"][-1]["motor_torques_Nm"], rtol=1e-12)
    for name in ("arm", "motors", "moments"):
        assert (tmp_path / f"traj_{name}.png").stat().st_size > 10_000
    # samples with a speed: the time from the arc length
    task.write_text("task: {kind: trajectory, start_m: [0.9, -0.3, 0.3], end_m: [0.5, 0.6, 0.7],"
                    " speed_m_per_s: 0.5, samples: 11, load_N: [0, 10, -15]}\n")
    assert main(["trajectory", str(task), "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["duration_s"] == pytest.approx(length / 0.5)


def test_summaries_print_no_negative_zero(tmp_path, capsys):
    from inflarm_opt.core.cli import clean

    assert clean("a -0.000 b -0.00e+00 -0.001 -1.000") == "a  0.000 b  0.00e+00 -0.001 -1.000"
    task = tmp_path / "t.yaml"
    task.write_text("task: {kind: trajectory, start_m: [0.6, 0.0, 0.4], end_m: [0.6, 0.0, 0.6],"
                    " samples: 5, load_N: [0, 0, 0]}\n")
    assert main(["trajectory", str(task)]) == 0
    assert "-0.000" not in capsys.readouterr().out


def test_the_link_takes_the_robot_blocks_keyword():
    import inflarm_opt as ia

    a = ia.Link(spring_stiffness_Nm_per_rad=150.0)
    assert a == ia.Link(stiffness_Nm_per_rad=150.0) and a.spring_stiffness_Nm_per_rad == (150, 150)
    r = ia.Robot(motor_limits_rad=((-1.0, 1.0), (0.0, 2.0), (-2.0, 2.0)))
    assert r.motor_limits_deg[0] == pytest.approx((-57.29577951308232, 57.29577951308232))
    # the robot block's motor_limits_deg is a keyword too (it had been a TypeError)
    d = ia.Robot(motor_limits_deg=[[-170, 170], [-80, 170], [-140, 140]])
    np.testing.assert_allclose(d.motor_limits_rad,
                               np.radians([[-170, 170], [-80, 170], [-140, 140]]), rtol=1e-15)
    assert d.motor_limits_deg[1] == pytest.approx((-80.0, 170.0))
    with pytest.raises(ia.TaskError, match="motor_limits_deg: must be three"):
        ia.Robot(motor_limits_deg=[[10, 0], [0, 1], [0, 1]])
    with pytest.raises(ia.TaskError, match="not both"):
        ia.Robot(motor_limits_deg=[[0, 1]] * 3, motor_limits_rad=((0, 1),) * 3)
    with pytest.raises(ia.TaskError, match="at most 3600 in magnitude"):  # as the robot block
        ia.Robot(motor_limits_deg=[[-400, 4000], [0, 1], [0, 1]])


@pytest.mark.parametrize("force, status", [(1e4, "unstable_equilibrium"), (2000.0, "unreachable")])
def test_a_path_through_a_pose_no_arm_can_take_has_that_poses_status(force, status):
    """A huge load on the prototype: every equilibrium on the target is unstable (1e4 N) or
    folded beyond +-90 deg (2000 N). The path of that target gets its pose's status, naming
    the sample, not not_converged."""
    import inflarm_opt as ia

    robot, t, load = ia.Robot(), [0.7, 0.4, 0.5], [0.0, force, 0.0]
    pose = ia.solve_pose(robot, t, load)
    path = ia.solve_trajectory(robot, np.array([t, t]), load)
    assert str(pose.status) == status and str(path.status) == status
    assert "sample" in path.message


def test_a_path_over_the_top_without_its_motor_limits_is_pressure_exceeded():
    """Without the motor limits this path needs 73.85 kPa against a 40.46 kPa maximum: the
    auto path had said joint_limits, "without them it solves", which it does not. Both paths
    say pressure_exceeded: within the limits, on a branch whose sample 0 alone needs more than
    the maximum (which the pose does not list: it is tried once no path verifies), the path
    needs 89.96 kPa; before that branch was tried, the free path's 73.85 kPa was reported,
    said to be without the limits."""
    from inflarm_opt.core.robot_file import parse_robot

    robot = parse_robot({"links": [
        {"length_m": 0.6882940717249311, "hinge_offset_m": 0.1882718551122449,
         "radius_m": 0.05090591221286586,
         "spring_stiffness_Nm_per_rad": [63.69355826672455, 152.6595302477796]},
        {"length_m": 0.4851204244511394, "hinge_offset_m": 0.06336326522512978,
         "radius_m": 0.0701380249865784,
         "spring_stiffness_Nm_per_rad": [202.52427550125006, 210.439059300322]}],
        "pressure_range_kPa": [14.790414866711467, 40.45757487195685],
        "tested_pressures_kPa": [20.0, 30.0, 40.0], "wrinkling_criterion": "onset",
        "motor_limits_deg": [[-84.22393135282057, 164.3745999955246],
                             [-127.66341863278194, 161.7419437469931],
                             [-138.0171158018814, 204.79064583163876]]}, "test")
    path = np.linspace([0.5175033812104277, -0.7588295899969645, 0.464952669568552],
                       [-0.2448998938932226, 0.2702965300973274, 0.19557375348318154], 11)
    load = [-4.639957831527793, 5.9550652765289955, -20.956294396008385]
    for method in ("auto", "nlp"):
        r = solve_trajectory(robot, path, load, 1.2761226271305524, method=method)
        assert r.status == Status.PRESSURE_EXCEEDED, (method, r.message)
        assert r.min_pressure_kPa == pytest.approx(89.96, abs=0.05)
        assert r.verification.ok_but_pressure()  # within the motor limits, every sample
        assert "without the motor limits" not in r.message


# --- method="nlp" names what auto names (found by an audit's random paths) ------------------
def _audit_robot(case):
    from inflarm_opt.model.robot import Link, StiffnessTable

    if case == "table":
        def table(k):
            return StiffnessTable(pressure_kPa=(10.0, 30.0, 60.0),
                                  k_Nm_per_rad=tuple((x, x) for x in k))

        links = (Link(length_m=0.44342948564501616, hinge_offset_m=0.1150497598483895,
                      radius_m=0.043086227545111655, stiffness_Nm_per_rad=257.5689655135846,
                      stiffness_table=table((218.72592409739502, 241.47835323950824,
                                             312.50261920385054))),
                 Link(length_m=0.32405257191301634, hinge_offset_m=0.06770443850169705,
                      radius_m=0.07534605756376422, stiffness_Nm_per_rad=81.02662835413504,
                      stiffness_table=table((72.4043266444919, 93.2888924486275,
                                             77.38666596928574))))
        robot = Robot(links=links, pressure_range_kPa=(8.869689955493904, 57.664679086437324),
                      tested_pressures_kPa=(10.0, 20.0, 30.0, 40.0, 50.0),
                      wrinkling_criterion="onset")
        targets = line(22, [-0.02966037447610809, 0.23224915994885875, 0.5973069271202078],
                       [-0.6369120968952309, -0.01510350349859516, 0.0370453508853098])
        return robot, targets, [-2.2237053443439714, 9.190654793281583, -2.2114923866190557], \
            1.264619501911566
    from inflarm_opt.model.robot import BeamLinkModel, Link

    links = (Link(length_m=0.4922465322572485, radius_m=0.05392446865751897,
                  link_model=BeamLinkModel(hinges=2, young_modulus_MPa=130.51340700649536)),
             Link(length_m=0.6315554422102414, radius_m=0.07395002005623999,
                  link_model=BeamLinkModel(hinges=3, young_modulus_MPa=185.36917397935053)))
    robot = Robot(links=links, pressure_range_kPa=(11.930988129582087, 43.07543846780754),
                  tested_pressures_kPa=(20.0, 30.0, 40.0), wrinkling_criterion="collapse",
                  motor_torque_limits_Nm=(28.790514690381624, 29.073463023655243,
                                          7.035482824111625))
    a = np.array([-0.17398961880334612, 0.4501046133946209, -0.9292698093905131])
    b = np.array([0.21720904849378317, -0.4018050635434008, -0.11620185868655579])
    v = np.array([1.1407461185846106, -0.62916998566776, 0.11823820239792075])
    targets = line(20, a, b) + 0.05 * np.sin(np.linspace(0, 3, 20))[:, None] * v
    return robot, targets, [-30.93713813493457, 9.98401982256886, 4.074705458114205], \
        1.1950556906205525


@pytest.mark.slow
def test_nlp_on_a_stiffness_table_keeps_the_branch_auto_keeps():
    """IPOPT's warm re-solve at k(p) left the branch at sample 3 (a 171.8 deg jump:
    `discontinuous`) where auto solves at 51.44 kPa; a re-solve that gives no answer is now
    retried from the whole search."""
    robot, targets, load, sf = _audit_robot("table")
    auto = solve_trajectory(robot, targets, load, sf)
    nlp = solve_trajectory(robot, targets, load, sf, method="nlp")
    assert auto.status == nlp.status == R.SOLVED, (auto.message, nlp.message)
    assert nlp.min_pressure_kPa == pytest.approx(auto.min_pressure_kPa, rel=RTOL_PRESSURE)
    assert np.degrees(nlp.max_motor_step_rad) < 23.6
    np.testing.assert_allclose(nlp.motor_angles_rad, auto.motor_angles_rad, atol=1e-6)


@pytest.mark.slow
def test_nlp_names_the_torque_limit_as_auto_does():
    """IPOPT verified from no start (not_converged), while the Newton path holds every sample
    but over the elbow's torque limit: now IPOPT starts from that path as well, and the path
    is the evidence for `torque_limit`."""
    robot, targets, load, sf = _audit_robot("beam")
    auto = solve_trajectory(robot, targets, load, sf)
    nlp = solve_trajectory(robot, targets, load, sf, method="nlp")
    assert auto.status == nlp.status == Status.TORQUE_LIMIT, (auto.message, nlp.message)
    assert "elbow motor" in nlp.message


def test_a_path_through_the_axis_under_a_sideways_load_says_what_to_try():
    """Through the yaw axis under [0, 10, -15] N the bent arm's yaw turns ~26 deg a sample on
    41 samples: discontinuous under the 15 deg default, and the message names both causes and
    the cures (it said the branch was lost); on 101 samples the same branch is solved, every
    step under the limit, at the same pressure."""
    line = np.linspace([0.3, 0.2, 0.9], [-0.3, -0.2, 0.9], 41)
    r = solve_trajectory(prototype(), line, [0, 10, -15])
    assert r.status == Status.DISCONTINUOUS
    assert "more samples" in r.message and "max_motor_step_deg" in r.message
    fine = solve_trajectory(prototype(), np.linspace(line[0], line[-1], 101), [0, 10, -15])
    assert fine.ok and math.degrees(fine.max_motor_step_rad) < 15.0
    assert fine.min_pressure_kPa == pytest.approx(28.2476, abs=1e-3)


@pytest.mark.parametrize("reverse", [False, True])
def test_a_path_that_starts_or_ends_on_the_axis_under_an_axial_load_does_not_turn(reverse):
    """From [0, 0, 0.9] (on the yaw axis, a vertical load: the first sample's yaw is free) the
    path starts at the yaw it leaves the axis with, 30.96 deg, and never turns: it had started
    at the pose solve's yaw 0 and turned 31 deg in its first step, 3 mm of EE motion. The same
    path reversed (ending on the axis) keeps its yaw to the end; both are verified at the same
    pressure."""
    line = np.linspace([0.0, 0.0, 0.9], [0.5, 0.3, 0.7], 41)
    r = solve_trajectory(prototype(), line[::-1] if reverse else line, [0.0, 0.0, -15.0])
    assert r.ok, r.message
    assert math.degrees(r.max_motor_step_rad) < 1.5
    yaw = np.degrees(r.motor_angles_rad[:, 0])
    assert np.ptp(yaw) < 0.1 and yaw[0] == pytest.approx(math.degrees(math.atan2(0.3, 0.5)),
                                                          abs=0.1)
    assert r.min_pressure_kPa == pytest.approx(20.23, abs=0.01)
    assert "jump" not in r.message
    i = -1 if reverse else 0  # the sample on the axis
    q = prototype().structure.assemble(r.motor_angles_rad[i], r.spring_angles_rad[i])
    assert verify_pose(prototype(), q, r.min_pressure_kPa, line[0], [0.0, 0.0, -15.0]).ok


def test_a_path_leaving_the_axis_tries_both_ways_off_it():
    """From the yaw axis an arm may leave reaching out or over the top (yaws half a turn
    apart, near the axis with almost the same shoulder and elbow): both are started, and the
    cheaper continuous path is the answer. To [-0.3, 0.6, 0.2] m under [0, 0, -20] N that is
    over the top at 31.47 kPa (reaching out needs 32.31 kPa, which the first fix had given)."""
    from inflarm_opt.trajectory.solve import leaving_yaws

    line = np.linspace([0.0, 0.0, 0.9], [-0.3, 0.6, 0.2], 41)
    load = [0.0, 0.0, -20.0]
    starts = leaving_yaws(prototype(), line, [load], [0.0, 1.2, 0.3])
    assert len(starts) == 2
    gap = (starts[0][0] - starts[1][0]) % (2 * math.pi)
    assert gap == pytest.approx(math.pi, abs=1e-9)
    r = solve_trajectory(prototype(), line, load)
    assert r.ok, r.message
    assert r.min_pressure_kPa == pytest.approx(31.47, abs=0.01)
    assert math.degrees(r.max_motor_step_rad) < 3.0
    yaw = math.degrees(r.motor_angles_rad[0, 0])
    assert min(abs((yaw - math.degrees(s[0]) + 180) % 360 - 180) for s in starts) < 0.5


def test_the_path_figures_label_varying_loads_once_and_each_links_moment_where_it_is():
    """Loads that vary along the path draw an arrow at 6 samples and one legend entry (each
    arrow had its own, 13 legend rows over the arm); a beam link's moment is at its root, the
    article's link's (and a one-hinge beam's) at its hinge, and the curves say which."""
    import matplotlib

    matplotlib.use("Agg")
    import inflarm_opt as ia
    from inflarm_opt.trajectory.plot import plot_link_moments, plot_trajectory_arm

    robot = ia.Robot(links=(ia.Link(link_model=ia.BeamLinkModel(hinges=3)),
                            ia.Link(link_model=ia.BeamLinkModel(hinges=1))))
    path = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 12)
    loads = np.column_stack([np.zeros(12), np.linspace(5, 10, 12), np.full(12, -15.0)])
    r = ia.solve_trajectory(robot, path, loads)
    assert r.ok, r.message
    labels = [t.get_text() for t in
              plot_trajectory_arm(r, robot).axes[0].get_legend().get_texts()]
    size = np.linalg.norm(loads, axis=1)
    assert sum(t.startswith("load") for t in labels) == 1
    assert f"load at 6 samples ({size.min():.1f}-{size.max():.1f} N)" in labels
    ax = plot_link_moments(r, robot).axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "link 1 (at its root)" in labels and "link 2 (at its hinge)" in labels
    assert ax.get_ylabel() == "link moment [Nm]"
    # the legend beside the axes: inside, links of two radii had put a link's M_w line
    # behind it for 90 % of the width
    ax.figure.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1


def test_a_path_that_never_ran_has_no_peak_and_no_solver_in_its_json():
    """An unreachable path is refused before any solve: its peak sample and link are null and
    its solver is "none" (they had been -1, 0 and "ipopt", sentinels a reader takes for data)."""
    import inflarm_opt as ia

    r = ia.solve_trajectory(ia.Robot(), np.linspace([0.9, 0.0, 0.3], [0.9, 0.0, 0.8], 11),
                            [0, 0, 0])
    assert r.status == "unreachable"
    d = r.to_dict()
    assert d["peak_sample"] is None and d["peak_link"] is None
    assert d["solver"]["name"] == "none" and d["solver"]["return_status"] == "not run"
    pose = ia.solve_pose(ia.Robot(), [2.0, 0.0, 0.0], [0, 0, 0])  # a pose refused likewise
    assert pose.status == "unreachable"
    assert (pose.solver.name, pose.solver.solves) == ("none", 0)


@pytest.mark.parametrize("start, end, n, load", [
    ([0, 0, 0.530401356479028], [0.07783456368901276, -0.31996775365785785, 0.5315116426688911],
     15, -21.78927813439045),
    ([0, 0, 0.6598923271591431], [0.4198313364769346, 0.009895394492747789,
                                  0.008939001990199369], 8, -13.190293580206824)])
def test_a_path_from_the_yaw_axis_under_an_axial_load_is_the_same_with_ipopt(start, end, n,
                                                                             load):
    """At sample 0 on the yaw axis the yaw is free and IPOPT fails there (restoration,
    iterations); a failed run that verified had been the answer: a 76 deg first step, 27.23
    kPa against the path's 27.18, or the other way off the axis at 19 % more pressure. Now the
    nlp path is auto's: the same pressure, reported at the path's own requirement, and no
    jump."""
    T = np.linspace(start, end, n)
    f = [0.0, 0.0, load]
    a = solve_trajectory(Robot(), T, f)
    b = solve_trajectory(Robot(), T, f, method="nlp")
    assert a.ok and b.ok, (a.message, b.message)
    assert b.min_pressure_kPa == pytest.approx(a.min_pressure_kPa, rel=1e-9)
    assert b.pressure_kPa == pytest.approx(max(10.0, b.min_pressure_kPa), abs=1e-12)
    assert b.max_motor_step_rad <= a.max_motor_step_rad + 1e-9


@pytest.mark.parametrize("robot, start, end, n, load, p_auto", [
    pytest.param({"spring_stiffness_Nm_per_rad": 28.577296765626116,
                  "motor_torque_limits_Nm": [50.0, 8.16821820864649, 8.653866679253387]},
                 [0.0, 0.0, -0.4054424568673811],
                 [0.15245043603650982, -0.06438227331577527, 0.220062797484833], 8,
                 -11.421143320516137, 14.8927, id="fallback from auto's guesses"),
    pytest.param({"spring_stiffness_Nm_per_rad": 21.14950665575438},
                 [0.0, 0.0, 0.4184231442949798],
                 [0.5038808466293714, 0.48281044537998874, 0.47132517169187504], 12,
                 -17.900062424506068, 29.1964, id="a cheaper Newton path")])
def test_nlp_from_the_yaw_axis_needs_what_auto_needs_on_a_soft_arm(robot, start, end, n, load,
                                                                   p_auto):
    """Soft arms from the yaw axis under an axial load. First: IPOPT failed from one leaving
    yaw and succeeded from the other only with a 180 deg first step; the fallback's Newton
    paths started from IPOPT's refined guesses, from which Newton lands on other branches at
    later samples (169 deg steps): nlp had answered 15.86 kPa where auto holds the path at
    14.89; the fallback now starts Newton from auto's guesses. Second: IPOPT succeeded from
    both leaving yaws at 30.92 kPa (one with a 175.5 deg first step), while one start's Newton
    path holds at 29.20: a start whose Newton path needs less than IPOPT's answer is now run
    from that path."""
    from inflarm_opt.core.robot_file import parse_robot

    arm = parse_robot(robot, "soft")
    T, f = np.linspace(start, end, n), [0.0, 0.0, load]
    a = solve_trajectory(arm, T, f)
    b = solve_trajectory(arm, T, f, method="nlp")
    assert a.ok and b.ok, (a.message, b.message)
    assert a.min_pressure_kPa == pytest.approx(p_auto, abs=1e-4)
    assert b.min_pressure_kPa == pytest.approx(a.min_pressure_kPa, rel=1e-9)
    assert b.max_motor_step_rad <= a.max_motor_step_rad + 1e-9


SOFT_HEAVY_PATH = """\
robot:
  gravity_m_per_s2: [0, 0, -9.81]
  elbow_motor_mass_kg: 0.04575445745294746
  ee_mass_kg: 0.1776733790242745
  floor_z_m: -0.4905122612388453
  links:
    - {spring_stiffness_Nm_per_rad: [25.309929927479153, 28.021381108379842], mass_kg: 0.03665264498532106}
    - {spring_stiffness_Nm_per_rad: [30.78542761501646, 43.35991641362962], mass_kg: 0.10377690745032882}
task:
  kind: trajectory
  start_m: [-0.11918079498229761, 0.8149905423320123, 0.7407738906345498]
  end_m: [0.03717330039881428, 0.6520081194797989, 0.7360939521315211]
  samples: 12
  loads_N:
    - [-19.01888674623872, -0.8078898521999416, -2.990021382953808]
    - [-14.937417141094736, -5.2320608094404655, -2.399752638124715]
    - [-19.102479013971422, 0.11073553070668352, -12.107463955293731]
    - [-14.093933176389044, -2.4717297051692744, -7.373814575355929]
    - [-15.610066047097403, -6.464017050848598, -13.712996370464413]
    - [-18.801546470606525, 0.5796008249713589, -7.97994676259539]
    - [-12.688523800885458, 1.6097944416016987, -3.8333354415654854]
    - [-19.10914269347297, -5.47705300506494, -12.218261247224664]
    - [-12.262514551433993, -3.23958652045276, -8.009261137186815]
    - [-10.555166972494424, -3.15666556925294, -10.751122046950796]
    - [-19.086390217779357, 0.8816133688939227, -5.834315753608562]
    - [-15.971173428740867, -3.106492389953685, -9.240439118035987]
  safety_factor: 1.1507352748503688
"""


@pytest.mark.parametrize("step_deg, status", [(None, Status.DISCONTINUOUS),
                                              (60.0, Status.PRESSURE_EXCEEDED)])
def test_a_branch_over_the_maximum_pressure_at_sample_0_still_names_the_failure(
        tmp_path, step_deg, status):
    """A soft arm with weight: the branch that holds the whole path stably needs 60.42 kPa at
    sample 0, over the robot's 60, so the pose lists it not and the path was never started on
    it: unstable_equilibrium. Along it the path needs 68.25 kPa and jumps 37.4 deg between
    samples 1 and 2: discontinuous, or pressure_exceeded with a 60 deg step limit."""
    (tmp_path / "t.yaml").write_text(SOFT_HEAVY_PATH + (
        "" if step_deg is None else f"  max_motor_step_deg: {step_deg}\n"))
    task = load_task(tmp_path / "t.yaml")
    s = task.spec
    r = solve_trajectory(task.robot, s.targets_m, s.loads_N, s.safety_factor,
                         max_motor_step_rad=None if step_deg is None else math.radians(step_deg))
    assert r.status == status, r.message
    assert r.min_pressure_kPa == pytest.approx(68.25, abs=0.01)
    if status == Status.DISCONTINUOUS:
        assert math.degrees(r.max_motor_step_rad) == pytest.approx(37.4, abs=0.1)


def test_a_path_leaving_the_yaw_axis_keeps_the_default_step_limit_of_its_motion():
    """From [0, 0, 0.8] on the yaw axis the rigid branch's yaw there is a placeholder: the
    first step's yaw (80 deg) had made the default limit 176 deg, and a path that jumps 156.5
    deg between samples 47 and 48 was solved. The leg through the axis alone is discontinuous
    (39.4 deg against 15); with the axis start it is now too."""
    wp = np.array([[0, 0, 0.8], [0.02, -0.3, 0.8], [0.3, 0.0, 0.8], [-0.3, 0.0, 0.8]])
    T = resample_polyline(wp, 61)
    r = solve_trajectory(prototype(), T, [0, 10, -15])
    assert r.status == Status.DISCONTINUOUS, r.message
    assert math.degrees(r.timing_s["max_motor_step_rad"]) < 30.0


def test_a_path_whose_first_sample_is_over_the_maximum_follows_every_branch_there():
    """Sample 0 alone needs more than the 21.767 kPa maximum, and its cheapest branch had been
    the only one followed: the path was said to need 56.59 kPa, where another branch at
    sample 0 holds it at 52.11 (as the same path with a wide range is solved)."""
    from inflarm_opt.core.robot_file import parse_robot

    def robot(top):
        return parse_robot({"spring_stiffness_Nm_per_rad": 124.1,
                            "pressure_range_kPa": [1, top], "tested_pressures_kPa": [1]}, "r")

    T = np.linspace([-0.644, 0.01, -0.384], [0.137, 0.448, -0.871], 21)
    f = [24.241, -12.777, 4.474]
    wide = solve_trajectory(robot(1000), T, f)
    assert wide.ok and wide.min_pressure_kPa == pytest.approx(52.11, abs=0.01)
    for method in ("auto", "nlp"):
        r = solve_trajectory(robot(21.767), T, f, method=method)
        assert r.status == Status.PRESSURE_EXCEEDED
        assert r.min_pressure_kPa == pytest.approx(wide.min_pressure_kPa, rel=1e-6), method


@pytest.mark.parametrize("targets, key", [("abc", "targets_m"), ([[1, 2]], "targets_m")])
def test_malformed_targets_with_times_name_the_targets(targets, key):
    with pytest.raises(ia.TaskError) as e:
        solve_trajectory(prototype(), targets, [0, 10, -15], time_s=[0, 1])
    assert e.value.key == key


def test_a_sample_on_the_yaw_axis_mid_path_keeps_its_turn_in_the_step_limit():
    """Through the axis at [0, 0, 0.8] mid-path: that sample keeps the yaw before it, so the
    step out of it is the path's own 90 deg turn; the first version of the on-axis rule had
    dropped it, and the path was discontinuous, where 1 um off the axis it is solved."""
    for eps in (0.0, 1e-6):
        T = resample_polyline(np.array([[0.3, 0, 0.8], [eps, eps, 0.8], [0, 0.3, 0.8]]), 41)
        r = solve_trajectory(prototype(), T, [0, 0, -15])
        assert r.status == Status.SOLVED, (eps, r.message)


def test_a_turn_leaving_the_yaw_axis_under_a_sideways_load_says_what_allows_it():
    """On the axis a sideways load sets the yaw, and the arm turns 34.7 deg as it leaves: more
    samples do not shrink that turn, so the message says a larger limit allows it."""
    r = solve_trajectory(Robot(pressure_range_kPa=(10, 12)),
                         np.linspace([0, 0, 0.8], [0.5, 0.3, 0.5], 31), [0, 10, -15])
    assert r.status == Status.DISCONTINUOUS
    assert "as it leaves the yaw axis" in r.message and "more samples do not" in r.message


def test_an_operating_pressure_below_a_constant_k_paths_minimum_is_said(paper_run):
    """As the pose's: a constant-k robot's operating_pressure_kPa below the path's minimum
    pressure is named (the trajectory had said nothing where the pose did); above it, not."""
    targets, base = paper_run
    p = base.min_pressure_kPa
    below = solve_trajectory(Robot(operating_pressure_kPa=p - 5), targets, ARTICLE_LOAD_N)
    assert below.ok and below.min_pressure_kPa == pytest.approx(p, abs=1e-9)
    assert f"operating_pressure_kPa {p - 5:g} is below this minimum pressure, {p:.4g} kPa" \
        in below.message
    above = solve_trajectory(Robot(operating_pressure_kPa=p + 5), targets, ARTICLE_LOAD_N)
    assert above.ok and "operating_pressure_kPa" not in above.message


def test_a_table_and_beam_robots_path_holds_at_its_operating_pressure():
    """One link from a stiffness table, the other a beam link model, an operating pressure:
    the path at k(p_op) is in equilibrium with the robot's own springs there (the solves at
    k(p) had dropped the operating pressure, which sets the beam's hinges: 175.17 against
    173.34 Nm/rad, a residual of 0.09 Nm passed as verified)."""
    from inflarm_opt.core.robot_file import parse_robot
    from inflarm_opt.model import statics

    robot = parse_robot({"pressure_range_kPa": [10, 60], "operating_pressure_kPa": 50,
                         "links": [{"stiffness_table": [
                             {"pressure_kPa": 10, "k_Nm_per_rad": 120},
                             {"pressure_kPa": 60, "k_Nm_per_rad": 250}]},
                             {"link_model": {"hinges": 3, "young_modulus_MPa": 136}}]}, "mixed")
    load = [0.0, 10.0, -15.0]
    r = solve_trajectory(robot, np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 11), load)
    assert r.ok and r.pressure_kPa == pytest.approx(50.0)
    at = robot.at_pressure(r.pressure_kPa)
    Q = at.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    assert max(np.max(np.abs(statics.equilibrium_residual(at, q, load))) for q in Q) \
        <= ATOL_EQUILIBRIUM_NM
