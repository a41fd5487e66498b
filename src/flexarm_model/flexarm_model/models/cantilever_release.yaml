# Released cantilever, the scaling model of the sparse equations of motion: a planar
# clamped beam L = 1 m along x (EI = 100 N m^2, EA = 1e7 N, rhoA = 1 kg/m, no rotary
# inertia), no gravity, no damping, meshed into N equal planar beam elements (default
# N = 8; every elongation and bending deformation flexible: 3 N flexible coordinates).
# Initial state: STATIC under the transverse tip force Fy = -1 N (the load below, marked
# `release: true`: it acts in STATIC only, and is removed at t = 0, so the dynamics has no
# load and the beam vibrates freely about the straight configuration):
#   flexarm static cantilever_release                      # the deflected shape
#   flexarm simulate cantilever_release --t-end 1          # released from it
#   flexarm simulate cantilever_release --t-end 1 --set elements.beam.elements=64
#   flexarm modes cantilever_release --set elements.beam.elements=256
# References (Euler-Bernoulli, beta_n L = 1.8751, 4.6941, 7.8548, 10.9955, ...):
#   static tip deflection F L^3 / (3 EI) = -3.333333e-3 m (the geometrically nonlinear
#   STATIC gives -3.333296e-3 m at N = 8, 1e-5 relative at this load, F L^2 / EI = 0.01);
#   bending frequencies omega_n = (beta_n L)^2 sqrt(EI / (rhoA L^4)):
#   omega_1 = 35.160 rad/s (5.596 Hz), omega_2 = 220.35 rad/s (35.07 Hz);
#   tip deflection after the release, modal superposition of 30 modes:
#   v(0) = -3.333329e-3 m, v(0.5 s) = -8.897648e-4 m, v(1 s) = 2.588827e-3 m.
name: cantilever_release
dim: 2
units: SI
gravity: [0.0, 0.0]
nodes:
  O:   {position: [0.0, 0.0], fixed: true}
  fO:  {type: frame, fixed: true}
  tip: {position: [1.0, 0.0]}
  ftip: {type: frame}
elements:
  - name: beam
    type: planar_beam
    nodes: [O, fO, tip, ftip]
    elements: 8                       # N; on the command line: --set elements.beam.elements=N
    section: {EA: 1.0e7, EI: 100.0, rhoA: 1.0}
    deformations: {elongation: flexible, bending_p: flexible, bending_q: flexible}
masses: []
loads:
  - {node: tip, force: [0.0, -1.0], release: true,
     description: "holds the initial deflection in STATIC; removed at t = 0"}
outputs:
  tip: tip
