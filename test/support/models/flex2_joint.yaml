# Test model for the ROS node tests of the flexible hinge and the spring_damper (not a
# physical reference): flex2.yaml (a planar two-link arm, 0.1 s task) with
#   * a flexible elbow joint: the actuator e2 turns the drive side fG of the elbow
#     (inertia 0.05 kg m^2, its rotor), and a flexible hinge 'elbow_joint' (k = 200 N m/rad, c = 0.5 N m s/rad)
#     carries the forearm (the classic flexible-joint model);
#   * a vibration absorber at the tip: a 0.2 kg mass A on a rigid 0.1 m truss from the
#     tip T, held by a spring_damper 'absorber' (k = 500 N/m, c = 1 N s/m) from the elbow E.
# 2 + 4 = 6 generalized coordinates: e1, e2, upper.bending_q, elbow_joint.rotation,
# fore.bending_q, absorber.elongation.
name: flex2_joint
dim: 2
units: SI
gravity: [0.0, -9.81]
nodes:
  O:   {position: [0.0, 0.0], fixed: true}
  fO:  {type: frame, fixed: true}
  fU:  {type: frame}
  E:   {position: [0.6, 0.0]}
  fUE: {type: frame}
  fG:  {type: frame, orientation: 1.5707963267948966}
  fF:  {type: frame, orientation: 1.5707963267948966}
  T:   {position: [0.6, 0.5]}
  fT:  {type: frame, orientation: 1.5707963267948966}
  A:   {position: [0.7, 0.5]}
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
    nodes: [fUE, fG]
    deformations: {rotation: {role: input, name: e2}}
  - name: elbow_joint
    type: planar_hinge
    nodes: [fG, fF]
    spring: {stiffness: 200.0, damping: 0.5}
    deformations: {rotation: flexible}
  - {<<: *beam, name: fore, nodes: [E, fF, T, fT]}
  - {name: absorber_arm, type: truss, nodes: [T, A]}
  - {name: absorber, type: spring_damper, nodes: [E, A], spring: {stiffness: 500.0, damping: 1.0}}
masses:
  - {name: elbow_mass, node: E, mass: 1.0}
  - {name: elbow_housing, node: fUE, inertia: 0.2}
  - {name: elbow_rotor, node: fG, inertia: 0.05}      # the drive side's own inertia
  - {name: tip_mass, node: T, mass: 2.0}
  - {name: flange, node: fT, inertia: 0.01}
  - {name: absorber_mass, node: A, mass: 0.2}
outputs:
  tip: T
task:
  tip: tip
  A: [0.6, 0.5]
  B: [0.55, 0.52]
  duration: 0.1
  t_acc: 0.03
  initial_disturbance: {e1: 0.0, e2: -0.005}
