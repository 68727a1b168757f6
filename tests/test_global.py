"""Global answers (issue 11): the pose solver against an independent multi-start search.

The reference search is written here, in numpy, with none of the solver's code but the model
functions it checks against: random starts over whole turns and bent springs, Newton steps with
a central-difference Jacobian, then the same admissibility (springs within +-90 deg, stable).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics
from inflarm_opt.pose.search import search, seed_count

from .reference import robot_with_k

pytestmark = pytest.mark.tier3

#: The solver's minimum pressure may exceed the reference search's by at most this, relative.
RTOL_GLOBAL_PRESSURE = 1e-3
#: Two equilibria are the same when their joint angles agree to this (motor angles wrapped).
ATOL_SAME_RAD = 1e-5
REFERENCE_STARTS = 200
N_TASKS = 200

#: The issue's example: the old seeds found 41.07 kPa; a stable equilibrium needs 34.56 kPa.
NEAR_AXIS_TARGET = [0.0652063684960563, 0.03933210433456061, 1.008354843382868]
NEAR_AXIS_LOAD = [11.526134301602216, 7.007807304939751, 3.83902472711713]
NEAR_AXIS_SAFETY = 1.3100106326764211


def _residual(robot, Q, target, load):
    """EE error and equilibrium residual: one frame chain serves both (article eq. 4 for the
    Jacobian, written here: column i is [z_i x (p_e - p_i); z_i])."""
    T = kin.frame_array(Q, kin.flexible_dh(robot))
    z, p, pe = T[..., :-1, :3, 2], T[..., :-1, :3, 3], T[..., -1, :3, 3]
    J = np.swapaxes(np.concatenate([np.cross(z, pe[..., None, :] - p), z], axis=-1), -1, -2)
    return np.concatenate([pe - target, statics.equilibrium_residual(robot, Q, load, J)],
                          axis=-1)


def reference_search(robot, target, load, n=REFERENCE_STARTS, seed=0, iters=25, h=1e-7):
    """Distinct stable admissible equilibria on the target from n random starts (numpy)."""
    st = robot.structure
    rng = np.random.default_rng(seed)
    Q = np.zeros((n, st.n_joints))
    Q[:, list(st.motor_joints)] = rng.uniform(-np.pi, np.pi, (n, st.n_motors))
    Q[:, list(st.spring_joints)] = rng.uniform(-0.6, 0.6, (n, st.n_springs))
    E = np.eye(st.n_joints) * h
    for _ in range(iters):
        F = _residual(robot, Q, target, load)
        live = np.all(np.isfinite(F), axis=1) & (np.max(np.abs(F), axis=1) > 1e-13)
        if not live.any():
            break
        # every +h perturbation of every joint of the live starts in one batched evaluation
        # (forward differences: on 60 tasks the same 232 roots as central ones, 1.4x faster)
        L = np.flatnonzero(live)
        R = _residual(robot, Q[L][None] + E[:, None, :], target, load)  # (n, live, n)
        J = np.moveaxis((R - F[L][None]) / h, 0, -1)
        ok = L[np.all(np.isfinite(J), axis=(1, 2)) & (np.abs(np.linalg.det(J)) > 1e-14)]
        step = np.zeros_like(Q)
        step[ok] = np.linalg.solve(J[np.isin(L, ok)], F[ok][..., None])[..., 0]
        Q = Q - np.clip(step, -0.5, 0.5)
    F = _residual(robot, Q, target, load)
    good = np.all(np.isfinite(F), axis=1) & (np.max(np.abs(F), axis=1) < 1e-9)
    good &= np.max(np.abs(Q[:, list(st.spring_joints)]), axis=1) <= np.pi / 2
    Q = Q[good]
    if len(Q):
        Q = Q[statics.stability_margin(robot, Q, load) > 0]
    out = []
    for q in Q:
        if not out or not _same_any(robot, q, np.array(out)):
            out.append(q)
    return out


def _same_any(robot, q, others) -> bool:
    """Whether q is the same equilibrium as any row of ``others``: joint angles within
    :data:`ATOL_SAME_RAD`, the motor angles wrapped."""
    st = robot.structure
    m, k = list(st.motor_joints), list(st.spring_joints)
    dm = (q[m] - others[:, m] + np.pi) % (2 * np.pi) - np.pi
    gap = np.maximum(np.max(np.abs(dm), axis=1), np.max(np.abs(q[k] - others[:, k]), axis=1))
    return bool(np.any(gap < ATOL_SAME_RAD))


def _pressure(robot, q, sf=1.0):
    return statics.required_pressure_kPa(robot, statics.link_moments(robot, q), sf)


def _random_tasks(n, seed=2026):
    """(robot, target, load): the article's robot and soft springs (10-60 Nm/rad); a third of
    the targets within 0.1 m of the yaw axis, a third within 2 % of full reach."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        k = 172.71 if len(out) % 2 else float(rng.uniform(10, 60))
        robot = robot_with_k(k)
        kind = len(out) % 3
        if kind == 0:
            rho, th = rng.uniform(0, 0.1), rng.uniform(-np.pi, np.pi)
            target = np.array([rho * np.cos(th), rho * np.sin(th), rng.uniform(-1.0, 1.0)])
        elif kind == 1:
            u = rng.normal(size=3)
            target = rng.uniform(0.98, 1.0) * robot.reach_m * u / np.linalg.norm(u)
        else:
            qm = np.array([rng.uniform(-3, 3), rng.uniform(-1.4, 1.4), rng.uniform(0.2, 2.8)])
            target = kin.forward_kinematics(qm, kin.rigid_dh(robot))
        if kin.rigid_ik(robot, target):
            out.append((robot, target, rng.uniform(-12, 12, 3)))
    return out


@pytest.mark.slow
def test_pose_finds_the_global_minimum_and_every_stable_equilibrium():
    tasks = _random_tasks(N_TASKS)
    misses, worse, solved = [], [], 0
    for i, (robot, target, load) in enumerate(tasks):
        ref = reference_search(robot, target, load, seed=i)
        r = ia.solve_pose(robot, target, load)
        if not ref:
            continue
        p_ref = min(_pressure(robot, q) for q in ref)
        if p_ref > robot.pressure_range_kPa[1]:
            worse += [i] if r.ok else []  # nothing the robot can run: not solved
            continue
        assert r.ok, (i, r.status, r.message)
        solved += 1
        assert r.min_pressure_kPa <= p_ref * (1 + RTOL_GLOBAL_PRESSURE) + 1e-9, \
            (i, r.min_pressure_kPa, p_ref)
        # every stable equilibrium the reference finds is listed (answer or alternative)
        listed = [np.asarray(r.motor_angles_rad)] + [np.asarray(a.motor_angles_rad)
                                                       for a in r.alternatives]
        m = list(robot.structure.motor_joints)
        for q in ref:
            if not any(np.max(np.abs((q[m] - p + np.pi) % (2 * np.pi) - np.pi)) < ATOL_SAME_RAD
                       for p in listed):
                misses.append((i, np.degrees(q).round(2).tolist()))
    assert not misses, misses[:5]
    assert not worse
    assert solved >= N_TASKS // 2


