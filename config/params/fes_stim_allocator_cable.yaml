# stim_allocator_node for the paper's rig: antagonistic cable pairs with pretension (8 motors, pull only).
# Same limits as fes_stim_allocator.yaml; pass this file instead of it.
stim_allocator_node:
  ros__parameters:
    topology: cable
    k_e: 0.8
    k_m_left_quadriceps: 10.0
    k_m_left_hamstrings: 10.0
    k_m_right_quadriceps: 10.0
    k_m_right_hamstrings: 10.0
    amps_per_unit_hip: 0.4
    amps_per_unit_knee: 1.0
    torque_per_amp_hip: 4.0
    torque_per_amp_knee: 4.0
    hysteresis_pw: 0.0
    dwell: 0.0
    pretension_current: 0.2
    sync_current_max: 1.0
    lead_adds_pretension: true
    # Issue 6 follow-up, the spec's cable response lag T_c = 20 ms: the hip rows of (11) (α = 20, k1 = 0.4 in
    # degrees, 0.32 A/unit) keep ~17° phase margin (34° on the joint drives), saturate in swing into a ~5 Hz
    # ±I_max limit cycle and trip S3 (after 22 s at 0.8 mph). A lead (1 + T_lead s)/(1 + T_f s) with
    # T_lead = T_c on the joint current command, applied before the ±I_max clamp so that it still acts when the
    # hip command saturates, removes it. The load-cell torque feedback (torque_feedback_gain) was tried first: it
    # shortens the small-signal lag but has no headroom while the command sits at I_max, and alone or with the
    # lead it still tripped S3 at 0.8 mph (seeds 0 and 9): off. Measured: exo_fes/README.md "Cable topology".
    lead_time_constant: 0.02
    lead_filter: 0.005
    torque_feedback_gain: 0.0
    torque_feedback_reference_lag: 0.0
    safety:
      watchdog: 0.01
      current_max_hip: 10.0
      current_max_knee: 5.0
      current_slew: 1000.0
      current_stop_factor: 4.0
      current_stop_hold: 0.05
      stim_current: 80.0
      stim_frequency: 60.0
      pw_max_left_quadriceps: 300.0
      pw_max_left_hamstrings: 300.0
      pw_max_right_quadriceps: 300.0
      pw_max_right_hamstrings: 300.0
      pw_min: 20.0
      knee_flexion_min_deg: -5.0
      knee_flexion_max_deg: 90.0
      hip_min_deg: -30.0
      hip_max_deg: 50.0
      angle_margin_deg: 5.0
      error_max_deg: 30.0
      error_hold: 0.2
      tension_max: 300.0
      tension_min_valid: -20.0
      knee_torque_sensor_max: 400.0
