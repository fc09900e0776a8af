# The hybrid FES graph against the simulator (issue 6): sim_node in passive_leg mode at 1 kHz, in simulated time
# and lockstep (D23: tick k+1 is stepped once joint_torque_cmd for sample k arrived), fes_controller_node tracking
# the simulator's own reference gait, stim_allocator_node feeding stim_cmd (the muscles) and joint_torque_cmd.
#   launch exo_config fes_sim.launch.yaml [duration:=30.0] [controller_params:=fes_controller.yaml]
launch:
  - arg: {name: duration, default: "0.0", description: "wall seconds the simulator runs (0: until Ctrl-C)"}
  - arg: {name: seed, default: "1", description: "simulator seed"}
  - arg: {name: controller_params, default: "fes_controller.yaml", description: "params of fes_controller_node"}
  - arg: {name: allocator_params, default: "fes_stim_allocator.yaml", description: "params of stim_allocator_node"}
  - arg: {name: delay_compensation, default: "none", description: "none (paper) | feedforward (delay-aware)"}
  - node:
      pkg: exo_sim
      exec: sim_node
      name: sim_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: human_mode, value: passive_leg}
        - {name: control_rate, value: 1000.0}
        - {name: sim_time_mode, value: true}
        - {name: lockstep, value: true}
        - {name: duration, value: "$(var duration)"}
        - {name: seed, value: "$(var seed)"}
  - node:
      pkg: exo_fes
      exec: fes_controller_node
      name: fes_controller_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var controller_params)"}
        - {name: use_sim_time, value: true}
        - {name: reference, value: sim_gait}
        - {name: sim_params_file, value: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: delay_compensation, value: "$(var delay_compensation)"}
  - node:
      pkg: exo_fes
      exec: stim_allocator_node
      name: stim_allocator_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var allocator_params)"}
        - {name: use_sim_time, value: true}
