# One SYNTHETIC reading: the torques the prototype's motors hold at motor angles
# [30.0, 30.0, 60.0] deg under the article's example load [0.0, 10.0, -15.0] N, from the
# forward equilibrium (scripts/make_estimation_log.py; no noise). `inflarm estimate` recovers
# the load and the spring angles; true_load_N lets it report the error.
robot:
  link_length_m: 0.6
  hinge_offset_m: 0.03
  radius_m: 0.055
  wall_thickness_m: 0.0005
  spring_stiffness_Nm_per_rad: 172.71   # article's mean stiffness k_bar
  pressure_range_kPa: [10, 60]
task:
  kind: estimate
  motor_angles_deg: [30, 30, 60]   # yaw, shoulder, elbow
  motor_torques_Nm: [4.85697854140054, -13.2265728655638, -4.05023147326452]
  pressure_kPa: 50
  true_load_N: [0, 10, -15]
