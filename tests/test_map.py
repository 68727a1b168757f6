"""Capability maps (issue 14, item 3 and the local part of item 5): every point the pose's or
the payload's own answer, the same on one worker or two, the outputs, the bad grids."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.capability.solve import solve_map
from inflarm_opt.capability.task import MapTask

from .reference import ARTICLE_LOAD_N, PROBLEMS

pytestmark = pytest.mark.tier3


@pytest.fixture(scope="module")
def pressure_map():
    spec = MapTask("min_pressure", ((-1.0, 1.0, 9), (-1.0, 1.0, 9), (0.0, 0.8, 3)),
                   tuple(ARTICLE_LOAD_N))
    return spec, solve_map(ia.Robot(), spec)


def test_map_values_equal_single_pose_answers_at_50_random_points(pressure_map):
    spec, r = pressure_map
    assert spec.continuation  # the default: neighbours warm-start each other
    rng = np.random.default_rng(5)
    idx = [tuple(int(rng.integers(n)) for n in spec.shape) for _ in range(50)]
    for ix in idx:
        single = ia.solve_pose(ia.Robot(), r.point(ix), ARTICLE_LOAD_N)
        assert r.point_status[ix] == single.status
        if single.ok:
            assert abs(r.pressure_kPa[ix] - single.min_pressure_kPa) <= 1e-9
            np.testing.assert_allclose(r.motor_angles_rad[ix], single.motor_angles_rad,
                                       atol=1e-9)
            assert r.recommended_pressure_kPa[ix] == single.recommended_pressure_kPa
    assert {"solved", "unreachable"} <= set(r.summary()["counts"])


ROBOTS = {
    "article": (ia.Robot(), (5.0, -3.0, -20.0)),
    "motor limits": (ia.Robot(motor_limits_rad=((-1.6, 1.6), (-0.5, 2.6), (-2.6, 2.6))),
                     tuple(ARTICLE_LOAD_N)),
    "soft": (ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=60.0),) * 2), (0.0, 0.0, -25.0)),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_continuation_gives_every_points_own_global_answer(name):
    """Continued along the grid or searched point by point: the same status, minimum pressure
    and motor angles everywhere (a 3D grid through the yaw axis, with the limits' statuses)."""
    robot, load = ROBOTS[name]
    spec = MapTask("min_pressure", ((-1.2, 1.2, 9), (-0.3, 0.9, 5), (-0.6, 1.0, 5)), load)
    cont = solve_map(robot, spec)
    own = solve_map(robot, dataclasses.replace(spec, continuation=False))
    assert (cont.point_status == own.point_status).all()
    np.testing.assert_allclose(cont.pressure_kPa, own.pressure_kPa, atol=1e-9, rtol=0)
    np.testing.assert_allclose(cont.motor_angles_rad, own.motor_angles_rad, atol=1e-9, rtol=0)
    assert len(set(cont.point_status.ravel())) >= 2


def test_without_continuation_every_point_is_the_pose_job_itself():
    spec = MapTask("min_pressure", ((0.2, 0.8, 4), (-0.5, 0.5, 3), (0.3, 0.3, 1)),
                   tuple(ARTICLE_LOAD_N), continuation=False)
    r = solve_map(ia.Robot(), spec)
    for ix in np.ndindex(*spec.shape):
        single = ia.solve_pose(ia.Robot(), r.point(ix), ARTICLE_LOAD_N)
        assert r.point_status[ix] == single.status and r.branch[ix] == (
            single.branch if single.ok else "")
        if single.ok:
            assert r.pressure_kPa[ix] == single.min_pressure_kPa


def test_runs_of_neighbours_cut_at_line_wraps_and_at_the_limit():
    from inflarm_opt.capability.solve import _segments

    spec = MapTask("min_pressure", ((0.0, 0.3, 2), (0.0, 0.4, 5), (0.5, 0.5, 1)))
    pts = spec.points()  # y fastest: two lines of 5
    assert _segments(pts, 16) == [[0, 1, 2, 3, 4], [5, 6, 7, 8, 9]]
    assert _segments(pts, 3) == [[0, 1, 2], [3, 4], [5, 6, 7], [8, 9]]
    assert _segments(pts[:1], 16) == [[0]]


def test_a_continuation_from_a_far_neighbour_breaks_or_finds_the_same_roots():
    from inflarm_opt.pose.search import continue_many, search_many

    robot, load = ia.Robot(), np.array(ARTICLE_LOAD_N)
    a, b, far = [0.6, 0.3, 0.5], [0.62, 0.3, 0.5], [-0.4, -0.7, -0.2]
    (sa, ua, _), (sf, uf, _) = search_many(robot, [a, far], load)
    (sb, _, _), = search_many(robot, [b], load)
    near, = continue_many(robot, [b], load, [(sa, ua)])
    assert near is not None and len(near[0]) == len(sb)
    for c in near[0]:
        assert min(np.max(np.abs(c.q - d.q)) for d in sb) <= 1e-9
    got, = continue_many(robot, [b], load, [(sf, uf)])  # from across the workspace
    if got is not None:  # every root it keeps is one of b's own
        for c in got[0]:
            assert min(np.max(np.abs(c.q - d.q)) for d in sb) <= 1e-9
    assert continue_many(robot, [b], load, [([], [])]) == [None]  # nothing to continue


def test_two_workers_give_the_same_arrays(pressure_map):
    spec, r1 = pressure_map
    r2 = solve_map(ia.Robot(), spec, workers=2)
    for name in ("point_status", "active_limit", "branch"):
        assert (getattr(r1, name) == getattr(r2, name)).all()
    for name in ("pressure_kPa", "recommended_pressure_kPa", "motor_angles_rad"):
        np.testing.assert_array_equal(getattr(r1, name), getattr(r2, name))
    assert r2.workers == 2


def test_the_summary_counts_every_point_and_names_the_hardest(pressure_map):
    spec, r = pressure_map
    s = r.summary()
    assert sum(s["counts"].values()) == 9 * 9 * 3 == s["points"]
    lo, hi = s["min_pressure_kPa"]
    solved = r.pressure_kPa[r.solved]
    assert lo == pytest.approx(solved.min()) and hi >= solved.max() - 1e-12
    h = s["hardest_point"]
    assert h["min_pressure_kPa"] == pytest.approx(hi)


@pytest.mark.slow
def test_payload_map_values_equal_single_payload_answers():
    robot = ia.Robot(motor_torque_limits_Nm=(40.0, 25.0, 12.0))
    spec = MapTask("max_payload", ((0.3, 0.9, 3), (0.0, 0.0, 1), (-0.2, 0.6, 3)),
                   pressure_kPa=50.0)
    r = solve_map(robot, spec, workers=2)
    for ix in np.ndindex(*spec.shape):
        single = ia.solve_payload(robot, r.point(ix), pressure_kPa=50.0)
        assert r.point_status[ix] == single.status
        if single.ok:
            assert r.payload_N[ix] == pytest.approx(single.payload_N, rel=1e-9)
            assert r.active_limit[ix] == single.active_limit
    assert r.summary()["payload_N"][0] > 0
    # the map says what its payload is for: the direction and the operating pressure (in the
    # JSON and the figure's title)
    from inflarm_opt.capability.plot import plot_map

    np.testing.assert_allclose(r.payload_direction, [0.0, 0.0, -1.0])
    assert r.operating_pressure_kPa == 50.0 and r.to_dict()["operating_pressure_kPa"] == 50.0
    title = plot_map(r, robot)._suptitle.get_text()
    assert "at 50 kPa" in title and "along" in title


def test_a_payload_map_point_is_the_payload_jobs_answer_where_a_branch_appears_under_load(
        tmp_path):
    """Soft springs (25 Nm/rad) with weight and motor limits: at [0.56, 0, -0.6] the elbow-down
    branch holds 32.70 N but is no stable equilibrium under the preload alone, so the payload
    NLP never starts on it; the payload job's 1 % check finds it and climbs. The map skipped
    that check and said 31.64 N (a pose at 1.01 x 31.64 N held)."""
    from inflarm_opt.core.tasks import load_robot_file

    (tmp_path / "r.yaml").write_text(
        "robot: {spring_stiffness_Nm_per_rad: 25, gravity_m_per_s2: [0, 0, -9.81],"
        " link_mass_kg: 0.3, ee_mass_kg: 0.2,"
        " motor_limits_deg: [[-170, 170], [-80, 170], [-150, 150]]}\n")
    robot = load_robot_file(tmp_path / "r.yaml")
    spec = MapTask("max_payload", ((0.56, 0.56, 1), (0.0, 0.0, 1), (-0.6, -0.32, 2)),
                   pressure_kPa=50.0)
    r = solve_map(robot, spec, workers=1)
    for ix in np.ndindex(*spec.shape):
        single = ia.solve_payload(robot, r.point(ix), pressure_kPa=50.0)
        assert single.ok and single.maximal
        assert r.payload_N[ix] == pytest.approx(single.payload_N, rel=1e-9), ix
        assert (r.active_limit[ix], r.branch[ix]) == (single.active_limit, single.branch)
    assert r.payload_N[0, 0, 0] == pytest.approx(32.70, abs=0.01)


def test_a_stiff_arm_with_motor_limits_is_mapped_at_the_payload_jobs_answer():
    """k = 150 Nm/rad bends 0.16 rad at M_w(60 kPa): no far bend, but the elbow's limits make
    an island. The elbow-down branch reaches its limit at 20.03 N; the elbow-up one holds 35.38
    N, limited by link 1's wrinkling. The map had checked 1 % more only and said 20.03 N."""
    robot = ia.Robot(links=(ia.Link(stiffness_Nm_per_rad=150.0),) * 2,
                     motor_limits_deg=((-90, 90), (-180, 180), (-97.15, 102.62)))
    spec = MapTask("max_payload", ((0.7, 0.7, 1), (0.0, 0.0, 1), (0.3, 0.3, 1)),
                   pressure_kPa=60.0)
    r = solve_map(robot, spec, workers=1)
    single = ia.solve_payload(robot, [0.7, 0.0, 0.3], pressure_kPa=60.0)
    assert single.ok and single.payload_N == pytest.approx(35.38, abs=0.01)
    assert r.payload_N[0, 0, 0] == pytest.approx(single.payload_N, rel=1e-9)
    assert (r.active_limit[0, 0, 0], r.branch[0, 0, 0]) == (single.active_limit, single.branch)


def test_the_batched_searches_hold_where_the_pose_job_does(tmp_path):
    """searched_holds (a payload map's 1 % check: every point's search under its own load, in
    one batch) says ok exactly where solve_pose does, on 40 random targets and loads of two
    robots (weight, a floor, motor and torque limits)."""
    from inflarm_opt.core.tasks import load_robot_file
    from inflarm_opt.payload.solve import operated_at
    from inflarm_opt.pose.solve import searched_holds

    (tmp_path / "a.yaml").write_text(
        "robot: {spring_stiffness_Nm_per_rad: 25, gravity_m_per_s2: [0, 0, -9.81],"
        " link_mass_kg: 0.3, ee_mass_kg: 0.2, floor_z_m: -0.5,"
        " motor_limits_deg: [[-170, 170], [-80, 170], [-150, 150]]}\n")
    rng = np.random.default_rng(3)
    held = []
    for robot in (load_robot_file(tmp_path / "a.yaml"),
                  ia.Robot(motor_torque_limits_Nm=(40.0, 25.0, 12.0))):
        at = operated_at(robot, 50.0)
        u = rng.normal(size=(20, 3))
        T = rng.uniform(0.2, 1.15, (20, 1)) * u / np.linalg.norm(u, axis=1, keepdims=True)
        F = rng.normal(size=(20, 3)) * rng.uniform(0, 40, (20, 1))
        h = searched_holds(at, T, F)
        assert h.tolist() == [ia.solve_pose(at, t, f).ok for t, f in zip(T, F)]
        held += h.tolist()
    assert 10 <= sum(held) <= 30  # both kinds of answer were tried


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "inflarm_opt", "map", *map(str, args)],
                          capture_output=True, text=True)


