"""Gravity, link and motor mass, a floor (issue 15): the weight's torques against an
independent oracle, its derivatives, every job with weight, the floor, the inputs."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.core.robot_file import parse_robot, robot_to_dict
from inflarm_opt.estimation.solve import estimate_batch
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.model.params import params_from_vector

from .reference import ARTICLE_LOAD_N, PAPER_TARGET_M, PROBLEMS

pytestmark = pytest.mark.tier3

G = (0.0, 0.0, -9.81)
#: The weight's torques against roboticstoolbox's gravload, Nm (the issue's tolerance).
ATOL_GRAVLOAD_NM = 1e-10


def heavy(**kw) -> ia.Robot:
    links = (ia.Link(mass_kg=0.14), ia.Link(mass_kg=0.2, length_m=0.5, hinge_offset_m=0.05))
    return ia.Robot(links=links, gravity_m_per_s2=kw.pop("g", G), elbow_motor_mass_kg=0.35,
                    ee_mass_kg=0.1, **kw)


def _potential(robot, Q):
    """sum_i m_i g . p_i, J (the weight's torques are its gradient)."""
    m = np.array([float(x) for _, _, x in statics.mass_points(robot)])
    return np.einsum("p,...pc,c->...", m, statics.mass_positions(robot, Q),
                     np.array(robot.gravity_m_per_s2))


def test_the_weight_torques_are_roboticstoolbox_gravload():
    """Sign convention: tau_g is the load torque of the weight (what the springs and motors
    hold against), so it is minus RTB's gravload (the torque a motor applies to hold it)."""
    rtb = pytest.importorskip("roboticstoolbox")
    robot = heavy(g=(0.4, -1.2, -9.81))
    pts = statics.mass_points(robot)
    links = []
    for j, row in enumerate(kin.flexible_dh(robot)):
        here = [(float(m), lam) for a, lam, m in pts if a == j]
        M = sum(m for m, _ in here)
        # a point at (1 - lam) o_j + lam o_j+1 is at x = -(1 - lam) a in the frame after row j
        x = sum(m * -(1 - lam) * row.a for m, lam in here) / M if M else 0.0
        links.append(rtb.RevoluteDH(a=row.a, alpha=row.alpha, d=row.d, m=M, r=[x, 0, 0],
                                    I=np.zeros(3)))
    bot = rtb.DHRobot(links, gravity=np.array(robot.gravity_m_per_s2))
    Q = np.random.default_rng(15).uniform(-np.pi, np.pi, (100, 7))
    ours = statics.weight_torques(robot, Q)
    for q, t in zip(Q, ours):
        np.testing.assert_allclose(t, -bot.gravload(q), atol=ATOL_GRAVLOAD_NM, rtol=0)
        np.testing.assert_allclose(statics.ee_position(robot, q), bot.fkine(q).t, atol=1e-12)


def test_the_weight_torques_are_the_potentials_gradient_in_numpy_and_casadi():
    robot = heavy(g=(1.0, 2.0, -9.81))
    Q = np.random.default_rng(3).uniform(-2, 2, (8, 7))
    tg = statics.weight_torques(robot, Q)
    h, fd = 1e-6, np.zeros_like(Q)
    for j in range(7):
        e = np.zeros(7)
        e[j] = h
        fd[:, j] = (_potential(robot, Q + e) - _potential(robot, Q - e)) / (2 * h)
    np.testing.assert_allclose(tg, fd, atol=1e-8)
    q, P = ca.SX.sym("q", 7), ca.SX.sym("P", robot.structure.parameters.size)
    f = ca.Function("tg", [q, P], [statics.weight_torques(params_from_vector(robot.structure, P),
                                                          q)])
    for i in range(len(Q)):
        np.testing.assert_allclose(np.asarray(f(Q[i], robot.vector)).ravel(), tg[i],
                                   atol=1e-13)


def test_the_stiffness_matrix_with_weight_is_the_residuals_jacobian():
    robot = heavy()
    st = robot.structure
    rng = np.random.default_rng(4)
    Q, F = rng.uniform(-1.5, 1.5, (5, 7)), rng.normal(0, 10, (5, 3))
    H = statics.stiffness_matrix(robot, Q, F)
    q, f, P = ca.SX.sym("q", 7), ca.SX.sym("f", 3), ca.SX.sym("P", st.parameters.size)
    arm = params_from_vector(st, P)
    jac = ca.Function("J", [q, f, P], [ca.jacobian(statics.equilibrium_residual(arm, q, f),
                                                   q)[:, list(st.spring_joints)]])
    for i in range(5):
        np.testing.assert_allclose(H[i], np.asarray(jac(Q[i], F[i], robot.vector)), atol=1e-10)
    assert np.abs(H - statics.stiffness_matrix(dataclasses.replace(robot, ee_mass_kg=0.0), Q,
                                               F)).max() > 1e-3  # the weight is in it


def test_no_weight_is_the_weightless_arm_exactly():
    t, f = [0.7, 0.4, 0.5], ARTICLE_LOAD_N
    base = ia.solve_pose(ia.Robot(), t, f)
    massive = ia.Robot(links=(ia.Link(mass_kg=0.3),) * 2, elbow_motor_mass_kg=0.4, ee_mass_kg=1)
    for robot in (massive, ia.Robot(gravity_m_per_s2=G)):
        assert not robot.weighs
        r = ia.solve_pose(robot, t, f)
        np.testing.assert_array_equal(r.motor_angles_rad, base.motor_angles_rad)
        assert r.min_pressure_kPa == base.min_pressure_kPa and r.weight_motor_torques_Nm is None


def test_an_upside_down_gravity_mirrors_the_deflection():
    """The arm in a horizontal plane under its weight alone: with g reversed, the mirror
    image in that plane (pitches and in-plane bending negated) is the equilibrium."""
    down, up = heavy(), heavy(g=(0.0, 0.0, 9.81))
    for qm in ([0.3, 0.0, 0.0], [-1.1, 0.0, 0.0]):
        a, b = ia.simulate(down, qm, [0, 0, 0]), ia.simulate(up, qm, [0, 0, 0])
        assert a.ok and b.ok
        flip = np.array([1.0, -1.0, 1.0, -1.0])  # out-of-plane, in-plane per link
        np.testing.assert_allclose(b.spring_angles_rad, flip * a.spring_angles_rad, atol=1e-12)
        assert abs(a.spring_angles_rad[1]) > 1e-3
    target = [0.8, 0.3, 0.0]
    a, b = ia.solve_pose(down, target, [0, 0, 0]), ia.solve_pose(up, target, [0, 0, 0])
    np.testing.assert_allclose(b.motor_angles_rad, [1, -1, -1] * a.motor_angles_rad, atol=1e-9)
    assert b.min_pressure_kPa == pytest.approx(a.min_pressure_kPa, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_estimation_with_weight_recovers_the_external_load(seed):
    robot = heavy()
    rng = np.random.default_rng(seed)
    qm, f = rng.uniform([-1, 0.3, -1.2], [1, 1.2, -0.3]), rng.normal(0, 8, 3)
    sim = ia.simulate(robot, qm, f)
    assert sim.ok and np.abs(sim.weight_motor_torques_Nm).max() > 0.3
    est = ia.estimate(robot, qm, sim.motor_torques_Nm, 60.0)
    assert est.ok, est.message
    np.testing.assert_allclose(est.load_N, f, atol=1e-9)
    # without the weight the same torques read as a different load (the weight is in them)
    assert np.abs(ia.estimate(ia.Robot(links=tuple(dataclasses.replace(lk, mass_kg=0.0)
                                                   for lk in robot.links)), qm,
                              sim.motor_torques_Nm, 60.0).load_N - f).max() > 0.1


def test_a_pose_with_weight_is_checked_with_the_weight():
    robot = heavy()
    r = ia.solve_pose(robot, [0.6, -0.2, 0.3], ARTICLE_LOAD_N)
    assert r.ok and r.verification.equilibrium_residual_Nm <= 1e-9
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    tg = statics.weight_torques(robot, q)
    J = statics.jacobian(robot, q)
    k = robot.params.k * r.spring_angles_rad
    springs = list(robot.structure.spring_joints)
    np.testing.assert_allclose(k, J[:3, springs].T @ ARTICLE_LOAD_N + tg[springs], atol=1e-9)
    np.testing.assert_allclose(r.weight_motor_torques_Nm, tg[list(robot.structure.motor_joints)])
    light = ia.Robot(links=tuple(dataclasses.replace(lk, mass_kg=0.0) for lk in robot.links))
    assert ia.solve_pose(light, r.target_m, r.load_N).min_pressure_kPa < r.min_pressure_kPa
    nlp = ia.solve_pose(robot, r.target_m, r.load_N, method="nlp")
    np.testing.assert_allclose(nlp.motor_angles_rad, r.motor_angles_rad, atol=1e-9)


def test_a_trajectory_with_weight_is_verified_and_shows_the_weight():
    robot = heavy()
    t = np.linspace([0.5, -0.3, 0.4], [0.7, 0.3, 0.2], 12)
    r = ia.solve_trajectory(robot, t, np.tile(ARTICLE_LOAD_N, (12, 1)))
    assert r.ok and r.verification.ok
    assert r.weight_motor_torques_Nm.shape == (12, 3)
    assert "weight_link_moments_Nm" in r.to_dict()["samples"][0]
    one = ia.solve_pose(robot, t[5], ARTICLE_LOAD_N)
    assert r.min_pressure_kPa >= one.min_pressure_kPa - 1e-9


def test_the_tools_weight_is_a_preload_of_the_payload():
    tool = ia.Robot(ee_mass_kg=0.8, gravity_m_per_s2=G)
    a = ia.solve_payload(tool, [0.7, 0.3, 0.4])
    b = ia.solve_payload(ia.Robot(), [0.7, 0.3, 0.4], preload_N=[0, 0, -0.8 * 9.81])
    assert a.ok and b.ok and a.active_limit == b.active_limit
    assert a.payload_N == pytest.approx(b.payload_N, rel=1e-7)


def test_a_target_below_the_floor_is_unreachable_and_branches_stay_above_it():
    free = heavy()
    target = [0.55, 0.1, -0.25]
    r = ia.solve_pose(free, target, [0, 0, 0])
    assert r.ok
    # the lowest point of each branch found without a floor
    from inflarm_opt.forward.problem import equilibrium

    branches = [(r.branch, r.motor_angles_rad)] + [(a.branch, a.motor_angles_rad)
                                                   for a in r.alternatives]
    low = {}
    for name, qm in branches:
        q = equilibrium(free, qm, [0, 0, 0])[1]
        low[name] = float(np.min(statics.floor_heights(free, q)))
    floor = (min(low.values()) + max(low.values())) / 2
    assert min(low.values()) < floor < target[2]
    walled = dataclasses.replace(free, floor_z_m=floor)
    w = ia.solve_pose(walled, target, [0, 0, 0])
    assert w.ok and w.verification.floor_clearance_m >= -1e-9
    kept = {w.branch} | {a.branch for a in w.alternatives}
    assert kept == {n for n, z in low.items() if z >= floor}
    below = ia.solve_pose(walled, [0.5, 0.0, floor - 0.05], [0, 0, 0])
    assert below.status == "unreachable" and "below the floor" in below.message


@pytest.mark.parametrize("method", ["auto", "nlp"])
def test_a_branch_over_a_torque_limit_and_one_through_the_floor_is_torque_limit(method):
    """One stable branch fails only its elbow's torque limit, another only the floor: the
    status is torque_limit naming the motor, as diagnose orders them (it had been unreachable,
    "every equilibrium found on the target passes through the floor")."""
    robot = parse_robot({"gravity_m_per_s2": [0, 0, -9.81], "link_mass_kg": 0.14,
                         "elbow_motor_mass_kg": 0.35, "ee_mass_kg": 0.10, "floor_z_m": -0.4,
                         "motor_torque_limits_Nm": [40, 25, 12]}, "task.yaml")
    target, load = [-0.347, 0.497, -0.163], [17.42, -8.81, -10.61]
    no_torque = ia.solve_pose(dataclasses.replace(robot, motor_torque_limits_Nm=None), target,
                              load, method=method)
    no_floor = ia.solve_pose(dataclasses.replace(robot, floor_z_m=None), target, load,
                             method=method)
    assert no_torque.ok and no_floor.ok and no_torque.branch != no_floor.branch
    r = ia.solve_pose(robot, target, load, method=method)
    assert r.status == ia.Status.TORQUE_LIMIT, r.message
    tau = abs(no_torque.motor_torques_Nm[2])
    assert tau > 12 and f"needs {tau:.4g} Nm at the elbow motor (limit 12 Nm" in r.message
    assert "the others pass through the floor (z = -0.4 m)" in r.message


def test_the_trajectory_figure_draws_the_floor():
    from inflarm_opt.trajectory.plot import plot_trajectory_arm

    robot = heavy(floor_z_m=-0.4)
    r = ia.solve_trajectory(robot, np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 6),
                            ARTICLE_LOAD_N)
    assert r.ok
    fig = plot_trajectory_arm(r, robot)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "floor z = -0.4 m, base post" in labels
    assert fig.axes[0].get_zlim()[0] <= -0.4


def test_a_floor_far_below_the_arm_is_named_not_fitted_into_the_view():
    """A floor 3 m under the shoulder had been fitted into both pose panels: a 3.3 m cube with
    the 1.2 m arm in a corner. It is named in the legend now, and the view is the arm's."""
    from inflarm_opt.pose.plot import plot_pose
    from inflarm_opt.trajectory.plot import plot_trajectory_arm

    robot = heavy(floor_z_m=-3.0)
    r = ia.solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N)
    assert r.ok
    fig = plot_pose(r, robot)
    for ax in fig.axes[:2]:
        lo, hi = ax.get_zlim()
        assert hi - lo < 1.5 and lo > -1.0
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "floor z = -3 m (below the view), base post" in labels
    path = ia.solve_trajectory(robot, np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 6),
                               ARTICLE_LOAD_N)
    ax = plot_trajectory_arm(path, robot).axes[0]
    assert ax.get_zlim()[1] - ax.get_zlim()[0] < 1.5
    near = heavy(floor_z_m=-0.4)  # a floor near the arm is drawn in the view, as before
    ax = plot_pose(ia.solve_pose(near, PAPER_TARGET_M, ARTICLE_LOAD_N), near).axes[1]
    assert ax.get_zlim()[0] <= -0.4


