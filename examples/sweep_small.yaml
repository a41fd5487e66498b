# The README's first sweep: payload against servo damping on the paper's arm, 6 rows.
#   flexarm sweep examples/sweep_small.yaml --out results/sweep_small
name: sweep_small
description: >-
  End-effector mass (the paper's m4 = 30 kg) against the active damping ratio beta of the
  servo loops (paper: 0.7 ... 0.9), gains scheduled at 13 linearizations of the nominal arm.
model: paper_manipulator
base:
  loop.tail_s: 1.0              # s of settling simulated at B
grid:
  masses.end_effector.mass: [25.0, 30.0, 35.0]   # kg
  controller.beta: [0.7, 0.9]
