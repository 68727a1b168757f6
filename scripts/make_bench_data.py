"""Entry point: writes a SYNTHETIC bench data set for ``inflarm characterize``
(the generator is :mod:`inflarm_opt.characterization.synthetic`).

    python scripts/make_bench_data.py [OUT_DIR]      (default: problems/)
"""

import sys
from pathlib import Path

from inflarm_opt.characterization.synthetic import main

if __name__ == "__main__":
    sys.exit(main(default_out=Path(__file__).resolve().parents[1] / "problems"))
