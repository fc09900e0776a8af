# FES knee-muscle model of the simulator (exo_sim.core.muscle; hybrid FES spec §7.2 "Muscle model").
# ROS 2 params-file format for any node that hosts the model (nested keys become muscle.quadriceps.tau_max ...);
# load it in Python with exo_sim.core.muscle.MuscleParams.from_yaml(path).
# Total muscle response = stimulator latency + EMD + activation to 90 %: 0.12 s rising, 0.21 s falling: the paper's
# "100-300 ms" read as the TOTAL response (spec §10: a 100 ms PURE delay alone makes the loop limit-cycle).
/**:
  ros__parameters:
    muscle:
      stimulator_latency: 0.002     # [s] RehaStim 1 command latency
      fatigue: true
      fatigue_frequency_scaling: true
      all:                          # every channel
        emd: 0.025                  # [s] electromechanical (pure) delay
        activation_order: 1         # 1 or 2 first-order stages in series
        tau_rise: 0.040             # [s] (spec §7.2)
        tau_fall: 0.080             # [s]
        pw_threshold: 50.0          # [us] at current_ref
        pw_saturation: 400.0        # [us]
        recruitment: linear         # linear | sigmoid
        current_ref: 80.0           # [mA]
        current_threshold: 10.0     # [mA]
        frequency_ref: 60.0         # [Hz]
        frequency_constant: 20.0    # [Hz]
        fl_width_deg: 50.0
        fl_floor: 0.3
        fv_coeff: 0.1               # [s/rad]
        fv_min: 0.5
        fv_max: 1.3
        fatigue_min: 0.2
        fatigue_time: 200.0         # [s]
        recovery_time: 30.0         # [s]
      quadriceps:
        tau_max: 40.0               # [Nm]
        fl_peak_deg: 60.0           # [deg] knee flexion
      hamstrings:
        tau_max: 25.0
        fl_peak_deg: 30.0
      # per-channel overrides, e.g.:
      # left_quadriceps: {tau_max: 35.0}
