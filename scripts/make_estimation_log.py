"""Entry point: writes a SYNTHETIC motor log for ``inflarm estimate``
(the generator is :mod:`inflarm_opt.estimation.synthetic`).

    python scripts/make_estimation_log.py [OUT_DIR]      (default: problems/)
"""

import sys
from pathlib import Path

from inflarm_opt.estimation.synthetic import main

if __name__ == "__main__":
    sys.exit(main(default_out=Path(__file__).resolve().parents[1] / "problems"))