def test_the_command_writes_npz_csv_json_and_the_figure(tmp_path):
    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.3, 0.9, 4], y_m: [-0.3, 0.3, 3],"
                    " z_m: [0.5, 0.5, 1]}, load_N: [0, 10, -15]}\n")
    out = _cli(task, "--workers", 1, "--npz", tmp_path / "m.npz", "--csv", tmp_path / "m.csv",
               "--json", tmp_path / "m.json", "--plot", tmp_path / "m.png", "--no-progress")
    assert out.returncode == 0, out.stderr
    z = np.load(tmp_path / "m.npz")
    assert z["status"].shape == (4, 3, 1) and z["motor_angles_rad"].shape == (4, 3, 1, 3)
    np.testing.assert_allclose(z["x_m"], np.linspace(0.3, 0.9, 4))
    rows = (tmp_path / "m.csv").read_text().splitlines()
    assert len(rows) == 1 + 12 and rows[0].startswith("ix,iy,iz,x_m,y_m,z_m,status")
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["summary"]["points"] == 12 and data["status"] == "solved"
    assert (tmp_path / "m.png").stat().st_size > 10_000


@pytest.mark.parametrize("grid, key", [
    ("{x_m: [0.3, 0.9, 0], y_m: [0, 0, 1], z_m: [0.5, 0.5, 1]}", "task.grid.x_m"),
    ("{x_m: [0.3, 0.9, 2.5], y_m: [0, 0, 1], z_m: [0.5, 0.5, 1]}", "task.grid.x_m"),
    ("{x_m: [0.3, 0.9, 3], y_m: [0, 1, 1], z_m: [0.5, 0.5, 1]}", "task.grid.y_m"),
    ("{x_m: [0.3, 0.9, 3], y_m: [0, 0, 1]}", "task.grid"),
    ("{x_m: [0.3, 0.9, 3], y_m: [0, 0, 1], z_m: [0.5, 0.5, 1], w_m: [0, 0, 1]}", "task.grid"),
    ("{x_m: [0.3, 0.9, 2000], y_m: [0, 1, 2000], z_m: [0.5, 0.6, 2]}", "task.grid"),
])
def test_bad_grids_name_the_key(tmp_path, grid, key):
    task = tmp_path / "m.yaml"
    task.write_text(f"task: {{kind: map, grid: {grid}}}\n")
    out = _cli(task)
    assert out.returncode == 2 and key in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_continuation_must_be_true_or_false(tmp_path):
    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.5, 0.5, 1], y_m: [0, 0, 1],"
                    " z_m: [0.5, 0.5, 1]}, continuation: sometimes}\n")
    out = _cli(task)
    assert out.returncode == 2 and "task.continuation" in out.stderr
    assert "true or false" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_payload_keys_need_a_payload_map(tmp_path):
    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.5, 0.5, 1], y_m: [0, 0, 1],"
                    " z_m: [0.5, 0.5, 1]}, payload_direction: [0, 0, -1]}\n")
    out = _cli(task)
    assert out.returncode == 2 and "task.payload_direction" in out.stderr


