# Sedov-Taylor blast (Sedov 1959): E = 1 put into the 33 particles nearest the centre of a
# 32^3 lattice of density 1 in the periodic unit box, gamma = 5/3, cold background
# (P = 1e-6). The shock radius grows as 1.15167 (E t^2 / rho)^(1/5).
#   stardag run configs/sedov.yaml                # snapshots in output/sedov
#   stardag run configs/sedov.yaml --set ics.n=64
units:
  length_cm: 1
  mass_g: 1
  velocity_cm_s: 1
  gravitational_constant: 1
ics:
  generator: sedov
  n: 32
  density: 1
  energy: 1
  injection_particles: 33
  pressure: 1.0e-6
time:
  end: 0.05
hydro:
  gamma: 1.6666666666666667
  neighbours: 48
  viscosity_alpha: 0.8
  courant: 0.15
gravity:
  enabled: false
output:
  directory: output/sedov
  times: [0.01, 0.02, 0.03, 0.04, 0.05]
# Lattices split into 64-particle octants below 512: larger cells cut the task count 8-fold and
# the per-step overhead of SPH (Sedov 128^3: 67 s -> 41 s to t = 0.005 on 2 threads).
tasks:
  cell_max_particles: 1000
