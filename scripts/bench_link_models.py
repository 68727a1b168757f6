"""What the link model changes and costs: the article's one hinge a link against n-hinge chains.

For the shipped pose (problems/paper_pose.yaml) and trajectory, with both links as the article's
hinge and as chains of n hinges fitted to eq. 1 (E = 136 MPa, the article's):

- the end effector's deflection under the load at the rigid-IK motor angles (what the
  compensation has to make up), mm, and its ratio to the article's, on the IK branch of the
  article's answer;
- the compensated motor angles' gap to the article's answer, deg;
- wall times of a cold pose solve (the global search), a trajectory solve and a batch of
  estimation readings, each as a ratio to the article's arm in the same run (median of
  ``--repeats``).

Run: ``python scripts/bench_link_models.py [--hinges 1 2 3 5 12] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import inflarm_opt as ia
from inflarm_opt.compare.link_models import same_branch, with_link_model
from inflarm_opt.core.angles import wrap_angle
from inflarm_opt.model import kinematics as kin

ROOT = Path(__file__).resolve().parents[1]


def _median_s(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def measure(robot, pose, traj, readings, repeats: int, branch=None) -> dict:
    """One robot's figures (see the module docstring)."""
    s = pose.spec
    r = ia.solve_pose(robot, s.target_m, s.load_N, s.safety_factor)  # builds, warms caches
    # on the article's answer's branch (each model's lowest pressure may pick another)
    rigid = dict(kin.rigid_ik(robot, s.target_m))[branch or r.branch]
    sim = ia.simulate(robot, rigid, s.load_N)
    t = traj.spec
    ia.solve_trajectory(robot, t.targets_m, t.loads_N, t.safety_factor)
    qm, tau = readings
    ia.estimate_log(robot, np.arange(len(qm), dtype=float), qm, tau, 50.0, progress=False)
    return {
        "joints": robot.structure.n_joints, "status": str(r.status), "result": r,
        "motor_angles_rad": np.asarray(r.motor_angles_rad),
        "deflection_mm": 1e3 * float(np.linalg.norm(sim.ee_position_m - s.target_m)),
        "min_pressure_kPa": r.min_pressure_kPa,
        "pose_s": _median_s(lambda: ia.solve_pose(robot, s.target_m, s.load_N,
                                                  s.safety_factor), repeats),
        "trajectory_s": _median_s(lambda: ia.solve_trajectory(
            robot, t.targets_m, t.loads_N, t.safety_factor), repeats),
        "estimate_s": _median_s(lambda: ia.estimate_log(
            robot, np.arange(len(qm), dtype=float), qm, tau, 50.0, progress=False), repeats),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hinges", type=int, nargs="+", default=[1, 2, 3, 5, 12])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--readings", type=int, default=1000, help="estimation readings a batch")
    a = ap.parse_args(argv)
    pose = ia.load_task(ROOT / "problems" / "paper_pose.yaml")
    traj = ia.load_task(ROOT / "problems" / "paper_trajectory.yaml")
    base = pose.robot
    rng = np.random.default_rng(3)
    qm = np.column_stack([rng.uniform(-1, 1, a.readings), rng.uniform(0.0, 0.8, a.readings),
                          rng.uniform(0.6, 1.6, a.readings)])
    f = np.array([0.0, 10.0, -15.0])
    models = [("article", base)] + [(f"{n}-hinge", with_link_model(base, n)) for n in a.hinges]
    rows = []
    for name, robot in models:
        # readings simulated on each robot itself, so every model reads its own arm's torques
        tau = np.array([ia.simulate(robot, q, f).motor_torques_Nm for q in qm])
        branch = rows[0][1]["result"].branch if rows else None
        rows.append((name, measure(robot, pose, traj, (qm, tau), a.repeats, branch)))
    ref = rows[0][1]
    print(f"pose {list(pose.spec.target_m)} m under {list(pose.spec.load_N)} N;"
          f" trajectory {len(traj.spec.targets_m)} samples; {a.readings} estimation readings;"
          f" median of {a.repeats}")
    print(f"{'model':<10} {'joints':>6} {'EE defl. [mm]':>13} {'x art.':>7} {'gap [deg]':>9}"
          f" {'p_min':>7} {'pose [ms]':>9} {'x':>5} {'traj [ms]':>9} {'x':>5}"
          f" {'est. [ms]':>9} {'x':>5}")
    for name, m in rows:
        q, _ = same_branch(m["result"], ref["result"])
        gap = float(np.degrees(np.max(np.abs(wrap_angle(q - ref["motor_angles_rad"])))))
        print(f"{name:<10} {m['joints']:>6} {m['deflection_mm']:>13.1f}"
              f" {m['deflection_mm'] / ref['deflection_mm']:>7.2f}"
              f" {gap:>9.3f} {m['min_pressure_kPa']:>7.2f}"
              f" {1e3 * m['pose_s']:>9.1f} {m['pose_s'] / ref['pose_s']:>5.2f}"
              f" {1e3 * m['trajectory_s']:>9.1f} {m['trajectory_s'] / ref['trajectory_s']:>5.2f}"
              f" {1e3 * m['estimate_s']:>9.1f} {m['estimate_s'] / ref['estimate_s']:>5.2f}")
    print("EE defl.: |EE - target| at the rigid-IK motor angles under the load (the compensation"
          " needed); gap: the compensated motor angles against the article's, on its branch;"
          " x: the wall time over the article's arm's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
