# The article's arm with links that bend like the inflatable beam (eq. 1): each link a chain of
# three virtual hinges (two springs each) fitted to the beam law, not the article's one hinge
# 30 mm from the joint. The arm has 3 + 4 * 3 = 15 joints. E is the article's (136 MPa); the
# hinges' stiffness is eq. 1's at the mean tested pressure (35 kPa).
robot:
  link_length_m: 0.6
  radius_m: 0.055
  wall_thickness_m: 0.0005
  link_model:
    hinges: 3
    young_modulus_MPa: 136
    poisson_ratio: 0.3
  pressure_range_kPa: [10, 60]