def test_the_issue_example_needs_34_56_kPa():
    r = ia.solve_pose(ia.Robot(), NEAR_AXIS_TARGET, NEAR_AXIS_LOAD, NEAR_AXIS_SAFETY)
    assert r.ok
    assert r.min_pressure_kPa == pytest.approx(34.56, abs=0.005)
    assert r.recommended_pressure_kPa == 40.0
    # the old answer, 41.07 kPa on the rigid branch, is still listed among the alternatives
    assert any(a.min_pressure_kPa == pytest.approx(41.07, abs=0.005) for a in r.alternatives)
    assert all(a.min_pressure_kPa >= r.min_pressure_kPa - 1e-9 for a in r.alternatives)


def test_a_family_bent_out_of_the_arms_plane_is_found():
    """A soft out-of-plane spring on link 2 (19.5 against 423 Nm/rad in plane) holds the arm
    at a yaw 32 deg off the target's, bent 0.375 rad out of its plane, at 56.85 kPa; the
    undeflected and the once-stepped seeds only reach the planar families (135.68 kPa, what
    the solver reported before the sweep's bent seeds). The independent reference search
    agrees."""
    links = (ia.Link(length_m=0.44, hinge_offset_m=0.22, radius_m=0.043,
                     stiffness_Nm_per_rad=(150.0, 158.0)),
             ia.Link(length_m=0.67, hinge_offset_m=0.24, radius_m=0.055,
                     stiffness_Nm_per_rad=(19.5, 423.0)))
    robot = ia.Robot(links=links, pressure_range_kPa=(20.0, 150.0))
    target, load, sf = np.array([0.22, 0.25, 0.92]), np.array([0.0, 0.0, -44.0]), 1.5
    r = ia.solve_pose(robot, target, load, sf)
    assert r.ok
    assert r.min_pressure_kPa == pytest.approx(56.848, abs=0.005)
    assert abs(r.spring_angles_rad[2]) == pytest.approx(0.375, abs=0.005)
    assert any(a.min_pressure_kPa == pytest.approx(135.68, abs=0.01) for a in r.alternatives)
    q = robot.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    np.testing.assert_allclose(_residual(robot, q, target, load), 0, atol=1e-9)
    assert statics.stability_margin(robot, q, load) > 0
    ref = reference_search(robot, target, load, seed=3)
    p_ref = min(float(_pressure(robot, x, sf)) for x in ref)
    assert r.min_pressure_kPa <= p_ref * (1 + RTOL_GLOBAL_PRESSURE)
    assert p_ref == pytest.approx(r.min_pressure_kPa, rel=RTOL_GLOBAL_PRESSURE)


def test_mirror_images_are_equilibria_of_the_same_pressure(robot):
    from inflarm_opt.pose.search import mirror

    stable, _, _ = search(robot, [0.7, 0.4, 0.5], [0, 10, -15])
    for c in stable:
        m = mirror(robot.structure, c.q)
        np.testing.assert_allclose(statics.ee_position(robot, m), [0.7, 0.4, 0.5], atol=1e-12)
        np.testing.assert_allclose(statics.equilibrium_residual(robot, m, [0, 10, -15]), 0,
                                   atol=1e-10)
        assert _pressure(robot, m) == pytest.approx(_pressure(robot, c.q), rel=1e-12)


def test_search_cost_is_its_seed_count(robot):
    _, _, starts = search(robot, [0.7, 0.4, 0.5], [0, 10, -15])
    assert starts == seed_count()
    _, _, fewer = search(robot, [0.7, 0.4, 0.5], [0, 10, -15], extra_seeds=0)
    assert fewer == seed_count(0) < starts


# --- trajectories: continuous motion only ------------------------------------------------------

SOFT_AXIS_PATH = (32.6, [0.023, -0.102, 1.073], [-0.118, -0.028, 0.68], [-1.55, -4.74, -3.8])


def _soft_axis_case():
    k, a, b, f = SOFT_AXIS_PATH
    robot = robot_with_k(k, pressure_range_kPa=(1.0, 200.0), tested_pressures_kPa=(10.0,))
    return robot, np.linspace(a, b, 15), np.array(f)


def test_soft_path_near_the_axis_is_solved_on_one_continuous_branch():
    """A soft-spring path past the yaw axis whose one-solve answer jumps ~180 deg of yaw
    between two samples: retried from per-sample answers continued along the path, it is
    solved with every motor step within the limit."""
    robot, path, load = _soft_axis_case()
    r = ia.solve_trajectory(robot, path, load)
    limit = r.timing_s["max_motor_step_rad"]
    assert r.ok, r.message
    assert r.max_motor_step_rad <= limit
    steps = np.max(np.abs(np.diff(r.motor_angles_rad, axis=0)), axis=1)
    assert np.max(steps) == pytest.approx(r.max_motor_step_rad)
    assert r.verification.ok


@pytest.mark.parametrize("k", [30.0, 172.71])
def test_a_path_through_the_yaw_axis_keeps_its_yaw(k):
    """A straight path through the yaw axis, one sample exactly on it (any yaw reaches it):
    the default step limit no longer lets a 45 deg yaw jump to the axis sample's placeholder
    yaw pass as solved; the arm keeps its yaw and reaches over, every step small, and the
    rigid comparison at the axis sample takes the answer's yaw."""
    robot = robot_with_k(k)
    path = np.linspace([0.3, -0.3, 0.8], [-0.3, 0.3, 0.8], 41)
    r = ia.solve_trajectory(robot, path, [0.0, 0.0, -5.0])
    assert r.ok, r.message
    assert r.max_motor_step_rad < np.radians(3.0)
    assert r.timing_s["max_motor_step_rad"] < np.radians(20.0)  # the default limit, now tight
    off = np.arange(41) != 20  # on the axis the yaw is free: Newton may move it a hair
    np.testing.assert_allclose(r.motor_angles_rad[off, 0], -np.pi / 4, atol=1e-9)
    assert abs(r.motor_angles_rad[20, 0] + np.pi / 4) < 1e-3
    assert np.abs(r.motor_angles_rad - r.rigid_motor_angles_rad)[20, 0] < 1e-12
    for i in (0, 20, 40):  # forward statics lands on the targets
        sim = ia.simulate(robot, r.motor_angles_rad[i], [0.0, 0.0, -5.0])
        np.testing.assert_allclose(sim.ee_position_m, path[i], atol=1e-9)


def test_a_tight_step_limit_makes_the_path_discontinuous_naming_the_sample():
    robot, path, load = _soft_axis_case()
    r = ia.solve_trajectory(robot, path, load, max_motor_step_rad=np.radians(0.5))
    assert r.status == ia.Status.DISCONTINUOUS and not r.ok
    assert "between samples" in r.message and "limit 0.5 deg" in r.message
    assert r.recommended_pressure_kPa is None
    # the same jumping path over the pressure range is still no continuous path (it was
    # pressure_exceeded, "the path needs ..."; at that pressure no continuous path exists)
    low = dataclasses.replace(robot, pressure_range_kPa=(1.0, 0.5 * r.min_pressure_kPa),
                              tested_pressures_kPa=(1.0,))
    r2 = ia.solve_trajectory(low, path, load, max_motor_step_rad=np.radians(0.5))
    assert r2.status == ia.Status.DISCONTINUOUS, r2.message
    assert f"(above the robot's maximum, {0.5 * r.min_pressure_kPa:g} kPa)" in r2.message
    assert "between samples" in r2.message