@pytest.mark.slow
@pytest.mark.parametrize("name", ["map_pressure.yaml", "map_payload.yaml"])
def test_the_shipped_maps_solve(tmp_path, name):
    out = _cli(PROBLEMS / name, "--json", "-", "--workers", 2, "--no-progress")
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)["summary"]
    assert s["counts"]["solved"] > 0.6 * s["points"]


# --- a Dask distributed cluster ------------------------------------------------------------------

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    import logging

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as c:
        yield c


@pytest.mark.slow
def test_a_dask_cluster_gives_the_local_arrays(cluster, tmp_path):
    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.3, 0.9, 5], y_m: [-0.4, 0.4, 4],"
                    " z_m: [0.5, 0.5, 1]}, load_N: [0, 10, -15]}\n")
    local = _cli(task, "--workers", 1, "--npz", tmp_path / "local.npz", "--no-progress")
    dask = _cli(task, "--scheduler", cluster.scheduler_address, "--npz", tmp_path / "dask.npz",
                "--no-progress")
    assert local.returncode == 0 and dask.returncode == 0, dask.stderr
    a, b = np.load(tmp_path / "local.npz"), np.load(tmp_path / "dask.npz")
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k])


@pytest.mark.slow
def test_a_lost_worker_is_recomputed_and_the_map_is_whole(cluster):
    import os
    import signal
    import threading
    import time

    # every point's own global search: slow enough (about 1 s) to be killed in mid-run
    spec = MapTask("min_pressure", ((-0.9, 0.9, 20), (-0.9, 0.9, 20), (0.4, 0.4, 1)),
                   tuple(ARTICLE_LOAD_N), continuation=False)
    reference = solve_map(ia.Robot(), spec)
    client = distributed.Client(cluster.scheduler_address)
    victim = sorted(client.run(os.getpid).values())[0]
    killed = []

    def kill():  # once the map is under way
        time.sleep(0.4)
        os.kill(victim, signal.SIGKILL)
        killed.append(time.perf_counter())

    t = threading.Thread(target=kill)
    t.start()
    try:
        r = solve_map(ia.Robot(), spec, scheduler=client)
        done = time.perf_counter()
    finally:
        t.join()
        client.close()
    assert killed and killed[0] < done, "the worker was killed while the map ran"
    assert (r.point_status == reference.point_status).all()
    np.testing.assert_array_equal(r.pressure_kPa, reference.pressure_kPa)
    np.testing.assert_array_equal(r.motor_angles_rad, reference.motor_angles_rad)


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:9", "notanaddress", ""])
def test_an_unreachable_scheduler_is_bad_input(tmp_path, address):
    pytest.importorskip("distributed")
    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.5, 0.5, 1], y_m: [0, 0, 1],"
                    " z_m: [0.5, 0.5, 1]}}\n")
    out = _cli(task, "--scheduler", address, "--no-progress")
    assert out.returncode == 2 and "--scheduler" in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_server_that_is_not_dask_is_bad_input_not_a_hang(monkeypatch):
    """A listener that accepts and never speaks Dask's protocol (an HTTP server, here one that
    says nothing): Dask's own timeout covers the connection, not the handshake, and the run
    had hung; it is a one-line --scheduler error after the connection deadline."""
    import socket
    import threading

    pytest.importorskip("distributed")
    from inflarm_opt.capability import solve as M
    from inflarm_opt.core.errors import TaskError

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    held = []
    threading.Thread(target=lambda: [held.append(srv.accept()) for _ in range(4)],
                     daemon=True).start()
    monkeypatch.setattr(M, "CONNECT_DEADLINE_S", 3.0)
    spec = ia.load_task(PROBLEMS / "map_pressure.yaml").spec
    try:
        with pytest.raises(TaskError, match="no Dask scheduler answered") as err:
            M.solve_map(ia.Robot(), spec, scheduler=f"tcp://127.0.0.1:{srv.getsockname()[1]}")
        assert err.value.key == "--scheduler"
    finally:
        srv.close()


