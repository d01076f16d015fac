# Seed Figure 8: roll angular velocity omega* against the wall asymmetry delta_e = e_wL - e_wR
# (one wall elastic, the other 1 - |delta_e|), V* = 3, per closure. Calibrated dilute regime (docs/vibrocell.md §6.7).
scene: vibrocell
title: "omega* against delta_e, V* = 3 (seed Figure 8)"
physics: {closure: garzo_dufty, restitution: 0.98}
cell: {height: 40, n_grains: 40}
base: {V_star: 3.0, input_factor: 0.15}
mesh: {cells_x: 8, cells_y: 32}
figure:
  closures: [garzo_dufty, jenkins_richman, jenkins_richman_mu]
  delta_e: [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
