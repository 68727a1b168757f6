"""``inflarm map TASK.yaml``: the minimum pressure or the maximum payload over a grid."""

from __future__ import annotations

import numpy as np

from ..core import io
from ..core.cli import (
    EXIT_FAILED,
    EXIT_OK,
    add_task_arguments,
    read_task,
    show,
    stdout_taken,
    write_outputs,
)
from .result import CSV_HEADER, MapResult
from .solve import check_workers, default_workers, solve_map, solve_sweep, sweep_summary


def register(sub):
    p = sub.add_parser("map", help="minimum pressure or maximum payload over a grid of targets",
                       description="Solve a map task: at every point of a grid, the pose job's"
                                   " minimum pressure under the load, or the payload job's"
                                   " maximum payload, on local processes.")
    add_task_arguments(p, ["map"])
    p.add_argument("--npz", metavar="PATH", help="write the grid and every per-point array")
    p.add_argument("--csv", metavar="PATH", help="write one row per grid point")
    p.add_argument("--plot", metavar="PATH.png", help="heat maps of the quantity on the slices")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the chunks on a Dask distributed cluster (tcp://host:8786;"
                        " pip install 'inflarm-opt[distributed]')")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def summary_text(r: MapResult) -> str:
    s = r.summary()
    counts = ", ".join(f"{n:,} {k}" for k, n in s["counts"].items())
    lines = [f"status: {r.status} ({r.message})", f"points: {counts}"]
    if "min_pressure_kPa" in s:
        lo, hi = s["min_pressure_kPa"]
        h = s["hardest_point"]
        lines.append(f"minimum pressure: {lo:.2f} to {hi:.2f} kPa; the most at"
                     f" {np.array2string(np.array(h['target_m']), precision=3)} m"
                     f" ({h['min_pressure_kPa']:.2f} kPa, {h['status']})")
    if "payload_N" in s:
        lo, hi = s["payload_N"]
        limits = ", ".join(f"{n} {k}" for k, n in s["active_limits"].items())
        lines.append(f"maximum payload: {lo:.3g} to {hi:.3g} N (limited by: {limits})")
    lines.append(f"time: {s['wall_s']:.1f} s, {s['points_per_s']:.0f} points/s on"
                 f" {s['workers']} worker(s)")
    return "\n".join(lines)


def run(args) -> int:
    if args.workers is not None:
        check_workers(args.workers, args.scheduler, key="--workers")
    task = read_task(args, ["map"], outputs=[("--npz", args.npz, False)])
    workers = args.workers or default_workers()
    if task.spec.sweep is not None:
        return _run_sweep(args, task, workers)
    r = solve_map(task.robot, task.spec, workers=workers, progress=not args.no_progress,
                  scheduler=args.scheduler)
    if not stdout_taken(args):
        show(summary_text(r))

    def npz():
        io.write_binary(args.npz, lambda f: np.savez(f, **r.npz_arrays()))

    def csv():
        io.write_csv(args.csv, CSV_HEADER, r.csv_rows())

    def plot():
        from .plot import plot_map
        io.save_figure(plot_map(r, task.robot), args.plot)

    writers = [w for w, on in ((npz, args.npz), (csv, args.csv), (plot, args.plot)) if on]
    write_outputs(args, r, r.ok, writers)
    return EXIT_OK if r.ok else EXIT_FAILED


