# Admittance-shaping hip gains (Nagarajan et al. 2016, spec/admittance_shaping.md), written by
# admittance_synthesize. Units: K_theta N m/rad, K_omega N m s/rad, K_alpha kg m^2, omega_l0 rad/s.
admittance_gains: {K_theta: 192.71766361224113, K_omega: -3.5585602386325683, K_alpha: 0.5976203319031228, omega_l0: 139.7826289815655}
target_assistance_ratio: 0.3
feasible: true
margins:
  assistance_ratio: 0.29999999999999655
  resistance_ratio: 0.0
  gain_margin: 5.426820798371224
  stable: true
  clamped_exo_stable: true
  max_pole_real: -6.64212446250818
  free_exo_max_pole_real: 6.3018836484174745
  passivity_margin: -8.566289411787027e-05
  passive: true
  zeta_h: 1.7320508075688772
  zeta_heu: 0.7797098813327754
  omega_n_heu: 126.9675802399821
  zeta_change: 0.5498342901227109
  comfort: true
  peak_ratio: 1.256859928872017
  omega_peak: 6.96
  ratio_at_4rad_s: 1.2712467793583868
  max_exo_torque_per_human_torque: 0.25910431102313514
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
- {A_d: 0.06, A: 0.05999999999999962, R: 0.0, accepted: true, K_theta: 47.832461256383745, K_omega: -8.306772805737832,
  K_alpha: 1.2749070526359572, omega_l0: 91.28404502011193}
- {A_d: 0.07, A: 0.07000000000000137, R: 0.0, accepted: true, K_theta: 52.69022791714336, K_omega: -7.352076166765402, K_alpha: 1.2167057396318757,
  omega_l0: 95.1101002783516}
- {A_d: 0.08, A: 0.0800000000000001, R: 0.0, accepted: true, K_theta: 58.50863146208885, K_omega: -6.638617981624844, K_alpha: 1.1748871162034829,
  omega_l0: 97.6955134536858}
- {A_d: 0.09, A: 0.08999999999999705, R: 0.0, accepted: true, K_theta: 64.28959362715412, K_omega: -6.068975568634437, K_alpha: 1.1230733493490468,
  omega_l0: 100.60110547810814}
- {A_d: 0.1, A: 0.10000000000000045, R: 0.0, accepted: true, K_theta: 70.18601143528339, K_omega: -5.58548117513449, K_alpha: 1.0740273021909246,
  omega_l0: 103.42306407053621}
- {A_d: 0.11, A: 0.11000000000000125, R: 0.0, accepted: true, K_theta: 76.40033754876946, K_omega: -5.186319587394105, K_alpha: 1.0333992259109341,
  omega_l0: 106.92371162146163}
- {A_d: 0.12, A: 0.11999999999999966, R: 0.0, accepted: true, K_theta: 82.41956707051301, K_omega: -4.876593995290893, K_alpha: 0.9837335054352732,
  omega_l0: 109.78260897814377}
- {A_d: 0.13, A: 0.12999999999999737, R: 0.0, accepted: true, K_theta: 88.45479019797365, K_omega: -4.576644988976344, K_alpha: 0.9414981314083638,
  omega_l0: 112.3164746905016}
- {A_d: 0.14, A: 0.14, R: 0.0, accepted: true, K_theta: 94.91312194489622, K_omega: -4.41247401655245, K_alpha: 0.9053561205962833,
  omega_l0: 112.6148629833998}
- {A_d: 0.15, A: 0.14999999999999988, R: 0.0, accepted: true, K_theta: 101.11027496564282, K_omega: -4.272724471557611,
  K_alpha: 0.8635957360873017, omega_l0: 112.78697600724337}
- {A_d: 0.16, A: 0.15999999999999917, R: 0.0, accepted: true, K_theta: 107.89084908636545, K_omega: -4.223498787148211,
  K_alpha: 0.8364895091964195, omega_l0: 112.1576733400299}
- {A_d: 0.17, A: 0.17000000000000146, R: 0.0, accepted: true, K_theta: 114.57676709816694, K_omega: -4.174251496647544,
  K_alpha: 0.8116787996210564, omega_l0: 111.6559389144281}
- {A_d: 0.18, A: 0.18, R: 0.0, accepted: true, K_theta: 121.0815235864942, K_omega: -4.132578470930216, K_alpha: 0.7854272164673974,
  omega_l0: 110.64381852073804}
- {A_d: 0.19, A: 0.19000000000000167, R: 0.0, accepted: true, K_theta: 127.4208445568411, K_omega: -4.078061879921119, K_alpha: 0.7582698635088306,
  omega_l0: 112.19033118648372}
- {A_d: 0.2, A: 0.20000000000000026, R: 0.0, accepted: true, K_theta: 133.96547394187067, K_omega: -4.051456175348483, K_alpha: 0.7403772212241422,
  omega_l0: 112.66661058933686}
- {A_d: 0.21, A: 0.20999999999999996, R: 0.0, accepted: true, K_theta: 140.4530219649517, K_omega: -4.0042982056306275,
  K_alpha: 0.7280425041158287, omega_l0: 113.79593184441089}
- {A_d: 0.22, A: 0.2199999999999957, R: 0.0, accepted: true, K_theta: 146.87085397255584, K_omega: -3.961849158038036, K_alpha: 0.7173868875452125,
  omega_l0: 115.07788769805609}
- {A_d: 0.23, A: 0.22999999999999998, R: 0.0, accepted: true, K_theta: 152.8573815078807, K_omega: -3.8821131096127153,
  K_alpha: 0.7010259766193438, omega_l0: 117.52543371469783}
- {A_d: 0.24, A: 0.23999999999999994, R: 0.0, accepted: true, K_theta: 158.6914380271349, K_omega: -3.8103286559473375,
  K_alpha: 0.6825978808803125, omega_l0: 120.21294080381242}
- {A_d: 0.25, A: 0.25, R: 0.0, accepted: true, K_theta: 164.51153290958743, K_omega: -3.7480408302573283, K_alpha: 0.6667112740289549,
  omega_l0: 123.06253138148115}
- {A_d: 0.26, A: 0.25999999999999784, R: 0.0, accepted: true, K_theta: 170.10355561021444, K_omega: -3.7318607313240513,
  K_alpha: 0.6389714495953593, omega_l0: 126.65440870821155}
- {A_d: 0.27, A: 0.270000000000003, R: 0.0, accepted: true, K_theta: 175.9452066339216, K_omega: -3.7987669229324323, K_alpha: 0.6106540244930233,
  omega_l0: 129.91080901637284}
- {A_d: 0.28, A: 0.2799999999999999, R: 0.0, accepted: true, K_theta: 181.6081511657191, K_omega: -3.7113324771267724, K_alpha: 0.6060330630191177,
  omega_l0: 133.05743117492136}
- {A_d: 0.29, A: 0.29000000000000004, R: 0.0, accepted: true, K_theta: 187.18580092229132, K_omega: -3.654833051855154,
  K_alpha: 0.5971844099507848, omega_l0: 136.2473847217858}
- {A_d: 0.3, A: 0.29999999999999655, R: 0.0, accepted: true, K_theta: 192.71766361224113, K_omega: -3.5585602386325683,
  K_alpha: 0.5976203319031228, omega_l0: 139.7826289815655}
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
generated: admittance_synthesize, 2026-12-14T19:22:09
