# One WECC-protocol trial on the real node graph (issue 4 point 4): simulator + gait-state machine + estimator +
# haptic renderer + ONE controller (chosen by a launch argument) + recorder. The simulator exits after `duration`
# simulated seconds; on_exit: shutdown then stops the graph and the recorder closes the bag.
#   launch exo_config wecc_trial.launch.yaml bag:=results/wecc/graph/t1/bag controller:=wecc mode:=rendering
#   launch exo_config wecc_trial.launch.yaml bag:=/tmp/b controller:=simplified estimator_mode:=simplified
# The simplified controller pairs with the per-leg estimate (20): pass estimator_mode:=simplified with it (the
# wecc_experiment command does). `wecc_experiment` runs this file for its graph trials and scores the bag.
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: controller, default: "wecc", description: "wecc | simplified | no_drive",
          choices: [{value: wecc}, {value: simplified}, {value: no_drive}]}
  - arg: {name: mode, default: "transparency", description: "haptic renderer mode",
          choices: [{value: transparency}, {value: rendering}]}
  - arg: {name: estimator_mode, default: "whole_body", description: "whole_body | simplified (with simplified)",
          choices: [{value: whole_body}, {value: simplified}]}
  - arg: {name: drives_enabled, default: "true", description: "false for the no-drive exo (no rotor, no friction)"}
  - arg: {name: duration, default: "65.0", description: "simulated trial time [s] (the paper: about 65 s)"}
  - arg: {name: seed, default: "0", description: "simulator seed (same seed as a batch trial: comparable)"}
  - arg: {name: sim_time, default: "true", description: "simulated time with /clock and lockstep (false: wall time)"}
  # lockstep: each node waits for the inputs of its sample (exo_common.sensor_io.LockstepGate), as the batch mode
  - let: {name: input_sync, value: exact, if: "$(var sim_time)"}
  - let: {name: input_sync, value: latest, unless: "$(var sim_time)"}
  - node:
      pkg: exo_sim
      exec: sim_node
      name: sim_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: truth_subscribers, value: 1}   # start once the recorder listens: the bag has the whole trial
        - {name: joint_states_subscribers, value: 4}  # + estimator, renderer, controller: lockstep from t = 0
        - {name: foot_force_subscribers, value: 3}    # gait_state_node, estimator, recorder
        - {name: start_delay, value: 1.5}   # [s wall] let discovery finish, so the bag has the whole trial
        - {name: start_wait, value: 30.0}   # [s wall] re-send the first sample while the graph connects
        - {name: duration, value: "$(var duration)"}
        - {name: seed, value: "$(var seed)"}
        - {name: drives_enabled, value: "$(var drives_enabled)"}
        - {name: sim_time_mode, value: "$(var sim_time)"}
        - {name: lockstep, value: "$(var sim_time)"}
        - {name: lockstep_timeout, value: 2.0}   # longer than the nodes' sync_max_wait (0.5 s): the sim never
                                                 # steps ahead of a graph that waits for its inputs
  - node:
      pkg: exo_estimation
      exec: gait_state_node
      name: gait_state_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/gait_state.yaml"}
        - {name: input_sync, value: "$(var input_sync)"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_estimation
      exec: estimator_node
      name: estimator_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/estimator.yaml"}
        - {name: input_sync, value: "$(var input_sync)"}
        - {name: mode, value: "$(var estimator_mode)"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_control
      exec: haptic_renderer_node
      name: haptic_renderer_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/haptic_renderer.yaml"}
        - {name: input_sync, value: "$(var input_sync)"}
        - {name: mode, value: "$(var mode)"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_control
      exec: "$(var controller)_node"
      name: "$(var controller)_node"
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var controller).yaml"}
        - {name: input_sync, value: "$(var input_sync)"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_tools
      exec: record
      name: recorder
      param:
        - {from: "$(find-pkg-share exo_tools)/params/record.yaml"}
        - {name: output, value: "$(var bag)"}
        - name: topics
          value: [joint_states, imu, foot_force/left, foot_force/right, gait_state, interaction_torque,
                  interaction_torque_desired, joint_torque_cmd, sim/ground_truth, diagnostics, /clock]
        - {name: use_sim_time, value: "$(var sim_time)"}
