# Sod (1978) shock tube in 3D: left (x < 1) rho = 1, P = 1; right rho = 0.125, P = 0.1;
# gamma = 5/3, at rest. Equal-mass particles in two glasses (mean spacing 1/64 and 2/64) in
# the periodic box [0,2) x 0.25 x 0.25: SWIFT's SodShock_3D set-up with a quarter of its
# cross-section (SWIFT's box is 2 x 0.5 x 0.5; ics.n=128 is its resolution). A mirrored tube
# starts at x = 0 = 2 too; its waves stay out of |x - 1| < 0.5 until t = 0.2, where the
# result is compared with the exact Riemann solution. `--set ics.arrangement=lattice` starts
# from two lattices instead, which 48 neighbours handle badly (docs/hydro.md).
#   stardag run configs/sod.yaml                  # snapshots in output/sod
#   stardag run configs/sod.yaml --set ics.n=128 --set ics.transverse_layers=16
#   /usr/bin/python3 scripts/hydro/sod.py output/sod --png sod.png
units:
  length_cm: 1
  mass_g: 1
  velocity_cm_s: 1
  gravitational_constant: 1
ics:
  generator: sod
  n: 64
  length: 2
  transverse_layers: 8
  arrangement: glass
  density_left: 1
  pressure_left: 1
  pressure_right: 0.1
time:
  end: 0.2
hydro:
  gamma: 1.6666666666666667
  neighbours: 48
  viscosity_alpha: 0.8
  courant: 0.15
gravity:
  enabled: false
output:
  directory: output/sod
  times: [0.1, 0.2]
# Lattices split into 64-particle octants below 512: larger cells cut the task count 8-fold and
# the per-step overhead of SPH (Sedov 128^3: 67 s -> 41 s to t = 0.005 on 2 threads).
tasks:
  cell_max_particles: 1000
