"""Issue 7 battery for trajectory, estimate, characterize and compare (solve: test_bad_input.py).

Each broken task / set-up file (or CSV) must give exit code 2 and ONE line on stderr naming the
file and the key path (or the CSV and its line), no traceback, and leave every pre-existing
output file untouched. A few positive cases check that YAML 1.2 scientific notation (``5e-4``)
is read as a number, and that an impossible output path fails the whole run (all-or-nothing).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from inflarm_opt.cli import main

from .conftest import PROBLEMS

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


# --- characterize ------------------------------------------------------------------------------
SETUP = {"probe_distance_m": "0.5", "hinge_offset_m": "0.03", "radius_m": "0.055",
         "wall_thickness_m": "0.0005", "data_csv": "bench.csv"}
TABLE = ("\n  - {pressure_kPa: 10, k_Nm_per_rad: 182.56, sigma_k_Nm_per_rad: 3.37,"
         " M_max_Nm: 4.99}"
         "\n  - {pressure_kPa: 20, k_Nm_per_rad: 187.30, sigma_k_Nm_per_rad: 1.48,"
         " M_max_Nm: 9.45}")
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


# --- the battery -------------------------------------------------------------------------------
def case(fault, command, files, where, *needles):
    """One broken input: ``files`` maps names to text (the first is the argument; None makes a
    folder); the message must name ``where`` (a file) and contain every needle."""
    p = (command, files, where, needles)
    return pytest.param(*p, id=f"{command}-{fault}")


T, E, C, K = "trajectory", "estimate", "characterize", "compare"
TY, SY, CSV, BCSV = "task.yaml", "setup.yaml", "log.csv", "bench.csv"

BROKEN = [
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
    # characterize: the set-up
    case("neither data_csv nor table", C, {SY: setup(data_csv=None)}, SY, "data_csv"),
    case("data_csv and table", C, {SY: setup(table=TABLE), BCSV: bench(*GOOD_BENCH)}, SY,
         "data_csv"),
    case("unknown key", C, {SY: setup(probe_distanse_m="0.5")}, SY, "probe_distanse_m"),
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
    case("pressure range inverted", C, {SY: setup(pressure_range_kPa="[60, 10]")}, SY,
         "pressure_range_kPa"),
    case("duplicate key", C, {SY: setup() + "radius_m: 0.05\n"}, SY, "duplicate key 'radius_m'"),
    case("data_csv missing file", C, {SY: setup()}, SY, "data_csv"),
    # characterize: the table
    case("table entry missing k", C, {SY: table_setup(
        table="\n  - {pressure_kPa: 10, k_Nm_per_rad: 182.56, sigma_k_Nm_per_rad: 3.37,"
              " M_max_Nm: 4.99}\n  - {pressure_kPa: 20, sigma_k_Nm_per_rad: 1.48,"
              " M_max_Nm: 9.45}")}, SY, "table[1].k_Nm_per_rad"),
    case("table negative k", C, {SY: table_setup(
        table="\n  - {pressure_kPa: 10, k_Nm_per_rad: -182.56, sigma_k_Nm_per_rad: 3.37,"
              " M_max_Nm: 4.99}")}, SY, "table[0].k_Nm_per_rad"),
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
    # compare
    case("a characterization set-up", K,
         {TY: (PROBLEMS / "paper_characterization.yaml").read_text()}, TY, "description"),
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
    code, out, err = _run(capsys, argv)
    assert "Traceback" not in out + err
    assert code == 2, (code, out, err)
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
