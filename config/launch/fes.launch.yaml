# The hybrid FES graph (issue 6): fes_controller_node (laws (11), (15)-(18)) -> fes/joint_command ->
# stim_allocator_node -> stim_cmd (stimulator driver or simulator) + joint_torque_cmd (drives or simulator).
# Start a plant publishing joint_states (the simulator's passive-leg mode, or the CAN bridge) beside it.
#   launch exo_config fes.launch.yaml [allocator_params:=fes_stim_allocator_cable.yaml] [use_sim_time:=true]
launch:
  - arg: {name: controller_params, default: "fes_controller.yaml", description: "params of fes_controller_node"}
  - arg: {name: allocator_params, default: "fes_stim_allocator.yaml",
          description: "params of stim_allocator_node (fes_stim_allocator_cable.yaml for the cable rig)"}
  - arg: {name: use_sim_time, default: "true", description: "follow /clock (lockstep with the simulator, D23)"}
  - node:
      pkg: exo_fes
      exec: fes_controller_node
      name: fes_controller_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var controller_params)"}
        - {name: use_sim_time, value: "$(var use_sim_time)"}
  - node:
      pkg: exo_fes
      exec: stim_allocator_node
      name: stim_allocator_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/$(var allocator_params)"}
        - {name: use_sim_time, value: "$(var use_sim_time)"}