def test_a_map_out_of_reach_everywhere_is_unreachable_and_its_pressure_is_checked(tmp_path):
    """No point solved and every point out of reach: the map is unreachable, not
    not_converged; a pressure outside the robot's range names the file and key."""
    from inflarm_opt.capability.solve import solve_map

    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [2, 3, 3], y_m: [0, 0, 1], z_m: [0, 0, 1]}}\n")
    r = solve_map(ia.Robot(), ia.load_task(task).spec, workers=1, progress=False)
    assert r.status == ia.Status.UNREACHABLE and not r.solved.any()
    task.write_text("task: {kind: map, quantity: max_payload, pressure_kPa: 100,"
                    " grid: {x_m: [0.5, 0.5, 1], y_m: [0, 0, 1], z_m: [0.5, 0.5, 1]}}\n")
    with pytest.raises(ia.TaskError) as err:
        ia.load_task(task)
    assert err.value.source == str(task) and err.value.key == "task.pressure_kPa"


# --- design sweeps --------------------------------------------------------------------------------


def test_a_sweep_is_one_map_per_value_and_names_the_first_that_holds(tmp_path):
    from inflarm_opt.capability.solve import solve_sweep, sweep_summary, swept_robot

    spec = MapTask("min_pressure", ((0.2, 1.0, 4), (0.0, 0.0, 1), (0.0, 0.8, 3)), (0, 0, -30),
                   sweep=("radius_m", (0.045, 0.055, 0.065)))
    runs = solve_sweep(ia.Robot(), spec)
    out = sweep_summary(spec, runs)
    for (v, r), row in zip(runs, out["values"]):
        alone = solve_map(swept_robot(ia.Robot(), "radius_m", v), spec)
        assert (alone.point_status == r.point_status).all() and row["value"] == v
        np.testing.assert_array_equal(alone.pressure_kPa, r.pressure_kPa)
        assert swept_robot(ia.Robot(), "radius_m", v).links[1].radius_m == v
    held = [v for v, r in runs if not (r.point_status == "pressure_exceeded").any()
            and r.solved.any()]
    assert out["first_value_holding_everywhere"] == held[0]
    needs = [row["min_pressure_kPa"][1] for row in out["values"]]
    assert needs == sorted(needs, reverse=True)  # thicker links need less pressure
    task = tmp_path / "s.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.4, 0.8, 2], y_m: [0, 0, 1],"
                    " z_m: [0.3, 0.3, 1]}, load_N: [0, 0, -20],"
                    " sweep: {spring_stiffness_Nm_per_rad: [100, 200, 2]}}\n")
    res = _cli(task, "--workers", 1, "--json", "-", "--no-progress")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["parameter"] == "spring_stiffness_Nm_per_rad" and len(data["values"]) == 2
    assert _cli(task, "--npz", tmp_path / "x.npz").returncode == 2