def test_no_solved_path_steps_beyond_its_limit():
    rng = np.random.default_rng(4)
    for _ in range(6):
        robot = robot_with_k(rng.uniform(10, 40), pressure_range_kPa=(1.0, 200.0),
                             tested_pressures_kPa=(10.0,))
        a, b = rng.uniform(-0.3, 0.3, (2, 3)) + [0, 0, 0.9]
        r = ia.solve_trajectory(robot, np.linspace(a, b, 12), rng.uniform(-8, 8, 3))
        if r.ok:
            assert r.max_motor_step_rad <= r.timing_s["max_motor_step_rad"] + 1e-12


def test_a_jump_to_the_mirror_branch_is_never_a_step_by_default():
    """A soft path 27-38 mm from the yaw axis: the rigid yaw sweeps 60 deg a sample, so 3x it
    had allowed 181 deg and a 179.6 deg jump to the mirror branch was solved with a warning.
    The default is now at most 90 deg beyond the rigid step (150 deg here): the path is solved
    on one branch, 1.98 deg steps."""
    links = (ia.Link(length_m=0.40668912865415086,
                     stiffness_Nm_per_rad=(19.808847225947908, 24.66237491905698)),
             ia.Link(length_m=0.5974286239773585, hinge_offset_m=0.19488771442043987,
                     stiffness_Nm_per_rad=24.66237491905698))
    robot = ia.Robot(links=links, pressure_range_kPa=(5.0, 100.0))
    path = np.linspace([-0.06436043136432647, 0.07446538772298364, -0.5235414183833458],
                       [0.03528853562610501, -0.03396513064117068, -0.36912192701504776], 41)
    r = ia.solve_trajectory(robot, path, [-5.252221389534701, 16.178694356089547,
                                          4.959464119284553])
    assert r.status == ia.Status.SOLVED
    assert np.radians(140.0) < r.timing_s["max_motor_step_rad"] < np.radians(170.0)
    assert r.max_motor_step_rad < np.radians(2.0)
    assert r.min_pressure_kPa == pytest.approx(19.51, abs=0.01)


def test_trajectory_task_takes_max_motor_step_deg(tmp_path, capsys):
    from inflarm_opt.cli import main

    robot, path, load = _soft_axis_case()
    task = tmp_path / "t.yaml"
    task.write_text(
        "robot: {spring_stiffness_Nm_per_rad: 32.6, pressure_range_kPa: [1, 200],"
        " tested_pressures_kPa: [10]}\n"
        f"task: {{kind: trajectory, start_m: {path[0].tolist()}, end_m: {path[-1].tolist()},"
        f" samples: 15, load_N: {load.tolist()}, max_motor_step_deg: 0.5}}\n")
    assert main(["trajectory", str(task)]) == 1
    assert "status: discontinuous" in capsys.readouterr().out


# --- estimation: ambiguity named -----------------------------------------------------------------

#: A load recovered from noise-free torques: 1e-9 N per unit of the reading's condition number.
ATOL_LOAD_PER_COND_N = 1e-9


@pytest.fixture(scope="module")
def random_readings():
    """600 readings simulated at stable rest on the article's robot (random angles and loads)."""
    rng = np.random.default_rng(1)
    robot, n = ia.Robot(), 600
    qm = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-1.2, 1.2, n),
                          rng.uniform(0.3, 2.8, n)])
    loads = rng.uniform(-20, 20, (n, 3))
    sims = [ia.simulate(robot, a, f) for a, f in zip(qm, loads)]
    assert all(s.ok for s in sims)
    tau = np.array([s.motor_torques_Nm for s in sims])
    log = ia.estimate_log(robot, np.arange(n) * 0.01, qm, tau, 60.0, progress=False)
    return robot, qm, tau, loads, log


def test_ambiguous_readings_list_every_candidate(random_readings):
    robot, qm, tau, loads, log = random_readings
    e = log.estimates
    amb = np.flatnonzero(e.status == ia.Status.AMBIGUOUS)
    assert amb.size >= 3, "the random set has readings with two stable roots within M_w"
    assert log.summary()["counts"][ia.Status.AMBIGUOUS] == amb.size
    for i in amb:
        cands = e.candidates[i]
        assert len(cands) >= 2
        mw = statics.wrinkling_moments(robot, 60.0)
        for c in cands:  # each candidate explains the same torques, at a stable rest
            q = robot.structure.assemble(qm[i], c["spring_angles_rad"])
            np.testing.assert_allclose(statics.motor_load_torques(robot, q, c["load_N"]), tau[i],
                                       atol=1e-9)
            np.testing.assert_allclose(statics.equilibrium_residual(robot, q, c["load_N"]), 0,
                                       atol=1e-9)
            assert statics.stability_margin(robot, q, c["load_N"]) > 0
            assert np.all(statics.link_moments(robot, q) <= mw + 1e-9)
        loads_found = np.array([c["load_N"] for c in cands])
        assert np.min(np.linalg.norm(loads_found - loads[i], axis=1)) < 1e-6  # truth listed
        assert len({tuple(np.round(x, 6)) for x in loads_found}) == len(cands)  # distinct
    r = log.reading(int(amb[0]))
    assert not r.ok and len(r.to_dict()["candidates"]) == len(e.candidates[amb[0]])


def test_search_starts_stopped_at_the_readings_root_lose_no_other_root(random_readings):
    """The ambiguity search stops a start that comes within ANCHOR_RADIUS of its reading's own
    root and returns that root. Against the same starts run to the end: every start that ends
    on another root ends there with the anchor too (to 1e-9), and every stopped one would
    have ended on the reading's root (to 1e-6)."""
    from inflarm_opt.estimation import problem as ep
    from inflarm_opt.estimation import solve as es

    robot, qm, tau, _, log = random_readings
    e = log.estimates
    idx = np.flatnonzero(np.all(np.isfinite(e.spring_angles_rad), axis=1))
    X = np.full((3 + robot.structure.n_springs, len(qm)), np.nan)
    X[:, idx] = np.hstack([e.load_N[idx], e.spring_angles_rad[idx]]).T
    pr, p = ep.build_estimation(robot), np.full(len(qm), 60.0)
    rep, free = es._seeded_roots(pr, robot, qm, tau, idx, es.AMBIGUITY_SEEDS, p, X)
    _, held = es._seeded_roots(pr, robot, qm, tau, idx, es.AMBIGUITY_SEEDS, p, X, anchored=True)
    own = np.max(np.abs(held - X[:, rep]), axis=0) == 0.0
    assert 0.8 * rep.size < own.sum() < rep.size  # most starts come back (89 %), not all
    np.testing.assert_allclose(free[:, own], X[:, rep[own]], rtol=0, atol=1e-6)
    done = ~own & np.all(np.isfinite(free), axis=0) & np.all(np.isfinite(held), axis=0)
    assert done.sum() > 50
    np.testing.assert_allclose(held[:, done], free[:, done], rtol=0, atol=1e-9)


