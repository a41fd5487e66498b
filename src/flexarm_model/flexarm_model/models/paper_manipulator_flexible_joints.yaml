# paper_manipulator WITH FLEXIBLE JOINTS AT HINGES 5 AND 7 (docs/paper-arm.md, "Flexible
# joints"). Everything else -- geometry, sections, masses, drive inertias, task -- is
# paper_manipulator.yaml's (our reconstruction of the paper's Fig. 4; that file's header
# gives every value and its reasoning), and test_paper_flexible_joints.py checks that the
# two files differ only in the joints.
#
# The flexible-joint model (Spong 1987, the harmonic-drive or gearbox joint): the
# actuator turns the joint's drive side, and a torsional spring with a damper between
# the drive side and the link carries the joint moment. Here each of hinges 5 (shoulder)
# and 7 (elbow) is two hinges about the same axis:
#   * a released hinge to a massless drive-side frame (fD5, fD7) that carries the
#     cylinder's attachment: bracket 10 (cylinder 1) at the shoulder, the lever
#     (cylinder 2) at the elbow, so the cylinders position the drive sides;
#   * a flexible hinge (spring:) from the drive side to the link (the upper arm's
#     frame fU0, the forearm's fF0), whose rotation is a new flexible coordinate,
#     shoulder_joint.rotation and elbow_joint.rotation (rad).
# 2 + 9 = 11 flexible coordinates (q = e1, e2, e3, then the 11).
#
# Values (our choice):
#   stiffness k5 = 3.0e5 N m/rad, k7 = 1.5e5 N m/rad: the joints, not the links, are
#     the dominant compliance of the arm in its plane (the regime the flexible-joint
#     model is for). Each joint alone (the rest locked) has its own frequency
#     sqrt(k / J) with J the joint's diagonal entry of M0 at A (176.7 and 50.2 kg m^2):
#     6.6 Hz and 8.7 Hz, below the rigid-joint arm's lowest in-plane mode (16.66 Hz).
#     Under gravity at A the joints deflect 3.06 and 2.63 mrad (static equilibrium),
#     which with the links' bending sags the tip 10.2 mm (0.98 mm with rigid joints).
#   damping c5 = 730 N m s/rad, c7 = 275 N m s/rad: c = 2 zeta sqrt(k J) with
#     zeta = 5 % for each joint alone, the order of the equivalent viscous damping of
#     the friction and hysteresis in a harmonic drive or gearbox.
# Resulting constrained natural frequencies (actuators locked, about the task
# trajectory at A, `flexarm modes paper_manipulator_flexible_joints`): 5.20 Hz (in
# plane, both joints), 10.46 Hz (out of plane, as without the joint springs: they turn
# about the in-plane axis only), 16.20 Hz (in plane), 65.91 Hz ...; at B (t = 2 s):
# 5.76, 11.05, 13.28 Hz. System modes (actuators free, on their drive inertias) at A:
# 12.21 Hz with damping ratio 7.5 %, 19.01 Hz with 10.5 %, 19.67 Hz (out of plane) 1.2 %.
#
# q = (e1, e2, e3, eps): the cylinders are listed first for that order.
name: paper_manipulator_flexible_joints
description: >-
  paper_manipulator with flexible joints at hinges 5 and 7 (our stiffness and damping):
  base rotation e3, hydraulic cylinders e1 and e2, flexible upper arm and forearm,
  torsional springs between the joints' drive sides and the links.
dim: 3
units: SI
gravity: [0.0, 0.0, -9.81]
nodes:
  S:   {position: [0.000000, 0.000000, 0.600000], fixed: true}   # shoulder, on the base axis
  P1:  {position: [0.000000, 0.000000, 0.150000], fixed: true}   # cylinder 1 pivot on the column
  fB:  {type: frame, fixed: true}                                # ground frame
  fC:  {type: frame}                                             # column (link 4)
  fD5: {type: frame}                                             # hinge 5, drive side
  fU0: {type: frame}                                             # upper arm at the shoulder
  E:   {position: [0.982982, 0.000000, 1.288292]}                # elbow
  fU1: {type: frame}                                             # upper arm at the elbow
  fD7: {type: frame}                                             # hinge 7, drive side
  fF0: {type: frame}                                             # forearm at the elbow
  T:   {position: [2.070552, 0.000000, 0.781150]}                # tip (end effector)
  fF1: {type: frame}                                             # forearm at the tip
  Q1:  {position: [0.454655, 0.000000, 0.735237]}                # bracket 10: cylinder 1 top
  fQ1: {type: frame}
  Q2:  {position: [0.101544, 0.000000, 0.890841]}                # bracket 11: cylinder 2 bottom
  fQ2: {type: frame}
  R2:  {position: [0.798667, 0.000000, 1.484577]}                # forearm lever: cylinder 2 top
  fR2: {type: frame}
