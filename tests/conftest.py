import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"


@pytest.fixture
def robot():
    from inflarm_opt.model.robot import prototype

    return prototype()


@pytest.fixture
def rng():
    return np.random.default_rng(20210311)