def test_a_sweep_listed_downwards_names_every_value_that_holds_not_a_from(tmp_path):
    """radius 0.065 down to 0.045: 0.065 and 0.06 hold the 30 N load everywhere, the rest do
    not. The summary had said "from radius_m = 0.065", as if the smaller radii held too."""
    task = tmp_path / "s.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.3, 0.9, 3], y_m: [0, 0, 1],"
                    " z_m: [0, 0.6, 3]}, load_N: [0, 0, -30],"
                    " sweep: {radius_m: [0.065, 0.045, 5]}}\n")
    res = _cli(task, "--workers", 1, "--no-progress", "--json", tmp_path / "s.json")
    assert res.returncode == 0, res.stderr
    data = json.loads((tmp_path / "s.json").read_text())
    held = [row["value"] for row in data["values"]
            if row["counts"].get("pressure_exceeded", 0) == 0]
    assert data["values_holding_everywhere"] == held == pytest.approx([0.065, 0.06])
    assert data["first_value_holding_everywhere"] == pytest.approx(0.065)
    assert "at every reachable point at radius_m = 0.065, 0.06 (2 of 5 values)" in res.stdout
    task.write_text(task.read_text().replace("[0.065, 0.045, 5]", "[0.045, 0.065, 5]"))
    res = _cli(task, "--workers", 1, "--no-progress")
    assert "at every reachable point from radius_m = 0.06 on" in res.stdout, res.stdout
    task.write_text(task.read_text().replace("[0.045, 0.065, 5]", "[0.055, 0.06, 2]"))
    res = _cli(task, "--workers", 1, "--no-progress")  # one value holds: no "from"
    assert "at every reachable point at radius_m = 0.06 (1 of 2 values)" in res.stdout, \
        res.stdout


