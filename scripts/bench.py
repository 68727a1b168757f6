"""Benchmark: one NLP solve against the article's iterative algorithms, at equal accuracy.

Three parts, each timed on this machine and reported as baseline time / NLP time:

1. a single pose (problems/paper_pose.yaml): the pose NLP cold (all rigid-IK branches) and
   warm-started (one IPOPT solve from a neighbouring target's answer, plus its numpy
   verification) against the CLIK run until the EE is within 1e-6 m of the target;
2. a 200-sample trajectory (problems/paper_trajectory.yaml's line, resampled): one trajectory
   NLP against the CLIK along the path, holding on each sample until it is within 1e-6 m;
3. 10,000 estimation readings (random poses and loads, torques from the Newton equilibrium):
   the batch estimation, with and without the ambiguity search, against the article's fixed
   point, reading by reading; the shipped 3,000-reading log and 100,000 synthetic readings end
   to end, as readings/s against the fixed point's rate in the same run;
4. the exported C (``inflarm export``, its own test program on the golden data): readings/s
   and warm poses/s against the Python side and the fixed point.

Solver builds are done before timing (they are cached per robot shape and reused). The
baseline evaluates the model in numpy (its default) and, to be fair to it, also through the
same expressions compiled by CasADi (``backend="casadi"``): the ratios are given for both.
Accuracy columns show that the NLP's answers are at least as accurate as the baseline's.
Writes scripts/bench_results.md. Parts whose NLP side is missing print "not available".

    python scripts/bench.py [--quick] [--out PATH]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# compiled functions are built before anything is timed (the cache keeps them for next time)
os.environ.setdefault("INFLARM_COMPILE", "wait")

from inflarm_opt import baseline as bl
from inflarm_opt.compare.solve import wrap_angle
from inflarm_opt.core.tasks import load_task
from inflarm_opt.estimation.solve import AMBIGUITY_SEEDS
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics

PROBLEMS = ROOT / "problems"
TOLERANCE_M = 1e-6
BACKENDS = ("numpy", "casadi")
ROWS = []  # (part, NLP, NLP s, baseline, baseline s, NLP accuracy, baseline accuracy)


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import casadi

    return {"CPU": cpu, "cores": os.cpu_count(), "Python": platform.python_version(),
            "casadi": casadi.__version__, "numpy": np.__version__,
            "OS": f"{platform.system()} {platform.release()}"}


#: A timing runs at least this long (more calls of a sub-millisecond solve than ``repeat``):
#: a warm pose's medians of ten calls ranged 0.56-0.74 ms over the eight brackets of one run.
MIN_TIMING_S = 0.25


def timed(fn, repeat):
    """(median wall time s, last result) over ``repeat`` calls, and more while the calls so far
    took less than :data:`MIN_TIMING_S` in all."""
    times, out = [], None
    while len(times) < repeat or sum(times) < MIN_TIMING_S:
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def bracketed(nlp_runs, baseline, repeat):
    """Time the NLP variants right before and right after one baseline run, so that both
    sides see the same load on a shared machine.

    ``nlp_runs``: {name: callable}. Returns ({name: mean of the two medians}, baseline s,
    baseline result).
    """
    before = {k: timed(fn, repeat)[0] for k, fn in nlp_runs.items()}
    t0 = time.perf_counter()
    out = baseline()
    t_base = time.perf_counter() - t0
    after = {k: timed(fn, repeat)[0] for k, fn in nlp_runs.items()}
    return {k: 0.5 * (before[k] + after[k]) for k in nlp_runs}, t_base, out


def add(part, nlp, t_nlp, base, t_base, acc_nlp, acc_base):
    ROWS.append((part, nlp, t_nlp, base, t_base, acc_nlp, acc_base))
    print(f"  {base:<40} {t_base * 1e3:10.1f} ms   vs {nlp:<27} {t_nlp * 1e3:9.2f} ms"
          f"   ratio {t_base / t_nlp:8.1f}   (accuracy: baseline {acc_base}, NLP {acc_nlp})")


#: The baseline at its best, found by hand on these tasks: position-only form, K dt = 2 (its
#: loop eigenvalues are ~0.5, so each step removes most of the error, like a Newton step),
#: the reference jumping to each target in one step, the inner fixed point to 1e-10 rad.
TUNED = {"gain_per_s": 200.0, "jump": True, "tolerance_rad": 1e-10}


def clik_options(mode, backend, tuned=False):
    fp = bl.FixedPointOptions(backend=backend,
                              tolerance_rad=TUNED["tolerance_rad"] if tuned else 1e-12)
    o = bl.CLIKOptions(mode=mode, position_tolerance_m=TOLERANCE_M, fixed_point=fp)
    if tuned:
        o = dataclasses.replace(o, gain_per_s=TUNED["gain_per_s"], approach_time_s=o.dt_s,
                                sample_time_s=o.dt_s)
    return o


def clik_variants():
    """(label, options): the defaults of both forms in both backends, then the tuned one."""
    out = [(f"CLIK {m} ({b})", clik_options(m, b)) for m in bl.MODES for b in BACKENDS]
    out += [(f"CLIK position ({b}, tuned)", clik_options("position", b, True))
            for b in BACKENDS]
    return out


# ------------------------------------------------------------------------ 1. single pose


def _warm_solve(robot, target, load, x0):
    from inflarm_opt.core.verify import verify_pose
    from inflarm_opt.pose.problem import build_pose_nlp

    nlp = build_pose_nlp(robot)
    x, stats, _ = nlp.solve_pose(x0, robot, target, load, 1.0, nlp.pose_bounds(robot))
    return x, stats, verify_pose(robot, x[:7], x[7], target, load)


def bench_pose(quick):
    from inflarm_opt.pose.solve import solve_pose

    print("1. single pose (problems/paper_pose.yaml)")
    task = load_task(PROBLEMS / "paper_pose.yaml")
    robot, s = task.robot, task.spec
    target, load = np.asarray(s.target_m), np.asarray(s.load_N)
    solve_pose(robot, target, load)  # build
    r = solve_pose(robot, target, load)
    assert r.ok, r.message
    near = solve_pose(robot, target + [0.01, 0.0, 0.0], load)
    x0 = np.append(kin.assemble_joints(near.motor_angles_rad, near.spring_angles_rad),
                   near.pressure_kPa)
    x, _, ver = _warm_solve(robot, target, load, x0)
    assert ver.ok and np.max(np.abs(wrap_angle(x[[0, 1, 4]] - r.motor_angles_rad))) < 1e-9
    qm = bl.rigid_start(robot, target, r.motor_angles_rad)
    x_seed = np.append(kin.assemble_joints(qm, bl.spring_fixed_point(
        robot, qm, load, bl.FixedPointOptions(max_iterations=1)).spring_angles_rad),
        robot.pressure_range_kPa[0])
    x, _, ver = _warm_solve(robot, target, load, x_seed)
    assert ver.ok and np.max(np.abs(wrap_angle(x[[0, 1, 4]] - r.motor_angles_rad))) < 1e-9
    q_near = x0[:7]
    warm = solve_pose(robot, target, load, initial_guess=q_near)
    assert warm.ok and warm.solver.name.startswith("newton")
    assert np.max(np.abs(wrap_angle(warm.motor_angles_rad - r.motor_angles_rad))) < 1e-9
    fast = f"compiled Newton ({warm.solver.name.split('(')[1].rstrip(')')})"
    nlps = {f"pose, warm, {fast}, end to end": lambda: solve_pose(robot, target, load,
                                                                  initial_guess=q_near),
            f"pose, cold, global search, {fast}": lambda: solve_pose(robot, target, load),
            "pose, cold, global search + IPOPT": lambda: solve_pose(robot, target, load,
                                                                    method="nlp"),
            "pose NLP, 1 branch, rigid seed": lambda: _warm_solve(robot, target, load, x_seed),
            "pose NLP, warm-started": lambda: _warm_solve(robot, target, load, x0)}
    acc = f"{r.verification.position_error_m:.0e} m"
    for label, opts in clik_variants():
        t_nlps, t, c = bracketed(nlps, lambda o=opts: bl.clik_pose(
            robot, target, load, o, near_rad=r.motor_angles_rad), 3 if quick else 10)
        base = f"{label}: {c.status}, {c.steps} steps"
        if not c.ok:
            print(f"  {base}: {c.message}")
            continue
        acc_b = f"{c.position_error_m[0]:.0e} m"
        for name, t_nlp in t_nlps.items():
            add("single pose", name, t_nlp, base, t, acc, acc_b)


# -------------------------------------------------------------------------- 2. trajectory


def bench_trajectory(quick):
    print("2. trajectory, 200 samples (problems/paper_trajectory.yaml's line)")
    try:
        from inflarm_opt.trajectory.solve import solve_trajectory
        from inflarm_opt.trajectory.task import resample_polyline
    except ImportError as e:
        print(f"  not available ({e})")
        return
    task = load_task(PROBLEMS / "paper_trajectory.yaml")
    robot, s = task.robot, task.spec
    n = 40 if quick else 200
    targets = resample_polyline(s.waypoints_m, n)
    load = s.loads_N[0]
    solve_trajectory(robot, targets, load)  # build for this sample count
    r = solve_trajectory(robot, targets, load)
    assert r.ok, r.message
    acc = f"{r.verification.worst('position_error_m'):.0e} m"
    split = ", ".join(f"{'solve' if k == 'nlp' else k} {r.timing_s[k] * 1e3:.0f} ms"
                      for k in ("guess", "nlp", "verify") if k in r.timing_s)
    path = r.solver.name
    name = f"trajectory, {path}, end to end" + (f" ({split})" if split else "")
    for label, opts in clik_variants():
        if quick and opts.mode == "6d" and opts.fixed_point.backend == "numpy":
            continue
        t_nlp, t, c = bracketed({name: lambda: solve_trajectory(robot, targets, load)},
                                lambda o=opts: bl.clik_path(robot, targets, load, o,
                                                            near_rad=r.motor_angles_rad[0]),
                                3)
        t_nlp = t_nlp[name]
        base = f"{label}: {c.status}, {c.steps} steps"
        if not c.ok:
            print(f"  {base}: {c.message}")
            continue
        gap = np.max(np.abs(wrap_angle(c.motor_angles_rad - r.motor_angles_rad)))
        add(f"trajectory, {n} samples", name, t_nlp, base, t, acc,
            f"{np.max(c.position_error_m):.0e} m, {gap:.0e} rad from NLP")


# -------------------------------------------------------------------------- 3. estimation


def readings(robot, n, seed=20210311):  # noqa: D103
    """n random readings: motor angles, load torques from the Newton equilibrium, true loads."""
    from inflarm_opt.forward.problem import equilibrium

    rng = np.random.default_rng(seed)
    qm = rng.uniform([-np.pi, 0.3, -2.2], [np.pi, 1.3, -0.4], (n, 3))
    loads = rng.uniform(-15, 15, (n, 3))
    tau = np.empty((n, 3))
    for i in range(n):
        _, q, ok = equilibrium(robot, qm[i], loads[i])
        assert ok
        tau[i] = statics.motor_load_torques(robot, q, loads[i])
    return qm, tau, loads


def bench_estimation(quick):
    n = 1000 if quick else 10_000
    print(f"3. estimation, {n} readings (random poses and loads)")
    try:
        from inflarm_opt.estimation.solve import estimate_batch
    except ImportError as e:
        print(f"  not available ({e})")
        return
    task = load_task(PROBLEMS / "paper_pose.yaml")
    robot = task.robot
    qm, tau, truth = readings(robot, n)
    p = 60.0
    estimate_batch(robot, qm[:10], tau[:10], p)  # build
    accs, nlps = {}, {}
    for seeds in (AMBIGUITY_SEEDS, 0):
        for verify in ("numpy", "casadi"):
            b, _ = estimate_batch(robot, qm, tau, p, verify=verify, ambiguity_seeds=seeds)
            err = np.max(np.linalg.norm(b.load_N - truth, axis=1)[b.answered])
            search = f"ambiguity search ({seeds} starts)" if seeds else "no ambiguity search"
            key = f"batch Newton, {search}, verify {verify}"
            accs[key] = f"{err:.0e} N ({int(b.answered.sum())}/{n} answered)"
            nlps[key] = lambda v=verify, s=seeds: estimate_batch(robot, qm, tau, p, verify=v,
                                                                 ambiguity_seeds=s)
    for backend in BACKENDS:
        opts = bl.FixedPointOptions(backend=backend)
        t_nlps, t, runs = bracketed(nlps, lambda o=opts: [
            bl.estimate_fixed_point(robot, a, b, o) for a, b in zip(qm, tau)], 1 if quick else 3)
        ok = np.array([r.ok for r in runs])
        f = np.array([r.load_N for r in runs])
        err = np.max(np.linalg.norm(f - truth, axis=1)[ok])
        base = f"fixed point ({backend})"
        for key, t_nlp in t_nlps.items():
            add(f"estimation, {n} readings", f"{key} ({n / t_nlp:,.0f} readings/s)", t_nlp,
                base, t, accs[key], f"{err:.0e} N ({int(ok.sum())}/{n} converged)")
    bench_estimation_logs(quick, robot)


#: Readings of the baseline timed for the rate rows (the fixed point at ~2 ms a reading).
BASELINE_READINGS = 2000


def _baseline_rate(robot, qm, tau):
    """Fixed point (casadi backend, its faster) readings/s on the first readings, and the
    count."""
    m = min(BASELINE_READINGS, len(qm))
    opts = bl.FixedPointOptions(backend="casadi")
    t0 = time.perf_counter()
    for a, b in zip(qm[:m], tau[:m]):
        bl.estimate_fixed_point(robot, a, b, opts)
    return m / (time.perf_counter() - t0), m


def bench_estimation_logs(quick, robot):
    """The shipped 3,000-reading log and 100,000 synthetic readings, end to end with the
    checks, as readings/s against the fixed point's rate in the same run."""
    from inflarm_opt.estimation.solve import NoiseModel, estimate_batch, estimate_log

    log = load_task(PROBLEMS / "paper_estimate_log.yaml")
    s = log.spec
    times, qm, tau = s.times_s, s.motor_angles_rad, s.motor_torques_Nm
    noise = NoiseModel(s.torque_sigma_Nm, s.angle_sigma_rad) if s.torque_sigma_Nm else None
    for seeds in (AMBIGUITY_SEEDS, 0):
        label = f"ambiguity search ({seeds} starts)" if seeds else "no ambiguity search"
        run = lambda k=seeds: estimate_log(log.robot, times, qm, tau, s.pressure_kPa,  # noqa: E731
                                           progress=False, noise=noise, ambiguity_seeds=k)
        run()
        t, r = timed(run, 1 if quick else 3)
        rate_b, m = _baseline_rate(log.robot, qm, tau)
        rate = len(qm) / t
        add(f"estimation, shipped log ({len(qm)} readings)", f"estimate_log, {label}"
            f" ({rate:,.0f} readings/s)", 1 / rate, f"fixed point (casadi), first {m}"
            f" readings ({rate_b:,.0f} readings/s)", 1 / rate_b,
            f"{int(r.estimates.answered.sum())}/{len(qm)} answered", "per reading")
    n = 10_000 if quick else 100_000
    qm, tau, truth = readings(robot, n, seed=7)
    for seeds in (AMBIGUITY_SEEDS, 0):
        label = f"ambiguity search ({seeds} starts)" if seeds else "no ambiguity search"
        t, (b, _) = timed(lambda k=seeds: estimate_batch(robot, qm, tau, 60.0,
                                                         ambiguity_seeds=k), 1)
        rate_b, m = _baseline_rate(robot, qm, tau)
        err = np.max(np.linalg.norm(b.load_N - truth, axis=1)[b.answered])
        rate = n / t
        add(f"estimation, {n:,} synthetic readings", f"batch Newton, {label}"
            f" ({rate:,.0f} readings/s)", 1 / rate, f"fixed point (casadi), first {m}"
            f" readings ({rate_b:,.0f} readings/s)", 1 / rate_b,
            f"{err:.0e} N ({int(b.answered.sum())}/{n} answered)", "per reading")


