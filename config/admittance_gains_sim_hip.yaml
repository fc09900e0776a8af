# Admittance-shaping hip gains (Nagarajan et al. 2016, spec/admittance_shaping.md), written by
# admittance_synthesize. Units: K_theta N m/rad, K_omega N m s/rad, K_alpha kg m^2, omega_l0 rad/s.
admittance_gains: {K_theta: 42.84748194477059, K_omega: -9.182331884175516, K_alpha: 1.349659039982487, omega_l0: 88.14342393617795}
target_assistance_ratio: 0.05
feasible: true
margins:
  assistance_ratio: 0.04999999999999975
  resistance_ratio: 0.0
  gain_margin: 54.57912925732747
  stable: true
  clamped_exo_stable: true
  max_pole_real: -9.349705368919349
  free_exo_max_pole_real: 1.120328651914084
  passivity_margin: -7.541088923196317e-05
  passive: true
  zeta_h: 1.7320508075688772
  zeta_heu: 0.9241631930241202
  omega_n_heu: 74.13317680145097
  zeta_change: 0.4664341317323801
  comfort: true
  peak_ratio: 1.0186639837910998
  omega_peak: 0.0
  ratio_at_4rad_s: 1.035747602518289
  max_exo_torque_per_human_torque: 0.12504234312829612
  violations: []
continuation:
- {A_d: 0.0, A: 7.795191816147079e-05, R: 1.1148443063442506e-19, accepted: true, K_theta: 24.796683825455418, K_omega: -16.93231654117549,
  K_alpha: 1.7456488141353685, omega_l0: 69.81310060951536}
- {A_d: 0.01, A: 0.009999999999999967, R: 0.0, accepted: true, K_theta: 28.116073581815805, K_omega: -15.482422966967171,
  K_alpha: 1.6101543134959126, omega_l0: 72.94812165043024}
- {A_d: 0.02, A: 0.020000000000000052, R: 0.0, accepted: true, K_theta: 31.11777779236534, K_omega: -13.508579289772621,
  K_alpha: 1.5532244411355718, omega_l0: 76.74763730589602}
- {A_d: 0.03, A: 0.02999999999999925, R: 0.0, accepted: true, K_theta: 34.41642188238172, K_omega: -11.767175791290882,
  K_alpha: 1.487558314953674, omega_l0: 80.99302563460999}
- {A_d: 0.04, A: 0.039999999999997995, R: 0.0, accepted: true, K_theta: 38.102340377079074, K_omega: -10.203906814183062,
  K_alpha: 1.4264643368154042, omega_l0: 85.24488913070216}
- {A_d: 0.05, A: 0.04999999999999975, R: 0.0, accepted: true, K_theta: 42.84748194477059, K_omega: -9.182331884175516, K_alpha: 1.349659039982487,
  omega_l0: 88.14342393617795}
model: {I_h: 0.3, b_h: 60.0, k_h: 1000.0, I_e: 3.5, b_e: 4.58, k_e: 24.7, b_c: 9.47, k_c: 1905.0}
design_settings:
  omega_f: 10.0
  n_freq: 2001
  w_R: 1.0
  epsilon: null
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
generated: admittance_synthesize, 2026-12-14T18:26:39
