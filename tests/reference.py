"""Reference numbers, named tolerances and task factories shared by the whole test suite.

Every number from the article is here once, with where it comes from; every test module that
needs one imports it from here. The factories build robots and tasks the way the tests need
them (soft springs, random reachable targets, readings simulated forward).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
#: The shipped problems the tests run (problems/*.yaml, *.csv).
PAPER_POSE_FILE = PROBLEMS / "paper_pose.yaml"
PAPER_TRAJECTORY_FILE = PROBLEMS / "paper_trajectory.yaml"
PAPER_ESTIMATE_FILE = PROBLEMS / "paper_estimate.yaml"
PAPER_ESTIMATE_LOG_FILE = PROBLEMS / "paper_estimate_log.yaml"
PAPER_CHARACTERIZATION_FILE = PROBLEMS / "paper_characterization.yaml"
BENCH_SYNTHETIC_FILE = PROBLEMS / "bench_synthetic.yaml"
BENCH_SYNTHETIC_CSV = PROBLEMS / "bench_synthetic.csv"

# --- the article (Troise et al. 2021), see docs/model.md ---------------------------------------
#: The prototype's link: L, l1, r, t (section 2).
ARTICLE_LINK = {"length_m": 0.6, "hinge_offset_m": 0.03, "radius_m": 0.055,
                "wall_thickness_m": 0.0005}
#: Mean stiffness k_bar of Table 3, Nm/rad.
ARTICLE_K_BAR = 172.71
#: The article's example load, N.
ARTICLE_LOAD_N = np.array([0.0, 10.0, -15.0])
#: The shipped pose task's target (problems/paper_pose.yaml), m.
PAPER_TARGET_M = np.array([0.7, 0.4, 0.5])
# shared by every module: read-only, so that no test can change them for the others
ARTICLE_LOAD_N.flags.writeable = False
PAPER_TARGET_M.flags.writeable = False
#: Table 3: pressure kPa -> (k Nm/rad, sigma_k Nm/rad, M_max Nm or None, M_w Nm).
TABLE3 = {
    10: (182.56, 3.37, 4.99, 4.11),
    20: (187.30, 1.48, 9.45, 8.21),
    30: (155.89, 2.66, 14.99, 12.32),
    40: (174.42, 6.22, 18.77, 16.42),
    50: (169.44, 5.51, 21.76, 20.53),
    60: (166.66, 4.99, None, 24.63),
}
#: Section 5: a peak link moment of 17.51 Nm needs 42.65 kPa; 50 kPa is the tested pressure.
ARTICLE_PEAK_MOMENT_NM, ARTICLE_PEAK_PRESSURE_KPA, ARTICLE_RECOMMENDED_KPA = 17.51, 42.65, 50.0
#: Young's modulus the article estimates from k_bar, MPa.
ARTICLE_E_MPA = (136.0, 140.0)
#: Table 3's columns in the table's order (from TABLE3): pressures kPa, k Nm/rad, M_w Nm.
TABLE3_PRESSURES_KPA = tuple(TABLE3)
TABLE3_K = tuple(row[0] for row in TABLE3.values())
TABLE3_M_W = tuple(row[3] for row in TABLE3.values())
#: The link's tube radius r, m (ARTICLE_LINK).
ARTICLE_RADIUS_M = ARTICLE_LINK["radius_m"]
#: The bench test (section 3): the UR5's probe at h = 0.5 m from the clamp.
ARTICLE_PROBE_DISTANCE_M = 0.5
#: The cantilever bench's geometry as keyword arguments of inflarm_opt.model.link.
ARTICLE_BENCH_GEOMETRY = {"radius_m": ARTICLE_LINK["radius_m"],
                          "wall_thickness_m": ARTICLE_LINK["wall_thickness_m"],
                          "probe_distance_m": ARTICLE_PROBE_DISTANCE_M,
                          "hinge_offset_m": ARTICLE_LINK["hinge_offset_m"]}

# --- the model's structure (docs/model.md, Table 2; 0-based) -----------------------------------
ARTICLE_MOTOR_JOINTS = (0, 1, 4)
ARTICLE_SPRING_JOINTS = (2, 3, 5, 6)
ARTICLE_N_JOINTS = 7

# --- named tolerances ----------------------------------------------------------------------------
ATOL_TABLE3_NM = 0.005  # Table 3 prints M_w to 0.01 Nm
ATOL_KPA = 0.005  # the article prints pressures to 0.01 kPa
ATOL_EXACT = 1e-12  # identities that hold to rounding
ATOL_FD = 1e-8  # central differences with FD_STEP against exact derivatives
FD_STEP = 1e-6
ATOL_ROUNDTRIP_M = 1e-9  # solve, simulate forward, land on the target
ATOL_LOAD_N = 1e-8  # estimate a simulated load back
ATOL_SPRING_RAD = 1e-10
ATOL_ROUNDED_2DP = 0.005  # half a unit of the last digit of a number printed to 0.01 (k_bar)
ATOL_MOTOR_RAD = 1e-6  # the issues' agreement of two methods' motor angles (CLIK, pose, path)
ATOL_BASELINE_LOAD_N = 1e-6  # the agreement of a converged baseline's load and the NLP's

# --- test robots ---------------------------------------------------------------------------------
#: A pressure range wide enough that no soft-spring test is limited by it, kPa.
WIDE_PRESSURE_RANGE_KPA = (1.0, 1000.0)

# --- task and set-up files -----------------------------------------------------------------------
#: A characterization set-up (the article's bench geometry) whose data is tmp_path/d.csv.
CHARACTERIZE_SETUP_YAML = """\
data_csv: d.csv
probe_distance_m: 0.5
hinge_offset_m: 0.03
radius_m: 0.055
wall_thickness_m: 0.0005
"""
#: The same set-up with a ``table:`` instead, its rows to be appended.
CHARACTERIZE_TABLE_HEAD = CHARACTERIZE_SETUP_YAML.replace("data_csv: d.csv\n", "") + "table:\n"


# --- factories -------------------------------------------------------------------------------------
def robot_with_k(k: float, **robot_kwargs):
    """The prototype with every spring at stiffness ``k`` (Nm/rad)."""
    from inflarm_opt import Link, Robot

    link = dataclasses.replace(Link(), stiffness_Nm_per_rad=(float(k), float(k)))
    return Robot(links=(link, link), **robot_kwargs)


def random_motor_angles(rng, n: int, elbow=(0.4, 2.6), shoulder=(-1.3, 1.3)) -> np.ndarray:
    """(n, 3) motor angles away from the stretched arm and the base axis, rad."""
    return np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(*shoulder, n),
                            rng.uniform(*elbow, n)])


def random_pose_tasks(robot, rng, n: int, load_scale_N: float = 12.0):
    """n (target (3,), load (3,)) pairs with targets the rigid arm reaches, m and N."""
    from inflarm_opt.model import kinematics as kin

    qm = random_motor_angles(rng, n)
    targets = kin.forward_kinematics(qm, kin.rigid_dh(robot))
    loads = rng.uniform(-load_scale_N, load_scale_N, (n, 3))
    return list(zip(targets, loads))


def simulated_reading(robot, motor_angles_rad, load_N):
    """(motor torques (3,), joint angles) of the arm at rest under ``load_N`` (forward statics)."""
    from inflarm_opt import simulate

    sim = simulate(robot, motor_angles_rad, load_N)
    assert sim.ok, sim.message
    return sim.motor_torques_Nm, sim.joint_angles_rad


def equilibrium_reading(robot, motor_angles_rad, load_N):
    """(spring angles (4,), motor load torques (3,)) of the arm at rest under ``load_N``: the
    Newton equilibrium of inflarm_opt.forward (asserted to converge) and its motor torques."""
    from inflarm_opt.forward.problem import equilibrium
    from inflarm_opt.model import statics

    qk, q, ok = equilibrium(robot, motor_angles_rad, load_N)
    assert ok
    return qk, statics.motor_load_torques(robot, q, load_N)


def write_estimate_task(tmp_path, body: str, csv_text=None):
    """tmp_path/task.yaml: an estimate task at 50 kPa plus ``body`` (indented lines), and
    ``csv_text`` as tmp_path/log.csv when given."""
    if csv_text is not None:
        (tmp_path / "log.csv").write_text(csv_text)
    path = tmp_path / "task.yaml"
    path.write_text("task:\n  kind: estimate\n  pressure_kPa: 50\n" + body)
    return path


def write_trajectory_task(tmp_path, body: str):
    """tmp_path/task.yaml: a trajectory task whose keys are the lines of ``body``."""
    p = tmp_path / "task.yaml"
    p.write_text("task:\n  kind: trajectory\n" + "".join(f"  {ln}\n" for ln in body.splitlines()))
    return p
