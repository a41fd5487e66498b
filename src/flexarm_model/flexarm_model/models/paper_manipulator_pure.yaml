# paper_manipulator WITH THE PAPER'S ACTUATORS: pure force and torque sources, no drive
# inertia (the only difference from paper_manipulator.yaml, which this file copies
# otherwise; test/e2e/test_servo.py checks that they stay the same apart from that).
# The sampled PD of eq. 19 is unstable on it at 500 Hz (spectral radius 4-7 per step:
# flexarm run refuses it); run it with the PD in the drives, `--controller servo`
# (docs/control.md), as the paper's SIMULINK loop closes it in continuous time.
#
# The flexible manipulator of the paper (reference/flexible-manipulator-paper.txt, Fig. 4)
# -- OUR RECONSTRUCTION. The paper's Table 1 (kinematic and dynamic properties of the
# links) is not in our copy, so every length, section and attachment point below is
# chosen by us (docs/paper-arm.md) and is NOT the paper's data. Taken from the paper:
# the topology (hinges 3, 5, 7; column 4; upper arm 6; forearm 8; brackets 10, 11;
# hydraulic cylinders 1, 2), the lumped masses m3 = 10 kg (bearing assembly, top of the
# column) and m4 = 30 kg (end effector), gravity -9.81 m/s^2 along z on every mass, one
# beam element per arm, elongations of both arms and torsion of the forearm rigid
# (5 + 4 = 9 flexible coordinates), the actuator coordinates e1, e2 (cylinder strokes,
# m) and e3 (base rotation, rad), the straight-line task with a trapezoidal velocity
# profile and the initial disturbances de1 = 0, de2 = -0.01 m, de3 = -0.005 rad.
#
# Geometry (reference configuration = task configuration A; all e = 0 there), in the
# vertical x-z plane of the arm, in m:
#   S  shoulder (hinge 5) on the base axis at the top of the column, height 0.6 m. The
#      column (link 4) is rigid and turns about its own (z) axis, so it is represented by
#      its frame fC only (shared by hinges 3 and 5); S and the cylinder-1 pivot P1 lie on
#      the axis and are therefore fixed points. This saves the column's nodes.
#   upper arm 6: S -> E, L1 = 1.2 m, elevated 35 deg:  E = S + L1 (cos 35, 0, sin 35)
#   forearm 8:   E -> T, L2 = 1.2 m, at -25 deg:       T = E + L2 (cos 25, 0, -sin 25)
#   with u, n (v, w) the unit vectors along and normal (upwards) to the upper arm
#   (forearm) in the x-z plane:
#   P1 = (0, 0, 0.15)              cylinder 1 lower pivot on the column, 0.45 m below S
#   Q1 = S + 0.45 u - 0.15 n       bracket 10 below the upper arm: cylinder 1 upper pivot
#   Q2 = S + 0.25 u + 0.18 n       bracket 11 above the upper arm: cylinder 2 lower pivot
#   R2 = E - 0.25 v + 0.10 w       lever on the forearm behind the elbow: cylinder 2 upper
#   (coordinates rounded to 1 um; element lengths follow from them.)
#   Cylinder 1 (0.741 m at A) lifts the upper arm (it pushes, about 3.3 kN holding force
#   at A); cylinder 2 (0.916 m at A) runs above the upper arm and turns the forearm
#   (it pulls, about -1.5 kN). Moment arms about the shoulder / elbow stay between
#   0.18 and 0.28 m along the task, far from aligned (singular) configurations.
#
# Sections (our choice; steel E = 210 GPa, nu = 0.3, rho = 7850 kg/m^3):
#   upper arm: tube D = 120 mm, wall 6 mm: A = 2.14885e-3 m^2, I = 3.50048e-6 m^4,
#     EI = 7.35100e5 N m^2, GJ = 5.65461e5 N m^2, EA = 4.51258e8 N, rhoA = 16.868 kg/m
#   forearm:   tube D = 100 mm, wall 5 mm: A = 1.49226e-3 m^2, I = 1.68812e-6 m^4,
#     EI = 3.54504e5 N m^2, GJ = 2.72696e5 N m^2, EA = 3.13374e8 N, rhoA = 11.714 kg/m
#   brackets, lever and cylinders: rigid and massless; cylinders are slider-truss
#   elements whose elongations are the actuator inputs e1, e2.
#   Bearing assembly: 10 kg at S plus a polar inertia 0.4 kg m^2 about z on the column
#   frame (our value: 10 kg at a 0.2 m radius of gyration) so that the base rotation
#   has some inertia of its own. End effector: 30 kg at T plus 0.3 kg m^2 about every
#   axis on the tip frame (our value: 0.1 m radius of gyration). Total mass 74.3 kg.
#   Structural damping (our value): stiffness proportional, sigma_d = alpha S eps_dot
#   with alpha = 2e-4 s on both arms, i.e. damping ratio alpha omega / 2 = 0.66 % in the
#   lowest mode, rising with frequency so that the stiff high modes of the one-element
#   arms (up to about 580 Hz) die out instead of ringing through a simulation.
#   Drive inertia (our addition; the paper's actuators are pure force sources without
#   dynamics): the actuators' own drives add kinetic energy m_d e_dot^2 / 2 on their
#   coordinates, m_d = 600 kg on e1 and e2 (e.g. a 1.5e-3 kg m^2 motor rotor on a
#   10 mm lead screw: 1.5e-3 (2 pi / 0.01)^2 = 592 kg) and 60 kg m^2 on e3 (a
#   6e-3 kg m^2 rotor through a 100:1 gear). They carry no weight and do not change
#   the constrained modes (actuators locked). Why: without them the actuators of this
#   arm see only a few kg (e1, e2) and 0.5 kg m^2 (e3) at high frequency (the beam
#   ends and the bearing), against M0ee = 2300, 690 and 170 behind the PD gains of
#   eq. 20-21, so the collocated PD sampled at 500 Hz (zero-order hold) is violently
#   unstable (spectral radius 4-7 per step; in continuous time, as in the paper's
#   SIMULINK run, it is stable). With these drive inertias it is stable at every
#   linearization point (spectral radius about 0.96); docs/results.md has the numbers.
# Resulting lowest constrained natural frequency (actuators locked, static equilibrium
# under gravity, eigenvalues of K_eps against the eps-eps block of Mbar): 10.46 Hz at A
# (out of plane: upper-arm torsion with lateral bending), 16.66 Hz in plane; 11.05 Hz
# and 18.69 Hz at B. Static tip sag at A under gravity (actuators locked): 0.98 mm.
#
# q = (e1, e2, e3, eps): the cylinders are listed first for that order.
name: paper_manipulator_pure
description: >-
  paper_manipulator with the paper's actuators: pure force and torque sources
  (no drive inertia); for the servo-drive mode (controller servo).
