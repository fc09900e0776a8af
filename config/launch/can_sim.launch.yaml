# The WECC graph with the CAN bridge and the emulated drive network in place of the simulator node: the same
# topics (joint_states, imu, foot_force/left|right, joint_torque_cmd, estop, drive_status, safety_state,
# diagnostics). The bridge runs as its own process and talks CANopen over a loopback TCP relay, as on hardware.
#   launch exo_config can_sim.launch.yaml [controller:=wecc_node] [can_port:=29536]
launch:
  - arg: {name: can_port, default: "29536", description: "TCP port of the emulated CAN bus relay on 127.0.0.1"}
  - arg: {name: rate, default: "333.33", description: "SYNC / control rate [Hz]"}
  - arg: {name: can_interface, default: "serial_fast", description: "serial_fast (chunked reads) or serial (python-can's own class; per-byte reads, too slow for 333 Hz on a loaded machine)"}
  # Supervision. max_missed_cycles keeps the bridge's default (2): the emulated drives answer each SYNC in the
  # relay's receive call, their answers go back in one write and carry one bus timestamp, so one drive is never
  # late alone (measured: no drive ever missed 2 SYNCs in a row while others answered). What this shared 2-core
  # machine cannot give is the scheduling of the emulator process within the cycle: whole SYNCs go unanswered
  # when it (or the whole graph) is descheduled. Measured with this launch file (WECC graph, ExoSim plant, 333 Hz,
  # 2026-12-14): at load 8.7-10.6, 17-36 % of SYNCs answered late, by no drive, in runs of up to 38-79 SYNCs,
  # heartbeat gaps up to 131-185 ms; with 2 / 100 / 0.5 s no supervision trip in 95 s at load 9.6-10.6. At load
  # 7.6 (soak_supervision.py --cross-process, 60 s) the hardware defaults held: runs of up to 7, gaps up to 112 ms.
  # Hence max_stalled_cycles 100 (300 ms) and heartbeat_timeout 0.5 s here; on a quiet machine pass
  # max_stalled_cycles:=10 heartbeat_timeout:=0.15 (exo_hw_can/README.md "can_sim with the default supervision").
  # Real drives answer in hardware within the cycle: keep the defaults of can_bridge.yaml on the exoskeleton.
  - arg: {name: max_missed_cycles, default: "2", description: "SYNCs a drive may leave unanswered while others answer (the hardware default 2 holds here)"}
  - arg: {name: max_stalled_cycles, default: "100", description: "SYNCs no drive answers before all are lost (emulated on a loaded shared machine: 100; hardware default 10)"}
  - arg: {name: heartbeat_timeout, default: "0.5", description: "[s] heartbeat consumer time (emulated on a loaded shared machine: 0.5; hardware default 0.15)"}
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
