# Runout against a (the seed-scale gate, docs/collapse.md §6.5): run with
#   fem-granular sweep cases/collapse/sweep_a.yaml --grid aspect_ratio=0.5,1,2,5,8
# then `fem-granular bench collapse --from results/sweep_a` draws runout(a) against the laws.
scene: collapse
title: "collapse sweep over a (r0 = 3.5 cm, d = 2 mm)"
physics:
  geometry: axisymmetric
  aspect_ratio: 1.0
  r0: 0.035
  d: 0.002
output:
  xdmf: false
mesh:
  h_over_d: 1.0       # h = d, the 1 % mesh, in the band along the bed, where the deposit forms
  column_factor: 3.0  # the column above the band at 3 d (it falls nearly as a block)
  far_factor: 8.0     # the light phase beyond the grains' reach grows to 8 d
  width_factor: 1.25  # box width 1 + 1.25 x Lube's runout + 0.3 (the runouts are 0.67-0.96 of Lube's)
                      # against h = d everywhere: runout within 0.2 %, 48 % (a = 5) to 57 % (a = 8) fewer dofs;
                      # docs/collapse_study.md, study 19 ("The light phase far from the grains")
time:
  cfl: 1.0            # the cap binds only while a tall column falls: runout -0.07 % (a = 5), -0.14 % (a = 8)
