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
