# Model of the leg-exoskeleton coupling for admittance_synthesize (spec/admittance_shaping.md §1.2, Appendix A of
# Nagarajan et al. 2016): 65 kg / 165 cm male, knee extended; modified Honda SMA exoskeleton. Per hip.
model:
  I_h: 3.38      # [kg m^2] leg about the hip
  b_h: 3.5       # [N m s/rad]
  k_h: 54.7      # [N m/rad] incl. linearised gravity
  I_e: 0.01178   # [kg m^2] exoskeleton arm
  b_e: 0.345     # [N m s/rad]
  k_e: 0.339     # [N m/rad]
  b_c: 9.47      # [N m s/rad] cuff + soft tissue
  k_c: 1905.0    # [N m/rad]
# Choices of (28) the paper leaves open; these are the spec's suggestions (§9). Command-line flags override.
design:
  omega_f: 10.0          # [rad/s] band of the assistance/resistance ratios
  w_R: 1.0               # weight of the resistance ratio
  epsilon: 0.4           # comfort bound (22); none disables
  passivity: true        # enforce (17)
  step: 0.01             # continuation step of the target assistance
  omega_l0_bounds: [1.0, 200.0]
