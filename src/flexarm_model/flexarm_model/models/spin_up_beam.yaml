# Spin-up of a flexible beam on a rigid hub (Simo and Vu-Quoc 1986; Kane, Ryan and
# Banerjee 1987), the standard benchmark of flexible multibody codes: a planar cantilever of
# length L = 10 m clamped to a hub of radius 0 turning about the z axis, no gravity (a
# horizontal plane), no damping, straight and at rest at t = 0.
#   L = 10 m, A = 4e-4 m^2, I = 2e-7 m^4, E = 7e10 Pa, rho = 3000 kg/m^3, i.e.
#   rhoA = 1.2 kg/m, EI = 1.4e4 N m^2, EA = 2.8e7 N (extensible: the elongations are
#   flexible, so the beam stretches under the centrifugal load, rhoA Omega^2 L^3 / (3 EA)
#   at the steady rate Omega).
# Hub angle theta (rad) is the actuator, prescribed by the spin-up profile
#   theta(t) = (Omega/Ts)(t^2/2 + (Ts/(2 pi))^2 (cos(2 pi t/Ts) - 1)) for t < Ts,
#   Omega (t - Ts/2) after, Ts = 15 s, Omega = 6 rad/s
# (drives below; flexarm simulate spin_up_beam --from-rigid --t-end 20). Outputs: the tip's
# position in the hub frame F0, whose second component is the transverse deflection, and
# its deflection from the rigid beam in the same axes.
# Eight planar beam elements of 1.25 m (meshed: beam.1 ... beam.8, nodes beam.1 ...
# beam.7): 24 flexible coordinates.
name: spin_up_beam
dim: 2
units: SI
gravity: [0.0, 0.0]
nodes:
  O:  {position: [0.0, 0.0], fixed: true}
  fO: {type: frame, fixed: true}
  F0: {type: frame}                # beam root frame, turns with the hub
  T:  {position: [10.0, 0.0]}      # tip
  fT: {type: frame}
elements:
  - name: hub
    type: planar_hinge
    nodes: [fO, F0]
    deformations: {rotation: {role: input, name: theta}}
  - name: beam
    type: planar_beam
    nodes: [O, F0, T, fT]
    elements: 8
    section: {EA: 2.8e7, EI: 1.4e4, rhoA: 1.2}
    deformations: {elongation: flexible, bending_p: flexible, bending_q: flexible}
drives:
  theta: {motion: spin_up, omega: 6.0, ts: 15.0}
outputs:
  tip: T                                       # world position (m)
  tip_in_hub: {point: T, frame: F0}            # (axial, transverse) in the hub frame (m)
  tip_deflection: {deflection: T, frame: F0}   # from the rigid beam, hub axes (m)
  hub_angle: {rotation: F0}                    # = theta (rad)