# --------------------------------------------------------------------- 4. the exported C


def bench_export(quick):
    """The exported C (inflarm export): built with the system compiler, its own test program
    on the golden data; its readings/s and warm poses/s against the Python batch (no
    ambiguity search: the C has none) and the fixed point, in the same run."""
    import re
    import shutil
    import subprocess
    import tempfile

    from inflarm_opt.estimation.solve import estimate_batch
    from inflarm_opt.export.generate import export

    print("4. the exported C (inflarm export, make test)")
    if shutil.which(os.environ.get("CC", "cc")) is None or shutil.which("make") is None:
        print("  not available (no C compiler or make)")
        return
    robot = load_task(PROBLEMS / "paper_pose.yaml").robot
    with tempfile.TemporaryDirectory() as d:
        export(robot, d)
        out = subprocess.run(["make", "-s", "-C", d, "test"], capture_output=True, text=True)
    if out.returncode != 0:
        print(f"  make test failed: {out.stdout[-300:]} {out.stderr[-300:]}")
        return
    rate_c = float(re.search(r"speed: (\d+) readings/s", out.stdout).group(1))
    poses_c = float(re.search(r"speed: (\d+) warm poses/s", out.stdout).group(1))
    diff = re.findall(r"largest difference ([0-9.e+-]+)", out.stdout)
    n = 2000 if quick else 20_000
    qm, tau, _ = readings(robot, n, seed=11)
    estimate_batch(robot, qm[:10], tau[:10], 60.0)
    t, _ = timed(lambda: estimate_batch(robot, qm, tau, 60.0, ambiguity_seeds=0), 3)
    rate_b, m = _baseline_rate(robot, qm, tau)
    acc = f"agrees with Python to {max(float(x) for x in diff):.0e}"
    add("exported C, estimation", f"inflarm_estimate, one core ({rate_c:,.0f} readings/s)",
        1 / rate_c, f"Python batch Newton, no ambiguity search ({n / t:,.0f} readings/s)", t / n,
        acc, "the Python side")
    add("exported C, estimation", f"inflarm_estimate, one core ({rate_c:,.0f} readings/s)",
        1 / rate_c, f"fixed point (casadi), first {m} readings ({rate_b:,.0f} readings/s)",
        1 / rate_b, acc, "per reading")
    from inflarm_opt.pose.solve import solve_pose

    task = load_task(PROBLEMS / "paper_pose.yaml")
    target, load = np.asarray(task.spec.target_m), np.asarray(task.spec.load_N)
    r = solve_pose(robot, target, load)
    q = kin.assemble_joints(r.motor_angles_rad, r.spring_angles_rad)
    t_py, _ = timed(lambda: solve_pose(robot, target + [0.01, 0, 0], load, initial_guess=q), 50)
    add("exported C, pose", f"inflarm_pose, warm, one core ({poses_c:,.0f} poses/s)",
        1 / poses_c, "Python solve_pose, warm, end to end", t_py, acc, "verified")


