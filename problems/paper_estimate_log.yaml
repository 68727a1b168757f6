# A SYNTHETIC motor log (3000 readings, 30 s at 100 Hz) of the article's prototype at 50 kPa
# under a time-varying load around [0, 10, -15] N, with sensor noise; made by
# scripts/make_estimation_log.py. The elbow nearly straightens once (unobservable readings)
# and the load's peaks exceed M_w(50 kPa) on link 1 for a while (outside validity).
robot:
  link_length_m: 0.6
  hinge_offset_m: 0.03
  radius_m: 0.055
  wall_thickness_m: 0.0005
  spring_stiffness_Nm_per_rad: 172.71   # article's mean stiffness k_bar
  pressure_range_kPa: [10, 60]
task:
  kind: estimate
  log_csv: estimate_log.csv
  truth_csv: estimate_log_truth.csv     # the synthetic truth: report the load error
  pressure_kPa: 50
  noise: {torque_sigma_Nm: 0.02, angle_sigma_deg: 0.01}   # as generated: gives load_std_N
