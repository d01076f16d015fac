# Seed Figures 3-4: V* = 6, elastic walls (the 1D column), each closure on one plot.
# Thermal inversion (a temperature minimum, then an upturn) with GD and Brey, none with JR.
# Calibration (docs/vibrocell.md §6.7): 40 grains and 0.15 x J_in give the dilute gas the paper shows;
# the seed's 256 grains with the derived base input make a dense Leidenfrost bed instead.
scene: vibrocell
title: "V* = 6, elastic walls: profiles per closure (seed Figures 3-4)"
physics: {closure: garzo_dufty, restitution: 0.98}
cell: {height: 80, n_grains: 40}
base: {V_star: 6.0, input_factor: 0.15}
mesh: {cells_y: 240}
figure:
  closures: [jenkins_richman, garzo_dufty, brey, jenkins_richman_mu]
