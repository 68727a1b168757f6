"""The bad-input battery (issue 7): every command's broken task files, set-up files, CSVs and
arguments, in one place.

A broken input gives exit code 2 and ONE line on stderr naming the file and the key path (or
the CSV and its line), no traceback, and leaves every pre-existing output file untouched; the
Python functions behind the commands raise a TaskError naming the key. Sections by command:
the robot, solve, trajectory, estimate, characterize, compare, then the table over the
commands' CLI cases (BROKEN), accepted edge inputs (YAML 1.2 scientific notation, a byte-order
mark), impossible output paths (all or nothing), and usage errors.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import inflarm_opt as ia
from inflarm_opt.characterization.cli import run_setup
from inflarm_opt.characterization.fit import BenchSetup, CharacterizationError, characterize
from inflarm_opt.characterization.task import load_setup
from inflarm_opt.cli import main
from inflarm_opt.core.errors import TaskError
from inflarm_opt.core.fields import MAX_LIST, MAX_YAML_BYTES, bytes_read
from inflarm_opt.core.status import Status
from inflarm_opt.core.tasks import load_robot_file, load_task
from inflarm_opt.estimation import solve as est_solve
from inflarm_opt.estimation.task import LOG_COLUMNS
from inflarm_opt.model.robot import Link, Robot
from inflarm_opt.pose.solve import solve_pose

from .reference import (
    ARTICLE_LOAD_N,
    CHARACTERIZE_SETUP_YAML,
    CHARACTERIZE_TABLE_HEAD,
    PAPER_CHARACTERIZATION_FILE,
    PAPER_ESTIMATE_FILE,
    PAPER_POSE_FILE,
    PAPER_TARGET_M,
    PROBLEMS,
    TABLE3,
    write_estimate_task,
    write_trajectory_task,
)

pytestmark = pytest.mark.bad_input

UNTOUCHED = "untouched\n"
HUGE_INT = "1" + "0" * 400  # a YAML int with 401 digits: beyond any float

#: Output options per command, as (option, value); a trajectory --plot is a prefix.
OUTPUTS = {
    "trajectory": [("--json", "out.json"), ("--csv", "out.csv"), ("--plot", "plot")],
    "estimate": [("--json", "out.json"), ("--csv", "out.csv"), ("--plot", "plot.png")],
    "characterize": [("--json", "out.json"), ("--plot", "plot.png"),
                     ("--robot", "robot_out.yaml")],
    "compare": [("--json", "out.json"), ("--plot", "plot.png")],
}
PLOT_FILES = {"trajectory": ["plot_arm.png", "plot_motors.png", "plot_moments.png"]}


def block(fields: dict, name: str = "task") -> str:
    """A YAML mapping ``name:`` with one ``key: value`` line per field (None: left out)."""
    return f"{name}:\n" + "".join(f"  {k}: {v}\n" for k, v in fields.items() if v is not None)


def case(fault, command, files, where, *needles):
    """One broken input: ``files`` maps names to text (the first is the argument; None makes a
    folder); the message must name ``where`` (a file) and contain every needle."""
    p = (command, files, where, needles)
    return pytest.param(*p, id=f"{command}-{fault}")


T, E, C, K = "trajectory", "estimate", "characterize", "compare"
TY, SY, CSV, BCSV = "task.yaml", "setup.yaml", "log.csv", "bench.csv"


# --- the robot in code (a task file's robot block: SOLVE_BROKEN) --------------------------------
def test_robot_in_code_rejects_bad_values_with_the_key():
    with pytest.raises(TaskError, match="radius_m"):
        Link(radius_m=-0.05)
    with pytest.raises(TaskError, match="hinge_offset_m"):
        Link(length_m=0.02)
    with pytest.raises(TaskError, match="tested_pressures_kPa"):
        Robot(pressure_range_kPa=(10.0, 30.0), tested_pressures_kPa=(20.0, 40.0))
    assert Link(stiffness_Nm_per_rad=150.0).stiffness_Nm_per_rad == (150.0, 150.0)
    assert Robot(pressure_range_kPa=(10.0, 30.0)).tested_pressures_kPa == (10.0, 20.0, 30.0)
    with pytest.raises(TaskError, match="more than once"):
        Robot(tested_pressures_kPa=(20.0, 30.0, 20.0))
    assert Robot(tested_pressures_kPa=(30.0, 10.0)).tested_pressures_kPa == (10.0, 30.0)


# --- solve -------------------------------------------------------------------------------------
GOOD_TASK = "task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 10, -15]\n"


def robot_block(lines: str) -> str:
    """A task file with GOOD_TASK and a ``robot:`` block of ``lines``."""
    return "robot:\n" + "".join(f"  {line}\n" for line in lines.splitlines()) + GOOD_TASK


def pose_task(**fields) -> str:
    """The paper's pose task with ``fields`` replaced (None: left out)."""
    base = {"kind": "pose", "target_m": "[0.7, 0.4, 0.5]", "load_N": "[0, 10, -15]"}
    base.update(fields)
    return "task:\n" + "".join(f"  {k}: {v}\n" for k, v in base.items() if v is not None)


#: (fault, file text, text the one-line message must contain)
SOLVE_BROKEN = [
    ("yaml syntax", "task:\n  kind: pose\n  target_m: [0.7, 0.4\n", "line"),
    ("yaml tab indent", "task:\n\tkind: pose\n", "YAML syntax error"),
    ("not a mapping", "- 1\n- 2\n", "YAML mapping"),
    ("empty file", "", "YAML mapping"),
    ("unknown top key", GOOD_TASK + "solver: ipopt\n", "solver"),
    ("missing task", "robot: {}\n", "task"),
    ("task not mapping", "task: pose\n", "task"),
    ("missing kind", "task:\n  target_m: [0.7, 0.4, 0.5]\n", "kind"),
    ("unknown kind", pose_task(kind="dance"), "task.kind"),
    ("unknown task key", pose_task(targte="[1, 2, 3]"), "task.targte"),
    ("missing target", pose_task(target_m=None), "task.target_m"),
    ("missing load", pose_task(load_N=None), "task.load_N"),
    ("short target", pose_task(target_m="[0.7, 0.4]"), "task.target_m"),
    ("long load", pose_task(load_N="[0, 1, 2, 3]"), "task.load_N"),
    ("target not list", pose_task(target_m="0.7"), "task.target_m"),
    ("string in vector", pose_task(load_N="[0, ten, -15]"), "task.load_N[1]"),
    ("nan in vector", pose_task(load_N="[0, 10, .nan]"), "task.load_N[2]"),
    ("inf in vector", pose_task(target_m="[.inf, 0, 0]"), "task.target_m[0]"),
    ("bool as number", pose_task(safety_factor="true"), "task.safety_factor"),
    ("safety factor below 1", pose_task(safety_factor="0.5"), "task.safety_factor"),
    ("unknown robot key", robot_block("link_lenght_m: 0.6"), "robot.link_lenght_m"),
    ("negative length", robot_block("link_length_m: -0.6"), "robot.link_length_m"),
    ("zero radius", robot_block("radius_m: 0"), "robot.radius_m"),
    ("zero thickness", robot_block("wall_thickness_m: 0.0"), "robot.wall_thickness_m"),
    ("wall thicker than the radius", robot_block("radius_m: 0.05\nwall_thickness_m: 0.06"),
     "robot.wall_thickness_m"),
    ("one link's impossible beam model",
     robot_block("links:\n  - {}\n  - {link_model: {hinges: 3, shear_coefficient: 0.001}}"),
     "robot.links[1].link_model: no chain of 3 hinges within this 0.6 m link"),
    ("the shared impossible beam model",
     robot_block("link_model: {hinges: 3, shear_coefficient: 0.001}"),
     "robot.link_model: no chain of 3 hinges within this 0.6 m link"),
    ("spread reaching zero stiffness", robot_block("stiffness_uncertainty: {sigma_Nm_per_rad: 60}"),
     "robot.stiffness_uncertainty.sigma_Nm_per_rad: k - 3 sigma must stay above 0"),
    # a table given once for both links is named as given, not as links[0]'s
    ("the shared table's spread reaching zero stiffness",
     robot_block("stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 30, sigma_k_Nm_per_rad: 11},"
                 " {pressure_kPa: 60, k_Nm_per_rad: 150, sigma_k_Nm_per_rad: 5}]\n"
                 "stiffness_uncertainty: {from_table: true}"),
     "robot.stiffness_table: k - 3 sigma must stay above 0"),
    ("one link's table spread reaching zero stiffness",
     robot_block("stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 90, sigma_k_Nm_per_rad: 5}]\n"
                 "links:\n  - {}\n  - {stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 30,"
                 " sigma_k_Nm_per_rad: 11}]}\nstiffness_uncertainty: {from_table: true}"),
     "robot.links[1].stiffness_table: k - 3 sigma must stay above 0"),
    ("pressure range beyond the bound", robot_block("pressure_range_kPa: [10, 2e7]"),
     "robot.pressure_range_kPa"),
    # a value just over its bound is shown as given, not rounded onto the bound ("got 100")
    ("length just over the bound", robot_block("link_length_m: 100.0001"),
     "robot.link_length_m: must be between 0.001 and 100 m, got 100.0001"),
    ("pressure just over the bound", robot_block("pressure_range_kPa: [10, 10000001]"),
     "must stay below 1e+07 kPa, got 10000001.0"),
    ("load just over the bound", pose_task(load_N="[0, 1.0000001e12, -15]"),
     "got 1000000100000.0"),
    ("table pressure beyond the bound",
     robot_block("stiffness_table: [{pressure_kPa: 2e7, k_Nm_per_rad: 100}]"),
     "robot.stiffness_table"),
    ("negative stiffness", robot_block("spring_stiffness_Nm_per_rad: -5"),
     "robot.spring_stiffness_Nm_per_rad"),
    ("stiffness vector of 3", robot_block("spring_stiffness_Nm_per_rad: [1, 2, 3]"),
     "robot.spring_stiffness_Nm_per_rad"),
    ("hinge outside link", robot_block("hinge_offset_m: 0.7"), "robot.hinge_offset_m"),
    ("inverted pressure range", robot_block("pressure_range_kPa: [60, 10]"),
     "robot.pressure_range_kPa"),
    ("negative pressure range", robot_block("pressure_range_kPa: [-10, 60]"),
     "robot.pressure_range_kPa[0]"),
    ("bad criterion", robot_block("wrinkling_criterion: folded"), "robot.wrinkling_criterion"),
    ("one link only", robot_block("links:\n  - {length_m: 0.6}"), "robot.links"),
    ("unknown link key", robot_block("links:\n  - {length_m: 0.6}\n  - {colour: red}"),
     "robot.links[1].colour"),
    ("per-link hinge outside", robot_block("links:\n  - {length_m: 0.02}\n  - {}"),
     "robot.links[0]"),
    ("motor limits inverted", robot_block("motor_limits_deg: [[-90, 90], [90, -90], [-90, 90]]"),
     "robot.motor_limits_deg[1]"),
    ("motor limits short", robot_block("motor_limits_deg: [[-90, 90]]"), "robot.motor_limits_deg"),
    ("robot file missing", "robot: nosuch_robot.yaml\n" + GOOD_TASK,
     "robot: robot file not found: "),
    ("robot without a value", "robot:\n" + GOOD_TASK, "robot: has no value"),
    ("robot null", "robot: null\n" + GOOD_TASK, "robot: has no value"),
    ("robot empty path", "robot: ''\n" + GOOD_TASK,
     "robot: an empty file name: give a mapping or a robot file's path"),
    ("table k below the bound",
     robot_block("stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 1e-9}]"),
     "robot.stiffness_table: row 0: k must be between 0.001 and 1e+07 Nm/rad, got 1e-09"),
    ("table k pair above the bound",
     robot_block("stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 90},"
                 " {pressure_kPa: 50, k_Nm_per_rad: [100, 1e11]}]"),
     "robot.stiffness_table: row 1: k must be between"),
    ("spread range below the bound",
     robot_block("stiffness_uncertainty: {range_Nm_per_rad: [0.0005, 200]}"),
     "robot.stiffness_uncertainty.range_Nm_per_rad: must lie between 0.001 and 1e+07"),
    ("spread range above the bound",
     robot_block("stiffness_uncertainty: {range_Nm_per_rad: [100, 2e7]}"),
     "robot.stiffness_uncertainty.range_Nm_per_rad: must lie between"),
    ("tested pressure twice", robot_block("tested_pressures_kPa: [10, 30, 20, 30]"),
     "robot.tested_pressures_kPa: lists 30 kPa more than once"),
    ("table of 201 rows", robot_block("stiffness_table: [" + ", ".join(
        f"{{pressure_kPa: {10 + 0.25 * i}, k_Nm_per_rad: {100 + i}}}" for i in range(201))
        + "]"), "robot.stiffness_table: has 201 rows, at most 200"),
    ("smooth interpolation without a table", robot_block("stiffness_interpolation: smooth"),
     "robot.stiffness_interpolation: interpolates a stiffness_table's rows, and no link has"),
    ("linear interpolation without a table", robot_block("stiffness_interpolation: linear"),
     "robot.stiffness_interpolation: interpolates a stiffness_table's rows, and no link has"),
    # whole numbers Python cannot print, floats past the largest, control characters: one
    # line naming where (each had been an internal error, exit 3, or "invalid YAML")
    ("a 4,000-digit hex number", pose_task(load_N="[0x" + "f" * 4000 + ", 10, -15]"),
     "a whole number of 4,000 digits (far beyond any value here)"),
    ("a 5,000-digit octal key", GOOD_TASK + "? 0o" + "7" * 5000 + "\n: 1\n",
     "a whole number of 5,000 digits"),
    ("a float past the largest", pose_task(safety_factor="!!float 0x" + "f" * 300),
     "a number beyond the largest float"),
    ("motor limits of 310 digits",
     robot_block("motor_limits_deg: [[-180, 1" + "0" * 309 + "], [-90, 180], [-150, 150]]"),
     "robot.motor_limits_deg[0]: must be a [low, high] pair of finite numbers"),
    ("a control character", "# a BEL \x07 in a comment\n" + GOOD_TASK,
     "YAML syntax error at line 1, column 9: the character #x0007 (special characters are"),
]


