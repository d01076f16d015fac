# The seed's own configuration: 256 grains in the 6.6 d cell, V* = 3, e_wL = 0.62, e_wR = 0.79, the
# derived base input (no calibration factor), marched in physical time from the seed's initial state
# (uniform density). Expected result: exit 3 near t = 19, a layer packs (phi > 0.635) against the left
# wall at y ~ 17 above a hot dilute base layer: a Leidenfrost-like bed outside kinetic theory, no
# steady gas (docs/vibrocell.md §6.7). The 1D column (elastic walls) packs too, at t ~ 35.
scene: vibrocell
title: "the seed's 256 grains, derived base input, V* = 3, e_wL = 0.62, e_wR = 0.79, physical time"
mode: transient
physics: {closure: garzo_dufty, restitution: 0.98}
cell: {height: 60, n_grains: 256}
base: {V_star: 3.0, input_factor: 1.0}
walls: {e_wall_left: 0.62, e_wall_right: 0.79}
initial: {profile: uniform}
mesh: {cells_x: 8, cells_y: 32}
transient: {t_end: 1000, dt: 0.01, dt_max: 5, output_every: 20}
