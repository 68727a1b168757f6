# The minimum pressure the article's arm needs to hold its example load at every point of a
# horizontal slice of the workspace, z = 0.5 m: inflarm map problems/map_pressure.yaml --plot map.png
robot:
  spring_stiffness_Nm_per_rad: 172.71   # the article's mean stiffness k_bar
task:
  kind: map
  quantity: min_pressure
  grid: {x_m: [-1.1, 1.1, 23], y_m: [-1.1, 1.1, 23], z_m: [0.5, 0.5, 1]}   # start, stop, count
  load_N: [0, 10, -15]                  # the article's load at every point
  safety_factor: 1.0