@pytest.mark.parametrize("fault, text, needle", SOLVE_BROKEN,
                         ids=[b[0] for b in SOLVE_BROKEN])
def test_broken_task_file(tmp_path, capsys, fault, text, needle):
    path = tmp_path / "task.yaml"
    path.write_text(text)
    out = tmp_path / "out.json"
    out.write_text("untouched\n")
    code = main(["solve", str(path), "--json", str(out)])
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, (fault, captured.out, err)
    assert len(err.splitlines()) == 1, err
    assert needle in err, err
    assert str(path) in err or "nosuch_robot" in err
    assert "Traceback" not in captured.out + captured.err
    assert out.read_text() == "untouched\n"


def test_missing_task_file(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_wrong_kind_for_command(tmp_path, capsys):
    path = tmp_path / "t.yaml"
    path.write_text(GOOD_TASK)
    with pytest.raises(ValueError, match="task.kind"):
        load_task(path, kinds=["trajectory"])


def test_unknown_key_is_exit_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 1, 2]\n"
                   "  targte: 1\n")
    assert main(["solve", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "task.targte" in err and "unknown key" in err and str(bad) in err


def test_solve_pose_bad_arguments_raise_task_errors(robot):
    with pytest.raises(TaskError, match="target_m"):
        solve_pose(robot, PAPER_TARGET_M[:2], ARTICLE_LOAD_N)
    with pytest.raises(TaskError, match="safety_factor"):
        solve_pose(robot, PAPER_TARGET_M, ARTICLE_LOAD_N, 0.5)
    with pytest.raises(TaskError, match="load_N"):
        solve_pose(robot, PAPER_TARGET_M, [0, float("nan"), 1])


scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 5),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6))
junk = st.recursive(
    scalars,
    lambda kids: st.one_of(st.lists(kids, max_size=4),
                           st.dictionaries(st.sampled_from(
                               ["task", "robot", "kind", "pose", "target_m", "load_N",
                                "links", "radius_m", "safety_factor", "x"]), kids, max_size=4)),
    max_leaves=12,
)


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=junk)
def test_junk_yaml_never_tracebacks(tmp_path, capsys, doc):
    path = tmp_path / "junk.yaml"
    path.write_text(yaml.safe_dump(doc))
    code = main(["solve", str(path)])
    out = capsys.readouterr()
    assert code in (0, 1, 2), out.err
    assert "Traceback" not in out.err + out.out
    if code == 2:
        assert len(out.err.strip().splitlines()) == 1


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(max_size=80))
def test_junk_text_never_tracebacks(tmp_path, capsys, text):
    path = tmp_path / "junk.yaml"
    path.write_text(text, encoding="utf-8")
    code = main(["solve", str(path)])
    out = capsys.readouterr()
    assert code == 2, out
    assert len(out.err.strip().splitlines()) == 1


# --- trajectory --------------------------------------------------------------------------------
#: A short line in the prototype's workspace; 3 samples keep the solve fast.
TRAJ = {"kind": "trajectory", "start_m": "[0.9, -0.3, 0.3]", "end_m": "[0.85, -0.2, 0.35]",
        "samples": "3", "load_N": "[0, 10, -15]"}


def traj(**fields) -> str:
    return block({**TRAJ, **fields})


WAYPOINTS = {"start_m": None, "end_m": None,
             "waypoints_m": "[[0.9, -0.3, 0.3], [0.88, -0.25, 0.32], [0.85, -0.2, 0.35]]"}


def traj_w(**fields) -> str:
    return traj(**{**WAYPOINTS, **fields})


TRAJECTORY_BROKEN = [
    # trajectory: the path
    case("line and waypoints", T, {TY: traj(waypoints_m=WAYPOINTS["waypoints_m"])}, TY,
         "task.waypoints_m"),
    case("no path", T, {TY: traj(start_m=None, end_m=None)}, TY, "task.start_m"),
    case("start without end", T, {TY: traj(end_m=None)}, TY, "task.end_m"),
    case("waypoint of 2 numbers", T,
         {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [0.88, -0.25], [0.85, -0.2, 0.35]]")}, TY,
         "task.waypoints_m[1]"),
    case("waypoint with a string", T,
         {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [0.88, x, 0.32]]")}, TY,
         "task.waypoints_m[1]"),
    case("waypoint with a bool", T,
         {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [0.88, true, 0.32]]")}, TY,
         "task.waypoints_m[1]"),
    case("one waypoint", T, {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3]]")}, TY,
         "task.waypoints_m"),
    case("waypoints not a list", T, {TY: traj_w(waypoints_m="0.9")}, TY, "task.waypoints_m"),
    case("start of 2 numbers", T, {TY: traj(start_m="[0.9, -0.3]")}, TY, "task.start_m"),
    case("zero-length line", T, {TY: traj(end_m=TRAJ["start_m"])}, TY, "task.end_m"),
    case("zero-length waypoints", T,
         {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [0.9, -0.3, 0.3]]")}, TY,
         "task.waypoints_m"),
    case("waypoint 1e400", T, {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [1e400, 0, 0]]")},
         TY, "task.waypoints_m[1]"),
    case("waypoint 1e300", T, {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [1e300, 0, 0]]")},
         TY, "task.waypoints_m[1]"),
    case("waypoint 1e13", T, {TY: traj_w(waypoints_m="[[0.9, -0.3, 0.3], [1e13, 0, 0]]")},
         TY, "task.waypoints_m[1]"),
    case("waypoint 400-digit int", T,
         {TY: traj_w(waypoints_m=f"[[0.9, -0.3, 0.3], [{HUGE_INT}, 0, 0]]")}, TY,
         "task.waypoints_m[1]"),
    case("start 1e400", T, {TY: traj(start_m="[1e400, 0, 0]")}, TY, "task.start_m[0]"),
    case("start 1e13", T, {TY: traj(start_m="[1e13, 0, 0]")}, TY, "task.start_m[0]"),
    # trajectory: the samples
    case("samples 1", T, {TY: traj(samples="1")}, TY, "task.samples"),
    case("samples 2.5", T, {TY: traj(samples="2.5")}, TY, "task.samples"),
    case("samples a string", T, {TY: traj(samples="ten")}, TY, "task.samples"),
    case("samples too many", T, {TY: traj(samples="5001")}, TY, "task.samples"),
    case("samples 400-digit int", T, {TY: traj(samples=HUGE_INT)}, TY, "task.samples"),
    case("no samples", T, {TY: traj(samples=None)}, TY, "task.samples"),
    case("samples and speed", T, {TY: traj(speed_m_per_s="0.1", dt_s="0.1")}, TY,
         "task.speed_m_per_s"),
    case("speed without dt", T, {TY: traj(samples=None, speed_m_per_s="0.1")}, TY, "task.dt_s"),
    case("dt without speed", T, {TY: traj(samples=None, dt_s="0.1")}, TY, "task.dt_s"),
    case("speed*dt tiny", T, {TY: traj(samples=None, speed_m_per_s="1e-9", dt_s="1e-9")}, TY,
         "task.dt_s"),
    case("speed negative", T, {TY: traj(samples=None, speed_m_per_s="-0.1", dt_s="0.1")}, TY,
         "task.speed_m_per_s"),
    # trajectory: the loads
    case("loads_N wrong count", T,
         {TY: traj(load_N=None, loads_N="[[0, 10, -15], [0, 10, -15]]")}, TY, "task.loads_N"),
    case("loads_N row with NaN", T,
         {TY: traj(load_N=None, loads_N="[[0, 10, -15], [0, .nan, -15], [0, 10, -15]]")}, TY,
         "task.loads_N[1]"),
    case("loads_N row of 2", T,
         {TY: traj(load_N=None, loads_N="[[0, 10, -15], [0, 10, -15], [0, 10]]")}, TY,
         "task.loads_N[2]"),
    case("loads_N not a list", T, {TY: traj(load_N=None, loads_N="5")}, TY, "task.loads_N"),
    case("load_N and loads_N", T,
         {TY: traj(loads_N="[[0, 10, -15], [0, 10, -15], [0, 10, -15]]")}, TY, "task.loads_N"),
    case("no load", T, {TY: traj(load_N=None)}, TY, "task.load_N"),
    case("load 1e400", T, {TY: traj(load_N="[0, 1e400, -15]")}, TY, "task.load_N[1]"),
    case("loads_N 400-digit int", T,
         {TY: traj(load_N=None, loads_N=f"[[0, 10, -15], [0, {HUGE_INT}, -15], [0, 10, -15]]")},
         TY, "task.loads_N[1]"),
    case("loads_N 1e13", T,
         {TY: traj(load_N=None, loads_N="[[0, 10, -15], [0, 1e13, -15], [0, 10, -15]]")}, TY,
         "task.loads_N[1]"),
    case("load_N 1e13", T, {TY: traj(load_N="[0, 1e13, -15]")}, TY, "task.load_N[1]"),
    case("safety factor below 1", T, {TY: traj(safety_factor="0.5")}, TY, "task.safety_factor"),
    case("unknown key", T, {TY: traj(sampels="3")}, TY, "task.sampels"),
    case("duplicate key", T, {TY: traj() + "  samples: 4\n"}, TY, "duplicate key 'samples'"),
]


TRAJECTORY_BAD_KEYS = [
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 5\nload_N: [0, 0, 0]\n"
     "max_motor_step_deg: -1", "task.max_motor_step_deg"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 5\nload_N: [0, 0, 0]\n"
     "max_motor_step_deg: 400", "task.max_motor_step_deg"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 5\nload_N: [0, 0, 0]\n"
     "max_motor_step_deg: big", "task.max_motor_step_deg"),
    ("start_m: [0.9, -0.3, 0.3]\nsamples: 5\nload_N: [0, 10, -15]", "task.end_m"),
    (("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nwaypoints_m: [[0, 0, 1], [0, 1, 0]]\n"
      "samples: 5\nload_N: [0, 10, -15]"), "task.waypoints_m"),
    ("waypoints_m: [[0.9, -0.3, 0.3], [0.5, 0.6]]\nsamples: 5\nload_N: [0, 0, 0]",
     "task.waypoints_m[1]"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 1\nload_N: [0, 0, 0]",
     "task.samples"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 2.5\nload_N: [0, 0, 0]",
     "task.samples"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\ndt_s: 0.1\nload_N: [0, 0, 0]",
     "task.dt_s"),
    (("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nspeed_m_per_s: 0.1\n"
      "load_N: [0, 0, 0]"), "task.dt_s"),
    (("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 3\n"
      "loads_N: [[0, 0, 0], [0, 0, 1]]"), "task.loads_N"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.9, -0.3, 0.3]\nsamples: 3\nload_N: [0, 0, 0]",
     "task.end_m"),
    ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\nsamples: 3\nload: [0, 0, 0]",
     "task.load"),
]


@pytest.mark.parametrize("body,key", TRAJECTORY_BAD_KEYS)
def test_bad_trajectory_keys_are_named(tmp_path, body, key):
    with pytest.raises(TaskError) as e:
        load_task(write_trajectory_task(tmp_path, body))
    assert e.value.key == key, str(e.value)


def test_speed_and_time_step_may_give_the_most_samples_and_no_more(tmp_path):
    body = ("start_m: [0.9, -0.3, 0.3]\nend_m: [0.9, 0.7, 0.3]\nspeed_m_per_s: 1.0\n"
            "dt_s: {}\nload_N: [0, 0, 0]")
    task = load_task(write_trajectory_task(tmp_path, body.format(1 / 4999)))
    assert len(task.spec.targets_m) == 5000
    with pytest.raises(TaskError, match="more than 5000 samples"):
        load_task(write_trajectory_task(tmp_path, body.format(1 / 4999.5)))


def test_trajectory_cli_bad_key_exit_code(tmp_path, capsys):
    path = write_trajectory_task(tmp_path, "start_m: [0.9, -0.3, 0.3]\nend_m: [0.5, 0.6, 0.7]\n"
                                           "samples: 0\nload_N: [0, 0, 0]")
    assert main(["trajectory", str(path)]) == 2
    assert "task.samples" in capsys.readouterr().err


# --- estimate ----------------------------------------------------------------------------------
#: problems/paper_estimate.yaml's reading (prototype robot: pressure range 10-60 kPa).
EST = {"kind": "estimate", "motor_angles_deg": "[30, 30, 60]",
       "motor_torques_Nm": "[4.85697854140054, -13.2265728655638, -4.05023147326452]",
       "pressure_kPa": "50"}
LOG_HEADER = "time_s,yaw_deg,shoulder_deg,elbow_deg,yaw_torque_Nm,shoulder_torque_Nm," \
             "elbow_torque_Nm\n"
LOG_ROW = "30,30,60,4.85697854140054,-13.2265728655638,-4.05023147326452"


def est(**fields) -> str:
    return block({**EST, **fields})


def est_log(**fields) -> str:
    return est(**{"motor_angles_deg": None, "motor_torques_Nm": None, "log_csv": "log.csv",
                  **fields})


def log(*rows: str, header: str = LOG_HEADER) -> str:
    """A log CSV: a comment line (line 1), the header (line 2), then ``rows`` (lines 3...)."""
    return "# synthetic\n" + header + "".join(r + "\n" for r in rows)


def row(t) -> str:
    return f"{t},{LOG_ROW}"


