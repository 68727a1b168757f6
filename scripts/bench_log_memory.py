"""Peak memory of ``inflarm estimate`` on a long motor log, with ``--csv``.

The log is the shipped 3000-reading log (problems/estimate_log.csv) repeated, 30 s later each
time, to N rows (default 1,000,000; the issue's case is 5,000,000). The estimate runs in a
child process (the local solve: ``ambiguity_seeds: 0``); its peak resident set size comes from
``getrusage(RUSAGE_CHILDREN)``.

    python scripts/bench_log_memory.py [--rows 5000000] [--keep DIR]
"""

from __future__ import annotations

import argparse
import resource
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--keep", help="folder to keep the log and the output in")
    args = ap.parse_args(argv)
    folder = Path(args.keep or tempfile.mkdtemp())
    size = write_log(folder / "log.csv", args.rows)
    (folder / "task.yaml").write_text("task:\n  kind: estimate\n  log_csv: log.csv\n"
                                      "  pressure_kPa: 50\n  ambiguity_seeds: 0\n")
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "estimate",
                          str(folder / "task.yaml"), "--no-progress", "--csv",
                          str(folder / "out.csv")], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"log: {args.rows:,} rows, {size / 1e6:.0f} MB; exit {run.returncode}:"
          f" {run.stdout.splitlines()[0] if run.stdout else run.stderr.strip()}")
    print(f"peak RSS with --csv: {peak_mb:,.0f} MB ({peak_mb * 1e6 / args.rows:.0f} bytes per"
          f" row); wall {wall:.1f} s; output {(folder / 'out.csv').stat().st_size / 1e6:.0f} MB")
    return run.returncode


if __name__ == "__main__":
    raise SystemExit(main())
