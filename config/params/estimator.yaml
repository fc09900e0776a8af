# Interaction-torque estimator (exo_estimation estimator_node). spec/wecc.md §3.4, §10 items 2, 4, 10.
estimator_node:
  ros__parameters:
    mode: whole_body           # whole_body: (15) single stance, (19) double stance | simplified: per-leg (20)
    gamma_zero: false          # (19) with gamma = 0 (no horizontal GRF sensing; the paper's Fig. 10 option)
    lowpass_hz: 10.0           # [Hz] first-order low-pass on the estimate, 0 = off. NOT in the paper: the WECC loop
                               #      at 333 Hz with a one-cycle delay needs it with Table IV (DESIGN.md)
    max_gap: 0.1               # [s] a longer gap between samples restarts the low-pass
    stale_timeout: 0.05        # [s] imu / foot forces / gait_state further than this from joint_states = stale
    gamma_max: 1.0             # |gamma| clip of (18), as in gait_state.yaml
    urdf_path: ""              # "" = exo_config's urdf/exo.urdf
    thigh_length: [0.39, 0.39] # [m] hip -> knee (left, right), per subject
    shank_length: [0.40, 0.40] # [m] knee -> ankle (left, right)
    diagnostics_period: 1.0    # [s]
