# "Simplified" baseline controller (exo_control simplified_node). spec/wecc.md §5.1, §10 item 19.
# Pair it with the estimator in simplified mode (per-leg estimate (20)).
simplified_node:
  ros__parameters:
    dt: 0.003
    m_virt_single: [2.0, 0.7, 0.5, 0.7, 0.5]    # Table IV (only thigh/shank entries are used)
    m_virt_double: [3.5, 1.2, 0.87, 1.2, 0.87]
    m_virt_blend_time: 0.0
    tau_max: 80.0                               # [Nm] actuator saturation
    qd_max: 3.0                                 # [rad/s] reported only, not enforced (App. A has no limits)
    rotor_inertia: 1.87                         # [kg m^2] G in the forward model (§10 item 25)
    friction_coulomb: [5.01, 4.30, 3.26, 4.45]
    friction_viscous: [4.58, 3.25, 4.67, 5.16]
    friction_smoothing_velocity: 0.02
    friction_sign_mode: tanh
    friction_scale: 1.0
    fallback_decay_time: 0.05
    stale_timeout: 0.05
    use_desired: true
    urdf_path: ""
    thigh_length: [0.39, 0.39]
    shank_length: [0.40, 0.40]
    diagnostics_period: 1.0