def test_the_search_in_blocks_finds_what_it_finds_at_once(random_readings, monkeypatch):
    """The ambiguity search runs SEARCH_BLOCK readings at a time (bounded memory): in blocks
    of 37 readings it lists the same candidates of the same readings as in one block."""
    from inflarm_opt.estimation import solve as es

    robot, qm, tau, _, log = random_readings
    monkeypatch.setattr(es, "SEARCH_BLOCK", 37)
    small = ia.estimate_log(robot, np.arange(len(qm)) * 0.01, qm, tau, 60.0, progress=False)
    a, b = log.estimates, small.estimates
    assert list(a.status) == list(b.status)
    np.testing.assert_array_equal(a.load_N, b.load_N)
    assert [len(c) for c in a.candidates] == [len(c) for c in b.candidates]
    for ca, cb in zip(a.candidates, b.candidates):
        for x, y in zip(ca, cb):
            np.testing.assert_array_equal(x["load_N"], y["load_N"])


def test_unambiguous_readings_recover_the_load(random_readings):
    robot, qm, tau, loads, log = random_readings
    e = log.estimates
    solved = e.status == ia.Status.SOLVED
    assert solved.sum() >= 500
    err = np.linalg.norm(e.load_N[solved] - loads[solved], axis=1)
    assert np.all(err <= ATOL_LOAD_PER_COND_N * np.maximum(1.0, e.condition_number[solved]))
    assert all(len(c) == 0 for c in e.candidates[solved])  # listed only when ambiguous


def test_a_single_ambiguous_reading_is_not_solved(random_readings):
    robot, qm, tau, loads, log = random_readings
    i = int(np.flatnonzero(log.estimates.status == ia.Status.AMBIGUOUS)[0])
    r = ia.estimate(robot, qm[i], tau[i], 60.0)
    assert r.status == ia.Status.AMBIGUOUS and "stable equilibria" in r.message
    off = ia.estimate(robot, qm[i], tau[i], 60.0, ambiguity_seeds=0)
    assert off.status == ia.Status.SOLVED  # the local solve alone cannot tell


