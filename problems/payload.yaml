# The largest weight the article's arm holds at its example target, at the robot's maximum
# pressure (60 kPa), with the motors' torque limits of a plausible prototype (an assumption,
# not from the article): inflarm payload problems/payload.yaml
robot:
  spring_stiffness_Nm_per_rad: 172.71   # the article's mean stiffness k_bar
  motor_torque_limits_Nm: [40, 25, 12]  # yaw, shoulder, elbow (assumed)
task:
  kind: payload
  target_m: [0.7, 0.4, 0.5]
  payload_direction: [0, 0, -1]         # straight down: a weight
  load_N: [0, 0, 0]                     # no preload
  safety_factor: 1.0