dim: 3
units: SI
gravity: [0.0, 0.0, -9.81]
nodes:
  S:   {position: [0.000000, 0.000000, 0.600000], fixed: true}   # shoulder, on the base axis
  P1:  {position: [0.000000, 0.000000, 0.150000], fixed: true}   # cylinder 1 pivot on the column
  fB:  {type: frame, fixed: true}                                # ground frame
  fC:  {type: frame}                                             # column (link 4)
  fU0: {type: frame}                                             # upper arm at the shoulder
  E:   {position: [0.982982, 0.000000, 1.288292]}                # elbow
  fU1: {type: frame}                                             # upper arm at the elbow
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
    deformations: {elongation: {role: input, name: e1}}           # m
  - name: cylinder_2              # actuator 2: turns the forearm
    type: slider_truss
    nodes: [Q2, R2]
    deformations: {elongation: {role: input, name: e2}}           # m
  - name: base                    # hinge 3: vertical axis, torque driven
    type: spatial_hinge
    nodes: [fB, fC]
    axis: [0.0, 0.0, 1.0]
    deformations: {rotation: {role: input, name: e3}}           # rad
  - name: shoulder                # hinge 5: horizontal axis, passive
    type: spatial_hinge
    nodes: [fC, fU0]
    axis: [0.0, 1.0, 0.0]
    deformations: {rotation: {role: released, name: shoulder}}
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
  - name: elbow                   # hinge 7: parallel to hinge 5, passive
    type: spatial_hinge
    nodes: [fU1, fF0]
    axis: [0.0, 1.0, 0.0]
    deformations: {rotation: {role: released, name: elbow}}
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
  - name: bracket_10              # rigid, massless, on the upper arm at the shoulder
    type: spatial_beam
    nodes: [S, fU0, Q1, fQ1]
  - name: bracket_11              # rigid, massless, on the upper arm at the shoulder
    type: spatial_beam
    nodes: [S, fU0, Q2, fQ2]
  - name: lever                   # rigid, massless, on the forearm behind the elbow
    type: spatial_beam
    nodes: [E, fF0, R2, fR2]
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
