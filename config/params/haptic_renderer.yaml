# Haptic renderer (exo_control haptic_renderer_node): desired interaction torque, spec/wecc.md §6, Table V.
haptic_renderer_node:
  ros__parameters:
    mode: transparency        # transparency (tau* = 0) | rendering (Table V spring-damper)
    hip_stance_k: 50.0        # [Nm/rad]
    hip_stance_c: 10.0        # [Nm s/rad]
    hip_swing_k: 30.0
    hip_swing_c: 6.0
    knee_stance_k: 30.0
    knee_stance_c: 6.0
    knee_swing_k: 25.0
    knee_swing_c: 5.0
    hip_q_star_deg: 25.0      # [deg]
    knee_q_star_deg: -45.0    # [deg]
    cutoff_hz: 5.0            # first-order low-pass (§10 item 17); 0 = off
    dt: 0.003                 # [s] nominal period (first sample)
    max_dt: 0.1               # [s] longest step the filter integrates at once
    stale_timeout: 0.05       # [s] gait_state older than this (vs. joint_states) is stale
    diagnostics_period: 1.0
