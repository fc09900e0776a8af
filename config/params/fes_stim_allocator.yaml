# stim_allocator_node (exo_fes): (20)-(21), the §3.4 switching and the §8 output safety layer.
# §10 changes from the spec's suggested defaults: amps_per_unit_hip 0.4 (not 0.05), hip current limit 10 A (not 5),
# current slew 1000 A/s (not 100); and current_stop_factor 4 (1.5 trips during normal swing with 0.4 A/unit).
# topology: bidirectional (X2-style joint drives, 4 motors) | cable (the paper's rig: config/params/fes_stim_allocator_cable.yaml)
stim_allocator_node:
  ros__parameters:
    topology: bidirectional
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
    torque_feedback_gain: 0.0            # cable topology only (fes_stim_allocator_cable.yaml); joint drives: off
    torque_feedback_reference_lag: 0.0
    lead_time_constant: 0.0              # cable topology only (fes_stim_allocator_cable.yaml); joint drives: off
    lead_filter: 0.005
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
