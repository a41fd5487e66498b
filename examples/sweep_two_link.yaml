# The simulate job: the planar two-link flexible arm (docs/benchmarks.md) driven through
# its cycloidal quarter turns faster and slower, with three payloads, 6 rows.
#   flexarm sweep examples/sweep_two_link.yaml --out results/sweep_two_link
name: sweep_two_link
description: >-
  Peak link deflections of the two-link flexible arm (L = 1 m links, EI = 500 N m^2) against
  the duration of joint 1's cycloidal move (the model's 1 s, and 1.5 s) and the payload
  at the tip (the model's 1 kg, and 0.5 and 2 kg); 2 s simulated from rest.
model: two_link_flexible
job: simulate
base:
  simulate.t_end: 2.0          # s
  simulate.from_rigid: true    # start straight and at rest
grid:
  drives.theta1.duration: [1.0, 1.5]   # s
  masses.payload.mass: [0.5, 1.0, 2.0]  # kg
baseline:
  drives.theta1.duration: 1.0
  masses.payload.mass: 1.0