ESTIMATE_BROKEN = [
    # estimate: one reading
    case("angles of 2 numbers", E, {TY: est(motor_angles_deg="[30, 30]")}, TY,
         "task.motor_angles_deg"),
    case("torque a string", E, {TY: est(motor_torques_Nm="[4.8, heavy, -4.0]")}, TY,
         "task.motor_torques_Nm[1]"),
    case("torques missing", E, {TY: est(motor_torques_Nm=None)}, TY, "task.motor_torques_Nm"),
    case("reading and log", E, {TY: est(log_csv=CSV), CSV: log(row(0))}, TY, "task.log_csv"),
    case("neither reading nor log", E,
         {TY: est(motor_angles_deg=None, motor_torques_Nm=None)}, TY, "task.log_csv"),
    case("missing pressure", E, {TY: est(pressure_kPa=None)}, TY, "task.pressure_kPa"),
    case("pressure above range", E, {TY: est(pressure_kPa="70")}, TY, "task.pressure_kPa"),
    case("pressure below range", E, {TY: est(pressure_kPa="5")}, TY, "task.pressure_kPa"),
    case("pressure negative", E, {TY: est(pressure_kPa="-50")}, TY, "task.pressure_kPa"),
    case("pressure 1e400", E, {TY: est(pressure_kPa="1e400")}, TY, "task.pressure_kPa"),
    case("torque 400-digit int", E, {TY: est(motor_torques_Nm=f"[{HUGE_INT}, 0, 0]")}, TY,
         "task.motor_torques_Nm[0]"),
    case("shared_load one reading", E, {TY: est(shared_load="true")}, TY, "task.shared_load"),
    case("shared_load not a bool", E, {TY: est_log(shared_load="yes please"), CSV: log(row(0))},
         TY, "task.shared_load"),
    case("condition number below 1", E, {TY: est(max_condition_number="0.5")}, TY,
         "task.max_condition_number"),
    case("noise unknown key", E, {TY: est(noise="{torque_sigma_Nm: 0.02, sigma: 1}")}, TY,
         "task.noise.sigma"),
    case("noise without torque sigma", E, {TY: est(noise="{angle_sigma_deg: 0.01}")}, TY,
         "task.noise.torque_sigma_Nm"),
    case("noise negative sigma", E, {TY: est(noise="{torque_sigma_Nm: -0.02}")}, TY,
         "task.noise.torque_sigma_Nm"),
    case("truth_csv for one reading", E, {TY: est(truth_csv="truth.csv")}, TY, "task.truth_csv"),
    # a file name with newlines or of 200 characters: one line, the name cut (it had been
    # echoed raw: three lines, or all 200 characters)
    case("log name with newlines", E, {TY: est_log(log_csv='"a\\nfake line\\n.csv"')}, TY,
         "task.log_csv: file not found: ", "/a\\nfake line\\n.csv'"),
    case("log name of 200 characters", E, {TY: est_log(log_csv="x" * 200 + ".csv")}, TY,
         "task.log_csv: file not found: ...xxx", "xxx.csv"),
    case("log of a long name in a folder", E,  # the cut keeps the name the task gave
         {TY: est_log(log_csv="logs/run03_estimate.csv")}, TY,
         "file not found: ", "logs/run03_estimate.csv"),
    case("a line of 2 MB", E, {TY: est_log(), CSV: log(row(0), "0," + " " * (2 << 20) + LOG_ROW)},
         CSV, "line 4: longer than 1,048,576 bytes"),
    case("a row of 2 KiB", E, {TY: est_log(), CSV: log(row(0), "1," + " " * 2048 + LOG_ROW)},
         CSV, "line 4: a row of 2,1", "more than 1,024"),
    case("a comment line of 1 MiB exactly is read", E,
         {TY: est_log(), CSV: "#" + "c" * ((1 << 20) - 1) + "\r\n" + log(row(0), "1,30,oops")},
         CSV, "line 5"),
    case("a 200-character number cell", E, {TY: est_log(), CSV: log("0," + "9" * 200 + ",1,1,1,1,1")},
         CSV, "got 99999999", "..."),
    case("true_load_N with a log", E, {TY: est_log(true_load_N="[0, 10, -15]"), CSV: log(row(0))},
         TY, "task.true_load_N"),
    case("unknown key", E, {TY: est(presure_kPa="50")}, TY, "task.presure_kPa"),
    case("duplicate key", E, {TY: est() + "  pressure_kPa: 40\n"}, TY,
         "duplicate key 'pressure_kPa'"),
    # estimate: the log CSV
    case("log missing file", E, {TY: est_log()}, TY, "task.log_csv"),
    case("log is a folder", E, {TY: est_log(), CSV: None}, TY, "task.log_csv", "folder"),
    case("log_csv not a string", E, {TY: est_log(log_csv="42")}, TY, "task.log_csv"),
    case("log bad header", E, {TY: est_log(), CSV: log(row(0), header="t,a,b,c,d,e,f\n")}, CSV,
         "line 2"),
    case("log short row", E, {TY: est_log(), CSV: log(row(0), "0.01,30,30,60,1,2")}, CSV,
         "line 4"),
    case("log long row", E, {TY: est_log(), CSV: log(row(0), row(0.01) + ",7")}, CSV, "line 4"),
    case("log non-numeric cell", E, {TY: est_log(), CSV: log(row(0), row(0.01), "0.02,30,abc,"
                                                             "60,1,2,3")}, CSV, "line 5"),
    case("log nan cell", E, {TY: est_log(), CSV: log(row(0), "0.01,30,30,60,nan,2,3")}, CSV,
         "line 4"),
    case("log inf cell", E, {TY: est_log(), CSV: log("0,30,30,60,1,inf,3")}, CSV, "line 3"),
    case("log 1e300 cell", E, {TY: est_log(), CSV: log(row(0), "0.01,30,30,60,1,1e300,3")}, CSV,
         "line 4"),
    case("log 1e400 cell", E, {TY: est_log(), CSV: log("0,30,30,60,1,1e400,3")}, CSV, "line 3"),
    case("log times decreasing", E, {TY: est_log(), CSV: log(row(0), row(0.02), row(0.01))},
         CSV, "line 5"),
    case("log empty", E, {TY: est_log(), CSV: ""}, CSV, "header"),
    case("log header only", E, {TY: est_log(), CSV: log()}, CSV, "no data"),
    case("log not UTF-8", E, {TY: est_log(), CSV: b"\xff\xfe\x00t\x00i"}, CSV, "UTF-8"),
    case("truth rows do not match", E,
         {TY: est_log(truth_csv="truth.csv"), CSV: log(row(0), row(0.01)),
          "truth.csv": "time_s,load_x_N,load_y_N,load_z_N\n0,0,10,-15\n"}, TY, "task.truth_csv"),
    case("truth short row", E,
         {TY: est_log(truth_csv="truth.csv"), CSV: log(row(0)),
          "truth.csv": "time_s,load_x_N,load_y_N,load_z_N\n0,0,10\n"}, "truth.csv", "line 2"),
]

#: The log's header line, from the package's column list (LOG_HEADER spells it out).
HEADER = ",".join(LOG_COLUMNS)


ESTIMATE_CSV_FAULTS = [
    ("bad header", "time,a,b,c,d,e,f\n0,1,2,3,4,5,6\n", "line 1", "bad header"),
    ("no header", "# comment\n0,1,2,3,4,5,6\n", "line 2", "bad header"),
    ("short row", f"{HEADER}\n0,10,20,30,1,2,3\n0.01,10,20,30,1,2\n", "line 3", "expected 7"),
    ("not a number", f"# c\n{HEADER}\n0,10,20,30,1,2,3\n0.01,10,x,30,1,2,3\n", "line 4",
     "shoulder_deg"),
    ("not finite", f"{HEADER}\n0,10,20,30,1,nan,3\n", "line 2", "finite"),
    ("time goes back", f"{HEADER}\n1,10,20,30,1,2,3\n0.5,10,20,30,1,2,3\n", "line 3",
     r"goes back \(0\.5 after 1\)"),
    ("empty", f"# only a comment\n{HEADER}\n", "log.csv", "no data"),
]


@pytest.mark.parametrize("name,text,where,what", ESTIMATE_CSV_FAULTS,
                         ids=[c[0] for c in ESTIMATE_CSV_FAULTS])
def test_estimate_csv_errors_name_file_and_line(tmp_path, capsys, name, text, where, what):
    path = write_estimate_task(tmp_path, "  log_csv: log.csv\n", text)
    with pytest.raises(TaskError, match=what) as err:
        load_task(path)
    assert "log.csv" in str(err.value) and where in str(err.value)
    assert main(["estimate", str(path)]) == 2
    assert where in capsys.readouterr().err


ESTIMATE_BAD_KEYS = [
    ("  log_csv: log.csv\n  motor_angles_deg: [1, 2, 3]\n  motor_torques_Nm: [1, 2, 3]\n",
     "task.log_csv"),
    ("  motor_angles_deg: [1, 2, 3]\n", "task.motor_torques_Nm"),
    ("  log_csv: log.csv\n  true_load_N: [0, 0, 1]\n", "task.true_load_N"),
    ("  log_csv: missing.csv\n", "task.log_csv"),
    ("  log_csv: log.csv\n  shared_load: yes please\n", "task.shared_load"),
    ("  log_csv: log.csv\n  noise: {angle_sigma_deg: 0.1}\n", "task.noise.torque_sigma_Nm"),
    ("  log_csv: log.csv\n  max_condition_number: 0.5\n", "task.max_condition_number"),
]


@pytest.mark.parametrize("body,key", ESTIMATE_BAD_KEYS)
def test_estimate_task_errors_name_the_key(tmp_path, body, key):
    path = write_estimate_task(tmp_path, body, f"{HEADER}\n0,10,20,30,1,2,3\n")
    with pytest.raises(TaskError) as err:
        load_task(path)
    assert err.value.key == key


def test_bad_readings_raise_task_errors(robot):
    with pytest.raises(TaskError, match="pressure_kPa"):
        est_solve.estimate(robot, [0, 0, 1], [0, 0, 0], 0.0)
    with pytest.raises(TaskError, match="motor_torques_Nm"):
        est_solve.estimate_batch(robot, [[0, 0, 1]], [[0, np.nan, 0]], 50.0)
    with pytest.raises(TaskError, match="verify"):
        est_solve.estimate_batch(robot, [[0, 0, 1]], [[0, 0, 0]], 50.0, verify="trust me")


# --- characterize ------------------------------------------------------------------------------
SETUP = {"probe_distance_m": "0.5", "hinge_offset_m": "0.03", "radius_m": "0.055",
         "wall_thickness_m": "0.0005", "data_csv": "bench.csv"}


def table3_row(p_kPa, **fields) -> str:
    """One ``table:`` entry of the set-up file: Table 3's row at ``p_kPa`` as the article prints
    it; a field given replaces the article's value, None leaves the key out."""
    k, sigma_k, m_max, _ = TABLE3[p_kPa]
    entry = {"pressure_kPa": p_kPa, "k_Nm_per_rad": f"{k:.2f}",
             "sigma_k_Nm_per_rad": f"{sigma_k:.2f}", "M_max_Nm": f"{m_max:.2f}", **fields}
    return "\n  - {" + ", ".join(f"{key}: {v}" for key, v in entry.items() if v is not None) + "}"


TABLE = table3_row(10) + table3_row(20)
BENCH_HEADER = "pressure_kPa,angle_rad,torque_Nm\n"


def setup(**fields) -> str:
    """A set-up file: top-level keys (no ``task:`` block)."""
    f = {**SETUP, **fields}
    return "".join(f"{k}: {v}\n" for k, v in f.items() if v is not None)


def table_setup(table=TABLE, **fields) -> str:
    return setup(data_csv=None, table=table, **fields)


def bench(*rows: str, header: str = BENCH_HEADER) -> str:
    """A bench CSV: a comment (line 1), the header (line 2), then ``rows`` (lines 3...)."""
    return "# synthetic\n" + header + "".join(r + "\n" for r in rows)


#: Two pressures, k = 180 Nm/rad, all points below M_w (4.1 Nm at 10 kPa, 8.2 at 20 kPa).
GOOD_BENCH = ["10,0.005,0.9", "10,0.01,1.8", "10,0.015,2.7",
              "20,0.005,0.9", "20,0.01,1.8", "20,0.015,2.7"]


