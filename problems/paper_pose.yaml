# One pose of the article's prototype (Troise et al. 2021) under its example load.
# The article does not publish its targets; this one is reachable with room to spare
# (0.95 m from the shoulder, the arm reaches 1.2 m).
robot:
  link_length_m: 0.6
  hinge_offset_m: 0.03
  radius_m: 0.055
  wall_thickness_m: 0.0005
  spring_stiffness_Nm_per_rad: 172.71   # article's mean stiffness k_bar
  pressure_range_kPa: [10, 60]
  tested_pressures_kPa: [10, 20, 30, 40, 50, 60]
task:
  kind: pose
  target_m: [0.7, 0.4, 0.5]
  load_N: [0, 10, -15]   # the article's example f_e
  safety_factor: 1.0