def reference_roots(robot, qm, tau, p, n=600, seed=0, iters=40, h=1e-7):
    """Every stable root within M_w(p) of one reading that damped Newton (numpy, a
    central-difference Jacobian of the model's residuals) reaches from n random starts: spring
    angles uniform in the box |q_k| <= M_w(p) / k (where every such root lies) and over +-90
    deg, the load the least-squares fit of the torques there. (roots (m, 7): [f_e; q_k])."""
    st, rng = robot.structure, np.random.default_rng(seed)
    k = np.asarray(robot.params.k)
    box = np.minimum(statics.wrinkling_moments(robot, p)[list(st.spring_link)] / k, np.pi / 2)
    QK = np.vstack([rng.uniform(-box, box, (n // 2, st.n_springs)),
                    rng.uniform(-np.pi / 2, np.pi / 2, (n - n // 2, st.n_springs))])
    QM = np.repeat(np.asarray(qm, float)[None], n, axis=0)

    def g(X):
        q = st.assemble(QM, X[:, 3:])
        return np.hstack([statics.motor_torque_residual(robot, q, X[:, :3], tau),
                          statics.equilibrium_residual(robot, q, X[:, :3])])

    J = statics.jacobian(robot, st.assemble(QM, QK))[:, :3, list(st.motor_joints)]
    F0 = np.array([np.linalg.lstsq(A.T, tau, rcond=None)[0] for A in J])
    X = np.hstack([F0, QK])
    for _ in range(iters):
        r = g(X)
        D = np.stack([(g(X + h * e) - g(X - h * e)) / (2 * h) for e in np.eye(X.shape[1])], -1)
        with np.errstate(all="ignore"):
            step = np.linalg.solve(D, r[..., None])[..., 0]
        step = np.where(np.isfinite(step), step, 0.0)
        X_new = X - 0.125 * step  # the longest of the lengths that lowers |g|, else the shortest
        for a in (0.25, 0.5, 1.0):
            trial = X - a * step
            with np.errstate(all="ignore"):
                better = np.linalg.norm(g(trial), axis=1) < np.linalg.norm(r, axis=1)
            X_new = np.where(better[:, None], trial, X_new)
        X = X_new
    q = st.assemble(QM, X[:, 3:])
    ok = (np.max(np.abs(g(X)), axis=1) < 1e-9) & (np.max(np.abs(X[:, 3:]), axis=1) < np.pi / 2)
    ok &= statics.stability_margin(robot, q, X[:, :3]) > 0
    ok &= np.all(statics.link_moments(robot, q) <= statics.wrinkling_moments(robot, p), axis=1)
    roots = []
    for x in X[ok]:
        if all(np.max(np.abs(x - y)) > 1e-6 for y in roots):
            roots.append(x)
    return np.array(roots)


#: Readings of soft springs (k = 60 Nm/rad) at 60 kPa with three stable roots within M_w(p)
#: (two of them the arm bent sideways under a large load, link 2 near its wrinkling moment):
#: 8 quasi-random starts alone had called the first solved and found two roots of the second.
#: (motor angles, torques, the load simulated).
EDGE_READINGS = [
    ([1.6054528489262854, 0.45370783974315554, 2.2676456350639107],
     [-0.25074738891294, -0.852065831107083, 3.600677866006503],
     [-9.514496108862215, 1.6817614531139995, -7.493234613268838]),
    ([-2.04549830140932, 0.48605531974381844, 2.274934864783773],
     [-0.10053211314958325, -1.0612213206261523, -0.9322879819003469],
     [2.398271948745327, -3.5409782363727267, 0.7620306023463606]),
]


@pytest.mark.parametrize("reading", EDGE_READINGS)
def test_the_wrinkling_edge_starts_find_the_sideways_roots(reading):
    """Every stable root within M_w that an independent 600-start search finds is listed,
    the simulated load among them."""
    rb = robot_with_k(60.0)
    qm, tau, load = (np.asarray(v) for v in reading)
    ref = reference_roots(rb, qm, tau, 60.0)
    assert len(ref) == 3
    r = ia.estimate(rb, qm, tau, 60.0)
    assert r.status == ia.Status.AMBIGUOUS
    found = np.array([np.concatenate([c["load_N"], c["spring_angles_rad"]])
                      for c in r.to_dict()["candidates"]])
    assert len(found) == len(ref)
    for x in ref:
        assert np.min(np.max(np.abs(found - x), axis=1)) < 1e-6
    assert np.min(np.linalg.norm(found[:, :3] - load, axis=1)) < 1e-6


def test_a_reading_newton_misses_is_answered_from_the_search_starts():
    """Soft springs (k = 60 Nm/rad), random torques: readings where the guess, Newton and the
    restarts find no stable root, but a start of the search does, are answered (never
    not_converged or unstable beside a verified stable root). The rescued answers explain the
    torques at a stable rest (forward statics lands on them) and none is lost against the
    run without the search."""
    rb = robot_with_k(60.0)
    rng = np.random.default_rng(5)
    qm = rng.uniform([-3, -1, 0.2], [3, 2.5, 2.8], (600, 3))
    tau = rng.uniform(-15, 15, (600, 3))
    on = ia.estimate_log(rb, np.arange(600) * 0.01, qm, tau, 60.0, progress=False).estimates
    off = ia.estimate_log(rb, np.arange(600) * 0.01, qm, tau, 60.0, progress=False,
                          ambiguity_seeds=0).estimates
    failed = np.isin(off.status, [ia.Status.NOT_CONVERGED, ia.Status.UNSTABLE])
    rescued = np.flatnonzero(failed & np.isin(on.status, list(ia.estimation.solve.ANSWERED)))
    assert rescued.size >= 5
    assert not np.any(np.isin(off.status, list(ia.estimation.solve.ANSWERED))
                      & ~np.isin(on.status, list(ia.estimation.solve.ANSWERED)))
    for i in rescued:
        q = rb.structure.assemble(qm[i], on.spring_angles_rad[i])
        np.testing.assert_allclose(statics.motor_load_torques(rb, q, on.load_N[i]), tau[i],
                                   atol=1e-9)
        assert statics.stability_margin(rb, q, on.load_N[i]) > 0
        sim = ia.simulate(rb, qm[i], on.load_N[i], on.spring_angles_rad[i])
        assert sim.ok
        np.testing.assert_allclose(sim.spring_angles_rad, on.spring_angles_rad[i], atol=1e-9)
    one = ia.estimate(rb, [0.8854740063568252, 0.5742805016000887, 2.101139472769435],
                      [6.461304107375117, 11.555971109068071, -0.19452835298272397], 60.0)
    assert one.status == ia.Status.OUTSIDE_VALIDITY  # link 2 at 38 Nm against M_w = 24.6 Nm
    np.testing.assert_allclose(one.load_N, [-70.92456, 28.04913, -20.39434], atol=1e-4)


def test_a_log_keeps_an_ambiguous_reading_ambiguous_when_continuity_picks():
    """The candidate continuous with the previous reading is chosen among the observable ones:
    a soft arm with weight whose 4th reading is ambiguous alone was unobservable in a log (its
    nearest candidate has cond 126 > 100)."""
    links = (ia.Link(length_m=0.9596211470963645, hinge_offset_m=0.4680446238093285,
                     radius_m=0.08916892804903266,
                     stiffness_Nm_per_rad=(35.68441952436339, 17.54529784223923),
                     mass_kg=0.10012190386014842),
             ia.Link(length_m=0.6530173247514048, hinge_offset_m=0.27404447587201736,
                     radius_m=0.032504562813320044,
                     stiffness_Nm_per_rad=(28.95446194848105, 25.532114141143175),
                     mass_kg=0.11713130199056325))
    rb = ia.Robot(links=links, pressure_range_kPa=(20.0, 182.8515846466601),
                  wrinkling_criterion="onset", gravity_m_per_s2=(0.0, 0.0, -9.81),
                  elbow_motor_mass_kg=0.2742664134684121, ee_mass_kg=0.12749565031987675)
    qm = [[1.1282200100225301, 2.238025505526502, -2.0383550458201976],
          [1.8346773564131809, -1.4490117635892437, -1.460367465492278],
          [-1.7164686537083402, -2.8400406499673605, -0.48419315884176006],
          [0.6394956980965159, -1.814691194327195, 3.0416058627195444]]
    tau = [[-0.2725439855336814, -6.08340005385617, 3.6750066557310284],
           [0.020267602539370072, -0.6891217718924033, 1.2726065442402157],
           [19.029113458552263, 23.573492816367327, 8.367599641576065],
           [0.040995805958637666, -1.4052992586863293, 3.7567631844245284]]
    p = 74.44435911152365
    alone = [ia.estimate(rb, a, b, p) for a, b in zip(qm, tau)]
    log = ia.estimate_log(rb, np.arange(4.0), qm, tau, p, progress=False).estimates
    assert [str(r.status) for r in alone] == [str(x) for x in log.status]
    assert log.status[3] == ia.Status.AMBIGUOUS and log.condition_number[3] <= 100


AMB_LOG = np.array([  # k = 40: a path whose last reading has 3 stable roots within M_w
    [3.81, -13.477815713972099, 51.488164512010265, 72.353220275393909, -2.1210885355941387,
     13.365297227063616, 3.3969857606248537],
    [3.82, -12.788010318187698, 51.525354859673016, 72.789610768412174, -1.8213330979242388,
     13.83686090533573, 3.7044706538217476],
    [3.83, -12.095049672208471, 51.550616748482327, 73.2175472500778, -1.5197668422575901,
     14.302727436267912, 4.0135380324001071],
    [3.86, -9.9989496490603518, 51.554751219402114, 74.45012039352595, -0.61129989839368593,
     15.659509403632578, 4.9418554797127081]])


def test_a_reading_whose_newton_root_is_unobservable_is_ambiguous_alone_as_in_a_log():
    """Newton's root of the last reading has cond 3.83 over the limit 3.5; the search finds two
    more stable roots within M_w (cond 3.46 and 2.99). In a log the reading was ambiguous,
    answered by an observable candidate; alone it had been unobservable, with no load."""
    robot = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=40.0),) * 2)
    qm, tau = np.radians(AMB_LOG[:, 1:4]), AMB_LOG[:, 4:]
    one = ia.estimate(robot, qm[-1], tau[-1], 60.0, max_condition_number=3.5)
    log = ia.estimate_log(robot, AMB_LOG[:, 0], qm, tau, 60.0, progress=False,
                          max_condition_number=3.5).estimates
    assert one.status == log.status[-1] == ia.Status.AMBIGUOUS, one.message
    assert len(one.candidates) == 3 and one.condition_number <= 3.5
    assert log.condition_number[-1] <= 3.5
    truth = [c["load_N"] for c in one.candidates]
    assert any(np.allclose(one.load_N, f, atol=1e-9) for f in truth)
    assert any(np.allclose(log.load_N[-1], f, atol=1e-9) for f in truth)


def test_an_unstable_root_is_unstable_whatever_its_condition_number():
    """At motor angles where the rigid arm's cond is 4.5, Newton's only root bends a spring
    -85.8 deg and is unstable (-2.9e4 Nm/rad), its cond 111: the reading had been called
    unobservable (arm nearly stretched), as if the torques could not determine a load."""
    r = ia.estimate(ia.Robot(), np.radians([30, 30, 60]), [500, -900, 300], 60)
    assert r.status == ia.Status.UNSTABLE, r.message
    assert r.stiffness_margin_Nm_per_rad < 0 and np.all(np.isnan(r.load_N))


def test_ambiguous_log_rows_carry_their_candidates_in_the_csv(random_readings, tmp_path):
    import csv
    import json

    from inflarm_opt.estimation.cli import CSV_HEADER, csv_lines

    robot, qm, tau, loads, log = random_readings
    rows = list(csv.reader(csv_lines(log.estimates, log.times_s)))
    assert all(len(r) == len(CSV_HEADER) for r in rows)
    col = CSV_HEADER.index("n_candidates")
    amb = np.flatnonzero(log.estimates.status == ia.Status.AMBIGUOUS)
    assert amb.size
    for i in amb:
        cands = json.loads(rows[i][col + 1])
        assert int(rows[i][col]) == len(cands) >= 2
        np.testing.assert_allclose(cands[0]["load_N"], log.estimates.load_N[i], atol=1e-8)


# --- no solvable task called impossible ----------------------------------------------------------

N_FUZZ = 350
FUZZ_REFERENCE_STARTS = 48


def _random_robot(rng):
    def link():
        L = float(rng.uniform(0.3, 0.8))
        k = tuple(float(x) for x in rng.uniform(20, 300, 2))
        return ia.Link(length_m=L, hinge_offset_m=float(rng.uniform(0.02, 0.3) * L),
                       radius_m=float(rng.uniform(0.03, 0.08)), stiffness_Nm_per_rad=k)
    lo = float(rng.uniform(0, 20))
    hi = lo + float(rng.uniform(5, 100))
    limits = None
    if rng.random() < 0.5:  # off-centre limits, e.g. a yaw of 0-300 deg
        limits = []
        for _ in range(3):
            a = float(rng.uniform(-2 * np.pi, np.pi))
            limits.append((a, a + float(rng.uniform(np.pi / 2, 2 * np.pi))))
    return ia.Robot(links=(link(), link()), pressure_range_kPa=(lo, hi),
                    tested_pressures_kPa=(hi,), motor_limits_rad=limits,
                    wrinkling_criterion=str(rng.choice(["article", "onset", "collapse"])))


def _runnable(robot, q, target, load):
    """An independent check: q is an answer the robot can run (within its pressure range)."""
    from inflarm_opt.core.angles import into_limits

    st = robot.structure
    q = q.copy()
    m = list(st.motor_joints)
    q[m] = into_limits(q[m], robot.motor_limits_rad)
    if robot.motor_limits_rad is not None and any(
            not lo - 1e-9 <= a <= hi + 1e-9 for a, (lo, hi) in zip(q[m], robot.motor_limits_rad)):
        return False
    return _pressure(robot, q) <= robot.pressure_range_kPa[1]


@pytest.mark.slow
def test_failure_statuses_are_confirmed_and_no_solvable_task_is_called_impossible():
    import dataclasses

    rng = np.random.default_rng(7)
    seen, problems = {}, []
    for i in range(N_FUZZ):
        robot = _random_robot(rng)
        lim = robot.motor_limits_rad
        qm = np.array([rng.uniform(a, b) for a, b in lim]) if lim else \
            rng.uniform([-np.pi, -1.4, 0.2], [np.pi, 1.4, 2.8])
        target = kin.forward_kinematics(qm, kin.rigid_dh(robot))
        load = rng.uniform(-15, 15, 3)
        r = ia.solve_pose(robot, target, load)
        seen[str(r.status)] = seen.get(str(r.status), 0) + 1
        if r.ok:
            continue
        wide = dataclasses.replace(robot, pressure_range_kPa=(robot.pressure_range_kPa[0], 1e6),
                                   tested_pressures_kPa=(1e6,), motor_limits_rad=None)
        ref = reference_search(wide, target, load, n=FUZZ_REFERENCE_STARTS, seed=i)
        if any(_runnable(robot, q, target, load) for q in ref):
            problems.append((i, str(r.status), "a runnable answer exists"))
            continue
        free = ia.solve_pose(wide, target, load)
        if r.status == ia.Status.PRESSURE_EXCEEDED:  # the same limits, any pressure
            more = ia.solve_pose(dataclasses.replace(wide, motor_limits_rad=lim), target, load)
            ok = more.ok and more.min_pressure_kPa > robot.pressure_range_kPa[1] - 1e-9
        elif r.status == ia.Status.JOINT_LIMITS:
            ok = free.ok and lim is not None
        elif r.status == ia.Status.UNSTABLE_EQUILIBRIUM:
            ok = not search(robot, target, load)[0]
        else:  # unreachable or not converged: no stable equilibrium on the target at all
            ok = not free.ok
        if not ok:
            problems.append((i, str(r.status), free.status, free.message[:80]))
    assert not problems, problems[:5]
    assert seen.get("solved", 0) >= N_FUZZ // 3, seen


def test_batched_searches_give_each_targets_own_answer():
    from inflarm_opt.pose.solve import solve_poses

    rng = np.random.default_rng(11)
    targets = [rng.uniform(-1.1, 1.1, 3) for _ in range(24)] + [[0, 0, 0.5], [2, 0, 0]]
    for load, expect in (([0, 10, -15], "solved"), ([0, 0, -90], "pressure_exceeded")):
        many = solve_poses(ia.Robot(), targets, load)
        for t, r in zip(targets, many):
            one = ia.solve_pose(ia.Robot(), t, load)
            assert r.status == one.status and r.branch == one.branch
            np.testing.assert_array_equal(r.motor_angles_rad, one.motor_angles_rad)
            assert r.min_pressure_kPa == one.min_pressure_kPa or \
                (np.isnan(r.min_pressure_kPa) and np.isnan(one.min_pressure_kPa))
            assert [a.branch for a in r.alternatives] == [a.branch for a in one.alternatives]
        assert {str(r.status) for r in many} >= {expect, "unreachable"}


def test_a_bent_arm_reaches_inside_the_rigid_arms_inner_radius():
    """A soft first link under load can put the end effector closer to the shoulder than
    |L1 - L2| (0.6 m here): the pose is solved there, not refused by the rigid annulus; a stiff
    arm's inner target stays unreachable with the rigid reach in the message."""
    soft = ia.Robot(links=(ia.Link(length_m=1.0, hinge_offset_m=0.5, stiffness_Nm_per_rad=8.0),
                           ia.Link(length_m=0.4, hinge_offset_m=0.05,
                                   stiffness_Nm_per_rad=100.0)),
                    pressure_range_kPa=(0.0, 1000.0))
    qm = [0.6019447903821522, -0.5121794275147773, 2.891411847370775]
    f = [-21.20999063875921, -26.830996575372026, 19.83313899172893]
    sim = ia.simulate(soft, qm, f)
    assert sim.ok and np.linalg.norm(sim.ee_position_m) < 0.6
    r = ia.solve_pose(soft, sim.ee_position_m, f)
    assert r.ok, r.message
    q = soft.structure.assemble(r.motor_angles_rad, r.spring_angles_rad)
    np.testing.assert_allclose(kin.forward_kinematics(q, kin.flexible_dh(soft)),
                               sim.ee_position_m, atol=1e-9)
    assert r.min_pressure_kPa <= 18.3 + 1e-3  # the simulated rest needs 18.3 kPa
    stiff = ia.Robot(links=(ia.Link(length_m=1.0), ia.Link(length_m=0.4)))
    u = ia.solve_pose(stiff, [0.3, 0.1, 0.2], [0.0, 0.0, -5.0])
    assert u.status == ia.Status.UNREACHABLE and "reaches 0.6000 to 1.4000 m" in u.message
    # a path of such targets: guessed from the poses continued along it, verified per sample
    path = np.linspace(sim.ee_position_m, sim.ee_position_m + [0.01, 0.0, 0.0], 3)
    t = ia.solve_trajectory(soft, path, f)
    assert t.ok, t.message
    assert t.verification.ok and np.all(np.isnan(t.rigid_motor_angles_rad))
    s = ia.solve_trajectory(stiff, np.linspace([0.3, 0.1, 0.2], [0.9, 0.1, 0.2], 5), [0, 0, -5])
    assert s.status == ia.Status.UNREACHABLE and "sample 0" in s.message


def test_a_soft_path_outside_the_motor_limits_is_joint_limits():
    """Every sample's pose is joint_limits and the path without the limits solves (from its
    own retries, not from the first guess): the path is joint_limits, not not_converged."""
    robot = ia.Robot(
        links=(ia.Link(length_m=0.7089976918228054, hinge_offset_m=0.3002544819681501,
                       radius_m=0.03448918083431936,
                       stiffness_Nm_per_rad=(11.833058286917122, 40.54937219589185)),
               ia.Link(length_m=0.8813452250881209, hinge_offset_m=0.3103620559844865,
                       radius_m=0.07040232187170896,
                       stiffness_Nm_per_rad=(52.583565263561155, 27.38373228388157))),
        pressure_range_kPa=(20.0, 128.2055931848452), wrinkling_criterion="collapse",
        motor_limits_rad=((-3.19439737004558, -1.4926619193063684),
                          (-0.671394173946745, 2.2077199708666146),
                          (-2.3951190797989392, 1.2737487790886748)),
        floor_z_m=-0.43000471253259115)
    path = np.linspace([-0.3542454761165738, 0.4591141627427622, 0.9404415747094095],
                       [-0.6503125369984797, 0.3638605400128549, 0.3057850904454482], 5)
    load = [1.4595844919503285, 2.0319335153489395, -1.9912760061121029]
    r = ia.solve_trajectory(robot, path, load)
    assert r.status == ia.Status.JOINT_LIMITS, r.message
    free = ia.solve_trajectory(dataclasses.replace(robot, motor_limits_rad=None), path, load)
    assert free.ok


def _fuzz_robot(link1, link2, pressure_range, tested):
    """A fuzz helper's robot: each link (length, hinge offset, radius, k), full precision."""
    links = tuple(ia.Link(length_m=a, hinge_offset_m=h, radius_m=r, stiffness_Nm_per_rad=k)
                  for a, h, r, k in (link1, link2))
    return ia.Robot(links=links, pressure_range_kPa=pressure_range, tested_pressures_kPa=tested)


def test_a_target_only_a_folded_arm_reaches_is_unreachable():
    """Springs of 4 Nm/rad under 21 N: no equilibrium with the springs within +-90 deg gets
    near the target (an independent multi-start finds none), only folded ones do; the pose
    was not_converged (the least-distance check counted the folded arm), now unreachable,
    naming how close the admissible arm gets."""
    robot = _fuzz_robot(
        (0.5270837008865632, 0.03491586437103697, 0.06390422427966198,
         (4.086604618742961, 4.0887900357362135)),
        (0.8022320735951474, 0.23383038931030228, 0.05319184428447001,
         (18.63845950068238, 4.655227000566496)), (5.0, 200.0), (10.0, 50.0, 100.0, 200.0))
    target = [0.06425608578305382, 0.018133389887167763, -0.9575293442451482]
    load = [-19.269975017637236, 0.7188551508571654, 7.85748243958732]
    r = ia.solve_pose(robot, target, load)
    assert r.status == ia.Status.UNREACHABLE and "no closer than" in r.message
    gap = float(r.message.split("no closer than ")[1].split(" m")[0])
    assert gap > 0.1
    assert not reference_search(robot, np.array(target), np.array(load), seed=1)


def test_a_valid_root_the_search_finds_replaces_an_answer_that_wrinkles_a_link():
    """Newton's first root explains the torques with a link at 51.18 Nm over M_w = 22.12; the
    ambiguity search finds the true one, the only stable root within M_w (10.05 / 7.96 Nm):
    it is the answer (the reading had been outside_validity, 68 N off)."""
    links = (ia.Link(length_m=0.4248383175784277, radius_m=0.06264773863401848,
                     link_model=ia.BeamLinkModel(hinges=4, young_modulus_MPa=134.39875973730224)),
             ia.Link(length_m=0.8023197377841054, radius_m=0.05313867104715888,
                     link_model=ia.BeamLinkModel(hinges=5, young_modulus_MPa=130.49284485167487)))
    robot = ia.Robot(links=links)
    qm = [-0.0612830331412253, -0.4258824825382688, -1.6489047835369601]
    truth = np.array([-11.813428937520964, 4.444991380314942, -0.6555312658073706])
    tau = ia.simulate(robot, qm, truth).motor_torques_Nm
    r = ia.estimate(robot, qm, tau, 59.73620237782491)
    assert r.status == ia.Status.SOLVED, r.message
    np.testing.assert_allclose(r.load_N, truth, atol=1e-8)
    off = ia.estimate(robot, qm, tau, 59.73620237782491, ambiguity_seeds=0)
    assert off.status == ia.Status.OUTSIDE_VALIDITY  # Newton alone lands on the other root
    log = ia.estimate_log(robot, [0.0], [qm], [tau], 59.73620237782491, progress=False)
    assert log.estimates.status[0] == ia.Status.SOLVED


def test_a_path_is_retried_from_a_cheaper_branch_whose_first_solve_found_no_path():
    """A soft link 2 (15.3 Nm/rad), a path 2.6 cm from the yaw axis: the cheapest branch at
    sample 0 (12.18 kPa there) gave no continuous path from its first guess and its mirror
    was skipped, so the path came out at 27.40 kPa on another branch. That branch and its
    mirror are now continued sample by sample: 13.21 kPa, continuous and verified."""
    p_range = (3.740231324949459, 403.74023132494943)
    robot = _fuzz_robot((0.30233480482385194, 0.07603015481050907, 0.03257849622242873,
                         249.29485772143352),
                        (0.6291091206773647, 0.1643695982417578, 0.03047696262268875,
                         15.308962826816323), p_range, p_range)
    path = np.linspace([-0.00122938813962935, 0.02410636973113858, 0.3801649447221779],
                       [0.00133091805937942, -0.02609721192765262, 0.3801649447221779], 18)
    load = np.array([-2.443671336820733, 1.6582874099563378, 3.8514232455200195])
    r = ia.solve_trajectory(robot, path, load)
    assert r.status == ia.Status.SOLVED and r.verification.ok
    assert r.min_pressure_kPa == pytest.approx(13.2112, abs=1e-3)
    assert r.max_motor_step_rad <= r.timing_s["max_motor_step_rad"]
    poses = [ia.solve_pose(robot, t, load) for t in path]  # no path below the worst sample
    assert r.min_pressure_kPa >= max(p.min_pressure_kPa for p in poses) - 1e-9


def test_a_bent_family_between_two_sweep_planes_is_found_at_every_load():
    """Springs of 25 / 40 Nm/rad, target [0.65, 0.05, 0.65] m: a family bent 20-25 deg out of
    its plane (yaw -29.2 deg) lies between two planes of an 8-yaw sweep, and its Newton basin
    from their seeds is fractal: it was found for 4 of 9 loads within 0.1 % of 27.14 N, and
    the pose at the payload job's own load reported 51.40 kPa where 45.00 holds (and is what
    that load needs: the payload job's answer at 45 kPa). With 12 yaws every load finds it,
    and the minimum pressure is continuous in the load."""
    robot = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=(25.0, 40.0)),) * 2)
    target = [0.65, 0.05, 0.65]
    load = np.array([7.797554428484102, 0.0, -25.99184809494701])
    pressures = []
    for scale in np.linspace(0.999, 1.001, 9):
        r = ia.solve_pose(robot, target, load * scale)
        assert r.ok, r.message
        yaws = [r.motor_angles_rad[0]] + [a.motor_angles_rad[0] for a in r.alternatives]
        assert min(abs(np.degrees(y) + 29.24) for y in yaws) < 0.5
        pressures.append(r.min_pressure_kPa)
    assert pressures[4] == pytest.approx(45.0, abs=1e-3)
    assert np.all(np.diff(pressures) > 0) and np.ptp(pressures) < 0.2  # 44.92-45.09 kPa


