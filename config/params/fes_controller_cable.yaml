# fes_controller_node (exo_fes) for the paper's rig (antagonistic cable pairs, with fes_stim_allocator_cable.yaml):
# the same as fes_controller.yaml except robust_norm and stride_fade_in_cycles (why: below). Laws (11), (15)-(18).
# Defaults = spec/hybrid_fes.md §3.6 gains and §9 decisions (angles in degrees for (6)-(11), SI for (15)-(18),
# sign-based switching, K2 = 14), with the §10 change: k8_knee_command_unit = si. Every value is logged at start-up.
# Floats must stay floats (write 14.0, not 14): parameters are typed.
fes_controller_node:
  ros__parameters:
    reference: normative           # normative (spec §4 table) | sim_gait (the simulator's own gait, fes_sim.launch.yaml)
    sim_params_file: ""            # reference=sim_gait: simulator params file ('' = its defaults)
    speed_mph: 0.8                 # reference for 0.5 or 0.8 mph (spec §4)
    stride_period: 0.0             # [s] 0 = spec default (2.0 s at 0.8 mph, 3.1 s at 0.5 mph)
    trajectory_indexing: time      # time (paper) | phase
    trajectory_harmonics: 8
    kinematic_delay: 0.5           # S9 [s] stimulation off until then, then the kinematic loop
    stiffness_delay: 2.0           # S9 [s] after the kinematic loop, the stiffness loop
    stiffness_enabled: true
    alpha: 20.0
    k1: 0.4
    k2: 0.35
    k3: 0.002
    k4: 0.0001
    k5: 0.05
    kin_angle_unit: deg
    switching: sign
    sat_eps_r: 0.5
    # Mid-run on the cable rig (exo_fes/README.md "Cable topology"): with the paper's shared norm of (11), one
    # knee's delayed-muscle error (~20°, ‖z_κ‖ ≈ 600) adds ~12 A through k4‖z_κ‖² to the OTHER leg's hip while that
    # hip sits at I_max; through the 20 ms cable lag its raw command passes I_stop for > 50 ms (S3 stop: 0.8 mph
    # seed 2 at 95 s, seed 5 at 131 s). The hip-fixed rig's legs are mechanically independent (§2.4), so each
    # leg's rows use that leg's own norm (no stop in those runs; hip RMS +0.2°).
    robust_norm: leg
    # Start-up on the cable rig (issue 6, exo_fes/README.md "Cable topology"): during the S9 treadmill
    # ramp (5 cycles) a full-speed stride against the slow belt puts the raw hip commands of (11) at 40-50 A in
    # cycles 2-4 (≤ 38 A after the ramp); through the 20 ms cable lag they pass I_stop = 40 A for > 50 ms and S3
    # stops the run (0.8 mph seed 100 at 2.3 s; seed 0 had 50 ms over at 4 s). The reference's stride therefore
    # fades in from the measured posture over the same 5 cycles: q_d = q_0 + s (q_ref − q_0), s: 0 → 1 (raw hip
    # command ≤ 25 A in the ramp). The stiffness loop is not the cause: with it off the same seed trips at 2.28 s.
    stride_fade_in_cycles: 5.0
    k6: 0.05
    k7: 6.5
    k8: 0.05
    k7_form: norm
    k8_knee_command_unit: si
    sat_eps_es: 0.05
    stiffness_k1: 10.0
    stiffness_k2: 14.0
    stiffness_harmonics: 30
    stiffness_clock: time
    stiffness_period: 2.0
    anti_windup: false
    es_max: 50.0
    delay_compensation: none
    ff_lead: 0.08
    ff_gain: 0.7
    ff_feedback_scale: 1.0
    ff_k_m: 10.0
    ff_pw_threshold: 50.0
    ff_pw_saturation: 400.0
    ff_tau_max_extension: 40.0
    ff_tau_max_flexion: 25.0
    ff_predictor: 0.06
    ff_hip: false
    ff_hip_units_per_nm: 0.5
    thigh_mass: 8.0
    thigh_length: 0.429
    thigh_com: 0.186
    thigh_inertia: 0.134
    shank_mass: 4.97
    shank_com: 0.255
    shank_inertia: 0.121
    knee_damping: 0.5
    hip_damping: 1.0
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
