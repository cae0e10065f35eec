# Gresho & Chan (1990) vortex: a steady rotation v_phi = 5r (r < 0.2), 2 - 5r (r < 0.4), 0
# beyond, held by the pressure gradient (P = 5 on the axis), rho = 1, gamma = 5/3, in the
# thin periodic slab 1 x 1 x 0.25 (32 x 32 x 8 particles). It should not change; the L1
# error of v_phi at t = 1 measures the scheme's noise and dissipation.
#   stardag run configs/gresho.yaml               # snapshots in output/gresho
#   stardag run configs/gresho.yaml --set ics.n=64 --set ics.layers=16
units:
  length_cm: 1
  mass_g: 1
  velocity_cm_s: 1
  gravitational_constant: 1
ics:
  generator: gresho
  n: 32
  layers: 8
  central_pressure: 5
time:
  end: 1.0
hydro:
  gamma: 1.6666666666666667
  neighbours: 48
  viscosity_alpha: 0.8
  courant: 0.15
gravity:
  enabled: false
output:
  directory: output/gresho
  first: 0
  interval: 0.2
# Lattices split into 64-particle octants below 512: larger cells cut the task count 8-fold and
# the per-step overhead of SPH (Sedov 128^3: 67 s -> 41 s to t = 0.005 on 2 threads).
tasks:
  cell_max_particles: 1000
