# Test model for the ROS node tests (not a physical reference): a planar two-link arm
# with two flexible joints-in-links, small enough that a closed-loop step is cheap.
# Shoulder hinge at O (actuator e1, rad, absolute angle of the upper arm) and elbow
# hinge at E (actuator e2, rad, angle of the forearm relative to the elbow housing).
# Both links are massless planar beams (EI = 1000 N m^2, elongation rigid) with one
# flexible end rotation each: upper.bending_q turns the elbow housing (inertia
# 0.2 kg m^2, carrying the forearm), fore.bending_q turns the end-effector flange
# (inertia 0.01 kg m^2; a lighter housing makes the collocated elbow loop too stiff
# for a 500 Hz zero-order hold). Point masses: elbow 1 kg, tip 2 kg. Gravity -9.81 m/s^2 along y.
# 2 + 2 = 4 generalized coordinates; lowest constrained frequency about 15 Hz, highest
# system frequency under 1000 rad/s, so one RK4 substep per 2 ms control period.
# Reference configuration: upper arm along +x (0.6 m), forearm along +y (0.5 m).
# Task: a short straight tip move (0.1 s) so that tests run fast.
name: flex2
dim: 2
units: SI
gravity: [0.0, -9.81]
nodes:
  O:   {position: [0.0, 0.0], fixed: true}
  fO:  {type: frame, fixed: true}
  fU:  {type: frame}
  E:   {position: [0.6, 0.0]}
  fUE: {type: frame}
  fF:  {type: frame, orientation: 1.5707963267948966}
  T:   {position: [0.6, 0.5]}
  fT:  {type: frame, orientation: 1.5707963267948966}
elements:
  - name: shoulder
    type: planar_hinge
    nodes: [fO, fU]
    deformations: {rotation: {role: input, name: e1}}
  - &beam
    name: upper
    type: planar_beam
    nodes: [O, fU, E, fUE]
    section: {EA: 1.0e8, EI: 1000.0}
    deformations: {bending_q: flexible}
  - name: elbow
    type: planar_hinge
    nodes: [fUE, fF]
    deformations: {rotation: {role: input, name: e2}}
  - {<<: *beam, name: fore, nodes: [E, fF, T, fT]}
masses:
  - {name: elbow_mass, node: E, mass: 1.0}
  - {name: elbow_housing, node: fUE, inertia: 0.2}
  - {name: tip_mass, node: T, mass: 2.0}
  - {name: flange, node: fT, inertia: 0.01}
outputs:
  tip: T
task:
  tip: tip
  A: [0.6, 0.5]
  B: [0.55, 0.52]
  duration: 0.1
  t_acc: 0.03
  initial_disturbance: {e1: 0.0, e2: -0.005}
