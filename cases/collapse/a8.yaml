# Axisymmetric collapse, a = 8, the seed's grains (d = 2 mm) and column (r0 = 3.5 cm).
scene: collapse
title: "collapse a = 8 (Lacaze & Kerswell 2009 geometry)"
physics:
  geometry: axisymmetric
  aspect_ratio: 8
  r0: 0.035
  d: 0.002
mesh:
  h_over_d: 1.0       # h = d, the 1 % mesh, in the band along the bed, where the deposit forms
  column_factor: 3.0  # the column above the band at 3 d (it falls nearly as a block)
  far_factor: 8.0     # the light phase beyond the grains' reach grows to 8 d
  width_factor: 1.25  # box width 1 + 1.25 x Lube's runout + 0.3 (the runouts are 0.67-0.96 of Lube's)
                      # against h = d everywhere: runout within 0.2 %, 48 % (a = 5) to 57 % (a = 8) fewer dofs;
                      # docs/collapse_study.md, study 19 ("The light phase far from the grains")
  quadrature_degree: 4  # see the end of this file
time:
  cfl: 1.0            # the cap binds only while a tall column falls: runout -0.07 % (a = 5), -0.14 % (a = 8)
# The quadrature of the (u, p) forms: 4 instead of the default 6 keeps this case inside the 10-minute serial
# budget on a slow day (alone: 550 s against 598 s; runout 4.3545 against 4.3538, +0.02 %; height 0.645 against
# 0.633 r0, inside the 0.63-0.68 spread of this mesh's central heap). The gate sweep (sweep_a.yaml) keeps 6;
# docs/collapse_study.md, study 29.