elements:
  - name: cylinder_1              # actuator 1: lifts the upper arm
    type: slider_truss
    nodes: [P1, Q1]
    deformations: {elongation: {role: input, name: e1, drive_inertia: 600.0}}  # m; kg
  - name: cylinder_2              # actuator 2: turns the forearm
    type: slider_truss
    nodes: [Q2, R2]
    deformations: {elongation: {role: input, name: e2, drive_inertia: 600.0}}  # m; kg
  - name: base                    # hinge 3: vertical axis, torque driven
    type: spatial_hinge
    nodes: [fB, fC]
    axis: [0.0, 0.0, 1.0]
    deformations: {rotation: {role: input, name: e3, drive_inertia: 60.0}}  # rad; kg m^2
  - name: shoulder                # hinge 5, drive side: turned by cylinder 1 (bracket 10)
    type: spatial_hinge
    nodes: [fC, fD5]
    axis: [0.0, 1.0, 0.0]
    deformations: {rotation: {role: released, name: shoulder}}
  - name: shoulder_joint          # hinge 5's compliance: drive side -> upper arm
    type: spatial_hinge
    nodes: [fD5, fU0]
    axis: [0.0, 1.0, 0.0]
    spring: {stiffness: 3.0e5, damping: 730.0}   # N m/rad, N m s/rad (header)
    deformations: {rotation: flexible}
  - name: upper_arm               # link 6: flexible, one element
    type: spatial_beam
    nodes: [S, fU0, E, fU1]
    orientation: [0.0, 1.0, 0.0]  # e_y along the hinge axes: x-z bending is in plane
    material: {E: 210.0e9, nu: 0.3, rho: 7850.0}
    tube: {outer_diameter: 0.12, wall: 0.006}
    damping: 2.0e-4               # s, stiffness proportional (our value)
    deformations:                 # elongation rigid (default)
      torsion: flexible
      bending_xz_p: flexible      # in plane
      bending_xz_q: flexible
      bending_xy_p: flexible      # out of plane
      bending_xy_q: flexible
  - name: elbow                   # hinge 7, drive side: turned by cylinder 2 (the lever)
    type: spatial_hinge
    nodes: [fU1, fD7]
    axis: [0.0, 1.0, 0.0]
    deformations: {rotation: {role: released, name: elbow}}
  - name: elbow_joint             # hinge 7's compliance: drive side -> forearm
    type: spatial_hinge
    nodes: [fD7, fF0]
    axis: [0.0, 1.0, 0.0]
    spring: {stiffness: 1.5e5, damping: 275.0}   # N m/rad, N m s/rad (header)
    deformations: {rotation: flexible}
  - name: forearm                 # link 8: flexible, one element; elongation, torsion rigid
    type: spatial_beam
    nodes: [E, fF0, T, fF1]
    orientation: [0.0, 1.0, 0.0]
    material: {E: 210.0e9, nu: 0.3, rho: 7850.0}
    tube: {outer_diameter: 0.10, wall: 0.005}
    damping: 2.0e-4               # s
    deformations:
      bending_xz_p: flexible
      bending_xz_q: flexible
      bending_xy_p: flexible
      bending_xy_q: flexible
  - name: bracket_10              # rigid, massless, on hinge 5's drive side
    type: spatial_beam
    nodes: [S, fD5, Q1, fQ1]
  - name: bracket_11              # rigid, massless, on the upper arm at the shoulder
    type: spatial_beam
    nodes: [S, fU0, Q2, fQ2]
  - name: lever                   # rigid, massless, on hinge 7's drive side
    type: spatial_beam
    nodes: [E, fD7, R2, fR2]
masses:
  - {name: bearing, node: S, mass: 10.0}                       # m3 (paper)
  - {name: bearing_inertia, node: fC, inertia: [0.2, 0.2, 0.4]}  # kg m^2, our value
  - {name: end_effector, node: T, mass: 30.0}                  # m4 (paper)
  - {name: end_effector_inertia, node: fF1, inertia: [0.3, 0.3, 0.3]}  # kg m^2, our value
outputs:
  tip: T
task:
  # Straight tip line A -> B, trapezoidal velocity profile (paper Fig. 5). Our choice:
  # A is the reference configuration (e = 0); at B the base has turned e3 = 0.601 rad
  # while the shoulder rises 27.5 deg and the elbow closes 20 deg (strokes e1 = 0.110 m,
  # e2 = 0.094 m, peak 0.100 m), so base rotation and in-plane motion both take part.
  # Path length 1.281 m; peak tip speed 0.854 m/s, acceleration 1.71 m/s^2.
  tip: tip
  A: [2.070552, 0.0, 0.781150]    # m
  B: [1.400000, 0.960000, 1.300000]
  duration: 2.0                   # s
  t_acc: 0.5                      # s, acceleration (= deceleration) time
  n_linearizations: 13            # paper
  initial_disturbance: {e1: 0.0, e2: -0.01, e3: -0.005}   # m, m, rad (paper)
  # Tip deviation of the rigid mechanism for this disturbance, ours vs the paper's:
  # ours (dx, dy, dz) = (0.0181, -0.0104, 0.0408) m; paper (-0.098, -0.0022, -0.033) m.