CHARACTERIZE_BROKEN = [
    # characterize: the set-up
    case("neither data_csv nor table", C, {SY: setup(data_csv=None)}, SY, "data_csv"),
    case("data_csv and table", C, {SY: setup(table=TABLE), BCSV: bench(*GOOD_BENCH)}, SY,
         "data_csv"),
    case("unknown key", C, {SY: setup(probe_distanse_m="0.5")}, SY, "probe_distanse_m"),
    case("weight along the probe without a mass", C, {SY: setup(gravity_along_probe="true")},
         SY, "gravity_along_probe", "link_mass_kg"),
    case("a task file", C, {SY: traj()}, SY, "task"),
    case("missing radius", C, {SY: setup(radius_m=None), BCSV: bench(*GOOD_BENCH)}, SY,
         "radius_m"),
    case("negative probe distance", C, {SY: setup(probe_distance_m="-0.5")}, SY,
         "probe_distance_m"),
    case("hinge at the probe", C, {SY: setup(hinge_offset_m="0.5")}, SY, "probe_distance_m"),
    case("hinge beyond the probe", C, {SY: setup(hinge_offset_m="0.6")}, SY, "probe_distance_m"),
    case("poisson ratio above 0.5", C, {SY: setup(poisson_ratio="0.6")}, SY, "poisson_ratio"),
    case("poisson ratio -1", C, {SY: setup(poisson_ratio="-1")}, SY, "poisson_ratio"),
    case("zero wall thickness", C, {SY: setup(wall_thickness_m="0")}, SY, "wall_thickness_m"),
    case("radius 1e400", C, {SY: setup(radius_m="1e400")}, SY, "radius_m"),
    case("probe 400-digit int", C, {SY: setup(probe_distance_m=HUGE_INT)}, SY,
         "probe_distance_m"),
    case("unknown fit", C, {SY: setup(fit="spline"), BCSV: bench(*GOOD_BENCH)}, SY, "fit"),
    case("fit with a table", C, {SY: table_setup(fit="origin")}, SY, "fit"),
    case("bad criterion", C, {SY: setup(wrinkling_criterion="folded")}, SY,
         "wrinkling_criterion"),
    case("link shorter than hinge", C, {SY: setup(link_length_m="0.02")}, SY, "link_length_m"),
    case("probe beyond the link's tip", C, {SY: setup(link_length_m="0.4")}, SY,
         "link_length_m", "must be at least probe_distance_m (0.5 m"),
    case("link too short for its hinge chain", C, {SY: table_setup(
        probe_distance_m="0.16", link_length_m="0.18", link_model="{hinges: 3}")}, SY,
        "link_model", "no chain of 3 hinges within this 0.18 m link"),
    case("pressure range inverted", C, {SY: setup(pressure_range_kPa="[60, 10]")}, SY,
         "pressure_range_kPa"),
    case("duplicate key", C, {SY: setup() + "radius_m: 0.05\n"}, SY, "duplicate key 'radius_m'"),
    case("data_csv missing file", C, {SY: setup()}, SY, "data_csv"),
    # characterize: the table
    case("table entry missing k", C, {SY: table_setup(
        table=table3_row(10) + table3_row(20, k_Nm_per_rad=None))}, SY, "table[1].k_Nm_per_rad"),
    case("table negative k", C, {SY: table_setup(
        table=table3_row(10, k_Nm_per_rad=-TABLE3[10][0]))}, SY, "table[0].k_Nm_per_rad"),
    case("table pressure twice", C, {SY: table_setup(
        table=TABLE.replace("pressure_kPa: 20", "pressure_kPa: 10"))}, SY,
        "table[1].pressure_kPa"),
    case("table wrong M_w", C, {SY: table_setup(
        table=TABLE.replace("M_max_Nm: 4.99", "M_max_Nm: 4.99, M_w_Nm: 5.5"))}, SY,
        "table[0].M_w_Nm"),
    case("table unknown key", C, {SY: table_setup(
        table=TABLE.replace("M_max_Nm: 4.99", "M_max_Nm: 4.99, E_MPa: 3"))}, SY,
        "table[0].E_MPa"),
    case("table empty", C, {SY: table_setup(table="[]")}, SY, "table"),
    case("table not a list", C, {SY: table_setup(table="182.56")}, SY, "table"),
    # characterize: the bench CSV
    case("bench bad header", C, {SY: setup(), BCSV: bench(*GOOD_BENCH, header="p,x,y\n")}, BCSV,
         "line 2"),
    case("bench short row", C, {SY: setup(), BCSV: bench(*GOOD_BENCH[:2], "10,0.015")}, BCSV,
         "line 5"),
    case("bench non-numeric cell", C, {SY: setup(), BCSV: bench("10,0.005,0.9", "10,abc,1.8")},
         BCSV, "line 4"),
    case("bench 1e300 cell", C, {SY: setup(), BCSV: bench(*GOOD_BENCH, "20,1e300,1")}, BCSV,
         "line 9"),
    case("bench nan cell", C, {SY: setup(), BCSV: bench("10,0.005,nan")}, BCSV, "line 3"),
    case("bench zero pressure", C, {SY: setup(), BCSV: bench(*GOOD_BENCH, "0,0.01,1.8")}, BCSV,
         "line 9"),
    case("bench header only", C, {SY: setup(), BCSV: bench()}, BCSV, "no data"),
    case("bench comments only", C, {SY: setup(), BCSV: "# nothing\n\n"}, BCSV, "header"),
    case("bench one point below M_w", C,
         {SY: setup(), BCSV: bench("10,0.005,0.9", "10,0.05,9.0", *GOOD_BENCH[3:])}, BCSV,
         "pressure 10 kPa"),
    case("bench negative k", C,
         {SY: setup(), BCSV: bench("10,0.005,-0.9", "10,0.01,-1.8", *GOOD_BENCH[3:])}, BCSV,
         "pressure 10 kPa"),
]

#: CHARACTERIZE_BAD_SETUPS's good set-up (bench geometry, data in d.csv), its table form and CSV.
GOOD = CHARACTERIZE_SETUP_YAML
TABLE_HEAD = CHARACTERIZE_TABLE_HEAD
GOOD_CSV = "pressure_kPa,displacement_m,force_N\n" + "".join(
    f"10,{v:.4f},{v / 0.47 * 180 / 0.47:.5f}\n" for v in (0.0, 0.002, 0.004, 0.006))

CHARACTERIZE_BAD_SETUPS = [
    ("unknown key", GOOD + "colour: red\n", GOOD_CSV, "colour"),
    ("missing radius", GOOD.replace("radius_m: 0.055\n", ""), GOOD_CSV, "radius_m"),
    ("both sources", GOOD + "table: []\n", GOOD_CSV, "data_csv"),
    ("no source", GOOD.replace("data_csv: d.csv\n", ""), GOOD_CSV, "exactly one"),
    ("missing csv", GOOD.replace("d.csv", "nope.csv"), GOOD_CSV, "data_csv"),
    ("probe inside hinge", GOOD.replace("0.5\n", "0.02\n"), GOOD_CSV, "probe_distance_m"),
    ("poisson", GOOD + "poisson_ratio: 0.7\n", GOOD_CSV, "poisson_ratio"),
    ("fit choice", GOOD + "fit: quadratic\n", GOOD_CSV, "fit"),
    ("bad header", GOOD, "pressure,v,F\n10,0,0\n", "d.csv: line 1"),
    ("short row", GOOD, "# c\npressure_kPa,displacement_m,force_N\n10,0.001\n", "line 3"),
    ("not a number", GOOD, GOOD_CSV + "10,abc,1\n", "line 6"),
    ("not finite", GOOD, GOOD_CSV + "10,nan,1\n", "line 6"),
    ("bad pressure", GOOD, GOOD_CSV + "-5,0.001,1\n", "line 6"),
    ("no rows", GOOD, "# only a comment\npressure_kPa,angle_rad,torque_Nm\n", "no data rows"),
    ("few points", GOOD, "pressure_kPa,angle_rad,torque_Nm\n10,0.01,1.8\n10,0.1,8\n",
     "d.csv: pressure 10 kPa"),
]
CHARACTERIZE_BAD_SETUPS += [
    ("table no M_max", TABLE_HEAD + "  - {pressure_kPa: 10, k_Nm_per_rad: 180,"
     " sigma_k_Nm_per_rad: 1}\n", "", "table[0].M_max_Nm"),
    ("table M_w mismatch", TABLE_HEAD.replace("0.055", "0.06") + "  - {pressure_kPa: 10,"
     " k_Nm_per_rad: 180, sigma_k_Nm_per_rad: 1, M_max_Nm: 5, M_w_Nm: 4.11}\n", "",
     "table[0].M_w_Nm"),
    ("table fit", TABLE_HEAD.replace("table:", "fit: origin\ntable:") + "  - {pressure_kPa: 10,"
     " k_Nm_per_rad: 180, sigma_k_Nm_per_rad: 1, M_max_Nm: null}\n", "", "fit"),
    ("table unknown", TABLE_HEAD + "  - {pressure_kPa: 10, k: 180, sigma_k_Nm_per_rad: 1,"
     " M_max_Nm: null}\n", "", "table[0].k"),
]
# the set-up's geometry has a link's bounds: a radius of 1e-300 m was a ZeroDivisionError
# (exit 3), a 5 m wall on a 0.055 m tube a result (and then blamed on pressure_range_kPa)
_ROW = "  - {pressure_kPa: 10, k_Nm_per_rad: 180, sigma_k_Nm_per_rad: 1, M_max_Nm: 5}\n"
CHARACTERIZE_BAD_SETUPS += [
    ("tiny radius", TABLE_HEAD.replace("radius_m: 0.055", "radius_m: 1e-300") + _ROW, "",
     "radius_m: must be between 0.001 and 10 m, got 1e-300"),
    ("thick wall", TABLE_HEAD.replace("wall_thickness_m: 0.0005", "wall_thickness_m: 5") + _ROW,
     "", "wall_thickness_m: must be between 1e-06 and 0.1 m, got 5"),
    ("wall beyond radius", TABLE_HEAD.replace("wall_thickness_m: 0.0005",
                                              "wall_thickness_m: 0.06") + _ROW, "",
     "wall_thickness_m: must be less than radius_m (0.055 m)"),
    ("huge probe", TABLE_HEAD.replace("probe_distance_m: 0.5", "probe_distance_m: 1e9") + _ROW,
     "", "probe_distance_m: must be between 0.001 and 100 m"),
]
# a shear coefficient of 1e-300 had fitted E = 4.8e300 MPa (exit 0), 2 passed without a link
# model; a beam link whose fitted E is out of bounds named no file and the robot's own key
CHARACTERIZE_BAD_SETUPS += [
    ("tiny shear coefficient", GOOD + "shear_coefficient: 1e-300\n", GOOD_CSV,
     "s.yaml: shear_coefficient: must be at least 0.01, got 1e-300"),
    ("shear coefficient above 1", GOOD + "shear_coefficient: 2\n", GOOD_CSV,
     "s.yaml: shear_coefficient: must be at most 1"),
    ("beam modulus out of bounds", GOOD + "link_model: {hinges: 3}\n",
     "pressure_kPa,angle_rad,torque_Nm\n10,1e-9,1e-1\n10,2e-9,2e-1\n10,3e-9,3e-1\n",
     "s.yaml: link_model: the modulus fitted to the k of"),
]


@pytest.mark.parametrize("name, setup, csv, where", CHARACTERIZE_BAD_SETUPS,
                         ids=[b[0] for b in CHARACTERIZE_BAD_SETUPS])
def test_bad_setup_names_the_key_or_row(name, setup, csv, where, tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(setup)
    (tmp_path / "d.csv").write_text(csv)
    with pytest.raises(TaskError) as err:
        run_setup(load_setup(tmp_path / "s.yaml"))
    assert where in str(err.value)
    out = tmp_path / "out.json"
    assert main(["characterize", str(tmp_path / "s.yaml"), "--json", str(out)]) == 2
    assert where in capsys.readouterr().err
    assert not out.exists()


def test_good_setup_of_the_battery_is_good(tmp_path):
    (tmp_path / "s.yaml").write_text(GOOD)
    (tmp_path / "d.csv").write_text(GOOD_CSV)
    c = run_setup(load_setup(tmp_path / "s.yaml"))
    assert c.pressures[0].k_Nm_per_rad == pytest.approx(180, rel=1e-4)


def test_single_pressure_robot_takes_the_default_range_or_the_given_one(tmp_path):
    (tmp_path / "s.yaml").write_text(TABLE_HEAD + "  - {pressure_kPa: 40, k_Nm_per_rad: 170,"
                                                  " sigma_k_Nm_per_rad: 1, M_max_Nm: null}\n")
    robot = tmp_path / "r.yaml"
    assert main(["characterize", str(tmp_path / "s.yaml"), "--robot", str(robot)]) == 0
    assert load_robot_file(robot).pressure_range_kPa == (10.0, 60.0)
    text = (tmp_path / "s.yaml").read_text() + "pressure_range_kPa: [20, 60]\n"
    (tmp_path / "s.yaml").write_text(text)
    assert main(["characterize", str(tmp_path / "s.yaml"), "--robot", str(robot)]) == 0
    assert load_robot_file(robot).pressure_range_kPa == (20.0, 60.0)


def test_too_few_points_below_wrinkling():
    with pytest.raises(CharacterizationError, match="below M_w") as err:
        characterize(BenchSetup(), [10.0, 10.0], [0.01, 0.1], [1.0, 8.0])
    assert err.value.key == "pressure 10 kPa"


# --- compare -----------------------------------------------------------------------------------
COMPARE_BROKEN = [
    case("a characterization set-up", K,
         {TY: PAPER_CHARACTERIZATION_FILE.read_text()}, TY, "description"),
    case("unknown kind", K, {TY: block({"kind": "characterize"})}, TY, "task.kind"),
    case("trajectory samples 1", K, {TY: traj(samples="1")}, TY, "task.samples"),
    case("estimate log bad row", K, {TY: est_log(), CSV: log(row(0), "0.01,30")}, CSV, "line 4"),
    case("estimate shared load", K, {TY: est_log(shared_load="true"), CSV: log(row(0), row(1))},
         TY, "task.shared_load"),
    case("estimate pressure above range", K, {TY: est(pressure_kPa="70")}, TY,
         "task.pressure_kPa"),
    case("pose target 1e400", K,
         {TY: block({"kind": "pose", "target_m": "[1e400, 0, 0]", "load_N": "[0, 0, 0]"})}, TY,
         "task.target_m[0]"),
    case("duplicate key", K, {TY: traj() + "  load_N: [0, 0, 0]\n"}, TY,
         "duplicate key 'load_N'"),
]


def test_cli_compare_rejects_shared_load(tmp_path):
    task = tmp_path / "shared.yaml"
    task.write_text(PAPER_ESTIMATE_FILE.read_text().replace("  true_load_N: [0, 10, -15]",
                                                            "  shared_load: true"))
    assert main(["compare", str(task)]) == 2


# --- trajectory, estimate, characterize, compare: the CLI tables above, one test -----------------
BROKEN = TRAJECTORY_BROKEN + ESTIMATE_BROKEN + CHARACTERIZE_BROKEN + COMPARE_BROKEN


def _write(tmp_path: Path, files: dict) -> Path:
    for name, content in files.items():
        p = tmp_path / name
        if content is None:
            p.mkdir()
        elif isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content, encoding="utf-8")
    return tmp_path / next(iter(files))


def _snapshot(tmp_path: Path) -> dict:
    return {p.name: (p.read_bytes() if p.is_file() else None) for p in tmp_path.iterdir()}


