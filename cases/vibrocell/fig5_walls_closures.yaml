# Seed Figures 5-7: V* = 3, dissipative side walls e_wL = 0.62, e_wR = 0.79: one roll, its centre
# shifted toward the more dissipative left wall; profiles at the centre and both walls per closure.
# Calibrated dilute regime (docs/vibrocell.md §6.7): 40 grains and 0.15 x J_in.
scene: vibrocell
title: "V* = 3, e_wL = 0.62, e_wR = 0.79 (seed Figures 5-7)"
physics: {closure: garzo_dufty, restitution: 0.98}
cell: {height: 40, n_grains: 40}
base: {V_star: 3.0, input_factor: 0.15}
walls: {e_wall_left: 0.62, e_wall_right: 0.79}
mesh: {cells_x: 12, cells_y: 48}
figure:
  closures: [garzo_dufty, jenkins_richman, jenkins_richman_mu]
