# Admittance-shaping hip gains (Nagarajan et al. 2016, spec/admittance_shaping.md), written by
# admittance_synthesize. Units: K_theta N m/rad, K_omega N m s/rad, K_alpha kg m^2, omega_l0 rad/s.
admittance_gains: {K_theta: 0.34417540567496535, K_omega: 0.3399257013991954, K_alpha: 0.011949499118006716, omega_l0: 52.24666385274614}
target_assistance_ratio: 0.0
feasible: true
margins:
  assistance_ratio: 6.967684526158717e-05
  resistance_ratio: 0.0
  gain_margin: 10569.191060414707
  stable: true
  clamped_exo_stable: true
  max_pole_real: -0.5177838834658727
  free_exo_max_pole_real: 0.9914694149858546
  passivity_margin: -3.8371869164499124e-05
  passive: true
  zeta_h: 0.12870221917444827
  zeta_heu: 0.12870802465576928
  omega_n_heu: 4.022933961193874
  zeta_change: 4.510785717796719e-05
  comfort: true
  peak_ratio: 1.0000295401405386
  omega_peak: 3.955
  ratio_at_4rad_s: 1.0000400234684435
  max_exo_torque_per_human_torque: 0.09920980219800792
  violations: []
continuation:
- {A_d: 0.0, A: 6.967684526158717e-05, R: 0.0, accepted: true, K_theta: 0.34417540567496535, K_omega: 0.3399257013991954,
  K_alpha: 0.011949499118006716, omega_l0: 52.24666385274614}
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
generated: admittance_synthesize, 2026-12-14T18:24:11