def test_a_failed_sweep_with_its_figure_on_stdout_says_why_on_stderr(tmp_path):
    task = tmp_path / "s.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [3, 3.5, 2], y_m: [0, 0, 1],"
                    " z_m: [0, 0, 1]}, load_N: [0, 0, -5], sweep: {radius_m: [0.05, 0.06, 2]}}\n")
    res = _cli(task, "--workers", 1, "--no-progress", "--plot", "-")
    assert res.returncode == 1 and res.stdout == ""
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "status: unreachable: no value of radius_m gives an answer" \
        in err[0] and "radius_m = 0.05: 2 unreachable" in err[0], res.stderr


def test_a_stiffness_sweep_drops_a_sigma_spread_as_it_drops_a_range(tmp_path):
    """A map never uses the spread: k = 100 with sigma 40 had been refused (k - 3 sigma <= 0)
    while a range was dropped."""
    task = tmp_path / "s.yaml"
    task.write_text("robot: {stiffness_uncertainty: {sigma_Nm_per_rad: 40}}\n"
                    "task: {kind: map, grid: {x_m: [0.3, 0.6, 2], y_m: [0, 0, 1],"
                    " z_m: [0.3, 0.3, 1]}, load_N: [0, 0, -5],"
                    " sweep: {spring_stiffness_Nm_per_rad: [100, 200, 2]}}\n")
    t = ia.load_task(task)
    from inflarm_opt.capability.solve import swept_robot

    r = swept_robot(t.robot, "spring_stiffness_Nm_per_rad", 100.0)
    assert r.stiffness_uncertainty is None and r.links[0].stiffness_Nm_per_rad == (100.0, 100.0)


def test_a_payload_sweep_does_not_recommend_a_design_that_leaves_points_out(tmp_path):
    """Over link lengths, a 0.12 m arm reaches 1 of 4 points (205 N there) and a 0.6 m arm
    all 4 (28 N at its weakest): the sweep recommended 0.12 m, its weakest point holding the
    most only because it leaves the hard points out; now the values that solve the most
    points are compared, and the line says when that is not every point."""
    from inflarm_opt.capability.solve import solve_sweep, sweep_summary

    spec = MapTask("max_payload", ((0.15, 0.9, 4), (0.0, 0.0, 1), (0.1, 0.1, 1)), (0, 0, 0),
                   sweep=("link_length_m", (0.12, 0.6)))
    out = sweep_summary(spec, solve_sweep(ia.Robot(), spec))
    short, full = out["values"]
    assert short["counts"] == {"solved": 1, "unreachable": 3} and full["counts"] == {"solved": 4}
    assert short["weakest_point"]["payload_N"] > 5 * full["weakest_point"]["payload_N"] > 0
    assert out["best_value_for_the_weakest_point"] == 0.6
    assert out["best_value_solved_points"] == 4
    task = tmp_path / "s.yaml"
    task.write_text("task: {kind: map, quantity: max_payload, grid: {x_m: [0.3, 0.9, 2],"
                    " y_m: [0, 0, 1], z_m: [0.1, 0.1, 1]}, sweep: {link_length_m: [0.2, 0.6, 2]}}\n")
    res = _cli(task, "--workers", 1, "--no-progress")
    assert res.returncode == 0, res.stderr
    assert "the weakest point holds the most at link_length_m = 0.6\n" in res.stdout, res.stdout
    task.write_text("task: {kind: map, quantity: max_payload, grid: {x_m: [0.3, 2.0, 2],"
                    " y_m: [0, 0, 1], z_m: [0.1, 0.1, 1]}, sweep: {link_length_m: [0.2, 0.6, 2]}}\n")
    res = _cli(task, "--workers", 1, "--no-progress")
    assert res.returncode == 0, res.stderr
    assert ("the weakest point holds the most at link_length_m = 0.2, of the values that solve"
            " the most points (1 of 2)") in res.stdout, res.stdout


