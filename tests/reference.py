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
