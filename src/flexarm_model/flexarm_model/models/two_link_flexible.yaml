# Planar two-link flexible arm, a standard benchmark of flexible multibody codes: two
# flexible links L1 = L2 = 1 m (rhoA = 2 kg/m, EI = 500 N m^2, EA = 1e7 N, extensible), a
# 1 kg point mass at the tip, no gravity, no damping, straight along x and at rest at t = 0.
# Both joints are rigid and prescribed, theta1 = theta2 = (pi/2)(t/T - sin(2 pi t/T)/(2 pi))
# for t <= T = 1 s, then held (the cycloidal profile; drives below); joint 2 sets the angle
# of link 2's root relative to link 1's tip. 2 s simulated:
#   flexarm simulate two_link_flexible --from-rigid --t-end 2
# Four planar beam elements per link (meshed: link1.1 ... link1.4, link2.1 ... link2.4):
# 24 flexible coordinates. Outputs: each link's tip in its root frame (the second component
# is the deflection transverse to the root frame) and the tip's deflection from the tip of
# the rigid arm with the same joint angles.
name: two_link_flexible
dim: 2
units: SI
gravity: [0.0, 0.0]
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  f1: {type: frame}                # root frame of link 1 (turns with joint 1)
  E:  {position: [1.0, 0.0]}       # elbow
  fE: {type: frame}                # tip frame of link 1
  f2: {type: frame}                # root frame of link 2 (joint 2 relative to fE)
  T:  {position: [2.0, 0.0]}       # tip
  fT: {type: frame}
elements:
  - name: joint1
    type: planar_hinge
    nodes: [fO, f1]
    deformations: {rotation: {role: input, name: theta1}}
  - name: joint2
    type: planar_hinge
    nodes: [fE, f2]
    deformations: {rotation: {role: input, name: theta2}}
  - &link
    name: link1
    type: planar_beam
    nodes: [O, f1, E, fE]
    elements: 4
    section: {EA: 1.0e7, EI: 500.0, rhoA: 2.0}
    deformations: {elongation: flexible, bending_p: flexible, bending_q: flexible}
  - {<<: *link, name: link2, nodes: [E, f2, T, fT]}
masses:
  - {name: payload, node: T, mass: 1.0}
drives:
  theta1: {motion: cycloidal, to: 1.5707963267948966, duration: 1.0}
  theta2: {motion: cycloidal, to: 1.5707963267948966, duration: 1.0}
outputs:
  tip: T
  link1_tip: {point: E, frame: f1, origin: O}   # (axial, transverse) in link 1's root frame
  link2_tip: {point: T, frame: f2, origin: E}   # (axial, transverse) in link 2's root frame
  tip_deflection: {deflection: T}               # from the rigid arm's tip, world axes (m)
