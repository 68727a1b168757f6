# REFERENCE VALUES FROM THE ARTICLE, Table 3 (Troise et al., Appl. Sci. 2021, 11, 2558):
# the published per-pressure stiffness k, its standard deviation sigma_k, the saturation
# torque M_max and the wrinkling moment M_w. Not a fit: the raw bench points (Figure 9) are
# not published. From these `inflarm characterize` computes k_bar, M_w(p) and E(p); each
# published M_w_Nm is checked against M_w(p) of this set-up (to 0.01 Nm, the table's rounding).
description: "reference values from the article, Table 3 (Troise et al. 2021)"
probe_distance_m: 0.5      # h (article section 4)
hinge_offset_m: 0.03       # l1, where the first wrinkle formed
radius_m: 0.055
wall_thickness_m: 0.0005
poisson_ratio: 0.3         # the article gives none; stated assumption
table:                     # reference values from the article, Table 3
  - {pressure_kPa: 10, k_Nm_per_rad: 182.56, sigma_k_Nm_per_rad: 3.37, M_max_Nm: 4.99, M_w_Nm: 4.11}
  - {pressure_kPa: 20, k_Nm_per_rad: 187.30, sigma_k_Nm_per_rad: 1.48, M_max_Nm: 9.45, M_w_Nm: 8.21}
  - {pressure_kPa: 30, k_Nm_per_rad: 155.89, sigma_k_Nm_per_rad: 2.66, M_max_Nm: 14.99, M_w_Nm: 12.32}
  - {pressure_kPa: 40, k_Nm_per_rad: 174.42, sigma_k_Nm_per_rad: 6.22, M_max_Nm: 18.77, M_w_Nm: 16.42}
  - {pressure_kPa: 50, k_Nm_per_rad: 169.44, sigma_k_Nm_per_rad: 5.51, M_max_Nm: 21.76, M_w_Nm: 20.53}
  - {pressure_kPa: 60, k_Nm_per_rad: 166.66, sigma_k_Nm_per_rad: 4.99, M_max_Nm: null, M_w_Nm: 24.63}   # n/a
