"""Benchmark the trajectory NLP: build time apart, solve time against the sample count.

    python scripts/bench_trajectory.py [--samples 50 200 1000] [--repeats 7] [--exact-hessian]

The path is the one of problems/paper_trajectory.yaml (a 1.06 m line under the article's load
[0, 10, -15] N), sampled N times. For each N it reports

- build: building the NLP (CasADi graph and IPOPT interface, once per sample count; cached);
- nlp solve: the IPOPT call alone from the solver layer's initial guess, median (and best)
  of repeats;
- guess, verify: the rest of ``solve_trajectory`` (pose NLP at sample 0 and the vectorized
  predictor; numpy re-check of every sample with ``verify_pose``), medians;
- end to end: ``solve_trajectory(..., method="nlp")`` with the NLP already built, median;
  newton e2e: the default ``method="auto"`` (every sample by the compiled Newton steps).

and the growth ratios of the solve time between consecutive sizes against the ratio of sample
counts (1.0 per unit of that ratio is linear). ``--exact-hessian`` adds the same measurements
with CasADi's exact Lagrangian Hessian instead of the reduced one (see nlp/trajectory.py).
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

import numpy as np

from inflarm_opt.model.robot import prototype
from inflarm_opt.trajectory import problem as nlp_mod
from inflarm_opt.trajectory.solve import path_guess, solve_trajectory

START_M, END_M = [0.9, -0.3, 0.3], [0.5, 0.6, 0.7]
LOAD_N = np.array([0.0, 10.0, -15.0])


def _timed(fn, repeats):
    """(median s, best s, last output) of ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), out


def bench(n: int, repeats: int, exact: bool) -> dict:
    robot = prototype()
    targets = np.linspace(START_M, END_M, n)
    loads = np.tile(LOAD_N, (n, 1))
    t0 = time.perf_counter()
    nlp = nlp_mod.build_trajectory_nlp(robot, n, exact_hessian=exact)
    build_s = time.perf_counter() - t0
    path_guess(robot, targets, loads)  # warm the pose NLP and the mapped functions
    guess_s, _, (x0, _) = _timed(lambda: path_guess(robot, targets, loads), repeats)
    bounds = nlp.bounds(robot)
    solve_s, best_s, (x, stats, _) = _timed(
        lambda: nlp.solve(x0, robot, targets, loads, 1.0, bounds), repeats)
    row = {"N": n, "hessian": "exact" if exact else "reduced", "build_s": build_s,
           "guess_s": guess_s, "solve_s": solve_s, "best_s": best_s, "iterations": stats["iter_count"],
           "status": stats["return_status"], "p_kPa": float(x[-1]), "verify_s": float("nan"),
           "total_s": float("nan")}
    row["newton_s"] = float("nan")
    if not exact:
        total_s, _, r = _timed(lambda: solve_trajectory(robot, targets, LOAD_N, method="nlp"),
                               repeats)
        row.update(total_s=total_s, verify_s=r.timing_s["verify"], status=r.status)
        solve_trajectory(robot, targets, LOAD_N)  # the compiled Newton path, built
        row["newton_s"], _, _ = _timed(lambda: solve_trajectory(robot, targets, LOAD_N), repeats)
    return row


def print_table(rows) -> None:
    head = (f"{'N':>6} {'hessian':>8} {'build s':>8} {'nlp solve ms':>13} {'best ms':>8}"
            f" {'iter':>5}"
            f" {'ms/sample':>10} {'guess ms':>9} {'verify ms':>10} {'end-to-end ms':>14}"
            f" {'newton e2e ms':>14}  status, p")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['N']:>6} {r['hessian']:>8} {r['build_s']:8.2f} {r['solve_s'] * 1e3:13.1f}"
              f" {r['best_s'] * 1e3:8.1f}"
              f" {r['iterations']:>5} {r['solve_s'] * 1e3 / r['N']:10.3f}"
              f" {r['guess_s'] * 1e3:9.1f} {r['verify_s'] * 1e3:10.1f}"
              f" {r['total_s'] * 1e3:14.1f} {r['newton_s'] * 1e3:14.1f}  {r['status']},"
              f" {r['p_kPa']:.6f} kPa")


def print_growth(rows) -> None:
    for kind in sorted({r["hessian"] for r in rows}):
        rs = [r for r in rows if r["hessian"] == kind]
        for a, b in itertools.pairwise(rs):
            ratio = b["solve_s"] / a["solve_s"]
            size = b["N"] / a["N"]
            print(f"{kind}: N {a['N']} -> {b['N']} (x{size:g}): nlp solve time x{ratio:.2f}"
                  f" ({ratio / size:.2f} of linear)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[50, 200, 1000])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--exact-hessian", action="store_true",
                    help="also run CasADi's exact Lagrangian Hessian")
    args = ap.parse_args(argv)
    rows = [bench(n, args.repeats, False) for n in args.samples]
    if args.exact_hessian:
        rows += [bench(n, args.repeats, True) for n in args.samples]
    print_table(rows)
    print()
    print_growth(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