def _outputs(tmp_path: Path, command: str) -> list[str]:
    """Pre-create every output of ``command`` with UNTOUCHED; the options that name them."""
    argv = []
    for option, name in OUTPUTS[command]:
        argv += [option, str(tmp_path / name)]
        for f in PLOT_FILES.get(command, []) if option == "--plot" else [name]:
            (tmp_path / f).write_text(UNTOUCHED)
    return argv


def _run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("command, files, where, needles", BROKEN)
def test_broken_input(tmp_path, capsys, command, files, where, needles):
    arg = _write(tmp_path, files)
    argv = [command, str(arg), *_outputs(tmp_path, command)]
    before = _snapshot(tmp_path)
    inputs = sum(p.stat().st_size for p in tmp_path.rglob("*") if p.is_file())
    read = bytes_read()
    code, out, err = _run(capsys, argv)
    read = bytes_read() - read
    assert "Traceback" not in out + err
    assert code == 2, (code, out, err)
    assert read <= 2 * inputs, f"read {read:,} bytes of {inputs:,} to refuse it"
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(tmp_path / where) in lines[0], err
    rest = lines[0].replace(str(tmp_path), "")  # needles must not match the folder's name
    for needle in needles:
        assert needle in rest, err
    assert _snapshot(tmp_path) == before  # outputs untouched, no stray temporary files


def test_battery_size():
    """At least 40 distinct faults over the four commands, each command covered."""
    assert len(BROKEN) >= 40
    assert {p.values[0] for p in BROKEN} == {T, E, C, K}


# --- accepted input: YAML 1.2 scientific notation is a number -----------------------------------
ACCEPTED = [
    pytest.param(T, {TY: traj(load_N="[0, 1e1, -1.5e1]", safety_factor="1e0")},
                 lambda d: (d["status"], d["samples"][1]["load_N"], d["safety_factor"]),
                 ("solved", [0.0, 10.0, -15.0], 1.0), id="trajectory"),
    pytest.param(E, {TY: est(pressure_kPa="5e1", max_condition_number="1E2")},
                 lambda d: (d["status"], d["pressure_kPa"]), ("solved", 50.0), id="estimate"),
    pytest.param(C, {SY: setup(wall_thickness_m="5e-4", hinge_offset_m="3e-2"),
                     BCSV: bench(*GOOD_BENCH)},
                 lambda d: (d["status"], d["assumptions"]["wall_thickness_m"],
                            d["assumptions"]["hinge_offset_m"], round(d["k_bar_Nm_per_rad"], 9)),
                 ("fitted", 5e-4, 0.03, 180.0), id="characterize"),
    pytest.param(K, {TY: est(pressure_kPa="5e1")}, lambda d: (d["kind"], d["ok"]),
                 ("estimate", True), id="compare"),
]


@pytest.mark.parametrize("command, files, pick, expected", ACCEPTED)
def test_scientific_notation_accepted(tmp_path, capsys, command, files, pick, expected):
    """``5e-4`` is a YAML 1.2 float (YAML 1.1 would make it a string and refuse it)."""
    arg = _write(tmp_path, files)
    code, out, err = _run(capsys, [command, str(arg), "--json", str(tmp_path / "out.json")])
    assert "Traceback" not in out + err
    assert code == 0, (out, err)
    assert pick(json.loads((tmp_path / "out.json").read_text())) == expected


BOM = "\ufeff"


@pytest.mark.parametrize("command, files", [
    pytest.param(E, {TY: est_log(), CSV: BOM + LOG_HEADER + row(0) + "\n"}, id="estimate-log"),
    pytest.param(C, {SY: setup(), BCSV: BOM + BENCH_HEADER + "\n".join(GOOD_BENCH) + "\n"},
                 id="characterize-bench"),
    pytest.param(E, {TY: BOM + est()}, id="estimate-task-yaml"),
])
def test_bom_prefixed_file_accepted(tmp_path, capsys, command, files):
    """Spreadsheets save UTF-8 with a byte-order mark: the header must still be recognized."""
    arg = _write(tmp_path, files)
    code, out, err = _run(capsys, [command, str(arg), "--json", str(tmp_path / "out.json"),
                                   "--no-progress"] if command == E else
                          [command, str(arg), "--json", str(tmp_path / "out.json")])
    assert "Traceback" not in out + err
    assert code == 0, (out, err)
    assert json.loads((tmp_path / "out.json").read_text())["status"] in ("solved", "fitted")


# --- impossible outputs: all or nothing -----------------------------------------------------------
#: (id, command, files, output options with {blocker} for a path under a regular file)
IMPOSSIBLE_OUTPUT = [
    pytest.param(T, {TY: traj()}, ["--plot", "{blocker}/plot"], id="trajectory-plot-under-file"),
    pytest.param(T, {TY: traj()}, ["--csv", "{blocker}/out.csv"], id="trajectory-csv-under-file"),
    pytest.param(E, {TY: est()}, ["--plot", "{tmp}/plot.xyz"], id="estimate-plot-xyz"),
    pytest.param(E, {TY: est()}, ["--csv", "{blocker}/out.csv"], id="estimate-csv-under-file"),
    pytest.param(C, {SY: table_setup()}, ["--plot", "{tmp}/plot.xyz"], id="characterize-plot-xyz"),
    pytest.param(C, {SY: table_setup()}, ["--robot", "{blocker}/robot.yaml"],
                 id="characterize-robot-under-file"),
]


@pytest.mark.parametrize("command, files, extra", IMPOSSIBLE_OUTPUT)
def test_impossible_output_leaves_json(tmp_path, capsys, command, files, extra):
    arg = _write(tmp_path, files)
    blocker = tmp_path / "blocker"
    blocker.write_text("a regular file\n")
    (tmp_path / "out.json").write_text(UNTOUCHED)
    extra = [e.format(blocker=blocker, tmp=tmp_path) for e in extra]
    before = _snapshot(tmp_path)
    code, out, err = _run(capsys, [command, str(arg), "--json", str(tmp_path / "out.json"),
                                   *extra])
    assert "Traceback" not in out + err
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert extra[1] in lines[0], err  # the message names the output path
    assert _snapshot(tmp_path) == before


# --- usage -------------------------------------------------------------------------------------
@pytest.mark.parametrize("argv, words", [
    (["solve"], "inflarm solve: error: the following arguments are required: task"),
    (["nosuch", str(PAPER_POSE_FILE)], "inflarm: error: argument COMMAND: invalid choice"),
    (["map", str(PAPER_POSE_FILE), "--workers", "abc"],
     "inflarm map: error: argument --workers: invalid int value: 'abc'"),
    (["solve", str(PAPER_POSE_FILE), "--method", "foo"],
     "inflarm solve: error: argument --method: invalid choice: 'foo'"),
    (["solve", str(PAPER_POSE_FILE), "--bogus"],
     "inflarm solve: error: unrecognized arguments: --bogus (see inflarm solve --help)"),
    (["payload", str(PROBLEMS / "payload.yaml"), "--plot", "x.png"],  # named `inflarm --help`
     "inflarm payload: error: unrecognized arguments: --plot x.png (see inflarm payload --help)")])
def test_usage_errors_exit_2_with_one_line(argv, words, capsys):
    """One line naming the argument and the command's --help, as every bad input (argparse's
    usage block came first)."""
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "--help)" in err


@pytest.mark.parametrize("argv, words", [
    (["map", str(PROBLEMS / "map_pressure.yaml"), "--workers", "100000"],
     "inflarm: error: --workers: at most 16 local processes"),
    (["export", str(PAPER_POSE_FILE), "--out", "never", "--readings", "0"],
     "inflarm: error: --readings: must be between 10 and 10,000, got 0"),
    (["compare", str(PAPER_POSE_FILE), "--link-model", "x"],
     "--link-model must be article or a hinge count from 1 to 12, got 'x'"),
    (["map", str(PROBLEMS / "map_pressure.yaml"), "--workers", "9" * 3000], "got 99999999"),
    (["solve", str(PAPER_POSE_FILE), "--method", "a" * 3000], "invalid choice: 'aaaa"),
    (["solve", str(PAPER_POSE_FILE), "--" + "a" * 3000], "unrecognized arguments: --aaaa")])
def test_option_errors_name_the_commands_help_and_cut_what_they_echo(argv, words, capsys,
                                                                     tmp_path, monkeypatch):
    """An option a command refuses after parsing is one line naming its --help too, as the
    parser's own errors (three had not); an argument echoed back is cut (5,000 characters had
    been)."""
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and words in err, err
    assert f"(see inflarm {argv[0]} --help)" in err and len(err) < 400, err
    assert not list(tmp_path.iterdir())


# --- the Python API: every public entry point refuses bad input with a TaskError -------------

def _api_cases():
    import inflarm_opt as ia
    from inflarm_opt.characterization.fit import BenchSetup
    from inflarm_opt.model.stiffness import StiffnessTable

    r = ia.Robot()
    q3, f3 = [0.5, 0.3, 1.2], [0, 10, -15]
    return [
        ("robot pressure range of 3", lambda: ia.Robot(pressure_range_kPa=(1, 2, 3)),
         "pressure_range_kPa"),
        ("robot limits of 3 numbers", lambda: ia.Robot(motor_limits_rad=((0, 1, 2), (0, 1), (0, 1))),
         "motor_limits_rad"),
        ("robot tested pressure text", lambda: ia.Robot(tested_pressures_kPa=("a",)),
         "tested_pressures_kPa"),
        ("robot link not a Link", lambda: ia.Robot(links=(ia.Link(), "x")), "links"),
        ("robot criterion not text", lambda: ia.Robot(wrinkling_criterion=["article"]),
         "wrinkling_criterion"),
        ("link stiffness text", lambda: ia.Link(stiffness_Nm_per_rad="ab"), "stiffness_Nm_per_rad"),
        ("link length text", lambda: ia.Link(length_m="a"), "length_m"),
        ("pose target text", lambda: ia.solve_pose(r, ["a", 0, 0], f3), "target_m"),
        ("pose max_iter text", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, max_iter="x"),
         "max_iter"),
        ("pose safety factor text", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, "x"),
         "safety_factor"),
        ("pose guess of nan", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, initial_guess=[np.nan] * 7),
         "initial_guess"),
        ("pose robot not a Robot", lambda: ia.solve_pose("robot", [0.7, 0.4, 0.5], f3), "robot"),
        ("trajectory safety factor text",
         lambda: ia.solve_trajectory(r, [[0.9, -0.3, 0.3], [0.8, -0.2, 0.4]], f3, "x"),
         "safety_factor"),
        ("trajectory targets text", lambda: ia.solve_trajectory(r, [["a"] * 3] * 2, f3), "targets_m"),
        ("simulate angles text", lambda: ia.simulate(r, ["a", 0, 0], f3), "motor_angles_rad"),
        ("estimate pressure text", lambda: ia.estimate(r, q3, [1, 2, 3], "x"), "pressure_kPa"),
        ("estimate pressure above the range", lambda: ia.estimate(r, q3, [1, 2, 3], 70),
         "pressure_kPa: 70 kPa is outside the robot's pressure range"),
        ("estimate log pressure below the range", lambda: ia.estimate_log(
            r, [0, 1], [q3] * 2, [[1, 2, 3]] * 2, [50, 5], progress=False),
         "pressure_kPa: reading 1: 5 kPa is outside"),
        ("log chunks' pressure outside the range names the log's reading", lambda:
            ia.estimate_log_chunks(r, iter([(np.arange(2.0), [q3] * 2, [[1, 2, 3]] * 2, None),
                                            (np.arange(2.0, 4.0), [q3] * 2, [[1, 2, 3]] * 2,
                                             None)]), [40, 40, 40, 70], progress=False),
         "pressure_kPa: reading 3: 70 kPa is outside"),
        ("shared load pressure outside the range", lambda: ia.estimate_shared_load(
            r, [q3] * 2, [[1, 2, 3]] * 2, 61), "pressure_kPa: 61 kPa is outside"),
        ("robot tested pressure twice", lambda: ia.Robot(tested_pressures_kPa=(20, 20)),
         "tested_pressures_kPa: lists a pressure more than once"),
        ("simulate a table robot outside its range", lambda: ia.simulate(
            ia.Robot(links=(ia.Link(stiffness_table=StiffnessTable(
                (10.0, 60.0), (150.0, 190.0))),) * 2), q3, f3, pressure_kPa=5),
         "pressure_kPa: 5 kPa is outside the robot's pressure range"),
        ("estimate truth of 2", lambda: ia.estimate(r, q3, [1, 2, 3], 50, true_load_N=[1, 2]),
         "true_load_N"),
        ("shared sigma of 2", lambda: ia.estimate_shared_load(r, [q3] * 2, [[1, 2, 3]] * 2, 50,
                                                              torque_sigma_Nm=[1, 2]),
         "torque_sigma_Nm"),
        ("shared negative prior sigma", lambda: ia.estimate_shared_load(
            r, [q3] * 2, [[1, 2, 3]] * 2, 50, prior_load_N=[0, 0, 0], prior_sigma_N=-1),
         "prior_sigma_N"),
        ("characterize lengths differ", lambda: ia.characterize(
            BenchSetup(), [20] * 3, [0.01, 0.02], [1, 2]), "angles"),
        ("characterize nan angle", lambda: ia.characterize(
            BenchSetup(), [20] * 3, [0.01, np.nan, 0.03], [1, 2, 3]), "angle_rad"),
        # what a task file refuses, the API refuses too (an audit's list): ints no float
        # holds, text, a (1, 3) target, magnitudes over 1e12, unbounded counts, numpy bools,
        # 2-D pressures, chunks unchecked, wrong argument types
        ("pose target of 10**400", lambda: ia.solve_pose(r, [10**400, 0, 0], f3), "target_m"),
        ("pose safety factor 10**400", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, 10**400),
         "safety_factor"),
        ("link length 10**400", lambda: ia.Link(length_m=10**400), "length_m"),
        ("pose target of text numbers", lambda: ia.solve_pose(r, ["0.7", "0.4", "0.5"], f3),
         "target_m: must be numbers"),
        ("pose safety factor text number", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, "1.2"),
         "safety_factor: must be a number"),
        ("pose target (1, 3)", lambda: ia.solve_pose(r, [[0.7, 0.4, 0.5]], f3), "target_m"),
        ("pose safety factor 1e13", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, 1e13),
         "safety_factor: must be at most 1e"),
        ("pose safety factor np.True_", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, np.True_),
         "safety_factor"),
        ("pose max_iter 2**31", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3, method="nlp",
                                                      max_iter=2**31), "max_iter"),
        ("pose extra_seeds 10**12", lambda: ia.solve_pose(r, [0.7, 0.4, 0.5], f3,
                                                          extra_seeds=10**12), "extra_seeds"),
        ("estimate ambiguity_seeds 10**9", lambda: ia.estimate(
            r, q3, [5.77, -13.77, -4.58], 50, ambiguity_seeds=10**9), "ambiguity_seeds"),
        ("estimate condition limit True", lambda: ia.estimate(
            r, q3, [5.77, -13.77, -4.58], 50, max_condition_number=True), "max_condition_number"),
        ("estimate log pressure (1, N)", lambda: ia.estimate_log(
            r, [0, 1, 2], [q3] * 3, [f3] * 3, [[50, 50, 50]], progress=False), "pressure_kPa"),
        ("estimate log NaN truth", lambda: ia.estimate_log(
            r, [0, 1], [q3] * 2, [f3] * 2, 50, true_load_N=[[0, 0, np.nan], [0, 0, 0]],
            progress=False), "true_load_N"),
        ("log chunks going back", lambda: ia.estimate_log_chunks(
            r, [([0, 0.2, 0.1], [q3] * 3, [f3] * 3, None)], 50, progress=False),
         "times_s: goes back at reading 2"),
        ("log chunks going back across chunks", lambda: ia.estimate_log_chunks(
            r, [([0, 0.2], [q3] * 2, [f3] * 2, None), ([0.1], [q3], [f3], None)], 50,
            progress=False), "times_s: goes back at reading 2"),
        ("log chunk of one time for three", lambda: ia.estimate_log_chunks(
            r, [([0], [q3] * 3, [f3] * 3, None)], 50, progress=False), "times_s"),
        ("log chunks without the truth asked for", lambda: ia.estimate_log_chunks(
            r, [([0, 1], [q3] * 2, [f3] * 2, None)], 50, progress=False, with_truth=True),
         "true_load_N"),
        ("log chunks keep 0", lambda: ia.estimate_log_chunks(
            r, [([0], [q3], [f3], None)], 50, progress=False, keep=0), "keep"),
        ("log chunks None", lambda: ia.estimate_log_chunks(r, None, 50, progress=False),
         "chunks"),
        ("log chunk of three parts", lambda: ia.estimate_log_chunks(
            r, [([0], [q3], [f3])], 50, progress=False), "chunks"),
        ("log chunks on_chunk text", lambda: ia.estimate_log_chunks(
            r, [([0], [q3], [f3], None)], 50, progress=False, on_chunk="x"), "on_chunk"),
        ("log chunks with_truth text", lambda: ia.estimate_log_chunks(
            r, [([0], [q3], [f3], None)], 50, progress=False, with_truth="no"), "with_truth"),
        ("shared load pressure (1, N)", lambda: ia.estimate_shared_load(
            r, [q3] * 3, [f3] * 3, [[50, 50, 50]]), "pressure_kPa"),
        ("simulate guess (4, 1)", lambda: ia.simulate(r, q3, f3, np.zeros((4, 1))),
         "spring_guess_rad"),
        ("characterize setup None", lambda: ia.characterize(None, [20], [0.01], [1]), "setup"),
        ("characterize weight torque text", lambda: ia.characterize(
            BenchSetup(), [20] * 3, [0.01, 0.02, 0.03], [1, 2, 3], weight_torque_Nm="0.1"),
         "weight_torque_Nm"),
        ("characterize weight torque NaN", lambda: ia.characterize(
            BenchSetup(), [20] * 3, [0.01, 0.02, 0.03], [1, 2, 3], weight_torque_Nm=np.nan),
         "weight_torque_Nm"),
        ("load_task kinds one string of another kind", lambda: ia.load_task(
            PAPER_POSE_FILE, kinds="trajectory"), "this command takes trajectory tasks"),
        ("load_task kinds a number", lambda: ia.load_task(PAPER_POSE_FILE, kinds=5), "kinds"),
        ("compare modes None", lambda: ia.compare(ia.load_task(PAPER_POSE_FILE), modes=None),
         "modes"),
        ("compare options text", lambda: ia.compare(ia.load_task(PAPER_POSE_FILE),
                                                    clik_options="x"), "clik_options"),
    ]