@pytest.mark.parametrize("sweep, words", [
    ("{radius_m: [0.04, 0.07, 3], link_length_m: [0.5, 0.6, 2]}", "exactly one"),
    ("{mass_kg: [1, 2, 2]}", "mass_kg"),
    ("{radius_m: [0.04, 0.07]}", "start, stop, count"),
    ("{radius_m: [-0.04, 0.07, 3]}", "positive"),
    ("{hinge_offset_m: [0.3, 0.9, 3]}", "does not make a robot"),
    ("{radius_m: [0.045, 0.065, 1]}", "one value needs start == stop, got 0.045 and 0.065"),
    ("{radius_m: [0.05, 0.05, 3]}", "3 values need start != stop, got 0.05 twice"),
])
def test_bad_sweeps_name_the_key(tmp_path, sweep, words):
    task = tmp_path / "s.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.5, 0.5, 1], y_m: [0, 0, 1],"
                    f" z_m: [0.5, 0.5, 1]}}, sweep: {sweep}}}\n")
    out = _cli(task, "--workers", 1, "--no-progress")
    assert out.returncode == 2 and "task.sweep" in out.stderr and words in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert out.stderr.startswith(f"inflarm: error: {task}:")  # the file too


def test_a_sweep_is_checked_whole_before_any_map_and_k_needs_a_constant_k_robot(tmp_path):
    """Every swept robot is built when the task is read: a bad last value is exit 2 naming the
    file before the first value's 200-point map runs (it ran, then the error came without the
    file). A stiffness sweep on a table robot is refused: the table overrode the swept k, and
    every value printed the same map."""
    from inflarm_opt.core.errors import TaskError

    task = tmp_path / "s.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.3, 0.9, 20], y_m: [0, 0.3, 10],"
                    " z_m: [0.5, 0.5, 1]}, sweep: {wall_thickness_m: [0.0005, 0.7, 2]}}\n")
    with pytest.raises(TaskError, match="wall_thickness_m: 0.7 does not make a robot") as e:
        ia.load_task(task)
    assert e.value.source == str(task)
    task.write_text("robot: {stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 60},"
                    " {pressure_kPa: 60, k_Nm_per_rad: 200}]}\n"
                    "task: {kind: map, grid: {x_m: [0.5, 0.5, 1], y_m: [0, 0, 1],"
                    " z_m: [0.5, 0.5, 1]}, sweep: {spring_stiffness_Nm_per_rad: [20, 400, 3]}}\n")
    with pytest.raises(TaskError, match="stiffness table") as e:
        ia.load_task(task)
    assert e.value.key == "task.sweep.spring_stiffness_Nm_per_rad"


def test_a_line_or_a_point_map_is_drawn_as_the_quantity_against_the_coordinate():
    """A heat map of one row drew nothing (a white panel); a line grid is now the quantity
    against x, a one-point grid its value, the points without an answer marked."""
    from inflarm_opt.capability.plot import plot_map

    robot = ia.Robot()
    line = solve_map(robot, MapTask("min_pressure", ((0.2, 1.5, 6), (0.3, 0.3, 1),
                                                     (0.5, 0.5, 1)), load_N=(0, 10, -15)))
    fig = plot_map(line, robot)
    (ax,) = fig.axes
    drawn = ax.get_lines()[0]
    ok = np.isfinite(line.pressure_kPa.ravel()) & (line.point_status.ravel() == "solved")
    np.testing.assert_allclose(drawn.get_ydata(), line.pressure_kPa.ravel()[ok])
    assert any("no answer: unreachable" in t.get_text() for t in ax.get_legend().get_texts())
    one = solve_map(robot, MapTask("min_pressure", ((0.7, 0.7, 1), (0.4, 0.4, 1),
                                                    (0.5, 0.5, 1)), load_N=(0, 10, -15)))
    ax = plot_map(one, robot).axes[0]
    assert ax.get_lines()[0].get_ydata()[0] == pytest.approx(37.36, abs=0.01)


