# A seeded Monte Carlo sample: forearm bending stiffness, payload, disturbance and the
# number of linearization points drawn at random (the same rows for the same seed).
#   flexarm sweep examples/sweep_random.yaml --out results/sweep_random --workers 2
name: sweep_random
model: paper_manipulator
base:
  loop.tail_s: 0.5
random:
  seed: 2024
  n: 24
  params:
    elements.forearm.section.EIy: {loguniform: [2.5e5, 5.0e5]}   # N m^2 (tube: 3.545e5)
    masses.end_effector.mass: {uniform: [25.0, 35.0]}             # kg
    task.initial_disturbance.e2: {uniform: [-0.015, -0.005]}      # m
    controller.n_points: {choice: [5, 13]}