def test_simulate_grows_the_weight_with_the_load_from_rest():
    """A soft heavy arm under its weight alone: Newton from the unloaded springs had found no
    stable root (not_converged), and the continuation had run only with an external load, the
    full weight at every step. Grown with the load from rest, the weight bends it to its stable
    root (springs 80.58 and 24.62 deg in plane, margin 9.99 Nm/rad; an audit found 6 such arms
    in 300)."""
    robot = ia.Robot(links=(ia.Link(mass_kg=1.038, stiffness_Nm_per_rad=17.85),) * 2,
                     gravity_m_per_s2=(0, 0, -9.81), elbow_motor_mass_kg=1.005,
                     ee_mass_kg=1.139)
    qm = [-0.1541, 2.3483, -0.4702]
    for f, what in (([0.0, 0.0, 0.0], "the weight"), ([0.0, 0.0, -1e-9], "the load and the"
                                                       " weight")):
        sim = ia.simulate(robot, qm, f)
        assert sim.ok and sim.verification.stiffness_margin_Nm_per_rad > 9.9, sim.message
        np.testing.assert_allclose(np.degrees(sim.spring_angles_rad), [0, 80.58, 0, 24.62],
                                   atol=0.01)
        assert sim.solver.return_status.endswith(f"{what} applied in 20 steps from rest")
        q = robot.structure.assemble(qm, sim.spring_angles_rad)
        np.testing.assert_allclose(statics.equilibrium_residual(robot, q, f), 0, atol=1e-9)


