# Axisymmetric collapse at the experiments' grain scale, a = 2: the seed's column (r0 = 3.5 cm) with
# d = 0.35 mm, r0/d = 100. One point of the gate sweep (sweep.yaml in this folder, which says why).
scene: collapse
title: "collapse a = 2 at the lab grain scale (r0/d = 100)"
physics:
  geometry: axisymmetric
  aspect_ratio: 2
  r0: 0.035
  d: 0.00035
# regularisation: the schema's (Lagree's floor rho d sqrt(g d) added to mu(I)). It is part of the model here: it moves
# the a = 1 runout 6-15 % per halving, and Bagnold's collisional stress (floor: bagnold) stalls the tall cases like it
# (docs/collapse_study.md, study 32).
two_phase:
  eta_air: 5.0e-5     # the light phase's viscosity converged to 1 % at this scale (docs/collapse_study.md, study 31)
output:
  xdmf: false
mesh:
  h_over_d: 5.0       # h = r0/20; h/2 is the convergence check (docs/collapse_study.md, study 30)
  column_factor: 3.0
  far_factor: 8.0
  width_factor: 1.5   # box 1 + 1.5 x Lube + 0.3: the lab-scale runouts reach 1.1-1.3 x Lube
time:
  cfl: 1.0