def _run_sweep(args, task, workers) -> int:
    """A map per value of the task's sweep: a table, --json the summaries, --plot the headline
    numbers against the value (--npz and --csv hold one map: not with a sweep)."""
    from ..core.errors import TaskError

    for flag in ("npz", "csv"):
        if getattr(args, flag):
            raise TaskError("writes one map; with a sweep use --json (every value's summary)",
                            key=f"--{flag}")
    spec = task.spec
    runs = solve_sweep(task.robot, spec, workers=workers, progress=not args.no_progress,
                       scheduler=args.scheduler)
    out = sweep_summary(spec, runs)
    key = out["parameter"]
    lines = [f"sweep of {key} over {len(runs)} values ({spec.quantity} map of"
             f" {runs[0][1].point_status.size:,} points each):"]
    for row in out["values"]:
        c = row["counts"]
        head = (f"{row['min_pressure_kPa'][1]:.2f} kPa at the hardest point"
                if "min_pressure_kPa" in row else
                f"{row['payload_N'][0]:.3g} N at the weakest point" if "payload_N" in row
                else "no solved point")
        others = "" if spec.quantity == "max_payload" else \
            f", {c.get('pressure_exceeded', 0):,} pressure_exceeded"
        lines.append(f"  {key} = {row['value']:.6g}: {c.get('solved', 0):,} solved{others};"
                     f" {head}")
    if "first_value_holding_everywhere" in out:
        held, values = out["values_holding_everywhere"], [row["value"] for row in out["values"]]
        if not held:
            lines.append("no value holds the load at every reachable point")
        elif len(held) > 1 and held == values[len(values) - len(held):]:  # every value
            lines.append(f"the load is held at every reachable point from {key} ="  # from V
                         f" {held[0]:.6g} on")
        elif len(values) == 1:
            lines.append(f"the load is held at every reachable point at {key} = {held[0]:.6g}")
        else:  # one value, or not a tail of the sweep (listed downwards, or not monotone)
            lines.append(f"the load is held at every reachable point at {key} = "
                         + ", ".join(f"{v:.6g}" for v in held)
                         + f" ({len(held)} of {len(values)} values)")
    if "best_value_for_the_weakest_point" in out:
        v = out["best_value_for_the_weakest_point"]
        n, total = out["best_value_solved_points"], runs[0][1].point_status.size
        lines.append("no value gives a payload at any point" if v is None else
                     f"the weakest point holds the most at {key} = {v:.6g}"
                     + ("" if n == total else f", of the values that solve the most points"
                        f" ({n:,} of {total:,})"))
    if not stdout_taken(args):
        show("\n".join(lines))
    ok = any(r.ok for _, r in runs)

    def plot():
        import matplotlib.pyplot as plt

        vals = [row["value"] for row in out["values"]]
        fig, ax = plt.subplots(figsize=(6.4, 4))
        payload = spec.quantity == "max_payload"
        field, name = ("payload_N", "payload [N]") if payload else \
            ("min_pressure_kPa", "minimum pressure [kPa]")
        lo = [row[field][0] if field in row else np.nan for row in out["values"]]
        hi = [row[field][1] if field in row else np.nan for row in out["values"]]
        ax.plot(vals, lo if payload else hi, "o-", color="tab:blue",
                label="at the weakest point" if payload else "at the hardest point")
        ax.plot(vals, hi if payload else lo, "o--", color="tab:blue", alpha=0.5,
                label="at the strongest point" if payload else "at the easiest point")
        ax.set_xlabel(key)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        frac = [row["solved_fraction"] for row in out["values"]]
        ax2 = ax.twinx()
        ax2.plot(vals, frac, "s:", color="tab:grey", label="solved fraction of the grid")
        ax2.set_ylabel("solved fraction")
        ax2.set_ylim(0, 1.3)
        lines_, labels_ = ax.get_legend_handles_labels()
        more, more_labels = ax2.get_legend_handles_labels()
        ax.legend(lines_ + more, labels_ + more_labels, fontsize=8, loc="best")
        ax.set_title(f"{spec.quantity} map per {key} ({runs[0][1].point_status.size:,}"
                     " points each)", fontsize=10)
        fig.tight_layout()
        io.save_figure(fig, args.plot)

    result = {"status": "solved" if ok else str(runs[0][1].status), **out}
    if not ok:  # (the reason, for a failed run's note: the first value's points' statuses)
        counts = out["values"][0]["counts"]
        result["message"] = (f"no value of {key} gives an answer at any point; at {key} ="
                             f" {runs[0][0]:.6g}: " + ", ".join(f"{n:,} {st}" for st, n in
                                                               counts.items() if n))
    write_outputs(args, result, ok, [plot] if args.plot else [])
    return EXIT_OK if ok else EXIT_FAILED
