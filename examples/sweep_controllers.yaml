# Controller variants (explicit cases) on two payloads: scheduled against fixed gains,
# with and without the feed-forward u0, each at 20 and 40 kg; a force limit on all rows.
#   flexarm sweep examples/sweep_controllers.yaml --out results/sweep_controllers
name: sweep_controllers
model: paper_manipulator
base:
  loop.force_limit: {e1: 8000.0, e2: 8000.0, e3: 2000.0}   # N, N, N m
cases:
  - {key: scheduled, label: "scheduled, 13 points"}
  - {key: fixed, label: "fixed, designed at A", set: {controller.gains: fixed}}
  - {key: no_u0, label: "scheduled, without u0", set: {controller.feedforward: false}}
grid:
  masses.end_effector.mass: [20.0, 40.0]
