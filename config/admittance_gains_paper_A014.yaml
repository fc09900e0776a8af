# Admittance-shaping hip gains (Nagarajan et al. 2016, spec/admittance_shaping.md), written by
# admittance_synthesize. Units: K_theta N m/rad, K_omega N m s/rad, K_alpha kg m^2, omega_l0 rad/s.
admittance_gains: {K_theta: 6.579849687110537, K_omega: 1.3961659488550129, K_alpha: 0.27248781138693784, omega_l0: 12.159363788709083}
target_assistance_ratio: 0.14
feasible: true
margins:
  assistance_ratio: 0.14000000000002696
  resistance_ratio: 0.0
  gain_margin: 2.332759640485414
  stable: true
  clamped_exo_stable: true
  max_pole_real: -0.3097566474915643
  free_exo_max_pole_real: 118.64572243633455
  passivity_margin: -3.837207110293528e-05
  passive: true
  zeta_h: 0.12870221917444827
  zeta_heu: 0.07872043843483904
  omega_n_heu: 3.934894846247151
  zeta_change: 0.38835212834878835
  comfort: true
  peak_ratio: 1.8158143820441393
  omega_peak: 3.91
  ratio_at_4rad_s: 1.7486148280827407
  max_exo_torque_per_human_torque: 1.0295434039715436
  violations: []
continuation:
- {A_d: 0.0, A: 6.967684526158717e-05, R: 0.0, accepted: true, K_theta: 0.34417540567496535, K_omega: 0.3399257013991954,
  K_alpha: 0.011949499118006716, omega_l0: 52.24666385274614}
- {A_d: 0.01, A: 0.00999999999999992, R: 0.0, accepted: true, K_theta: 0.38582553842633605, K_omega: 0.552635988252838,
  K_alpha: 0.013578178285621505, omega_l0: 33.37403569012382}
- {A_d: 0.02, A: 0.020000000000000018, R: 0.0, accepted: true, K_theta: 0.36066124922238596, K_omega: 0.773297806003617,
  K_alpha: 0.01323750159617839, omega_l0: 26.917476316399515}
- {A_d: 0.03, A: 0.030000000000002053, R: 0.0, accepted: true, K_theta: 0.3455617963984827, K_omega: 0.9809184868548119,
  K_alpha: 0.013460618659364355, omega_l0: 22.504762171957758}
- {A_d: 0.04, A: 0.03999999999999986, R: 0.0, accepted: true, K_theta: 0.35164405041208274, K_omega: 1.1784360698195107,
  K_alpha: 0.013544387156674723, omega_l0: 19.94022825955857}
- {A_d: 0.05, A: 0.0499999999999971, R: 0.0, accepted: true, K_theta: 0.355917917336242, K_omega: 1.3652141873884793, K_alpha: 0.013864152864415193,
  omega_l0: 18.867882881420687}
- {A_d: 0.06, A: 0.060000000000000074, R: 0.0, accepted: true, K_theta: 0.34373454639963336, K_omega: 1.5420302263263903,
  K_alpha: 0.014448185045802458, omega_l0: 18.18771295843741}
- {A_d: 0.07, A: 0.0699999999999625, R: 0.0, accepted: true, K_theta: 0.3455443982661715, K_omega: 1.7099770717721232, K_alpha: 0.014718372861946194,
  omega_l0: 17.445282365750153}
- {A_d: 0.08, A: 0.07999999999999999, R: 0.0, accepted: true, K_theta: 0.37980296779902056, K_omega: 1.6349617495743007,
  K_alpha: 0.06990421998852608, omega_l0: 40.59767330345109}
- {A_d: 0.09, A: 0.08999999999999994, R: 0.0, accepted: true, K_theta: 0.44347955517816734, K_omega: 1.6807245128832435,
  K_alpha: 0.0917458500587604, omega_l0: 24.24590484828797}
- {A_d: 0.1, A: 0.09999999999997104, R: 0.0, accepted: true, K_theta: 0.4596975269952172, K_omega: 1.6489641706213007, K_alpha: 0.13194414527897705,
  omega_l0: 23.06158143457582}
- {A_d: 0.11, A: 0.11000000000000014, R: 0.0, accepted: true, K_theta: 1.0407470816557767, K_omega: 1.54248718025632, K_alpha: 0.18414916985994156,
  omega_l0: 16.88212245816976}
- {A_d: 0.12, A: 0.12000000000007693, R: 0.0, accepted: true, K_theta: 2.707590886564823, K_omega: 1.4980455035977338, K_alpha: 0.2168663980992856,
  omega_l0: 14.8575415851047}
- {A_d: 0.13, A: 0.13000000000000225, R: 0.0, accepted: true, K_theta: 5.586438610045583, K_omega: 1.4943053863415248, K_alpha: 0.21426052262109557,
  omega_l0: 14.705272892341}
- {A_d: 0.14, A: 0.14000000000002696, R: 0.0, accepted: true, K_theta: 6.579849687110537, K_omega: 1.3961659488550129, K_alpha: 0.27248781138693784,
  omega_l0: 12.159363788709083}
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
generated: admittance_synthesize, 2026-12-14T18:23:58