def test_more_workers_than_the_machine_runs_are_refused_and_none_idle(tmp_path):
    """``--workers 100000`` forked a process per chunk until the machine ran out of memory
    (4,679 processes, 23 GB): more than MAX_WORKERS_PER_CORE per core is bad input, naming
    the flag, before anything runs; a map of fewer chunks than workers starts one process per
    chunk."""
    from inflarm_opt.capability.solve import MAX_WORKERS_PER_CORE, max_workers

    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.4, 0.8, 2], y_m: [0, 0, 1],"
                    " z_m: [0.5, 0.5, 1]}, load_N: [0, 0, -5]}\n")
    too_many = max_workers() + 1
    res = _cli(task, "--workers", too_many, "--no-progress")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip() == (f"inflarm: error: --workers: at most {max_workers()} local"
                                  f" processes on this machine ({MAX_WORKERS_PER_CORE} per core),"
                                  f" got {too_many}; a cluster is --scheduler's (see inflarm map"
                                  " --help)"), res.stderr
    with pytest.raises(ia.TaskError, match="at most"):
        solve_map(ia.Robot(), MapTask("min_pressure", ((0.4, 0.8, 2), (0, 0, 1), (0.5, 0.5, 1)),
                                      (0, 0, -5)), workers=too_many)
    spec = MapTask("min_pressure", ((0.4, 0.8, 2), (0, 0, 1), (0.5, 0.5, 1)), (0, 0, -5))
    r = solve_map(ia.Robot(), spec, workers=max_workers())
    assert r.ok and r.workers == 1  # two points: one chunk, one process


def test_a_grid_axis_of_several_points_needs_two_ends(tmp_path):
    """x_m: [0.5, 0.5, 3] had solved every point three times and drawn an empty figure."""
    task = tmp_path / "dup.yaml"
    task.write_text("task: {kind: map, load_N: [0, 10, -15], grid: {x_m: [0.5, 0.5, 3],"
                    " y_m: [-0.5, 0.5, 5], z_m: [0.5, 0.5, 1]}}\n")
    out = _cli(task, "--workers", 1, "--no-progress")
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == (f"inflarm: error: {task}: task.grid.x_m: 3 points need"
                                  " start != stop, got 0.5 twice (give a count of 1 for one"
                                  " value)")


def test_the_map_figure_dashes_the_reach_and_greys_in_reach_failures():
    """Torque limits [8, 12, 6] Nm: a ring of torque_limit points inside the reach had been
    drawn white like the unreachable ones, and the dashed line, taken for the reach, ran
    around it. The points in reach without an answer are grey now, named in the title."""
    from inflarm_opt.capability.plot import plot_map

    robot = ia.Robot(motor_torque_limits_Nm=(8.0, 12.0, 6.0))
    spec = MapTask("min_pressure", ((-1.1, 1.1, 12), (-1.1, 1.1, 12), (0.5, 0.5, 1)),
                   (0.0, 10.0, -15.0))
    r = solve_map(robot, spec, workers=1)
    st = r.point_status
    assert (st == "torque_limit").sum() > 10 and (st == "unreachable").sum() > 10
    fig = plot_map(r, robot)
    assert "grey: in reach, no answer (torque_limit)" in fig._suptitle.get_text()
    ax = fig.axes[0]
    grey = ax.collections[1].get_array()  # the grey layer over the heat map
    assert int(np.isfinite(np.ma.filled(grey, np.nan)).sum()) == int((st == "torque_limit").sum())


@pytest.mark.parametrize("axes", [((0.5, 0.5, 3), (0, 0, 1), (0.5, 0.5, 1)),
                                  ((0.4, 0.6, 1), (0, 0, 1), (0.5, 0.5, 1))])
def test_the_api_refuses_the_grids_a_task_file_refuses(axes):
    with pytest.raises(ia.TaskError, match="grid.x_m"):
        MapTask("min_pressure", axes)
