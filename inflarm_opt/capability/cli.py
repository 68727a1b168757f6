"""``inflarm map TASK.yaml``: the minimum pressure or the maximum payload over a grid."""

from __future__ import annotations

import numpy as np

from ..core import io
from ..core.cli import EXIT_FAILED, EXIT_OK, add_task_arguments, read_task, write_outputs
from .result import CSV_HEADER, MapResult
from .solve import default_workers, solve_map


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
    if args.workers is not None and args.workers < 1:
        from ..core.errors import TaskError

        raise TaskError(f"must be a whole number >= 1, got {args.workers}", key="--workers")
    task = read_task(args, ["map"])
    io.check_outputs([("--npz", args.npz, False)], [("the task file", args.task)])
    workers = args.workers or default_workers()
    r = solve_map(task.robot, task.spec, workers=workers, progress=not args.no_progress,
                  scheduler=args.scheduler)
    if args.json != "-":
        print(summary_text(r))

    def npz():
        with io.atomic_path(args.npz) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **r.npz_arrays())

    def csv():
        io.write_csv(args.csv, CSV_HEADER, r.csv_rows())

    def plot():
        from .plot import plot_map
        io.save_figure(plot_map(r, task.robot), args.plot)

    writers = [w for w, on in ((npz, args.npz), (csv, args.csv), (plot, args.plot)) if on]
    write_outputs(args, r, r.ok, writers)
    return EXIT_OK if r.ok else EXIT_FAILED
