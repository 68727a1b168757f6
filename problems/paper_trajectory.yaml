# A straight move of the article's prototype (Troise et al. 2021) under its example load,
# the setting of its Figures 10 and 11. The article does not publish the path's end points;
# this 1.06 m line stays 0.87 to 1.05 m from the shoulder (the arm reaches 1.2 m), and the
# load's moment on link 1 grows towards its end, where the tool finds the peak.
robot:
  link_length_m: 0.6
  hinge_offset_m: 0.03
  radius_m: 0.055
  wall_thickness_m: 0.0005
  spring_stiffness_Nm_per_rad: 172.71   # article's mean stiffness k_bar
  pressure_range_kPa: [10, 60]
  tested_pressures_kPa: [10, 20, 30, 40, 50, 60]
task:
  kind: trajectory
  start_m: [0.9, -0.3, 0.3]
  end_m: [0.5, 0.6, 0.7]
  samples: 101
  load_N: [0, 10, -15]   # the article's example f_e
  safety_factor: 1.0
