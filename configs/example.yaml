# The default example (README, scripts/example.sh): the Evrard (1988) collapse of a cold gas
# sphere (M = R = G = 1, rho ~ 1/r, u = 0.05) under self-gravity and SPH, 4224 particles with
# individual time steps, to t = 3 (the bounce near t = 1 heats the gas), traced every 100 steps.
#   build/bin/stardag run configs/example.yaml     # output in output/example/
#   /usr/bin/python3 scripts/hydro/evrard.py output/example --png output/example/evrard.png
units:
  length_cm: 1
  mass_g: 1
  velocity_cm_s: 1
  gravitational_constant: 1
ics:
  generator: evrard
  periodic: false
  n: 20
  mass: 1
  radius: 1
  internal_energy: 0.05
time:
  end: 3.0
gravity:
  softening: 0.01
output:
  directory: output/example
  interval: 0.5
  task_trace: 100
