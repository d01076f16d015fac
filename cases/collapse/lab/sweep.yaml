# The collapse at the experiments' grain scale: the seed's column (r0 = 3.5 cm) with grains of
# d = 0.35 mm, r0/d = 100. Laboratory columns are 50 to several hundred grains wide (Lube et al. 2004:
# r0 = 1.7-9.7 cm of sand and salt; Warnett et al. 2014), against the seed's DEM at r0/d = 17.5, and the
# laws the gate holds the model to were fitted on them. The gate sweep over a:
#   fem-granular sweep cases/collapse/lab/sweep.yaml --grid aspect_ratio=0.5,0.75,1,1.25,2,3,5,8,12,20
#   fem-granular bench collapse --gate lab --from results/sweep
# The case files a*.yaml in this folder are its points, one per a.
scene: collapse
title: "collapse at the lab grain scale (r0 = 3.5 cm, d = 0.35 mm, r0/d = 100)"
physics:
  geometry: axisymmetric
  aspect_ratio: 1.0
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
  h_over_d: 5.0       # h = r0/20, the coarsest the schema allows at this grain size; h/2 is the convergence check
  column_factor: 3.0  # as the seed-scale sweep: the column above the band falls nearly as a block
  far_factor: 8.0
  width_factor: 1.5   # box 1 + 1.5 x Lube + 0.3: the lab-scale runouts reach 1.1-1.3 x Lube
time:
  cfl: 1.0
