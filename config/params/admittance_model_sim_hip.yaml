# The simulated exoskeleton's hip (exo_sim, human_mode: cuffs) as the 1-DOF model of spec/admittance_shaping.md
# §1, for admittance_synthesize. Taken from the sim's own model (exo_sim SimConfig defaults + pinocchio CRBA of
# config/urdf/exo.urdf with the knee extended, measured with exo_sim.core.plant.ExoSim):
#   leg  = the person's thigh in the cuffs mode: inertia 0.30 kg m^2 about the hip, driven by the human
#          impedance K = 1000 N m/rad, B = 60 N m s/rad about its reference (so k_h, b_h are the human's);
#   exo  = rotor 1.87 (apparent, Table II) + exo thigh and shank about the hip 1.625 = 3.50 kg m^2;
#          viscous friction 4.58 N m s/rad (Table III, left hip; Coulomb 5 N m is outside the linear model);
#          gravity stiffness of the hanging exo leg 24.7 N m/rad (CRBA/gravity of the URDF);
#   cuff = 1905 N m/rad, 9.47 N m s/rad (the sim uses the paper's values).
model:
  I_h: 0.30
  b_h: 60.0
  k_h: 1000.0
  I_e: 3.50
  b_e: 4.58
  k_e: 24.7
  b_c: 9.47
  k_c: 1905.0
design:
  omega_f: 10.0
  w_R: 1.0
  epsilon: none          # the person's thigh on its 1000 N m/rad impedance is overdamped (zeta_h = 1.73): no
                         # resonant pair in the band, so the comfort bound (22) on a dominant pair is undefined
  passivity: true
  step: 0.01
  omega_l0_bounds: [1.0, 200.0]
