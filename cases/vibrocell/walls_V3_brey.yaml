# Brey's B1 closure (dilute eta, kappa, mu) in the seed's 2D wall case (V* = 3, e_wL = 0.62, e_wR = 0.79),
# in physical time from the elastic-wall state. Expected result: exit 3 near t = 10.6, the gas packs
# against the more dissipative left wall (phi > 0.635 at y ~ 5.6): B1's conductivity, which has no
# collisional part, cannot carry heat into the cold dense layer the wall makes
# (docs/vibrocell.md §6.9). The folder stays .partial with history.csv of the steps before.
scene: vibrocell
title: "2D cell, B1 (Brey), V* = 3, e_wL = 0.62, e_wR = 0.79, in physical time from the elastic-wall state"
mode: transient
physics: {closure: brey, restitution: 0.98}
cell: {height: 40, n_grains: 40}
base: {V_star: 3.0, input_factor: 0.15}
walls: {e_wall_left: 0.62, e_wall_right: 0.79}
initial: {profile: column}
mesh: {cells_x: 8, cells_y: 32}
transient: {t_end: 300, dt: 0.01, dt_max: 5, output_every: 20}