@pytest.mark.parametrize("case", range(len(_api_cases())),
                         ids=[c[0] for c in _api_cases()])
def test_python_api_refuses_bad_input_with_task_error(case):
    import inflarm_opt as ia

    _, call, fragment = _api_cases()[case]
    with pytest.raises(ia.TaskError, match=fragment):
        call()


def test_results_keep_their_own_numbers_and_robots_their_own():
    """A result copies what it was given (the caller's target array, edited after the solve,
    had changed a frozen, solved result's target), and a robot's parameter vector is
    read-only (an edit had changed every later solve of a robot that still compared equal to
    the prototype)."""
    import inflarm_opt as ia

    t, f = np.array([0.7, 0.4, 0.5]), np.array([0.0, 10.0, -15.0])
    r = ia.solve_pose(ia.prototype(), t, f)
    t[:], f[:] = 9.0, 0.0
    assert r.target_m.tolist() == [0.7, 0.4, 0.5] and r.load_N.tolist() == [0.0, 10.0, -15.0]
    qm, tau = np.array([0.5, 0.3, 1.2]), np.array([5.77, -13.77, -4.58])
    e = ia.estimate(ia.prototype(), qm, tau, 50.0)
    qm[:] = 0.0
    assert e.motor_angles_rad.tolist() == [0.5, 0.3, 1.2]
    robot = ia.prototype()
    with pytest.raises(ValueError, match="read-only"):
        robot.vector[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        robot.params.k[0] = 1.0
    assert ia.solve_pose(robot, [0.7, 0.4, 0.5], [0, 10, -15]).min_pressure_kPa == \
        pytest.approx(r.min_pressure_kPa, rel=1e-12)


def test_every_results_dict_says_ok():
    """``to_dict()`` has ``ok`` for every result, as the Result docstring says (six of them had
    left it out)."""
    import inflarm_opt as ia
    from inflarm_opt.characterization.fit import BenchSetup

    robot, t, f = ia.prototype(), [0.7, 0.4, 0.5], [0, 10, -15]
    q3, tau = [0.5, 0.3, 1.2], [5.77, -13.77, -4.58]
    theta = np.linspace(0.005, 0.03, 6)
    results = [ia.solve_pose(robot, t, f), ia.solve_pose(robot, [1.3, 0, 0], f),
               ia.solve_trajectory(robot, [[0.9, -0.3, 0.3], [0.8, -0.2, 0.4]], f),
               ia.estimate(robot, q3, tau, 50.0),
               ia.estimate_log(robot, [0, 1], [q3] * 2, [tau] * 2, 50.0, progress=False),
               ia.estimate_shared_load(robot, [q3] * 2, [tau] * 2, 50.0),
               ia.simulate(robot, q3, f),
               ia.characterize(BenchSetup(), [20.0] * 6, theta, 180 * theta)]
    for r in results:
        d = r.to_dict()
        assert d["ok"] is r.ok, type(r).__name__


def test_an_infinite_condition_limit_is_no_limit():
    """``max_condition_number=inf`` asks for no observability limit (the C's ">= 1" takes it
    too); the first version of the stricter check had refused it."""
    import math

    import inflarm_opt as ia

    r = ia.estimate(ia.prototype(), [0.5, 0.5, 1.0], [4.857, -13.2266, -4.05], 50.0,
                    max_condition_number=math.inf)
    assert r.status == "solved"


# --- hardening (issue 12): bounded inputs, non-regular files, YAML 1.2, honest numbers ---------

POSE_TASK = "task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 10, -15]\n"
#: A message about a bad file is one line of bounded size, whatever the file holds.
MAX_MESSAGE_CHARS = 1200


#: Bytes a refusal may read (counted by inflarm_opt.core.fields, not timed): a task file and
#: a robot file at their size limit.
MAX_READ_BYTES = 2 * (MAX_YAML_BYTES + 1)


def _refused(capsys, argv, *needles, tmp_path=None, max_read=MAX_READ_BYTES):
    """Exit 2, one bounded line naming what is wrong, no traceback, nothing written, at most
    ``max_read`` bytes of input read (a bounded cost, whatever the file holds)."""
    before = _snapshot(tmp_path) if tmp_path is not None else None
    read = bytes_read()
    code, out, err = _run(capsys, argv)
    read = bytes_read() - read
    assert read <= max_read, f"read {read:,} bytes to refuse it"
    assert code == 2, (code, out[-300:], err[-300:])
    assert "Traceback" not in out + err and len(err) < MAX_MESSAGE_CHARS and err.count("\n") == 1
    for n in needles:
        assert n in err, err
    if tmp_path is not None:
        assert _snapshot(tmp_path) == before
    return err


def test_yaml_aliases_are_refused_before_they_expand(tmp_path, capsys):
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefgh", "bcdefghi")) + "task:\n  kind: *i\n"
    path = tmp_path / "bomb.yaml"
    path.write_text(bomb)
    assert len(bomb) < 600
    _refused(capsys, ["solve", str(path)], "aliases", tmp_path=tmp_path)


def test_a_huge_value_is_echoed_in_at_most_80_characters(tmp_path, capsys):
    path = tmp_path / "big.yaml"
    path.write_text("task:\n  kind: pose\n  target_m: [" + "x" * 200_000 + ", 0, 0]\n"
                    "  load_N: [0, 0, 0]\n")
    err = _refused(capsys, ["solve", str(path)], "target_m")
    assert "..." in err and len(err) < 400


@pytest.mark.parametrize("field, echoed", [
    ("  kind: " + "x" * 5000 + "\n", "(one of: estimate, map, payload, pose, trajectory)"),
    ("  kind: pose\n  " + "k" * 1000 + ": 1\n", "unknown key (allowed: kind, load_N"),
])
def test_a_long_kind_or_key_is_echoed_in_80_characters_keeping_the_choices(tmp_path, capsys,
                                                                         field, echoed):
    """A 5,000-character kind had been echoed whole up to the message's cap, so the list of
    kinds was cut away; a 1,000-character unknown key likewise."""
    path = tmp_path / "long.yaml"
    path.write_text("task:\n" + field)
    err = _refused(capsys, ["solve", str(path)], echoed, tmp_path=tmp_path)
    assert max(len(w) for w in err.replace(".", " ").replace("'", " ").split()) <= 80


def test_yaml_1_2_has_no_dates_merge_keys_or_value_keys(tmp_path, capsys):
    """YAML 1.1's timestamp, merge (<<) and value (=) resolvers are off, as the README's
    YAML 1.2 core schema says: a robot file named 2024-01-01 is a file name, a date where a
    number belongs is a string, << and = are unknown keys, named."""
    (tmp_path / "2024-01-01").write_text("robot:\n  radius_m: 0.05\n")
    task = tmp_path / "t.yaml"
    task.write_text("robot: 2024-01-01\n" + POSE_TASK)
    assert main(["solve", str(task), "--json", str(tmp_path / "r.json")]) == 0
    assert load_task(task).robot.links[0].radius_m == 0.05
    capsys.readouterr()
    task.write_text("task:\n  kind: pose\n  target_m: [2001-12-14, 0.4, 0.5]\n"
                    "  load_N: [0, 0, 0]\n")
    _refused(capsys, ["solve", str(task)], "task.target_m[0]", "got str '2001-12-14'")
    for key in ("<<", "="):
        task.write_text(f"robot:\n  {key}: {{radius_m: 0.03}}\n" + POSE_TASK)
        _refused(capsys, ["solve", str(task)], f"robot.{key}: unknown key")


def test_a_whole_number_of_400_digits_is_too_big_not_infinite(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text("task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 0, -1"
                    + "0" * 400 + "]\n")
    _refused(capsys, ["solve", str(task)], "task.load_N[2]: must be at most 1e+12 in magnitude")


def test_an_empty_output_path_is_named(tmp_path, capsys):
    _refused(capsys, ["solve", str(_pose_task(tmp_path)), "--json", ""], "empty output path",
             tmp_path=tmp_path)


def test_review_cases_of_outputs_and_numbers(tmp_path, capsys):
    """An empty --plot is named like an empty --json (it was silently ignored); a trajectory
    prefix in /dev would make files there as root (refused); a whole number past Python's
    4,300 digits is a one-line error naming the file (it was an internal error)."""
    task = _pose_task(tmp_path)
    _refused(capsys, ["solve", str(task), "--plot", ""], "--plot: an empty output path",
             tmp_path=tmp_path)
    traj = tmp_path / "t.yaml"
    traj.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    "  end_m: [0.8, -0.2, 0.4]\n  samples: 3\n  load_N: [0, 0, 0]\n")
    _refused(capsys, ["trajectory", str(traj), "--plot", "/dev/null"], "in /dev",
             tmp_path=tmp_path)
    big = tmp_path / "big.yaml"
    big.write_text("task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 0, 0]\n"
                   "  safety_factor: " + "9" * 5000 + "\n")
    _refused(capsys, ["solve", str(big)], "5,000 digits", str(big), max_read=10**6)


def test_the_floor_message_is_given_only_at_an_equilibrium():
    from inflarm_opt.estimation.result import _message

    row = {"status": Status.NOT_CONVERGED, "floor_clearance_m": -0.46,
           "torque_residual_Nm": 24.3, "equilibrium_residual_Nm": 33.8}
    assert _message(row, 100.0).startswith("Newton found no verified root")
    row.update(torque_residual_Nm=1e-13, equilibrium_residual_Nm=1e-13)
    assert "0.460 m through the floor" in _message(row, 100.0)


def test_task_files_have_a_size_limit(tmp_path, capsys):

    path = tmp_path / "long.yaml"
    path.write_text(POSE_TASK + "#" * (MAX_YAML_BYTES + 10) + "\n")
    _refused(capsys, ["solve", str(path)], "at most", f"{MAX_YAML_BYTES:,}")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null"])
def test_devices_are_not_task_files(capsys, device):
    _refused(capsys, ["solve", device], "character device")


def test_devices_are_not_robot_files(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text(POSE_TASK)
    _refused(capsys, ["solve", str(task), "--robot", "/dev/zero"], "character device")


def test_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    import os

    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    _refused(capsys, ["solve", str(fifo)], "FIFO")
    task = tmp_path / "e.yaml"
    task.write_text("task:\n  kind: estimate\n  log_csv: pipe.yaml\n  pressure_kPa: 50\n")
    _refused(capsys, ["estimate", str(task)], "FIFO", "log_csv")


def test_a_device_as_log_csv_says_what_it_is(tmp_path, capsys):
    task = tmp_path / "e.yaml"
    task.write_text("task:\n  kind: estimate\n  log_csv: /dev/null\n  pressure_kPa: 50\n")
    _refused(capsys, ["estimate", str(task)], "character device", "log_csv")


@pytest.mark.parametrize("text, what", [
    ("samples: 010", None),            # YAML 1.2: decimal 10 (YAML 1.1 read octal 8)
    ("samples: 1:30", "samples"),      # YAML 1.2: a string (1.1: base 60, 90)
    ("samples: 1_0", "samples"),       # YAML 1.2: a string (1.1: 10)
    ("samples: 0o12", None),           # YAML 1.2 octal: 10
])
def test_numbers_follow_the_yaml_1_2_core_schema(tmp_path, capsys, text, what):
    from inflarm_opt.core.tasks import load_task

    path = tmp_path / "t.yaml"
    path.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    f"  end_m: [0.8, -0.2, 0.4]\n  load_N: [0, 0, 0]\n  {text}\n")
    if what is None:
        assert load_task(path).spec.samples == 10
    else:
        with pytest.raises(TaskError, match=what):
            load_task(path)


@pytest.mark.parametrize("text, word", [
    ("!!float 1:30", "'1:30' is not a YAML 1.2 number"),      # had been 90 (base 60)
    ("!!float 1_7_2.71", "'1_7_2.71' is not a YAML 1.2 number"),  # had been 172.71
    ("!!int 1_7_2", "'1_7_2' is not a YAML 1.2 whole number"),  # had been 172
    ("!!int 0b101", "'0b101' is not a YAML 1.2 whole number"),
    ("!!bool yes", "'yes' is not a YAML 1.2 boolean")])
def test_an_explicit_tag_does_not_bring_back_yaml_1_1_numbers(tmp_path, capsys, text, word):
    """An explicit tag chose SafeLoader's YAML 1.1 constructors: `!!float 1:30` was read as 90
    and the solve ran on it. It is now exit 2 naming the line."""
    path = tmp_path / "t.yaml"
    path.write_text(f"robot: {{spring_stiffness_Nm_per_rad: {text}}}\n"
                    "task: {kind: pose, target_m: [0.7, 0.4, 0.5], load_N: [0, 0, 0]}\n")
    code, _, err = _run(capsys, ["solve", str(path)])
    assert code == 2 and err.count("\n") == 1
    assert f"{path}: YAML syntax error at line 1" in err and word in err, err


def test_explicit_tags_on_yaml_1_2_numbers_still_read(tmp_path):
    from inflarm_opt.core.fields import load_yaml

    path = tmp_path / "n.yaml"
    path.write_text("a: !!float 3\nb: !!float 2.5e-1\nc: !!int 0x10\nd: !!float .inf\n"
                    "e: !!bool False\nf: !!float -4\n")
    assert load_yaml(path) == {"a": 3.0, "b": 0.25, "c": 16, "d": float("inf"), "e": False,
                               "f": -4.0}
    assert isinstance(load_yaml(path)["a"], float)


def test_yaml_1_1_booleans_are_strings(tmp_path):
    from inflarm_opt.core.fields import load_yaml

    path = tmp_path / "b.yaml"
    path.write_text("a: yes\nb: on\nc: true\nd: False\n")
    assert load_yaml(path) == {"a": "yes", "b": "on", "c": True, "d": False}


@pytest.mark.parametrize("cell", ["1_0", "\u0661\u0662", "4.8\u00a0", "0x10"])
def test_csv_numbers_are_plain_ascii_decimals(tmp_path, capsys, cell):
    path = write_estimate_task(tmp_path, "  log_csv: log.csv\n",
                               LOG_HEADER + f"0,30,30,60,{cell},-13.2,-4.05\n")
    with pytest.raises(TaskError, match="line 2.*not a plain decimal number"):
        load_task(path)


def test_vertical_tab_and_line_separator_do_not_split_csv_lines(tmp_path):
    path = write_estimate_task(
        tmp_path, "  log_csv: log.csv\n",
        LOG_HEADER + f"0,{LOG_ROW}\n" + "1,30,30,60,4.8\v5,-13.2,-4.05\n"
        + f"2,{LOG_ROW}\u2028\n")
    with pytest.raises(TaskError, match="line 3"):
        load_task(path)


def test_a_nul_byte_in_a_path_is_bad_input(capsys):
    _refused(capsys, ["solve", "task\x00.yaml"], "NUL")


# --- outputs that never destroy data ----------------------------------------------------------

def _pose_task(tmp_path):
    task = tmp_path / "task.yaml"
    task.write_text(POSE_TASK)
    return task


@pytest.mark.parametrize("outputs, needle", [
    (lambda d: ["--json", str(d / "task.yaml")], "would overwrite the task file"),
    (lambda d: ["--json", str(d / "x.png"), "--plot", str(d / "x.png")],
     "would overwrite the --json output"),
    (lambda d: ["--json", str(d / "missing" / "r.json")], "does not exist"),
    (lambda d: ["--json", str(d)], "is a folder"),
    # a trailing slash names a folder: the file keep.txt had been replaced, x.json/ made
    (lambda d: ((d / "keep.txt").write_text("KEEP\n"), ["--json", str(d / "keep.txt") + "/"])[1],
     "ends with a slash"),
    (lambda d: ["--json", str(d / "x.json") + "/"], "ends with a slash"),
    (lambda d: ((d / "keep.txt").write_text("KEEP\n"), ["--json", str(d / "keep.txt") + "/."])[1],
     "ends with a slash"),
    (lambda d: ["--plot", str(d / "fig.xyz")], "unsupported figure format"),
    # a hard link to the task file: another name, the same file (it was overwritten)
    (lambda d: (os.link(d / "task.yaml", d / "hard.yaml"), ["--json", str(d / "hard.yaml")])[1],
     "would overwrite the task file"),
])
def test_bad_output_paths_are_refused_before_any_work(tmp_path, capsys, outputs, needle):
    task = _pose_task(tmp_path)
    _refused(capsys, ["solve", str(task), *outputs(tmp_path)], needle, tmp_path=tmp_path)
    assert not (tmp_path / "missing").exists()  # no folder created
    assert not (tmp_path / "x.json").exists()
    assert not (tmp_path / "keep.txt").exists() or \
        (tmp_path / "keep.txt").read_text() == "KEEP\n"


@pytest.mark.skipif(not (hasattr(os, "geteuid") and os.geteuid() == 0
                         and os.path.isdir("/proc/self")),
                    reason="root, for whom os.access says /proc is writable")
@pytest.mark.parametrize("where", ["/proc/version", "/proc/inflarm.json"])
def test_a_place_where_nothing_can_be_made_is_refused_before_any_work(tmp_path, capsys, where):
    """As root, os.access calls /proc writable; the run used to solve, print, then end with
    exit 3 (an internal FileNotFoundError) when the write failed."""
    task = _pose_task(tmp_path)
    _refused(capsys, ["solve", str(task), "--json", where], "cannot write into /proc",
             tmp_path=tmp_path)


def test_a_trajectory_plot_prefix_is_checked(tmp_path, capsys):
    """--plot is a prefix of three figure files: '-' is refused; a figure format's suffix is
    kept (t.eps -> t_arm.eps; every format matplotlib writes), other dotted text stays a
    prefix (run.v2 -> run.v2_arm.png)."""
    from inflarm_opt.trajectory.cli import plot_paths

    task = tmp_path / "t.yaml"
    task.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    "  end_m: [0.8, -0.2, 0.4]\n  samples: 3\n  load_N: [0, 0, 0]\n")
    _refused(capsys, ["trajectory", str(task), "--plot", "-"], "--plot takes a file name prefix",
             tmp_path=tmp_path)
    assert plot_paths("t.eps")[0] == "t_arm.eps" and plot_paths("t.webp")[1] == "t_motors.webp"
    assert plot_paths("out/run.v2")[0] == "out/run.v2_arm.png"
    assert plot_paths("run_1.5kPa")[2] == "run_1.5kPa_moments.png"