def test_simulate_loads_the_arm_gradually_where_newton_from_rest_finds_an_unstable_root():
    """From the unloaded springs Newton landed on an unstable root (-13.1 Nm/rad) of an arm
    that has two stable ones at these motor angles; the load applied in 20 steps, as on the
    bench, reaches a stable one, which simulate now reports (1 of about 4,000 round trips)."""
    robot = ia.Robot(links=(
        ia.Link(length_m=0.41275682424154886, hinge_offset_m=0.15264582716481762,
                radius_m=0.03844346827405283,
                stiffness_Nm_per_rad=(210.10137478434262, 121.62439703233102)),
        ia.Link(length_m=0.9367433625581554, hinge_offset_m=0.09499947733540579,
                radius_m=0.05394804910596371,
                stiffness_Nm_per_rad=(269.0006550693022, 112.73785686483691))),
        pressure_range_kPa=(0.001, 1e6))
    f = np.array([57.94144797415362, -3.340984478923776, 57.525078769875])
    qm = np.radians([-173.91050413, -175.8458361, 135.77599795])
    sim = ia.simulate(robot, qm, f)
    assert sim.ok and sim.verification.stiffness_margin_Nm_per_rad > 0, sim.message
    q = robot.structure.assemble(qm, sim.spring_angles_rad)
    np.testing.assert_allclose(statics.equilibrium_residual(robot, q, f), 0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(sim.spring_angles_rad),
                               [0.602, -30.628, 1.771, -27.864], atol=1e-3)
    assert sim.solver.return_status.endswith("the load applied in 20 steps from rest")
    # five times the load: unstable from rest and after the continuation, which the solver
    # line says (it had read "converged in 1 round(s) of 8 steps" alone)
    worse = ia.simulate(robot, qm, 5 * f)
    assert worse.status == "unstable"
    assert worse.solver.return_status.endswith("the load in 20 steps from rest ended on an"
                                               " equilibrium that fails the checks too")


