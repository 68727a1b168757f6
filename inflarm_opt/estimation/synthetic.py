"""Write the SYNTHETIC motor log and single reading for ``inflarm estimate`` (fixed seed).

    python scripts/make_estimation_log.py [OUT_DIR]      (default: problems/)

The prototype arm moves its motors along a smooth path while a known, time-varying force acts
on its end effector (around the article's example load [0, 10, -15] N). At each sample the
spring angles come from the forward equilibrium (:func:`inflarm_opt.forward.problem.equilibrium`),
the motor load torques from :func:`inflarm_opt.model.statics.motor_load_torques`; then Gaussian
sensor noise is added to the angles (encoders) and the torques. Once the elbow nearly
straightens (readings there are unobservable) and at the load's peaks link 1 may pass
M_w(50 kPa) (outside validity): the log exercises the statuses.

Writes estimate_log.csv (header comment: SYNTHETIC, the noise), estimate_log_truth.csv (time
and true load) and paper_estimate.yaml (one noise-free reading of the article's load).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from inflarm_opt.core import io
from inflarm_opt.estimation.task import LOG_COLUMNS, TRUTH_COLUMNS
from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import statics
from inflarm_opt.model.robot import prototype

SEED = 20210311
RATE_HZ = 100.0
DURATION_S = 30.0
TORQUE_NOISE_NM = 0.02
ANGLE_NOISE_DEG = 0.01
PRESSURE_KPA = 50.0
#: The single reading: the article's load at a pose with room to spare at 50 kPa.
PAPER_LOAD_N = (0.0, 10.0, -15.0)
PAPER_MOTOR_DEG = (30.0, 30.0, 60.0)
DIP_TIME_S, DIP_WIDTH_S, DIP_ELBOW_RAD = 20.0, 0.5, 0.02


def motor_path(t):
    """Motor angles (N, 3) rad: yaw sweeps, the shoulder nods, the elbow swings and, around
    t = DIP_TIME_S, nearly straightens (DIP_ELBOW_RAD) for a fraction of a second."""
    w = 2 * np.pi * t
    base = 1.0 + 0.5 * np.sin(w / 11.0)
    base_at_dip = 1.0 + 0.5 * np.sin(2 * np.pi * DIP_TIME_S / 11.0)
    dip = (base_at_dip - DIP_ELBOW_RAD) * np.exp(-(((t - DIP_TIME_S) / DIP_WIDTH_S) ** 2))
    return np.column_stack([0.5 * np.sin(w / 30.0), 0.35 + 0.35 * np.sin(w / 12.0),
                            base - dip])


def load_path(t):
    """End-effector force (N, 3) N, around the article's [0, 10, -15] N."""
    w = 2 * np.pi * t
    return np.column_stack([3.0 * np.sin(w / 10.0), 10.0 + 3.0 * np.sin(w / 7.0 + 1.0),
                            -14.0 + 3.5 * np.cos(w / 9.0)])


def simulate_log(robot, qm, f):
    """Spring angles (N, n_springs) and motor load torques (N, 3), warm-starting each sample."""
    ns = robot.structure.n_springs
    qk_all, tau_all = np.empty((len(qm), ns)), np.empty((len(qm), 3))
    guess = np.zeros(ns)
    for i, (a, load) in enumerate(zip(qm, f)):
        qk, q, ok = equilibrium(robot, a, load, guess)
        if not ok:
            raise RuntimeError(f"forward equilibrium failed at sample {i}")
        qk_all[i], tau_all[i], guess = qk, statics.motor_load_torques(robot, q, load), qk
    return qk_all, tau_all


def write_table(path, comments, columns, rows):
    lines = [f"# {c}" for c in comments] + [",".join(columns)]
    lines += [",".join(f"{v:.10g}" for v in row) for row in rows]
    io.write_text(path, "\n".join(lines) + "\n")


def write_log(out: Path, robot, rng):
    t = np.arange(int(DURATION_S * RATE_HZ)) / RATE_HZ
    qm, f = motor_path(t), load_path(t)
    _, tau = simulate_log(robot, qm, f)
    qm_read = np.degrees(qm) + rng.normal(0.0, ANGLE_NOISE_DEG, qm.shape)
    tau_read = tau + rng.normal(0.0, TORQUE_NOISE_NM, tau.shape)
    head = [("SYNTHETIC motor log made by scripts/make_estimation_log.py (seed"
            f" {SEED}): not measured data."),
            (f"Prototype arm at {PRESSURE_KPA:g} kPa, {RATE_HZ:g} Hz; Gaussian noise sigma"
            f" {ANGLE_NOISE_DEG} deg on the angles, {TORQUE_NOISE_NM} Nm on the torques."),
            ("Torques are the load torques the motors hold (J_m^T f_e); the true load is in"
            " estimate_log_truth.csv.")]
    write_table(out / "estimate_log.csv", head, LOG_COLUMNS,
                np.column_stack([t, qm_read, tau_read]))
    write_table(out / "estimate_log_truth.csv",
                ["SYNTHETIC: the true end-effector load of estimate_log.csv (same times)."],
                TRUTH_COLUMNS, np.column_stack([t, f]))
    return len(t)


def write_single(out: Path, robot):
    qm, f = np.radians(PAPER_MOTOR_DEG), np.array(PAPER_LOAD_N)
    _, q, _ = equilibrium(robot, qm, f)
    tau = statics.motor_load_torques(robot, q, f)
    text = f"""# One SYNTHETIC reading: the torques the prototype's motors hold at motor angles
# {list(PAPER_MOTOR_DEG)} deg under the article's example load {list(PAPER_LOAD_N)} N, from the
# forward equilibrium (scripts/make_estimation_log.py; no noise). `inflarm estimate` recovers
# the load and the spring angles; true_load_N lets it report the error.
robot:
  link_length_m: 0.6
  hinge_offset_m: 0.03
  radius_m: 0.055
  wall_thickness_m: 0.0005
  spring_stiffness_Nm_per_rad: 172.71   # article's mean stiffness k_bar
  pressure_range_kPa: [10, 60]
task:
  kind: estimate
  motor_angles_deg: [{", ".join(f"{v:g}" for v in PAPER_MOTOR_DEG)}]   # yaw, shoulder, elbow
  motor_torques_Nm: [{", ".join(f"{v:.15g}" for v in tau)}]
  pressure_kPa: {PRESSURE_KPA:g}
  true_load_N: [{", ".join(f"{v:g}" for v in PAPER_LOAD_N)}]
"""
    io.write_text(out / "paper_estimate.yaml", text)


def main(argv=None, default_out="problems") -> int:
    """Write the data set into ``argv[0]`` (default ``default_out``); returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path(default_out)
    robot = prototype()
    n = write_log(out, robot, np.random.default_rng(SEED))
    write_single(out, robot)
    print(f"wrote {n} readings to {out / 'estimate_log.csv'}, the truth beside it, and"
          f" {out / 'paper_estimate.yaml'}")
    return 0

