# The WECC graph with the CAN bridge and the emulated drive network in place of the simulator node: the same
# topics (joint_states, imu, foot_force/left|right, joint_torque_cmd, estop, drive_status, safety_state,
# diagnostics). The bridge runs as its own process and talks CANopen over a loopback TCP relay, as on hardware.
#   launch exo_config can_sim.launch.yaml [controller:=wecc_node] [can_port:=29536]
launch:
  - arg: {name: can_port, default: "29536", description: "TCP port of the emulated CAN bus relay on 127.0.0.1"}
  - arg: {name: rate, default: "333.33", description: "SYNC / control rate [Hz]"}
  - arg: {name: can_interface, default: "serial_fast", description: "serial_fast (chunked reads) or serial (python-can's own class; per-byte reads, too slow for 333 Hz on a loaded machine)"}
  # Supervision is loosened here, and only here: the emulated drives are Python threads in another process behind
  # a TCP relay that forwards frame by frame, so on this shared 2-core machine their answers are sometimes late by
  # several periods (a bridge over the relay, exo_hw_can/README.md "Why can_sim loosens the supervision": load 5,
  # 333 Hz, 10 s: 0.2 % of SYNCs answered only partly, 1-3 % answered by no drive, in runs up to 9 SYNCs; the
  # same with plant simple, so not the sim core). With the hardware defaults (2 / 10 / 0.15 s) the launch trips
  # within seconds at that load. Real drives answer in hardware within the SYNC's cycle: keep the defaults there.
  - arg: {name: max_missed_cycles, default: "20", description: "SYNCs a drive may leave unanswered while others answer (emulated network on a shared, loaded machine: 20; hardware default 2)"}
  - arg: {name: max_stalled_cycles, default: "50", description: "SYNCs no drive answers before all are lost (emulated: 50; hardware default 10)"}
  - arg: {name: heartbeat_timeout, default: "1.0", description: "[s] heartbeat consumer time (emulated network on a loaded machine: 1.0; hardware default 0.15)"}
  - arg: {name: controller, default: "wecc_node", description: "exo_control executable driving joint_torque_cmd"}
  - arg: {name: controller_params, default: "wecc.yaml", description: "its params file in exo_config/params"}
  - arg: {name: plant, default: "auto", description: "emulator plant: auto (ExoSim if available), simple, exo_sim"}
  - node:
      pkg: exo_hw_can
      exec: drive_emulator
      name: drive_emulator
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/can_emulator.yaml"}
        - {name: port, value: "$(var can_port)"}
        - {name: rate, value: "$(var rate)"}
        - {name: plant, value: "$(var plant)"}
  - node:
      pkg: exo_hw_can
      exec: can_bridge_node
      name: can_bridge
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/can_bridge.yaml"}
        - {name: interface, value: "$(var can_interface)"}
        - {name: channel, value: "socket://127.0.0.1:$(var can_port)"}
        - {name: rate, value: "$(var rate)"}
        - {name: hub_node_id, value: 10}
        - {name: hub_every, value: 1}
        - {name: max_missed_cycles, value: "$(var max_missed_cycles)"}
        - {name: max_stalled_cycles, value: "$(var max_stalled_cycles)"}
        - {name: heartbeat_timeout, value: "$(var heartbeat_timeout)"}
  - node:
      pkg: exo_estimation
      exec: gait_state_node
      name: gait_state_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/gait_state.yaml"}
  - node:
      pkg: exo_estimation
      exec: estimator_node
      name: estimator_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/estimator.yaml"}
  - node:
      pkg: exo_control
      exec: "$(var controller)"
      name: "$(var controller)"
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var controller_params)"}
  - node:
      pkg: exo_control
      exec: haptic_renderer_node
      name: haptic_renderer_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/haptic_renderer.yaml"}
