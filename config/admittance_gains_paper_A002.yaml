# Admittance-shaping hip gains (Nagarajan et al. 2016, spec/admittance_shaping.md), written by
# admittance_synthesize. Units: K_theta N m/rad, K_omega N m s/rad, K_alpha kg m^2, omega_l0 rad/s.
admittance_gains: {K_theta: 0.36066124922238596, K_omega: 0.773297806003617, K_alpha: 0.01323750159617839, omega_l0: 26.917476316399515}
target_assistance_ratio: 0.02
feasible: true
margins:
  assistance_ratio: 0.020000000000000018
  resistance_ratio: 0.0
  gain_margin: 7.962608044567312
  stable: true
  clamped_exo_stable: true
  max_pole_real: -0.4529421511981062
  free_exo_max_pole_real: 44.62918433976711
  passivity_margin: -3.8371952017748735e-05
  passive: true
  zeta_h: 0.12870221917444827
  zeta_heu: 0.11258258843570886
  omega_n_heu: 4.023198946582777
  zeta_change: 0.12524749644674116
  comfort: true
  peak_ratio: 1.1412695353074285
  omega_peak: 3.97
  ratio_at_4rad_s: 1.1432403010221843
  max_exo_torque_per_human_torque: 0.25665121901124655
  violations: []
continuation:
- {A_d: 0.0, A: 6.967684526158717e-05, R: 0.0, accepted: true, K_theta: 0.34417540567496535, K_omega: 0.3399257013991954,
  K_alpha: 0.011949499118006716, omega_l0: 52.24666385274614}
- {A_d: 0.01, A: 0.00999999999999992, R: 0.0, accepted: true, K_theta: 0.38582553842633605, K_omega: 0.552635988252838,
  K_alpha: 0.013578178285621505, omega_l0: 33.37403569012382}
- {A_d: 0.02, A: 0.020000000000000018, R: 0.0, accepted: true, K_theta: 0.36066124922238596, K_omega: 0.773297806003617,
  K_alpha: 0.01323750159617839, omega_l0: 26.917476316399515}
model: {I_h: 3.38, b_h: 3.5, k_h: 54.7, I_e: 0.01178, b_e: 0.345, k_e: 0.339, b_c: 9.47, k_c: 1905.0}
design_settings:
  omega_f: 10.0
  n_freq: 2001
  w_R: 1.0
  epsilon: 0.4
  passivity: true
  passivity_tol: 1.0e-09
  omega_l0_bounds: [1.0, 200.0]
  step: 0.01
  tol_A: 0.001
  tol_R: 0.001
  fatol: 1.0e-10
  xatol: 1.0e-08
  maxfev: 6000
  restarts: true
  x0: null
generated: admittance_synthesize, 2026-12-14T18:24:04
