# Defaults of the simulated plant (exo_sim.core.config.SimConfig; SimConfig.from_yaml reads this file).
# ROS 2 params-file layout for the simulator node (exo_sim sim_node); plant fields first, the node's own at the end.
sim_node:
  ros__parameters:
    # control (command and sensor) rate [Hz]: 333.33 (WECC, dt = 3 ms), 500 (CORC) or 1000 (FES)
    control_rate: 333.33
    # lowest internal integration rate [Hz]; each control tick is split into ceil(internal_rate / control_rate) equal 
    internal_rate: 1000.0
    # seed of the numpy Generator for all sensor noise (same seed, identical run)
    seed: 0
    # URDF of the exoskeleton; empty = config/urdf/exo.urdf of exo_config
    urdf_path: ""
    # hip-to-knee length [m] of the left and right leg
    thigh_length: [0.39, 0.39]
    # knee-to-ankle length [m] of the left and right leg
    shank_length: [0.4, 0.4]
    # gravitational acceleration [m/s^2] (0 for energy checks)
    gravity: 9.81
    # plant/model mismatch: factor on every link mass and inertia
    mass_factor: 1.0
    # plant/model mismatch: factor on every link CoM offset
    com_factor: 1.0
    # plant/model mismatch: factor on both friction coefficients
    friction_factor: 1.0
    # reference the human follows: walk (treadmill gait) or stand (static double stance)
    gait: "walk"
    # walking speed in the belt frame [m/s] (WECC: 1.1 km/h)
    gait_speed: 0.306
    # gait cycle duration [s] (WECC transparency: 3.0)
    gait_cycle: 3.0
    # stance share of the gait cycle per leg
    stance_fraction: 0.7
    # hip height above the ankles in double stance [m] (<= ~0.72 with 0.39 + 0.40 m legs, or the stance knee straighte
    hip_height_double_stance: 0.715
    # hip height at mid single stance [m]
    hip_height_single_stance: 0.78
    # ankle lift at mid swing [m]
    swing_clearance: 0.06
    # ankle lift profile exponents [a, b] of s^a (1 - s)^b: > 1 lifts off and touches down with zero vertical velocity
    swing_shape: [2.0, 2.0]
    # vertical ankle speed [m/s] at heel strike: the swing ends descending onto the belt instead of hovering above it
    swing_landing_velocity: 0.0
    # the swing ends this far [m] below the belt surface (the person presses the landing foot down; released over
    # the double stance)
    swing_landing_depth: 0.0
    # share of the swing by which the ankle reaches its foothold in x (the last part is a vertical descent, so an earl
    swing_x_end: 1.0
    # gait=stand: ankle x relative to the hip [m], left and right
    stand_foot_offset: [0.08, -0.08]
    # gait=stand: hip height above the ankles [m]
    stand_hip_height: 0.74
    # torque_source: impedance torque pairs across the joints + backpack moment; cuffs: human segments coupled by tors
    human_mode: "torque_source"
    # human impedance K on the joints [Nm/rad]
    human_joint_stiffness: [1000.0, 1000.0, 1000.0, 1000.0]
    # human impedance B on the joints [Nm s/rad] (30 leaves the whole-body sway mode about the stance ankle at zeta ~0
    human_joint_damping: [60.0, 60.0, 60.0, 60.0]
    # human trunk impedance K on the backpack pitch [Nm/rad]
    human_backpack_stiffness: 3000.0
    # human trunk impedance B on the backpack pitch [Nm s/rad]
    human_backpack_damping: 200.0
    # feedback-error learning of the human: per gait cycle, this share of the phase-averaged feedback torque moves int
    human_learning_rate: 0.3
    # the human's model-based feedforward along the reference: inverse_dynamics = whole-body inverse dynamics with the
    # planned stance feet and load share (no sway over the stance ankle, no early landing); swing_dynamics = only the
    # swinging legs; none = impedance + learning only
    human_feedforward: "inverse_dynamics"
    # loading response [N]: from the touch-down of the leading foot (late swing or the first double stance) the
    # person presses it onto the belt with at least this force, less the planned load share it already carries; 0 = off
    human_landing_load: 80.0
    # phase bins of the learnt feedforward per gait cycle
    human_learning_bins: 150
    # cuffs: torsional cuff stiffness [Nm/rad] of backpack, L thigh, L shank, R thigh, R shank (admittance-shaping pap
    cuff_stiffness: [1905.0, 1905.0, 1905.0, 1905.0, 1905.0]
    # cuffs: torsional cuff damping [Nm s/rad] (reference: 9.47)
    cuff_damping: [9.47, 9.47, 9.47, 9.47, 9.47]
    # cuffs: inertia [kg m^2] of the person's trunk, thighs and shanks about the exo joint centres
    human_segment_inertia: [2.0, 0.3, 0.15, 0.3, 0.15]
    # passive_leg: knee elastic stiffness [Nm/rad] about the rest angle
    passive_knee_stiffness: 2.0
    # passive_leg: knee rest angle [rad] (flexion negative)
    passive_knee_rest_angle: -0.3
    # passive_leg: knee viscous damping [Nm s/rad] (FES spec §7.2)
    passive_knee_damping: 0.5
    # passive_leg: stiffness beyond the knee stops [Nm/rad]
    passive_knee_stop_stiffness: 50.0
    # passive_leg: knee range [rad] beyond which the stop springs act (flexion negative)
    passive_knee_limits: [-1.571, 0.087]
    # passive_leg: the person's shank+foot mass carried by the exo shank [kg] (Winter, 70 kg)
    human_shank_mass: 4.27
    # passive_leg: its CoM distance from the knee [m]
    human_shank_com: 0.255
    # passive_leg: its inertia about its CoM [kg m^2]
    human_shank_inertia: 0.121
    # false = the no-drive exo (no rotor inertia, no friction, no motor torque)
    drives_enabled: true
    # apparent rotor inertia on each joint [kg m^2] (Table II)
    rotor_inertia: 1.87
    # Coulomb friction c0 [Nm] per joint (Table III, paper mapping: LH 5.01, LK 4.30, RH 3.26, RK 4.45)
    friction_coulomb: [5.01, 4.3, 3.26, 4.45]
    # viscous friction c1 [Nm s/rad] per joint (Table III: LH 4.58, LK 3.25, RH 4.67, RK 5.16)
    friction_viscous: [4.58, 3.25, 4.67, 5.16]
    # Coulomb smoothing velocity [rad/s]: c0 tanh(qd / v_s) (spec §10 #12)
    friction_smoothing: 0.02
    # static/Coulomb friction ratio (1 = no stiction; Stribeck bump above 1)
    stiction_factor: 1.0
    # Stribeck velocity of the stiction bump [rad/s]
    stiction_velocity: 0.05
    # drive peak torque [Nm] (link side)
    torque_limit: 80.0
    # apply each command one control tick late (WECC spec §9.2)
    one_cycle_delay: true
    # rigid, or compliant (rotor and link joined by a spring-damper, the gauge reads the spring torque)
    transmission: "rigid"
    # compliant transmission stiffness [Nm/rad]
    transmission_stiffness: 10000.0
    # compliant transmission damping [Nm s/rad]
    transmission_damping: 20.0
    # ankle point contacts with the belt (false: no ground, e.g. energy checks)
    contact_enabled: true
    # backpack welded in place (exo hung by the backpack, friction identification)
    suspended: false
    # Coulomb friction coefficient mu of the ankle contacts
    friction_coefficient: 0.9
    # ankle contact stiffness [N/m], normal and tangential anchor spring (prototype: 5e4); 0 = rigid constraints with 
    contact_stiffness: 50000.0
    # ankle contact damping [N s/m] (prototype: 2e3)
    contact_damping: 2000.0
    # share of a contact position error corrected per substep (Baumgarte)
    contact_correction: 0.2
    # strain-gauge resolution [Nm] (WECC: 0.3 hip, 0.1 knee)
    gauge_resolution: [0.3, 0.1, 0.3, 0.1]
    # strain-gauge white noise std [Nm] before quantization
    gauge_noise: [0.3, 0.1, 0.3, 0.1]
    # joint angle resolution [rad] (4096-count motor encoder x4 through 1:122.5)
    encoder_resolution: 1.2523e-05
    # joint velocity noise std [rad/s]
    encoder_velocity_noise: 0.005
    # backpack pitch noise std [rad]
    imu_pitch_noise: 0.002
    # backpack pitch-rate noise std [rad/s]
    imu_rate_noise: 0.01
    # foot-force noise std per axis [N]
    foot_force_noise: 2.0
    # the plant has fallen when the hip is lower than this above the belt [m]
    fall_hip_height: 0.45
    # ... or when |backpack pitch| exceeds this [rad]
    fall_pitch: 1.0
    # ---- node (exo_sim/nodes/sim_node.py) --------------------------------------------------------------------------
    # false: wall-clock real time (timer at the control rate); true: simulated time as fast as possible + /clock
    sim_time_mode: false
    # simulated-time mode: step tick k+1 only once a command stamped with sample k arrived (or lockstep_timeout)
    lockstep: false
    # [s wall] lockstep: longest wait for a command before stepping anyway (counts a missed tick)
    lockstep_timeout: 0.1
    # [s wall] lockstep: re-send the first sample until a controller answers, at most this long (discovery)
    start_wait: 10.0
    # [s wall] hold at t = 0 (publishing the first sample) this long before stepping: recorders and controllers
    # discover the topics first
    start_delay: 0.0
    # hold at t = 0 until sim/ground_truth has this many subscribers (1 = a recorder), at most start_wait s
    truth_subscribers: 0
    # [s sim] exit 0 after this much simulated time (0 = forever)
    duration: 0.0
    # [s] per-joint command watchdog: a joint's last good command older than this -> zero torque on it
    command_timeout: 0.05
    # [s] stale stim_cmd -> stimulation off
    stim_timeout: 0.1
    # last-hop limits per joint (exo_common.limits.limit; the torque limit is torque_limit above)
    power_limit: [100.0, 100.0, 100.0, 100.0]      # [W] WECC (26)
    velocity_limit: [3.0, 3.0, 3.0, 3.0]           # [rad/s] WECC (27)
    velocity_damping: 5.0                          # [Nm s/rad] beyond the velocity limit
    # stimulator limits
    max_pulse_width: 500.0                         # [us]
    max_current: 130.0                             # [mA]
    max_frequency: 100.0                           # [Hz]
    # FES muscle parameters file ("" = the model's defaults; e.g. the installed exo_config params/muscle.yaml)
    muscle_file: ""
    # [Hz sim] drive_status and safety_state (the CAN bridge's status_rate: 50); a safety change goes out at once
    status_rate: 50.0
    # wall-clock mode: at most this many ticks per timer call to catch up with the wall clock after a late timer
    max_catch_up: 3
    # [Hz wall] diagnostics (also at once on a rejected command)
    diagnostics_rate: 2.0
    # [s sim] progress log period (0 = none)
    progress_period: 5.0
    frame_id: ""
    imu_frame_id: "backpack"