def test_joint_limits_says_when_the_answer_without_them_also_needs_too_much_pressure():
    """Every stable equilibrium on the target lies outside the motor limits and needs 71.08
    kPa or more, over the 66.91 kPa maximum: the message had offered the one without the limits
    as an answer."""
    links = (ia.Link(length_m=0.9773271526184233, hinge_offset_m=0.33545162055519023,
                     radius_m=0.04098815865338422,
                     stiffness_Nm_per_rad=(146.92474247348235, 71.74689052291549)),
             ia.Link(length_m=0.7157851945119342, hinge_offset_m=0.14256590728071838,
                     radius_m=0.0475029007653939,
                     stiffness_Nm_per_rad=(141.40143112758835, 105.41024974022783)))
    robot = ia.Robot(links=links, pressure_range_kPa=(3.32, 66.91),
                     motor_limits_deg=((-149.601, 101.101), (-186.22, -38.24),
                                       (-83.083, 123.004)),
                     wrinkling_criterion="collapse")
    r = ia.solve_pose(robot, [0.35870174652575426, 0.709290938852483, 1.3050551115275846],
                      [-4.920215386978052, 10.604418315082274, 2.3261822594663593],
                      1.399543792377495)
    assert r.status == ia.Status.JOINT_LIMITS
    # the answer nearest the limits (its pressure the message's), every one at 71.08 or more
    assert f"also needs more pressure than the maximum ({r.min_pressure_kPa:.2f} kPa at that" \
        " one" in r.message and r.min_pressure_kPa >= 71.08 - 0.005
    assert "the maximum 66.91 kPa" in r.message


def test_a_path_follows_the_poses_cheapest_branch_even_a_strongly_bent_one():
    """The pose's cheapest equilibrium at sample 0 is a strongly bent family (yaw 83 deg where
    the rigid IK's is 3): from its motor angles with the springs undeflected, Newton lands on
    the elbow-down family, and that path (76.48 kPa) had stood for the branch. The branch's
    own joint angles, springs too, continued along the path hold it: the pose's 74.45 kPa."""
    links = (ia.Link(length_m=0.35, hinge_offset_m=0.02, radius_m=0.05, wall_thickness_m=5e-4,
                     stiffness_Nm_per_rad=45.0),
             ia.Link(length_m=0.9, hinge_offset_m=0.06, radius_m=0.05, wall_thickness_m=5e-4,
                     stiffness_Nm_per_rad=45.0))
    robot = ia.Robot(links=links, pressure_range_kPa=(5, 100),
                     tested_pressures_kPa=(5, 25, 50, 100))
    target, load = np.array([0.0799, 0.0036, -0.5458]), [0.614, -27.998, -3.287]
    pose = ia.solve_pose(robot, target, load)
    assert pose.ok and pose.min_pressure_kPa == pytest.approx(74.45, abs=0.01)
    for method in ("auto", "nlp"):
        path = ia.solve_trajectory(robot, [target, target + [1e-7, 0, 0]], load, method=method)
        assert path.ok, path.message
        assert path.min_pressure_kPa == pytest.approx(pose.min_pressure_kPa, rel=1e-6), method
        assert np.max(np.abs(path.motor_angles_rad[0] - pose.motor_angles_rad)) < 1e-5