def test_a_paths_json_gives_its_lowest_floor_clearance():
    """Pose, payload and estimate JSON had floor_clearance_m; a trajectory's had none."""
    from inflarm_opt.model import statics

    robot = heavy(floor_z_m=-0.4)
    r = ia.solve_trajectory(robot, np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 6),
                            ARTICLE_LOAD_N)
    assert r.ok
    Q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    lowest = float(np.min(statics.floor_heights(robot, Q)) - robot.floor_z_m)
    got = r.to_dict()["verification"]["min_floor_clearance_m"]
    assert got == pytest.approx(lowest, abs=1e-12) and got > 0
    free = ia.solve_trajectory(ia.Robot(), np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 6),
                               ARTICLE_LOAD_N)
    assert free.to_dict()["verification"]["min_floor_clearance_m"] is None


def test_a_path_below_the_floor_is_unreachable_naming_the_sample():
    """As for a pose: a trajectory whose samples go below the floor is unreachable, naming
    the first such sample (it was not_converged from the solver's failure)."""
    robot = dataclasses.replace(heavy(), floor_z_m=-0.3)
    path = np.linspace([0.6, -0.3, 0.3], [0.6, 0.4, -0.5], 6)
    r = ia.solve_trajectory(robot, path, [0.0, 0.0, -2.0])
    assert r.status == "unreachable" and not r.ok
    assert "sample 4" in r.message and "below the floor" in r.message
    assert "2 of 6 samples" in r.message


