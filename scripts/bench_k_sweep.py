"""Benchmark a stiffness sweep: one build serves every k (the robot's numbers are parameters).

For the pose NLP, the trajectory NLP (50 samples) and the estimation rootfinder (1000 readings),
times in one run: the build, then one solve at each of K stiffness values on the one build,
against what a build per stiffness would cost (the same build repeated K times with the cache
cleared, as before robot numbers became parameters). Every answer is checked (status solved).

    python scripts/bench_k_sweep.py [--values 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import inflarm_opt as ia
from inflarm_opt.estimation import problem as est_problem
from inflarm_opt.pose import problem as pose_problem
from inflarm_opt.trajectory import problem as traj_problem

TARGET_M, LOAD_N = (0.7, 0.4, 0.5), (0.0, 10.0, -15.0)
PATH_M = np.linspace([0.9, -0.3, 0.3], [0.5, 0.6, 0.7], 50)


def robot_with_k(k: float) -> ia.Robot:
    link = dataclasses.replace(ia.Link(), stiffness_Nm_per_rad=(k, k))
    return ia.Robot(links=(link, link))


def readings(robot, n=1000, seed=3):
    rng = np.random.default_rng(seed)
    qm = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.8, 0.8, n),
                          rng.uniform(0.6, 2.2, n)])
    tau = np.array([ia.simulate(robot, q, LOAD_N).motor_torques_Nm for q in qm])
    return qm, tau


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def sweep(name, cache_clear, build, solve, ks):
    """(row dict) build once + K solves, and K builds (cache cleared) for the comparison."""
    cache_clear()
    t_build, _ = _timed(lambda: build(ks[0]))
    solves, statuses = [], []
    for k in ks:
        t, status = _timed(lambda k=k: solve(k))
        solves.append(t)
        statuses.append(status)
    builds_before = []
    for k in ks:  # what a build per stiffness costs
        cache_clear()
        t, _ = _timed(lambda k=k: build(k))
        builds_before.append(t)
    cache_clear()
    one = t_build + sum(solves)
    per_k = sum(builds_before) + sum(solves)
    return {"job": name, "build_s": t_build, "solve_s": sum(solves), "one_build_total_s": one,
            "build_per_k_total_s": per_k, "ratio": per_k / one,
            "solved": sum(s == "solved" for s in statuses), "n": len(ks)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--values", type=int, default=5, help="stiffness values in the sweep")
    args = ap.parse_args(argv)
    ks = list(np.linspace(120.0, 220.0, args.values))
    base = robot_with_k(172.71)
    qm, tau = readings(base)
    rows = [
        sweep("pose", pose_problem._build.cache_clear,
              lambda k: pose_problem.build_pose_nlp(robot_with_k(k)),
              lambda k: ia.solve_pose(robot_with_k(k), TARGET_M, LOAD_N).status, ks),
        sweep("trajectory (50 samples)", traj_problem._build.cache_clear,
              lambda k: traj_problem.build_trajectory_nlp(robot_with_k(k), len(PATH_M)),
              lambda k: ia.solve_trajectory(robot_with_k(k), PATH_M, LOAD_N).status, ks),
        sweep("estimation (1000 readings)", est_problem._build.cache_clear,
              lambda k: est_problem.build_estimation(robot_with_k(k)),
              lambda k: ia.estimate_log(robot_with_k(k), np.arange(len(qm)) * 0.01, qm, tau,
                                        50.0, progress=False).status, ks),
    ]
    print(f"stiffness sweep over {len(ks)} values, k = {ks[0]:g} ... {ks[-1]:g} Nm/rad")
    print(f"{'job':28} {'build s':>8} {'K solves s':>11} {'1 build + K':>12}"
          f" {'K builds + K':>13} {'ratio':>6} {'solved':>7}")
    for r in rows:
        print(f"{r['job']:28} {r['build_s']:8.3f} {r['solve_s']:11.3f}"
              f" {r['one_build_total_s']:12.3f} {r['build_per_k_total_s']:13.3f}"
              f" {r['ratio']:6.2f} {r['solved']:>3}/{r['n']}")
    return 0 if all(r["solved"] == r["n"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
