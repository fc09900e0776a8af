# Admittance-shaping hip controller (exo_control admittance_node; spec/admittance_shaping.md §7).
# Default gains: the A_d = 0.05 design for the paper's leg and 0.012 kg m^2 exo (spec §3.5), the level tested on
# people in the paper. For another exo or assistance level run admittance_synthesize and set gains_file.
admittance_node:
  ros__parameters:
    rate: 1000.0                 # [Hz] must equal the joint_states rate (333 also stable, spec §7)
    gains_file: ""               # e.g. config/admittance_gains_paper_A005.yaml; empty = the four gains below
    K_theta: 0.350               # [N m/rad]
    K_omega: 1.377               # [N m s/rad]
    K_alpha: 0.0115              # [kg m^2]
    omega_l0: 19.0               # [rad/s]
    torque_limit: 6.0            # [N m] per hip (the paper's motor; the X2's drives allow more)
    ramp_time: 1.0               # [s] ramp on enable/disable
    stale_samples: 2.0           # no sample for this many periods: zero torque, filters reset
    velocity_limit: 8.0          # [rad/s] |hip velocity| watchdog: trip and disable
    velocity_source: measured    # measured | difference
    prewarp: true
    theta_offset: [0.0, 0.0]     # [rad] hip angle at the model's hanging-leg equilibrium (left, right)
    gating: none                 # none: the law over the whole gait cycle (the paper's 1-DOF setting, no gait state
                                 #   needed) | swing: each hip only in its leg's swing, from gait_state (walking:
                                 #   admittance_walk.launch.yaml sets swing, see docs/admittance_walk.md)
    gate_ramp_time: 0.1          # [s] swing gating: gate ramp 0 <-> 1 at toe-off / heel strike (0.05 s gave double
                                 #   touch-downs in the walking simulator, 0.1 s one per cycle)
    gait_stale_time: 0.05        # [s] swing gating: gait_state this much older than the joint sample: zero torque
    enabled: false               # the controlled exo is unstable unless strapped to a leg: enable explicitly
    diagnostics_period: 1.0
    watchdog_period: 0.01
