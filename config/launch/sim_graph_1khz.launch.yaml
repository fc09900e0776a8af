# sim_graph.launch.yaml at 1 kHz (the FES paper's rate): simulator control_rate 1000, controller/renderer dt 1 ms.
#   launch exo_config sim_graph_1khz.launch.yaml bag:=results/bags/g1k [composed:=true] [duration:=60]
# Measured missed ticks and latency per set-up: docs/rates.md.
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: composed, default: "true", description: "true: gait, estimator, renderer and controller in one hot_path process (the 1 kHz set-up); false: separate processes"}
  - arg: {name: executor, default: "events", description: "executor of the hot-path nodes: events | single_threaded"}
  - arg: {name: controller, default: "wecc", description: "wecc | simplified | no_drive"}
  - arg: {name: renderer_params, default: "haptic_renderer.yaml", description: "haptic renderer params file in exo_config/params"}
  - arg: {name: estimator_params, default: "estimator.yaml", description: "estimator params file in exo_config/params"}
  - arg: {name: duration, default: "0.0", description: "wall seconds the simulator runs (0: until Ctrl-C)"}
  - arg: {name: seed, default: "1", description: "simulator seed"}
  - arg: {name: sim_executor, default: "events", description: "sim_node's executor: events | single_threaded"}
  - arg: {name: realtime_priority, default: "50", description: "SCHED_FIFO priority of the simulator and the hot-path nodes (0: normal scheduler)"}
  - arg: {name: record_topics, default: "[joint_states, imu, foot_force/left, foot_force/right, gait_state, interaction_torque, interaction_torque_desired, joint_torque_cmd, sim/ground_truth, diagnostics]",
          description: "topics the recorder writes"}
  - include:
      file: "$(find-pkg-share exo_config)/launch/sim_graph.launch.yaml"
      arg:
        - {name: bag, value: "$(var bag)"}
        - {name: rate, value: "1000.0"}
        - {name: dt, value: "0.001"}
        - {name: composed, value: "$(var composed)"}
        - {name: executor, value: "$(var executor)"}
        - {name: controller, value: "$(var controller)"}
        - {name: renderer_params, value: "$(var renderer_params)"}
        - {name: estimator_params, value: "$(var estimator_params)"}
        - {name: duration, value: "$(var duration)"}
        - {name: seed, value: "$(var seed)"}
        - {name: sim_executor, value: "$(var sim_executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
        - {name: record_topics, value: "$(var record_topics)"}
