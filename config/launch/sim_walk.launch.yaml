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
  - node:
      pkg: exo_sim
      exec: sim_node
      name: sim_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: truth_subscribers, value: 1}   # start once the recorder listens: the bag has the whole trial
        - {name: duration, value: "$(var duration)"}
        - {name: seed, value: "$(var seed)"}
        - {name: sim_time_mode, value: "$(var sim_time)"}
        - {name: lockstep, value: "$(var sim_time)"}
  - node:
      pkg: exo_estimation
      exec: gait_state_node
      name: gait_state_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/gait_state.yaml"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_estimation
      exec: estimator_node
      name: estimator_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/estimator.yaml"}
        - {name: mode, value: "$(var estimator_mode)"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_control
      exec: haptic_renderer_node
      name: haptic_renderer_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/haptic_renderer.yaml"}
        - {name: mode, value: "$(var mode)"}
        - {name: use_sim_time, value: "$(var sim_time)"}
  - node:
      pkg: exo_control
      exec: "$(var controller)_node"
      name: "$(var controller)_node"
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var controller).yaml"}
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
