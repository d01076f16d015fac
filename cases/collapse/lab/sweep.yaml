# The collapse at the experiments' grain scale: the seed's column (r0 = 3.5 cm) with grains of
# d = 0.35 mm, r0/d = 100 (laboratory columns are 50 to several hundred grains wide, against the
# seed's DEM at r0/d = 17.5). The gate sweep over a:
#   fem-granular sweep cases/collapse/lab/sweep.yaml --grid aspect_ratio=0.5,0.75,1,1.25,2,3,5,8,12,20
scene: collapse
title: "collapse at the lab grain scale (r0 = 3.5 cm, d = 0.35 mm, r0/d = 100)"
physics:
  geometry: axisymmetric
  aspect_ratio: 1.0
  r0: 0.035
  d: 0.00035
output:
  xdmf: false
mesh:
  h_over_d: 5.0       # h = r0/20, the coarsest the schema allows at this grain size; h/2 is the convergence check
  column_factor: 3.0  # as the seed-scale sweep: the column above the band falls nearly as a block
  far_factor: 8.0
  width_factor: 1.25
time:
  cfl: 1.0
