# WECC virtual-mass QP controller (exo_control wecc_node). spec/wecc.md §4, §10. Loaded by the node
# (--params-file) and by exo_control.core.pipeline.ControlPipeline (batch mode), so both run the same numbers.
wecc_node:
  ros__parameters:
    dt: 0.003                                   # [s] control period (§10 item 16)
    m_virt_single: [2.0, 0.7, 0.5, 0.7, 0.5]    # Table IV single stance [backpack, thigh L, shank L, thigh R, shank R]
    m_virt_double: [3.5, 1.2, 0.87, 1.2, 0.87]  # Table IV double stance
    m_virt_blend_time: 0.0                      # [s] §10 item 9; 0 = discrete switch as in the paper
    tau_max: 80.0                               # [Nm] (25)
    p_max: 100.0                                # [W] (26)
    qd_max: 3.0                                 # [rad/s] (27): the paper's QP value (hardware peak 3.2)
    eps_v: 0.001                                # [rad/s] P_max / max(|qd|, eps_v) (§10 item 13)
    eps_tau: 1.0e-06                            # cost regularization on tau (§10 item 15)
    friction_coulomb: [5.01, 4.30, 3.26, 4.45]  # c0 [Nm], Table III, paper mapping, joint order LH LK RH RK
    friction_viscous: [4.58, 3.25, 4.67, 5.16]  # c1 [Nm s/rad]
    friction_smoothing_velocity: 0.02           # [rad/s] sign(qd) ~ tanh(qd / v) (§10 item 12)
    friction_sign_mode: tanh                    # tanh | intent
    friction_scale: 1.0                         # fraction of the friction model compensated
    use_rotor_inertia: true                     # G = 1.87 on the joint diagonal of M in (24)
    velocity_slack: fallback                    # off | fallback | always (§10 item 14)
    slack_weight: 1.0e+06
    fallback_decay_time: 0.05                   # [s] hold-and-decay of the last feasible torque
    osqp_eps_abs: 1.0e-05
    osqp_eps_rel: 1.0e-05
    osqp_max_iter: 4000
    osqp_polish: false                          # osqp 1.1.3 prints to stdout on every unpolished solve
    osqp_time_limit: 0.0                        # [s] 0 = none
    stale_timeout: 0.05                         # [s] inputs older than this (vs. the joint_states stamp) are stale
    use_desired: true                           # false: tau*_int = 0 without a haptic_renderer_node
    urdf_path: ""                               # "" = exo_config's urdf/exo.urdf
    thigh_length: [0.39, 0.39]                  # [m] left, right
    shank_length: [0.40, 0.40]                  # [m]
    rotor_inertia: 1.87                         # [kg m^2] apparent rotor inertia per joint (Table II)
    diagnostics_period: 1.0                     # [s]
