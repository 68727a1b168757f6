# The shipped pose (paper_pose.yaml) with the spread of the article's measured stiffness: its
# six k (Table 3) lie between 155.89 and 187.30 Nm/rad around their mean 172.71. With the motor
# angles of the nominal answer, how far can the EE land from the target, and which motor
# angles keep the worst case smallest?
#   inflarm solve problems/pose_spread.yaml --plot spread.png
robot:
  spring_stiffness_Nm_per_rad: 172.71   # the article's mean stiffness k_bar
  stiffness_uncertainty: {range_Nm_per_rad: [155.89, 187.30]}   # Table 3's spread
task:
  kind: pose
  target_m: [0.7, 0.4, 0.5]
  load_N: [0, 10, -15]                  # the article's example load
  robust: true                          # also the robust compensation over the box
