# The article's arm on the ground (its model has no weight: the arm is for space). The masses
# are ASSUMED, plausible for the prototype, not measured: a 0.6 m fabric tube of 0.055 m radius
# with its end fittings about 0.14 kg per link, the elbow motor with its bracket 0.35 kg, a
# small gripper 0.10 kg at the end effector. The shoulder stands 0.4 m above the floor.
#   inflarm solve problems/ground_pose.yaml --plot ground.png
robot:
  spring_stiffness_Nm_per_rad: 172.71   # the article's mean stiffness k_bar
  pressure_range_kPa: [10, 60]
  gravity_m_per_s2: [0, 0, -9.81]       # base frame, z up
  link_mass_kg: 0.14                    # each link, spread along it (assumed)
  elbow_motor_mass_kg: 0.35             # a point mass at the elbow joint (assumed)
  ee_mass_kg: 0.10                      # the tool, at the end effector (assumed)
  floor_z_m: -0.4                       # the floor, 0.4 m below the shoulder
task:
  kind: pose
  target_m: [0.7, 0.4, 0.5]             # the shipped paper_pose.yaml target
  load_N: [0, 10, -15]                  # the article's example load, on top of the weight
  safety_factor: 1.0
