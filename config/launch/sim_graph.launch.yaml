# The simulated exoskeleton graph at its control rate in WALL-CLOCK real time, for the rates benchmark
# (ros_ws/scripts/bench_graph.py, docs/rates.md): simulator + gait-state machine + estimator + haptic renderer + ONE
# controller on joint_torque_cmd + recorder. Two set-ups of the same nodes:
#   composed:=false  each node its own process (gait_state_node, estimator_node, haptic_renderer_node, <controller>_node)
#   composed:=true   the four in ONE process, exo_control hot_path, on one executor (same node names, params, topics)
#   launch exo_config sim_graph.launch.yaml bag:=results/bags/g1 [composed:=true] [controller:=wecc] [duration:=60]
#   launch exo_config sim_graph_1khz.launch.yaml bag:=...        (the same graph at 1 kHz)
# The simulator and the hot-path nodes run under SCHED_FIFO (realtime_priority, default 50) where permitted.
# The simulator counts missed control ticks and the sample -> command latency (diagnostics "sim_node: timing" and
# its exit summary line). It exits after `duration` simulated (= wall) seconds (0: run until Ctrl-C); on_exit:
# shutdown then stops the graph and the recorder closes the bag.
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: rate, default: "333.33", description: "control rate [Hz] of the simulator: 333.33, 500 or 1000"}
  - arg: {name: dt, default: "0.003", description: "control period [s] of the controller and renderer: 1/rate (0.003 at 333.33)"}
  - arg: {name: composed, default: "false", description: "true: gait, estimator, renderer and controller in one hot_path process"}
  - arg: {name: executor, default: "events", description: "executor of the hot-path nodes, composed or separate: events | single_threaded"}
  - arg: {name: controller, default: "wecc", description: "wecc | simplified | no_drive"}
  - arg: {name: renderer_params, default: "haptic_renderer.yaml", description: "haptic renderer params file in exo_config/params (its mode: transparency | rendering)"}
  - arg: {name: estimator_params, default: "estimator.yaml", description: "estimator params file in exo_config/params (its mode: whole_body, or simplified to pair with the simplified controller)"}
  - arg: {name: duration, default: "0.0", description: "wall seconds the simulator runs, then the graph stops (0: until Ctrl-C)"}
  - arg: {name: seed, default: "1", description: "simulator seed"}
  - arg: {name: sim_executor, default: "events", description: "sim_node's executor (its executor parameter): events | single_threaded"}
  - arg: {name: realtime_priority, default: "50", description: "SCHED_FIFO priority of the simulator and the hot-path nodes (as ros2_control's controller_manager; 0: normal scheduler; without CAP_SYS_NICE the nodes warn and run on); the recorder stays on the normal scheduler"}
  - arg: {name: record_topics, default: "[joint_states, imu, foot_force/left, foot_force/right, gait_state, interaction_torque, interaction_torque_desired, joint_torque_cmd, sim/ground_truth, diagnostics]",
          description: "topics the recorder writes"}
  - node:
      pkg: exo_sim
      exec: sim_node
      name: sim_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: executor, value: "$(var sim_executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
        - {name: truth_subscribers, value: 1}   # start once the recorder listens: the bag has the whole trial
        - {name: control_rate, value: "$(var rate)"}
        - {name: duration, value: "$(var duration)"}
        - {name: seed, value: "$(var seed)"}
        - {name: sim_time_mode, value: false}
        - {name: lockstep, value: false}
  # --- composed: one process ----------------------------------------------------------------------------------
  - node:
      if: "$(var composed)"
      pkg: exo_control
      exec: hot_path
      # no `name`: a bare __node remap would rename all five nodes of the process; each keeps its own name
      param:
        - {from: "$(find-pkg-share exo_config)/params/hot_path.yaml"}
        - {from: "$(find-pkg-share exo_config)/params/gait_state.yaml"}
        - {from: "$(find-pkg-share exo_config)/params/$(var estimator_params)"}
        - {from: "$(find-pkg-share exo_config)/params/$(var renderer_params)"}
        - {from: "$(find-pkg-share exo_config)/params/$(var controller).yaml"}
        # inline values reach every node of the process (/**): only names that mean the same in all of them here
        # (-p node:name:=value in ros_args would come BEFORE the files, and the last value on the command line wins)
        - {name: controller, value: "$(var controller)"}
        - {name: executor, value: "$(var executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
        - {name: dt, value: "$(var dt)"}
  # --- separate processes ---------------------------------------------------------------------------------------
  - node:
      unless: "$(var composed)"
      pkg: exo_estimation
      exec: gait_state_node
      name: gait_state_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/gait_state.yaml"}
        - {name: executor, value: "$(var executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
  - node:
      unless: "$(var composed)"
      pkg: exo_estimation
      exec: estimator_node
      name: estimator_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var estimator_params)"}
        - {name: executor, value: "$(var executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
  - node:
      unless: "$(var composed)"
      pkg: exo_control
      exec: haptic_renderer_node
      name: haptic_renderer_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var renderer_params)"}
        - {name: dt, value: "$(var dt)"}
        - {name: executor, value: "$(var executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
  - node:
      unless: "$(var composed)"
      pkg: exo_control
      exec: "$(var controller)_node"
      name: "$(var controller)_node"
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var controller).yaml"}
        - {name: dt, value: "$(var dt)"}
        - {name: executor, value: "$(var executor)"}
        - {name: realtime_priority, value: "$(var realtime_priority)"}
  - node:
      pkg: exo_tools
      exec: record
      name: recorder
      param:
        - {from: "$(find-pkg-share exo_tools)/params/record.yaml"}
        - {name: output, value: "$(var bag)"}
        - {name: topics, value: "$(var record_topics)"}
