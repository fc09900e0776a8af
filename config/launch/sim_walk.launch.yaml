# The simulated exoskeleton graph (the README's main job): simulator + gait-state machine + interaction-torque
# estimator + haptic renderer + ONE controller on joint_torque_cmd + recorder.
#   launch exo_config sim_walk.launch.yaml bag:=results/bags/t1 [controller:=wecc] [mode:=rendering] [duration:=65]
#   ros2 launch exo_config sim_walk.launch.yaml bag:=... (stock install)
# The simulator is the hardware stand-in: replace it with the CAN bridge (can_sim.launch.yaml) without touching
# the rest. The simulator exits when `duration` (simulated seconds) is walked; on_exit: shutdown then stops the
# graph and the recorder closes the bag.
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: controller, default: "no_drive", description: "wecc | simplified | no_drive"}
  - arg: {name: mode, default: "transparency", description: "haptic renderer mode: transparency | rendering"}
  - arg: {name: estimator_mode, default: "whole_body", description: "whole_body | simplified (pair with simplified)"}
  - arg: {name: duration, default: "30.0", description: "simulated walking time (s)"}
  - arg: {name: seed, default: "1", description: "simulator seed"}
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
                  interaction_torque_desired, joint_torque_cmd, sim/ground_truth, drive_status, safety_state,
                  diagnostics, /clock]
        - {name: use_sim_time, value: "$(var sim_time)"}
