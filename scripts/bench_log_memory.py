"""Peak memory of ``inflarm estimate`` on a long motor log, with ``--csv``.

The log is the shipped 3000-reading log (problems/estimate_log.csv) repeated, 30 s later each
time, to N rows (default 1,000,000; the issue's case is 5,000,000). Each estimate runs in its
own child process (the local solve: ``ambiguity_seeds: 0``), which reports its own peak
resident set size (``getrusage(RUSAGE_SELF)``, scripts/_rss_child.py).

    python scripts/bench_log_memory.py --rows 100000 1000000 5000000 [--outputs csv json plot]
        [--plot rss.png] [--keep DIR]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def write_log(path: Path, rows: int) -> int:
    lines = (ROOT / "problems" / "estimate_log.csv").read_text().splitlines()
    header = next(ln for ln in lines if ln.startswith("time_s"))
    data = [ln.split(",") for ln in lines if ln and ln[0].isdigit()]
    n = 0
    with open(path, "w") as f:
        f.write(header + "\n")
        rep = 0
        while n < rows:
            for cells in data:
                if n == rows:
                    break
                f.write(",".join([repr(float(cells[0]) + 30.0 * rep), *cells[1:]]) + "\n")
                n += 1
            rep += 1
    return path.stat().st_size


def run_one(folder: Path, rows: int, outputs: list[str]) -> dict:
    """Write an N-row log, estimate it in a child process; its peak RSS and wall time."""
    size = write_log(folder / "log.csv", rows)
    (folder / "task.yaml").write_text("task:\n  kind: estimate\n  log_csv: log.csv\n"
                                      "  pressure_kPa: 50\n  ambiguity_seeds: 0\n")
    argv = [sys.executable, str(Path(__file__).with_name("_rss_child.py")), "-m",
            "inflarm_opt", "estimate", str(folder / "task.yaml"), "--no-progress"]
    for opt in outputs:
        argv += [f"--{opt}", str(folder / f"out.{ 'png' if opt == 'plot' else opt}")]
    t0 = time.perf_counter()
    run = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode != 0:
        raise SystemExit(f"exit {run.returncode}: {run.stderr.strip()[-500:]}")
    peak_mb = float(run.stderr.strip().splitlines()[-1].split()[-1]) / 1024
    out = folder / "out.csv"
    return {"rows": rows, "log_MB": size / 1e6, "peak_MB": peak_mb, "wall_s": wall,
            "csv_MB": out.stat().st_size / 1e6 if out.exists() else 0.0,
            "status": run.stdout.splitlines()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[1_000_000],
                    help="log lengths to run (e.g. 100000 1000000 5000000)")
    ap.add_argument("--outputs", nargs="*", default=["csv"], choices=["csv", "json", "plot"],
                    help="outputs of each run (default: --csv)")
    ap.add_argument("--keep", help="folder to keep the last log and its outputs in")
    ap.add_argument("--plot", metavar="PNG", help="peak RSS against log length")
    args = ap.parse_args(argv)
    folder = Path(args.keep or tempfile.mkdtemp())
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    print(f"outputs: {', '.join('--' + o for o in args.outputs) or 'none'}")
    print(f"{'rows':>10} {'log MB':>8} {'peak RSS MB':>12} {'bytes/row':>10} {'wall s':>8}"
          f" {'CSV MB':>8}")
    for n in args.rows:
        r = run_one(folder, n, args.outputs)
        rows.append(r)
        print(f"{n:>10,} {r['log_MB']:>8.0f} {r['peak_MB']:>12,.0f}"
              f" {r['peak_MB'] * 1e6 / n:>10.0f} {r['wall_s']:>8.1f} {r['csv_MB']:>8.0f}",
              flush=True)
    print(f"last run: {rows[-1]['status']}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
        ax.plot([r["rows"] for r in rows], [r["peak_MB"] for r in rows], "o-",
                label="peak RSS (" + ", ".join("--" + o for o in args.outputs) + ")")
        ax.plot([r["rows"] for r in rows], [r["log_MB"] for r in rows], "s--", color="grey",
                label="log file size")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("readings in the log")
        ax.set_ylabel("MB")
        ax.set_title("inflarm estimate on a long log: memory stays bounded", fontsize=10)
        ax.legend(fontsize=8)
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
