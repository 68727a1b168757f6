"""Readings per second of the batch estimation on a 10,000-reading log, one core.

    python scripts/bench_estimation.py [N_READINGS]

Random observable poses (elbow bent 0.4-2.4 rad) and loads of 2-12 N; the motor torques come
from the forward equilibrium (forward.problem.equilibrium + statics.motor_load_torques), without
noise, so the estimates can also be checked against the truth. Printed (best of REPEATS runs,
build time apart):

* Newton only: the guess and the compiled Newton steps, batched (problem.solve).
* estimate_log, verify="numpy" (the default): everything a reading reports (EE positions,
  moments, condition number, statuses) and the residuals re-evaluated by statics.py in numpy,
  batched over the readings.
* estimate_log, verify="casadi": the same, residuals from the shared CasADi model functions.
* estimate() called once per reading (a Python loop), for the ratio.

The issue's target is 20,000 readings per second on one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core: no threaded BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys
import time

import numpy as np

from inflarm_opt.estimation import problem as nlp
from inflarm_opt.estimation.solve import SOLVED, estimate, estimate_log
from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import statics
from inflarm_opt.model.robot import prototype

SEED = 4
REPEATS = 3
LOOP_READINGS = 300
TARGET_PER_S = 20_000


def readings(robot, n, rng):
    qm = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.8, 1.2, n),
                          rng.choice([-1, 1], n) * rng.uniform(0.4, 2.4, n)])
    f = rng.normal(size=(n, 3))
    f *= (rng.uniform(2.0, 12.0, n) / np.linalg.norm(f, axis=1))[:, None]
    tau = np.empty((n, 3))
    for i in range(n):
        _, q, _ = equilibrium(robot, qm[i], f[i])
        tau[i] = statics.motor_load_torques(robot, q, f[i])
    return qm, f, tau


def best(fn, repeats=REPEATS):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 10_000
    robot = prototype()
    print(f"generating {n} readings (forward equilibrium per reading) ...", flush=True)
    qm, f, tau = readings(robot, n, np.random.default_rng(SEED))
    t0 = time.perf_counter()
    problem = nlp.build_estimation(robot)
    build = time.perf_counter() - t0
    par = problem.parameters(robot, qm, tau)
    problem.solve(par[:, :1])  # first call outside the timing
    times = np.arange(n) * 0.01
    t_newton, X = best(lambda: problem.solve(par))
    runs = {}
    for verify in ("numpy", "casadi"):
        runs[verify] = best(lambda v=verify: estimate_log(
            robot, times, qm, tau, 50.0, progress=False, verify=v, true_load_N=f))
    runs["local"] = best(lambda: estimate_log(robot, times, qm, tau, 50.0, progress=False,
                                              true_load_N=f, ambiguity_seeds=0))
    m = min(LOOP_READINGS, n)
    t_loop, _ = best(lambda: [estimate(robot, qm[i], tau[i], 50.0) for i in range(m)], 1)

    log = runs["numpy"][1]
    e = log.estimates
    ok = e.status == SOLVED
    print(f"build (once per robot shape): {build * 1e3:.1f} ms")
    print(f"readings: {n}; solved {ok.sum()}, counts {e.counts()}")
    first = np.all(np.abs(X[:3].T - f) < 1e-6, axis=1)
    print(f"max load error on solved readings: {np.max(np.abs(e.load_N[ok] - f[ok])):.2e} N;"
          f" Newton alone (first pass, no restarts) right on {first.sum()} of {n}")
    rows = [(f"Newton only (guess + Newton steps, {problem.path})", t_newton, n),
            ("estimate_log, verify='numpy' (default)", runs["numpy"][0], n),
            ("estimate_log, verify='casadi'", runs["casadi"][0], n),
            ("estimate_log, no ambiguity search (local)", runs["local"][0], n),
            (f"estimate() per reading, Python loop ({m})", t_loop, m)]
    print(f"{'':44s} {'time [s]':>9s} {'readings/s':>11s} {'vs target':>9s}")
    for name, t, k in rows:
        rate = k / t
        print(f"{name:44s} {t:9.3f} {rate:11,.0f} {rate / TARGET_PER_S:8.2f}x")
    print(f"ambiguity search: {runs['numpy'][0] / runs['local'][0]:.1f}x the local solve's time;"
          f" {int(np.sum(e.status == 'ambiguous'))} ambiguous readings named")
    print(f"estimate_log (default) vs one estimate() call per reading: "
          f"{(n / runs['numpy'][0]) / (m / t_loop):.0f}x the readings per second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
