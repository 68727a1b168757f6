"""Benchmark the pose solve: build time apart, then cold solves (the global search of every
stable equilibrium, then the NLP's polish), the local solve the search replaced (one IPOPT solve
per rigid IK branch, no search) and warm-started solves, over random reachable targets and
loads. Prints times and ratios measured in one run, and how often the global answer needs less
pressure than the local one.

    python scripts/bench_pose.py [--targets 100]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from inflarm_opt.model import kinematics as kin
from inflarm_opt.model.robot import prototype
from inflarm_opt.pose import solve as pose_solve
from inflarm_opt.pose.problem import build_pose_nlp
from inflarm_opt.pose.solve import solve_pose


def random_tasks(robot, n, seed=7):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        qm = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-1.3, 1.3), rng.uniform(0.4, 2.6)])
        out.append((kin.forward_kinematics(qm, kin.rigid_dh(robot)), rng.uniform(-12, 12, 3)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=100)
    args = ap.parse_args(argv)
    robot = prototype()
    t0 = time.perf_counter()
    build_pose_nlp(robot)
    build = time.perf_counter() - t0
    tasks = random_tasks(robot, args.targets)
    cold, local, warm, iters, solved, lower = [], [], [], [], 0, []
    for target, load in tasks:
        t = time.perf_counter()
        r = solve_pose(robot, target, load)
        cold.append(time.perf_counter() - t)
        solved += r.ok
        iters.append(r.solver.iterations)
        t = time.perf_counter()
        with_search, pose_solve.search = pose_solve.search, lambda *a, **k: ([], [], 0)
        try:
            loc = solve_pose(robot, target, load)
        finally:
            pose_solve.search = with_search
        local.append(time.perf_counter() - t)
        if r.ok and loc.ok:
            lower.append((loc.min_pressure_kPa - r.min_pressure_kPa) / loc.min_pressure_kPa)
        # warm start: the answer nudged by a small target step, as a controller would re-solve
        guess = np.append(kin.assemble_joints(r.motor_angles_rad, r.spring_angles_rad),
                          r.pressure_kPa)
        t = time.perf_counter()
        solve_pose(robot, np.asarray(target) + 0.002, load, initial_guess=guess)
        warm.append(time.perf_counter() - t)
    med_c, med_w = statistics.median(cold), statistics.median(warm)
    print(f"pose NLP, {args.targets} random targets and loads; build {build * 1e3:.0f} ms (once)")
    print(f"solved and verified: {solved}/{len(tasks)}; IPOPT iterations median"
          f" {statistics.median(iters):.0f}")
    print(f"cold (all branches + rigid comparison): median {med_c * 1e3:.1f} ms,"
          f" p90 {np.percentile(cold, 90) * 1e3:.1f} ms")
    med_l = statistics.median(local)
    print(f"local solve (IPOPT per rigid branch, no search): median {med_l * 1e3:.1f} ms;"
          f" global / local: {med_c / med_l:.2f}x")
    better = [d for d in lower if d > 1e-3]
    print(f"global answer needs >0.1 % less pressure than the local one in {len(better)} of"
          f" {len(lower)} tasks (largest {max(lower, default=0) * 100:.1f} %)")
    print(f"warm-started (the guess's branch only): median {med_w * 1e3:.1f} ms")
    print(f"ratio cold / warm: {med_c / med_w:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
