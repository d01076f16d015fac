# Seed Figure 2: elastic side walls (so the 1D column), V* = 3, the JR closure against GD.
# Calibrated dilute regime (docs/vibrocell.md §6.7): 40 grains and 0.15 x J_in.
scene: vibrocell
title: "elastic walls, V* = 3 (seed Figure 2)"
physics: {closure: jenkins_richman, restitution: 0.98}
cell: {height: 60, n_grains: 40}
base: {V_star: 3.0, input_factor: 0.15}
mesh: {cells_y: 200}
figure:
  closures: [jenkins_richman, garzo_dufty]