def test_the_robot_block_round_trips_and_rejects_bad_weights(tmp_path):
    robot = dataclasses.replace(heavy(), floor_z_m=-0.4)
    assert parse_robot(robot_to_dict(robot), "x.yaml") == robot
    base = {"gravity_m_per_s2": [0, 0, -9.81]}
    for extra, key in [({"link_mass_kg": -1}, "robot.link_mass_kg"),
                       ({"floor_z_m": 0.2}, "robot.floor_z_m"),
                       ({"gravity_m_per_s2": [0, -9.81]}, "robot.gravity_m_per_s2"),
                       ({"ee_mass_kg": "heavy"}, "robot.ee_mass_kg"),
                       ({"links": [{"mass_kg": 0.1}, {"mass_kg": -0.1}]},
                        "robot.links[1].mass_kg")]:
        task = tmp_path / "t.yaml"
        task.write_text(json.dumps({"robot": {**base, **extra},
                                    "task": {"kind": "pose", "target_m": [0.7, 0.4, 0.5]}}))
        out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task)],
                             capture_output=True, text=True)
        assert out.returncode == 2 and key in out.stderr, (extra, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1


def test_the_shipped_ground_pose_solves_with_its_weight(tmp_path):
    out = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve",
                          str(PROBLEMS / "ground_pose.yaml"), "--json", "-"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    weightless = ia.solve_pose(ia.Robot(), d["target_m"], d["load_N"])
    assert d["min_pressure_kPa"] > weightless.min_pressure_kPa + 1.0
    assert d["verification"]["floor_clearance_m"] > 0
    assert all(0 < w < m for w, m in zip(d["weight_link_moments_Nm"], d["link_moments_Nm"]))


def test_the_bench_weight_along_the_probe_adds_to_every_torque(tmp_path):
    from inflarm_opt.characterization.task import load_setup

    src = (PROBLEMS / "bench_synthetic.yaml").read_text()
    (tmp_path / "bench_synthetic.csv").write_text((PROBLEMS / "bench_synthetic.csv").read_text())
    plain = tmp_path / "a.yaml"
    plain.write_text(src)
    weighed = tmp_path / "b.yaml"
    weighed.write_text(src + "\nlink_mass_kg: 0.2\ngravity_along_probe: true\n")
    a, b = load_setup(plain), load_setup(weighed)
    L, l1 = b.link_length_m, b.bench.hinge_offset_m
    expected = 0.2 * 9.80665 * (L - l1) ** 2 / (2 * L)
    np.testing.assert_allclose(b.data.torque_Nm - a.data.torque_Nm, expected, rtol=1e-12)
    assert b.weight_torque_Nm == pytest.approx(expected)


def test_the_weight_along_the_probe_moves_the_wrinkling_split_not_the_slope(tmp_path, capsys):
    """The test starts at rest, where the hinge already holds the weight W: probe torques
    k theta (k = 180 Nm/rad, 20 kPa, M_w = 8.21 Nm) give k exactly with the weight on (the
    line through (0, W)); a point whose probe torque is under M_w but whose hinge torque is
    over it is saturated, and M_max is the hinge's torque."""
    from inflarm_opt.cli import main

    k, m, L, l1, h = 180.0, 0.6, 0.6, 0.03, 0.5
    W = m * 9.80665 * (L - l1) ** 2 / (2 * L)
    theta = np.linspace(0.004, 0.036, 9)
    tau = k * theta  # probe torques from the rest position; the last is 6.48 Nm
    probe_over = 8.21 - W / 2  # under M_w alone, over it with the weight
    rows = [(20.0, float(t), float(f)) for t, f in zip(theta, tau)] + [(20.0, 0.06, probe_over)]
    csv = "pressure_kPa,angle_rad,torque_Nm\n" + "".join(f"{p},{t!r},{f!r}\n" for p, t, f in rows)
    (tmp_path / "bench.csv").write_text(csv)
    base = (f"data_csv: bench.csv\nprobe_distance_m: {h}\nhinge_offset_m: {l1}\n"
            f"link_length_m: {L}\nradius_m: 0.055\nwall_thickness_m: 0.0005\n")
    entries = {}
    for along in (False, True):
        task = tmp_path / f"c{along}.yaml"
        task.write_text(base + (f"link_mass_kg: {m}\ngravity_along_probe: true\n" if along
                                else ""))
        assert main(["characterize", str(task), "--json", str(tmp_path / "c.json")]) == 0
        capsys.readouterr()
        entries[along] = json.loads((tmp_path / "c.json").read_text())["pressures"][0]
    e = entries[True]
    assert e["k_Nm_per_rad"] == pytest.approx(k, rel=1e-12)
    assert e["sigma_k_Nm_per_rad"] < 1e-9
    assert e["n_saturated"] == 1 and e["M_max_Nm"] == pytest.approx(probe_over + W, rel=1e-12)
    assert e["intercept_Nm"] == pytest.approx(W, rel=1e-12)
    assert entries[False]["n_saturated"] == 0  # without the weight that point is under M_w


def test_estimation_refuses_a_root_through_the_floor():
    """A reading whose arm would pass through the floor has no admissible equilibrium (as for
    the pose and forward statics): not_converged, the message and floor_clearance_m say by how
    much; a reading above the floor is solved and carries its clearance."""
    free = heavy()
    walled = dataclasses.replace(free, floor_z_m=-0.4)
    qm = np.radians([[0.0, -80.0, 10.0], [20.0, 40.0, -60.0]])
    load = np.array([1.0, -2.0, -4.0])
    sims = [ia.simulate(free, a, load) for a in qm]
    tau = np.array([s.motor_torques_Nm for s in sims])
    Q = free.structure.assemble(qm, np.array([s.spring_angles_rad for s in sims]))
    low = np.min(statics.floor_heights(free, Q), axis=1)
    assert low[0] < -0.4 < low[1]
    b, _ = estimate_batch(walled, qm, tau, 50.0)
    assert list(b.status) == [ia.Status.NOT_CONVERGED, ia.Status.SOLVED]
    np.testing.assert_allclose(b.floor_clearance_m, np.array(low) + 0.4, atol=1e-9)
    np.testing.assert_allclose(b.load_N[1], load, atol=1e-9)
    r = ia.estimate(walled, qm[0], tau[0], 50.0)
    assert r.status == ia.Status.NOT_CONVERGED
    assert f"{-(low[0] + 0.4):.3f} m through the floor" in r.message
    assert r.to_dict()["floor_clearance_m"] == pytest.approx(low[0] + 0.4, abs=1e-9)
    assert "floor_clearance_m" not in ia.estimate(free, qm[0], tau[0], 50.0).to_dict()
    assert ia.estimate(free, qm[0], tau[0], 50.0).status == ia.Status.SOLVED


def test_the_baseline_fixed_points_include_the_weight():
    """The article's loops on the ground agree with the Newton answers (compare stays fair)."""
    from inflarm_opt.baseline.fixed_point import estimate_fixed_point, spring_fixed_point

    robot = heavy()
    qm, f = np.array([0.35, 1.05, -1.2]), np.array([0.0, 4.0, -9.0])
    sim = ia.simulate(robot, qm, f)
    fp = spring_fixed_point(robot, qm, f)
    np.testing.assert_allclose(fp.spring_angles_rad, sim.spring_angles_rad, atol=1e-9)
    est = estimate_fixed_point(robot, qm, sim.motor_torques_Nm)
    np.testing.assert_allclose(est.load_N, f, atol=1e-8)
    np.testing.assert_allclose(est.spring_angles_rad, sim.spring_angles_rad, atol=1e-9)


def test_the_estimate_shows_the_weights_share(tmp_path):
    robot = heavy()
    qm = np.array([0.35, 1.05, -1.2])
    sim = ia.simulate(robot, qm, [1.0, 2.0, -3.0])
    r = ia.estimate(robot, qm, sim.motor_torques_Nm, 50.0)
    np.testing.assert_allclose(r.weight_motor_torques_Nm, sim.weight_motor_torques_Nm,
                               atol=1e-9)
    np.testing.assert_allclose(r.weight_link_moments_Nm, sim.weight_link_moments_Nm,
                               atol=1e-9)
    assert np.all(sim.weight_link_moments_Nm > 0.1)
    assert {"weight_motor_torques_Nm", "weight_link_moments_Nm"} <= set(r.to_dict())
    bare = ia.estimate(ia.Robot(), qm, [1, -2, -1], 50.0).to_dict()
    assert "weight_motor_torques_Nm" not in bare and "weight_link_moments_Nm" not in bare


def _root_moments(robot, q, load):
    """Each link's bending moment at its root (the motor joint before it), summed from the
    forces directly: the EE load and every point mass beyond the root, about the root point,
    its component along the link's first segment removed (Nm, n_links)."""
    st = robot.structure
    T = kin.frame_array(np.asarray(q, float), kin.flexible_dh(robot))
    o = T[:, :3, 3]
    pts = statics.mass_points(robot)
    pos = statics.mass_positions(robot, np.asarray(q, float))
    g = np.array(robot.gravity_m_per_s2)
    out = []
    for link in range(st.n_links):
        j0 = st.motor_joints[link + 1]
        root = o[j0]
        u = o[j0 + 1] - o[j0]
        u /= np.linalg.norm(u)
        M = np.cross(o[-1] - root, load)
        for (a, _, m), p in zip(pts, pos):
            if a >= j0:
                M = M + np.cross(p - root, float(m) * g)
        out.append(np.linalg.norm(M - (M @ u) * u))
    return np.array(out)


@pytest.mark.parametrize("hinges", [2, 3, 5])
def test_a_beam_links_root_carries_its_own_weights_moment(hinges):
    """A beam link's root moment is its first hinges' torques extrapolated, which is exact for
    the load (linear along the link) but not for the link's own weight, spread along it: 1 kg
    links under their weight alone had root moments 0.5 % and 5.6 % low (7.345 / 2.750 against
    7.384 / 2.913 Nm for 3 hinges), the weight's share lower still. Now the weight's exact
    root moment is added: equal to the forces' sum about the root, in numpy and in CasADi."""
    model = ia.BeamLinkModel(hinges=hinges, young_modulus_MPa=136.0, poisson_ratio=0.3)
    # gravity out of the arm's plane: the first hinge bends out of plane too, and its in-plane
    # spring axis tilts toward the link (the root's own bending axes are used)
    robot = ia.Robot(links=(ia.Link(mass_kg=1.0, link_model=model),) * 2,
                     gravity_m_per_s2=(6.0, -5.0, -5.0), ee_mass_kg=0.3)
    r = ia.solve_pose(robot, [0.9, 0.0, 0.6], [0.0, 0.0, 0.0])
    assert r.ok and np.max(np.abs(r.spring_angles_rad)) > 0.02
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    exact = _root_moments(robot, q, np.zeros(3))
    np.testing.assert_allclose(r.link_moments_Nm, exact, rtol=1e-9)
    np.testing.assert_allclose(statics.weight_link_moments(robot, q), exact, rtol=1e-9)
    # the same in CasADi (the NLPs' wrinkling constraint)
    P = robot.structure.parameters
    qs, ps = ca.SX.sym("q", robot.structure.n_joints), ca.SX.sym("p", P.size)
    f = ca.Function("m2", [qs, ps], [statics.link_moments_squared(
        params_from_vector(robot.structure, ps), qs)])
    np.testing.assert_allclose(np.asarray(f(q, robot.vector)).ravel(),
                               statics.link_moments_squared(robot, q), rtol=1e-12)
    # under a load too, the root is the forces' sum (the load's part to the bending's
    # first order: the links bend a few degrees)
    load = np.array([3.0, -4.0, -12.0])
    r = ia.solve_pose(robot, [0.8, 0.2, 0.5], load)
    assert r.ok
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    root = statics.hinge_moments(robot, q)[[robot.structure.hinges_of_link(i)[0]
                                            for i in range(2)]]
    np.testing.assert_allclose(root, _root_moments(robot, q, load), rtol=0.01)
