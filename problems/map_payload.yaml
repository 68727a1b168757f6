# The largest weight the article's arm holds in a vertical plane in front of it (y = 0), at
# its maximum pressure, with assumed motor torque limits:
#   inflarm map problems/map_payload.yaml --plot payload.png
robot:
  spring_stiffness_Nm_per_rad: 172.71
  motor_torque_limits_Nm: [40, 25, 12]  # yaw, shoulder, elbow (assumed, not from the article)
task:
  kind: map
  quantity: max_payload
  grid: {x_m: [0.1, 1.1, 11], y_m: [0.0, 0.0, 1], z_m: [-0.5, 0.9, 15]}
  payload_direction: [0, 0, -1]         # a weight
  load_N: [0, 0, 0]                     # no preload
  pressure_kPa: 60                      # the robot's maximum
