# Seed Figure 8 for Brey's B1 closure: omega* against delta_e where B1 has an admissible state.
# At |delta_e| = 0.3 the gas packs against the dissipative wall (as in walls_V3_brey.yaml), so the
# family stops at 0.2. Calibrated dilute regime (docs/vibrocell.md §6.7).
scene: vibrocell
title: "omega* against delta_e, B1 (Brey), V* = 3"
physics: {closure: brey, restitution: 0.98}
cell: {height: 40, n_grains: 40}
base: {V_star: 3.0, input_factor: 0.15}
mesh: {cells_x: 8, cells_y: 32}
figure:
  closures: [brey]
  delta_e: [-0.2, -0.1, 0.0, 0.1, 0.2]
