"""Write a SYNTHETIC bench data set for ``inflarm characterize`` (fixed seed, reproducible).

    python scripts/make_bench_data.py [OUT_DIR]      (default: problems/)

It imitates the article's cantilever test (sections 3-4): at each pressure a UR5 pushes the
probe at h = 0.5 m from the clamp through displacements v_UR = 0, 1, 2 ... mm and a force
sensor reads F. The link's torque-angle law is known: tau = k theta below M_w(p); above M_w
the torque rises smoothly (same slope at M_w) and saturates at M_max:

    tau = M_max - (M_max - M_w) exp(-(k theta - M_w) / (M_max - M_w)).

The true k and M_max are the article's Table 3 values; at 60 kPa the sweep stops at
0.9 M_w(p), so that pressure has no saturation (Table 3: n/a). Gaussian noise is added to the
force (sensor) and to the displacement (robot repeatability). Writes bench_synthetic.csv (its
header comment says SYNTHETIC and lists the truth) and bench_synthetic.yaml (its set-up).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from inflarm_opt.characterization.fit import BenchSetup, to_angle_torque, to_displacement_force
from inflarm_opt.core import io

SEED = 20210317
SETUP = BenchSetup(probe_distance_m=0.5, hinge_offset_m=0.03, radius_m=0.055,
                   wall_thickness_m=0.0005)
#: pressure [kPa] -> (true k [Nm/rad], true M_max [Nm] or None, sweep end v_UR [m] or None)
#: None as sweep end: stop at 0.9 M_w (no point reaches wrinkling).
TRUTH = {
    10.0: (182.56, 4.99, 0.200),
    20.0: (187.30, 9.45, 0.200),
    30.0: (155.89, 14.99, 0.200),
    40.0: (174.42, 18.77, 0.200),
    50.0: (169.44, 21.76, 0.200),
    60.0: (166.66, None, None),
}
STEP_M = 1e-3
FORCE_NOISE_N = 0.05
DISPLACEMENT_NOISE_M = 0.03e-3


def true_torque(theta, k, M_w, M_max):
    """The synthetic link's torque [Nm] at angle theta [rad] (linear, then saturating)."""
    theta = np.asarray(theta, float)
    lin = k * theta
    if M_max is None:
        return lin
    gap = M_max - M_w
    sat = M_max - gap * np.exp(-(np.maximum(lin, M_w) - M_w) / gap)
    return np.where(lin < M_w, lin, sat)


def generate(seed: int = SEED):
    """Rows (pressure_kPa, displacement_m, force_N) of the synthetic set, sweep order."""
    rng = np.random.default_rng(seed)
    rows = []
    for p, (k, M_max, v_end) in TRUTH.items():
        M_w = SETUP.wrinkling_moment_Nm(p)
        if v_end is None:
            v_end = 0.9 * M_w / k * SETUP.lever_arm_m
        v = np.arange(0.0, v_end + STEP_M / 2, STEP_M)
        theta, _ = to_angle_torque(v, np.zeros_like(v), SETUP.lever_arm_m)
        _, F = to_displacement_force(theta, true_torque(theta, k, M_w, M_max), SETUP.lever_arm_m)
        F = F + rng.normal(0.0, FORCE_NOISE_N, v.size)
        v = v + rng.normal(0.0, DISPLACEMENT_NOISE_M, v.size)
        rows += [(p, vi, Fi) for vi, Fi in zip(v, F)]
    return rows


def csv_text(rows, seed: int = SEED) -> str:
    s = SETUP
    head = [
        ("# SYNTHETIC bench data -- NOT measurements. Made by scripts/make_bench_data.py,"
         f" seed {seed}."),
        (f"# Cantilever test like the article's: probe at h = {s.probe_distance_m} m, hinge at"
         f" l1 = {s.hinge_offset_m} m, r = {s.radius_m} m;"),
        ("# v_UR swept up in 1 mm steps; torque law tau = k theta below M_w(p), then a smooth"
         " saturation at M_max."),
        (f"# Noise: force N(0, {FORCE_NOISE_N:g} N),"
         f" displacement N(0, {DISPLACEMENT_NOISE_M * 1e3:g} mm)."),
        "# TRUE values (the article's Table 3): pressure_kPa, k_Nm_per_rad, M_max_Nm",
    ]
    head += [f"#   {p:g}, {k:g}, {'none (sweep stops at 0.9 M_w)' if m is None else f'{m:g}'}"
             for p, (k, m, _) in TRUTH.items()]
    body = ["pressure_kPa,displacement_m,force_N"]
    body += [f"{p:g},{v:.7f},{F:.5f}" for p, v, F in rows]
    return "\n".join(head + body) + "\n"


SETUP_YAML = """\
# Set-up of the SYNTHETIC bench data set problems/bench_synthetic.csv (made by
# scripts/make_bench_data.py; the true k and M_max are in the CSV's header comment).
# Geometry of the article's prototype link and test rig.
description: "SYNTHETIC bench data (scripts/make_bench_data.py), not measurements"
data_csv: bench_synthetic.csv
probe_distance_m: 0.5      # h, clamp to probe
hinge_offset_m: 0.03       # l1, clamp to the first wrinkle (PRBM hinge)
radius_m: 0.055
wall_thickness_m: 0.0005
poisson_ratio: 0.3         # not given by the article; stated assumption
fit: origin                # tau = k theta: the test starts at rest (zero angle, zero torque)
"""


def main(argv=None, default_out="problems") -> int:
    """Write the data set into ``argv[0]`` (default ``default_out``); returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path(default_out)
    io.write_text(out / "bench_synthetic.csv", csv_text(generate()))
    io.write_text(out / "bench_synthetic.yaml", SETUP_YAML)
    print(f"wrote {out / 'bench_synthetic.csv'} and {out / 'bench_synthetic.yaml'}")
    return 0

