"""Benchmark: capability maps, points per second on 1 and 2 local workers.

    python scripts/bench_map.py [--pressure-points N] [--payload-points N]

The minimum-pressure map is a square grid at z = 0.5 m under the article's load, the payload
map a vertical plane y = 0 at 60 kPa; each is timed on 1 and on 2 workers (the speed-up is the
ratio, in the same run). The issue's full sizes are 100,000 and 10,000 points (--pressure-points
100000 --payload-points 10000); the defaults are smaller so the run takes minutes.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("INFLARM_COMPILE", "wait")

import inflarm_opt as ia  # noqa: E402
from inflarm_opt.capability.solve import solve_map  # noqa: E402
from inflarm_opt.capability.task import MapTask  # noqa: E402


def grid_square(n):
    k = max(1, int(round(math.sqrt(n))))
    return ((-1.1, 1.1, k), (-1.1, 1.1, k), (0.5, 0.5, 1))


def grid_plane(n):
    k = max(1, int(round(math.sqrt(n))))
    return ((0.1, 1.1, k), (0.0, 0.0, 1), (-0.5, 0.9, k))


def run(spec, robot, workers):
    solve_map(robot, MapTask(spec.quantity, ((0.7, 0.7, 1), (0.4, 0.4, 1), (0.5, 0.5, 1)),
                             spec.load_N, spec.payload_direction, spec.pressure_kPa))  # build
    t0 = time.perf_counter()
    r = solve_map(robot, spec, workers=workers)
    return time.perf_counter() - t0, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pressure-points", type=int, default=2500)
    ap.add_argument("--payload-points", type=int, default=225)
    args = ap.parse_args(argv)
    robot = ia.Robot(motor_torque_limits_Nm=(40.0, 25.0, 12.0))
    specs = [("min_pressure", MapTask("min_pressure", grid_square(args.pressure_points),
                                      (0.0, 10.0, -15.0))),
             ("max_payload", MapTask("max_payload", grid_plane(args.payload_points),
                                     pressure_kPa=60.0))]
    print(f"machine: {os.cpu_count()} cores")
    print("| map | points | 1 worker | 2 workers | speed-up | points/s (2 workers) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, spec in specs:
        t1, r1 = run(spec, robot, 1)
        t2, r2 = run(spec, robot, 2)
        assert (r1.point_status == r2.point_status).all()
        n = r1.point_status.size
        print(f"| {name} | {n:,} | {t1:.1f} s | {t2:.1f} s | {t1 / t2:.2f}x | {n / t2:,.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