# ------------------------------------------------------------------------------ report


HEADNOTE = ("Made by `python scripts/bench.py`: NLP times are medians"
            f" (of {MIN_TIMING_S:g} s of calls at least) taken just before and just after each baseline run (the machine is shared),"
            " solver builds excluded;"
            " CLIK to 1e-6 m, fixed point to 1e-12 rad; numpy / casadi: how the baseline"
            " evaluates the same model (numpy functions, or the same expressions compiled by"
            " CasADi); tuned: position-only CLIK with K = 200/s (K dt = 2), the reference"
            " jumping to each target in one step, inner fixed point to 1e-10 rad.")
TABLE_HEAD = ("| part | NLP | NLP time | baseline | baseline time | ratio (baseline / NLP) |"
              " NLP accuracy | baseline accuracy |")


def markdown(info) -> str:
    lines = ["# Benchmark: NLP against the article's iterative baseline", "", HEADNOTE, "",
             "Machine: " + ", ".join(f"{k} {v}" for k, v in info.items()), "", TABLE_HEAD,
             "|---|---|---:|---|---:|---:|---|---|"]
    for part, nlp, tn, base, tb, an, ab in ROWS:
        lines.append(f"| {part} | {nlp} | {_ms(tn)} | {base} | {_ms(tb)} | **{tb / tn:.1f}x**"
                     f" | {an} | {ab} |")
    return "\n".join(lines) + "\n"


def _ms(t) -> str:
    if t < 1e-3:
        return f"{t * 1e6:.1f} us"
    return f"{t * 1e3:.1f} ms" if t < 10 else f"{t:.1f} s"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a smoke test)")
    ap.add_argument("--out", default=str(Path(__file__).with_name("bench_results.md")))
    args = ap.parse_args(argv)
    info = machine()
    print("machine:", ", ".join(f"{k} {v}" for k, v in info.items()))
    for part in (bench_pose, bench_trajectory, bench_estimation, bench_export):
        part(args.quick)
    text = markdown(info)
    from inflarm_opt.core import io

    io.write_text(args.out, text)
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
