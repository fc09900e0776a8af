# The WECC experiment (exo_control wecc_experiment; issue 4 point 4; spec/wecc.md §8-§10; docs/wecc_report.md).
# The controllers, estimator, gait-state machine and renderer take their own parameters from wecc.yaml,
# simplified.yaml, no_drive.yaml, estimator.yaml, gait_state.yaml and haptic_renderer.yaml, as in the node graph;
# the plant takes the SimConfig defaults plus `sim` below. Command-line flags override single values.
wecc_experiment:
  ros__parameters:
    # --- protocol (spec §8.1) ------------------------------------------------------------------------------
    duration: 65.0            # [s] per trial (the paper: about 65 s)
    drop: 5.0                 # [s] discarded at the start (the paper: first 5 s)
    seeds: 3                  # trials per condition and plant setting (the paper: 3 trials per subject)
    seed_base: 0              # seeds are seed_base, seed_base + 1, ...
    workers: 2                # parallel batch processes (at most 2: the machine has 2 cores)
    body_mass: 71.6           # [kg] normalization (the paper's mean subject)
    conditions:               # [controller, mode]; the paper ran no-drive in transparency only
      - [no_drive, transparency]
      - [simplified, transparency]
      - [wecc, transparency]
      - [no_drive, rendering]
      - [simplified, rendering]
      - [wecc, rendering]
    sim: {}                   # SimConfig overrides for every trial (e.g. {gait_cycle: 3.0})
    mismatch:                 # the plant/model mismatch setting (spec §9.2): plant vs the controllers' model
      mass_factor: 1.1        #   +10 % on every link mass and inertia
      friction_factor: 1.2    #   +20 % Coulomb and viscous friction
    # --- claim C11: virtual-mass sweep (WECC transparency; x1 is the nominal trial) ---------------------------
    mvirt_scales: [0.25, 0.5, 1.0, 2.0]
    mvirt_seeds: 1
    # --- the estimate filter (estimator.yaml lowpass_hz, NOT in the paper) switched off ----------------------
    nofilter_duration: 20.0   # [s] the loop is expected to oscillate (DESIGN.md), so a short trial shows it
    nofilter_modes: [transparency]
    # --- claim C15: overground-style run (FSR-like foot forces, gamma = 0), WECC and simplified, transparency --
    overground_seeds: 3
    overground_sim: {foot_force_noise: 15.0}   # [N] FSR-like noisy vertical-force readings (sim default 2 N)
    overground_estimator: {gamma_zero: true}   # (19) with gamma = 0: no horizontal force sensing
    # --- scoring --------------------------------------------------------------------------------------------
    contact_min_duration: 0.25 # [s] true-contact runs shorter than this are merged away: the sim's feet bounce
                              #     for ~0.1 s at heel strike (swing lasts ~0.8 s)
    # --- claim thresholds (pass/fail) ------------------------------------------------------------------------
    swing_tolerance: 0.02     # [Nm/kg] "similar in swing" / "about the same" (issue 4)
    c3_band: [0.10, 0.20]     # C3: neglected inertia share "order 10-20 %"
    c3_lowpass_hz: 10.0       # C3: low-pass on M qdd as the paper processed accelerations (§3.3); raw also shown
    c4_tolerance: 0.2         # C4: mean |estimate(gamma=0) - estimate| / mean |estimate| in double stance
    c8_peak_window: 0.1       # C8: simplified stance-error peak within this share of the cycle of single-stance end
    c9_limit: 15.0            # [Nm] C9: |tau*| bound (Fig. 7)
    c13_ratio: 0.5            # C13: WECC early-double-stance hip |power| below this share of the others'
    c15_swing_tolerance: 0.05 # C15: relative swing difference WECC vs simplified
    oscillation_band_hz: 40.0 # C11: command power above this frequency counts as oscillation (gait < 10 Hz)
    oscillation_ratio: 0.25   #      ... oscillating when its share of the command power exceeds this
    saturation_fraction: 0.2  #      ... or when more than this share of samples sits at the 80 Nm limit (heel
                              #      strikes alone saturate 2-3 % of samples: DESIGN.md)
    # --- graph runs (launch runner + config/launch/wecc_trial.launch.yaml, recorded to bags) -----------------
    graph_seeds: 1
    graph_duration: 65.0      # [s]
    graph_tolerance: 0.02     # [Nm/kg] batch vs graph, same seed: |mean difference| per joint and phase
    graph_time_mode: auto     # auto (sim time if the sim node offers it) | sim | wall
    graph_timeout_factor: 15.0 # a graph trial is stopped after this many times its duration in wall time (lockstep
                              #   ran at 0.1-0.5x real time on the loaded 2-core machine); its bag is still scored
    # --- the --quick smoke run: a short version of everything, for the test --------------------------------
    quick:
      duration: 6.6           # one whole cycle per leg after the drop (3 s cycle: left HS 3 s and 6 s)
      drop: 1.0
      seeds: 1
      mismatch: {}
      mvirt_scales: [0.5, 1.0]
      nofilter_duration: 3.0
      nofilter_modes: []
      overground_seeds: 0
      graph_seeds: 1
      graph_duration: 8.0