@pytest.mark.parametrize("argv, victim", [
    (lambda d: ["solve", str(d / "pose.yaml"), "--json", str(d / "r1.yaml")], "r1.yaml"),
    (lambda d: ["solve", str(d / "pose.yaml"), "--json", str(d / "sub" / "r2.yaml")],
     "sub/r2.yaml"),  # the second file of the task's robot chain
    (lambda d: ["solve", str(d / "bare.yaml"), "--robot", str(d / "r1.yaml"), "--json",
                str(d / "sub" / "r2.yaml")], "sub/r2.yaml"),  # the chain of --robot
    (lambda d: ["trajectory", str(d / "path.yaml"), "--csv", str(d / "r1.yaml")], "r1.yaml"),
    (lambda d: ["payload", str(d / "payload.yaml"), "--json", str(d / "r1.yaml")], "r1.yaml"),
    (lambda d: ["urdf", str(d / "pose.yaml"), "--out", str(d / "sub" / "r2.yaml")],
     "sub/r2.yaml"),
])
def test_no_output_replaces_a_robot_file_the_task_reads(tmp_path, capsys, argv, victim):
    """The robot files a task names, and those they name in turn, are inputs too: an output
    onto one of them had replaced it (exit 0, the robot lost)."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "r2.yaml").write_text("robot:\n  radius_m: 0.055\n")
    (tmp_path / "r1.yaml").write_text("robot: sub/r2.yaml\n")
    (tmp_path / "pose.yaml").write_text("robot: r1.yaml\n" + POSE_TASK)
    (tmp_path / "bare.yaml").write_text(POSE_TASK)
    (tmp_path / "path.yaml").write_text(
        "robot: r1.yaml\ntask:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
        "  end_m: [0.8, -0.2, 0.4]\n  samples: 3\n  load_N: [0, 0, 0]\n")
    (tmp_path / "payload.yaml").write_text(
        "robot: r1.yaml\ntask:\n  kind: payload\n  target_m: [0.7, 0.4, 0.5]\n")
    _refused(capsys, argv(tmp_path), f"would overwrite the robot file {tmp_path / victim}",
             tmp_path=tmp_path)


def test_an_estimate_csv_cannot_replace_the_log_it_reads(tmp_path, capsys):
    path = write_estimate_task(tmp_path, "  log_csv: log.csv\n", LOG_HEADER + f"0,{LOG_ROW}\n")
    _refused(capsys, ["estimate", str(path), "--csv", str(tmp_path / "log.csv")],
             "would overwrite the task's log_csv", tmp_path=tmp_path)


def test_trajectory_plot_names_are_checked_against_the_csv(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    "  end_m: [0.8, -0.2, 0.4]\n  samples: 3\n  load_N: [0, 0, 0]\n")
    _refused(capsys, ["trajectory", str(task), "--plot", str(tmp_path / "p"),
                      "--csv", str(tmp_path / "p_arm.png")], "would overwrite", tmp_path=tmp_path)


def test_writing_through_a_link_keeps_the_link_and_the_mode(tmp_path, capsys):
    import os
    import stat

    task = _pose_task(tmp_path)
    target = tmp_path / "real.json"
    target.write_text("old\n")
    os.chmod(target, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert main(["solve", str(task), "--json", str(link)]) == 0
    capsys.readouterr()
    assert link.is_symlink() and '"status": "solved"' in target.read_text()
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def test_writing_a_file_with_other_hard_links_updates_every_name(tmp_path, capsys):
    """The atomic rename gave the output a new inode: another hard link to it kept the old
    content (issue 12 lists lost hard links as lost data). A file with other names is now
    written in place; a plain file is still replaced atomically."""
    import os

    task = _pose_task(tmp_path)
    out, alias = tmp_path / "r.json", tmp_path / "alias.json"
    out.write_text("old\n")
    os.link(out, alias)
    inode = os.stat(out).st_ino
    assert main(["solve", str(task), "--json", str(out)]) == 0
    capsys.readouterr()
    assert os.stat(out).st_ino == inode == os.stat(alias).st_ino
    assert '"status": "solved"' in alias.read_text() and out.read_text() == alias.read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left
    single = tmp_path / "plain.json"
    single.write_text("old\n")
    before = os.stat(single).st_ino
    assert main(["solve", str(task), "--json", str(single)]) == 0
    capsys.readouterr()
    assert os.stat(single).st_ino != before  # replaced by a rename, as before


def test_a_full_disk_is_named_with_the_path_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import errno

    task = _pose_task(tmp_path)
    out = tmp_path / "r.json"
    out.write_text("old\n")

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    code, _, err = _run(capsys, ["solve", str(task), "--json", str(out)])
    monkeypatch.undo()
    assert code == 2 and "No space left on device" in err and str(out) in err
    assert out.read_text() == "old\n"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("option", ["--json", "--csv", "log --csv"])
def test_a_full_device_is_named_with_the_path(tmp_path, capsys, option):
    """/dev/full is a stream target (written to directly): its ENOSPC was exit 3, an
    'internal error' naming no path (a log's streamed CSV too, until this change)."""
    task = _pose_task(tmp_path)
    cmd = ["solve", str(task), "--json", "/dev/full"] if option == "--json" else \
        ["trajectory", str(PAPER_POSE_FILE.parent / "paper_trajectory.yaml"), "--csv",
         "/dev/full"] if option == "--csv" else \
        ["estimate", str(PROBLEMS / "paper_estimate_log.yaml"), "--csv", "/dev/full",
         "--no-progress"]
    code, _, err = _run(capsys, cmd)
    assert code == 2 and err.count("\n") == 1
    assert "/dev/full: cannot write: No space left on device" in err


def test_a_full_disk_under_a_maps_npz_is_named(tmp_path, capsys, monkeypatch):
    import errno

    task = tmp_path / "m.yaml"
    task.write_text("robot: {}\ntask: {kind: map, quantity: min_pressure, load_N: [0, 0, -5],"
                    " grid: {x_m: [0.6, 0.7, 2], y_m: [0.2, 0.2, 1], z_m: [0.3, 0.3, 1]}}\n")
    out = tmp_path / "m.npz"
    out.write_bytes(b"old")

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    code, _, err = _run(capsys, ["map", str(task), "--npz", str(out), "--workers", "1",
                                 "--no-progress"])
    monkeypatch.undo()
    assert code == 2 and err.count("\n") == 1
    assert f"{out}: cannot write: No space left on device" in err
    assert out.read_bytes() == b"old"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("key, value, needle", [
    ("radius_m", "1e-300", "must be between"), ("link_length_m", "1e-300", "hinge offset"),
    ("link_length_m", "1000", "must be between"),
    ("spring_stiffness_Nm_per_rad", "1e-300", "must be between"),
    ("wall_thickness_m", "5", "must be between")])
def test_implausible_robot_numbers_are_refused_with_their_bounds(tmp_path, capsys, key, value,
                                                                 needle):
    task = tmp_path / "t.yaml"
    task.write_text(f"robot:\n  {key}: {value}\n" + POSE_TASK)
    _refused(capsys, ["solve", str(task)], f"robot.{key}", needle)


def test_a_bad_motor_limit_row_is_named_by_its_index(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text("robot:\n  motor_limits_deg: [[0, 1, 2], [0, 90], [0, 90]]\n" + POSE_TASK)
    err = _refused(capsys, ["solve", str(task)], "robot.motor_limits_deg[0]")
    assert ".pair" not in err


def test_a_long_chain_of_robot_files_is_named_where_it_goes_too_far(tmp_path, capsys):
    """2,000 robot files, each naming the next: refused at the file that names one too many
    (not 'nested too deeply' somewhere), after reading only the files of the chain's limit."""
    from inflarm_opt.core.robot_file import MAX_ROBOT_CHAIN

    for i in range(2000):
        (tmp_path / f"r{i}.yaml").write_text(f"robot: r{i + 1}.yaml\n")
    (tmp_path / "r2000.yaml").write_text("robot: {link_length_m: 0.6}\n")
    task = tmp_path / "t.yaml"
    task.write_text("robot: r0.yaml\n" + POSE_TASK)
    last = tmp_path / f"r{MAX_ROBOT_CHAIN - 1}.yaml"
    err = _refused(capsys, ["solve", str(task)], str(last), f"more than {MAX_ROBOT_CHAIN}",
                   tmp_path=tmp_path, max_read=2 * MAX_ROBOT_CHAIN * 40)
    assert f"r{MAX_ROBOT_CHAIN}.yaml" in err
    # the same chain from --robot: the same limit (one file more had passed)
    (tmp_path / "bare.yaml").write_text(POSE_TASK)
    _refused(capsys, ["solve", str(tmp_path / "bare.yaml"), "--robot", str(tmp_path / "r0.yaml")],
             str(last), f"more than {MAX_ROBOT_CHAIN}", tmp_path=tmp_path,
             max_read=2 * MAX_ROBOT_CHAIN * 40)
    (tmp_path / f"r{MAX_ROBOT_CHAIN - 1}.yaml").write_text("robot: {link_length_m: 0.6}\n")
    assert load_task(task).robot.links[0].length_m == 0.6  # the longest chain allowed
    from inflarm_opt.core.robot_file import load_robot_file

    assert load_robot_file(tmp_path / "r0.yaml").links[0].length_m == 0.6


@pytest.mark.parametrize("n", [MAX_LIST + 1, 30_000])
def test_a_list_longer_than_the_limit_is_refused_by_its_length(tmp_path, capsys, n):
    """Counted, not converted: the message gives the length and the limit."""
    task = tmp_path / "t.yaml"
    task.write_text("robot:\n  tested_pressures_kPa: [" + ", ".join(["20"] * n) + "]\n"
                    + POSE_TASK)
    _refused(capsys, ["solve", str(task)], "robot.tested_pressures_kPa", f"{n:,} entries",
             f"at most {MAX_LIST:,}", tmp_path=tmp_path)


@pytest.mark.parametrize("layout", ["flow", "block"])
def test_a_file_of_too_many_values_is_refused_before_it_is_parsed(tmp_path, capsys, layout):
    """A 1 MiB task of 524,160 list entries cost PyYAML 46 s and 400 MB before the list limit
    refused it: the commas and lines are counted first."""
    from inflarm_opt.core.fields import MAX_YAML_SEPARATORS

    task = tmp_path / "t.yaml"
    zeros = "[" + ", ".join(["0"] * 200_000) + "]" if layout == "flow" else \
        "\n" + "".join("    - 0\n" for _ in range(120_000))
    task.write_text(f"task:\n  kind: pose\n  target_m: {zeros}\n  load_N: [0, 0, 0]\n")
    n = task.read_text().count(",") + task.read_text().count("\n")
    _refused(capsys, ["solve", str(task)], str(task), f"{n:,} commas and lines",
             f"at most {MAX_YAML_SEPARATORS:,}", tmp_path=tmp_path)


@pytest.mark.parametrize("call, key", [
    (lambda: ia.estimate(Robot(), [0.5, 0.5, 1.0], [1e300, 0, 0], 50.0), "motor_torques_Nm"),
    (lambda: est_solve.estimate_batch(Robot(), [[0.5, 0.5, 1.0], [0.5, 2e12, 1.0]],
                                      [[1, 0, 0]] * 2, 50.0),
     "motor_angles_rad"),
    (lambda: ia.simulate(Robot(), [0.5, 0.5, 1.0], [0, 1e13, 1]), "load_N"),
    (lambda: solve_pose(Robot(), [0.7, 0.4, 0.5], [0, 0, -1e13]), "load_N"),
    (lambda: ia.solve_payload(Robot(), [0.7, 0.4, 2e12]), "target_m"),
    (lambda: ia.solve_trajectory(Robot(), [[0.5, 0.3, 0.3], [0.5, 1e300, 0.3]], [0, 0, -1]),
     "targets_m"),
    (lambda: ia.solve_trajectory(Robot(), [[0.5, 0.3, 0.3]] * 2, [[0, 0, -1], [0, 0, 1e13]]),
     "loads_N")])
def test_the_api_refuses_the_magnitudes_a_task_file_refuses(call, key):
    """Numbers above 1e12 are a TaskError naming the argument, as in a task file (the API had
    overflowed to not_converged with numpy's warning, or reported a spring bent 1.6e12 deg)."""
    with pytest.raises(ia.TaskError, match="must be at most 1e\\+12 in magnitude") as e:
        call()
    assert e.value.key == key


def test_a_pressure_just_over_the_range_is_shown_as_given():
    with pytest.raises(ia.TaskError, match=r"60\.0000001 kPa is outside the robot's pressure"):
        ia.estimate(Robot(), [0.2, 0.5, -1.0], [0.5, -3.0, -1.0], 60.0000001)


def test_an_enormous_load_is_unreachable_in_words_not_inf():
    r = solve_pose(Robot(), [0.7, 0.4, 0.5], [0, 0, -1e12])
    assert r.status == "unreachable" and "inf" not in r.message
    assert "no equilibrium" in r.message and "1e+12 N" in r.message


@pytest.mark.parametrize("load", [[0, 0, -0.5], [0, 0.1, 0], [0, 0, 0], [0, 3, -4]])
def test_reported_pressures_never_leave_the_range(load):
    """The NLP may land a hair below the range's floor (9.999999999999126 for [10, 60]); the
    reported pressure is clipped into it, for a pose and a path alike."""
    import inflarm_opt as ia

    robot = Robot()
    lo, hi = robot.pressure_range_kPa
    r = solve_pose(robot, [0.7, 0.4, 0.5], load)
    assert r.status == "solved" and lo <= r.pressure_kPa <= hi
    path = np.linspace([0.9, -0.3, 0.3], [0.8, -0.2, 0.4], 6)
    t = ia.solve_trajectory(robot, path, np.tile(load, (6, 1)))
    assert t.status == "solved" and lo <= t.pressure_kPa <= hi


def test_a_missing_robot_file_down_a_chain_is_named_by_the_file_that_names_it(tmp_path, capsys):
    (tmp_path / "arm.yaml").write_text("robot: gone.yaml\n")
    task = tmp_path / "task.yaml"
    task.write_text("robot: arm.yaml\n" + POSE_TASK)
    assert main(["solve", str(task)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"inflarm: error: {tmp_path / 'arm.yaml'}: robot: robot file not"
                          " found"), err
    assert "gone.yaml" in err and len(err.splitlines()) == 1


def test_an_empty_robot_file_and_a_robot_file_an_export_needs_a_key_of_are_named(tmp_path,
                                                                                capsys):
    (tmp_path / "empty.yaml").write_text("robot:\n")
    task = tmp_path / "task.yaml"
    task.write_text("robot: empty.yaml\n" + POSE_TASK)
    assert main(["solve", str(task)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"inflarm: error: {tmp_path / 'empty.yaml'}: robot: has no value: give a"
                   " mapping or another robot file's path"), err
    (tmp_path / "table.yaml").write_text(
        "robot:\n  stiffness_table: [{pressure_kPa: 10, k_Nm_per_rad: 150},"
        " {pressure_kPa: 60, k_Nm_per_rad: 190}]\n")
    task.write_text("robot: table.yaml\n" + POSE_TASK)
    assert main(["export", str(task), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"inflarm: error: {tmp_path / 'table.yaml'}: robot.operating_pressure"
                          "_kPa: "), err


@pytest.mark.parametrize("option", ["--json", "--csv"])
def test_a_reader_that_stops_early_on_dev_stdout_is_no_error(tmp_path, option):
    """``--json /dev/stdout | head -1`` failed the run (exit 2, 'Broken pipe') and lost its
    other outputs, where ``--json -`` goes on: standard output however spelled is now the
    same. The reader here takes 100 bytes of the log's 3,000 readings and closes."""
    import subprocess
    import sys

    other = tmp_path / ("out.csv" if option == "--json" else "out.json")
    proc = subprocess.Popen([sys.executable, "-m", "inflarm_opt", "estimate",
                             str(PROBLEMS / "paper_estimate_log.yaml"), option, "/dev/stdout",
                             "--csv" if option == "--json" else "--json", str(other),
                             "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    head = proc.stdout.read(100)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, err
    assert len(head) == 100 and "Broken pipe" not in err and "Traceback" not in err
    text = other.read_text()
    assert text.count("\n") > 3000 if option == "--json" else json.loads(text)["n_readings"] == 3000


LONG_NAME = "a" * 300  # longer than any file system's 255-byte name


@pytest.mark.parametrize("argv", [
    ["solve", "{pose}", "--json", "{tmp}/" + LONG_NAME + ".json"],
    ["solve", "{pose}", "--plot", "{tmp}/" + LONG_NAME + ".png"],
    ["urdf", "{pose}", "--out", "{tmp}/" + LONG_NAME + ".urdf"],
    ["export", "{pose}", "--out", "{tmp}/" + LONG_NAME],
    ["solve", "{long_robot}"]])
def test_a_file_name_too_long_for_the_file_system_is_bad_input(tmp_path, capsys, argv):
    """A 300-byte name was exit 3, 'internal error: OSError: [Errno 36] File name too long',
    from the output checks and the robot file's lookup: a path is input, named in one line."""
    long_robot = tmp_path / "t.yaml"
    long_robot.write_text(f"robot: {LONG_NAME}.yaml\ntask: {{kind: pose, target_m: [0.7, 0.4,"
                          " 0.5], load_N: [0, 0, 0]}\n")
    argv = [a.format(pose=PAPER_POSE_FILE, tmp=tmp_path, long_robot=long_robot) for a in argv]
    before = _snapshot(tmp_path)
    code, _, err = _run(capsys, argv)
    assert code == 2 and err.count("\n") == 1 and "internal error" not in err, err
    assert "File name too long" in err and len(err) < 1000
    assert _snapshot(tmp_path) == before


def test_an_internal_errors_line_is_capped(capsys, monkeypatch):
    """The last-resort line quoted the exception whole: a 900,000-character value made a
    900,124-byte line."""
    def boom(args):
        raise RuntimeError("x" * 900_000)

    monkeypatch.setattr("inflarm_opt.pose.cli.run", boom)
    code, _, err = _run(capsys, ["solve", str(PAPER_POSE_FILE)])
    assert code == 3 and err.count("\n") == 1
    assert err.startswith("inflarm: internal error: RuntimeError: xxx") and len(err) < 500


def test_an_empty_robot_file_name_says_so(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text("robot: ''\ntask: {kind: pose, target_m: [0.7, 0.4, 0.5], load_N: [0, 0, 0]}\n")
    code, _, err = _run(capsys, ["solve", str(task)])
    assert code == 2 and err.strip() == (f"inflarm: error: {task}: robot: an empty file name:"
                                         " give a mapping or a robot file's path")
