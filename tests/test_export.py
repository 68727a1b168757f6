"""`inflarm export` (issue 13): C code that builds with a compiler alone and agrees with the
Python package on golden data it wrote."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from inflarm_opt.cli import main

from .reference import PAPER_POSE_FILE, PROBLEMS

pytestmark = pytest.mark.tier3

#: The exported code agrees with the Python answers to this (N, rad, m, kPa).
AGREEMENT = 1e-9

needs_cc = pytest.mark.skipif(shutil.which("make") is None or shutil.which("cc") is None,
                              reason="no make or C compiler")


def _make_test(folder):
    run = subprocess.run(["make", "-C", str(folder), "test"], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return run.stdout


def _differences(out):
    return [float(v) for v in re.findall(r"largest difference (\S+)", out)]


@needs_cc
@pytest.mark.slow
def test_the_exported_code_builds_and_agrees_with_python(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export", str(PAPER_POSE_FILE), "--out", str(out), "--readings", "200"]) == 0
    capsys.readouterr()
    names = {p.name for p in out.iterdir()}
    assert {"inflarm.h", "inflarm.c", "inflarm_model.c", "Makefile", "test_inflarm.c",
            "golden_estimate.csv", "golden_pose.csv", "README.md"} <= names
    sources = "".join((out / n).read_text() for n in ("inflarm.c", "inflarm_model.c",
                                                       "inflarm.h"))
    assert "casadi.h" not in sources and "Python.h" not in sources  # plain C, libm only
    text = _make_test(out)
    diffs = _differences(text)
    assert len(diffs) == 2 and max(diffs) <= AGREEMENT, text
    assert re.search(r"estimation: \d+ readings \((\d+) answered\)", text)
    assert int(re.search(r"\((\d+) answered\)", text).group(1)) >= 150
    assert re.search(r"speed: [\d.]+ readings/s", text) and "\nOK\n" in text
    _golden_needs_the_restarts(out / "golden_estimate.csv")
    _links_from_cpp(out)
    # the golden data is the Python side's: a changed answer is caught
    golden = out / "golden_pose.csv"
    lines = golden.read_text().splitlines()
    cells = lines[1].split(",")
    cells[-1] = repr(float(cells[-1]) + 1e-6)  # the minimum pressure, off by 1e-6 kPa
    golden.write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    run = subprocess.run([str(out / "test_inflarm"), "golden_estimate.csv", "golden_pose.csv"],
                         cwd=out, capture_output=True, text=True)
    assert run.returncode == 1 and "pose 0" in run.stderr
    # a golden row of another width than its header (an old or a damaged file) is refused,
    # not read into the wrong columns
    rows = (out / "golden_estimate.csv").read_text().splitlines()
    rows[3] = rows[3].rsplit(",", 1)[0]
    (out / "short.csv").write_text("\n".join(rows) + "\n")
    run = subprocess.run([str(out / "test_inflarm"), "short.csv", "golden_pose.csv"],
                         cwd=out, capture_output=True, text=True)
    assert run.returncode == 2 and "row 3 has" in run.stderr


def _golden_needs_the_restarts(path):
    """Some golden readings are answered only by the estimation's restarts (Newton from the
    guess alone gives another status there): the C that agreed on them runs them too (it had
    said unobservable or not_converged on such readings)."""
    import numpy as np

    import inflarm_opt as ia
    from inflarm_opt.estimation import solve as es

    g = np.loadtxt(path, delimiter=",", skiprows=1)
    codes = {"solved": 0, "outside_validity": 1, "unstable": 2, "not_converged": 3,
             "unobservable": 4, "torque_limit": 5}
    saved, es.RESTARTS = es.RESTARTS, ()
    try:
        alone = [codes[str(es.estimate_batch(ia.Robot(), r[None, :3], r[None, 3:6], r[6],
                                              ambiguity_seeds=0)[0].status[0])] for r in g]
    finally:
        es.RESTARTS = saved
    assert np.count_nonzero(np.array(alone) != g[:, 7]) >= 1


@needs_cc
@pytest.mark.slow
def test_another_robot_exports_its_own_numbers(tmp_path, capsys):
    code, out = _export(tmp_path, "robot:\n  links:\n    - {length_m: 0.5,"
                        " spring_stiffness_Nm_per_rad: [90, 120]}\n    - {length_m: 0.45,"
                        " radius_m: 0.05}\n", 60)
    assert code == 0
    capsys.readouterr()
    header = (out / "inflarm.c").read_text()
    assert "robot->k[0] = 90.0;" in header and "robot->length[1] = 0.45;" in header
    assert max(_differences(_make_test(out))) <= AGREEMENT


@needs_cc
@pytest.mark.slow
def test_the_exported_code_checks_the_motor_torque_limits(tmp_path, capsys):
    robot = tmp_path / "limited.yaml"
    robot.write_text("robot: {motor_torque_limits_Nm: [50, 4, 50]}\n")
    out = tmp_path / "c"
    assert main(["export", str(robot), "--out", str(out), "--readings", "80"]) == 0
    capsys.readouterr()
    assert "robot->motor_torque_limits_Nm[1] = 4.0;" in (out / "inflarm.c").read_text()
    rows = [line.split(",") for line in (out / "golden_estimate.csv").read_text().splitlines()]
    statuses = [int(r[7]) for r in rows[1:]]
    assert 5 in statuses and 0 in statuses  # some readings over the shoulder's limit
    assert max(_differences(_make_test(out))) <= AGREEMENT  # the same statuses, numbers


@pytest.mark.bad_input
@pytest.mark.parametrize("kind", ["file", "missing parent", "parent is a file", "empty",
                                  "cannot create", "dangling link"])
def test_a_bad_export_folder_is_refused(tmp_path, capsys, kind, monkeypatch):
    """Refused before any work (the code was generated first, 2.5-4 s, for /proc/x or a
    dangling link, and the write failed after)."""
    from inflarm_opt.export import generate

    def never(*a, **k):
        raise AssertionError("the export ran")

    monkeypatch.setattr(generate, "export", never)
    target = tmp_path / "x"
    if kind == "file":
        target.write_text("keep\n")
    elif kind == "missing parent":
        target = tmp_path / "missing" / "x"
    elif kind == "parent is a file":
        (tmp_path / "afile").write_text("keep\n")
        target = tmp_path / "afile" / "x"
    elif kind == "cannot create":
        target = Path("/proc/inflarm-export-test")
    elif kind == "dangling link":
        target.symlink_to(tmp_path / "nowhere" / "y")
    code = main(["export", str(PAPER_POSE_FILE), "--out", "" if kind == "empty" else
                 str(target)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert ("--out" in err) if kind == "empty" else (str(target) in err)
    if kind == "file":
        assert target.read_text() == "keep\n"
    elif kind == "missing parent":
        assert not (tmp_path / "missing").exists()
    elif kind == "parent is a file":
        assert (tmp_path / "afile").read_text() == "keep\n"


@pytest.mark.bad_input
@pytest.mark.parametrize("name, build", [("Makefile", False), ("inflarm.h", False),
                                         ("golden_pose.csv", False), ("libinflarm.a", True)])
def test_an_export_never_overwrites_its_inputs(tmp_path, capsys, name, build):
    """A robot file (or the task itself) named like a file the export writes into --out (or,
    with --build, one make builds) is refused before any work, the file intact."""
    robot = tmp_path / name
    robot.write_text("robot: {spring_stiffness_Nm_per_rad: 150}\n")
    task = tmp_path / "task.yaml"
    task.write_text(f"robot: {name}\ntask: {{kind: pose, target_m: [0.7, 0.4, 0.5],"
                    " load_N: [0, 0, 0]}\n")
    args = ["export", str(task), "--out", str(tmp_path)] + (["--build"] if build else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"would overwrite the input {robot}" in err
    assert robot.read_text() == "robot: {spring_stiffness_Nm_per_rad: 150}\n"
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted([name, "task.yaml"])
    inline = tmp_path / "inline.yaml"  # the task file itself in the folder, through a link
    inline.write_text("robot: {}\ntask: {kind: pose, target_m: [0.7, 0.4, 0.5],"
                      " load_N: [0, 0, 0]}\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "Makefile").symlink_to(inline)
    assert main(["export", str(tmp_path / "sub" / "Makefile"), "--out",
                 str(tmp_path / "sub")]) == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert inline.read_text().startswith("robot: {}")


@pytest.mark.bad_input
def test_a_refused_robot_leaves_no_export_folder(tmp_path, capsys):
    """The folder is made only once the code is computed: a robot the export refuses (k from
    a table without an operating pressure) leaves nothing behind."""
    robot = tmp_path / "tab.yaml"
    robot.write_text("robot:\n  stiffness_table:\n    - {pressure_kPa: 10, k_Nm_per_rad: 180}\n"
                     "    - {pressure_kPa: 60, k_Nm_per_rad: 165}\n")
    out = tmp_path / "out"
    code = main(["export", str(robot), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "operating_pressure_kPa" in err and err.count("\n") == 1
    assert not out.exists()


@needs_cc
@pytest.mark.slow
def test_a_robot_with_weight_exports_the_weight(tmp_path, capsys):
    """The ground example: the exported C carries gravity and the masses in the robot struct
    and agrees with Python (which includes the weight) on the golden data."""
    out = tmp_path / "c"
    assert main(["export", str(PROBLEMS / "ground_pose.yaml"), "--out", str(out),
                 "--readings", "60"]) == 0
    capsys.readouterr()
    source = (out / "inflarm.c").read_text()
    assert "robot->gravity[2] = -9.81;" in source and "robot->motor_mass[0] = 0.35;" in source
    assert max(_differences(_make_test(out))) <= AGREEMENT


def test_the_motor_trig_becomes_inputs_and_nothing_else_changes():
    """_trig_as_inputs: the same numbers from [cos a; sin a; rest] as from [a; rest], and an
    angle used other than through its cos and sin is refused."""
    import casadi as ca
    import numpy as np

    from inflarm_opt.export.generate import _trig_as_inputs

    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    fn = ca.Function("f", [x, p], [ca.vertcat(ca.sin(p[0]) * x[0] + ca.cos(p[1]) * p[2],
                                              ca.cos(p[0]) * ca.sin(p[1]) * p[3] + x[1] ** 2)])
    hoisted = _trig_as_inputs(fn, 1, 2)
    rng = np.random.default_rng(5)
    for _ in range(5):
        xv, pv = rng.normal(size=2), rng.normal(size=4)
        pt = np.concatenate([np.cos(pv[:2]), np.sin(pv[:2]), pv[2:]])
        assert np.allclose(np.asarray(hoisted(xv, pt)), np.asarray(fn(xv, pv)), rtol=0,
                           atol=1e-15)
    bad = ca.Function("g", [x, p], [ca.sin(p[0]) + p[1] * x[0]])
    with pytest.raises(RuntimeError, match="other than by its cos and sin"):
        _trig_as_inputs(bad, 1, 2)


def _export(tmp_path, robot_text: str, readings: int = 10):
    """``inflarm export`` of a robot file of ``robot_text`` into tmp_path / "c": (exit, out)."""
    robot = tmp_path / "robot.yaml"
    robot.write_text(robot_text)
    out = tmp_path / "c"
    return main(["export", str(robot), "--out", str(out), "--readings", str(readings)]), out


def test_an_uncertain_robot_is_exported_at_its_nominal_k_with_a_note(tmp_path, capsys):
    code, out = _export(tmp_path, "robot: {spring_stiffness_Nm_per_rad: 150,"
                        " stiffness_uncertainty: {sigma_Nm_per_rad: 5}}\n")
    assert code == 0
    err = capsys.readouterr().err
    assert "stiffness_uncertainty is not exported" in err and len(err.splitlines()) == 1
    assert "robot->k[0] = 150.0;" in (out / "inflarm.c").read_text()


def test_a_table_robot_without_an_operating_pressure_is_refused_naming_the_file(tmp_path, capsys):
    code, out = _export(tmp_path, "robot:\n  stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad:"
                        " 150}, {pressure_kPa: 60, k_Nm_per_rad: 190}]\n")
    assert code == 2
    err = capsys.readouterr().err.strip()
    robot = tmp_path / "robot.yaml"
    assert err.startswith(f"inflarm: error: {robot}: robot.operating_pressure_kPa: "), err
    assert not out.exists()


def test_a_table_robot_is_exported_at_its_operating_pressure_with_a_note(tmp_path, capsys):
    """The struct holds k(p_op): the export said so nowhere (a call at 20 kPa silently used the
    40 kPa k). Now a note and the exported README say it."""
    code, out = _export(tmp_path, "robot:\n  stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad:"
                        " 150}, {pressure_kPa: 60, k_Nm_per_rad: 200}]\n"
                        "  operating_pressure_kPa: 40\n")
    assert code == 0
    err = capsys.readouterr().err
    assert "the exported struct holds k at its operating pressure, 40 kPa" in err
    assert len(err.splitlines()) == 1
    assert "robot->k[0] = 180.0;" in (out / "inflarm.c").read_text()  # 150 + 30/50 * 50
    assert "k at the operating pressure, 40 kPa" in (out / "README.md").read_text()
    plain = tmp_path / "plain"
    plain.mkdir()
    code, out = _export(plain, "robot: {}\n")
    assert code == 0 and "operating pressure" not in (out / "README.md").read_text()
    assert not capsys.readouterr().err


def _links_from_cpp(out):
    """inflarm.h had no extern "C": a C++ controller failed to link (undefined reference to
    inflarm_robot_default(inflarm_robot*)). The struct's comments give the springs' order."""
    header = (out / "inflarm.h").read_text()
    assert 'extern "C" {' in header
    assert "Nm/rad (link1_out, link1_in, link2_out, link2_in)" in header
    if shutil.which("g++") is None:
        return
    (out / "use.cpp").write_text(
        '#include <cstdio>\n#include "inflarm.h"\nint main() {\n  inflarm_robot r;\n'
        "  inflarm_robot_default(&r);\n  const double qm[3] = {0.2, 0.5, -1.0}, tau[3] ="
        " {0.5, -3.0, -1.0};\n  inflarm_estimate_result e;\n"
        "  int s = inflarm_estimate(&r, qm, tau, 50.0, 100.0, &e);\n"
        '  std::printf("%d %.6f\\n", s, e.load_N[2]);\n  return 0;\n}\n')
    run = subprocess.run(["g++", "use.cpp", "libinflarm.a", "-lm", "-o", "use"], cwd=out,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-600:]
    got = subprocess.run([str(out / "use")], capture_output=True, text=True).stdout.split()
    import inflarm_opt as ia

    py = ia.estimate(ia.Robot(), [0.2, 0.5, -1.0], [0.5, -3.0, -1.0], 50.0, ambiguity_seeds=0)
    assert got[0] == "0" and py.ok
    assert float(got[1]) == pytest.approx(py.load_N[2], abs=1e-6)


@needs_cc
@pytest.mark.slow
def test_a_soft_robots_unstable_readings_are_the_c_codes_too(tmp_path, capsys):
    """The C restarts rank roots as Python's: an unstable root within +-90 deg replaces a
    folded one (it had kept the folded root, not_converged or unobservable where Python says
    unstable, and a soft robot's export failed its own make test at reading 22)."""
    code, out = _export(tmp_path, "robot:\n  spring_stiffness_Nm_per_rad: [15, 30]\n"
                        "  pressure_range_kPa: [10, 200]\n", 200)
    assert code == 0
    capsys.readouterr()
    rows = [line.split(",") for line in (out / "golden_estimate.csv").read_text().splitlines()]
    assert 2 in {int(r[7]) for r in rows[1:]}  # some readings are unstable
    assert max(_differences(_make_test(out))) <= AGREEMENT


@needs_cc
def test_golden_poses_check_the_torque_limit_code_where_the_motors_hold_no_pose(tmp_path,
                                                                               capsys):
    """Motors of 0.1 Nm hold no pose of the golden path under its 7.2 N: golden_pose.csv had
    held its header alone, and `make test` passed with "pose: 0 targets". The over-limit poses
    are now checked as code 5 (torque_limit), numbers and all."""
    code, out = _export(tmp_path, "robot: {motor_torque_limits_Nm: [0.1, 0.1, 0.1]}\n")
    assert code == 0
    rows = [r.split(",") for r in (out / "golden_pose.csv").read_text().splitlines()[1:]]
    assert len(rows) >= 10 and {int(r[13]) for r in rows} == {5}
    text = _make_test(out)
    assert f"pose: {len(rows)} targets" in text and max(_differences(text)) <= AGREEMENT


def test_an_export_says_when_no_golden_pose_holds(tmp_path, capsys):
    """Soft springs (15 Nm/rad) under a 3 kg tool and 1 kg links: no pose of the golden path
    holds under any golden load, so the C test can check the estimation alone: said, where it
    had been silent."""
    code, out = _export(tmp_path, "robot:\n  spring_stiffness_Nm_per_rad: 15\n"
                                  "  gravity_m_per_s2: [0, 0, -9.81]\n  ee_mass_kg: 3.0\n"
                                  "  links: [{mass_kg: 1.0}, {mass_kg: 1.0}]\n")
    assert code == 0
    assert len((out / "golden_pose.csv").read_text().splitlines()) == 1
    assert "golden_pose.csv holds no pose" in capsys.readouterr().err


@needs_cc
def test_the_c_refuses_a_struct_whose_hinge_is_at_its_links_end_or_whose_weight_it_ignores(
        tmp_path, capsys):
    """A hinge at 0.6 m of a 0.6 m link (Python refuses it) and, in a weightless export,
    gravity with a tool mass (its model has no weight) had been answered with status 0: the
    generated test program now checks both are bad input, and passes."""
    code, out = _export(tmp_path, "robot: {}\n")
    assert code == 0
    src = (out / "inflarm.c").read_text()
    assert "r->hinge[0] < r->length[0]" in src and "r->gravity[2] != 0.0" in src
    # a hinge at its joint too (Python refuses one closer than 1e-5 m; the C had taken 0)
    assert "double x = r->hinge[i];\n        if (!(isfinite(x) && x > 0.0))" in src
    assert "bad.hinge[0] = 0.0;" in (out / "test_inflarm.c").read_text()
    _make_test(out)


def test_a_signal_during_the_build_removes_only_what_the_build_made(tmp_path, capsys,
                                                                    monkeypatch):
    """Stopped while make runs, the export removes the build's products (a half-written object
    make would take as up to date, ar's temporary file) and keeps the sources and every file of
    the user's in the folder (every file but the sources had been removed: a user's notes and
    the task file itself)."""
    import os
    import signal
    import time

    from inflarm_opt.export import cli as export_cli

    out = tmp_path / "out"
    out.mkdir()
    mine = {"notes.txt": "notes\n", "measurements.csv": "t,q\n0,1\n"}
    for name, text in mine.items():
        (out / name).write_text(text)
    task = out / "my_task.yaml"
    task.write_text(PAPER_POSE_FILE.read_text())
    real_popen = subprocess.Popen

    class Make:  # make "running": it writes an object and ar's temporary, then the signal lands
        def __new__(cls, args, **kw):
            if args[0] != "make":  # (the module is subprocess itself: every other Popen)
                return real_popen(args, **kw)
            return super().__new__(cls)

        def __init__(self, args, **kw):
            self._p = real_popen(["sleep", "30"], start_new_session=True)
            self.pid = self._p.pid

        def communicate(self):
            (out / "inflarm.o").write_text("half an object")
            (out / "stXa81b2").write_text("ar's temporary")
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)

        def wait(self):
            return self._p.wait()

    monkeypatch.setattr(export_cli.subprocess, "Popen", Make)
    code = main(["export", str(task), "--out", str(out), "--build", "--readings", "10"])
    err = capsys.readouterr().err
    assert code == 143 and err.count("\n") == 1 and "its files removed" in err, err
    names = {f.name for f in out.iterdir()}
    assert "inflarm.o" not in names and "stXa81b2" not in names
    for name, text in mine.items():
        assert (out / name).read_text() == text
    assert task.read_text() == PAPER_POSE_FILE.read_text()
    assert {"Makefile", "inflarm.c", "inflarm.h", "golden_pose.csv"} <= names
